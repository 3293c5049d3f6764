//! One spring, three bobs (issue 26 items 3 and 4): the dataset
//! `tests/data/independent/three-bobs`, made by `gen_bobs.py` with SciPy's
//! solve_ivp of the MODEL.md equations (no springid code): a 31 N/m spring
//! filmed with a 0.5, 0.7 and 1.0 kg extended bob in turn (each its own
//! d_cm, I_cm, marker), each video with its own 1-2 % length-calibration
//! error, and a bench pull test.
//!
//! Bars (issue 26), each checked and all failures reported together:
//! 1. the per-bob k values (each bob's runs fitted alone) agree within 3 %
//!    of the joint k, and no bob is flagged by the per-bob test;
//! 2. the joint fit gives one k inside the static range widened by 5 %
//!    (the pull test's 95 % interval, each end moved out by 5 %), and the
//!    held-out fit % is at least 75 on every channel of every validation run;
//! 3. the joint k and Ft, every bob's d_cm and every run's camera scale lie
//!    within 3 reported standard errors of the values gen_bobs.py simulated.
//!
//! Also: the Jacobian of the bobs' own columns, their markers and the
//! camera scales (with its prior rows) against central differences.

use nalgebra::DVector;
use serde_json::Value;
use springid::fit::dynamic::DynamicOptions;
use springid::fit::identify::{prepare, IdentifyRequest};
use springid::fit::{fd, LeastSquaresProblem, RobustLoss};
use springid::model::{Model, SpringPendulum};
use springid::sim::Tolerances;
use std::collections::BTreeMap;
use std::path::PathBuf;

const FOLDER: &str = "three-bobs";
const MODEL: &str = "design+spring-mass+radial-damping+pivot-viscous+extended-bob";

fn folder() -> PathBuf {
    crate::common::root()
        .join("tests/data/independent")
        .join(FOLDER)
}

fn truth() -> toml::Table {
    toml::from_str(&std::fs::read_to_string(folder().join("TRUTH.toml")).unwrap()).unwrap()
}

#[test]
fn jacobian_of_bob_terms_and_camera_scales_matches_central_differences() {
    let ds = springid::data::load_dataset(&folder()).expect("three-bobs loads");
    let req = IdentifyRequest {
        model: SpringPendulum::from_name(MODEL).unwrap(),
        runs: vec![],
        free: None,
        values: vec![("k".into(), 31.0), ("Ft".into(), 0.6), ("m_s".into(), 0.03)],
        offsets: false,
        priors: vec![],
        noise: BTreeMap::new(),
        loss: RobustLoss::Squared,
        latency: vec![],
        options: DynamicOptions::default(),
    };
    let prepared = prepare(&ds, &req).expect("prepares");
    let mut setup = prepared.setup;
    // k, Ft and m_s free as well, so the shared columns are checked beside
    // the bobs' own ones.
    for name in ["k", "Ft", "m_s"] {
        let j = req.model.param_index(name).unwrap();
        if !setup.free.contains(&j) {
            setup.free.push(j);
        }
    }
    let set = setup.bobs.as_ref().expect("the runs declare their bobs");
    assert_eq!(set.bobs.len(), 3, "three bobs");
    assert!(set
        .bobs
        .iter()
        .all(|b| b.marker.as_ref().is_some_and(|m| m.free)));
    assert!(setup
        .runs
        .iter()
        .all(|r| r.scale.as_ref().is_some_and(|s| s.free)));
    let tol = Tolerances {
        rtol: 1e-12,
        atol: 1e-14,
        ..Tolerances::default()
    };
    let problem = springid::fit::dynamic::DynamicProblem::new(&req.model, &setup, 2.0, tol);
    // Away from the start values, so no column is degenerate (d_cm, I_cm and
    // the markers off their bounds, the scales off 1).
    let mut x = problem.start();
    let bounds = problem.bounds();
    for (k, v) in x.iter_mut().enumerate() {
        let step = 1e-2 * (1.0 + (k % 5) as f64) * v.abs().max(1e-2);
        *v += step;
        if bounds.upper[k].is_finite() {
            *v = v.min(bounds.upper[k] - 1e-3 * (bounds.upper[k] - bounds.lower[k]));
        }
    }
    let e = problem.evaluate(&x, true).expect("evaluates");
    let dense = e.jacobian.expect("asked for").to_dense();
    let x_vec = DVector::from_column_slice(x.as_slice());
    let numeric = fd::jacobian(
        |q| problem.evaluate(q, false).map(|e| e.residuals),
        &x_vec,
        None,
    )
    .expect("finite differences evaluate");
    let discrepancy = fd::check_jacobian(&dense, &numeric, &e.residuals, &x_vec);
    // As in fit_jacobian.rs: a wrong sign, column or block would be off by O(1).
    assert!(
        discrepancy < 1e-4,
        "analytic vs central-difference Jacobian: worst discrepancy {discrepancy:e}"
    );
    // The scale priors are rows of their own: (s - 1) / sd.
    assert_eq!(
        problem.n_residuals(),
        setup
            .runs
            .iter()
            .map(|r| r.channels.len() * r.time_s.iter().take_while(|&&t| t <= 2.0).count())
            .sum::<usize>()
            + setup.runs.len()
    );
}

fn est(fit: &Value, name: &str) -> Option<(f64, f64)> {
    let p = &fit["parameters"][name];
    Some((p["value"].as_f64()?, p["std_err"].as_f64()?))
}

#[test]
fn three_bobs_on_one_spring_give_one_k() {
    let tmp = tempfile::tempdir().unwrap();
    let (code, inv, printed) = crate::common::investigate_independent(FOLDER, tmp.path());
    let truth = truth();
    let mut failures: Vec<String> = vec![];
    if code != Some(0) {
        failures.push(format!("investigate exited {code:?}"));
    }
    let steps = inv["steps"].as_array().expect("steps");
    let step = steps
        .iter()
        .rev()
        .find(|s| s["adequate"].as_bool() == Some(true))
        .or(steps.last())
        .expect("a step");
    let fit = &step["fit"];
    let model = fit["model"].as_str().unwrap_or("?").to_string();

    // Bar 1: per-bob k within 3 % of the joint, none flagged.
    let check = &fit["per_bob_k"];
    let joint_k = check["joint"]["value"].as_f64().unwrap_or(f64::NAN);
    let mut per_bob = String::new();
    for b in check["bobs"].as_array().into_iter().flatten() {
        let k = b["k"]["value"].as_f64().unwrap_or(f64::NAN);
        per_bob += &format!(
            " {} k = {k:.3} +- {:.3} (z {:.2});",
            b["bob"].as_str().unwrap_or("?"),
            b["k"]["std_err"].as_f64().unwrap_or(f64::NAN),
            b["z"].as_f64().unwrap_or(f64::NAN)
        );
        let rel = 100.0 * (k - joint_k).abs() / joint_k;
        if rel.is_nan() || rel > 3.0 {
            failures.push(format!(
                "bar 1: bob {} k = {k:.3} is {rel:.2} % from the joint {joint_k:.3}",
                b["bob"]
            ));
        }
    }
    if check["bobs"].as_array().map_or(0, Vec::len) != 3 {
        failures.push(format!("bar 1: per-bob k for 3 bobs expected, got {check}"));
    }
    if check["disagreeing"]
        .as_array()
        .is_some_and(|d| !d.is_empty())
    {
        failures.push(format!("bar 1: bobs flagged: {}", check["disagreeing"]));
    }

    // Bar 2: the joint k in the static range widened by 5 %; fit % >= 75.
    let pull = &inv["pull_test"]["k"]["ci95"];
    let (lo, hi) = (
        pull[0].as_f64().unwrap_or(f64::NAN) * 0.95,
        pull[1].as_f64().unwrap_or(f64::NAN) * 1.05,
    );
    let (k, k_se) = est(fit, "k").unwrap_or((f64::NAN, f64::NAN));
    if !(lo <= k && k <= hi) {
        failures.push(format!(
            "bar 2: joint k = {k:.3} outside [{lo:.3}, {hi:.3}]"
        ));
    }
    let mut fits = String::new();
    for run in step["runs"].as_array().into_iter().flatten() {
        if run["role"].as_str() != Some("validate") {
            continue;
        }
        for c in run["channels"].as_array().into_iter().flatten() {
            let pct = c["assessment"]["statistics"]["fit_percent"]
                .as_f64()
                .unwrap_or(f64::NAN);
            fits += &format!(
                " {}/{} {pct:.1} %;",
                run["run"].as_str().unwrap_or("?"),
                c["channel"].as_str().unwrap_or("?")
            );
            if pct.is_nan() || pct < 75.0 {
                failures.push(format!(
                    "bar 2: held-out fit {pct:.1} % on {} {}",
                    run["run"], c["channel"]
                ));
            }
        }
    }
    if fits.is_empty() {
        failures.push("bar 2: no validation run was judged".into());
    }

    // Bar 3: the truth within 3 reported standard errors.
    let within = |name: &str, true_value: f64, failures: &mut Vec<String>| match est(fit, name) {
        Some((v, se)) if (v - true_value).abs() <= 3.0 * se => {}
        Some((v, se)) => failures.push(format!(
            "bar 3: {name} = {v:.6} +- {se:.2e}, truth {true_value} ({:.1} se)",
            (v - true_value).abs() / se
        )),
        None => failures.push(format!("bar 3: no {name} with a standard error")),
    };
    for name in ["k", "Ft"] {
        within(
            name,
            truth["parameters"][name].as_float().unwrap(),
            &mut failures,
        );
    }
    for (bob, terms) in truth["bobs"].as_table().unwrap() {
        within(
            &format!("d_cm@{bob}"),
            terms["d_cm"].as_float().unwrap(),
            &mut failures,
        );
    }
    for (run, t) in truth["runs"].as_table().unwrap() {
        if t["role"].as_str() == Some("estimate") {
            within(
                &format!("scale@{run}"),
                t["camera_scale"].as_float().unwrap(),
                &mut failures,
            );
        }
    }
    assert!(
        failures.is_empty(),
        "{}\nmodel {model}: joint k = {k:.3} +- {k_se:.3}; static range widened [{lo:.3}, {hi:.3}];{per_bob}\nheld-out fit:{fits}\n{printed}",
        failures.join("\n")
    );
}
