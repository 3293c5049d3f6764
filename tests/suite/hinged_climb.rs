//! The hinged bob in the climb (issue 27): the relaxation is offered only to a
//! rig whose rig.toml says the bob hangs on a hook (`[bob] mount = "hook"`),
//! never to one declared rigid or not declared.

use springid::data::load_dataset;
use springid::investigate::relaxation::Relaxation;
use springid::model::Feature;

fn offers_hinge(folder: &std::path::Path) -> bool {
    let ds = load_dataset(folder).expect("the dataset loads");
    Relaxation::for_dataset(&ds).contains(&Relaxation::Switch(Feature::HingedBob))
}

#[test]
fn the_hinge_is_offered_only_to_a_bob_on_a_hook() {
    let root = crate::common::root();
    assert!(offers_hinge(&root.join("datasets/hook-rig")));
    assert!(offers_hinge(
        &root.join("tests/data/independent/hinged-rig")
    ));
    // Undeclared mounts: the bob is fixed to the spring.
    assert!(!offers_hinge(&root.join("datasets/video-rig")));
    assert!(!offers_hinge(
        &root.join("tests/data/independent/camera-rig")
    ));
    // The hook rig declared rigid is not given a hinge.
    let tmp = tempfile::tempdir().unwrap();
    let src = root.join("datasets/hook-rig");
    std::fs::create_dir_all(tmp.path().join("runs")).unwrap();
    for entry in std::fs::read_dir(src.join("runs")).unwrap() {
        let e = entry.unwrap();
        std::fs::copy(e.path(), tmp.path().join("runs").join(e.file_name())).unwrap();
    }
    let rig = std::fs::read_to_string(src.join("rig.toml"))
        .unwrap()
        .replace("mount = \"hook\"", "mount = \"rigid\"");
    assert!(rig.contains("mount = \"rigid\""));
    std::fs::write(tmp.path().join("rig.toml"), rig).unwrap();
    assert!(!offers_hinge(tmp.path()));
}

/// The committed outputs of datasets/hook-rig (issue 27 item 4; remade by
/// `springid investigate datasets/hook-rig --force`, a few minutes) choose a
/// model with the hinge, and they agree with the recipe's truth (TRUTH.toml,
/// which the toolkit never reads): k within 1 %, and the true k, Ft, d_h and
/// I_h inside the ranges reported for them (the span across the models the
/// data do not choose between where the investigation gives one, else the
/// chosen model's 95 % interval).
#[test]
fn the_committed_hook_rig_investigation_chooses_the_hinge_and_holds_the_truth() {
    let root = crate::common::root();
    let inv: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("fits/hook-rig/investigation.json")).unwrap(),
    )
    .unwrap();
    let truth: toml::Table = toml::from_str(
        &std::fs::read_to_string(root.join("datasets/hook-rig/TRUTH.toml")).unwrap(),
    )
    .unwrap();
    let chosen = inv["chosen"].as_str().expect("an adequate model is chosen");
    assert!(chosen.contains("hinged-bob"), "chosen {chosen}");
    let step = inv["steps"]
        .as_array()
        .unwrap()
        .iter()
        .rev()
        .find(|s| s["adequate"] == true)
        .unwrap();
    let t = truth["parameters"].as_table().unwrap();
    let mut failures = vec![];
    for (name, key) in [
        ("k", "k_N_per_m"),
        ("Ft", "pretension_N"),
        ("d_h", "d_h_m"),
        ("I_h", "I_h_kg_m2"),
    ] {
        let truth = t[key].as_float().unwrap();
        let p = &step["fit"]["parameters"][name];
        let span = inv["model_dependence"]
            .as_array()
            .and_then(|d| d.iter().find(|e| e["parameter"] == name))
            .map(|e| e["ci95_across_models"].clone());
        let range = span.unwrap_or_else(|| p["ci95_profile"].clone());
        let range = if range.is_null() {
            p["ci95"].clone()
        } else {
            range
        };
        let (lo, hi) = (range[0].as_f64().unwrap(), range[1].as_f64().unwrap());
        if !(lo <= truth && truth <= hi) {
            failures.push(format!("{name}: truth {truth} outside [{lo}, {hi}]"));
        }
        if name == "k" {
            let k = p["value"].as_f64().unwrap();
            if (k / truth - 1.0).abs() > 0.01 {
                failures.push(format!("k {k} more than 1 % from {truth}"));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
