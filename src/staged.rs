//! All-or-none output of a command's files.
//!
//! A command that writes several files (JSON, report, figures) writes them in
//! four steps:
//! 1. check every target first (a folder in the way, a result from other
//!    inputs without `--force`): a refusal writes nothing;
//! 2. stage every file beside its target (`.<name>.stage-<pid>`, flushed to disk);
//! 3. write a journal (`.springid-commit.json` in the anchor folder) listing the
//!    renames and the stale files of the replaced result: its atomic rename is
//!    the commit point;
//! 4. rename the staged files into place, remove the stale ones, record the new
//!    manifest and remove the journal.
//!
//! A kill before step 3 leaves the previous outputs (and staged orphans, which
//! the next command removes); a kill after it is rolled forward by the next
//! command writing to the same anchor ([`recover`]), which completes the new
//! outputs. A manifest of the files each command wrote lets a replaced result
//! lose the files it no longer has (figures of removed runs).

use crate::io::OutputError;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Journal file name (in the anchor folder).
pub const JOURNAL: &str = ".springid-commit.json";

/// Environment variable of the test-only fail point: `stage:N` aborts the
/// process after N staged files, `commit:N` after N renames (as a kill would).
pub const FAILPOINT_ENV: &str = "SPRINGID_FAILPOINT";

#[derive(Debug, Serialize, Deserialize)]
struct Journal {
    /// (staged, target) pairs.
    moves: Vec<(PathBuf, PathBuf)>,
    /// Files of the replaced result that the new one does not have.
    remove: Vec<PathBuf>,
    /// Where the new manifest goes, and its files.
    manifest: PathBuf,
    files: Vec<PathBuf>,
}

#[derive(Debug, Serialize, Deserialize)]
struct Manifest {
    files: Vec<PathBuf>,
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn failpoint(phase: &str, done: usize) {
    if let Ok(v) = std::env::var(FAILPOINT_ENV) {
        if let Some(n) = v.strip_prefix(phase).and_then(|r| r.strip_prefix(':')) {
            if n.parse::<usize>().ok() == Some(done) {
                // As a kill: no destructors, no cleanup.
                std::process::abort();
            }
        }
    }
}

/// The absolute form of a target (its folder canonicalised, created if needed).
fn absolute(path: &Path) -> Result<PathBuf, OutputError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
    let dir = dir.canonicalize().map_err(io_err(&dir))?;
    Ok(dir.join(path.file_name().unwrap_or_default()))
}

fn write_synced(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = std::fs::File::create(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}

/// Whether a file name is a staged or temporary file of a springid process
/// that no longer runs.
fn is_orphan(name: &str) -> bool {
    let Some(rest) = name.strip_prefix('.') else {
        return false;
    };
    let pid = [".stage-", ".tmp-"]
        .iter()
        .find_map(|tag| rest.rsplit_once(tag).map(|(_, p)| p));
    let Some(pid) = pid.filter(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit())) else {
        return false;
    };
    if pid == std::process::id().to_string() {
        return false;
    }
    let proc = Path::new("/proc");
    !(proc.is_dir() && proc.join(pid).exists())
}

/// Remove staged and temporary files of interrupted runs from `dir`.
pub fn clean_orphans(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if is_orphan(&name) && e.file_type().is_ok_and(|t| t.is_file()) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

fn apply(journal_path: &Path, j: &Journal) -> Result<(), OutputError> {
    for (k, (staged, target)) in j.moves.iter().enumerate() {
        failpoint("commit", k);
        if staged.exists() {
            std::fs::rename(staged, target).map_err(io_err(target))?;
        }
    }
    for stale in &j.remove {
        match std::fs::remove_file(stale) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(io_err(stale)(e)),
            _ => {}
        }
    }
    let manifest = serde_json::to_vec_pretty(&Manifest {
        files: j.files.clone(),
    })
    .expect("manifest serialises");
    crate::io::write_output(&j.manifest, &manifest, true)?;
    std::fs::remove_file(journal_path).map_err(io_err(journal_path))?;
    Ok(())
}

/// Complete a commit that a kill interrupted (roll forward from the journal in
/// `anchor`), then remove orphans of interrupted runs from `anchor`.
pub fn recover(anchor: &Path) -> Result<(), OutputError> {
    let journal_path = anchor.join(JOURNAL);
    if let Ok(bytes) = crate::io::read_regular(&journal_path) {
        let j: Journal = serde_json::from_slice(&bytes).map_err(|e| OutputError::Io {
            path: journal_path.clone(),
            source: std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string()),
        })?;
        apply(&journal_path, &j)?;
        let mut dirs: Vec<&Path> = j.files.iter().filter_map(|p| p.parent()).collect();
        dirs.sort();
        dirs.dedup();
        for d in dirs {
            clean_orphans(d);
        }
    }
    clean_orphans(anchor);
    Ok(())
}

/// Why a set of outputs was not written (nothing was).
#[derive(Debug, thiserror::Error)]
pub enum CommitError {
    /// Results from other inputs exist and `force` was not given.
    #[error("these results exist from different inputs or options and would be replaced or removed: {}; rerun with --force (nothing was written)", .0.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "))]
    WouldReplace(Vec<PathBuf>),
    /// Something other than a file is where an output goes.
    #[error("{}: a folder or other non-file is in the way of an output (nothing was written)", .0.display())]
    InTheWay(PathBuf),
    /// The filesystem refused.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Write `files` all or none. `anchor` holds the journal and `manifest_name`
/// the list of files this command wrote last time (stale ones are removed).
pub fn commit_all(
    files: &[(PathBuf, Vec<u8>)],
    force: bool,
    anchor: &Path,
    manifest_name: &str,
) -> Result<(), CommitError> {
    // 1. Check every target before anything is written.
    for (p, _) in files {
        let mut dir = p.parent();
        while let Some(d) = dir.filter(|d| !d.as_os_str().is_empty()) {
            if d.exists() && !d.is_dir() {
                return Err(CommitError::InTheWay(d.to_path_buf()));
            }
            dir = d.parent();
        }
        if p.exists() && !p.is_file() {
            return Err(CommitError::InTheWay(p.clone()));
        }
    }
    std::fs::create_dir_all(anchor).map_err(io_err(anchor))?;
    recover(anchor)?;
    let anchor = anchor.canonicalize().map_err(io_err(anchor))?;
    let manifest = anchor.join(manifest_name);
    let mut targets = vec![];
    for (p, _) in files {
        targets.push(absolute(p)?);
    }
    let previous: Vec<PathBuf> = crate::io::read_regular(&manifest)
        .ok()
        .and_then(|b| serde_json::from_slice::<Manifest>(&b).ok())
        .map(|m| m.files)
        .unwrap_or_default();
    let stale: Vec<PathBuf> = previous
        .into_iter()
        .filter(|p| !targets.contains(p) && p.is_file())
        .collect();
    let changed: Vec<usize> = (0..files.len())
        .filter(|&i| std::fs::read(&targets[i]).map_or(true, |old| old != files[i].1))
        .collect();
    if !force {
        let mut refused: Vec<PathBuf> = changed
            .iter()
            .filter(|&&i| targets[i].exists())
            .map(|&i| files[i].0.clone())
            .collect();
        refused.extend(stale.iter().cloned());
        if !refused.is_empty() {
            return Err(CommitError::WouldReplace(refused));
        }
    }

    // 2. Stage.
    let pid = std::process::id();
    let mut moves = vec![];
    for (k, &i) in changed.iter().enumerate() {
        failpoint("stage", k);
        let target = &targets[i];
        let name = target.file_name().unwrap_or_default().to_string_lossy();
        let staged = target.with_file_name(format!(".{name}.stage-{pid}"));
        if let Err(e) = write_synced(&staged, &files[i].1) {
            let _ = std::fs::remove_file(&staged);
            for (s, _) in &moves {
                let _ = std::fs::remove_file(s);
            }
            return Err(io_err(target)(e).into());
        }
        moves.push((staged, target.clone()));
    }

    // 3. The journal's rename is the commit point.
    let journal = Journal {
        moves,
        remove: stale,
        manifest,
        files: targets,
    };
    let journal_path = anchor.join(JOURNAL);
    let bytes = serde_json::to_vec_pretty(&journal).expect("journal serialises");
    let tmp = anchor.join(format!(".springid-commit.json.tmp-{pid}"));
    write_synced(&tmp, &bytes).map_err(io_err(&tmp))?;
    std::fs::rename(&tmp, &journal_path).map_err(io_err(&journal_path))?;

    // 4. Apply, then remove what interrupted runs left in the target folders.
    apply(&journal_path, &journal)?;
    let mut dirs: Vec<&Path> = journal.files.iter().filter_map(|p| p.parent()).collect();
    dirs.sort();
    dirs.dedup();
    for d in dirs {
        clean_orphans(d);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orphans_are_files_of_processes_that_are_gone() {
        assert!(is_orphan(".design.json.stage-4000000000"));
        assert!(is_orphan(".x.png.tmp-4000000000"));
        assert!(!is_orphan(&format!(".x.png.tmp-{}", std::process::id())));
        assert!(!is_orphan("design.json"));
        assert!(!is_orphan(".x.stage-"));
    }

    #[test]
    fn a_replaced_result_loses_its_stale_files_and_refuses_without_force() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("out/a.json");
        let b = dir.path().join("out/b.png");
        let anchor = dir.path().join("out");
        commit_all(
            &[(a.clone(), b"1".to_vec()), (b.clone(), b"2".to_vec())],
            false,
            &anchor,
            ".m.json",
        )
        .unwrap();
        // Same bytes: nothing to replace, no force needed.
        commit_all(
            &[(a.clone(), b"1".to_vec()), (b.clone(), b"2".to_vec())],
            false,
            &anchor,
            ".m.json",
        )
        .unwrap();
        // b would be removed: refused without force, nothing changes.
        let err = commit_all(&[(a.clone(), b"1".to_vec())], false, &anchor, ".m.json");
        assert!(matches!(err, Err(CommitError::WouldReplace(_))));
        assert!(b.exists());
        commit_all(&[(a.clone(), b"3".to_vec())], true, &anchor, ".m.json").unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"3");
        assert!(!b.exists());
        // A folder in the way: refused before anything is written.
        std::fs::create_dir_all(&b).unwrap();
        let err = commit_all(
            &[(a.clone(), b"4".to_vec()), (b.clone(), b"5".to_vec())],
            true,
            &anchor,
            ".m.json",
        );
        assert!(matches!(err, Err(CommitError::InTheWay(_))));
        assert_eq!(std::fs::read(&a).unwrap(), b"3");
    }
}
