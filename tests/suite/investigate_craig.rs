//! The main job on the shipped dataset: the loop rejects the design model with a
//! physical diagnosis, climbs the hierarchy, accepts a model whose parameters
//! agree with TRUTH.toml, and reproduces the committed fits and report numbers.

use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn truth() -> toml::Value {
    let text = std::fs::read_to_string("datasets/craig-2017/TRUTH.toml").unwrap();
    text.parse().unwrap()
}

fn num(v: &Value, path: &[&str]) -> f64 {
    let mut x = v;
    for p in path {
        x = &x[*p];
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("{path:?} is not a number: {x}"))
}

#[test]
fn investigation_of_craig_2017_reaches_an_adequate_model_and_reproduces_the_committed_numbers() {
    let out = tempfile::tempdir().unwrap();
    let fits = out.path().join("fits");
    let reports = out.path().join("reports");
    let run = Command::new(env!("CARGO_BIN_EXE_springid"))
        .args(["investigate", "datasets/craig-2017", "--fits-dir"])
        .arg(&fits)
        .arg("--reports-dir")
        .arg(&reports)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let inv: Value = serde_json::from_str(
        &std::fs::read_to_string(fits.join("craig-2017/investigation.json")).unwrap(),
    )
    .unwrap();

    // The design model is rejected, with a diagnosis in physical terms.
    let steps = inv["steps"].as_array().unwrap();
    assert_eq!(steps[0]["spec"]["model"], "design");
    assert_eq!(steps[0]["adequate"], false);
    let diagnoses: Vec<&str> = steps[0]["diagnoses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d.as_str().unwrap())
        .collect();
    assert!(
        diagnoses.iter().any(|d| d.contains("damping")),
        "no damping diagnosis for the design model: {diagnoses:?}"
    );
    // Each step relaxes exactly one assumption and lowers the AIC.
    for w in steps.windows(2) {
        assert!(w[1]["added"].is_string());
        assert!(num(&w[1], &["scoring_aic"]) < num(&w[0], &["scoring_aic"]));
    }
    // Every fit carries the pull test as a prior.
    for s in steps {
        let priors = s["fit"]["provenance"]["options"]["priors"]
            .as_str()
            .unwrap();
        assert!(
            priors.contains("pull test"),
            "{}: priors {priors}",
            s["spec"]
        );
    }
    // The design model's robust loss down-weights most samples: the model is
    // wrong, not the sensor, so the step is a plain least-squares refit.
    assert!(!steps[0]["overreach"].as_array().unwrap().is_empty());
    assert_eq!(steps[0]["fit"]["provenance"]["options"]["loss"], "Squared");

    // The last step is adequate and recovers the truth within its intervals.
    let last = steps.last().unwrap();
    assert_eq!(last["adequate"], true, "{}", last["verdict"]);
    assert_eq!(
        inv["chosen"],
        last["spec"]["model"].as_str().unwrap().to_string() + "+stretch-latency"
    );
    let t = truth();
    let params = &last["fit"]["parameters"];
    for (name, key) in [
        ("k", "k_N_per_m"),
        ("Ft", "pretension_N"),
        ("c_r", "c_r_N_s_per_m"),
        ("c_theta", "c_theta_N_m_s_per_rad"),
        ("tau_c", "tau_c_N_m"),
        ("k3", "k3_N_per_m3"),
    ] {
        let truth = t["parameters"][key].as_float().unwrap();
        let ci = &params[name]["ci95"];
        let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
        assert!(
            lo <= truth && truth <= hi,
            "{name}: truth {truth} outside [{lo}, {hi}]"
        );
    }
    // The adequate model handles only the sensor drop-outs robustly, raises
    // no objection, and its dynamic k agrees with the pull test's cubic law.
    assert!(last["overreach"].as_array().unwrap().is_empty());
    assert!(
        last["objections"].as_array().unwrap().is_empty(),
        "{}",
        last["objections"]
    );
    let k = last["static_beside_dynamic"]
        .as_array()
        .unwrap()
        .iter()
        .find(|b| b["parameter"] == "k")
        .expect("k beside the pull test");
    assert!(num(k, &["z"]).abs() < 3.0, "{k}");
    assert!(inv["conclusion"]
        .as_str()
        .unwrap()
        .contains("beside the pull test"));
    let lat = &last["fit"]["latency"]["stretch_m"]["ci95"];
    let true_lat = t["sensors"]["stretch"]["latency_s"].as_float().unwrap();
    assert!(lat[0].as_f64().unwrap() <= true_lat && true_lat <= lat[1].as_f64().unwrap());

    // The committed results are what the toolkit produces now.
    let committed: Value = serde_json::from_str(
        &std::fs::read_to_string("fits/craig-2017/investigation.json").unwrap(),
    )
    .unwrap();
    let c_steps = committed["steps"].as_array().unwrap();
    assert_eq!(c_steps.len(), steps.len());
    for (a, b) in steps.iter().zip(c_steps) {
        assert_eq!(a["spec"], b["spec"]);
        assert_eq!(a["adequate"], b["adequate"]);
        let (x, y) = (num(&a["fit"], &["aic"]), num(&b["fit"], &["aic"]));
        assert!((x - y).abs() <= 1e-6 * y.abs(), "AIC {x} vs committed {y}");
        for (name, p) in a["fit"]["parameters"].as_object().unwrap() {
            let (x, y) = (
                num(p, &["value"]),
                num(&b["fit"]["parameters"][name], &["value"]),
            );
            assert!(
                (x - y).abs() <= 1e-6 * y.abs().max(1e-9),
                "{name}: {x} vs committed {y}"
            );
        }
    }
    for file in ["index.html", "summary.md", "decay-classic-swing-decay.png"] {
        assert!(
            Path::new("reports/craig-2017").join(file).exists(),
            "{file} is not committed"
        );
        assert!(reports.join("craig-2017").join(file).exists());
    }
}
