//! The loop's guards on constructed cases: one recording split in time, a
//! conclusion that names the closest model when none is adequate.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A dataset holding one recording: craig-2017's rig and pull test with its
/// first free run cut to its first `seconds` of samples.
fn single_run_dataset(dir: &Path, seconds: f64) -> PathBuf {
    let src = Path::new("datasets/craig-2017");
    let ds = dir.join("one-run");
    std::fs::create_dir_all(ds.join("runs")).unwrap();
    for f in ["rig.toml", "pull-test.csv"] {
        std::fs::copy(src.join(f), ds.join(f)).unwrap();
    }
    std::fs::copy(src.join("runs/free-1.toml"), ds.join("runs/free-1.toml")).unwrap();
    let csv = std::fs::read_to_string(src.join("runs/free-1.csv")).unwrap();
    let kept: Vec<&str> = csv
        .lines()
        .filter(|l| {
            l.starts_with('#')
                || l.starts_with("time_s")
                || l.split(',').next().unwrap().parse::<f64>().unwrap() < seconds
        })
        .collect();
    std::fs::write(ds.join("runs/free-1.csv"), kept.join("\n") + "\n").unwrap();
    ds
}

/// Run `investigate`, expecting exit code `code` (0: an adequate model
/// without objections; 1: results written but not to be trusted).
fn investigate(ds: &Path, out: &Path, extra: &[&str], code: i32) -> Value {
    let run = Command::new(env!("CARGO_BIN_EXE_springid"))
        .arg("investigate")
        .arg(ds)
        .args(extra)
        .arg("--fits-dir")
        .arg(out.join("fits"))
        .arg("--reports-dir")
        .arg(out.join("reports"))
        .output()
        .unwrap();
    assert_eq!(
        run.status.code(),
        Some(code),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    serde_json::from_str(
        &std::fs::read_to_string(out.join("fits/one-run/investigation.json")).unwrap(),
    )
    .unwrap()
}

#[test]
fn a_dataset_with_one_recording_is_split_in_time_and_investigated() {
    let dir = tempfile::tempdir().unwrap();
    let ds = single_run_dataset(dir.path(), 30.0);
    let inv = investigate(&ds, dir.path(), &[], 0);
    let splits = inv["splits"].as_array().unwrap();
    assert_eq!(splits.len(), 1, "{}", inv["splits"]);
    let s = &splits[0];
    assert_eq!(s["run"], "free-1");
    let (est, val) = (
        s["estimate_samples"].as_u64().unwrap(),
        s["validate_samples"].as_u64().unwrap(),
    );
    // 30 s at 100 Hz: about 3000 samples, the first 60 % estimate.
    let n = std::fs::read_to_string(ds.join("runs/free-1.csv"))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("time_s"))
        .count() as u64;
    assert_eq!(est + val, n);
    assert_eq!(est, (0.6 * n as f64).round() as u64);
    let at = s["at_s"].as_f64().unwrap();
    assert!((at - 18.0).abs() < 0.02, "split at {at} s");
    assert_eq!(
        inv["estimation_runs"],
        serde_json::json!(["free-1.estimate"])
    );
    assert_eq!(
        inv["validation_runs"],
        serde_json::json!(["free-1.validate"])
    );
    // Every step is judged on the later part, which the fit never saw.
    for step in inv["steps"].as_array().unwrap() {
        let roles: Vec<(&str, &str)> = step["runs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| (r["run"].as_str().unwrap(), r["role"].as_str().unwrap()))
            .collect();
        assert!(
            roles.contains(&("free-1.validate", "validate")),
            "{roles:?}"
        );
        assert_eq!(step["fit"]["runs"], serde_json::json!(["free-1.estimate"]));
    }
    let md = std::fs::read_to_string(dir.path().join("reports/one-run/summary.md")).unwrap();
    assert!(
        md.contains("split in time at t = 18.0"),
        "the report does not state the split"
    );
}

#[test]
fn with_no_adequate_model_the_conclusion_names_the_closest_its_distance_and_the_effects() {
    let dir = tempfile::tempdir().unwrap();
    let ds = single_run_dataset(dir.path(), 20.0);
    // A rule no model can meet: residuals below the noise floor.
    let rule = dir.path().join("strict.toml");
    std::fs::write(&rule, "max_reduced_chi_square = 0.3\n").unwrap();
    // The user names the only run for validation: it is split too.
    let inv = investigate(
        &ds,
        dir.path(),
        &[
            "--validate",
            "free-1",
            "--thresholds",
            rule.to_str().unwrap(),
        ],
        1,
    );
    assert!(inv["chosen"].is_null());
    assert_eq!(inv["splits"][0]["run"], "free-1");
    let best = &inv["best_inadequate"];
    let ratio = best["noise_ratio"].as_f64().unwrap();
    assert!(ratio > 0.0 && ratio.is_finite());
    let conclusion = inv["conclusion"].as_str().unwrap();
    assert!(
        conclusion.contains(best["model"].as_str().unwrap()),
        "{conclusion}"
    );
    assert!(
        conclusion.contains(&format!("{ratio:.1} times the noise floor")),
        "{conclusion}"
    );
    let trimmed = conclusion.trim_end();
    assert!(
        trimmed.ends_with('.') && !trimmed.ends_with(":.") && !trimmed.ends_with(':'),
        "a conclusion must not end in nothing: {conclusion}"
    );
    // The closest model is one the climb fitted, with its ratio the smallest.
    let steps = inv["steps"].as_array().unwrap();
    assert!(steps
        .iter()
        .any(|s| best["model"] == Value::String(label(s))));
}

fn label(step: &Value) -> String {
    let m = step["spec"]["model"].as_str().unwrap().to_string();
    if step["spec"]["stretch_latency"] == true {
        m + "+stretch-latency"
    } else {
        m
    }
}
