//! Every kind of bad input gets a clear error naming file, line, column and
//! problem; the binary exits with code 2.

use springid::data::{load_dataset, DatasetErrors};
use std::path::Path;
use std::process::Command;

const RIG: &str = r#"name = "test-rig"
description = "a test"
[rig]
mass_kg = 1.815
spring_mass_kg = 0.1445
unstretched_length_m = 0.333
gravity_m_s2 = 9.81
[sensors.angle]
gain = 75.388
offset = -196.51
unit = "deg"
"#;

fn good_run() -> String {
    let mut s = String::from("time_s,stretch_m,angle_rad\n");
    for i in 0..50 {
        let t = i as f64 * 0.01;
        s.push_str(&format!(
            "{t:.2},{:.6},{:.6}\n",
            0.07 + 0.01 * (9.76 * t).cos(),
            0.02 * (4.93 * t).cos()
        ));
    }
    s
}

/// A dataset folder with a good rig.toml and run, then `files` written over it.
fn dataset(files: &[(&str, &str)]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("runs")).unwrap();
    std::fs::write(dir.path().join("rig.toml"), RIG).unwrap();
    std::fs::write(dir.path().join("runs/free-1.csv"), good_run()).unwrap();
    for (name, text) in files {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    dir
}

fn errors(files: &[(&str, &str)]) -> Vec<String> {
    let dir = dataset(files);
    match load_dataset(dir.path()) {
        Ok(_) => panic!("expected errors for {files:?}"),
        Err(DatasetErrors(es)) => es.iter().map(|e| e.to_string()).collect(),
    }
}

fn assert_one(files: &[(&str, &str)], needles: &[&str]) {
    let es = errors(files);
    assert!(
        es.iter().any(|e| needles.iter().all(|n| e.contains(n))),
        "no error containing {needles:?} in {es:?}"
    );
}

#[test]
fn a_good_dataset_loads_with_hashes_and_summary() {
    let dir = dataset(&[]);
    let ds = load_dataset(dir.path()).unwrap();
    assert_eq!(ds.runs.len(), 1);
    assert_eq!(ds.runs[0].time_s.len(), 50);
    assert!(
        ds.input_sha256.contains_key("runs/free-1.csv") && ds.input_sha256.contains_key("rig.toml")
    );
    let s = springid::data::summarise(&ds);
    assert!((s.runs[0].median_rate_hz - 100.0).abs() < 1e-6 && s.runs[0].gaps == 0);
}

#[test]
fn missing_and_unknown_columns() {
    assert_one(
        &[("runs/free-1.csv", "stretch_m,angle_rad\n0.1,0.2\n")],
        &["free-1.csv:1", "missing column 'time_s'"],
    );
    assert_one(
        &[("runs/free-1.csv", "time_s,strech_m\n0,0.1\n")],
        &["free-1.csv:1", "column 'strech_m'", "unknown column"],
    );
    assert_one(
        &[("runs/free-1.csv", "time_s\n0\n1\n")],
        &["no measurement column"],
    );
}

#[test]
fn non_numeric_and_non_finite_cells() {
    let mut run = good_run();
    run = run.replacen("0.05,", "0.05x,", 1);
    assert_one(
        &[("runs/free-1.csv", &run)],
        &["free-1.csv:7", "column 'time_s'", "'0.05x' is not a number"],
    );
    let run = good_run().replacen("\n0.10,", "\n0.10,NaN,0.0\n#", 1);
    assert_one(
        &[("runs/free-1.csv", &run)],
        &["free-1.csv:12", "column 'stretch_m'", "not a finite number"],
    );
    let run = good_run().replacen("\n0.10,", "\n0.10,0.07,inf\n#", 1);
    assert_one(
        &[("runs/free-1.csv", &run)],
        &["column 'angle_rad'", "'inf' is not a finite number"],
    );
}

#[test]
fn time_must_strictly_increase() {
    let run = good_run().replacen("\n0.03,", "\n0.02,", 1);
    assert_one(
        &[("runs/free-1.csv", &run)],
        &["free-1.csv:5", "duplicate time stamp 0.02"],
    );
    let run = good_run().replacen("\n0.03,", "\n0.01,", 1);
    assert_one(
        &[("runs/free-1.csv", &run)],
        &["free-1.csv:5", "time goes backwards"],
    );
}

#[test]
fn too_few_samples_and_empty_files() {
    assert_one(
        &[("runs/free-1.csv", "time_s,angle_rad\n0,0.1\n0.01,0.1\n")],
        &["only 2 samples"],
    );
    assert_one(&[("runs/free-1.csv", "")], &["free-1.csv", "file is empty"]);
    assert_one(
        &[("runs/free-1.csv", "time_s,angle_rad\n")],
        &["no data rows"],
    );
}

#[test]
fn rig_constants_must_be_physical() {
    let rig = RIG.replace("mass_kg = 1.815", "mass_kg = -1.815");
    assert_one(
        &[("rig.toml", &rig)],
        &["rig.toml", "rig.mass_kg", "must be positive"],
    );
    let rig = RIG.replace("unstretched_length_m = 0.333", "unstretched_length_m = 0");
    assert_one(
        &[("rig.toml", &rig)],
        &["rig.unstretched_length_m", "must be positive"],
    );
}

#[test]
fn toml_typos_are_rejected_with_their_line() {
    let rig = RIG.replace("gravity_m_s2", "gravity_ms2");
    assert_one(
        &[("rig.toml", &rig)],
        &["rig.toml:7", "unknown field `gravity_ms2`"],
    );
    assert_one(
        &[("runs/free-1.toml", "kind = \"free\"\ndescripton = \"x\"\n")],
        &["free-1.toml:2", "unknown field `descripton`"],
    );
    assert_one(
        &[("runs/free-1.toml", "kind = \"freee\"\n")],
        &["free-1.toml", "'freee' is not one of"],
    );
}

#[test]
fn angles_that_look_like_degrees_warn() {
    let run = good_run().replace(",0.0", ",12.0");
    let dir = dataset(&[("runs/free-1.csv", &run)]);
    let ds = load_dataset(dir.path()).unwrap();
    assert!(
        ds.warnings.iter().any(|w| w.contains("look like degrees")),
        "{:?}",
        ds.warnings
    );
}

#[test]
fn raw_volts_convert_through_sensors_or_fail_without_them() {
    let mut run = String::from("time_s,angle_V\n");
    for i in 0..30 {
        run.push_str(&format!("{},{}\n", i as f64 * 0.01, 2.6067));
    }
    let dir = dataset(&[("runs/free-1.csv", &run)]);
    let ds = load_dataset(dir.path()).unwrap();
    let a = ds.runs[0].angle_rad.as_ref().unwrap();
    let expect = (75.388 * 2.6067 - 196.51) * std::f64::consts::PI / 180.0;
    assert!((a[0] - expect).abs() < 1e-15 && ds.runs[0].from_volts);
    let run = run.replace("angle_V", "stretch_V");
    assert_one(
        &[("runs/free-1.csv", &run)],
        &["column 'stretch_V'", "add [sensors.stretch]"],
    );
}

#[test]
fn every_problem_is_reported_not_only_the_first() {
    let rig = RIG.replace("mass_kg = 1.815", "mass_kg = 0");
    let es = errors(&[
        ("rig.toml", &rig),
        ("runs/free-2.csv", "time_s,angle_rad\n0,x\n"),
    ]);
    assert!(es.len() >= 2, "{es:?}");
}

#[test]
fn pull_test_problems() {
    assert_one(
        &[("pull-test.csv", "force_N,extension_m\n-1,0.01\n2,0.02\n")],
        &["pull-test.csv:2", "column 'force_N'", "negative force"],
    );
    assert_one(
        &[("pull-test.csv", "force_N,extension_m\n1,0.01\n")],
        &["at least 2 points"],
    );
    assert_one(
        &[(
            "pull-test.csv",
            "force_N,extension_m,direction\n1,0.01,up\n2,0.02,load\n",
        )],
        &["column 'direction'", "'up'"],
    );
}

fn springid(dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_springid"))
        .arg("check")
        .arg(dir)
        .output()
        .unwrap()
}

#[test]
fn the_binary_exits_2_and_names_the_problem() {
    let dir = dataset(&[("runs/free-1.csv", "time_s,angle_rad\n0,0.1\n0,0.2\n")]);
    let out = springid(dir.path());
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("free-1.csv:3: column 'time_s': duplicate time stamp"),
        "{err}"
    );
    let good = dataset(&[]);
    let out = springid(good.path());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
