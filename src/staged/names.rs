//! What a manifest or a journal may name, and when a journal is trusted.
//!
//! A manifest or journal names files relative to the folder it serves. A
//! name that would leave that folder (a `..` component, an absolute path, a
//! parent folder that resolves through a symlink to somewhere else) is never
//! acted on. A journal is trusted only if its seal, a SHA-256 over its
//! entries and the identity of the folder it lies in (canonical path, device
//! and inode), matches: a journal copied from another project or written by
//! hand is set aside, and the files it names are left alone.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Component, Path, PathBuf};

/// A folder as springid saw it when it wrote a journal: its canonical path,
/// device and inode. A copied, moved or replaced folder has another identity.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub(super) struct FolderId {
    pub path: PathBuf,
    pub dev: u64,
    pub ino: u64,
}

impl FolderId {
    /// The identity of `dir` now (canonicalised).
    pub fn of(dir: &Path) -> std::io::Result<FolderId> {
        let path = dir.canonicalize()?;
        let meta = std::fs::metadata(&path)?;
        let (dev, ino) = dev_ino(&meta);
        Ok(FolderId { path, dev, ino })
    }

    /// Whether the folder at `self.path` is still the one it names.
    pub fn holds(&self) -> bool {
        FolderId::of(&self.path).is_ok_and(|now| now == *self)
    }
}

#[cfg(unix)]
fn dev_ino(meta: &std::fs::Metadata) -> (u64, u64) {
    use std::os::unix::fs::MetadataExt;
    (meta.dev(), meta.ino())
}

#[cfg(not(unix))]
fn dev_ino(_meta: &std::fs::Metadata) -> (u64, u64) {
    (0, 0)
}

/// A journal's body with its seal.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Sealed<T> {
    pub body: T,
    pub seal: String,
}

fn seal_of<T: Serialize>(body: &T, folder: &FolderId) -> String {
    let mut h = Sha256::new();
    h.update(b"springid journal v2\0");
    h.update(folder.path.as_os_str().as_encoded_bytes());
    h.update(format!("\0{}\0{}\0", folder.dev, folder.ino).as_bytes());
    h.update(serde_json::to_vec(body).expect("journal serialises"));
    format!("{:x}", h.finalize())
}

/// The bytes of `body` sealed for the folder `dir` it is written into.
pub(super) fn seal<T: Serialize>(body: T, dir: &Path) -> std::io::Result<Vec<u8>> {
    let folder = FolderId::of(dir)?;
    let seal = seal_of(&body, &folder);
    Ok(serde_json::to_vec_pretty(&Sealed { body, seal }).expect("journal serialises"))
}

/// Why a journal is not acted on.
#[derive(Debug)]
pub(super) enum Untrusted {
    /// Not a journal of this version (an older one, or not one at all).
    Unreadable(String),
    /// Its seal does not match its entries and the folder it lies in.
    Seal,
}

/// The body of the journal `bytes` found in `dir`, if springid wrote it
/// there (its seal matches its entries and `dir`'s identity).
pub(super) fn unseal<T: Serialize + for<'de> Deserialize<'de>>(
    bytes: &[u8],
    dir: &Path,
) -> Result<T, Untrusted> {
    let s: Sealed<T> =
        serde_json::from_slice(bytes).map_err(|e| Untrusted::Unreadable(e.to_string()))?;
    let folder = FolderId::of(dir).map_err(|e| Untrusted::Unreadable(e.to_string()))?;
    if seal_of(&s.body, &folder) != s.seal {
        return Err(Untrusted::Seal);
    }
    Ok(s.body)
}

/// Put an untrusted journal aside (`<name>.untrusted`) and say so: the files
/// it names are not touched.
pub(super) fn set_aside(journal: &Path, why: &Untrusted) {
    let reason = match why {
        Untrusted::Unreadable(e) => format!("it is not a journal springid can read ({e})"),
        Untrusted::Seal => "springid did not write it for this folder (copied from another \
                            project, moved with its folder, or written by hand)"
            .to_string(),
    };
    let name = journal.file_name().unwrap_or_default().to_string_lossy();
    let aside = journal.with_file_name(format!("{name}.untrusted"));
    let moved = std::fs::rename(journal, &aside).is_ok();
    eprintln!(
        "springid: warning: {}: not recovered from: {reason}; no file it names was touched{}",
        journal.display(),
        if moved {
            format!("; kept as {}", aside.display())
        } else {
            String::new()
        }
    );
}

/// Whether `rel` is a plain relative name: not empty, no root, no `..`, no `.`.
pub(super) fn is_plain(rel: &Path) -> bool {
    !rel.as_os_str().is_empty() && rel.components().all(|c| matches!(c, Component::Normal(_)))
}

/// Whether `name` is one plain path component (no separator).
pub(super) fn is_component(name: &str) -> bool {
    let p = Path::new(name);
    is_plain(p) && p.components().count() == 1
}

/// The path of `rel` inside `folder` (canonical), if `rel` stays in it: a
/// plain relative name whose parent folder exists and resolves (symlinks
/// followed) to `folder` or below it. `None` for anything else.
pub(super) fn inside(folder: &Path, rel: &Path) -> Option<PathBuf> {
    if !is_plain(rel) {
        return None;
    }
    let full = folder.join(rel);
    let parent = full.parent()?.canonicalize().ok()?;
    let name = full.file_name()?;
    parent.starts_with(folder).then(|| parent.join(name))
}

/// A manifest's entry as a name relative to `folder` (canonical): a relative
/// name that stays in the folder, or (manifests before names were relative)
/// an absolute path that lies in it, compared canonicalised. `None` for any
/// other: it is not this folder's to act on.
pub(super) fn manifest_entry(folder: &Path, entry: &Path) -> Option<PathBuf> {
    if entry.is_absolute() {
        let parent = entry.parent()?.canonicalize().ok()?;
        let rel = parent.join(entry.file_name()?);
        let rel = rel.strip_prefix(folder).ok()?.to_path_buf();
        return is_plain(&rel).then_some(rel);
    }
    inside(folder, entry).map(|_| entry.to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_that_leave_the_folder_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().canonicalize().unwrap();
        let f = root.join("f");
        std::fs::create_dir_all(f.join("sub")).unwrap();
        std::fs::write(root.join("victim.txt"), b"v").unwrap();
        std::os::unix::fs::symlink(&root, f.join("out")).unwrap();
        assert_eq!(inside(&f, Path::new("a.json")), Some(f.join("a.json")));
        assert_eq!(
            inside(&f, Path::new("sub/a.png")),
            Some(f.join("sub/a.png"))
        );
        for bad in [
            "../victim.txt",
            "sub/../../victim.txt",
            "./a.json",
            "",
            "out/victim.txt",
            "missing/a.json",
        ] {
            assert_eq!(inside(&f, Path::new(bad)), None, "{bad}");
        }
        assert_eq!(inside(&f, &root.join("victim.txt")), None);
        // Old manifests: an absolute entry counts only inside the folder.
        assert_eq!(
            manifest_entry(&f, &f.join("sub/a.png")),
            Some(PathBuf::from("sub/a.png"))
        );
        assert_eq!(manifest_entry(&f, &root.join("victim.txt")), None);
        assert_eq!(manifest_entry(&f, &f.join("out/victim.txt")), None);
        assert!(is_component("fits") && !is_component("a/b") && !is_component(".."));
    }

    #[test]
    fn a_seal_holds_only_for_its_folder_and_its_entries() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a"), dir.path().join("b"));
        std::fs::create_dir_all(&a).unwrap();
        std::fs::create_dir_all(&b).unwrap();
        let body = vec!["x.json".to_string()];
        let bytes = seal(body.clone(), &a).unwrap();
        assert_eq!(unseal::<Vec<String>>(&bytes, &a).unwrap(), body);
        // The same bytes in another folder (a copied project).
        assert!(matches!(
            unseal::<Vec<String>>(&bytes, &b),
            Err(Untrusted::Seal)
        ));
        // Entries changed by hand.
        let text = String::from_utf8(seal(body, &a).unwrap()).unwrap();
        let edited = text.replace("x.json", "y.json");
        assert!(matches!(
            unseal::<Vec<String>>(edited.as_bytes(), &a),
            Err(Untrusted::Seal)
        ));
        assert!(matches!(
            unseal::<Vec<String>>(b"{\"moves\": []}", &a),
            Err(Untrusted::Unreadable(_))
        ));
    }
}
