//! Every command's `--json` output validates against its published schema
//! (`schema/<kind>.json`), and every estimate in it has the one shape
//! `{value, std_err, ci95, unit}`.

use crate::common::{odd_estimates, root, springid, validate_document};
use serde_json::Value;

fn assert_valid(doc: &Value, what: &str) {
    assert_eq!(doc["schema_version"], 1, "{what}: schema_version");
    let problems = validate_document(doc);
    assert!(problems.is_empty(), "{what}: {problems:#?}");
    let mut odd = vec![];
    odd_estimates(doc, "$", &mut odd);
    assert!(odd.is_empty(), "{what}: {odd:#?}");
}

fn json_of(args: &[&str]) -> Value {
    let tmp = tempfile::tempdir().unwrap();
    let out = springid(tmp.path(), args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{args:?}: stdout is not JSON: {e}"))
}

fn ds() -> String {
    root().join("datasets/craig-2017").display().to_string()
}

#[test]
fn check_calibrate_and_sensor_json_validate() {
    let d = ds();
    let doc = json_of(&["check", &d, "--json"]);
    assert_eq!(doc["kind"], "check");
    assert!(doc["rig"]["mass_kg"].is_number(), "rig is an object");
    assert_valid(&doc, "check");

    let tmp = tempfile::tempdir().unwrap();
    let f = tmp.path().join("f").display().to_string();
    let r = tmp.path().join("r").display().to_string();
    let doc = json_of(&[
        "calibrate",
        &d,
        "--json",
        "--fits-dir",
        &f,
        "--reports-dir",
        &r,
    ]);
    assert_eq!(doc["kind"], "calibration");
    assert_eq!(doc["estimates"]["k"]["unit"], "N/m");
    assert_eq!(doc["estimates"]["Ft"]["unit"], "N");
    assert_valid(&doc, "calibrate");

    let table = root().join("datasets/craig-2017/sensor-angle.csv");
    let doc = json_of(&["calibrate-sensor", &table.display().to_string(), "--json"]);
    assert_eq!(doc["coefficients"]["gain"]["unit"], "deg/V");
    assert_valid(&doc, "calibrate-sensor");
}

#[test]
fn fit_and_decay_json_validate() {
    let d = ds();
    let tmp = tempfile::tempdir().unwrap();
    let f = tmp.path().join("f").display().to_string();
    let doc = json_of(&[
        "fit",
        &d,
        "--model",
        "design",
        "--runs",
        "free-1",
        "--json",
        "--fits-dir",
        &f,
    ]);
    assert_eq!(doc["kind"], "fit");
    assert_eq!(doc["parameters"]["k"]["unit"], "N/m");
    assert!(doc["parameters"]["Ft"]["ci95"].is_array());
    assert_valid(&doc, "fit");

    let out = tmp.path().join("d").display().to_string();
    let run = format!("{d}/runs/swing-decay");
    let doc = json_of(&["decay", &run, "--json", "--out", &out]);
    assert_eq!(doc["kind"], "decay");
    assert_valid(&doc, "decay");
}

#[test]
fn model_and_tool_commands_json_validate() {
    let rig = root()
        .join("datasets/craig-2017/rig.toml")
        .display()
        .to_string();
    let doc = json_of(&["linearize", "--rig", &rig, "--json"]);
    assert_valid(&doc, "linearize");
    let doc = json_of(&[
        "simulate",
        "--rig",
        &rig,
        "--model",
        "design",
        "--duration",
        "1",
        "--json",
    ]);
    assert_eq!(doc["series"]["time_s"].as_array().unwrap().len(), 101);
    assert_valid(&doc, "simulate");
    assert_valid(&json_of(&["nist-linear", "--json"]), "nist-linear");
    assert_valid(&json_of(&["nist-nonlinear", "--json"]), "nist-nonlinear");
    let doc = json_of(&[
        "bench",
        "--repeats",
        "1",
        "--fit-repeats",
        "1",
        "--bootstrap",
        "0",
        "--json",
    ]);
    assert_valid(&doc, "bench");
    let recipe = root()
        .join("datasets/craig-2017/recipe.toml")
        .display()
        .to_string();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("s").display().to_string();
    assert_valid(
        &json_of(&["synth", &recipe, "--out", &out, "--json"]),
        "synth",
    );
}

#[test]
fn committed_investigation_outputs_validate() {
    // tests/investigate_craig.rs checks these are what `investigate` writes.
    let dir = root().join("fits/craig-2017");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        // Dot files are the all-or-none writer's manifests, not documents.
        let hidden = path
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with('.'));
        if path.extension().is_some_and(|e| e == "json") && !hidden {
            let doc: Value =
                serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
            // Kinds without a published schema yet (resonance) are listed in
            // the README; every kind that has one must validate.
            let kind = doc["kind"].as_str().unwrap_or_default();
            if !root().join("schema").join(format!("{kind}.json")).exists() {
                assert_eq!(doc["schema_version"], 1, "{}", path.display());
                continue;
            }
            assert_valid(&doc, &path.display().to_string());
            seen += 1;
        }
    }
    assert!(seen >= 3, "only {seen} documents in {}", dir.display());
}
