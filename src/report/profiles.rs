//! The profile likelihoods of a fit ([`crate::fit::profile`]) for the
//! report: a grid of panels, one per profiled parameter (the rise of the
//! objective against the parameter, the 95 % threshold it is cut at, the
//! estimate and the interval's ends), a table of the intervals beside the
//! Wald ones, and sentences naming the compensating pairs. Views only
//! draw: the profiles come computed with the fit.

use super::format::{fmt_ci, fmt_sig};
use super::plot::{FigureSet, Legend, Panel, RefLine, Rgb, Series};
use super::table::Table;
use crate::fit::identify::FitSummary;
use crate::fit::profile::{ParameterProfile, Profiles, SideEnd};

/// The paragraph before the table.
pub const INTRO: &str = "Each free parameter is pinned at a series of values and all the others (initial states included) are refitted; \
the rise of the objective, in units of the residual variance, is cut at the 95 % threshold: 3.84 (chi-square, one degree of freedom) \
for values far from a physical bound, down to 2.71 on the bound, where the likelihood-ratio statistic is half chi-square(0), half \
chi-square(1). A side that reaches a bound under the threshold ends there; one that stays under it as far as searched is open. \
Unlike the Wald interval, the profile follows the model's nonlinearity and never leaves the physical range.";

/// The figure's caption.
pub const CAPTION: &str = "Profile likelihoods of the chosen model: the rise of the objective above its minimum, divided by the \
residual variance σ² (blue, one dot per refit of all the other parameters with this one held), against each free parameter, \
the 95 % threshold (dashed grey), the estimate (vermillion) and the interval's ends (dashed green).";

/// The panels' y label: `delta`, the objective's rise above its minimum in
/// units of the residual variance (the caption says so).
const Y_LABEL: &str = "rise in objective / σ²";

/// Width a figure title takes per character [px], with room to spare: the
/// 19 px DejaVu Sans it is set in averaged 8.4 px a character on the
/// video-rig model's name (measured on the PNG), more with many `m` or `w`.
const TITLE_PX_PER_CHAR: u32 = 11;

/// Most panels per row of the grid.
const PER_ROW: usize = 4;

/// Display scale and unit of a profiled parameter: latencies in
/// milliseconds, model parameters in their own unit.
fn display(fit: &FitSummary, name: &str) -> (f64, String) {
    if name.starts_with("latency of ") {
        return (1e3, "ms".into());
    }
    let unit = fit
        .parameters
        .get(name)
        .map_or(String::new(), |p| p.unit.clone());
    (1.0, unit)
}

/// Points drawn per interval between two refits.
const CURVE_SAMPLES: usize = 24;

/// The monotone piecewise cubic through `(xs, ys)` (Fritsch-Carlson, the
/// slopes of SciPy's `PchipInterpolator`), sampled `per` times per interval
/// (the points themselves included). Between two points the curve stays
/// within their values where the data are monotone, and it is flat at a
/// point where the data turn (the estimate, a profile's minimum). Points
/// are sorted by x; non-finite ones and repeated x are left out.
pub fn monotone_cubic(xs: &[f64], ys: &[f64], per: usize) -> (Vec<f64>, Vec<f64>) {
    let mut pts: Vec<(f64, f64)> = xs
        .iter()
        .zip(ys)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| (*x, *y))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts.dedup_by(|a, b| a.0 == b.0);
    let n = pts.len();
    if n < 3 {
        return pts.into_iter().unzip();
    }
    let h: Vec<f64> = pts.windows(2).map(|w| w[1].0 - w[0].0).collect();
    let d: Vec<f64> = pts
        .windows(2)
        .zip(&h)
        .map(|(w, h)| (w[1].1 - w[0].1) / h)
        .collect();
    let mut m = vec![0.0; n];
    for i in 1..n - 1 {
        if d[i - 1] * d[i] > 0.0 {
            let (w1, w2) = (2.0 * h[i] + h[i - 1], h[i] + 2.0 * h[i - 1]);
            m[i] = (w1 + w2) / (w1 / d[i - 1] + w2 / d[i]);
        }
    }
    // The ends: a three-point estimate, kept to the sign of the end's own
    // secant and to at most three times it where the data turn.
    let end = |h0: f64, h1: f64, d0: f64, d1: f64| {
        let e = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
        if e.signum() != d0.signum() {
            0.0
        } else if d0.signum() != d1.signum() && e.abs() > 3.0 * d0.abs() {
            3.0 * d0
        } else {
            e
        }
    };
    m[0] = end(h[0], h[1], d[0], d[1]);
    m[n - 1] = end(h[n - 2], h[n - 3], d[n - 2], d[n - 3]);
    let per = per.max(1);
    let (mut cx, mut cy) = (vec![pts[0].0], vec![pts[0].1]);
    for i in 0..n - 1 {
        let ((x0, y0), (_, y1)) = (pts[i], pts[i + 1]);
        for j in 1..=per {
            let t = j as f64 / per as f64;
            let (t2, t3) = (t * t, t * t * t);
            let y = (2.0 * t3 - 3.0 * t2 + 1.0) * y0
                + (t3 - 2.0 * t2 + t) * h[i] * m[i]
                + (-2.0 * t3 + 3.0 * t2) * y1
                + (t3 - t2) * h[i] * m[i + 1];
            cx.push(if j == per {
                pts[i + 1].0
            } else {
                x0 + t * h[i]
            });
            cy.push(if j == per { y1 } else { y });
        }
    }
    (cx, cy)
}

/// One panel: delta against the value.
fn panel(p: &ParameterProfile, scale: f64, unit: &str, first: bool) -> Panel {
    let xs: Vec<f64> = p.points.iter().map(|q| q.value * scale).collect();
    let deltas: Vec<f64> = p.points.iter().map(|q| q.delta).collect();
    let thresholds: Vec<f64> = p.points.iter().map(|q| q.threshold).collect();
    let title = format!("{}: {}", p.name, p.identifiability.as_str());
    let x_label = if unit.is_empty() {
        p.name.clone()
    } else {
        format!("{} [{unit}]", p.name)
    };
    let mut panel = Panel::new(&title, &x_label, Y_LABEL)
        .with(Series::dashed(
            "95 % threshold",
            xs.clone(),
            thresholds,
            Rgb::GREY,
        ))
        .with({
            // The curve through the refits, not straight segments between
            // them: a monotone cubic, so it neither overshoots a refit nor
            // dips below the minimum between two.
            let (cx, cy) = monotone_cubic(&xs, &deltas, CURVE_SAMPLES);
            Series::line("profile", cx, cy, Rgb::FIT)
        })
        .with(Series::points("refits", xs, deltas, Rgb::FIT).with_width(3))
        .with_vline(RefLine {
            value: p.estimate * scale,
            label: "estimate".into(),
            color: Rgb::PREDICTED,
            dashed: false,
        })
        .with_hline(RefLine::zero());
    let mut labelled = false;
    for (end, how) in p.ci95.iter().zip(p.ends) {
        if let Some(v) = end {
            let label = match how {
                SideEnd::Bound => "interval end (bound)",
                _ => "interval end",
            };
            panel = panel.with_vline(RefLine {
                value: v * scale,
                label: if labelled {
                    String::new()
                } else {
                    label.into()
                },
                color: Rgb::BLUISH_GREEN,
                dashed: true,
            });
            labelled = true;
        }
    }
    if !first {
        panel = panel.with_legend(Legend::Hidden);
    }
    panel
}

/// The grid of profile panels for the model `label`, `None` when nothing
/// was profiled. Rows are balanced (7 panels: 4 and 3), at most
/// [`PER_ROW`] wide.
pub fn profiles_figure(fit: &FitSummary, profiles: &Profiles, label: &str) -> Option<FigureSet> {
    let n = profiles.profiles.len();
    if n == 0 {
        return None;
    }
    let rows = n.div_ceil(PER_ROW);
    let per_row = n.div_ceil(rows);
    // The caption says what a point is; the title names the model only,
    // and the figure is made wide enough for it.
    let title = format!("Profile likelihoods of {label}");
    let mut set = FigureSet::new(Some(&title));
    for (i, chunk) in profiles.profiles.chunks(per_row).enumerate() {
        let row: Vec<Panel> = chunk
            .iter()
            .enumerate()
            .map(|(j, p)| {
                let (scale, unit) = display(fit, &p.name);
                panel(p, scale, &unit, i == 0 && j == 0)
            })
            .collect();
        set = set.with_row(row);
    }
    let title_width = (title.chars().count() as u32 + 4) * TITLE_PX_PER_CHAR;
    let width = (per_row as u32 * 280).max(800).max(title_width);
    Some(set.with_size(width, if rows > 2 { 290 } else { 320 }))
}

/// The intervals side by side: profile, Wald, identifiability.
pub fn profiles_table(fit: &FitSummary, profiles: &Profiles) -> Table {
    let mut t = Table::new([
        "parameter",
        "estimate",
        "profile 95 %",
        "Wald 95 %",
        "identifiability",
    ]);
    let t975 = crate::dist::t975(fit.n_samples.saturating_sub(fit.n_estimated).max(1));
    for p in &profiles.profiles {
        let (scale, unit) = display(fit, &p.name);
        let estimate = match crate::fit::identify::latency_channel(&p.name) {
            Some(ch) => fit.latency.get(&ch),
            None => fit.parameters.get(&p.name),
        };
        // From the standard error, as the fit computes it: the summary's
        // ci95 may already be the profile interval (the investigation's
        // final fit reports those), and a parameter the profile finds
        // unidentifiable has none.
        let wald = estimate
            .filter(|e| e.ci95.is_some())
            .and_then(|e| Some((e.value, e.std_err?)))
            .map(|(v, se)| [v - t975 * se, v + t975 * se]);
        let side = |v: Option<f64>| v.map_or("open".to_string(), |v| fmt_sig(v * scale, 4));
        let profile = match p.ci95 {
            [Some(lo), Some(hi)] => fmt_ci(lo * scale, hi * scale, &unit),
            [lo, hi] => format!("[{}, {}] {unit}", side(lo), side(hi)),
        };
        t.push_row([
            p.name.clone(),
            format!("{} {unit}", fmt_sig(p.estimate * scale, 5)),
            profile,
            wald.map_or("-".into(), |[lo, hi]| fmt_ci(lo * scale, hi * scale, &unit)),
            p.identifiability.as_str().into(),
        ]);
    }
    t
}

/// Which parameter moves along each profile, in sentences; pairs that
/// name each other are said once.
pub fn compensating_pairs(profiles: &Profiles) -> Vec<String> {
    let mut out = vec![];
    let mut said: Vec<(String, String)> = vec![];
    for p in &profiles.profiles {
        let Some((other, rate)) = &p.compensating else {
            continue;
        };
        let mutual = profiles
            .profiles
            .iter()
            .find(|q| &q.name == other)
            .and_then(|q| q.compensating.as_ref())
            .is_some_and(|(back, _)| back == &p.name);
        if mutual && said.contains(&(other.clone(), p.name.clone())) {
            continue;
        }
        said.push((p.name.clone(), other.clone()));
        let direction = if *rate < 0.0 { "down" } else { "up" };
        out.push(format!(
            "Along the profile of {}, {other} moves {direction} by {:.2} of its standard errors per standard error of {}{}.",
            p.name,
            rate.abs(),
            p.name,
            if mutual {
                format!(" (and {} moves most along the profile of {other}): the data fix a combination of the two better than either", p.name)
            } else {
                String::new()
            }
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::monotone_cubic;

    #[test]
    fn the_curve_passes_through_every_point() {
        let xs = [0.3, 0.1, 0.2, 0.5, 0.4];
        let ys = [0.9, 3.2, 1.1, 3.9, 0.0];
        let (cx, cy) = monotone_cubic(&xs, &ys, 10);
        assert_eq!(cx.len(), 4 * 10 + 1);
        for (x, y) in xs.iter().zip(&ys) {
            let k = cx.iter().position(|c| c == x).expect("point drawn");
            assert_eq!(cy[k], *y);
        }
    }

    #[test]
    fn straight_data_give_the_straight_line() {
        let xs: Vec<f64> = (0..5).map(|i| 1.0 + 0.7 * i as f64 * i as f64).collect();
        let ys: Vec<f64> = xs.iter().map(|x| 2.0 - 3.0 * x).collect();
        let (cx, cy) = monotone_cubic(&xs, &ys, 16);
        for (x, y) in cx.iter().zip(&cy) {
            assert!((y - (2.0 - 3.0 * x)).abs() < 1e-12, "{x}: {y}");
        }
    }

    #[test]
    fn no_overshoot_and_flat_at_the_minimum() {
        // A profile's shape: five refits about a minimum at the estimate.
        let xs = [-2.0, -1.0, 0.0, 1.0, 2.0];
        let ys = [4.1, 1.0, 0.0, 0.9, 3.8];
        let (cx, cy) = monotone_cubic(&xs, &ys, 50);
        for (x, y) in cx.iter().zip(&cy) {
            // Each interval's values lie between its two points' values.
            let i = xs.iter().rposition(|v| v <= x).unwrap().min(3);
            let (lo, hi) = (ys[i].min(ys[i + 1]), ys[i].max(ys[i + 1]));
            assert!(*y >= lo - 1e-12 && *y <= hi + 1e-12, "{x}: {y}");
        }
        // The slope at the minimum is zero: the samples beside it rise on
        // both sides by second order only.
        let k = cx.iter().position(|x| *x == 0.0).unwrap();
        let (left, right) = (cy[k - 1], cy[k + 1]);
        let step = cx[k + 1] - cx[k];
        assert!(left > 0.0 && right > 0.0);
        assert!(left < 10.0 * step * step && right < 10.0 * step * step);
    }
}
