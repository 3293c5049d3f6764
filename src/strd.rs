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

/// The StRD `.dat` files carried inside the binary (public-domain NIST data,
/// see tests/data/nist/SOURCE-README.md), so `nist-*` run from any folder.
pub(crate) fn embedded(name: &str) -> Option<&'static str> {
    Some(match name {
        "Bennett5" => include_str!("../tests/data/nist/Bennett5.dat"),
        "BoxBOD" => include_str!("../tests/data/nist/BoxBOD.dat"),
        "Chwirut1" => include_str!("../tests/data/nist/Chwirut1.dat"),
        "Chwirut2" => include_str!("../tests/data/nist/Chwirut2.dat"),
        "DanWood" => include_str!("../tests/data/nist/DanWood.dat"),
        "ENSO" => include_str!("../tests/data/nist/ENSO.dat"),
        "Eckerle4" => include_str!("../tests/data/nist/Eckerle4.dat"),
        "Filip" => include_str!("../tests/data/nist/Filip.dat"),
        "Gauss1" => include_str!("../tests/data/nist/Gauss1.dat"),
        "Gauss2" => include_str!("../tests/data/nist/Gauss2.dat"),
        "Gauss3" => include_str!("../tests/data/nist/Gauss3.dat"),
        "Hahn1" => include_str!("../tests/data/nist/Hahn1.dat"),
        "Kirby2" => include_str!("../tests/data/nist/Kirby2.dat"),
        "Lanczos1" => include_str!("../tests/data/nist/Lanczos1.dat"),
        "Lanczos2" => include_str!("../tests/data/nist/Lanczos2.dat"),
        "Lanczos3" => include_str!("../tests/data/nist/Lanczos3.dat"),
        "Longley" => include_str!("../tests/data/nist/Longley.dat"),
        "MGH09" => include_str!("../tests/data/nist/MGH09.dat"),
        "MGH10" => include_str!("../tests/data/nist/MGH10.dat"),
        "MGH17" => include_str!("../tests/data/nist/MGH17.dat"),
        "Misra1a" => include_str!("../tests/data/nist/Misra1a.dat"),
        "Misra1b" => include_str!("../tests/data/nist/Misra1b.dat"),
        "Misra1c" => include_str!("../tests/data/nist/Misra1c.dat"),
        "Misra1d" => include_str!("../tests/data/nist/Misra1d.dat"),
        "Nelson" => include_str!("../tests/data/nist/Nelson.dat"),
        "NoInt1" => include_str!("../tests/data/nist/NoInt1.dat"),
        "NoInt2" => include_str!("../tests/data/nist/NoInt2.dat"),
        "Norris" => include_str!("../tests/data/nist/Norris.dat"),
        "Pontius" => include_str!("../tests/data/nist/Pontius.dat"),
        "Rat42" => include_str!("../tests/data/nist/Rat42.dat"),
        "Rat43" => include_str!("../tests/data/nist/Rat43.dat"),
        "Roszman1" => include_str!("../tests/data/nist/Roszman1.dat"),
        "Thurber" => include_str!("../tests/data/nist/Thurber.dat"),
        "Wampler1" => include_str!("../tests/data/nist/Wampler1.dat"),
        "Wampler2" => include_str!("../tests/data/nist/Wampler2.dat"),
        "Wampler3" => include_str!("../tests/data/nist/Wampler3.dat"),
        "Wampler4" => include_str!("../tests/data/nist/Wampler4.dat"),
        "Wampler5" => include_str!("../tests/data/nist/Wampler5.dat"),
        _ => return None,
    })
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
