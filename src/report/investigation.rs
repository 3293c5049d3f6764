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
mod sections;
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
    sections::opening(&mut doc, inv);
    let final_step = inv.chosen_step().or(inv.steps.last());
    if let Some(step) = final_step {
        sections::parameters(&mut doc, inv, step);
    }
    sections::comparison(&mut doc, inv);
    sections::decision_trail(&mut doc, inv);
    sections::predicted_against_measured(&mut doc, inv, final_step)?;
    if let Some(step) = final_step {
        sections::residual_analysis(&mut doc, inv, step)?;
    }
    pull::pull_test_section(&mut doc, inv)?;
    sections::sensor_calibration(&mut doc, inv);
    sections::decay_runs(&mut doc, inv)?;
    sections::assumption_audit(&mut doc, inv);
    if let Some(res) = resonance {
        sections::energy_exchange(&mut doc, res)?;
    }
    sections::notes_and_provenance(&mut doc, inv);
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
