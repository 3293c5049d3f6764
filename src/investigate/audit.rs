//! After the climb: the conclusion of the steps, the audit of the chosen
//! model against the design values.

use super::*;
use crate::data::Channel;

/// Largest residual RMS over noise floor among a step's judged channels
/// (validation runs when it has them), and where.
pub(super) fn worst_noise_ratio(step: &ModelStep) -> Option<(f64, String)> {
    let validation = step.runs.iter().any(|r| r.role == Role::Validate);
    step.runs
        .iter()
        .filter(|r| !validation || r.role == Role::Validate)
        .flat_map(|r| {
            r.channels.iter().map(move |c| {
                let s = &c.assessment.statistics;
                (s.residual_rms / s.sigma, format!("{} {}", r.run, c.channel))
            })
        })
        .filter(|(x, _)| x.is_finite())
        .max_by(|a, b| a.0.total_cmp(&b.0))
}

/// The conclusion in words, and the closest model when none is adequate.
/// With a final fit (after a split in time), the chosen model's numbers and
/// objections are that fit's.
pub(super) fn conclude(
    steps: &[ModelStep],
    final_fit: Option<&final_fit::FinalFit>,
) -> (String, Option<BestInadequate>) {
    fn objections_of<'a>(s: &'a ModelStep, f: Option<&'a final_fit::FinalFit>) -> &'a [Objection] {
        match f {
            Some(f) if s.adequate => &f.objections,
            _ => &s.objections,
        }
    }
    let questioned = |s: &ModelStep| {
        if objections_of(s, final_fit).is_empty() {
            String::new()
        } else {
            format!(
                " Its estimates are in question: {}.",
                objections_of(s, final_fit)
                    .iter()
                    .map(Objection::sentence)
                    .collect::<Vec<_>>()
                    .join("; ")
            )
        }
    };
    let calibration_words = |s: &ModelStep| {
        match final_fit {
            Some(f) if s.adequate => &f.static_beside_dynamic,
            _ => &s.static_beside_dynamic,
        }
        .iter()
            .find(|b| b.parameter == "k")
            .map(|b| {
                // The report's one number style (uncertainty by the PDG rule, the
                // value to its place): a fixed two decimals printed "30.60 +- 0.00".
                use crate::numfmt::fmt_value_unc;
                // Which of the pull test's readings, so its k is defined where it first appears.
                let law = s
                    .calibration
                    .as_ref()
                    .map(|c| format!(" (the k of {})", c.law.words()))
                    .unwrap_or_default();
                format!(
                    " Its dynamic k = {} beside the pull test's {}{law}: {:+.2} % ({:.1} combined standard errors).",
                    fmt_value_unc(b.dynamic_value.0, b.dynamic_value.1.unwrap_or(f64::NAN), "N/m"),
                    fmt_value_unc(b.static_value.0, b.static_value.1, "N/m"),
                    100.0 * b.relative_difference,
                    b.z.abs()
                )
            })
            .unwrap_or_default()
    };
    if let Some(step) = chosen_step(steps) {
        // The way there: relaxations added (forward) and terms the backward
        // check removed, from the first model judged.
        let path: Vec<String> = steps
            .iter()
            .filter_map(|s| match (&s.added, &s.removed) {
                (Some(a), _) => Some(a.clone()),
                (None, Some(r)) => Some(format!("without {r}")),
                _ => None,
            })
            .collect();
        let from = match steps.first() {
            Some(s) if s.spec.model != "design" => {
                format!("the fullest model, {},", s.spec.label())
            }
            _ => "the design model".to_string(),
        };
        let refit = final_fit.map_or(String::new(), |f| {
            format!(
                " Its parameters are reported from its refit on the whole recording ({}), after the choice on the held-out part{}.",
                f.runs.join(", "),
                if f.on_bound.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; {} returned to its bound there and is held on it",
                        f.on_bound.iter().map(|b| b.parameter.as_str()).collect::<Vec<_>>().join(", ")
                    )
                }
            )
        });
        let text = format!(
            "The chosen model is {}: it is adequate, on the held-out run(s) its residuals are at the noise floor \
             and white. It was reached from {} in {} {}: {}.{}{}{}",
            step.spec.label(),
            from,
            path.len(),
            if steps.iter().any(|s| s.removed.is_some()) { "step(s)" } else { "relaxation(s)" },
            if path.is_empty() { "none".to_string() } else { path.join(", then ") },
            refit,
            calibration_words(step),
            questioned(step)
        );
        return (text, None);
    }
    let Some((step, (ratio, channel))) = steps
        .iter()
        .filter_map(|s| worst_noise_ratio(s).map(|w| (s, w)))
        .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
    else {
        return (
            "No model of the hierarchy could be judged: no run-channel had residual statistics."
                .into(),
            None,
        );
    };
    let found = effects(&step.symptoms);
    let pointing = if found.is_empty() {
        "Its residual diagnoses find no single physical signature (no decay-rate, frequency, dry-friction or \
         latency pattern): what is missing lies outside the switches of this hierarchy."
            .to_string()
    } else {
        format!(
            "Its residuals point to {}.",
            found
                .iter()
                .map(|e| e.words())
                .collect::<Vec<_>>()
                .join("; ")
        )
    };
    let estimates = misfit_estimates(step, steps);
    let robust_words = robust_sentence(&estimates);
    let text = format!(
        "No model of the hierarchy is adequate. The closest is {}: its residuals are still {:.1} times the noise \
         floor ({}). {}{}{}{}",
        step.spec.label(),
        ratio,
        channel,
        pointing,
        calibration_words(step),
        questioned(step),
        robust_words
    );
    (
        text,
        Some(BestInadequate {
            model: step.spec.label(),
            noise_ratio: ratio,
            worst_channel: channel,
            effects: found,
            estimates,
        }),
    )
}

/// The intervals to believe for an inadequate model, in a sentence.
fn robust_sentence(estimates: &[MisfitEstimate]) -> String {
    use crate::numfmt::fmt_value_unc;
    let listed: Vec<String> = estimates
        .iter()
        .filter_map(|e| {
            let se = e.robust_std_err?;
            Some(format!(
                "{} = {}{}",
                e.parameter,
                fmt_value_unc(e.value, se, &e.unit),
                if e.stable_across_models {
                    ""
                } else {
                    " (moves between the last models: not robust to the misfit)"
                }
            ))
        })
        .collect();
    if listed.is_empty() {
        return String::new();
    }
    format!(
        " Its residuals are coloured, so its usual standard errors are too narrow; the ones to believe come from the time-block sandwich covariance: {}.",
        listed.join(", ")
    )
}

/// The free physical parameters of an inadequate step with their sandwich
/// intervals, and whether the last three models of the climb agree on each.
fn misfit_estimates(step: &ModelStep, steps: &[ModelStep]) -> Vec<MisfitEstimate> {
    let last: Vec<&FitSummary> = steps.iter().rev().take(3).map(|s| &s.fit).collect();
    let fit = &step.fit;
    fit.parameter_order
        .iter()
        .filter_map(|name| {
            let p = fit.parameters.get(name).filter(|p| p.is_free())?;
            let robust = fit.robust_std_err.get(name).copied();
            let spread_ok = |other: &&FitSummary| {
                let (Some(q), Some(a), Some(b)) = (
                    other.parameters.get(name).filter(|q| q.is_free()),
                    robust,
                    other.robust_std_err.get(name),
                ) else {
                    return true;
                };
                (q.value - p.value).abs() <= 2.0 * a.hypot(*b)
            };
            let t = crate::dist::t975(fit.n_samples.saturating_sub(fit.n_estimated).max(1));
            Some(MisfitEstimate {
                parameter: name.clone(),
                value: p.value,
                unit: p.unit.clone(),
                std_err: p.std_err,
                robust_std_err: robust,
                ci95_robust: robust.map(|s| [p.value - t * s, p.value + t * s]),
                stable_across_models: robust.is_some() && last.iter().all(spread_ok),
            })
        })
        .collect()
}

pub(super) fn audit(
    steps: &[ModelStep],
    pull: Option<&PullFit>,
    decays: &[DecayResult],
    adequate: bool,
) -> Vec<AuditRow> {
    let step_of = |name: &str| steps.iter().find(|s| s.added.as_deref() == Some(name));
    let last = steps.last();
    let relaxation_row = |assumption: &str, names: &[&str], extra: Option<String>| {
        let taken: Vec<&ModelStep> = names.iter().filter_map(|n| step_of(n)).collect();
        let scored: Vec<String> = names
            .iter()
            .filter_map(|n| {
                steps
                    .iter()
                    .flat_map(|s| s.candidates.iter())
                    .filter(|c| c.relaxation.split(' ').next() == Some(*n))
                    .map(|c| c.delta_aic)
                    .reduce(f64::min)
                    .map(|d| format!("{n}: best delta AIC {d:+.0}"))
            })
            .collect();
        let mut evidence = if taken.is_empty() {
            format!(
                "not needed by the data{}",
                if scored.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", scored.join(", "))
                }
            )
        } else {
            taken
                .iter()
                .map(|s| s.because.last().cloned().unwrap_or_default())
                .collect::<Vec<_>>()
                .join("; ")
        };
        if let Some(e) = extra {
            evidence = format!("{evidence}; {e}");
        }
        AuditRow {
            assumption: assumption.to_string(),
            test: format!(
                "model switch(es) {} scored by AIC on the estimation runs",
                names.join(", ")
            ),
            evidence,
            outcome: if taken.is_empty() {
                AuditOutcome::Holds
            } else {
                AuditOutcome::Fails
            },
        }
    };
    let mut rows = vec![];
    rows.push(relaxation_row(
        "pure spring (negligible inertia and damping)",
        &["spring-mass", "radial-damping"],
        None,
    ));
    let linear_extra = pull
        .and_then(|p| p.linearity.as_ref())
        .map(|l| format!("pull test: {}", l.verdict));
    rows.push(relaxation_row(
        "ideal (linear) spring",
        &["spring-cubic"],
        linear_extra,
    ));
    let swing = decays
        .iter()
        .find(|d| d.channel == Coordinate::Angle)
        .map(|d| format!("swing-decay run {}: {}", d.run, d.choice.verdict));
    rows.push(relaxation_row(
        "frictionless pivot",
        &["pivot-viscous", "pivot-coulomb"],
        swing,
    ));
    let bounce = decays
        .iter()
        .find(|d| d.channel == Coordinate::Stretch)
        .map(|d| format!("bounce-decay run {}: {}", d.run, d.choice.verdict));
    rows.push(relaxation_row(
        "neglect all material and air damping",
        &["radial-damping", "pivot-viscous", "air-drag"],
        bounce,
    ));
    rows.push(relaxation_row(
        "point mass (no rotational inertia of the bob)",
        &["extended-bob"],
        None,
    ));
    rows.push(AuditRow {
        assumption: "two degrees of freedom (no out-of-plane motion, no spring bending)".into(),
        test: "cannot be tested: the sensors see only the in-plane angle and the stretch".into(),
        evidence: "out-of-plane swing would need a second angle sensor".into(),
        outcome: AuditOutcome::Untested,
    });
    rows.push(AuditRow {
        assumption: "rigid support (fixed pivot)".into(),
        test: "cannot be tested directly: no sensor on the support".into(),
        evidence: if adequate {
            "indirect: no unexplained residual peak at the support's frequencies in the adequate model".into()
        } else {
            "no adequate model to test against".into()
        },
        outcome: AuditOutcome::Untested,
    });
    if let Some(l) = last {
        rows.push(relaxation_row(
            "sensors report instantly (measurement model, beyond the documents)",
            &["stretch-latency"],
            l.fit.latency.get(&Channel::Stretch).map(|p| {
                format!(
                    "estimated ultrasonic latency {}",
                    crate::numfmt::fmt_value_unc(
                        p.value * 1e3,
                        p.std_err.map_or(f64::NAN, |s| s * 1e3),
                        "ms"
                    )
                )
            }),
        ));
    }
    rows
}
