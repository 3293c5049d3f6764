//! springid touches only its own files: a rerun in a copied project never
//! reaches the original's files, and a journal springid did not write in a
//! folder (copied with the project, crafted, naming files outside the folder
//! or through a symlink) is never acted on.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const CRAIG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/craig-2017");

fn run(cwd: &Path, args: &[&str], failpoint: Option<&str>) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_springid"));
    cmd.args(args).current_dir(cwd);
    if let Some(fp) = failpoint {
        cmd.env(springid::staged::FAILPOINT_ENV, fp);
    }
    cmd.output().expect("springid runs")
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "exit {:?}\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A project folder with a dataset `ds`: the craig-2017 rig, its pull test
/// and its bounce-decay run.
fn project(root: &Path) {
    std::fs::create_dir_all(root.join("ds/runs")).unwrap();
    for f in [
        "rig.toml",
        "pull-test.csv",
        "sensor-angle.csv",
        "sensor-stretch.csv",
    ] {
        std::fs::copy(Path::new(CRAIG).join(f), root.join("ds").join(f)).unwrap();
    }
    for ext in ["csv", "toml"] {
        let f = format!("runs/bounce-decay.{ext}");
        std::fs::copy(Path::new(CRAIG).join(&f), root.join("ds").join(&f)).unwrap();
    }
}

/// Every file under `root` (hidden ones too, symlinks by their target) with
/// the SHA-256 of its bytes.
fn snapshot(root: &Path) -> Vec<(PathBuf, String)> {
    use sha2::{Digest, Sha256};
    let hash = |b: &[u8]| format!("{:x}", Sha256::digest(b));
    let mut out = vec![];
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let (p, t) = (e.path(), e.file_type().unwrap());
            let rel = p.strip_prefix(root).unwrap().to_path_buf();
            if t.is_symlink() {
                let target = std::fs::read_link(&p).unwrap();
                out.push((rel, format!("-> {}", target.display())));
            } else if t.is_dir() {
                stack.push(p);
            } else {
                out.push((rel, hash(&std::fs::read(&p).unwrap())));
            }
        }
    }
    out.sort();
    out
}

fn cp_r(from: &Path, to: &Path) {
    let st = Command::new("cp")
        .arg("-r")
        .arg(from)
        .arg(to)
        .status()
        .unwrap();
    assert!(st.success());
}

const CALIBRATE: &[&str] = &["calibrate", "ds", "--force"];
const DECAY: &[&str] = &["decay", "ds/runs/bounce-decay", "--force"];

#[test]
fn a_rerun_in_a_copied_project_leaves_the_original_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("A"), tmp.path().join("B"));
    project(&a);
    ok(&run(&a, &CALIBRATE[..2], None));
    ok(&run(&a, &DECAY[..2], None));
    let before = snapshot(&a);
    for dir in ["fits/ds", "reports/ds"] {
        assert!(
            before.iter().filter(|(p, _)| p.starts_with(dir)).count() >= 3,
            "{dir}: {before:?}"
        );
    }
    cp_r(&a, &b);
    ok(&run(&b, CALIBRATE, None));
    ok(&run(&b, DECAY, None));
    assert_eq!(snapshot(&a), before, "B's rerun changed A");
    // B has its own results, the same bytes as A's (same inputs).
    let visible = |s: Vec<(PathBuf, String)>| -> Vec<(PathBuf, String)> {
        s.into_iter()
            .filter(|(p, _)| !p.file_name().unwrap().to_string_lossy().starts_with('.'))
            .collect()
    };
    assert_eq!(visible(snapshot(&b)), visible(before.clone()));

    // A commit killed after its commit point in A, then the project copied:
    // the journal in B is A's, and B's next run does not complete it (in A
    // or anywhere); A's own next run does.
    let pull = a.join("ds/pull-test.csv");
    let text = std::fs::read_to_string(&pull).unwrap();
    let shorter: Vec<&str> = text.lines().collect();
    std::fs::write(&pull, shorter[..shorter.len() - 1].join("\n") + "\n").unwrap();
    let killed = run(&a, CALIBRATE, Some("commit:0"));
    assert!(!killed.status.success());
    assert!(a.join("fits/ds").join(springid::staged::JOURNAL).exists());
    let killed_a = snapshot(&a);
    let c = tmp.path().join("C");
    cp_r(&a, &c);
    let warned = ok(&run(&c, CALIBRATE, None));
    assert!(warned.contains("not recovered from"), "{warned}");
    assert_eq!(snapshot(&a), killed_a, "C's run completed A's commit");
    ok(&run(&a, CALIBRATE, None));
    assert!(!a.join("fits/ds").join(springid::staged::JOURNAL).exists());
    let calibration = |p: &Path| std::fs::read(p.join("fits/ds/calibration.json")).unwrap();
    assert_eq!(calibration(&a), calibration(&c));
    let hash_of = |s: &[(PathBuf, String)]| {
        s.iter()
            .find(|(p, _)| p.ends_with("fits/ds/calibration.json"))
            .map(|(_, h)| h.clone())
    };
    assert_ne!(hash_of(&snapshot(&a)), hash_of(&before));
}

#[test]
fn a_crafted_journal_naming_files_outside_its_folder_is_not_acted_on() {
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().canonicalize().unwrap();
    project(&p);
    let fits = p.join("fits/ds");
    std::fs::create_dir_all(&fits).unwrap();
    std::fs::create_dir_all(p.join("outside")).unwrap();
    std::fs::create_dir_all(p.join("precious")).unwrap();
    std::fs::write(p.join("victim.txt"), b"mine").unwrap();
    std::fs::write(p.join("outside/victim2.txt"), b"mine too").unwrap();
    std::fs::write(p.join("precious/thesis.tex"), b"years of work").unwrap();
    // A symlink in the folder to a folder outside it.
    std::os::unix::fs::symlink(p.join("outside"), fits.join("link")).unwrap();
    // The journal shape springid wrote before names were relative, naming
    // files outside (directly and through the symlink).
    let journal = serde_json::json!({
        "moves": [],
        "remove": [p.join("victim.txt"), fits.join("link/victim2.txt")],
        "manifest": fits.join(".springid-manifest-calibration.json"),
        "files": [],
    });
    std::fs::write(
        fits.join(springid::staged::JOURNAL),
        serde_json::to_vec(&journal).unwrap(),
    )
    .unwrap();
    // A folder-swap journal beside the folder, "staging" by a process that
    // is gone: recovering it would remove the staged folder it names.
    let swap = serde_json::json!({
        "phase": "staging",
        "replaced": [],
        "pid": 4_000_000_000u32,
        "swaps": [[p.join("precious"), fits.clone()]],
        "marker": ".springid-generation.tmp-4000000000",
    });
    std::fs::write(
        p.join("fits/.ds.springid-commit.json"),
        serde_json::to_vec(&swap).unwrap(),
    )
    .unwrap();
    let warned = ok(&run(&p, &CALIBRATE[..2], None));
    assert_eq!(std::fs::read(p.join("victim.txt")).unwrap(), b"mine");
    assert_eq!(
        std::fs::read(p.join("outside/victim2.txt")).unwrap(),
        b"mine too"
    );
    assert_eq!(
        std::fs::read(p.join("precious/thesis.tex")).unwrap(),
        b"years of work"
    );
    assert!(fits.join("calibration.json").is_file());
    assert!(warned.contains("not recovered from"), "{warned}");

    // The same, in the shape springid writes now, with relative names that
    // leave the folder and a seal springid did not make.
    let journal = serde_json::json!({
        "body": {
            "folders": [{"path": fits, "dev": 0, "ino": 0}],
            "moves": [],
            "remove": [[0, "../../victim.txt"], [0, "link/victim2.txt"]],
            "manifest": ".springid-manifest-calibration.json",
            "files": [],
        },
        "seal": "0".repeat(64),
    });
    std::fs::write(
        fits.join(springid::staged::JOURNAL),
        serde_json::to_vec(&journal).unwrap(),
    )
    .unwrap();
    let warned = ok(&run(&p, CALIBRATE, None));
    assert_eq!(std::fs::read(p.join("victim.txt")).unwrap(), b"mine");
    assert_eq!(
        std::fs::read(p.join("outside/victim2.txt")).unwrap(),
        b"mine too"
    );
    assert!(warned.contains("did not write it"), "{warned}");
}
