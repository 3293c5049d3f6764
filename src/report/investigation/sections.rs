//! The sections of the investigation report, in the order the report
//! shows them (see [`super::render_with`]).

use super::*;

/// The title, the conclusion, the model names it uses, and which runs
/// estimate and which validate.
pub(super) fn opening(doc: &mut Both, inv: &Investigation) {
    doc.md
        .heading(1, &format!("springid investigation: {}", inv.dataset));
    doc.paragraph(&inv.description);
    match inv.chosen_step() {
        Some(_) => {
            doc.html
                .callout(Callout::Pass, "Conclusion.", &inv.conclusion);
        }
        None => {
            doc.html
                .callout(Callout::Fail, "Conclusion.", &inv.conclusion);
        }
    }
    doc.md.bold_lead("Conclusion.", &inv.conclusion);
    // The conclusion is where a reader first meets model names.
    let labels: Vec<String> = inv
        .steps
        .iter()
        .map(|s| s.spec.label())
        .chain(inv.final_fit.iter().map(|f| f.model.clone()))
        .chain(
            inv.steps
                .iter()
                .flat_map(|s| s.candidates.iter().map(|c| c.relaxation.clone())),
        )
        .collect();
    if let Some(t) = names::model_names_table(labels.iter().map(String::as_str)) {
        doc.paragraph(names::INTRO);
        doc.table(&t);
    }
    doc.paragraph(&format!(
        "Estimation runs: {}. Validation (held-out) runs: {}. Held-out runs are re-simulated with the physical parameters fixed at the estimates; only their initial state is fitted.",
        inv.estimation_runs.join(", "),
        if inv.validation_runs.is_empty() { "none".to_string() } else { inv.validation_runs.join(", ") }
    ));
    if !inv.splits.is_empty() {
        doc.paragraph(&format!(
            "One recording is enough: no other run was left to estimate from, so {}.",
            inv.splits
                .iter()
                .map(|s| s.sentence())
                .collect::<Vec<_>>()
                .join("; ")
        ));
    }
}

/// The parameters of the reported fit of `step` (the chosen model, else the
/// last one judged), with its calibration, objections and correlations.
pub(super) fn parameters(doc: &mut Both, inv: &Investigation, step: &ModelStep) {
    let shown = reported(inv, step);
    let fit = shown.fit;
    match shown.final_fit {
        Some(f) => {
            doc.section(&format!(
                "Parameters of {} (the chosen {} refitted on the whole recording)",
                f.model,
                step.spec.label()
            ));
            doc.paragraph(&basis_paragraph(f));
        }
        None => doc.section(&format!("Parameters of {}", step.spec.label())),
    }
    doc.table(&parameter_rows(fit));
    doc.paragraph(&format!(
        "{} samples, {} estimated quantities (physical parameters, initial states, latency); reduced chi-square {} over the {} samples the robust loss did not down-weight ({} down-weighted); condition number {}.",
        fit.n_samples,
        fit.n_estimated,
        fmt_sig(fit.reduced_chi_square, 4),
        fit.n_inliers,
        fit.downweighted_samples,
        fmt_sig(fit.condition_number, 3)
    ));
    if let Some(f) = shown.final_fit {
        doc.list(&f.on_bound.iter().map(on_bound_sentence).collect::<Vec<_>>());
    }
    if !shown.overreach.is_empty() {
        doc.paragraph(&format!(
            "These are the plain least-squares estimates (sensor drop-outs flagged from the data left out): {}.",
            shown
                .overreach
                .iter()
                .map(|o| o.sentence())
                .collect::<Vec<_>>()
                .join("; ")
        ));
    }
    if let Some(cal) = shown.calibration {
        doc.subsection("Static and dynamic spring parameters");
        doc.paragraph(&format!(
            "Every dynamic fit carries the pull test as a prior: {}. The estimates beside it:",
            cal.describe()
        ));
        doc.table(&calibration_table(fit, shown.beside));
    }
    if !shown.objections.is_empty() {
        doc.paragraph("Estimates in question:");
        doc.list(
            &shown
                .objections
                .iter()
                .map(|o| o.sentence())
                .collect::<Vec<_>>(),
        );
    }
    if shown.final_fit.is_some() {
        doc.subsection("Estimation segment and whole recording");
        doc.paragraph("The chosen model's fit on the estimation segment (the one the held-out verdict judged) beside its refit on the whole recording (the reported one):");
        doc.table(&segment_and_whole(&step.fit, fit));
    }
    doc.subsection("Correlations of the physical parameters");
    doc.table(&correlation_table(fit));
    doc.list(&fit.warnings);
}

/// Every model judged, side by side, and the rule that judged them.
pub(super) fn comparison(doc: &mut Both, inv: &Investigation) {
    doc.section("Model comparison across the hierarchy");
    doc.table(&comparison_table(inv));
    doc.subsection("The verdict rule");
    doc.paragraph(&inv.rule);
    doc.paragraph("A model must meet the rule on every channel of every validation run. Samples that leave the signal's own course by more than 8 noise sigmas (judged from the data alone, so every model sees the same list) are counted as sensor drop-outs and left out of the statistics; they stay in the record, in the fits (where the robust loss down-weights them) and in the figures.");
}

/// Each step of the climb: why it was reached, its verdict, what its
/// residuals say, and its candidates.
pub(super) fn decision_trail(doc: &mut Both, inv: &Investigation) {
    doc.section("Decision trail");
    doc.paragraph("Each step fits the current model, judges it on the held-out runs, and tries every relaxation not yet made: each is scored by its AIC (lower is better), the most promising fitted in full and tested against the current model by the likelihood ratio. The table of a step says what became of each.");
    let mut carried: Option<String> = None;
    for (i, s) in inv.steps.iter().enumerate() {
        doc.subsection(&format!("Step {i}: {}", s.spec.label()));
        if let Some(a) = &s.added {
            doc.paragraph(&format!("Relaxed: {a}. Why:"));
            doc.list(&s.because);
        } else {
            doc.paragraph(
                "The design model of the source documents: every simplifying assumption in place.",
            );
        }
        // The pull test's reading this model carries, where it first changes:
        // its numbers appear in the verdict's objections.
        let reading = s.calibration.as_ref().map(|c| c.describe());
        if reading.is_some() && reading != carried {
            doc.paragraph(&format!(
                "Carried as a prior, and compared with: {}.",
                reading.as_deref().unwrap_or_default()
            ));
            carried = reading;
        }
        doc.paragraph(&format!("Verdict: {}", s.verdict));
        for o in &s.overreach {
            let words = o.sentence();
            let mut chars = words.chars();
            let first: String = chars
                .next()
                .map(|c| c.to_uppercase().collect())
                .unwrap_or_default();
            doc.paragraph(&format!("{first}{}.", chars.as_str()));
        }
        if !s.diagnoses.is_empty() {
            doc.paragraph("What the residuals say is missing:");
            doc.list(&s.diagnoses);
        }
        if !s.candidates.is_empty() {
            doc.table(&tables::candidates_table(&s.candidates));
        }
    }
}

/// The measured series beside the predictions of `step`'s model, and the
/// held-out runs beside the design model's when the climb left it.
pub(super) fn predicted_against_measured(
    doc: &mut Both,
    inv: &Investigation,
    final_step: Option<&ModelStep>,
) -> Result<(), ReportError> {
    doc.section("Predicted against measured");
    if let Some(step) = final_step {
        documents_figures(doc, &inv.steps, &inv.series, &step.spec.label(), "compare")?;
    }
    if let (Some(first), Some(step)) = (inv.steps.first(), final_step) {
        if first.spec != step.spec {
            let est: Vec<RunSeries> = inv
                .series
                .iter()
                .filter(|s| s.role == Role::Validate)
                .cloned()
                .collect();
            documents_figures(doc, &inv.steps, &est, &first.spec.label(), "compare-design")?;
        }
    }
    Ok(())
}

/// The residuals of `step`'s model: per run, their figures and spectral
/// peaks, and the profile likelihoods of the reported fit.
pub(super) fn residual_analysis(
    doc: &mut Both,
    inv: &Investigation,
    step: &ModelStep,
) -> Result<(), ReportError> {
    doc.section(&format!("Residual analysis of {}", step.spec.label()));
    doc.table(&run_table(step));
    residual_figures(doc, step, &inv.series)?;
    let flags: Vec<String> = step
        .runs
        .iter()
        .flat_map(|r| {
            r.channels.iter().flat_map(move |c| {
                c.spectral_flags
                    .iter()
                    .map(move |f| format!("{} {}: {f}", r.run, c.channel))
            })
        })
        .collect();
    if !flags.is_empty() {
        doc.paragraph("Residual spectral peaks near the model's own frequencies:");
        doc.list(&flags);
    }
    let shown = reported(inv, step);
    if let Some(ps) = &shown.fit.profiles {
        // The model profiled: after a split, the whole-recording refit's
        // (the parameters the climb held on a bound are free in it).
        let profiled = match shown.final_fit {
            Some(f) => format!("{} (whole recording)", f.model),
            None => step.spec.label(),
        };
        doc.subsection(&format!("Profile likelihoods of {profiled}"));
        doc.paragraph(crate::report::profiles::INTRO);
        doc.table(&crate::report::profiles::profiles_table(shown.fit, ps));
        if let Some(fig) = crate::report::profiles::profiles_figure(shown.fit, ps, &profiled) {
            doc.figure(&fig, "profiles", crate::report::profiles::CAPTION)?;
        }
        doc.list(&crate::report::profiles::compensating_pairs(ps));
    }
    Ok(())
}

/// The sensor calibration tables fitted.
pub(super) fn sensor_calibration(doc: &mut Both, inv: &Investigation) {
    doc.section("Sensor calibration");
    if inv.sensors.is_empty() {
        doc.paragraph("The dataset has no sensor calibration tables.");
    } else {
        let mut t = Table::new([
            "sensor",
            "gain",
            "offset",
            "rig.toml (gain, offset)",
            "comparison",
        ]);
        for s in &inv.sensors {
            t.push_row([
                format!("{} [{}]", s.quantity, s.unit),
                fmt_value_unc(s.gain.0, s.gain.1, &format!("{}/V", s.unit)),
                fmt_value_unc(s.offset.0, s.offset.1, s.unit.as_str()),
                s.declared
                    .map(|(g, o)| format!("{g}, {o}"))
                    .unwrap_or_else(|| "-".into()),
                s.sentence.clone(),
            ]);
        }
        doc.table(&t);
    }
}

/// The decay runs: each one's verdict and values, then their figures.
pub(super) fn decay_runs(doc: &mut Both, inv: &Investigation) -> Result<(), ReportError> {
    doc.section("Decay runs");
    if inv.decays.is_empty() {
        doc.paragraph("The dataset has no bounce-decay or swing-decay runs.");
    }
    for d in &inv.decays {
        doc.subsection(&format!("{} ({} channel)", d.run, d.unit));
        doc.paragraph(&d.choice.verdict);
        if d.exchange.flagged {
            doc.paragraph("This run shows 2:1 energy exchange between bounce and swing: a single-mode decrement is unreliable here; the full-model fits above use both channels.");
        }
        if let Some(si) = &d.si {
            let mut t = Table::new(["quantity", "estimate", "95% interval", "meaning"]);
            for v in &si.values {
                t.push_row([
                    v.name.clone(),
                    format!("{} {}", fmt_sig(v.estimate.value, 4), v.unit),
                    fmt_ci(v.estimate.lo, v.estimate.hi, &v.unit),
                    v.meaning.clone(),
                ]);
            }
            doc.table(&t);
        }
    }

    for d in &inv.decays {
        if let Some(sig) = inv.decay_signals.iter().find(|s| s.run == d.run) {
            let fig = crate::report::decay_views::decay_figure(
                d,
                &sig.time_s,
                &sig.values,
                &inv.dataset,
                None,
            );
            doc.figure(
                &fig,
                &format!("decay-classic-{}", d.run),
                &format!(
                    "Decay run {}: turning points on the signal with the envelope fits of each damping law, and the peak map A(n+1) against A(n).",
                    d.run
                ),
            )?;
        }
    }
    Ok(())
}

/// How each simplifying assumption was tested, and what came of it.
pub(super) fn assumption_audit(doc: &mut Both, inv: &Investigation) {
    doc.section("Assumption audit");
    let mut t = Table::new([
        "simplifying assumption",
        "how it was tested",
        "evidence",
        "at this data's precision",
    ]);
    for a in &inv.audit {
        t.push_row([
            a.assumption.clone(),
            a.test.clone(),
            a.evidence.clone(),
            a.outcome.to_string(),
        ]);
    }
    doc.table(&t);
}

/// The resonance analysis of the chosen model.
pub(super) fn energy_exchange(
    doc: &mut Both,
    res: &crate::resonance::Resonance,
) -> Result<(), ReportError> {
    doc.section("Why the energy moves between bounce and swing");
    doc.paragraph(&crate::report::resonance::why(&res.report));
    doc.table(&crate::report::resonance::band_table(&res.report));
    doc.table(&crate::report::resonance::runs_table(&res.report));
    if !res.tongue.is_empty() {
        doc.figure(
            &crate::report::resonance::tongue_figure(res),
            "why-tongue",
            "The bob masses for which a bounce of amplitude a makes a small swing grow (exact Floquet monodromy along the bounce orbit), with the pivot damping, the classic first-order formula, the slack-spring limit, this bob and the runs' releases. Reproduce: springid resonance <dataset>.",
        )?;
    }
    if let Some((run, fig)) = crate::report::resonance::lead_energy_figure(res) {
        doc.figure(
            &fig,
            &format!("why-energy-{run}"),
            "Bounce and swing energy (one-swing-period averages) of the run, recorded and predicted by the chosen model; dots mark the swing-energy maxima whose spacing is the exchange period.",
        )?;
    }
    Ok(())
}

/// The notes of the investigation, then its provenance.
pub(super) fn notes_and_provenance(doc: &mut Both, inv: &Investigation) {
    if !inv.notes.is_empty() {
        doc.section("Notes");
        doc.list(&inv.notes);
    }

    doc.section("Provenance");
    let mut t = Table::new(["item", "value"]);
    for (k, v) in &inv.provenance {
        t.push_row([k.clone(), v.clone()]);
    }
    for (k, v) in &inv.input_sha256 {
        t.push_row([format!("sha256 {k}"), v.clone()]);
    }
    doc.table(&t);
    doc.html.footer("Generated by springid investigate. Reproduce: cargo run --release -- investigate <dataset>.");
}
