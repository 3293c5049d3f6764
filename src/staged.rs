//! All-or-none output of a command's files.
//!
//! Two ways, both with the same checks first (a folder in the way, a result
//! from other inputs without `--force`: a refusal writes nothing) and a
//! manifest of the files each command wrote, so a replaced result loses the
//! files it no longer has (figures of removed runs).
//!
//! **Whole folders** ([`commit_dirs`], used by `investigate`): each output
//! folder (`fits/<dataset>`, `reports/<dataset>`) is built complete beside
//! itself (`.<name>.stage-<pid>`: the new files, plus hard links to every file
//! of other commands already there) under a journal beside the first folder
//! (phase `staging`: a kill rolls back); the journal's atomic rewrite to
//! `committed` is the commit point (a kill rolls forward); each staged folder
//! is exchanged with the live one in one system call (`renameat2` with
//! `RENAME_EXCHANGE` on Linux; elsewhere two renames). A reader of one folder
//! sees its previous files or its new ones, never a mix, at every moment. The
//! one moment two folders disagree is between their two exchanges; a kill
//! there leaves the journal, and every springid command that reads or writes
//! these folders completes it first ([`recover`]).
//!
//! **Single files** ([`commit_all`], for outputs beside a user's own files,
//! where swapping the folder would be wrong): stage every file beside its
//! target, write a journal in the anchor folder, rename the files into place,
//! remove the stale ones. A kill before the journal leaves the previous
//! outputs; a kill after it is rolled forward by the next command writing to
//! the same anchor.
//!
//! **Only its own files.** Every folder written into keeps its own manifest,
//! naming its files relative to itself, so a copied project's rerun never
//! reaches the original. Journals name files relative to their folder and
//! each folder by its identity, and are sealed for the folder they lie in
//! ([`names`]): a journal springid did not write there is set aside, never
//! acted on, and no name that leaves its folder is ever removed or replaced.

mod names;
mod swap;

pub use swap::commit_dirs;

use crate::io::OutputError;
use names::FolderId;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Journal file name (in the anchor folder).
pub const JOURNAL: &str = ".springid-commit.json";

/// Environment variable of the test-only fail point: `stage:N` aborts the
/// process after N staged files, `commit:N` after N renames or folder
/// exchanges (as a kill would).
pub const FAILPOINT_ENV: &str = "SPRINGID_FAILPOINT";

/// A name in a journal: the folder (index into the journal's folders) and
/// the name relative to it.
type Named = (usize, PathBuf);

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Journal {
    /// The folders written into, by identity; the first is the anchor, where
    /// the journal lies.
    folders: Vec<FolderId>,
    /// (folder, staged name, target name).
    moves: Vec<(usize, PathBuf, PathBuf)>,
    /// Files of the replaced result that the new one does not have.
    remove: Vec<Named>,
    /// The manifest's file name (in every folder) and the new result's files.
    manifest: String,
    files: Vec<Named>,
}

#[derive(Debug, Serialize, Deserialize)]
struct Manifest {
    /// Names relative to the manifest's folder (absolute paths in manifests
    /// written before names were relative).
    files: Vec<PathBuf>,
}

impl Manifest {
    /// The manifest bytes of folder `folder`: its files among `files`.
    fn of(files: &[Named], folder: usize) -> Vec<u8> {
        let files = files
            .iter()
            .filter(|(i, _)| *i == folder)
            .map(|(_, rel)| rel.clone())
            .collect();
        serde_json::to_vec_pretty(&Manifest { files }).expect("manifest serialises")
    }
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
    let dir = crate::io::folder_of(path);
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let dir = dir.canonicalize().map_err(io_err(dir))?;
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
    let pid = [".stage-", ".tmp-", ".old-"]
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

fn warn_outside(journal_path: &Path, name: &Path) {
    eprintln!(
        "springid: warning: {}: {} leaves its folder; not acted on",
        journal_path.display(),
        name.display()
    );
}

/// Carry out a trusted journal: in each folder that is still the one it
/// names, the moves, the removals and the new manifest; then remove it.
fn apply(journal_path: &Path, j: &Journal) -> Result<(), OutputError> {
    let holds: Vec<bool> = j.folders.iter().map(FolderId::holds).collect();
    for (f, _) in j.folders.iter().zip(&holds).filter(|(_, h)| !**h) {
        eprintln!(
            "springid: warning: {}: {} is not the folder this commit was made in; left as it is",
            journal_path.display(),
            f.path.display()
        );
    }
    let at = |i: usize, rel: &Path| -> Option<PathBuf> {
        let p = names::inside(&j.folders.get(i)?.path, rel);
        if p.is_none() {
            warn_outside(journal_path, rel);
        }
        p.filter(|_| holds[i])
    };
    for (k, (i, staged, target)) in j.moves.iter().enumerate() {
        failpoint("commit", k);
        if let (Some(staged), Some(target)) = (at(*i, staged), at(*i, target)) {
            if staged.exists() {
                std::fs::rename(&staged, &target).map_err(io_err(&target))?;
            }
        }
    }
    for (i, stale) in &j.remove {
        let Some(stale) = at(*i, stale) else {
            continue;
        };
        match std::fs::remove_file(&stale) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(io_err(&stale)(e)),
            _ => {}
        }
    }
    if names::is_component(&j.manifest) {
        for (i, f) in j.folders.iter().enumerate().filter(|(i, _)| holds[*i]) {
            let bytes = Manifest::of(&j.files, i);
            crate::io::write_output(&f.path.join(&j.manifest), &bytes, true)?;
        }
    }
    std::fs::remove_file(journal_path).map_err(io_err(journal_path))?;
    for (f, _) in j.folders.iter().zip(&holds).filter(|(_, h)| **h) {
        clean_orphans(&f.path);
    }
    Ok(())
}

/// Complete a commit that a kill interrupted (roll forward from the journal of
/// `anchor`, whether a folder swap or single files), then remove orphans of
/// interrupted runs from `anchor`. Every command that reads or writes an
/// output folder calls this first, so it never sees a half-finished commit.
/// A journal springid did not write for this folder (copied with a project,
/// written by hand) is set aside with a warning and not acted on.
pub fn recover(anchor: &Path) -> Result<(), OutputError> {
    swap::recover_swap(anchor)?;
    let journal_path = anchor.join(JOURNAL);
    if let Ok(bytes) = crate::io::read_regular(&journal_path) {
        match names::unseal::<Journal>(&bytes, anchor) {
            Ok(j) => apply(&journal_path, &j)?,
            Err(why) => names::set_aside(&journal_path, &why),
        }
    }
    clean_orphans(anchor);
    swap::clean_orphan_trees(anchor);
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

/// Write `files` all or none. `anchor` holds the journal; every folder the
/// files go to holds a manifest `manifest_name` of the files this command
/// wrote there last time (stale ones are removed).
pub fn commit_all(
    files: &[(PathBuf, Vec<u8>)],
    force: bool,
    anchor: &Path,
    manifest_name: &str,
) -> Result<(), CommitError> {
    // 1. Check every target before anything is written.
    check_targets(files)?;
    // A bare file's folder is the empty path: the current folder.
    let anchor = if anchor.as_os_str().is_empty() {
        Path::new(".")
    } else {
        anchor
    };
    std::fs::create_dir_all(anchor).map_err(io_err(anchor))?;
    recover(anchor)?;
    let anchor = anchor.canonicalize().map_err(io_err(anchor))?;
    // The folders: the anchor (files under it by their path from it), then
    // the folder of each file elsewhere.
    let mut folders = vec![anchor.clone()];
    let mut placed = vec![];
    for (p, _) in files {
        let t = absolute(p)?;
        if let Ok(rel) = t.strip_prefix(&anchor) {
            placed.push((0, rel.to_path_buf()));
            continue;
        }
        let dir = crate::io::folder_of(&t).to_path_buf();
        let i = folders.iter().position(|f| *f == dir).unwrap_or_else(|| {
            folders.push(dir);
            folders.len() - 1
        });
        placed.push((i, PathBuf::from(t.file_name().unwrap_or_default())));
    }
    let Plan {
        targets,
        stale,
        changed,
        ..
    } = plan(files, placed, force, &folders, manifest_name)?;

    // 2. Stage.
    let pid = std::process::id();
    let mut moves = vec![];
    let unstage = |moves: &[(usize, PathBuf, PathBuf)]| {
        for (i, s, _) in moves {
            let _ = std::fs::remove_file(folders[*i].join(s));
        }
    };
    for (k, &n) in changed.iter().enumerate() {
        failpoint("stage", k);
        let (i, rel) = &targets[n];
        let name = rel.file_name().unwrap_or_default().to_string_lossy();
        let staged = rel.with_file_name(format!(".{name}.stage-{pid}"));
        if let Err(e) = write_synced(&folders[*i].join(&staged), &files[n].1) {
            let _ = std::fs::remove_file(folders[*i].join(&staged));
            unstage(&moves);
            return Err(io_err(&files[n].0)(e).into());
        }
        moves.push((*i, staged, rel.clone()));
    }

    // 3. The journal's rename is the commit point.
    let ids = folders
        .iter()
        .map(|f| FolderId::of(f).map_err(io_err(f)))
        .collect::<Result<Vec<_>, _>>();
    let journal = ids.map(|folders| Journal {
        folders,
        moves,
        remove: stale,
        manifest: manifest_name.to_string(),
        files: targets,
    });
    let journal_path = anchor.join(JOURNAL);
    let tmp = anchor.join(format!(".springid-commit.json.tmp-{pid}"));
    let written = journal.and_then(|j| {
        let bytes = names::seal(&j, &anchor).map_err(io_err(&anchor))?;
        write_synced(&tmp, &bytes).map_err(io_err(&tmp))?;
        std::fs::rename(&tmp, &journal_path).map_err(io_err(&journal_path))?;
        Ok(j)
    });
    let journal = match written {
        Ok(j) => j,
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            return Err(e.into());
        }
    };

    // 4. Apply (then remove what interrupted runs left in the folders).
    apply(&journal_path, &journal)?;
    Ok(())
}

/// Checks, stale files and what changed, shared by both ways of committing.
/// Names are (folder index, name relative to that folder).
struct Plan {
    /// The files of the result being replaced (its manifests).
    previous: Vec<Named>,
    targets: Vec<Named>,
    stale: Vec<Named>,
    changed: Vec<usize>,
}

fn check_targets(files: &[(PathBuf, Vec<u8>)]) -> Result<(), CommitError> {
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
    Ok(())
}

/// The files this command wrote last time, from each folder's manifest:
/// relative names that stay in their folder, and (older manifests) absolute
/// paths that lie in one of `folders`. Any other entry is not this result's
/// and is left alone, with a warning.
fn previous_files(folders: &[PathBuf], manifest_name: &str) -> Vec<Named> {
    let mut out: Vec<Named> = vec![];
    for (i, f) in folders.iter().enumerate() {
        let path = f.join(manifest_name);
        let Some(m) = crate::io::read_regular(&path)
            .ok()
            .and_then(|b| serde_json::from_slice::<Manifest>(&b).ok())
        else {
            continue;
        };
        let mut foreign = 0;
        for entry in &m.files {
            let at = if entry.is_absolute() {
                folders
                    .iter()
                    .enumerate()
                    .find_map(|(j, g)| names::manifest_entry(g, entry).map(|rel| (j, rel)))
            } else {
                names::manifest_entry(f, entry).map(|rel| (i, rel))
            };
            match at {
                Some(n) if !out.contains(&n) => out.push(n),
                Some(_) => {}
                None => foreign += 1,
            }
        }
        if foreign > 0 {
            eprintln!(
                "springid: warning: {}: {foreign} name(s) outside this folder (a copied \
                 project, or not written by springid) left alone",
                path.display()
            );
        }
    }
    out
}

fn plan(
    files: &[(PathBuf, Vec<u8>)],
    targets: Vec<Named>,
    force: bool,
    folders: &[PathBuf],
    manifest_name: &str,
) -> Result<Plan, CommitError> {
    let full = |(i, rel): &Named| folders[*i].join(rel);
    let previous = previous_files(folders, manifest_name);
    let stale: Vec<Named> = previous
        .iter()
        .filter(|n| !targets.contains(n) && full(n).is_file())
        .cloned()
        .collect();
    let changed: Vec<usize> = (0..files.len())
        .filter(|&i| std::fs::read(full(&targets[i])).map_or(true, |old| old != files[i].1))
        .collect();
    if !force {
        let mut refused: Vec<PathBuf> = changed
            .iter()
            .filter(|&&i| full(&targets[i]).exists())
            .map(|&i| files[i].0.clone())
            .collect();
        refused.extend(stale.iter().map(full));
        if !refused.is_empty() {
            return Err(CommitError::WouldReplace(refused));
        }
    }
    Ok(Plan {
        previous,
        targets,
        stale,
        changed,
    })
}

fn anchor_tmp(journal_path: &Path, pid: u32) -> PathBuf {
    let name = journal_path
        .file_name()
        .unwrap_or_default()
        .to_string_lossy();
    journal_path.with_file_name(format!("{name}.tmp-{pid}"))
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

    /// Even a journal springid sealed for its folder acts only on names
    /// inside it: not `..`, not an absolute path, not through a symlink out.
    #[test]
    fn a_sealed_journal_never_reaches_outside_its_folder() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().canonicalize().unwrap();
        let anchor = root.join("fits/ds");
        std::fs::create_dir_all(&anchor).unwrap();
        std::fs::create_dir_all(root.join("outside")).unwrap();
        std::fs::write(root.join("victim.txt"), b"v").unwrap();
        std::fs::write(root.join("outside/victim2.txt"), b"w").unwrap();
        std::os::unix::fs::symlink(root.join("outside"), anchor.join("link")).unwrap();
        std::fs::write(anchor.join("old.json"), b"stale").unwrap();
        std::fs::write(anchor.join(".new.json.stage-1"), b"new").unwrap();
        let j = Journal {
            folders: vec![FolderId::of(&anchor).unwrap()],
            moves: vec![
                (0, ".new.json.stage-1".into(), "../../victim.txt".into()),
                (0, ".new.json.stage-1".into(), "link/victim2.txt".into()),
                (0, ".new.json.stage-1".into(), "new.json".into()),
            ],
            remove: vec![
                (0, "../../victim.txt".into()),
                (0, root.join("victim.txt")),
                (0, "link/victim2.txt".into()),
                (0, "old.json".into()),
            ],
            manifest: ".m.json".into(),
            files: vec![(0, "new.json".into())],
        };
        std::fs::write(anchor.join(JOURNAL), names::seal(&j, &anchor).unwrap()).unwrap();
        recover(&anchor).unwrap();
        assert_eq!(std::fs::read(root.join("victim.txt")).unwrap(), b"v");
        assert_eq!(
            std::fs::read(root.join("outside/victim2.txt")).unwrap(),
            b"w"
        );
        // What lies inside is carried out.
        assert_eq!(std::fs::read(anchor.join("new.json")).unwrap(), b"new");
        assert!(!anchor.join("old.json").exists());
        assert!(!anchor.join(JOURNAL).exists());
        let m: Manifest =
            serde_json::from_slice(&std::fs::read(anchor.join(".m.json")).unwrap()).unwrap();
        assert_eq!(m.files, vec![PathBuf::from("new.json")]);
    }

    /// A genuine journal copied with its folder is set aside in the copy.
    #[test]
    fn a_journal_copied_to_another_folder_is_set_aside() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a"), dir.path().join("b"));
        std::fs::create_dir_all(&a).unwrap();
        std::fs::create_dir_all(&b).unwrap();
        std::fs::write(b.join("keep.json"), b"k").unwrap();
        let j = Journal {
            folders: vec![FolderId::of(&a).unwrap()],
            moves: vec![],
            remove: vec![(0, "keep.json".into())],
            manifest: ".m.json".into(),
            files: vec![],
        };
        std::fs::write(b.join(JOURNAL), names::seal(&j, &a).unwrap()).unwrap();
        recover(&b).unwrap();
        assert_eq!(std::fs::read(b.join("keep.json")).unwrap(), b"k");
        assert!(!b.join(JOURNAL).exists());
        assert!(b.join(format!("{JOURNAL}.untrusted")).is_file());
        assert!(!b.join(".m.json").exists());
    }
}
