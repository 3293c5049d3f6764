//! The command line's option parsers (src/cli/options.rs and fit's own):
//! every malformed or out-of-range value is refused before any work (exit 2),
//! and the message names the option, the value, and what is allowed. Nothing
//! is written.

use crate::common::{root, springid};

/// `springid fit datasets/craig-2017 <args>` into an empty fits folder:
/// (exit code, stderr, files written).
fn fit(args: &[&str]) -> (i32, String, usize) {
    let tmp = tempfile::tempdir().unwrap();
    let dataset = root().join("datasets/craig-2017");
    let fits = tmp.path().join("fits");
    let mut all = vec![
        "fit",
        dataset.to_str().unwrap(),
        "--fits-dir",
        fits.to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    let out = springid(tmp.path(), &all);
    let written = walk(&fits);
    (
        out.status.code().expect("exited"),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        written,
    )
}

fn walk(dir: &std::path::Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    entries
        .flatten()
        .map(|e| {
            if e.path().is_dir() {
                walk(&e.path())
            } else {
                1
            }
        })
        .sum()
}

#[test]
fn malformed_options_are_refused_with_what_is_allowed() {
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["--noise", "x_m=1e-3"],
            &["--noise", "x_m", "allowed: stretch_m, angle_rad"],
        ),
        (
            &["--noise", "stretch_m=-3e-4"],
            &["--noise", "positive and finite"],
        ),
        (&["--noise", "stretch_m"], &["--noise", "name=value"]),
        (&["--noise", "stretch_m=abc"], &["--noise", "name=value"]),
        (
            &["--latency", "angle_deg"],
            &["--latency", "angle_deg", "allowed: stretch_m, angle_rad"],
        ),
        (
            &["--latency", "stretch_m,stretch_m"],
            &["--latency", "given twice"],
        ),
        (
            &["--model", "design", "--fix", "c_d=0.1"],
            &["--fix", "c_d", "allowed: k, Ft, m, l, g"],
        ),
        (&["--start", "k=-5"], &["--start", "k"]),
        (&["--start", "k"], &["--start", "name=value"]),
        (
            &["--model", "design", "--free", "tau_c"],
            &["--free", "tau_c", "allowed: k, Ft, m, l, g"],
        ),
        (
            &["--model", "design", "--prior", "c_r=0.1+-0.01"],
            &["--prior", "c_r", "allowed: k, Ft"],
        ),
        (&["--prior", "k=170"], &["--prior", "name=mean+-sd"]),
        (&["--prior", "k=170+-0"], &["--prior", "name=mean+-sd"]),
        (&["--prior", "k=170+-inf"], &["--prior", "name=mean+-sd"]),
        (
            &["--robust", "tukey"],
            &["--robust", "expected huber or cauchy"],
        ),
        (
            &["--robust", "huber:0"],
            &["--robust", "positive and finite"],
        ),
        (&["--robust", "huber:x"], &["--robust", "not a number"]),
        (
            &["--bootstrap", "1001"],
            &["--bootstrap", "allowed 0 to 1000"],
        ),
        (
            &["--model", "design+no-such-switch"],
            &["no-such-switch", "spring-mass", "air-drag"],
        ),
    ];
    for (args, words) in cases {
        let (code, err, written) = fit(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(written, 0, "{args:?}: wrote files");
        for w in *words {
            assert!(err.contains(w), "{args:?}: '{err}' lacks '{w}'");
        }
    }
}
