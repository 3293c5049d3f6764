//! Turning points of a decaying oscillation: noise level, hysteresis crossings
//! about a centre, and the extremum between each pair of crossings refined by a
//! least-squares parabola.

use super::lsq::lstsq;
use super::maps::AmplitudeMap;
use crate::signal::median_in_place;
use nalgebra::DMatrix;

/// Kind of turning point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum PeakKind {
    /// local maximum (above the equilibrium)
    Max,
    /// local minimum (below the equilibrium)
    Min,
}

/// One turning point.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct Peak {
    /// Time of the turning point [s] (parabola vertex).
    pub time_s: f64,
    /// Signal value at the turning point [channel unit] (parabola vertex).
    pub value: f64,
    /// Maximum or minimum.
    pub kind: PeakKind,
    /// Standard error of `value` from the parabola fit [channel unit].
    pub value_se: f64,
}

/// Robust white-noise standard deviation [channel unit]: residuals of linear
/// interpolation between each sample's neighbours, scaled for their variance
/// (1 + w1^2 + w2^2) sigma^2, then median absolute value / 0.6745. Smooth signal
/// curvature leaks in only at second order in the sampling step.
pub(crate) fn noise_sigma(t: &[f64], y: &[f64]) -> f64 {
    let n = t.len();
    if n < 3 {
        return 0.0;
    }
    let mut r: Vec<f64> = (1..n - 1)
        .map(|i| {
            let h = t[i + 1] - t[i - 1];
            let w1 = (t[i + 1] - t[i]) / h;
            let w2 = (t[i] - t[i - 1]) / h;
            let interp = w1 * y[i - 1] + w2 * y[i + 1];
            (y[i] - interp).abs() / (1.0 + w1 * w1 + w2 * w2).sqrt()
        })
        .collect();
    median_in_place(&mut r) / 0.674_489_75
}

/// Indices where the signal passes fully through the band centre +- h:
/// (index of the first sample beyond the band, true for an upward crossing).
/// Alternation is guaranteed by construction.
fn hysteresis_crossings(y: &[f64], centre: f64, h: f64) -> Vec<(usize, bool)> {
    let mut out = Vec::new();
    // state: Some(true) = last seen above band, Some(false) = below.
    let mut state: Option<bool> = None;
    for (i, &v) in y.iter().enumerate() {
        let d = v - centre;
        if d > h {
            if state == Some(false) {
                out.push((i, true));
            }
            state = Some(true);
        } else if d < -h {
            if state == Some(true) {
                out.push((i, false));
            }
            state = Some(false);
        }
    }
    out
}

/// Remove crossing pairs far closer together than the typical spacing
/// (spikes or noise bursts that beat the hysteresis): both members of a pair
/// whose spacing is under a quarter of the median spacing are dropped, which
/// keeps the alternation.
fn prune_close(t: &[f64], mut c: Vec<(usize, bool)>) -> Vec<(usize, bool)> {
    loop {
        if c.len() < 4 {
            return c;
        }
        let mut gaps: Vec<f64> = c.windows(2).map(|w| t[w[1].0] - t[w[0].0]).collect();
        let med = median_in_place(&mut gaps);
        let pos = c
            .windows(2)
            .position(|w| t[w[1].0] - t[w[0].0] < 0.25 * med);
        match pos {
            Some(i) => {
                c.drain(i..i + 2);
            }
            None => return c,
        }
    }
}

/// What the refinement needs besides the samples.
#[derive(Clone, Copy)]
pub(crate) struct Shape {
    /// Equilibrium estimate [unit] (for the amplitude in the shape correction).
    pub centre: f64,
    /// Waveform near a turning point: linear oscillator or pendulum.
    pub map: AmplitudeMap,
}

/// Least-squares parabola through samples a..=b, corrected for the quartic
/// term of the waveform: (vertex time, vertex value, its standard error), or
/// None when the fit has the wrong curvature or the vertex falls outside.
///
/// Near a turning point of amplitude A the free motion is
/// y = c0 + c2 u^2 + c4 u^4 + c6 u^6 + ..., in any time scale, with (for a
/// maximum; odd powers of c2 flip with it for a minimum)
/// c4 = c2^2 g4 / (6 A) and c6 = -c2^3 g6 / 90, where a linear oscillator has
/// g4 = 1, g6 = -1/A^2 and a pendulum (th'' = -w0^2 sin th, so at the turning
/// point th4 = w0^4 s c and th6 = w0^6 s (3 s^2 - c^2), s = sin A, c = cos A)
/// has g4 = A c / s and g6 = (3 s^2 - c^2) / s^2. A parabola absorbs these
/// terms into its coefficients by the projections of u^4 and u^6 on the
/// design; that part is removed, so the value does not depend on the window
/// width (without this, a +-phi window on a cosine reads the vertex low by
/// about phi^4/280, and a pendulum near A = pi/2, whose top is flat to
/// fourth order, far more).
fn parabola(
    t: &[f64],
    y: &[f64],
    (a, b): (usize, usize),
    t0: f64,
    kind: PeakKind,
    shape: Shape,
) -> Option<(f64, f64, f64)> {
    let n = b - a + 1;
    if n < 4 {
        return None;
    }
    // Centre and scale time for conditioning.
    let s = (t[b] - t[a]).max(f64::MIN_POSITIVE);
    let x = DMatrix::from_fn(n, 3, |r, c| ((t[a + r] - t0) / s).powi(c as i32));
    let f = lstsq(&x, &y[a..=b])?;
    let u4: Vec<f64> = (a..=b).map(|i| ((t[i] - t0) / s).powi(4)).collect();
    let u6: Vec<f64> = (a..=b).map(|i| ((t[i] - t0) / s).powi(6)).collect();
    let proj = lstsq(&x, &u4)?;
    let proj6 = lstsq(&x, &u6)?;
    let (mut c0, mut c1, mut c2) = (f.coef[0], f.coef[1], f.coef[2]);
    let sgn = match kind {
        PeakKind::Max => 1.0,
        PeakKind::Min => -1.0,
    };
    if sgn * c2 >= 0.0 {
        return None;
    }
    // Fixed-point passes: c4 and c6 from the current corrected curvature and
    // amplitude (the raw curvature itself carries ~3 % of the quartic term).
    for _ in 0..4 {
        let amp = (c0 - c1 * c1 / (4.0 * c2) - shape.centre).abs();
        if amp <= 0.0 {
            break;
        }
        // g4 = c4 A / c2^2 * 6, g6 = -90 c6 / c2^3 (see the doc comment).
        let (g4, g6) = match shape.map {
            AmplitudeMap::Pendulum if amp > 1e-6 => {
                let (sn, cs) = amp.sin_cos();
                (amp * cs / sn, (3.0 * sn * sn - cs * cs) / (sn * sn))
            }
            _ => (1.0, -1.0 / (amp * amp)),
        };
        let c2f = c2;
        let c4 = sgn * c2f * c2f * g4 / (6.0 * amp);
        let c6 = -c2f * c2f * c2f * g6 / 90.0;
        c0 = f.coef[0] - proj.coef[0] * c4 - proj6.coef[0] * c6;
        c1 = f.coef[1] - proj.coef[1] * c4 - proj6.coef[1] * c6;
        c2 = f.coef[2] - proj.coef[2] * c4 - proj6.coef[2] * c6;
    }
    if sgn * c2 >= 0.0 {
        return None;
    }
    let u = -c1 / (2.0 * c2);
    let (ua, ub) = ((t[a] - t0) / s, (t[b] - t0) / s);
    if !(u >= ua && u <= ub) {
        return None;
    }
    // Vertex value c0 - c1^2/(4 c2), less the noise part of c1^2: E[c1^2] =
    // c1_true^2 + Var(c1), so the plain vertex over-reads every extremum by
    // Var(c1)/(4|c2|), a bias that grows as the amplitude (and |c2|) shrinks
    // and so mimics a smaller damping ratio.
    let var_c1 = f.cov(1, 1);
    let var_c1 = if var_c1.is_finite() { var_c1 } else { 0.0 };
    let value = c0 - (c1 * c1 - var_c1) / (4.0 * c2);
    // Delta method on the vertex value c0 - c1^2/(4 c2).
    let g = [1.0, -c1 / (2.0 * c2), c1 * c1 / (4.0 * c2 * c2)];
    let mut var = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            var += g[i] * g[j] * f.cov(i, j);
        }
    }
    Some((t0 + u * s, value, var.max(0.0).sqrt()))
}

/// Sample window [a, b] within `half_width` seconds of `tc` (at least three
/// samples on each side where the segment [lo, hi] allows).
fn window(t: &[f64], tc: f64, lo: usize, hi: usize, half_width: f64) -> (usize, usize) {
    let ic = match t[lo..=hi].binary_search_by(|v| v.total_cmp(&tc)) {
        Ok(i) | Err(i) => (lo + i).min(hi),
    };
    let mut a = ic;
    while a > lo && tc - t[a - 1] <= half_width {
        a -= 1;
    }
    let mut b = ic;
    while b < hi && t[b + 1] - tc <= half_width {
        b += 1;
    }
    (a.min(ic.saturating_sub(3).max(lo)), b.max((ic + 3).min(hi)))
}

/// Refine the extremum near sample `im` with a parabola through the samples
/// within `half_width` seconds. The window is then re-centred on the vertex and
/// the fit repeated: a window centred on the largest (noisy) sample would
/// include that sample's upward noise in every fit, biasing each amplitude up
/// by a constant that mimics negative Coulomb friction. When the fit fails
/// (noise beats the curvature in a narrow window) the window is widened, up
/// to four times; only then is the raw sample kept (with no standard error).
#[allow(clippy::too_many_arguments)]
fn refine(
    t: &[f64],
    y: &[f64],
    im: usize,
    lo: usize,
    hi: usize,
    half_width: f64,
    kind: PeakKind,
    shape: Shape,
) -> Peak {
    let raw = Peak {
        time_s: t[im],
        value: y[im],
        kind,
        value_se: f64::NAN,
    };
    let mut hw = half_width;
    for _ in 0..4 {
        let mut tc = t[im];
        let mut out = None;
        for _ in 0..3 {
            match parabola(t, y, window(t, tc, lo, hi, hw), tc, kind, shape) {
                Some((tv, v, se)) => {
                    out = Some(Peak {
                        time_s: tv,
                        value: v,
                        kind,
                        value_se: se,
                    });
                    tc = tv;
                }
                None => {
                    out = None;
                    break;
                }
            }
        }
        if let Some(p) = out {
            return p;
        }
        hw *= 1.5;
    }
    raw
}

/// Turning points found about `centre` with hysteresis half-band `h`.
pub(crate) struct PeakSearch {
    /// Refined turning points, alternating in kind.
    pub peaks: Vec<Peak>,
}

/// Find the turning points. Between an upward and the next downward crossing
/// there is exactly one maximum to report (the largest sample, refined), and a
/// minimum between a downward and the next upward crossing. The parts of the
/// record before the first and after the last crossing are not used: a turning
/// point there has data on one side only.
pub(crate) fn find_peaks(
    t: &[f64],
    y: &[f64],
    centre: f64,
    h: f64,
    window_fraction: f64,
    map: AmplitudeMap,
) -> PeakSearch {
    let shape = Shape { centre, map };
    let cr = prune_close(t, hysteresis_crossings(y, centre, h));
    if cr.len() < 2 {
        return PeakSearch { peaks: Vec::new() };
    }
    let mut gaps: Vec<f64> = cr.windows(2).map(|w| t[w[1].0] - t[w[0].0]).collect();
    let half_period = median_in_place(&mut gaps);
    let half_width = window_fraction * half_period;
    let mut peaks = Vec::with_capacity(cr.len());
    for w in cr.windows(2) {
        let (i0, up) = w[0];
        let i1 = w[1].0;
        let kind = if up { PeakKind::Max } else { PeakKind::Min };
        let seg = &y[i0..i1];
        let rel = match kind {
            PeakKind::Max => seg
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map(|p| p.0),
            PeakKind::Min => seg
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(b.1))
                .map(|p| p.0),
        }
        .unwrap_or(0);
        peaks.push(refine(t, y, i0 + rel, i0, i1 - 1, half_width, kind, shape));
    }
    PeakSearch { peaks }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parabola_refines_sine_peaks() {
        let t: Vec<f64> = (0..4000).map(|i| i as f64 * 0.003).collect();
        let y: Vec<f64> = t.iter().map(|t| 0.2 + (2.0 * t + 0.3).sin()).collect();
        let ps = find_peaks(&t, &y, 0.2, 0.05, 0.2, AmplitudeMap::Linear);
        assert!(ps.peaks.len() >= 5, "{}", ps.peaks.len());
        for p in &ps.peaks {
            let expect = match p.kind {
                PeakKind::Max => 1.2,
                PeakKind::Min => -0.8,
            };
            // Quartic-corrected parabola over phase +-0.2 pi: the u^6 remainder
            // is ~1e-6 of the amplitude.
            assert!((p.value - expect).abs() < 3e-6, "{p:?}");
            let phase = 2.0 * p.time_s + 0.3 - std::f64::consts::FRAC_PI_2;
            let r = phase.rem_euclid(std::f64::consts::PI);
            assert!(r.min(std::f64::consts::PI - r) < 1e-6, "{p:?}");
        }
    }

    #[test]
    fn noise_sigma_of_white_noise() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let nd = Normal::new(0.0, 0.01).unwrap();
        let t: Vec<f64> = (0..20000).map(|i| i as f64 * 1e-3).collect();
        let y: Vec<f64> = t.iter().map(|t| t.sin() + nd.sample(&mut rng)).collect();
        let s = noise_sigma(&t, &y);
        assert!((s - 0.01).abs() < 0.0005, "{s}");
    }
}
