//! Errors that name the file, line, column and problem.

use std::fmt;
use std::path::PathBuf;

/// One problem found in a dataset file.
#[derive(Debug, Clone, PartialEq)]
pub struct DataError {
    /// File the problem is in.
    pub file: PathBuf,
    /// 1-based line, when the problem is on one line.
    pub line: Option<usize>,
    /// Column (CSV header name or TOML key), when known.
    pub column: Option<String>,
    /// What is wrong, in words.
    pub message: String,
}

impl DataError {
    /// A problem with the file as a whole.
    pub fn file(file: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self {
            file: file.into(),
            line: None,
            column: None,
            message: message.into(),
        }
    }
    /// A problem at a line (and column).
    pub fn at(
        file: impl Into<PathBuf>,
        line: usize,
        column: Option<&str>,
        message: impl Into<String>,
    ) -> Self {
        Self {
            file: file.into(),
            line: Some(line),
            column: column.map(str::to_string),
            message: message.into(),
        }
    }
}

impl fmt::Display for DataError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if let Some(col) = &self.column {
            write!(f, ": column '{col}'")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for DataError {}

/// Every problem found while loading a dataset (loading goes on past the first).
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetErrors(pub Vec<DataError>);

impl fmt::Display for DatasetErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.0.len();
        writeln!(f, "{n} problem{} found:", if n == 1 { "" } else { "s" })?;
        for e in &self.0 {
            writeln!(f, "  {e}")?;
        }
        Ok(())
    }
}

impl std::error::Error for DatasetErrors {}
