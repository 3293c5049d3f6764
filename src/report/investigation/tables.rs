//! The investigation report's tables: parameters, static against dynamic
//! spring parameters, correlations, the model comparison and the per-run
//! residual statistics.

use super::*;
use crate::investigate::evidence::StaticBesideDynamic;

pub(super) fn parameter_rows(fit: &FitSummary) -> Table {
    let mut t = Table::new(["parameter", "estimate", "95% interval", "free"]);
    for name in &fit.parameter_order {
        let p = &fit.parameters[name];
        t.push_row([
            name.clone(),
            if p.is_free() {
                fmt_value_unc(p.value, p.std_err.unwrap_or(f64::NAN), &p.unit)
            } else {
                format!("{} {} (held)", fmt_sig(p.value, 6), p.unit)
            },
            interval_cell(p, 1.0, &p.unit),
            if p.is_free() { "yes" } else { "no" }.into(),
        ]);
    }
    for (ch, p) in &fit.latency {
        t.push_row([
            format!("latency of {ch}"),
            fmt_value_unc(p.value * 1e3, p.std_err.map_or(f64::NAN, |s| s * 1e3), "ms"),
            interval_cell(p, 1e3, "ms"),
            "yes".into(),
        ]);
    }
    t
}

/// A parameter's 95 % interval as the report states it: the profile
/// interval where the fit has one with both ends (it follows the model's
/// nonlinearity and respects the parameter's bounds, so a damping's interval
/// no longer reaches below zero, as the symmetric Wald interval did for c_h
/// on datasets/hook-rig), else the Wald interval; each says which it is.
/// `scale` and `unit` give the unit shown (a latency in ms).
fn interval_cell(p: &crate::estimate::Estimate, scale: f64, unit: &str) -> String {
    match (p.ci95_profile, p.ci95) {
        (Some([Some(lo), Some(hi)]), _) => {
            format!("{} (profile)", fmt_ci(lo * scale, hi * scale, unit))
        }
        (_, Some([lo, hi])) => format!("{} (Wald)", fmt_ci(lo * scale, hi * scale, unit)),
        _ => "-".into(),
    }
}

pub(super) fn calibration_table(fit: &FitSummary, beside: &[StaticBesideDynamic]) -> Table {
    let mut t = Table::new([
        "parameter",
        "pull test",
        "dynamic fit",
        "difference",
        "combined standard errors",
    ]);
    for b in beside {
        let unit = fit
            .parameters
            .get(&b.parameter)
            .map_or("", |p| p.unit.as_str());
        t.push_row([
            b.parameter.clone(),
            fmt_value_unc(b.static_value.0, b.static_value.1, unit),
            fmt_value_unc(
                b.dynamic_value.0,
                b.dynamic_value.1.unwrap_or(f64::NAN),
                unit,
            ),
            format!("{:+.2} %", 100.0 * b.relative_difference),
            format!("{:.1}", b.z.abs()),
        ]);
    }
    t
}

pub(super) fn correlation_table(fit: &FitSummary) -> Table {
    let mut headers = vec![String::new()];
    headers.extend(fit.correlation_order.iter().cloned());
    let mut t = Table::new(headers);
    for (i, name) in fit.correlation_order.iter().enumerate() {
        let mut row = vec![name.clone()];
        for j in 0..fit.correlation_order.len() {
            let c = fit
                .correlation
                .get(i)
                .and_then(|r| r.get(j))
                .copied()
                .unwrap_or(f64::NAN);
            row.push(format!("{c:+.3}"));
        }
        t.push_row(row);
    }
    t
}

pub(super) fn comparison_table(inv: &Investigation) -> Table {
    // The channels the runs carry, in order of appearance (stretch and angle,
    // or a camera's x and y).
    let mut channels: Vec<Channel> = vec![];
    for c in inv
        .steps
        .iter()
        .flat_map(|s| s.runs.iter())
        .flat_map(|r| r.channels.iter())
    {
        if !channels.contains(&c.channel) {
            channels.push(c.channel);
        }
    }
    let symbols = channels
        .iter()
        .map(|c| match c {
            Channel::Stretch => "r",
            Channel::Angle => "theta",
            Channel::X => "x",
            Channel::Y => "y",
            Channel::ThetaDot => c.as_str(),
        })
        .collect::<Vec<_>>()
        .join(", ");
    // The verdict comes right after the model, so a narrow page (or the
    // table's own scroll box) never hides it; the headers are short and wrap.
    let mut t = Table::new([
        "step".to_string(),
        "model".to_string(),
        "verdict".to_string(),
        "relaxes".to_string(),
        "estimated".to_string(),
        format!("reduced chi2, estimation ({symbols})"),
        format!("fit %, validation ({symbols})"),
        format!("reduced chi2, validation ({symbols})"),
        "AIC".to_string(),
        "BIC".to_string(),
    ]);
    for (i, s) in inv.steps.iter().enumerate() {
        let val: Vec<_> = s.runs.iter().filter(|r| r.role == Role::Validate).collect();
        // Mean over the estimation runs, per channel.
        let est_chi = channels
            .iter()
            .filter_map(|ch| {
                let v: Vec<f64> = s
                    .runs
                    .iter()
                    .filter(|r| r.role == Role::Estimate)
                    .flat_map(|r| r.channels.iter().filter(|c| c.channel == *ch))
                    .map(|c| c.assessment.statistics.chi_square.reduced)
                    .collect();
                (!v.is_empty()).then(|| fmt_sig(v.iter().sum::<f64>() / v.len() as f64, 3))
            })
            .collect::<Vec<_>>()
            .join(", ");
        let fitp = val
            .iter()
            .flat_map(|r| {
                r.channels
                    .iter()
                    .map(|c| format!("{:.2}", c.assessment.statistics.fit_percent))
            })
            .collect::<Vec<_>>()
            .join(", ");
        let chi = val
            .iter()
            .flat_map(|r| {
                r.channels
                    .iter()
                    .map(|c| fmt_sig(c.assessment.statistics.chi_square.reduced, 3))
            })
            .collect::<Vec<_>>()
            .join(", ");
        t.push_row([
            i.to_string(),
            s.spec.label(),
            if s.adequate { "adequate" } else { "inadequate" }.into(),
            s.added.clone().unwrap_or_else(|| "-".into()),
            s.fit.n_estimated.to_string(),
            est_chi,
            fitp,
            chi,
            format!("{:.0}", s.scoring_aic),
            format!("{:.0}", s.scoring_bic),
        ]);
    }
    t
}

pub(super) fn run_table(step: &ModelStep) -> Table {
    let mut t = Table::new([
        "run",
        "role",
        "channel",
        "fit %",
        "residual RMS",
        "noise sigma",
        "reduced chi2",
        "ACF lags outside 99%",
        "Ljung-Box p",
        "drop-outs",
        "verdict",
    ]);
    for r in &step.runs {
        for c in &r.channels {
            let s = &c.assessment.statistics;
            t.push_row([
                r.run.clone(),
                r.role.to_string(),
                c.channel.to_string(),
                format!("{:.3}", s.fit_percent),
                fmt_sig(s.residual_rms, 3),
                fmt_sig(s.sigma, 3),
                fmt_sig(s.chi_square.reduced, 3),
                format!(
                    "{} of {}",
                    s.whiteness.lags_outside.len(),
                    s.whiteness.acf.len()
                ),
                fmt_p_value(s.whiteness.ljung_box_p),
                c.dropouts.len().to_string(),
                if c.assessment.verdict.adequate {
                    "adequate".to_string()
                } else {
                    format!("inadequate: {}", c.assessment.verdict.reasons.join("; "))
                },
            ]);
        }
    }
    t
}

/// The relaxations a step tried: what became of each, in words, the change
/// in AIC against the model they relax (negative is better), the
/// likelihood-ratio test of the ones fitted in full, and the AIC.
pub(super) fn candidates_table(candidates: &[crate::investigate::Candidate]) -> Table {
    // The outcome beside the name: on a phone the table's right side scrolls.
    let mut t = Table::new([
        "relaxation tried",
        "outcome",
        "change in AIC (negative: better)",
        "likelihood-ratio p",
        "AIC",
    ]);
    for c in candidates {
        let words = c.outcome.words(c.delta_aic);
        let outcome = if c.refused.is_empty() {
            words.to_string()
        } else {
            let why: Vec<String> = c.refused.iter().map(|o| o.sentence()).collect();
            format!("{words} because {}", why.join("; "))
        };
        t.push_row([
            c.relaxation.clone(),
            outcome,
            format!("{:+.0}", c.delta_aic),
            c.test
                .map_or("-".to_string(), |t| format!("{:.1e}", t.p_value)),
            format!("{:.0}", c.aic),
        ]);
    }
    t
}
