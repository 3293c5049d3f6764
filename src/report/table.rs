//! A plain table (header + rows of already-formatted text), shared by the
//! HTML and Markdown builders so both render the same content.

/// Horizontal alignment of a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub enum Align {
    /// Text columns.
    Left,
    /// Numeric columns (digits line up).
    Right,
}

/// A table of text cells. Rows shorter than the header are padded with empty
/// cells when rendered; if a row is longer, empty header cells are added, so
/// no cell is ever dropped.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct Table {
    /// Column headings (units belong here, e.g. "k [N/m]").
    pub headers: Vec<String>,
    /// Rows of cells.
    pub rows: Vec<Vec<String>>,
    /// Optional caption shown with the table.
    pub caption: Option<String>,
    /// Explicit alignments; `None` picks [`Align::Right`] for columns whose
    /// every non-empty cell looks numeric (see [`looks_numeric`]).
    pub align: Option<Vec<Align>>,
}

impl Table {
    /// A table with these column headings and no rows.
    pub fn new<S: Into<String>>(headers: impl IntoIterator<Item = S>) -> Self {
        Self {
            headers: headers.into_iter().map(Into::into).collect(),
            ..Self::default()
        }
    }

    /// Append a row.
    pub fn push_row<S: Into<String>>(&mut self, cells: impl IntoIterator<Item = S>) -> &mut Self {
        self.rows.push(cells.into_iter().map(Into::into).collect());
        self
    }

    /// Builder form of [`Table::push_row`].
    pub fn with_row<S: Into<String>>(mut self, cells: impl IntoIterator<Item = S>) -> Self {
        self.push_row(cells);
        self
    }

    /// Builder: set the caption.
    pub fn with_caption(mut self, caption: impl Into<String>) -> Self {
        self.caption = Some(caption.into());
        self
    }

    /// Number of columns: the longest of the header and every row.
    pub fn n_columns(&self) -> usize {
        self.rows
            .iter()
            .map(Vec::len)
            .chain(std::iter::once(self.headers.len()))
            .max()
            .unwrap_or(0)
    }

    /// Header padded to [`Table::n_columns`].
    pub fn padded_headers(&self) -> Vec<&str> {
        let n = self.n_columns();
        (0..n)
            .map(|i| self.headers.get(i).map_or("", String::as_str))
            .collect()
    }

    /// Row `i` padded to [`Table::n_columns`].
    pub fn padded_row(&self, i: usize) -> Vec<&str> {
        let n = self.n_columns();
        let row = &self.rows[i];
        (0..n)
            .map(|j| row.get(j).map_or("", String::as_str))
            .collect()
    }

    /// The alignment of every column (explicit, else detected).
    pub fn column_alignments(&self) -> Vec<Align> {
        let n = self.n_columns();
        (0..n)
            .map(|j| {
                if let Some(a) = self.align.as_ref().and_then(|a| a.get(j)) {
                    return *a;
                }
                let mut cells = self
                    .rows
                    .iter()
                    .filter_map(|r| r.get(j))
                    .filter(|c| !c.trim().is_empty())
                    .peekable();
                if cells.peek().is_some() && cells.all(|c| looks_numeric(c)) {
                    Align::Right
                } else {
                    Align::Left
                }
            })
            .collect()
    }
}

/// Whether a formatted cell reads as a number: optional sign/comparison/bracket
/// prefix, then a digit (or `.digit`), e.g. `-1.2e-5`, `172.83 ± 0.12 N/m`,
/// `< 1e-300`, `[1.0, 3.0]`, or one of `NaN`, `inf`, `-inf`, `n/a`.
pub fn looks_numeric(cell: &str) -> bool {
    let t = cell.trim();
    if matches!(t, "NaN" | "inf" | "-inf" | "n/a" | "—") {
        return true;
    }
    let body = t.trim_start_matches(|c: char| {
        matches!(
            c,
            '+' | '-' | '−' | '±' | '<' | '>' | '≈' | '~' | '(' | '[' | ' '
        )
    });
    let mut chars = body.chars();
    match chars.next() {
        Some(c) if c.is_ascii_digit() => true,
        Some('.') => chars.next().is_some_and(|c| c.is_ascii_digit()),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numeric_columns_are_detected() {
        let t = Table::new(["name", "k [N/m]", "note"])
            .with_row(["run 1", "172.83 ± 0.12", "ok"])
            .with_row(["run 2", "-1.2e-5", "3 peaks"])
            .with_row(["run 3", "", "x"]);
        assert_eq!(
            t.column_alignments(),
            vec![Align::Left, Align::Right, Align::Left]
        );
        assert!(looks_numeric("< 1e-300"));
        assert!(looks_numeric(".5"));
        assert!(!looks_numeric("."));
        assert!(!looks_numeric("abc 1"));
    }

    #[test]
    fn ragged_rows_keep_every_cell() {
        let t = Table::new(["a"]).with_row(["1", "2"]);
        assert_eq!(t.n_columns(), 2);
        assert_eq!(t.padded_headers(), vec!["a", ""]);
        assert_eq!(t.padded_row(0), vec!["1", "2"]);
    }
}
