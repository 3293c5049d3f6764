//! The report's pull-test section: the static fits side by side, and which
//! of the pull test's readings of k each part of the report uses (the linear
//! law's secant slope, the cubic law's slope at zero extension, the cubic
//! law's tangent at the static stretch), so none of the three numbers appears
//! without its law.

use super::*;
use crate::calib::pull::PullFit;

/// The pull test's readings of k, and which models carried which as prior.
pub(super) fn readings(inv: &Investigation, p: &PullFit) -> String {
    let stiffens = p.cubic.as_ref().is_some_and(|c| c.significant);
    let mut out = vec![format!(
        "The linear law F = Ft + k x fitted to every point gives k = {} (the table's first row){}.",
        fmt_value_unc(p.k.value, p.k.std_error, "N/m"),
        if stiffens {
            ": on a spring that stiffens, the secant slope over the tested range"
        } else {
            ""
        }
    )];
    if let Some(c) = &p.cubic {
        out.push(format!(
            "The cubic law F = Ft + k x + k3 x^3 gives k = {}, the slope at zero extension.",
            fmt_value_unc(c.k.value, c.k.std_error, "N/m")
        ));
    }
    // Each distinct reading the climb's fits carried, with the models that carried it.
    let mut carried: Vec<(String, Vec<String>)> = vec![];
    for step in &inv.steps {
        let Some(cal) = &step.calibration else {
            continue;
        };
        let words = cal.describe();
        match carried.iter_mut().find(|(w, _)| *w == words) {
            Some((_, models)) => models.push(step.spec.label()),
            None => carried.push((words, vec![step.spec.label()])),
        }
    }
    for (words, models) in carried {
        out.push(format!(
            "The fits of {} carry as a prior, and are compared with, {words}.",
            models.join(", ")
        ));
    }
    out.join(" ")
}

/// The section "Static calibration: the pull test".
pub(super) fn pull_test_section(doc: &mut Both, inv: &Investigation) -> Result<(), ReportError> {
    doc.section("Static calibration: the pull test");
    match &inv.pull_test {
        Some(p) => {
            let mut t = Table::new([
                "quantity",
                "least squares (physics-constrained)",
                "Huber-robust",
            ]);
            let r = inv.pull_test_robust.as_ref();
            let est = |e: &crate::calib::stats::Estimate, unit: &str| {
                fmt_value_unc(e.value, e.std_error, unit)
            };
            t.push_row([
                "k".to_string(),
                est(&p.k, "N/m"),
                r.map(|r| est(&r.k, "N/m")).unwrap_or_default(),
            ]);
            t.push_row([
                "Ft".to_string(),
                est(&p.ft, "N"),
                r.map(|r| est(&r.ft, "N")).unwrap_or_default(),
            ]);
            if let Some(rs) = &p.static_stretch_m {
                t.push_row(["static stretch rs".to_string(), est(rs, "m"), String::new()]);
            }
            t.push_row([
                "residual SD".to_string(),
                format!("{} N", fmt_sig(p.residual_sd_n, 3)),
                String::new(),
            ]);
            t.push_row([
                "R^2".to_string(),
                format!("{:.6}", p.r_squared),
                String::new(),
            ]);
            doc.table(&t);
            let mut notes = vec![];
            if let Some(l) = &p.linearity {
                notes.push(format!("Linearity: {}", l.verdict));
            }
            if let Some(c) = &p.cubic {
                notes.push(format!(
                    "Cubic law F = Ft + k x + k3 x^3 (the spring-cubic switch): k {} {}, Ft {} {}, k3 {}{}",
                    fmt_value_unc(c.k.value, c.k.std_error, "N/m"),
                    fmt_ci(c.k.ci_low, c.k.ci_high, "N/m"),
                    fmt_value_unc(c.ft.value, c.ft.std_error, "N"),
                    fmt_ci(c.ft.ci_low, c.ft.ci_high, "N"),
                    fmt_value_unc(c.k3.value, c.k3.std_error, "N/m^3"),
                    if c.significant { " (k3 significant)" } else { " (k3 not significant)" }
                ));
            }
            if let Some(b) = &p.branches {
                notes.push(format!(
                    "Load and unload branches: k {} (load) and {} (unload); hysteresis loop area {} J; F = {:.2}, p = {}: {}",
                    fmt_value_unc(b.load.k.value, b.load.k.std_error, "N/m"),
                    fmt_value_unc(b.unload.k.value, b.unload.k.std_error, "N/m"),
                    fmt_sig(b.loop_area_j, 3),
                    b.f_statistic,
                    fmt_p_value(b.p_value),
                    if b.branches_differ { "the branches differ significantly" } else { "the branches do not differ significantly" }
                ));
            }
            if p.ft_at_bound {
                notes.push(format!(
                    "Ft sits on its lower bound {} N set by the points at zero extension (the spring had not opened).",
                    fmt_sig(p.ft_lower_bound_n, 5)
                ));
            }
            if !p.outlier_lines.is_empty() {
                notes.push(format!(
                    "Flagged points (|studentised residual| > 3): lines {:?}",
                    p.outlier_lines
                ));
            }
            doc.list(&notes);
            doc.paragraph(&readings(inv, p));
            doc.paragraph("A linear fit to a stiffening spring returns a secant slope over the tested range, and the dynamic fits see the stiffness around the operating point; with the cubic term the static and dynamic k, Ft and k3 describe the same spring.");
            let fig = crate::report::views::pull_test_figure(p, &inv.dataset);
            doc.figure(&fig, "pull-test", "Pull test: force against extension with the fitted line (points at zero extension bound Ft from above) and the residuals.")?;
        }
        None => doc.paragraph("The dataset has no pull test."),
    }

    Ok(())
}
