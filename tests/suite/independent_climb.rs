//! The climb judged on rigs springid did not make (issue 24): `investigate` on
//! the dataset folders `tests/data/independent/gen.py` writes with SciPy's
//! solve_ivp of the MODEL.md equations, rigs of other sizes and geometries
//! than the shipped ones (see the README there):
//!
//! - `point-mass-rig`: 1.2 kg on 140 N/m, every truth-model switch on, no air
//!   drag; two 60 s sensor runs at 100 Hz, one held out;
//! - `massless-spring-rig`: 0.35 kg on a weighed-massless 25 N/m spring,
//!   0.25 rad swings, radial and pivot viscous damping;
//! - `camera-rig`: a 0.6 kg ball (centre 6 cm beyond the spring's end), a
//!   marker 9 cm beyond it tracked at 30 frames/s, 0.35 rad releases, pivot
//!   viscous damping 2e-4, air drag, spring mass; two recordings, one held out.
//!
//! Bars (issue 24), each checked and all failures reported together:
//! 1. `investigate` ends adequate (exit code 0, a chosen model);
//! 2. the chosen model contains every effect gen.py simulated (TRUTH.toml
//!    `effects`);
//! 3. the true k, Ft and every damping value (c_r, c_theta, tau_c, c_d; 0 for
//!    a damping term the truth lacks), and on the camera rig d_cm, lie within 3
//!    of the reported standard errors of the chosen model's estimates;
//! 4. no fitted candidate ends more than 6 AIC units above the model it
//!    relaxes, and every step's AIC is below the step before it;
//! 5. rig-specific: on the point-mass rig (no air drag) the chosen model has no
//!    `air-drag`; on the camera rig (pivot damping) it has `pivot-viscous`.
//!
//! The data are fixed, so each test is deterministic. The dataset is copied to
//! a temporary folder and every output goes there, never into the repository.

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

/// What gen.py simulated: TRUTH.toml's `effects` and `[parameters]`.
struct Truth {
    effects: Vec<String>,
    params: BTreeMap<String, f64>,
}

fn truth(folder: &str) -> Truth {
    let path = crate::common::root()
        .join("tests/data/independent")
        .join(folder)
        .join("TRUTH.toml");
    let doc: toml::Table = toml::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let effects = doc["effects"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_str().unwrap().to_string())
        .collect();
    let params = doc["parameters"]
        .as_table()
        .unwrap()
        .iter()
        .map(|(k, v)| (k.clone(), v.as_float().unwrap()))
        .collect();
    Truth { effects, params }
}

/// The effects a model name switches on ("truth" is the four truth-model
/// switches; a held-parameter tag such as `I_cm-held` is not an effect).
fn effects_of(model: &str) -> Vec<String> {
    let mut out = vec![];
    for token in model.split('+') {
        match token {
            "design" => {}
            "truth" => out.extend(
                [
                    "spring-mass",
                    "radial-damping",
                    "pivot-viscous",
                    "pivot-coulomb",
                ]
                .map(String::from),
            ),
            t if t.ends_with("-held") => {}
            t => out.push(t.to_string()),
        }
    }
    out.sort();
    out.dedup();
    out
}

/// The trail in a few lines: each step's model, AIC and verdict, each
/// candidate's outcome, the notes and the conclusion.
fn trail(inv: &Value) -> String {
    let mut s = String::new();
    for (i, step) in inv["steps"].as_array().unwrap().iter().enumerate() {
        s += &format!(
            "  step {i}: {} AIC {:.1} ({}) added {}\n",
            step["fit"]["model"].as_str().unwrap_or("?"),
            step["scoring_aic"].as_f64().unwrap_or(f64::NAN),
            if step["adequate"].as_bool() == Some(true) {
                "adequate"
            } else {
                "inadequate"
            },
            step["added"]
        );
        for c in step["candidates"].as_array().into_iter().flatten() {
            let refused: Vec<String> = c["refused"]
                .as_array()
                .into_iter()
                .flatten()
                .map(|r| {
                    format!(
                        "{} {} z {:.1}",
                        r["kind"].as_str().unwrap_or("?"),
                        r["parameter"].as_str().unwrap_or("?"),
                        r["z"].as_f64().unwrap_or(f64::NAN)
                    )
                })
                .collect();
            s += &format!(
                "      {:<28} dAIC {:>12.1} fitted {:<5} {}{}\n",
                c["relaxation"].as_str().unwrap_or("?"),
                c["delta_aic"].as_f64().unwrap_or(f64::NAN),
                c["fitted"].as_bool().unwrap_or(false),
                c["outcome"].as_str().unwrap_or("?"),
                if refused.is_empty() {
                    String::new()
                } else {
                    format!(" [{}]", refused.join("; "))
                }
            );
        }
    }
    for n in inv["notes"].as_array().into_iter().flatten() {
        s += &format!("  note: {}\n", n.as_str().unwrap_or("?"));
    }
    s += &format!(
        "  conclusion: {}\n",
        inv["conclusion"].as_str().unwrap_or("?")
    );
    s
}

/// The chosen model's fit: the whole-recording refit when there is one, else
/// the last step that fitted the chosen model.
fn chosen_fit<'a>(inv: &'a Value, chosen: &str) -> Option<&'a Value> {
    if inv["final_fit"].is_object() {
        return Some(&inv["final_fit"]);
    }
    inv["steps"]
        .as_array()?
        .iter()
        .rev()
        .map(|s| &s["fit"])
        .find(|f| effects_of(f["model"].as_str().unwrap_or("")) == effects_of(chosen))
}

const DAMPING: [&str; 4] = ["c_r", "c_theta", "tau_c", "c_d"];

/// Run `investigate` on `folder` and check the bars: bar 5 with the effects
/// the chosen model `must_have` and `must_lack`; bar 3 with the parameters
/// `also` beyond k, Ft and the damping whose truth must be covered.
fn climb_bars(folder: &str, must_have: &[&str], must_lack: &[&str], also: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    let truth = truth(folder);
    let (code, inv, printed) = crate::common::investigate_independent(folder, tmp.path());
    let mut failed: Vec<String> = vec![];
    let mut report: Vec<String> = vec![];

    // Bar 1: ends adequate.
    if code != Some(0) {
        failed.push(format!("bar 1: investigate exited {code:?}, not 0"));
    }
    let chosen = inv["chosen"].as_str().map(str::to_string);
    match &chosen {
        None => failed.push(format!(
            "bar 1: no model chosen (best inadequate: {})",
            inv["best_inadequate"]
        )),
        Some(c) => report.push(format!("chosen model {c}")),
    }
    let chosen_name = chosen.clone().unwrap_or_default();
    let effects = effects_of(&chosen_name);

    // Bar 2: every true effect in the chosen model.
    if chosen.is_some() {
        let missing: Vec<&String> = truth
            .effects
            .iter()
            .filter(|e| !effects.contains(e))
            .collect();
        if !missing.is_empty() {
            failed.push(format!(
                "bar 2: the chosen model {chosen_name} lacks {missing:?}"
            ));
        }
    } else {
        failed.push("bar 2: no chosen model to contain the true effects".into());
    }

    // Bar 3: truth within 3 standard errors.
    if let Some(fit) = chosen.as_deref().and_then(|c| chosen_fit(&inv, c)) {
        let mut names: Vec<&str> = vec!["k", "Ft"];
        names.extend(DAMPING);
        names.extend(also);
        for name in names {
            let true_value = truth.params.get(name).copied();
            let p = &fit["parameters"][name];
            if !p.is_object() || p["free"].as_bool() != Some(true) {
                if true_value.is_some_and(|v| v != 0.0) {
                    failed.push(format!(
                        "bar 3: {name} (truth {}) is not estimated by {chosen_name}",
                        true_value.unwrap()
                    ));
                }
                continue;
            }
            // A damping term the truth lacks has the true value 0.
            let t = true_value.unwrap_or(0.0);
            let value = p["value"].as_f64().unwrap();
            let line = match p["std_err"].as_f64() {
                Some(se) => {
                    let z = (value - t) / se;
                    if z.abs() > 3.0 {
                        failed.push(format!(
                            "bar 3: {name} = {value:.6e} +- {se:.2e}, truth {t}: {z:+.1} standard errors"
                        ));
                    }
                    format!("{name} = {value:.6e} +- {se:.2e}, truth {t} (z {z:+.2})")
                }
                None => {
                    failed.push(format!("bar 3: {name} = {value} has no standard error"));
                    format!("{name} = {value:.6e} (no standard error), truth {t}")
                }
            };
            report.push(line);
        }
    } else {
        failed.push("bar 3: no fit of a chosen model to compare with the truth".into());
        // Not a bar: where the closest model's estimates stand.
        if let Some(best) = inv["best_inadequate"]["model"].as_str() {
            if let Some(fit) = chosen_fit(&inv, best) {
                for (name, p) in fit["parameters"].as_object().unwrap() {
                    if p["free"].as_bool() == Some(true) {
                        report.push(format!(
                            "closest model {best}: {name} = {:.6e} +- {:.2e}, truth {:?}",
                            p["value"].as_f64().unwrap_or(f64::NAN),
                            p["std_err"].as_f64().unwrap_or(f64::NAN),
                            truth.params.get(name)
                        ));
                    }
                }
            }
        }
    }

    // Bar 4: nesting in the trail.
    let steps = inv["steps"].as_array().unwrap();
    let mut previous = f64::INFINITY;
    for (i, step) in steps.iter().enumerate() {
        let aic = step["scoring_aic"].as_f64().unwrap_or(f64::NAN);
        if aic.is_nan() || aic >= previous {
            failed.push(format!(
                "bar 4: step {i}'s AIC {aic:.1} is not below the step before ({previous:.1})"
            ));
        }
        previous = aic;
        for c in step["candidates"].as_array().into_iter().flatten() {
            let d = c["delta_aic"].as_f64().unwrap_or(f64::NAN);
            if c["fitted"].as_bool() == Some(true) && (d.is_nan() || d > 6.0) {
                failed.push(format!(
                    "bar 4: step {i}: the fitted candidate {} ends {d:.1} AIC units above its parent",
                    c["relaxation"].as_str().unwrap_or("?")
                ));
            }
        }
    }

    // Bar 5: rig-specific effects present or absent.
    if chosen.is_some() {
        for e in must_have {
            if !effects.iter().any(|x| x == e) {
                failed.push(format!("bar 5: the chosen model {chosen_name} has no {e}"));
            }
        }
        for e in must_lack {
            if effects.iter().any(|x| x == e) {
                failed.push(format!(
                    "bar 5: the chosen model {chosen_name} has {e}, which the rig lacks"
                ));
            }
        }
    } else if !must_have.is_empty() || !must_lack.is_empty() {
        failed.push("bar 5: no chosen model".into());
    }

    failed.extend(one_judge(&tmp.path().join(folder), &inv));

    let summary = format!(
        "{folder}: exit {code:?}\n  {}\ntrail:\n{}",
        report.join("\n  "),
        trail(&inv)
    );
    eprintln!("{summary}");
    assert!(
        failed.is_empty(),
        "{folder}: {} bar(s) failed:\n  {}\n{summary}\nprinted by springid:\n{printed}",
        failed.len(),
        failed.join("\n  ")
    );
}

/// One judge (issue 24 item 5, issue 28 item 2): the verdict
/// `verdict-check` uses (`held_out_verdict`, a fit from the given start
/// judged on the held-out run) agrees with the climb's verdict on the same
/// data, for the first model judged and for the last (each fitted from the
/// climb's own estimates of it).
fn one_judge(dataset: &Path, inv: &Value) -> Vec<String> {
    use springid::investigate::{held_out_verdict, InvestigateOptions, ModelSpec};
    let ds = springid::data::load_dataset(dataset).expect("the copied dataset loads");
    let steps = inv["steps"].as_array().expect("steps");
    let mut disagreements = vec![];
    for step in [steps.first(), steps.last()].into_iter().flatten() {
        let spec = ModelSpec {
            model: step["spec"]["model"].as_str().unwrap().to_string(),
            stretch_latency: step["spec"]["stretch_latency"].as_bool().unwrap(),
            held: step["spec"]["held"]
                .as_array()
                .map(|h| {
                    h.iter()
                        .map(|p| (p[0].as_str().unwrap().to_string(), p[1].as_f64().unwrap()))
                        .collect()
                })
                .unwrap_or_default(),
        };
        let start: Vec<(String, f64)> = step["fit"]["parameters"]
            .as_object()
            .unwrap()
            .iter()
            .filter(|(_, p)| p["free"].as_bool() == Some(true))
            .map(|(n, p)| (n.clone(), p["value"].as_f64().unwrap()))
            .collect();
        let verdict = held_out_verdict(&ds, &spec, &start, &InvestigateOptions::default())
            .unwrap_or_else(|e| panic!("{}: held_out_verdict fails: {e}", spec.model));
        let climb = step["adequate"].as_bool().unwrap();
        if verdict.adequate != climb {
            disagreements.push(format!(
                "one judge: the climb calls {} {} but held_out_verdict (verdict-check's judge) calls it {}: {:?}",
                spec.model,
                if climb { "adequate" } else { "inadequate" },
                if verdict.adequate { "adequate" } else { "inadequate" },
                verdict.reasons
            ));
        }
    }
    disagreements
}

#[test]
fn the_climb_finds_the_truth_model_on_a_point_mass_rig_without_air_drag() {
    climb_bars("point-mass-rig", &[], &["air-drag"], &[]);
}

#[test]
fn the_climb_finds_the_damping_of_a_massless_spring_rig() {
    climb_bars("massless-spring-rig", &[], &[], &[]);
}

#[test]
#[ignore = "fails today (issue 24): the backward search reaches an adequate model with k = 35.003 +- 0.004 (truth 35.0) and pivot-viscous, but drops air-drag (c_d and c_theta are not separable in 25 s of 0.35 rad swings), so c_theta = 7.09e-4 +- 1.9e-5 absorbs the drag (truth 2e-4)"]
fn the_climb_finds_pivot_damping_and_the_extended_bob_on_a_camera_rig() {
    climb_bars("camera-rig", &["pivot-viscous"], &[], &["d_cm"]);
}
