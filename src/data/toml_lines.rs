//! Where a key sits in a TOML text: the line named in a message about a
//! value that parsed but is out of range. The loader keeps the texts it
//! read, so the plausibility checks name lines without reading a file again.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The TOML texts a load read, by path.
#[derive(Debug, Default)]
pub struct TomlTexts(BTreeMap<PathBuf, String>);

impl TomlTexts {
    /// Keep the text read from `path`.
    pub fn insert(&mut self, path: &Path, text: String) {
        self.0.insert(path.to_path_buf(), text);
    }

    /// 1-based line of `key` in `[table]` of the text read from `path`; None
    /// when that file was not read (data built in memory) or has no such key.
    pub fn line(&self, path: &Path, table: &str, key: &str) -> Option<usize> {
        key_line(self.0.get(path)?, table, key)
    }
}

/// 1-based line of `key = ...` inside `[table]` of a TOML text (for messages
/// about values that parse but are out of range).
pub(crate) fn key_line(text: &str, table: &str, key: &str) -> Option<usize> {
    let mut current = String::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if let Some(h) = t.strip_prefix('[') {
            current = h.split(']').next().unwrap_or("").trim().to_string();
            continue;
        }
        let Some(rest) = t.strip_prefix(key) else {
            continue;
        };
        let matches_here = current == table && rest.trim_start().starts_with('=');
        let dotted = format!("{table}.{key}");
        let matches_dotted = current.is_empty()
            && t.starts_with(&dotted)
            && t[dotted.len()..].trim_start().starts_with('=');
        if matches_here || matches_dotted {
            return Some(i + 1);
        }
    }
    None
}
