//! The investigation report: `index.html` (self-contained: inline SVG, embedded
//! CSS, no script, no network), `summary.md` with the same tables, and every
//! figure as SVG and PNG. Built from an [`Investigation`] only: it draws and
//! formats what the loop found, it never fits.

use super::figures::{
    acf_panel, documents_figure, residual_panel_marked, spectrum_panel, Channel as FigureChannel,
};
use super::format::{fmt_ci, fmt_p_value, fmt_sig, fmt_value_unc};
use super::html::{Callout, HtmlDoc};
use super::markdown::MdDoc;
use super::plot::{render_png_bytes, render_svg, FigureSet};
use super::table::Table;
use super::ReportError;
use crate::adequacy::spectrum::{amplitude_spectrum, SpectrumOptions};
use crate::data::Channel;
use crate::data::Role;
use crate::fit::identify::FitSummary;
use crate::investigate::{Investigation, ModelStep, RunSeries};

mod final_fit;
mod names;
mod pull;
mod tables;
use final_fit::{basis_paragraph, on_bound_sentence, reported, segment_and_whole};
use tables::{calibration_table, comparison_table, correlation_table, parameter_rows, run_table};

/// A rendered report: files relative to `reports/<dataset>/`, and the short
/// summary the command prints.
pub struct RenderedReport {
    /// (relative path, bytes).
    pub files: Vec<(String, Vec<u8>)>,
    /// Terminal summary.
    pub summary_text: String,
}

/// HTML and Markdown written side by side, so both carry the same content.
struct Both {
    html: HtmlDoc,
    md: MdDoc,
    files: Vec<(String, Vec<u8>)>,
}

impl Both {
    fn section(&mut self, t: &str) {
        self.html.section(t);
        self.md.heading(2, t);
    }
    fn subsection(&mut self, t: &str) {
        self.html.subsection(t);
        self.md.heading(3, t);
    }
    fn paragraph(&mut self, t: &str) {
        self.html.paragraph(t);
        self.md.paragraph(t);
    }
    fn list(&mut self, items: &[String]) {
        if !items.is_empty() {
            self.html.list(items);
            self.md.list(items);
        }
    }
    fn table(&mut self, t: &Table) {
        self.html.table(t);
        self.md.table(t);
    }
    fn figure(&mut self, set: &FigureSet, stem: &str, caption: &str) -> Result<(), ReportError> {
        let svg = render_svg(set)?;
        let png = render_png_bytes(set)?;
        self.html
            .figure_trusted_svg_with_files(&svg, stem, caption)?;
        self.md.raw(&format!(
            "![{}]({stem}.png)\n\n*{}*\n",
            stem,
            super::markdown::escape_markdown(caption)
        ));
        self.files.push((format!("{stem}.svg"), svg.into_bytes()));
        self.files.push((format!("{stem}.png"), png));
        Ok(())
    }
}

fn unit_of(channel: Channel) -> (&'static str, &'static str) {
    match channel {
        Channel::Stretch => ("r", "stretch r [m]"),
        Channel::X => ("x", "marker x [m]"),
        Channel::Y => ("y", "marker y [m]"),
        Channel::Angle | Channel::ThetaDot => ("theta", "angle theta [rad]"),
    }
}

/// Times of the samples of `run`'s `channel` flagged as drop-outs. They are
/// judged from the data alone, so every step carries the same list.
fn dropouts_of<'a>(steps: &'a [ModelStep], run: &str, channel: Channel) -> &'a [f64] {
    steps
        .iter()
        .flat_map(|s| s.runs.iter())
        .filter(|r| r.run == run)
        .flat_map(|r| r.channels.iter())
        .find(|c| c.channel == channel)
        .map_or(&[], |c| c.dropouts.as_slice())
}

fn documents_figures(
    doc: &mut Both,
    steps: &[ModelStep],
    series: &[RunSeries],
    label: &str,
    stem: &str,
) -> Result<(), ReportError> {
    for s in series {
        let mut chans = vec![];
        for c in &s.channels {
            let (short, ylab) = unit_of(c.name);
            chans.push(FigureChannel {
                name: short,
                y_label: ylab,
                measured: &c.measured,
                predicted: c.predicted.get(label).map(|v| v.as_slice()),
                dropouts: dropouts_of(steps, &s.run, c.name),
            });
        }
        if chans.iter().all(|c| c.predicted.is_none()) {
            continue;
        }
        let fig = documents_figure(
            &format!(
                "run {} ({}): measured and predicted by {label}",
                s.run, s.role
            ),
            &s.time_s,
            &chans,
            5.0,
        );
        doc.figure(
            &fig,
            &format!("{stem}-{}", s.run),
            &format!(
                "Run {} ({} run): measured (black) and predicted by {label} (vermillion) against time, with the first and last 5 s enlarged; sensor drop-outs (purple dots) are cut from the line and kept out of the axis range, an off-scale one sits on the edge.",
                s.run, s.role
            ),
        )?;
    }
    Ok(())
}

fn residual_figures(
    doc: &mut Both,
    step: &ModelStep,
    series: &[RunSeries],
) -> Result<(), ReportError> {
    let label = step.spec.label();
    for s in series {
        let mut rows = vec![];
        for sc in &s.channels {
            let (name, y) = (sc.name, &sc.measured);
            let Some(p) = sc.predicted.get(&label) else {
                continue;
            };
            let (short, _) = unit_of(name);
            let residual: Vec<f64> = y.iter().zip(p).map(|(a, b)| a - b).collect();
            // A stretch or a camera coordinate is in metres, an angle in radians.
            let unit = if name.unit() == "m" { "[m]" } else { "[rad]" };
            let mut row = vec![residual_panel_marked(
                &format!("{short} residual"),
                &format!("residual {unit}"),
                &s.time_s,
                &residual,
                dropouts_of(std::slice::from_ref(step), &s.run, name),
            )];
            let report = step
                .runs
                .iter()
                .find(|r| r.run == s.run)
                .and_then(|r| r.channels.iter().find(|c| c.channel == name));
            if let Some(c) = report {
                let w = &c.assessment.statistics.whiteness;
                let dt = (s.time_s[s.time_s.len() - 1] - s.time_s[0]) / (s.time_s.len() - 1) as f64;
                row.push(acf_panel(
                    &format!("{short} residual autocorrelation"),
                    &w.acf,
                    w.n,
                    dt,
                    "lag [s]",
                ));
                // Spectrum of the residuals without the drop-outs the statistics excluded.
                let keep: Vec<usize> = (0..residual.len())
                    .filter(|&k| !c.dropouts.contains(&s.time_s[k]))
                    .collect();
                let tk: Vec<f64> = keep.iter().map(|&k| s.time_s[k]).collect();
                let rk: Vec<f64> = keep.iter().map(|&k| residual[k]).collect();
                if let Ok(spec) = amplitude_spectrum(&tk, &rk, &SpectrumOptions::default()) {
                    let (f, a): (Vec<f64>, Vec<f64>) = spec
                        .frequencies_hz
                        .iter()
                        .zip(&spec.amplitudes)
                        .filter(|(f, a)| **f > 0.0 && **f <= 5.0 && **a > 0.0)
                        .map(|(f, a)| (*f, *a))
                        .unzip();
                    row.push(spectrum_panel(
                        &format!("{short} residual spectrum"),
                        &format!("amplitude {unit}"),
                        &f,
                        &a,
                        &[],
                    ));
                }
            }
            rows.push(row);
        }
        if rows.is_empty() {
            continue;
        }
        let mut fig = FigureSet::new(Some(&format!(
            "run {} ({}): residuals of {label}",
            s.run, s.role
        )));
        for row in rows {
            fig = fig.with_row(row);
        }
        doc.figure(
            &fig,
            &format!("residuals-{}", s.run),
            &format!(
                "Run {}: residuals of {label} against time (drop-outs marked, and kept out of the axis range), their autocorrelation with the 99% white-noise bounds, and their amplitude spectrum.",
                s.run
            ),
        )?;
    }
    Ok(())
}

/// Render the report of an investigation.
pub fn render(inv: &Investigation) -> Result<RenderedReport, ReportError> {
    render_with(inv, None)
}

/// Render the report of an investigation, with the resonance analysis of its
/// chosen model as a section when given.
pub fn render_with(
    inv: &Investigation,
    resonance: Option<&crate::resonance::Resonance>,
) -> Result<RenderedReport, ReportError> {
    let mut doc = Both {
        html: HtmlDoc::new(&format!("springid investigation: {}", inv.dataset)),
        md: MdDoc::new(),
        files: vec![],
    };
    doc.md
        .heading(1, &format!("springid investigation: {}", inv.dataset));
    doc.paragraph(&inv.description);
    let chosen_step = inv.chosen_step();
    let final_step = chosen_step.or(inv.steps.last());
    match chosen_step {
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

    if let Some(step) = final_step {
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

    doc.section("Model comparison across the hierarchy");
    doc.table(&comparison_table(inv));
    doc.subsection("The verdict rule");
    doc.paragraph(&inv.rule);
    doc.paragraph("A model must meet the rule on every channel of every validation run. Samples that leave the signal's own course by more than 8 noise sigmas (judged from the data alone, so every model sees the same list) are counted as sensor drop-outs and left out of the statistics; they stay in the record, in the fits (where the robust loss down-weights them) and in the figures.");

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

    doc.section("Predicted against measured");
    if let Some(step) = final_step {
        documents_figures(
            &mut doc,
            &inv.steps,
            &inv.series,
            &step.spec.label(),
            "compare",
        )?;
    }
    if let (Some(first), Some(step)) = (inv.steps.first(), final_step) {
        if first.spec != step.spec {
            let est: Vec<RunSeries> = inv
                .series
                .iter()
                .filter(|s| s.role == Role::Validate)
                .cloned()
                .collect();
            documents_figures(
                &mut doc,
                &inv.steps,
                &est,
                &first.spec.label(),
                "compare-design",
            )?;
        }
    }

    if let Some(step) = final_step {
        doc.section(&format!("Residual analysis of {}", step.spec.label()));
        doc.table(&run_table(step));
        residual_figures(&mut doc, step, &inv.series)?;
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
            doc.paragraph(super::profiles::INTRO);
            doc.table(&super::profiles::profiles_table(shown.fit, ps));
            if let Some(fig) = super::profiles::profiles_figure(shown.fit, ps, &profiled) {
                doc.figure(&fig, "profiles", super::profiles::CAPTION)?;
            }
            doc.list(&super::profiles::compensating_pairs(ps));
        }
    }

    pull::pull_test_section(&mut doc, inv)?;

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
            let fig =
                super::decay_views::decay_figure(d, &sig.time_s, &sig.values, &inv.dataset, None);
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

    if let Some(res) = resonance {
        doc.section("Why the energy moves between bounce and swing");
        doc.paragraph(&super::resonance::why(&res.report));
        doc.table(&super::resonance::band_table(&res.report));
        doc.table(&super::resonance::runs_table(&res.report));
        if !res.tongue.is_empty() {
            doc.figure(
                &super::resonance::tongue_figure(res),
                "why-tongue",
                "The bob masses for which a bounce of amplitude a makes a small swing grow (exact Floquet monodromy along the bounce orbit), with the pivot damping, the classic first-order formula, the slack-spring limit, this bob and the runs' releases. Reproduce: springid resonance <dataset>.",
            )?;
        }
        if let Some((run, fig)) = super::resonance::lead_energy_figure(res) {
            doc.figure(
                &fig,
                &format!("why-energy-{run}"),
                "Bounce and swing energy (one-swing-period averages) of the run, recorded and predicted by the chosen model; dots mark the swing-energy maxima whose spacing is the exchange period.",
            )?;
        }
    }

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

    let mut files = std::mem::take(&mut doc.files);
    files.push(("index.html".into(), doc.html.render().into_bytes()));
    files.push(("summary.md".into(), doc.md.render().into_bytes()));
    files.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(RenderedReport {
        files,
        summary_text: summary_text(inv),
    })
}

/// The short summary the command prints.
pub fn summary_text(inv: &Investigation) -> String {
    let mut s = format!("investigation of {}\n", inv.dataset);
    for (i, step) in inv.steps.iter().enumerate() {
        s.push_str(&format!(
            "  step {i}: {:<45} AIC {:>12.0}  {}\n",
            step.spec.label(),
            step.scoring_aic,
            if step.adequate {
                "adequate"
            } else {
                "inadequate"
            }
        ));
        if let Some(a) = &step.added {
            s.push_str(&format!(
                "          relaxed {a}: {}\n",
                step.because.last().cloned().unwrap_or_default()
            ));
        }
    }
    if let Some(step) = inv.chosen_step() {
        let shown = reported(inv, step);
        s.push_str(&format!("chosen model: {}\n", step.spec.label()));
        if let Some(f) = shown.final_fit {
            s.push_str(&format!(
                "  parameters from the refit of {} on the whole recording ({}); the verdict is the estimation segment's, on the held-out part\n",
                f.model,
                f.runs.join(", ")
            ));
        }
        for name in &shown.fit.parameter_order {
            let p = &shown.fit.parameters[name];
            if p.is_free() {
                s.push_str(&format!(
                    "  {name:<8} {:<28} 95% {}\n",
                    fmt_value_unc(p.value, p.std_err.unwrap_or(f64::NAN), &p.unit),
                    p.ci95
                        .map(|[a, b]| fmt_ci(a, b, &p.unit))
                        .unwrap_or_else(|| "-".into())
                ));
            }
        }
        for (ch, p) in &shown.fit.latency {
            s.push_str(&format!(
                "  latency of {ch}: {}\n",
                fmt_value_unc(p.value * 1e3, p.std_err.map_or(f64::NAN, |e| e * 1e3), "ms")
            ));
        }
        for b in shown.final_fit.iter().flat_map(|f| &f.on_bound) {
            s.push_str(&format!("  {}\n", on_bound_sentence(b)));
        }
    }
    for split in &inv.splits {
        s.push_str(&format!("{}\n", split.sentence()));
    }
    s.push_str(&format!("{}\n", inv.conclusion));
    s
}
