//! Reading files with error collection: size-capped text, TOML, CSV with
//! checked columns and numbers, sensor units.

use super::*;

/// Collects problems and file hashes while a dataset loads.
pub(super) struct Loader {
    pub(super) root: PathBuf,
    pub(super) errors: Vec<DataError>,
    pub(super) warnings: Vec<String>,
    pub(super) hashes: BTreeMap<String, String>,
    /// The TOML texts read, for the lines of later messages.
    pub(super) texts: TomlTexts,
}

impl Loader {
    pub(super) fn read(&mut self, path: &Path) -> Option<String> {
        // Opening a FIFO or device blocks or never ends: look before opening.
        match std::fs::metadata(path) {
            Ok(meta) if !meta.is_file() => {
                self.errors.push(DataError::file(
                    path,
                    "not a regular file (a folder, FIFO or device): refused",
                ));
                return None;
            }
            Ok(meta) if meta.len() > MAX_INPUT_BYTES => {
                self.errors.push(DataError::file(
                    path,
                    format!(
                        "{} bytes: larger than the {} MB a dataset file may have",
                        meta.len(),
                        MAX_INPUT_BYTES >> 20
                    ),
                ));
                return None;
            }
            _ => {}
        }
        match std::fs::read(path) {
            Ok(bytes) => {
                let rel = path
                    .strip_prefix(&self.root)
                    .unwrap_or(path)
                    .to_string_lossy()
                    .replace('\\', "/");
                self.hashes.insert(rel, sha256_hex(&bytes));
                match String::from_utf8(bytes) {
                    Ok(s) => Some(s),
                    Err(_) => {
                        self.errors.push(DataError::file(path, "not UTF-8 text"));
                        None
                    }
                }
            }
            Err(e) => {
                self.errors
                    .push(DataError::file(path, format!("cannot read: {e}")));
                None
            }
        }
    }

    pub(super) fn parse_toml<T: serde::de::DeserializeOwned>(
        &mut self,
        path: &Path,
    ) -> Option<(T, String)> {
        let text = self.read(path)?;
        match toml::from_str::<T>(&text) {
            Ok(v) => {
                self.texts.insert(path, text.clone());
                Some((v, text))
            }
            Err(e) => {
                let line = e
                    .span()
                    .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
                let message = match e.message().trim() {
                    // The parser names no problem for some truncated inputs.
                    "" => {
                        "invalid TOML (a value or closing bracket or quote is missing)".to_string()
                    }
                    m => m.to_string(),
                };
                self.errors.push(DataError {
                    file: path.to_path_buf(),
                    line,
                    column: None,
                    message,
                });
                None
            }
        }
    }
}

/// A parsed CSV: header names and, per data row, its line and cells.
pub(super) struct Csv {
    /// 1-based line of the header (after any comment lines).
    pub(super) header_line: usize,
    pub(super) headers: Vec<String>,
    pub(super) rows: Vec<(usize, Vec<String>)>,
}

/// Parse CSV text (lines starting with `#` are comments, e.g. source notes).
pub(super) fn parse_csv(path: &Path, text: &str, errors: &mut Vec<DataError>) -> Option<Csv> {
    if text.trim().is_empty() {
        errors.push(DataError::file(path, "file is empty"));
        return None;
    }
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header_line = text
        .lines()
        .position(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map_or(1, |i| i + 1);
    let headers: Vec<String> = match reader.headers() {
        Ok(h) => h.iter().map(str::to_string).collect(),
        Err(e) => {
            errors.push(DataError::at(
                path,
                header_line,
                None,
                format!("unreadable header: {e}"),
            ));
            return None;
        }
    };
    if headers.len() == 1 && headers[0].contains(';') {
        errors.push(DataError::at(
            path,
            header_line,
            None,
            "columns separated by ';': springid reads comma-separated values with a decimal point",
        ));
        return None;
    }
    let mut rows = vec![];
    for rec in reader.records() {
        match rec {
            Ok(r) => {
                let line = r.position().map(|p| p.line() as usize).unwrap_or(0);
                rows.push((line, r.iter().map(str::to_string).collect()));
            }
            Err(e) => {
                let line = e.position().map(|p| p.line() as usize).unwrap_or(0);
                let hint = if text
                    .lines()
                    .nth(line.saturating_sub(1))
                    .is_some_and(|l| l.split(',').count() > headers.len() && !l.contains('.'))
                {
                    " (a decimal comma? write numbers with a decimal point)"
                } else {
                    ""
                };
                errors.push(DataError::at(
                    path,
                    line,
                    None,
                    format!("malformed row: {e}{hint}"),
                ));
                return None;
            }
        }
    }
    if rows.is_empty() {
        errors.push(DataError::file(path, "no data rows after the header"));
        return None;
    }
    Some(Csv {
        header_line,
        headers,
        rows,
    })
}

impl Csv {
    /// Check the header against allowed columns; returns false on any problem.
    pub(super) fn check_columns(
        &self,
        path: &Path,
        required: &[&str],
        allowed: &[&str],
        errors: &mut Vec<DataError>,
    ) -> bool {
        let mut ok = true;
        for (i, h) in self.headers.iter().enumerate() {
            if !allowed.contains(&h.as_str()) {
                errors.push(DataError::at(
                    path,
                    self.header_line,
                    Some(h),
                    format!("unknown column (expected {})", allowed.join(", ")),
                ));
                ok = false;
            }
            if self.headers[..i].contains(h) {
                errors.push(DataError::at(
                    path,
                    self.header_line,
                    Some(h),
                    "column appears twice",
                ));
                ok = false;
            }
        }
        for r in required {
            if !self.headers.iter().any(|h| h == r) {
                errors.push(DataError::at(
                    path,
                    self.header_line,
                    None,
                    format!("missing column '{r}'"),
                ));
                ok = false;
            }
        }
        ok
    }

    pub(super) fn index(&self, name: &str) -> Option<usize> {
        self.headers.iter().position(|h| h == name)
    }

    /// A numeric column: every cell finite. Problems are reported per cell.
    pub(super) fn numbers(
        &self,
        path: &Path,
        name: &str,
        errors: &mut Vec<DataError>,
    ) -> Option<Vec<f64>> {
        let idx = self.index(name)?;
        let mut found = vec![];
        let mut out = Vec::with_capacity(self.rows.len());
        for (line, cells) in &self.rows {
            let cell = cells.get(idx).map(String::as_str).unwrap_or("");
            let errors = &mut found;
            match cell.parse::<f64>() {
                Ok(v) if v.is_finite() => out.push(v),
                Ok(_) => errors.push(DataError::at(
                    path,
                    *line,
                    Some(name),
                    format!("'{cell}' is not a finite number"),
                )),
                Err(_) if cell.is_empty() => {
                    errors.push(DataError::at(path, *line, Some(name), "empty cell"))
                }
                Err(_) => errors.push(DataError::at(
                    path,
                    *line,
                    Some(name),
                    format!(
                        "'{cell}' is not a number{}",
                        if cell.contains(',') {
                            " (a decimal comma? write numbers with a decimal point)"
                        } else {
                            ""
                        }
                    ),
                )),
            }
        }
        let n_found = found.len();
        push_capped(errors, found, path, name);
        (n_found == 0).then_some(out)
    }

    pub(super) fn lines(&self) -> Vec<usize> {
        self.rows.iter().map(|(l, _)| *l).collect()
    }
}

/// Report at most [`MAX_ERRORS_OF_A_KIND`] of `found` (one column's problems),
/// then how many more there are: one root cause (a decimal comma, a unit)
/// must not bury the rest under thousands of lines.
pub(super) fn push_capped(
    errors: &mut Vec<DataError>,
    found: Vec<DataError>,
    path: &Path,
    column: &str,
) {
    let n = found.len();
    let last_line = found.last().and_then(|e| e.line);
    errors.extend(found.into_iter().take(MAX_ERRORS_OF_A_KIND));
    if n > MAX_ERRORS_OF_A_KIND {
        errors.push(DataError {
            file: path.to_path_buf(),
            line: None,
            column: Some(column.to_string()),
            message: format!(
                "and {} more problems in this column (up to line {})",
                n - MAX_ERRORS_OF_A_KIND,
                last_line.unwrap_or(0)
            ),
        });
    }
}

pub(super) fn parse_unit(s: &str) -> Option<SensorUnit> {
    s.parse().ok()
}
