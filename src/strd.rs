//! The parts of the NIST StRD `.dat` layout that the linear
//! ([`crate::calib::nist`]) and nonlinear ([`crate::fit::nist`]) suites share:
//! a file's dataset name and its header's line ranges. NIST lays the files out
//! by these ranges, not by whitespace, so both parsers go by them.

use std::path::Path;

/// A `.dat` file read whole.
pub(crate) struct DatFile {
    /// Dataset name: the file stem, e.g. `Norris`.
    pub name: String,
    /// The file's text.
    pub text: String,
}

/// Read a `.dat` file; each suite wraps the error in its own type.
pub(crate) fn read_dat(path: &Path) -> std::io::Result<DatFile> {
    let text = std::fs::read_to_string(path)?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(DatFile { name, text })
}

/// The 1-based, inclusive line range `(X, Y)` of the first header line that
/// reads `<section> (lines X to Y)`, e.g. `Data (lines 61 to 96)`.
pub(crate) fn section_lines(text: &str, section: &str) -> Option<(usize, usize)> {
    text.lines().find_map(|line| {
        let after = line.trim_start().strip_prefix(section)?;
        let range = after.trim_start().strip_prefix("(lines")?;
        let (range, _) = range.split_once(')')?;
        match range.split_whitespace().collect::<Vec<_>>()[..] {
            [first, "to", last] => Some((first.parse().ok()?, last.parse().ok()?)),
            _ => None,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::section_lines;

    #[test]
    fn header_ranges_by_section() {
        let header = "File Format:   ASCII\r\n               Starting Values   (lines 41 to  48)\r\n               Certified Values  (lines 41 to  53)\r\n               Data              (lines 61 to 310)\r\n\r\nData:          1 Response Variable\r\n";
        assert_eq!(section_lines(header, "Starting Values"), Some((41, 48)));
        assert_eq!(section_lines(header, "Certified Values"), Some((41, 53)));
        assert_eq!(section_lines(header, "Data"), Some((61, 310)));
        assert_eq!(section_lines(header, "Model"), None);
        assert_eq!(section_lines("Data (lines 61 - 310)", "Data"), None);
    }
}
