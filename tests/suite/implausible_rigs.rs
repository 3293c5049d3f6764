//! A rig that cannot hang as described is refused where it enters, by
//! `check` and by the fitting commands alike (exit 2, naming the file and the
//! value): a pre-tension above the bob's weight (negative static stretch), a
//! pull test whose forces are in grams.

use crate::common::{root, springid, stderr_bad_input};
use std::path::Path;

/// datasets/craig-2017 (rig, pull test, free-1) in `dir`, with `edit`
/// applied to (file name, text) of rig.toml and pull-test.csv.
fn craig_copy(dir: &Path, edit: impl Fn(&str, String) -> String) {
    let craig = root().join("datasets/craig-2017");
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    for f in [
        "rig.toml",
        "pull-test.csv",
        "sensor-angle.csv",
        "sensor-stretch.csv",
    ] {
        let text = std::fs::read_to_string(craig.join(f)).unwrap();
        let edited = edit(f, text.clone());
        std::fs::write(dir.join(f), edited).unwrap();
    }
    for f in ["runs/free-1.csv", "runs/free-1.toml"] {
        std::fs::copy(craig.join(f), dir.join(f)).unwrap();
    }
}

fn refused_by_check_and_fit(dir: &Path, words: &[&str]) {
    let d = dir.display().to_string();
    for args in [
        vec!["check", d.as_str()],
        vec!["fit", d.as_str(), "--fits-dir", "fits-out"],
    ] {
        let err = stderr_bad_input(&springid(dir, &args));
        for w in words {
            assert!(err.contains(w), "{args:?}: '{err}' lacks '{w}'");
        }
    }
    assert!(
        !dir.join("fits-out").exists(),
        "a refused fit wrote results"
    );
}

#[test]
fn a_pretension_above_the_weight_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    craig_copy(tmp.path(), |f, t| {
        if f == "rig.toml" {
            let e = t.replace("pretension_N = 5.71", "pretension_N = 500.0");
            assert_ne!(e, t);
            e
        } else {
            t
        }
    });
    refused_by_check_and_fit(
        tmp.path(),
        &[
            "rig.toml",
            "pretension_N",
            "500 N",
            "static stretch",
            "not positive",
        ],
    );
}

#[test]
fn a_pull_test_in_grams_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    // Forces written as grams-force (1 N = 101.97 g).
    craig_copy(tmp.path(), |f, t| {
        if f != "pull-test.csv" {
            return t;
        }
        t.lines()
            .map(|l| match l.split_once(',') {
                Some((force, rest)) if force.parse::<f64>().is_ok() => {
                    format!("{:.1},{rest}", force.parse::<f64>().unwrap() * 101.97)
                }
                _ => l.to_string(),
            })
            .collect::<Vec<_>>()
            .join("\n")
            + "\n"
    });
    refused_by_check_and_fit(tmp.path(), &["pull-test.csv", "force_N", "grams"]);
}

/// The shipped datasets still pass: the checks are physical, not tuned.
#[test]
fn the_shipped_rigs_hang() {
    for ds in ["craig-2017", "video-rig"] {
        let d = root().join("datasets").join(ds).display().to_string();
        let out = springid(&root(), &["check", &d]);
        assert!(
            out.status.success(),
            "{ds}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// datasets/video-rig in `dir` with its camera track's positions scaled.
fn video_scaled(dir: &Path, scale: f64) {
    let vr = root().join("datasets/video-rig");
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    for f in ["rig.toml", "pull-test.csv", "runs/free-1.toml"] {
        std::fs::copy(vr.join(f), dir.join(f)).unwrap();
    }
    let text = std::fs::read_to_string(vr.join("runs/free-1.csv")).unwrap();
    let scaled: Vec<String> = text
        .lines()
        .map(|l| {
            let cols: Vec<&str> = l.split(',').collect();
            match cols[..] {
                [t, x, y] if t.parse::<f64>().is_ok() => format!(
                    "{t},{:.6},{:.6}",
                    x.parse::<f64>().unwrap() * scale,
                    y.parse::<f64>().unwrap() * scale
                ),
                _ => l.to_string(),
            }
        })
        .collect();
    std::fs::write(dir.join("runs/free-1.csv"), scaled.join("\n") + "\n").unwrap();
}

/// A camera track whose scale disagrees with the rig's lengths (a track in
/// cm read as metres, one in metres imported as mm) is refused by `check`
/// and `fit`, naming the unit.
#[test]
fn a_camera_track_in_the_wrong_unit_is_refused_naming_the_unit() {
    for (scale, words) in [
        (
            100.0,
            &["free-1.csv", "farther than the spring can reach", "cm"][..],
        ),
        (
            1e-3,
            &["free-1.csv", "closer than the spring can be", "--units mm"][..],
        ),
    ] {
        let tmp = tempfile::tempdir().unwrap();
        video_scaled(tmp.path(), scale);
        refused_by_check_and_fit(tmp.path(), words);
    }
    // The same track at its own scale loads.
    let tmp = tempfile::tempdir().unwrap();
    video_scaled(tmp.path(), 1.0);
    let d = tmp.path().display().to_string();
    let out = springid(tmp.path(), &["check", &d]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
