//! Exit codes through the binary, for every command: 0 done, 1 no
//! trustworthy result, 2 bad input or usage; a refusal to replace results is
//! decided before any work.

use crate::common::{root, springid};
use std::time::Instant;

fn code(args: &[&str]) -> (i32, String) {
    let tmp = tempfile::tempdir().unwrap();
    let out = springid(tmp.path(), args);
    (
        out.status.code().expect("exited"),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn usage_errors_exit_2() {
    for args in [
        &["fit"][..],
        &["nosuch"],
        &["check"],
        &["decay", "--channel", "sideways", "x.csv"],
    ] {
        assert_eq!(code(args).0, 2, "{args:?}");
    }
}

#[test]
fn bad_input_exits_2_for_every_command() {
    let cases: &[&[&str]] = &[
        &["check", "/no/such/dataset"],
        &["calibrate", "/no/such/dataset"],
        &["calibrate-sensor", "/no/such/table.csv"],
        &["decay", "/no/such/run.csv"],
        &["fit", "/no/such/dataset"],
        &["investigate", "/no/such/dataset"],
        &["linearize", "--rig", "/no/such/rig.toml"],
        &["simulate", "--rig", "/no/such/rig.toml"],
        &[
            "synth",
            "/no/such/recipe.toml",
            "--out",
            "/tmp/springid-no-out",
        ],
        &["nist-linear", "--dir", "/no/such/folder"],
        &["nist-nonlinear", "--dir", "/no/such/folder"],
    ];
    for args in cases {
        let (c, err) = code(args);
        assert_eq!(c, 2, "{args:?}: {err}");
        assert!(
            err.contains("/no/such"),
            "{args:?}: error does not name the file: {err}"
        );
    }
}

#[test]
fn nist_commands_run_from_any_folder() {
    // The StRD data are inside the binary: a temporary working directory works.
    for cmd in ["nist-linear", "nist-nonlinear"] {
        let (c, err) = code(&[cmd]);
        assert_eq!(c, 0, "{cmd}: {err}");
    }
}

/// Mark an earlier result as made from something else.
fn tamper(path: &std::path::Path) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["made_from"] = "another input".into();
    std::fs::write(path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
}

#[test]
fn refusal_to_replace_is_decided_before_any_work() {
    let ds = root().join("datasets/craig-2017").display().to_string();
    let tmp = tempfile::tempdir().unwrap();
    let fits = tmp.path().join("fits");
    let f = fits.display().to_string();
    let args = [
        "fit",
        &ds,
        "--model",
        "design",
        "--runs",
        "free-1",
        "--fits-dir",
        &f,
    ];
    let out = springid(tmp.path(), &args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let written: Vec<_> = std::fs::read_dir(fits.join("craig-2017"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(written.len(), 1);
    let path = &written[0];
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    assert!(name.starts_with("fit-design-"), "{name}");

    // Same inputs and options: runs and leaves the same bytes (exit 0).
    let before = std::fs::read(path).unwrap();
    let out = springid(tmp.path(), &args);
    assert!(out.status.success());
    assert_eq!(std::fs::read(path).unwrap(), before);

    // Made from something else: refused at once, nothing computed, file kept.
    tamper(path);
    let tampered = std::fs::read(path).unwrap();
    let start = Instant::now();
    let out = springid(tmp.path(), &args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("nothing was computed"), "{err}");
    assert_eq!(std::fs::read(path).unwrap(), tampered);
    eprintln!("refusal after {:?}", start.elapsed());

    // investigate: same rule on its investigation.json.
    let inv = fits.join("craig-2017/investigation.json");
    std::fs::write(&inv, "{\"made_from\": \"another input\"}").unwrap();
    let reports = tmp.path().join("reports").display().to_string();
    let out = springid(
        tmp.path(),
        &[
            "investigate",
            &ds,
            "--fits-dir",
            &f,
            "--reports-dir",
            &reports,
        ],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("nothing was computed"), "{err}");
    // A fit made by `fit` with other options does not block investigate:
    // its name (fit-<model>-<options>) is not one investigate writes.
    assert!(!err.contains(&name), "{err}");
}
