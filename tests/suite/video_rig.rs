//! The shipped camera-tracked dataset video-rig: rebuilt byte for byte from its
//! recipe; fitted with the model that made it, every true value lies in its 95%
//! interval; an unweighed spring's mass is fitted; `check` finds the tracker
//! jumps the recipe put in; and bad camera input stops with file, line, exit 2.

use serde_json::Value;
use springid::synth::{synthesize, SynthOptions};
use std::path::{Path, PathBuf};
use std::process::Command;

const MODEL: &str = "design+spring-mass+extended-bob+air-drag";

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/video-rig")
}

fn truth() -> toml::Value {
    toml::from_str(&std::fs::read_to_string(root().join("TRUTH.toml")).unwrap()).unwrap()
}

fn springid(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_springid"))
        .args(args)
        .output()
        .unwrap()
}

/// `springid fit <dataset> --model MODEL --robust huber --json` into a fresh folder.
fn fit(dataset: &Path) -> Value {
    let out = tempfile::tempdir().unwrap();
    let run = springid(&[
        "fit",
        dataset.to_str().unwrap(),
        "--model",
        MODEL,
        "--robust",
        "huber",
        "--json",
        "--fits-dir",
        out.path().to_str().unwrap(),
    ]);
    crate::common::fit_stdout_json(&run)
}

fn assert_covers(fit: &Value, name: &str, truth: f64) {
    let p = &fit["parameters"][name];
    let ci = p["ci95"]
        .as_array()
        .unwrap_or_else(|| panic!("{name} has no interval: {p}"));
    let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
    assert!(
        lo <= truth && truth <= hi,
        "{name}: truth {truth} outside the 95% interval [{lo}, {hi}] (estimate {})",
        p["value"]
    );
}

#[test]
fn regenerating_video_rig_from_its_recipe_reproduces_every_committed_file() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("video-rig");
    let report = synthesize(&SynthOptions {
        recipe: root().join("recipe.toml"),
        out: out.clone(),
        force: false,
    })
    .unwrap();
    assert!(!report.files.is_empty());
    for f in &report.files {
        let made = std::fs::read(out.join(&f.path)).unwrap();
        let committed =
            std::fs::read(root().join(&f.path)).unwrap_or_else(|e| panic!("{}: {e}", f.path));
        assert!(
            made == committed,
            "{} differs from the committed file",
            f.path
        );
    }
    // The committed folder holds what the recipe makes, and its README.
    let mut committed: Vec<String> = walk(&root());
    committed.retain(|p| p != "README.md");
    let mut made: Vec<String> = report.files.iter().map(|f| f.path.clone()).collect();
    committed.sort();
    made.sort();
    assert_eq!(committed, made);
}

fn walk(dir: &Path) -> Vec<String> {
    let mut out = vec![];
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            let sub = p.file_name().unwrap().to_string_lossy().into_owned();
            out.extend(walk(&p).into_iter().map(|f| format!("{sub}/{f}")));
        } else {
            out.push(p.file_name().unwrap().to_string_lossy().into_owned());
        }
    }
    out
}

#[test]
fn the_generating_model_recovers_every_true_value_within_its_95_percent_interval() {
    let t = truth();
    let tp = |k: &str| t["parameters"][k].as_float().unwrap();
    let fit = fit(&root());
    assert_eq!(fit["converged"], true);
    assert_covers(&fit, "k", tp("k_N_per_m"));
    assert_covers(&fit, "Ft", tp("pretension_N"));
    assert_covers(&fit, "c_d", tp("c_d_N_s2_per_m2"));
    assert_covers(&fit, "d_cm", tp("d_cm_m"));
    assert_covers(&fit, "I_cm", tp("I_cm_kg_m2"));
    // The marker offset is held from rig.toml [camera], at its true value.
    assert_eq!(fit["marker_m"]["free"], false);
    assert_eq!(
        fit["marker_m"]["value"].as_f64(),
        t["camera"]["marker_m"].as_float()
    );
    // Each axis is weighted by its own noise, near the tracker's 1 mm.
    for ch in ["x_m", "y_m"] {
        let s = fit["noise"][ch].as_f64().unwrap();
        assert!((0.8e-3..1.3e-3).contains(&s), "{ch} noise {s}");
    }
    // The tracker's jumps (4, 20 sigma each) are what the loss down-weights,
    // and little else: under 2 % of the samples.
    let down = fit["downweighted_samples"].as_u64().unwrap();
    assert!((4..=24).contains(&down), "{down} samples down-weighted");
}

#[test]
fn an_unweighed_springs_mass_is_fitted_and_said_to_be() {
    let t = truth();
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("video-rig");
    std::fs::create_dir_all(ds.join("runs")).unwrap();
    for f in ["pull-test.csv", "runs/free-1.csv", "runs/free-1.toml"] {
        std::fs::copy(root().join(f), ds.join(f)).unwrap();
    }
    let rig = std::fs::read_to_string(root().join("rig.toml")).unwrap();
    let rig: String = rig
        .lines()
        .filter(|l| !l.starts_with("spring_mass_kg"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(ds.join("rig.toml"), rig).unwrap();
    let fit = fit(&ds);
    assert_eq!(fit["fitted_rig_constants"], serde_json::json!(["m_s"]));
    assert_eq!(fit["parameters"]["m_s"]["free"], true);
    assert_covers(&fit, "m_s", t["rig"]["spring_mass_kg"].as_float().unwrap());
    assert_covers(&fit, "k", t["parameters"]["k_N_per_m"].as_float().unwrap());
    let warnings = fit["warnings"].to_string();
    assert!(warnings.contains("m_s is fitted"), "{warnings}");
}

#[test]
fn check_finds_the_tracker_jumps_the_recipe_put_in() {
    let t = truth();
    let run = springid(&["check", root().to_str().unwrap(), "--json"]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let summary: Value = serde_json::from_slice(&run.stdout).unwrap();
    let r = &summary["runs"][0];
    let jumps: Vec<u64> = r["tracker_jumps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    let expected: Vec<u64> = t["runs"]["free-1"]["jump_frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_integer().unwrap() as u64)
        .collect();
    assert_eq!(jumps, expected);
    // Time stamps are written to 1 us: 30 frames/s to within 1e-3 frames/s.
    assert!((r["median_rate_hz"].as_f64().unwrap() - 30.0).abs() < 1e-3);
    assert_eq!(r["gaps"], 0);
}

/// A copy of video-rig whose run file is `csv`; `fit` on it must fail with
/// exit 2, name the file and `line`, say `what`, and write nothing.
fn assert_rejected(csv: &str, line: usize, what: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("bad");
    std::fs::create_dir_all(ds.join("runs")).unwrap();
    std::fs::copy(root().join("rig.toml"), ds.join("rig.toml")).unwrap();
    std::fs::write(ds.join("runs/free-1.csv"), csv).unwrap();
    let fits = tmp.path().join("fits");
    let run = springid(&[
        "fit",
        ds.to_str().unwrap(),
        "--model",
        MODEL,
        "--fits-dir",
        fits.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("free-1.csv:{line}:")), "{err}");
    assert!(err.contains(what), "{err}");
    assert!(!fits.exists(), "something was written");
}

fn committed_run() -> Vec<String> {
    std::fs::read_to_string(root().join("runs/free-1.csv"))
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect()
}

#[test]
fn a_camera_track_beside_stretch_and_angle_columns_is_rejected() {
    // Line 1 is the source note, line 2 the header.
    let mut lines = committed_run();
    lines[1].push_str(",stretch_m");
    for l in lines.iter_mut().skip(2) {
        l.push_str(",0.13");
    }
    assert_rejected(&(lines.join("\n") + "\n"), 2, "beside the camera track");
}

#[test]
fn a_marker_closer_to_the_pivot_than_the_spring_can_be_is_rejected() {
    // Frame 100 (line 103) at 0.3 m from the pivot: the spring alone is 0.45 m.
    let mut lines = committed_run();
    let t = lines[102].split(',').next().unwrap().to_string();
    lines[102] = format!("{t},0.10000,-0.28284");
    assert_rejected(
        &(lines.join("\n") + "\n"),
        103,
        "closer than the spring can be",
    );
}

#[test]
fn frames_out_of_order_are_rejected() {
    let mut lines = committed_run();
    lines.swap(50, 51);
    assert_rejected(&(lines.join("\n") + "\n"), 52, "time goes backwards");
}

/// TRUTH.toml's parameter keys and their names in the fit JSON.
const TRUTH_NAMES: [(&str, &str); 9] = [
    ("k_N_per_m", "k"),
    ("pretension_N", "Ft"),
    ("c_r_N_s_per_m", "c_r"),
    ("c_theta_N_m_s_per_rad", "c_theta"),
    ("tau_c_N_m", "tau_c"),
    ("k3_N_per_m3", "k3"),
    ("c_d_N_s2_per_m2", "c_d"),
    ("d_cm_m", "d_cm"),
    ("I_cm_kg_m2", "I_cm"),
];

/// `springid investigate <dataset> --json` into fresh folders: the
/// investigation document, the exit code and the wall time.
fn investigate(dataset: &Path) -> (Value, Option<i32>, std::time::Duration) {
    let out = tempfile::tempdir().unwrap();
    let start = std::time::Instant::now();
    let run = springid(&[
        "investigate",
        dataset.to_str().unwrap(),
        "--json",
        "--quiet",
        "--fits-dir",
        out.path().join("fits").to_str().unwrap(),
        "--reports-dir",
        out.path().join("reports").to_str().unwrap(),
    ]);
    let took = start.elapsed();
    let doc: Value = serde_json::from_slice(&run.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&run.stderr)));
    // The reported fit is also written as its own fit document.
    let f = &doc["final_fit"];
    if f.is_object() {
        let file = out
            .path()
            .join("fits")
            .join(dataset.file_name().unwrap())
            .join(format!(
                "{}.whole-recording.json",
                f["model"].as_str().unwrap()
            ));
        let written: Value =
            serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
        assert_eq!(written["kind"], "fit");
        assert_eq!(written["parameters"], f["fit"]["parameters"]);
    }
    (doc, run.status.code(), took)
}

/// What the issue asks of any camera-tracked rig, whose single recording is
/// split in time: a chosen model, adequate on the held-out part with fit % >=
/// 90 on both tracked coordinates; its reported numbers from the refit on
/// the whole recording; k within 5 % of the pull test; no estimate on a
/// bound unless named as held there, none questioned; every true value inside
/// the reported 95 % interval, and every effect the truth has in the model.
fn assert_camera_rig_properties(dataset: &Path, truth: &toml::Value) {
    let (inv, code, _) = investigate(dataset);
    let chosen = inv["chosen"].as_str().expect("a model is chosen");
    let step = inv["steps"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["adequate"] == true)
        .unwrap();
    // The held-out verdict is the estimation segment's fit's.
    let validate: Vec<&Value> = step["runs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["role"] == "validate")
        .collect();
    assert_eq!(validate.len(), 1, "{chosen}");
    let mut seen = vec![];
    for c in validate[0]["channels"].as_array().unwrap() {
        let name = c["channel"].as_str().unwrap();
        let fit = c["assessment"]["statistics"]["fit_percent"]
            .as_f64()
            .unwrap();
        assert!(fit >= 90.0, "held-out {name}: fit {fit} % < 90 %");
        assert_eq!(c["assessment"]["verdict"]["adequate"], true, "{name}");
        seen.push(name.to_string());
    }
    seen.sort();
    assert_eq!(seen, ["x_m", "y_m"]);
    assert!(
        step["fit"]["runs"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r.as_str().unwrap().ends_with(".estimate")),
        "the chosen step is the estimation segment's fit"
    );
    // The reported numbers: the whole recording's refit of the chosen model.
    let f = &inv["final_fit"];
    assert_eq!(f["chosen"], chosen);
    assert_eq!(f["runs"], serde_json::json!(["free-1"]));
    let fit = &f["fit"];
    assert_eq!(fit["converged"], true);
    assert_eq!(fit["runs"], serde_json::json!(["free-1"]));
    assert!(fit["provenance"]["options"]["basis"]
        .as_str()
        .unwrap()
        .contains("whole recording"));
    assert!(inv["conclusion"]
        .as_str()
        .unwrap()
        .contains("refit on the whole recording"));
    // Nothing held in the refit: a parameter the climb held is freed again.
    for name in f["freed"].as_array().unwrap() {
        assert_eq!(fit["parameters"][name.as_str().unwrap()]["free"], true);
    }
    // k within 5 % of the pull test.
    let k = fit["parameters"]["k"]["value"].as_f64().unwrap();
    let pull = inv["pull_test"]["k"]["value"].as_f64().unwrap();
    assert!(
        ((k - pull) / pull).abs() < 0.05,
        "k {k} against the pull test's {pull}"
    );
    // No estimate questioned; one on a bound only when named as held there
    // with its one-sided interval.
    assert_eq!(
        f["objections"],
        serde_json::json!([]),
        "{}",
        f["objections"]
    );
    assert_eq!(step["objections"], serde_json::json!([]));
    assert_eq!(code, Some(0));
    let named: Vec<&str> = f["on_bound"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["parameter"].as_str().unwrap())
        .collect();
    for (name, p) in fit["parameters"].as_object().unwrap() {
        if p["free"] != true {
            continue;
        }
        let v = p["value"].as_f64().unwrap();
        let ci = p["ci95"]
            .as_array()
            .unwrap_or_else(|| panic!("{name} has no interval: {p}"));
        let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
        if v == lo || v == hi {
            assert!(named.contains(&name.as_str()), "{name} on a bound, unnamed");
        }
        assert!(lo <= v && v <= hi, "{name} {v} outside its [{lo}, {hi}]");
    }
    // Every true value inside its reported interval; an effect the truth
    // has (a non-zero parameter) is in the chosen model.
    for (key, name) in TRUTH_NAMES {
        let t = truth["parameters"][key].as_float().unwrap();
        let p = &fit["parameters"][name];
        if p.is_null() {
            assert_eq!(t, 0.0, "the truth has {name} = {t}, the model {chosen} not");
            continue;
        }
        let ci = p["ci95"].as_array().unwrap();
        let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
        assert!(
            lo <= t && t <= hi,
            "{name}: truth {t} outside the reported 95% interval [{lo}, {hi}] (estimate {})",
            p["value"]
        );
    }
}

#[test]
fn investigate_on_video_rig_reports_the_whole_recording_and_covers_every_true_value() {
    let (inv, _, took) = investigate(&root());
    // Under the 30 s (about 2 s on a free core).
    assert!(took.as_secs_f64() < 30.0, "investigate took {took:?}");
    let chosen = inv["chosen"].as_str().unwrap();
    for switch in ["extended-bob", "air-drag"] {
        assert!(chosen.contains(switch), "{chosen} lacks {switch}");
    }
    assert_camera_rig_properties(&root(), &truth());
}

#[test]
fn a_stiffer_camera_rig_with_a_lighter_bob_meets_the_same_bars() {
    // Another size than video-rig (60 N/m, a 0.25 kg ball of 6 cm, far from
    // the 2:1 tuning), built from its recipe by `springid synth`.
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("camera-stiff");
    let recipe = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/camera-stiff/recipe.toml");
    synthesize(&SynthOptions {
        recipe,
        out: ds.clone(),
        force: false,
    })
    .unwrap();
    let truth: toml::Value =
        toml::from_str(&std::fs::read_to_string(ds.join("TRUTH.toml")).unwrap()).unwrap();
    assert_camera_rig_properties(&ds, &truth);
}

#[test]
fn calibrate_gives_the_static_stretch_of_the_bob_and_half_the_spring() {
    // At rest the spring carries mu = m + m_s/2 (MODEL.md): the pull test's
    // rs = (mu g - Ft)/k must cover the stretch synth derives from the truth
    // (0.1316 m; leaving out m_s/2 gives 0.1243 m, 20 standard errors off).
    let t = truth();
    let out = tempfile::tempdir().unwrap();
    let run = springid(&[
        "calibrate",
        root().to_str().unwrap(),
        "--json",
        "--fits-dir",
        out.path().to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let doc: Value = serde_json::from_slice(&run.stdout).unwrap();
    let rs = &doc["estimates"]["rs"];
    let ci = rs["ci95"].as_array().unwrap();
    let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
    let truth_rs = t["derived"]["static_stretch_m"].as_float().unwrap();
    assert!(
        lo <= truth_rs && truth_rs <= hi,
        "rs [{lo}, {hi}] vs {truth_rs}"
    );
}

#[test]
fn check_counts_missing_frames_as_gaps_not_as_tracker_jumps() {
    // video-rig with frames 100, 200-201 and 300 dropped (none beside a jump):
    // three gaps, and the recipe's jumps are still the only jumps (their rows
    // moved up by the frames dropped before them).
    let t = truth();
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("video-rig");
    std::fs::create_dir_all(ds.join("runs")).unwrap();
    for f in ["rig.toml", "pull-test.csv", "runs/free-1.toml"] {
        std::fs::copy(root().join(f), ds.join(f)).unwrap();
    }
    let dropped = [100usize, 200, 201, 300];
    // Line 1 is the source note, line 2 the header: frame k is line k + 2.
    let lines: Vec<String> = committed_run()
        .into_iter()
        .enumerate()
        .filter(|(i, _)| *i < 2 || !dropped.contains(&(i - 2)))
        .map(|(_, l)| l)
        .collect();
    std::fs::write(ds.join("runs/free-1.csv"), lines.join("\n") + "\n").unwrap();
    let run = springid(&["check", ds.to_str().unwrap(), "--json"]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let summary: Value = serde_json::from_slice(&run.stdout).unwrap();
    let r = &summary["runs"][0];
    assert_eq!(r["gaps"], 3);
    let expected: Vec<u64> = t["runs"]["free-1"]["jump_frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| {
            let k = v.as_integer().unwrap() as usize;
            (k - dropped.iter().filter(|&&d| d < k).count()) as u64
        })
        .collect();
    let jumps: Vec<u64> = r["tracker_jumps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(jumps, expected);
}

#[test]
fn an_investigation_whose_budget_is_spent_stops_with_no_partial_answer() {
    let ds = springid::data::load_dataset(&root()).unwrap();
    let opts = springid::investigate::InvestigateOptions {
        budget: Some(springid::budget::Budget::new(0.0)),
        ..Default::default()
    };
    // The clock is read before the climb's first step: no step, no result.
    match springid::investigate::investigate(&ds, &opts) {
        Err(springid::investigate::InvestigateError::OverBudget(o)) => {
            assert_eq!((o.done, o.total), (0, 0), "{o:?}")
        }
        Err(e) => panic!("expected OverBudget, got {e}"),
        Ok(inv) => panic!("expected OverBudget, got a result: {:?}", inv.chosen),
    }
}
