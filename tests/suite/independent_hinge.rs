//! The hinged bob in the climb, judged on one hook rig that springid did not
//! make (issue 27's bars): `tests/data/independent/gen_hook.py` simulates a
//! 0.35 kg bottle on an eye-bolt hung on a hook at the end of a 22 N/m spring
//! with SciPy (its own Lagrangian, numpy mass-matrix solves), and writes it
//! three ways:
//!
//! - `hook-sensors`: the bottle swings about the hook; the spring's stretch
//!   and angle sensors at 100 Hz;
//! - `hook-camera`: the same, filmed at 30 frames/s, the marker on the
//!   bottle's base;
//! - `hook-locked`: the hook wired shut (an extended bob), filmed; its
//!   rig.toml still declares the hook.
//!
//! Bars, each checked and all failures reported together:
//! 1. `investigate` ends adequate (exit code 0, a chosen model);
//! 2. the chosen model has the hinge where the bob swings on it, and has the
//!    fixed extended bob and no hinge where the hook is locked;
//! 3. k lies within 1 % of the truth, and within 3 of its reported standard
//!    errors;
//! 4. on a hinged rig, the held-out fit % of every channel lies within 3
//!    points of the noise-limited ideal: the fit % the true trajectory itself
//!    scores, `100 (1 - sigma sqrt(n) / |y - mean y|)`, with sigma the noise
//!    gen_hook.py added (TRUTH.toml) and y the recorded channel.

use serde_json::Value;

/// TRUTH.toml of an independent rig.
fn truth(folder: &str) -> toml::Table {
    let path = crate::common::root()
        .join("tests/data/independent")
        .join(folder)
        .join("TRUTH.toml");
    toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The noise gen_hook.py added to a channel.
fn channel_noise(truth: &toml::Table, channel: &str) -> f64 {
    let key = match channel {
        "x_m" | "y_m" => "noise_camera_m",
        "stretch_m" => "noise_stretch_m",
        "angle_rad" => "noise_angle_rad",
        other => panic!("no noise for channel {other}"),
    };
    truth[key].as_float().unwrap()
}

/// A recorded channel of a run, read from the rig's own csv.
fn recorded(folder: &str, run: &str, channel: &str) -> Vec<f64> {
    let path = crate::common::root()
        .join("tests/data/independent")
        .join(folder)
        .join("runs")
        .join(format!("{run}.csv"));
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == channel).unwrap();
    lines
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect()
}

/// The fit % the true trajectory scores on `y` under noise `sigma`.
fn ideal_fit_percent(y: &[f64], sigma: f64) -> f64 {
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let spread = y.iter().map(|v| (v - mean).powi(2)).sum::<f64>().sqrt();
    100.0 * (1.0 - sigma * (y.len() as f64).sqrt() / spread)
}

/// The step of the trail the chosen model was judged at (its label: the
/// model, `+stretch-latency`, `+<name>-held` for each held parameter).
fn chosen_step<'a>(inv: &'a Value, chosen: &str) -> Option<&'a Value> {
    inv["steps"].as_array()?.iter().rev().find(|s| {
        let spec = &s["spec"];
        let mut label = spec["model"].as_str().unwrap_or("").to_string();
        if spec["stretch_latency"].as_bool() == Some(true) {
            label.push_str("+stretch-latency");
        }
        for h in spec["held"].as_array().into_iter().flatten() {
            label.push_str(&format!("+{}-held", h[0].as_str().unwrap_or("")));
        }
        s["adequate"].as_bool() == Some(true) && label == chosen
    })
}

fn hinge_bars(folder: &str, hinged: bool) {
    let tmp = tempfile::tempdir().unwrap();
    let truth = truth(folder);
    let (code, inv, printed) = crate::common::investigate_independent(folder, tmp.path());
    let mut failed: Vec<String> = vec![];
    let mut report: Vec<String> = vec![];
    if code != Some(0) {
        failed.push(format!("bar 1: investigate exited {code:?}, not 0"));
    }
    let chosen = inv["chosen"].as_str().unwrap_or("").to_string();
    report.push(format!("chosen model {chosen:?}"));
    let parts: Vec<&str> = chosen.split('+').collect();
    let (has_hinge, has_fixed) = (
        parts.contains(&"hinged-bob"),
        parts.contains(&"extended-bob"),
    );
    if chosen.is_empty() {
        failed.push("bar 1: no model chosen".into());
    } else if hinged && !has_hinge {
        failed.push(format!(
            "bar 2: the bob swings on its hook, and {chosen} has no hinge"
        ));
    } else if !hinged && (has_hinge || !has_fixed) {
        failed.push(format!(
            "bar 2: the hook is locked, and {chosen} is not the fixed extended bob without a hinge"
        ));
    }
    let true_k = truth["parameters"]["k"].as_float().unwrap();
    // The refit on the whole recording when there is one, else the chosen
    // step's fit.
    let step = chosen_step(&inv, &chosen);
    let fit = match &inv["final_fit"] {
        f if f.is_object() => f,
        _ => step.map_or(&Value::Null, |s| &s["fit"]),
    };
    let k = &fit["parameters"]["k"];
    match (k["value"].as_f64(), k["std_err"].as_f64()) {
        (Some(v), Some(se)) => {
            let (rel, z) = ((v - true_k) / true_k, (v - true_k) / se);
            report.push(format!(
                "k = {v:.5} +- {se:.2e}, truth {true_k} ({:+.3} %, z {z:+.2})",
                100.0 * rel
            ));
            if rel.abs() > 0.01 || z.abs() > 3.0 {
                failed.push(format!("bar 3: k = {v} +- {se} against the truth {true_k}"));
            }
        }
        _ => failed.push("bar 3: no estimate of k with a standard error".into()),
    }
    if hinged {
        match step {
            None => failed.push("bar 4: no adequate step of the chosen model".into()),
            Some(step) => {
                for run in step["runs"].as_array().unwrap() {
                    if run["role"] != "validate" {
                        continue;
                    }
                    let name = run["run"].as_str().unwrap();
                    for ch in run["channels"].as_array().unwrap() {
                        let channel = ch["channel"].as_str().unwrap();
                        let fit = ch["assessment"]["statistics"]["fit_percent"]
                            .as_f64()
                            .unwrap();
                        let y = recorded(folder, name, channel);
                        let ideal = ideal_fit_percent(&y, channel_noise(&truth, channel));
                        report.push(format!(
                            "{name} {channel}: fit {fit:.2} %, ideal {ideal:.2} %"
                        ));
                        if (fit - ideal).abs() > 3.0 {
                            failed.push(format!(
                                "bar 4: {name} {channel}: held-out fit {fit:.2} % against the ideal {ideal:.2} %"
                            ));
                        }
                    }
                }
            }
        }
    }
    let summary = format!("{folder}: exit {code:?}\n  {}", report.join("\n  "));
    eprintln!("{summary}");
    assert!(
        failed.is_empty(),
        "{folder}: {} bar(s) failed:\n  {}\n{summary}\nprinted by springid:\n{printed}",
        failed.len(),
        failed.join("\n  ")
    );
}

#[test]
fn the_climb_finds_the_hinge_of_a_bob_swinging_on_its_hook_from_the_springs_sensors() {
    hinge_bars("hook-sensors", true);
}

#[test]
fn the_climb_keeps_a_bob_on_a_locked_hook_fixed() {
    hinge_bars("hook-locked", false);
}

#[test]
fn the_climb_finds_the_hinge_of_a_bob_swinging_on_its_hook_on_camera() {
    hinge_bars("hook-camera", true);
}

/// A bob on a hook is not searched for a hand release: its own swing about
/// the hook misses the two free-motion equations the test fits, so the
/// hook-camera bottle, released at rest (gen_hook.py), was taken to be in
/// the hand for its first 2.2 s and those frames would have been cut from a
/// run without an `[initial]`. `check` and `fit` say why it is not looked for.
#[test]
fn a_bob_on_a_hook_released_at_rest_keeps_its_first_frames() {
    let tmp = tempfile::tempdir().unwrap();
    let src = crate::common::root().join("tests/data/independent/hook-camera");
    let ds = tmp.path().join("hook");
    std::fs::create_dir_all(ds.join("runs")).unwrap();
    for f in ["rig.toml", "pull-test.csv"] {
        std::fs::copy(src.join(f), ds.join(f)).unwrap();
    }
    for run in ["release-1", "release-2"] {
        std::fs::copy(
            src.join(format!("runs/{run}.csv")),
            ds.join(format!("runs/{run}.csv")),
        )
        .unwrap();
        let toml = std::fs::read_to_string(src.join(format!("runs/{run}.toml"))).unwrap();
        let without_initial = toml.split("[initial]").next().unwrap();
        std::fs::write(ds.join(format!("runs/{run}.toml")), without_initial).unwrap();
    }
    let check = crate::common::stdout_ok(&crate::common::springid(tmp.path(), &["check", "hook"]));
    assert!(check.contains("hand release not looked for"), "{check}");
    assert!(!check.contains("moved by hand"), "{check}");
    let out = crate::common::springid(
        tmp.path(),
        &[
            "fit",
            "hook",
            "--model",
            "design+spring-mass+radial-damping+air-drag+hinged-bob",
            "--json",
        ],
    );
    let doc = crate::common::fit_stdout_json(&out);
    let warnings: Vec<&str> = doc["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(Value::as_str)
        .collect();
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("hand release not looked for")),
        "{warnings:?}"
    );
    assert!(
        !warnings.iter().any(|w| w.contains("moved by hand")),
        "{warnings:?}"
    );
    // 751 frames of release-1 (the estimation run), two coordinates each.
    assert_eq!(
        doc["n_samples"].as_u64(),
        Some(2 * 751),
        "every frame is fitted"
    );
}
