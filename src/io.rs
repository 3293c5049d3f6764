//! Safe output: atomic writes that never destroy earlier results unasked,
//! and content hashes for provenance.

use serde::Serialize;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Why an output file was not written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The file exists with different content and `force` was not given.
    #[error("{0} already exists with different content; rerun with --force to replace it")]
    WouldOverwrite(PathBuf),
    /// The filesystem refused.
    #[error("cannot write {path}: {source}")]
    Io {
        /// File being written.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
}

/// What [`write_output`] did; serialised as `created`, `unchanged` or `replaced`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WriteOutcome {
    /// The file did not exist.
    Created,
    /// The file existed with identical bytes (same inputs, same results).
    Unchanged,
    /// The file existed with other bytes and `force` replaced it.
    Replaced,
}

impl WriteOutcome {
    /// Every outcome.
    pub const ALL: [WriteOutcome; 3] = [
        WriteOutcome::Created,
        WriteOutcome::Unchanged,
        WriteOutcome::Replaced,
    ];

    /// The word of the JSON documents and the printed lists.
    pub fn as_str(self) -> &'static str {
        match self {
            WriteOutcome::Created => "created",
            WriteOutcome::Unchanged => "unchanged",
            WriteOutcome::Replaced => "replaced",
        }
    }
}

crate::words::word_enum!(WriteOutcome, "write outcome");

/// One file a command wrote (or found identical and left).
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct WrittenFile {
    /// Path as written.
    pub path: String,
    /// "created", "unchanged" or "replaced".
    pub outcome: WriteOutcome,
}

/// Write `bytes` to `path` atomically (temporary file in the same folder, then
/// rename), creating parent folders. An existing file with different content
/// is only replaced when `force` is true.
pub fn write_output(path: &Path, bytes: &[u8], force: bool) -> Result<WriteOutcome, OutputError> {
    let io_err = |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    };
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
        return Err(io_err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "a folder, FIFO or device is in the way: refused",
        )));
    }
    let outcome = match std::fs::read(path) {
        Ok(existing) if existing == bytes => return Ok(WriteOutcome::Unchanged),
        Ok(_) if !force => return Err(OutputError::WouldOverwrite(path.to_path_buf())),
        Ok(_) => WriteOutcome::Replaced,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => WriteOutcome::Created,
        Err(e) => return Err(io_err(e)),
    };
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(io_err)?;
        }
    }
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{file_name}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(io_err)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_err(e)
    })?;
    Ok(outcome)
}

/// Largest input file read whole (1 GB), checked before allocating.
pub const MAX_READ_BYTES: u64 = 1 << 30;

/// The folder a file is in: `.` for a bare file name, whose `parent()` is the
/// empty path (which names no folder to create, stage in or write beside).
pub fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    }
}

/// Read a regular file whole. A FIFO, device or folder is refused before it is
/// opened (opening a FIFO blocks until a writer comes), and so is a file larger
/// than [`MAX_READ_BYTES`].
pub fn read_regular(path: &Path) -> std::io::Result<Vec<u8>> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file (a folder, FIFO or device): refused",
        ));
    }
    if meta.len() > MAX_READ_BYTES {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!(
                "{} bytes: larger than the 1 GB an input may have",
                meta.len()
            ),
        ));
    }
    std::fs::read(path)
}

/// [`read_regular`] as UTF-8 text.
pub fn read_regular_text(path: &Path) -> std::io::Result<String> {
    String::from_utf8(read_regular(path)?)
        .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidData, "not UTF-8 text"))
}

/// Lower-case hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// Version string recorded in every output's provenance.
pub fn toolkit_version() -> String {
    format!("springid {}", env!("CARGO_PKG_VERSION"))
}

/// Fingerprint of a result (its `made_from`): the command, its result-shaping
/// options (not output flags such as `--json`), the input files' SHA-256 and
/// the toolkit version. Equal fingerprints make equal results.
pub fn fingerprint(
    command: &str,
    options: &[(&str, String)],
    inputs: &std::collections::BTreeMap<String, String>,
) -> String {
    let mut text = format!("{command}\n{}\n", toolkit_version());
    for (k, v) in options {
        text.push_str(&format!("option {k}={v}\n"));
    }
    for (k, v) in inputs {
        text.push_str(&format!("input {k}={v}\n"));
    }
    sha256_hex(text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_to_overwrite_different_content_without_force() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a/b.json");
        assert_eq!(
            write_output(&p, b"one", false).unwrap(),
            WriteOutcome::Created
        );
        assert_eq!(
            write_output(&p, b"one", false).unwrap(),
            WriteOutcome::Unchanged
        );
        assert!(matches!(
            write_output(&p, b"two", false),
            Err(OutputError::WouldOverwrite(_))
        ));
        assert_eq!(std::fs::read(&p).unwrap(), b"one");
        assert_eq!(
            write_output(&p, b"two", true).unwrap(),
            WriteOutcome::Replaced
        );
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
    }

    #[test]
    fn sha256_of_empty_input_is_the_standard_value() {
        assert_eq!(
            sha256_hex(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
    }
}
