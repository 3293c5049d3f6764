//! A channel in the wrong unit (millimetres labelled metres, degrees labelled
//! radians, milliseconds labelled seconds) stops `fit` and `investigate` with
//! exit 2 before any work, unless `--accept-units` is given; `check` lists it.

use std::path::Path;
use std::process::Command;

const RIG: &str = r#"name = "slip-rig"
description = "a test"
[rig]
mass_kg = 1.815
spring_mass_kg = 0.1445
unstretched_length_m = 0.333
gravity_m_s2 = 9.81
"#;

/// A 6 s run at 100 Hz, with the stretch, angle and time scaled by the given factors.
fn run(stretch_scale: f64, angle_scale: f64, time_scale: f64) -> String {
    let mut s = String::from("time_s,stretch_m,angle_rad\n");
    for i in 0..600 {
        let t = i as f64 * 0.01;
        s.push_str(&format!(
            "{:.4},{:.6},{:.6}\n",
            t * time_scale,
            (0.07 + 0.01 * (9.76 * t).cos()) * stretch_scale,
            0.2 * (4.93 * t).cos() * angle_scale
        ));
    }
    s
}

fn dataset(csv: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("runs")).unwrap();
    std::fs::write(dir.path().join("rig.toml"), RIG).unwrap();
    std::fs::write(dir.path().join("runs/free-1.csv"), csv).unwrap();
    dir
}

fn springid(args: &[&str], dir: &Path) -> std::process::Output {
    let out = tempfile::tempdir().unwrap();
    Command::new(env!("CARGO_BIN_EXE_springid"))
        .args(args)
        .arg(dir)
        .arg("--fits-dir")
        .arg(out.path())
        .output()
        .unwrap()
}

#[test]
fn unit_slips_stop_fit_and_investigate_with_exit_2() {
    for (csv, word) in [
        (run(1e3, 1.0, 1.0), "millimetres"),
        (run(1.0, 180.0 / std::f64::consts::PI, 1.0), "degrees"),
        (run(1.0, 1.0, 1e3), "milliseconds"),
    ] {
        let dir = dataset(&csv);
        let mut impossible = false;
        for cmd in ["fit", "investigate"] {
            let out = springid(&[cmd], dir.path());
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{cmd} {word}: {err}");
            // A stretch beyond what the spring allows, or an angle beyond a full
            // turn, is impossible, not a
            // doubtful unit: no option accepts it. Doubtful units can be accepted.
            impossible = [
                "the spring allows",
                "beyond a full turn",
                "cannot resolve the motion",
            ]
            .iter()
            .any(|w| err.contains(w));
            assert!(
                err.contains(word) && (impossible || err.contains("--accept-units")),
                "{cmd}: {err}"
            );
        }
        let check = Command::new(env!("CARGO_BIN_EXE_springid"))
            .arg("check")
            .arg(dir.path())
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&check.stdout);
        if impossible {
            // `check` reports the impossible value as an error too.
            let err = String::from_utf8_lossy(&check.stderr);
            assert!(
                check.status.code() == Some(2) && err.contains(word),
                "{err}"
            );
        } else {
            assert!(text.contains("unit slip") && text.contains(word), "{text}");
        }
    }
}
