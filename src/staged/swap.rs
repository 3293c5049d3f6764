//! Whole-folder commits ([`commit_dirs`]): each output folder built complete
//! beside itself and exchanged with the live one.
//!
//! The swap journal lies beside the first folder (in its parent) and names
//! every folder by its parent's identity and two plain names (the live and
//! the staged folder); the replaced result's files by names relative to
//! their folder. It is sealed for the folder it lies in (see [`super::names`]).

use super::names::{self, FolderId};
use super::{failpoint, io_err, is_orphan, write_synced, CommitError, Manifest, JOURNAL};
use crate::io::OutputError;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Where a folder swap stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum SwapPhase {
    /// The new generations are being staged: a kill rolls back (the staged
    /// folders are removed, the live ones were never touched).
    Staging,
    /// The commit point is passed: a kill rolls forward (the remaining
    /// exchanges are made).
    Committed,
    /// Every live folder holds its new generation: only the replaced
    /// generations and the markers are left to remove.
    Complete,
}

/// One folder of a swap: the folder that holds it, and its two names there.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Swap {
    parent: FolderId,
    live: String,
    staged: String,
}

impl Swap {
    fn live(&self) -> PathBuf {
        self.parent.path.join(&self.live)
    }
    fn staged(&self) -> PathBuf {
        self.parent.path.join(&self.staged)
    }
    fn old(&self, pid: &str) -> PathBuf {
        self.parent.path.join(format!(".{}.old-{pid}", self.live))
    }
}

/// Journal of a folder swap: the folders in order, the marker file that
/// names the new generation of each, the phase and the process that writes it.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SwapJournal {
    phase: SwapPhase,
    /// Files of the result being replaced (its manifests), by folder index
    /// and name relative to that folder: never carried over.
    replaced: Vec<(usize, PathBuf)>,
    pid: u32,
    swaps: Vec<Swap>,
    marker: String,
}

impl SwapJournal {
    /// Whether every name stays where it belongs (plain names; the marker
    /// one of springid's).
    fn names_are_plain(&self) -> bool {
        names::is_component(&self.marker)
            && self.marker.starts_with(".springid-generation")
            && self
                .swaps
                .iter()
                .all(|s| names::is_component(&s.live) && names::is_component(&s.staged))
            && self
                .replaced
                .iter()
                .all(|(i, rel)| *i < self.swaps.len() && names::is_plain(rel))
    }
}

fn process_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    let proc = Path::new("/proc");
    proc.is_dir() && proc.join(pid.to_string()).exists()
}

fn parent_of(root: &Path) -> &Path {
    match root.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Write the journal atomically (a temporary file, then a rename), sealed
/// for the folder it lies in.
fn write_journal(journal_path: &Path, j: &SwapJournal) -> Result<(), OutputError> {
    let dir = parent_of(journal_path);
    let bytes = names::seal(j, dir).map_err(io_err(dir))?;
    let tmp = super::anchor_tmp(journal_path, std::process::id());
    write_synced(&tmp, &bytes).map_err(io_err(&tmp))?;
    std::fs::rename(&tmp, journal_path).map_err(io_err(journal_path))
}

/// The swap journal of an output folder: `.<name>.springid-commit.json` beside
/// it (not inside, since the folder itself is exchanged).
fn swap_journal_path(root: &Path) -> Option<PathBuf> {
    let name = root.file_name()?.to_string_lossy().into_owned();
    Some(parent_of(root).join(format!(".{name}.springid-commit.json")))
}

/// Complete (or roll back) the folder swap of `root` that a kill
/// interrupted; a journal springid did not write there is set aside.
pub(super) fn recover_swap(root: &Path) -> Result<(), OutputError> {
    let Some(journal_path) = swap_journal_path(root) else {
        return Ok(());
    };
    let Ok(bytes) = crate::io::read_regular(&journal_path) else {
        return Ok(());
    };
    let j: SwapJournal = match names::unseal(&bytes, parent_of(&journal_path)) {
        Ok(j) => j,
        Err(why) => {
            names::set_aside(&journal_path, &why);
            return Ok(());
        }
    };
    if !j.names_are_plain() {
        names::set_aside(&journal_path, &names::Untrusted::Seal);
        return Ok(());
    }
    // A commit still running in another process is its own business.
    if !process_alive(j.pid) {
        finish_swaps(&journal_path, j)?;
    }
    Ok(())
}

/// Remove the staged or replaced copies of `root` that interrupted runs left
/// beside it (only `root`'s own: other folders' copies may belong to a
/// journal not yet completed).
pub(super) fn clean_orphan_trees(root: &Path) {
    let Some(name) = root.file_name() else {
        return;
    };
    let parent = parent_of(root);
    let prefix = format!(".{}.", name.to_string_lossy());
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for e in entries.flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = n.strip_prefix(&prefix) else {
            continue;
        };
        if !is_orphan(&n) {
            continue;
        }
        let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
        if is_dir && (rest.starts_with("stage-") || rest.starts_with("old-")) {
            let _ = std::fs::remove_dir_all(e.path());
        } else if !is_dir && rest.starts_with("springid-commit.json.tmp-") {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Exchange two folders in one system call, where the system has one.
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    rustix::fs::renameat_with(
        rustix::fs::CWD,
        a,
        rustix::fs::CWD,
        b,
        rustix::fs::RenameFlags::EXCHANGE,
    )
    .map_err(std::io::Error::from)
}

#[cfg(not(target_os = "linux"))]
fn exchange(_a: &Path, _b: &Path) -> std::io::Result<()> {
    Err(std::io::Error::new(
        std::io::ErrorKind::Unsupported,
        "no atomic folder exchange here",
    ))
}

/// Put the staged folder in place of the live one (the live one's content
/// ends under the staged name, or `.old-<pid>` where no exchange exists).
/// Idempotent: the marker inside says which folder is the new generation.
fn swap_in(s: &Swap, marker: &str, pid: &str) -> Result<(), OutputError> {
    let (staged, live) = (s.staged(), s.live());
    if live.join(marker).exists() || !staged.join(marker).exists() {
        return Ok(());
    }
    if !live.exists() {
        return std::fs::rename(&staged, &live).map_err(io_err(&live));
    }
    if exchange(&staged, &live).is_ok() {
        return Ok(());
    }
    let old = s.old(pid);
    std::fs::rename(&live, &old).map_err(io_err(&live))?;
    std::fs::rename(&staged, &live).map_err(io_err(&live))
}

/// Take a swap from whatever phase it is in to its end, and remove its
/// journal. A folder whose parent is no longer the one the journal names is
/// left alone.
fn finish_swaps(journal_path: &Path, mut j: SwapJournal) -> Result<(), OutputError> {
    let pid = j.marker.rsplit('-').next().unwrap_or("0").to_string();
    let holds: Vec<bool> = j.swaps.iter().map(|s| s.parent.holds()).collect();
    for (s, _) in j.swaps.iter().zip(&holds).filter(|(_, h)| !**h) {
        eprintln!(
            "springid: warning: {}: {} is not the folder this commit was made in; left as it is",
            journal_path.display(),
            s.parent.path.display()
        );
    }
    if j.phase == SwapPhase::Staging {
        for (s, _) in j.swaps.iter().zip(&holds).filter(|(_, h)| **h) {
            let _ = std::fs::remove_dir_all(s.staged());
        }
        return std::fs::remove_file(journal_path).map_err(io_err(journal_path));
    }
    if j.phase == SwapPhase::Committed {
        for (k, s) in j.swaps.iter().enumerate() {
            failpoint("commit", k);
            if holds[k] {
                swap_in(s, &j.marker, &pid)?;
            }
        }
        failpoint("commit", j.swaps.len());
        j.phase = SwapPhase::Complete;
        write_journal(journal_path, &j)?;
    }
    for (k, s) in j.swaps.iter().enumerate().filter(|(k, _)| holds[*k]) {
        let (staged, live) = (s.staged(), s.live());
        // A file another command wrote into the old folder while this one was
        // staging is moved over, not lost.
        if staged.is_dir() && live.join(&j.marker).exists() {
            let replaced: Vec<&Path> = j
                .replaced
                .iter()
                .filter(|(i, _)| *i == k)
                .map(|(_, rel)| rel.as_path())
                .collect();
            move_strays(&staged, &live, &replaced);
        }
        let _ = std::fs::remove_dir_all(&staged);
        let _ = std::fs::remove_dir_all(s.old(&pid));
        let _ = std::fs::remove_file(live.join(&j.marker));
    }
    std::fs::remove_file(journal_path).map_err(io_err(journal_path))
}

/// Files under `old` that `new` lacks (written by another command after the
/// hard links were made) are moved into `new`; the replaced result's own
/// files (`replaced`, relative names) are not strays.
fn move_strays(old: &Path, new: &Path, replaced: &[&Path]) {
    let _ = walk(old, &mut |rel, kind| {
        let dest = new.join(rel);
        if kind == EntryKind::File && !dest.exists() && !replaced.contains(&rel) {
            let name = rel.file_name().unwrap_or_default().to_string_lossy();
            if !name.starts_with(".springid-") && !is_orphan(&name) {
                if let Some(d) = dest.parent() {
                    let _ = std::fs::create_dir_all(d);
                }
                let _ = std::fs::rename(old.join(rel), &dest);
            }
        }
        Ok(())
    });
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum EntryKind {
    File,
    Dir,
    Link,
}

/// Every entry under `root` (folders before their content), by path relative to it.
fn walk(
    root: &Path,
    visit: &mut dyn FnMut(&Path, EntryKind) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let mut stack = vec![PathBuf::new()];
    while let Some(rel) = stack.pop() {
        let mut entries: Vec<_> = std::fs::read_dir(root.join(&rel))?.collect::<Result<_, _>>()?;
        entries.sort_by_key(|e| e.file_name());
        for e in entries {
            let t = e.file_type()?;
            let r = rel.join(e.file_name());
            if t.is_symlink() {
                visit(&r, EntryKind::Link)?;
            } else if t.is_dir() {
                visit(&r, EntryKind::Dir)?;
                stack.push(r);
            } else if t.is_file() {
                visit(&r, EntryKind::File)?;
            }
        }
    }
    Ok(())
}

/// Build the new generation of root `r` in `s`: hard links (copies where the
/// filesystem has none) to what other commands wrote there, never this
/// command's files (`ours`), its stale ones or its manifest.
fn link_others(r: &Path, s: &Path, skip: &[&Path], manifest: &Path) -> std::io::Result<()> {
    std::fs::create_dir(s)?;
    walk(r, &mut |rel, kind| {
        let name = rel.file_name().unwrap_or_default().to_string_lossy();
        if is_orphan(&name) || name == JOURNAL {
            return Ok(());
        }
        let (from, to) = (r.join(rel), s.join(rel));
        match kind {
            EntryKind::Dir => std::fs::create_dir_all(&to),
            EntryKind::Link => {
                #[cfg(unix)]
                {
                    std::os::unix::fs::symlink(std::fs::read_link(&from)?, &to)
                }
                #[cfg(not(unix))]
                {
                    std::fs::copy(&from, &to).map(|_| ())
                }
            }
            EntryKind::File if skip.contains(&rel) || rel == manifest => Ok(()),
            EntryKind::File => {
                std::fs::hard_link(&from, &to).or_else(|_| std::fs::copy(&from, &to).map(|_| ()))
            }
        }
    })
}

/// Write `files` all or none by whole folders: every file lies under one of
/// `roots` (folders this command's results own a part of, such as
/// `fits/<dataset>` and `reports/<dataset>`); each root holds the manifest
/// `manifest_name` of what this command wrote there last time. Files of other
/// commands in those folders are kept (hard links into the new generation).
pub fn commit_dirs(
    files: &[(PathBuf, Vec<u8>)],
    force: bool,
    roots: &[PathBuf],
    manifest_name: &str,
) -> Result<(), CommitError> {
    if roots.is_empty() {
        return Ok(());
    }
    super::check_targets(files)?;
    for r in roots {
        std::fs::create_dir_all(r).map_err(io_err(r))?;
        super::recover(r)?;
    }
    let roots: Vec<PathBuf> = roots
        .iter()
        .map(|r| r.canonicalize().map_err(io_err(r)))
        .collect::<Result<_, _>>()?;
    let mut placed: Vec<(usize, PathBuf)> = vec![];
    for (p, _) in files {
        let t = super::absolute(p)?;
        let at = roots
            .iter()
            .enumerate()
            .find_map(|(i, r)| t.strip_prefix(r).ok().map(|rel| (i, rel.to_path_buf())))
            .ok_or_else(|| CommitError::InTheWay(t.clone()))?;
        placed.push(at);
    }
    let plan = super::plan(files, placed, force, &roots, manifest_name)?;
    let manifest_rel = Path::new(manifest_name);

    // Stage: each root's new generation, complete, beside it, under a
    // journal that says so (a kill now rolls back).
    let pid = std::process::id();
    let marker = format!(".springid-generation.tmp-{pid}");
    let mut swaps = vec![];
    for r in &roots {
        let live = r.file_name().unwrap_or_default().to_string_lossy();
        swaps.push(Swap {
            parent: FolderId::of(parent_of(r)).map_err(io_err(r))?,
            staged: format!(".{live}.stage-{pid}"),
            live: live.into_owned(),
        });
    }
    let staged: Vec<PathBuf> = swaps.iter().map(Swap::staged).collect();
    let mut journal = SwapJournal {
        phase: SwapPhase::Staging,
        replaced: plan.previous.clone(),
        pid,
        swaps,
        marker: marker.clone(),
    };
    let journal_path = swap_journal_path(&roots[0]).expect("a root has a name");
    write_journal(&journal_path, &journal)?;
    let result = (|| -> Result<(), OutputError> {
        for (i, (r, s)) in roots.iter().zip(&staged).enumerate() {
            let _ = std::fs::remove_dir_all(s);
            let skip: Vec<&Path> = plan
                .targets
                .iter()
                .chain(&plan.stale)
                .filter(|(k, _)| *k == i)
                .map(|(_, rel)| rel.as_path())
                .collect();
            link_others(r, s, &skip, manifest_rel).map_err(io_err(r))?;
            write_synced(&s.join(&marker), b"").map_err(io_err(s))?;
        }
        for (k, ((i, rel), (_, bytes))) in plan.targets.iter().zip(files).enumerate() {
            failpoint("stage", k);
            let to = staged[*i].join(rel);
            if let Some(d) = to.parent() {
                std::fs::create_dir_all(d).map_err(io_err(d))?;
            }
            write_synced(&to, bytes).map_err(io_err(&to))?;
        }
        for (i, s) in staged.iter().enumerate() {
            let manifest = Manifest::of(&plan.targets, i);
            let to = s.join(manifest_rel);
            write_synced(&to, &manifest).map_err(io_err(&to))?;
        }
        Ok(())
    })();
    if let Err(e) = result {
        finish_swaps(&journal_path, journal)?;
        return Err(e.into());
    }

    // The journal's rename to the committed phase is the commit point.
    journal.phase = SwapPhase::Committed;
    write_journal(&journal_path, &journal)?;
    finish_swaps(&journal_path, journal)?;
    for r in &roots {
        clean_orphan_trees(r);
    }
    Ok(())
}
