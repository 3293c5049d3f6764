//! Sentences, tables and figures of the resonance analysis (`springid resonance`):
//! why energy moves between bounce and swing, and for which masses.

use super::format::{fmt_sig, fmt_value_unc};
use super::plot::{FigureSet, Legend, Panel, RefLine, Rgb, Series};
use super::table::Table;
use crate::resonance::uncertainty::Estimate;
use crate::resonance::{BandOut, Resonance, ResonanceReport, RunOut, RunTraces};

fn est(e: &Estimate, unit: &str) -> String {
    match e.std_err {
        Some(se) => fmt_value_unc(e.value, se, unit),
        None => format!("{} {unit}", fmt_sig(e.value, 5))
            .trim_end()
            .to_string(),
    }
}

fn opt(v: Option<f64>, sig: usize) -> String {
    v.map_or("-".into(), |v| fmt_sig(v, sig))
}

fn kg(v: f64) -> String {
    format!("{v:.3}")
}

/// The band closest in amplitude to a run's release, for the sentences.
fn band_for(r: &ResonanceReport, amplitude: f64) -> Option<&BandOut> {
    r.mass_band_kg.iter().min_by(|a, b| {
        (a.amplitude_m - amplitude)
            .abs()
            .total_cmp(&(b.amplitude_m - amplitude).abs())
    })
}

/// The run that shows the exchange best: the first one with an exchange and a
/// measured period, else the first run.
fn lead_run(r: &ResonanceReport) -> Option<&RunOut> {
    r.runs
        .iter()
        .find(|run| run.exchange && run.exchange_period_s.measured.is_some())
        .or_else(|| r.runs.iter().find(|run| run.exchange))
        .or_else(|| r.runs.first())
}

/// The documents' WHY in two sentences, with this rig's numbers.
pub fn why(r: &ResonanceReport) -> String {
    let ratio = &r.frequency_ratio;
    let mut first = format!(
        "Energy moves between bounce and swing because the bounce frequency omega_r = {} is {} times the swing frequency omega_theta = {} (2:1 at a bob mass of {}; this bob is {} kg, detuning {}): a bouncing bob lengthens and shortens the pendulum twice per swing, which pumps the swing parametrically, and the swing's pull at twice its own frequency drives the bounce back, so the energy goes back and forth.",
        est(&r.omega_r_rad_s, "rad/s"),
        est(ratio, ""),
        est(&r.omega_theta_rad_s, "rad/s"),
        est(&r.mu_star_kg, "kg"),
        kg(r.mass_kg),
        est(&r.detuning_rad_s, "rad/s"),
    );
    // Far from 2:1: no run exchanges and the bob lies outside every band asked for.
    let any_exchange = r.runs.iter().any(|run| run.exchange);
    let inside_a_band = r.mass_band_kg.iter().any(|b| b.rig_mass_inside);
    if !any_exchange && !inside_a_band {
        first = format!(
            "This rig is too far from the 2:1 resonance for its energy to move between bounce and swing: omega_r = {} is {} times omega_theta = {} (2:1 would need a bob of {}, this one is {} kg), so the bounce does not pump the swing and the motion stays essentially as released.",
            est(&r.omega_r_rad_s, "rad/s"),
            est(ratio, ""),
            est(&r.omega_theta_rad_s, "rad/s"),
            est(&r.mu_star_kg, "kg"),
            kg(r.mass_kg),
        );
    }
    let amplitude = lead_run(r).map_or(
        r.mass_band_kg.first().map_or(0.0, |b| b.amplitude_m),
        |run| run.release.bounce_amplitude_m,
    );
    let second = match band_for(r, amplitude) {
        Some(band) => {
            let range = match (&band.lo, &band.hi) {
                (Some(lo), Some(hi)) => format!(
                    "bob masses from {} to {} kg{}",
                    kg(lo.value),
                    kg(hi.value),
                    if band.slack_limited {
                        " (the lower end is where the spring would go slack)"
                    } else {
                        ""
                    }
                ),
                _ => "no bob mass".into(),
            };
            let inside = if band.rig_mass_inside {
                "this bob lies inside"
            } else {
                "this bob lies outside"
            };
            let run_part = lead_run(r)
                .map(|run| {
                    let p = &run.exchange_period_s;
                    match (&p.measured, &p.predicted) {
                        (Some(m), Some(pr)) if run.exchange => format!(
                            "; in run {} the energy comes back to the swing every {} (the model predicts {})",
                            run.run,
                            est(m, "s"),
                            est(pr, "s")
                        ),
                        (None, Some(pr)) if run.exchange => format!(
                            "; in run {} the model predicts an exchange period of {}",
                            run.run,
                            est(pr, "s")
                        ),
                        _ if !run.exchange => format!("; run {} shows no exchange", run.run),
                        _ => String::new(),
                    }
                })
                .unwrap_or_default();
            format!(
                "The range of masses for which it happens widens with the bounce amplitude: for a bounce of {} mm a pure bounce is unstable to swing for {range} ({inside}){run_part}.",
                fmt_sig(band.amplitude_m * 1000.0, 3)
            )
        }
        None => String::new(),
    };
    format!("{first} {second}").trim().to_string()
}

/// Plain-text summary for the terminal.
pub fn text(r: &ResonanceReport) -> String {
    let mut s = String::new();
    s.push_str(&format!("resonance of model {}\n", r.model));
    s.push_str(&format!("  bob mass m         {} kg\n", kg(r.mass_kg)));
    s.push_str(&format!(
        "  static stretch rs  {}\n",
        est(&r.static_stretch_m, "m")
    ));
    s.push_str(&format!(
        "  omega_r            {}\n",
        est(&r.omega_r_rad_s, "rad/s")
    ));
    s.push_str(&format!(
        "  omega_theta        {}\n",
        est(&r.omega_theta_rad_s, "rad/s")
    ));
    s.push_str(&format!(
        "  ratio              {}\n",
        est(&r.frequency_ratio, "")
    ));
    s.push_str(&format!(
        "  detuning           {}\n",
        est(&r.detuning_rad_s, "rad/s")
    ));
    s.push_str(&format!(
        "  2:1 at bob mass    {}   (linear-spring closed form (k l - Ft)/(3 g) - m_s/2: {} kg)\n",
        est(&r.mu_star_kg, "kg"),
        fmt_sig(r.mu_star_closed_form_kg, 5)
    ));
    s.push_str("\nmass band: a pure bounce released at rest from rs + a makes the swing grow (Floquet multiplier < -1)\n");
    s.push_str(&format!(
        "  {:>7}  {:>27}  {:>27}  {:>15}  {:>17}  {:>8}  {:>6}\n",
        "a [mm]", "lo [kg]", "hi [kg]", "damped [kg]", "classic [kg]", "off [%]", "rig in"
    ));
    for b in &r.mass_band_kg {
        let edge = |e: &Option<Estimate>| e.as_ref().map_or("-".to_string(), |e| est(e, ""));
        let lo = format!(
            "{}{}",
            edge(&b.lo),
            if b.slack_limited { " slack" } else { "" }
        );
        let damped = b.damped.map_or(DAMPED_NONE_SHORT.to_string(), |d| {
            format!("{}-{}", kg(d.lo), kg(d.hi))
        });
        let (classic, off) = b
            .classic
            .map_or(("no band".to_string(), "-".to_string()), |c| {
                (
                    format!("{}-{}", kg(c.lo), kg(c.hi)),
                    format!("{}/{}", opt(c.lo_off_percent, 2), opt(c.hi_off_percent, 2)),
                )
            });
        s.push_str(&format!(
            "  {:>7}  {:>27}  {:>27}  {:>15}  {:>17}  {:>8}  {:>6}\n",
            fmt_sig(b.amplitude_m * 1000.0, 3),
            lo,
            edge(&b.hi),
            damped,
            classic,
            off,
            if b.rig_mass_inside { "yes" } else { "no" }
        ));
    }
    if let Some(band) = r.mass_band_kg.first() {
        if let Some(m) = band.slack_mass_kg {
            s.push_str(&format!(
                "  (the spring goes slack below {} kg at a = {} mm: the bounce reaches zero stretch)\n",
                kg(m),
                fmt_sig(band.amplitude_m * 1000.0, 3)
            ));
        }
    }
    if let Some(t) = &r.threshold_amplitude {
        s.push_str(&format!(
            "  damped threshold (c_theta = {} N m s/rad, zeta_theta = {}): a > {} mm (classic 4 zeta L/3: {} mm, {} % off)\n",
            fmt_sig(t.c_theta, 3),
            fmt_sig(t.zeta_theta, 3),
            t.floquet_m.map_or("none below the slack limit".into(), |v| fmt_sig(v * 1000.0, 3)),
            fmt_sig(t.classic_m * 1000.0, 3),
            opt(t.classic_off_percent, 2)
        ));
    }
    if !r.runs.is_empty() {
        s.push_str(
            "\nruns: exchange period (spacing of swing-energy envelope maxima) and largest swing\n",
        );
        s.push_str(&format!(
            "  {:<14} {:>8}  {:>16}  {:>16}  {:>9}  {:>15}  {:>15}\n",
            "run",
            "exchange",
            "predicted [s]",
            "measured [s]",
            "classic",
            "swing pred.",
            "swing meas."
        ));
        for run in &r.runs {
            let p = &run.exchange_period_s;
            let e = |v: &Option<Estimate>| v.as_ref().map_or("-".into(), |e| est(e, ""));
            let sw = |v: Option<crate::resonance::SwingRange>| {
                v.map_or("-".into(), |v| {
                    format!("{:+.3}/{:+.3}", v.negative, v.positive)
                })
            };
            // A run without exchange has no exchange period to print.
            let (predicted, measured, classic) = if run.exchange {
                (
                    e(&p.predicted),
                    e(&p.measured),
                    opt(p.classic_small_seed, 3),
                )
            } else {
                ("-".into(), "-".into(), "-".into())
            };
            s.push_str(&format!(
                "  {:<14} {:>8}  {:>16}  {:>16}  {:>9}  {:>15}  {:>15}\n",
                run.run,
                if run.exchange { "yes" } else { "no" },
                predicted,
                measured,
                classic,
                sw(run.max_swing_rad.predicted),
                sw(run.max_swing_rad.measured),
            ));
        }
    }
    s.push_str(&format!("\nwhy: {}\n", why(r)));
    for run in &r.runs {
        for n in &run.notes {
            s.push_str(&format!("note: {n}\n"));
        }
    }
    for n in &r.notes {
        s.push_str(&format!("note: {n}\n"));
    }
    s
}

/// A mass band with the pivot damping that holds no mass: at this amplitude
/// the damping keeps the swing of every bob mass from growing.
const DAMPED_NONE: &str = "no mass: the damping keeps every swing from growing";
/// The same in the terminal's narrow column.
const DAMPED_NONE_SHORT: &str = "all stable";

/// A Markdown section for a report: the two sentences and the band table.
pub fn markdown_section(r: &ResonanceReport) -> String {
    let mut s = String::from("## Why the energy moves between bounce and swing\n\n");
    s.push_str(&why(r));
    s.push_str("\n\n| bounce amplitude [mm] | unstable bob masses [kg] | with pivot damping [kg] | rig inside |\n|---|---|---|---|\n");
    for b in &r.mass_band_kg {
        let range = match (&b.lo, &b.hi) {
            (Some(lo), Some(hi)) => format!(
                "{} to {}{}",
                kg(lo.value),
                kg(hi.value),
                if b.slack_limited { " (slack)" } else { "" }
            ),
            _ => "no mass: this bounce pumps no swing".into(),
        };
        s.push_str(&format!(
            "| {} | {range} | {} | {} |\n",
            fmt_sig(b.amplitude_m * 1000.0, 3),
            b.damped.map_or(DAMPED_NONE.into(), |d| {
                format!("{} to {}", kg(d.lo), kg(d.hi))
            }),
            if b.rig_mass_inside { "yes" } else { "no" }
        ));
    }
    s.push_str("\nFigures: `resonance-tongue.png` (the mass-amplitude plane) and `resonance-energy-<run>.png` (bounce and swing energy, measured and predicted).\n");
    s
}

/// The mass bands as a table.
pub fn band_table(r: &ResonanceReport) -> Table {
    let mut t = Table::new([
        "bounce amplitude [mm]",
        "unstable bob masses, exact [kg]",
        "with pivot damping [kg]",
        "classic formula [kg]",
        "this bob inside",
    ]);
    for b in &r.mass_band_kg {
        let range = match (&b.lo, &b.hi) {
            (Some(lo), Some(hi)) => format!(
                "{} to {}{}",
                est(lo, ""),
                est(hi, ""),
                if b.slack_limited {
                    " (slack below)"
                } else {
                    ""
                }
            ),
            _ => "no mass: this bounce pumps no swing".into(),
        };
        t.push_row([
            fmt_sig(b.amplitude_m * 1000.0, 3),
            range,
            b.damped.map_or(DAMPED_NONE.into(), |d| {
                format!("{} to {}", kg(d.lo), kg(d.hi))
            }),
            b.classic.map_or("no band".into(), |c| {
                format!(
                    "{} to {} ({} % / {} %)",
                    kg(c.lo),
                    kg(c.hi),
                    opt(c.lo_off_percent, 2),
                    opt(c.hi_off_percent, 2)
                )
            }),
            if b.rig_mass_inside { "yes" } else { "no" }.into(),
        ]);
    }
    t
}

/// The runs' exchange as a table.
pub fn runs_table(r: &ResonanceReport) -> Table {
    let mut t = Table::new([
        "run",
        "exchange",
        "period predicted [s]",
        "period measured [s]",
        "classic small-seed [s]",
        "largest swing predicted [rad]",
        "largest swing measured [rad]",
    ]);
    let e = |v: &Option<Estimate>| v.as_ref().map_or("-".into(), |e| est(e, ""));
    let sw = |v: Option<crate::resonance::SwingRange>| {
        v.map_or("-".into(), |v| {
            format!("{:+.3} / {:+.3}", v.negative, v.positive)
        })
    };
    for run in &r.runs {
        let p = &run.exchange_period_s;
        // A run without exchange has no exchange period to show.
        let period = |v: String| if run.exchange { v } else { "-".into() };
        t.push_row([
            run.run.clone(),
            if run.exchange { "yes" } else { "no" }.into(),
            period(e(&p.predicted)),
            period(e(&p.measured)),
            period(opt(p.classic_small_seed, 3)),
            sw(run.max_swing_rad.predicted),
            sw(run.max_swing_rad.measured),
        ]);
    }
    t
}

/// The energy figure of the run the sentences quote.
pub fn lead_energy_figure(res: &Resonance) -> Option<(String, FigureSet)> {
    let run = lead_run(&res.report)?;
    let tr = res.traces.iter().find(|t| t.run == run.run)?;
    energy_figure(tr, run.exchange).map(|f| (run.run.clone(), f))
}

/// At most `max` evenly spaced points of a series (figures do not need every sample).
fn thin(xs: &[f64], ys: &[f64], max: usize) -> (Vec<f64>, Vec<f64>) {
    let step = xs.len().div_ceil(max.max(1)).max(1);
    (
        xs.iter().step_by(step).copied().collect(),
        ys.iter().step_by(step).copied().collect(),
    )
}

/// The mass-amplitude plane: the instability tongue (exact, with damping,
/// classic), the slack limit, the rig's bob mass, the runs' releases and the
/// resonant mass with its interval.
pub fn tongue_figure(res: &Resonance) -> FigureSet {
    let r = &res.report;
    let mm = 1000.0;
    let mut panel = Panel::new(
        "Bob masses for which a bounce of amplitude a pumps the swing",
        "bob mass m [kg]",
        "bounce amplitude a [mm]",
    );
    // Outline of a tongue: lower edges from the top down, the tip, upper edges back up.
    let outline = |pick: &dyn Fn(&crate::resonance::TonguePoint) -> Option<(f64, f64)>,
                   tip: Option<f64>| {
        let pts: Vec<(f64, f64, f64)> = res
            .tongue
            .iter()
            .filter_map(|t| pick(t).map(|(lo, hi)| (t.amplitude_m * mm, lo, hi)))
            .collect();
        let mut xs = vec![];
        let mut ys = vec![];
        for &(a, lo, _) in pts.iter().rev() {
            xs.push(lo);
            ys.push(a);
        }
        if let Some(m) = tip {
            xs.push(m);
            ys.push(0.0);
        }
        for &(a, _, hi) in &pts {
            xs.push(hi);
            ys.push(a);
        }
        (xs, ys)
    };
    let (xs, ys) = outline(&|t| t.damped.map(|b| (b.lo, b.hi)), None);
    if !xs.is_empty() {
        panel = panel.with(
            Series::line("with the fitted pivot damping", xs, ys, Rgb::BLUISH_GREEN).with_width(5),
        );
    }
    let (xs, ys) = outline(
        &|t| t.undamped.map(|b| (b.lo, b.hi)),
        Some(r.mu_star_kg.value),
    );
    panel = panel.with(Series::line(
        "unstable inside (exact Floquet, undamped)",
        xs,
        ys,
        Rgb::BLUE,
    ));
    let (xs, ys) = outline(&|t| t.classic, Some(r.mu_star_kg.value));
    panel = panel.with(Series::dashed(
        "classic first-order formula",
        xs,
        ys,
        Rgb::ORANGE,
    ));
    let slack: Vec<(f64, f64)> = res
        .tongue
        .iter()
        .filter_map(|t| t.slack_mass_kg.map(|m| (m, t.amplitude_m * mm)))
        .collect();
    if !slack.is_empty() {
        panel = panel.with(Series::dashed(
            "spring slack to the left",
            slack.iter().map(|p| p.0).collect::<Vec<_>>(),
            slack.iter().map(|p| p.1).collect::<Vec<_>>(),
            Rgb::GREY,
        ));
    }
    panel = panel.with_vline(RefLine {
        value: r.mass_kg,
        label: format!("this bob, {} kg", kg(r.mass_kg)),
        color: Rgb::BLACK,
        dashed: true,
    });
    if let Some([lo, hi]) = r.mu_star_kg.ci95 {
        panel = panel.with(
            Series::line(
                "2:1 mass, 95% interval",
                vec![lo, hi],
                vec![0.0, 0.0],
                Rgb::VERMILLION,
            )
            .with_width(5),
        );
    }
    panel = panel.with(
        Series::points(
            "2:1 mass m*",
            vec![r.mu_star_kg.value],
            vec![0.0],
            Rgb::VERMILLION,
        )
        .with_width(4),
    );
    let runs: Vec<(f64, f64)> = r
        .runs
        .iter()
        .map(|run| (r.mass_kg, run.release.bounce_amplitude_m * mm))
        .collect();
    if !runs.is_empty() {
        panel = panel.with(
            Series::points(
                "runs' releases (operating points)",
                runs.iter().map(|p| p.0).collect::<Vec<_>>(),
                runs.iter().map(|p| p.1).collect::<Vec<_>>(),
                Rgb::BLACK,
            )
            .with_width(4),
        );
    }
    // Keep the plot on the tongue: the outer edges plus a margin.
    let mut lo = r.mass_kg.min(r.mu_star_kg.value);
    let mut hi = r.mass_kg.max(r.mu_star_kg.value);
    for t in &res.tongue {
        for b in [t.undamped.map(|b| (b.lo, b.hi)), t.classic]
            .into_iter()
            .flatten()
        {
            lo = lo.min(b.0);
            hi = hi.max(b.1);
        }
    }
    let pad = 0.08 * (hi - lo).max(0.05 * hi);
    panel = panel
        .with_x_range(lo - pad, hi + pad)
        .with_legend(Legend::Above);
    FigureSet::single(panel).with_size(1000, 620)
}

/// Bounce and swing energy against time for one run: measured above,
/// predicted below; the titles give the exchange period only for a run that
/// `exchanges` (the spacing of a still swing's maxima is no period of anything).
pub fn energy_figure(tr: &RunTraces, exchanges: bool) -> Option<FigureSet> {
    let mut panels = vec![];
    let mut y_max: f64 = 0.0;
    for (label, trace) in [("measured", &tr.measured), ("predicted", &tr.predicted)] {
        let Some(trace) = trace else { continue };
        let mut panel = Panel::new(
            &format!(
                "Run {}, {label}: slow energy envelopes (one-swing-period averages){}",
                tr.run,
                trace
                    .period
                    .filter(|_| exchanges)
                    .map_or(String::new(), |(p, _, _)| format!(
                        ", exchange period {} s",
                        fmt_sig(p, 3)
                    ))
            ),
            "time t [s]",
            "energy [J]",
        );
        if let Some(b) = &trace.bounce_energy_j {
            let (xs, ys) = thin(&trace.time_s, b, 900);
            y_max = y_max.max(ys.iter().copied().fold(0.0, f64::max));
            panel = panel.with(Series::line("bounce energy E_r", xs, ys, Rgb::BLUE));
        }
        let (xs, ys) = thin(&trace.time_s, &trace.swing_energy_j, 900);
        y_max = y_max.max(ys.iter().copied().fold(0.0, f64::max));
        panel = panel.with(Series::line(
            "swing energy E_theta",
            xs,
            ys,
            Rgb::VERMILLION,
        ));
        let at: Vec<f64> = trace
            .maxima_s
            .iter()
            .map(|&t| {
                let k = trace
                    .time_s
                    .partition_point(|&s| s < t)
                    .min(trace.time_s.len() - 1);
                trace.swing_energy_j[k]
            })
            .collect();
        if !at.is_empty() {
            panel = panel.with(
                Series::points("swing maxima", trace.maxima_s.clone(), at, Rgb::BLACK)
                    .with_width(4),
            );
        }
        panels.push(panel);
    }
    if panels.is_empty() {
        return None;
    }
    let panels = panels
        .into_iter()
        .map(|p| p.with_y_range(0.0, 1.05 * y_max.max(1e-12)))
        .collect();
    Some(FigureSet::stacked(
        Some(&format!(
            "Energy exchange between bounce and swing, run {}",
            tr.run
        )),
        panels,
    ))
}

/// Every figure of the analysis with its file stem.
pub fn figures(res: &Resonance) -> Vec<(String, FigureSet)> {
    let mut out = vec![];
    if !res.tongue.is_empty() {
        out.push(("resonance-tongue".to_string(), tongue_figure(res)));
    }
    for tr in &res.traces {
        let exchanges = res
            .report
            .runs
            .iter()
            .any(|r| r.run == tr.run && r.exchange);
        if let Some(f) = energy_figure(tr, exchanges) {
            out.push((format!("resonance-energy-{}", tr.run), f));
        }
    }
    out
}
