//! Parameters whose value depends on a choice the data do not make.
//!
//! The backward check removes a term the likelihood-ratio test does not
//! need. The model with it was adequate too, and the test could not tell
//! the two apart; a removal is a decision, not a measurement. Where two
//! terms stand in for each other (air drag for radial and pivot damping on a
//! camera rig), the parameters that remain take another value in each model,
//! and the chosen model's interval, conditional on the term being absent,
//! can exclude the value the model with the term gives. Such a parameter is
//! reported with the span of its 95 % intervals over the models the data
//! support equally (the chosen model and the adequate models the backward
//! check reduced to it): nothing is reported with an interval that excludes
//! the value it takes where the removed term is free.

use super::*;

/// One parameter whose interval depends on the model chosen.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct ModelDependence {
    /// The parameter.
    pub parameter: String,
    /// Its unit.
    pub unit: String,
    /// Its estimate in the chosen model.
    pub chosen: crate::estimate::Estimate,
    /// The span of its 95 % intervals over the chosen model and the models
    /// the data could not tell from it: the interval to read.
    pub ci95_across_models: [f64; 2],
    /// Those models: label, the parameter's estimate, its 95 % interval.
    pub models: Vec<SupportedValue>,
}

/// A parameter's value in one of the models the data support equally.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct SupportedValue {
    /// The model.
    pub model: String,
    /// The relaxations it has beyond the chosen model.
    pub with: Vec<String>,
    /// The likelihood-ratio test of the chosen model against it: not
    /// significant at the selection level.
    pub p_value: f64,
    /// The parameter's estimate there.
    pub value: f64,
    /// Its 95 % interval there (the profile interval where one was computed:
    /// it ends at a physical bound).
    pub ci95: Option<[f64; 2]>,
}

/// The adequate models the backward check reduced to the chosen one, with
/// the relaxations each has beyond it, that the likelihood-ratio test of
/// the chosen model against them does not reject at `level`.
fn supported_alternatives(steps: &[ModelStep], level: f64) -> Vec<(&ModelStep, Vec<String>, f64)> {
    let Some(c) = steps.iter().rposition(|s| s.adequate) else {
        return vec![];
    };
    let chosen = &steps[c].fit;
    let mut out = vec![];
    let mut with: Vec<String> = vec![];
    let mut j = c;
    while j > 0 && steps[j - 1].adequate {
        let Some(removed) = &steps[j].removed else {
            break;
        };
        with.push(removed.clone());
        let test = select::RatioTest::of(chosen.objective, &steps[j - 1].fit, chosen.n_estimated);
        if !test.passes(level) {
            out.push((&steps[j - 1], with.clone(), test.p_value));
        }
        j -= 1;
    }
    out
}

/// An estimate's 95 % interval: the profile's where it has both ends (it
/// respects the physical bounds), else the Wald interval.
fn interval(e: &crate::estimate::Estimate) -> Option<[f64; 2]> {
    match e.ci95_profile {
        Some([Some(lo), Some(hi)]) => Some([lo, hi]),
        _ => e.ci95,
    }
}

/// Every free parameter of the chosen model whose 95 % interval excludes
/// its estimate in a model the data support equally (`level`: the
/// selection level of the likelihood-ratio test).
pub(super) fn model_dependence(steps: &[ModelStep], level: f64) -> Vec<ModelDependence> {
    let Some(chosen) = chosen_step(steps) else {
        return vec![];
    };
    let alternatives = supported_alternatives(steps, level);
    let fit = &chosen.fit;
    let mut out = vec![];
    for name in &fit.parameter_order {
        let est = &fit.parameters[name];
        let Some(ci) = interval(est).filter(|_| est.is_free()) else {
            continue;
        };
        let models: Vec<SupportedValue> = alternatives
            .iter()
            .filter_map(|(step, with, p)| {
                let e = step.fit.parameters.get(name).filter(|e| e.is_free())?;
                Some(SupportedValue {
                    model: step.spec.label(),
                    with: with.clone(),
                    p_value: *p,
                    value: e.value,
                    ci95: interval(e),
                })
            })
            .collect();
        if !models.iter().any(|m| m.value < ci[0] || m.value > ci[1]) {
            continue;
        }
        let span = models.iter().fold(ci, |[lo, hi], m| {
            let [a, b] = m.ci95.unwrap_or([m.value, m.value]);
            [lo.min(a), hi.max(b)]
        });
        out.push(ModelDependence {
            parameter: name.clone(),
            unit: est.unit.clone(),
            chosen: est.clone(),
            ci95_across_models: span,
            models,
        });
    }
    out
}

/// The sentence the conclusion carries (empty when nothing depends).
pub(super) fn sentence(dependence: &[ModelDependence]) -> String {
    use crate::numfmt::{fmt_ci, fmt_p_value, fmt_sig, fmt_value_unc};
    if dependence.is_empty() {
        return String::new();
    }
    let parts: Vec<String> = dependence
        .iter()
        .map(|d| {
            let alt: Vec<String> = d
                .models
                .iter()
                .map(|m| {
                    format!(
                        "{} {} with {} (p = {} against it)",
                        fmt_sig(m.value, 3),
                        d.unit,
                        m.with.join(" and "),
                        fmt_p_value(m.p_value)
                    )
                })
                .collect();
            let chosen = match d.chosen.std_err {
                Some(se) => fmt_value_unc(d.chosen.value, se, &d.unit),
                None => format!("{} {}", fmt_sig(d.chosen.value, 3), d.unit),
            };
            let [lo, hi] = d.ci95_across_models;
            format!(
                "{} is {chosen} in the chosen model but {}; read it as {}",
                d.parameter,
                alt.join(", "),
                fmt_ci(lo, hi, &d.unit)
            )
        })
        .collect();
    format!(
        " The data do not choose between the chosen model and the adequate larger one(s) the backward check reduced it from (the likelihood-ratio test does not reject it against them), and some estimates depend on the choice: {}.",
        parts.join("; ")
    )
}
