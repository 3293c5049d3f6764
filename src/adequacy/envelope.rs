//! Amplitude envelopes of oscillatory signals, their decay (exponential or
//! linear), and the energy-exchange period between two channels.

use super::spectrum::{fft_in_place, interpolate_linear, to_uniform_grid};
use super::stats::{estimate_noise_floor, NoiseFloorOptions};
use super::{check_finite, check_min_len, check_same_len, check_times, mean, AdequacyError};
use crate::signal::median;
use rustfft::num_complex::Complex;
use serde::{Deserialize, Serialize};

/// How an envelope was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum EnvelopeMethod {
    /// Half the peak-to-peak swing between consecutive half-cycle extrema.
    PeakToPeak,
    /// Magnitude of the analytic signal (Hilbert transform via FFT).
    Hilbert,
}

/// Amplitude envelope `A(t)` of an oscillatory signal.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Envelope {
    /// Method.
    pub method: EnvelopeMethod,
    /// Times of the envelope samples [s].
    pub t: Vec<f64>,
    /// Amplitude (half peak-to-peak), channel unit.
    pub amplitude: Vec<f64>,
    /// Oscillation period from the spacing of extrema (twice the median
    /// half-cycle spacing) [s]; `None` for the Hilbert envelope.
    pub period_s: Option<f64>,
}

/// Options of the peak-to-peak envelope.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct PeakEnvelopeOptions {
    /// Hysteresis half-width around the signal mean, channel unit: a new
    /// half cycle starts only when the signal leaves the band
    /// `mean ± hysteresis`, so noise near a zero crossing does not split a
    /// half cycle. `None`: 3 times the data-only noise floor
    /// ([`estimate_noise_floor`], third differences, MAD).
    pub hysteresis: Option<f64>,
}

/// Peak-to-peak envelope: split the signal into half cycles at crossings of
/// its mean (with hysteresis), take each half cycle's extremum (refined by a
/// least-squares parabola through the samples around it), and give
/// `A = |e_i - e_{i+1}| / 2` at the mid time of consecutive extrema. Using
/// peak-to-peak differences cancels a constant offset of the sensor. A first
/// or last half cycle whose extremum sits on the record boundary is dropped
/// (its true extremum may lie outside). For an exponentially decaying
/// signal the mid-point convention multiplies the envelope by the constant
/// `cosh(T/(4 tau))`, which does not bias the fitted time constant.
pub fn peak_envelope(
    t: &[f64],
    x: &[f64],
    options: &PeakEnvelopeOptions,
) -> Result<Envelope, AdequacyError> {
    check_times(t)?;
    check_same_len("time vs signal", t, x)?;
    check_finite("signal", x)?;
    check_min_len("peak envelope", x, 16)?;
    let h = match options.hysteresis {
        Some(h) if h.is_finite() && h >= 0.0 => h,
        Some(h) => {
            return Err(AdequacyError::InvalidParameter {
                what: "hysteresis",
                value: h,
                why: "must be finite and >= 0",
            })
        }
        None => 3.0 * estimate_noise_floor(t, x, &NoiseFloorOptions::default())?.sigma,
    };
    let c = mean(x);
    let n = x.len();
    // (time, value) of each half-cycle extremum.
    let mut extrema: Vec<(f64, f64)> = Vec::new();
    let mut sign = 0i8;
    let mut best = 0usize;
    let mut start = 0usize;
    let close = |k: usize, lobe: (usize, usize), out: &mut Vec<(f64, f64)>| {
        // An extremum on the record boundary may be truncated: drop it.
        if k > 0 && k + 1 < n {
            out.push(refine_extremum(t, x, k, lobe));
        }
    };
    for k in 0..n {
        let d = x[k] - c;
        match sign {
            0 => {
                if d > h || d < -h {
                    sign = if d > h { 1 } else { -1 };
                    best = k;
                    start = k;
                }
            }
            1 => {
                if d < -h {
                    close(best, (start, k), &mut extrema);
                    sign = -1;
                    best = k;
                    start = k;
                } else if x[k] > x[best] {
                    best = k;
                }
            }
            _ => {
                if d > h {
                    close(best, (start, k), &mut extrema);
                    sign = 1;
                    best = k;
                    start = k;
                } else if x[k] < x[best] {
                    best = k;
                }
            }
        }
    }
    // The last, unfinished lobe is dropped: its extremum may lie beyond the record.
    if extrema.len() < 3 {
        return Err(AdequacyError::TooFewSamples {
            what: "peak envelope (half cycles)",
            needed: 3,
            got: extrema.len(),
        });
    }
    let spacing: Vec<f64> = extrema.windows(2).map(|w| w[1].0 - w[0].0).collect();
    let (te, amp) = extrema
        .windows(2)
        .map(|w| (0.5 * (w[0].0 + w[1].0), 0.5 * (w[0].1 - w[1].1).abs()))
        .unzip();
    Ok(Envelope {
        method: EnvelopeMethod::PeakToPeak,
        t: te,
        amplitude: amp,
        period_s: Some(2.0 * median(&spacing)),
    })
}

/// Extremum of a lobe around sample k: (time, value).
///
/// A least-squares parabola through the samples within ±1/6 of the lobe
/// length around the extreme sample (at least k-1..=k+1). Fitting several
/// samples averages the noise; taking the extreme sample alone would pick
/// the largest noise excursion and bias small amplitudes upwards. Over
/// ±1/6 of a half cycle (±30° of phase) a cosine differs from its parabola
/// by under 0.4 %, a constant factor that does not bias decay rates.
fn refine_extremum(t: &[f64], x: &[f64], k: usize, lobe: (usize, usize)) -> (f64, f64) {
    let half = ((lobe.1 - lobe.0) / 6).max(1);
    let lo = k.saturating_sub(half).max(lobe.0.min(k - 1));
    let hi = (k + half).min(lobe.1.max(k + 1)).min(x.len() - 1);
    // Normal equations of y = a + b s + c s^2 with s = t - t_k (centring keeps
    // them well conditioned); solved by Cholesky, never inverted.
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    let mut v = nalgebra::Vector3::<f64>::zeros();
    for j in lo..=hi {
        let s = t[j] - t[k];
        let phi = nalgebra::Vector3::new(1.0, s, s * s);
        m += phi * phi.transpose();
        v += phi * x[j];
    }
    let Some(coef) = m.cholesky().map(|ch| ch.solve(&v)) else {
        return (t[k], x[k]);
    };
    let (a, b, c) = (coef[0], coef[1], coef[2]);
    if c == 0.0 {
        return (t[k], x[k]);
    }
    let s = (-b / (2.0 * c)).clamp(t[lo] - t[k], t[hi] - t[k]);
    (t[k] + s, a + b * s + c * s * s)
}

/// Hilbert envelope: remove the mean, form the analytic signal
/// `z = x + i H[x]` by zeroing negative frequencies of the FFT (rustfft)
/// and doubling positive ones, and return `|z|` on the (uniform, resampled
/// if needed) grid. The FFT treats the record as periodic, so the envelope
/// rings near both ends (Gibbs); `trim_fraction` of the record (e.g. 0.05)
/// is dropped at each end. Valid for a mono-component signal; with two
/// modes present, band-limit first (anchors-features.md §4.5).
pub fn hilbert_envelope(
    t: &[f64],
    x: &[f64],
    trim_fraction: f64,
) -> Result<Envelope, AdequacyError> {
    check_min_len("Hilbert envelope", x, 16)?;
    if !(0.0..0.5).contains(&trim_fraction) {
        return Err(AdequacyError::InvalidParameter {
            what: "trim fraction",
            value: trim_fraction,
            why: "must lie in [0, 0.5)",
        });
    }
    let u = to_uniform_grid(t, x)?;
    let n = u.values.len();
    let m = mean(&u.values);
    let mut buf: Vec<Complex<f64>> = u.values.iter().map(|v| Complex::new(v - m, 0.0)).collect();
    fft_in_place(&mut buf, false);
    for (k, z) in buf.iter_mut().enumerate() {
        let gain = if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
            1.0
        } else if k < n.div_ceil(2) {
            2.0
        } else {
            0.0
        };
        *z *= gain;
    }
    fft_in_place(&mut buf, true);
    let skip = (trim_fraction * n as f64).round() as usize;
    let range = skip..n - skip;
    Ok(Envelope {
        method: EnvelopeMethod::Hilbert,
        t: range.clone().map(|k| u.t0 + k as f64 * u.dt).collect(),
        amplitude: range.map(|k| buf[k].norm() / n as f64).collect(),
        period_s: None,
    })
}

/// Which envelope shape fits better.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum EnvelopeShape {
    /// `A = A0 exp(-t/tau)`: viscous damping.
    Exponential,
    /// `A = A0 - s t`: Coulomb (dry) friction.
    Linear,
}

/// Exponential and straight-line fits to an envelope.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct DecayFit {
    /// Number of envelope samples used.
    pub n: usize,
    /// Decay rate `lambda` of `A = A0 exp(-lambda t)` [1/s] (negative: growth).
    pub decay_rate_per_s: f64,
    /// Standard error of the decay rate [1/s].
    pub decay_rate_se: f64,
    /// Time constant `tau = 1/lambda` [s] when the envelope decays.
    pub tau_s: Option<f64>,
    /// Exponential amplitude at t = 0, channel unit.
    pub exp_a0: f64,
    /// RMS of `A - A0 exp(-lambda t)`, channel unit.
    pub exp_rms: f64,
    /// Straight line `A = lin_a0 - lin_slope t`: intercept, channel unit.
    pub lin_a0: f64,
    /// Amplitude lost per second [channel unit/s] (positive: decay).
    pub lin_slope_per_s: f64,
    /// Standard error of the slope [channel unit/s].
    pub lin_slope_se: f64,
    /// RMS of `A - (lin_a0 - lin_slope t)`, channel unit.
    pub lin_rms: f64,
    /// Shape with the smaller RMS (both have two parameters).
    pub better: EnvelopeShape,
    /// `A_end / A_start` of the exponential fit over the envelope's span.
    pub fitted_ratio_over_span: f64,
}

/// Fit `ln A = ln A0 - lambda t` and `A = a0 - s t` to an envelope.
///
/// The log fit is weighted by `A^2` (minimising `sum A^2 (ln A - ln Â)^2`,
/// which to first order equals the amplitude-space residual sum of squares)
/// so small, noise-dominated late amplitudes do not dominate; both fits are
/// then compared on the same amplitude-space RMS. Viscous damping gives a
/// straight line in `ln A`, Coulomb friction a straight line in `A`
/// (anchors-features.md §4.3–4.4). Non-positive amplitudes are skipped for
/// the log fit.
pub fn fit_decay(envelope: &Envelope) -> Result<DecayFit, AdequacyError> {
    let (t, a) = (&envelope.t, &envelope.amplitude);
    check_same_len("envelope time vs amplitude", t, a)?;
    check_finite("envelope", a)?;
    let pos: Vec<(f64, f64)> = t
        .iter()
        .zip(a)
        .filter(|(_, &v)| v > 0.0)
        .map(|(&t, &v)| (t, v))
        .collect();
    if pos.len() < 3 {
        return Err(AdequacyError::TooFewSamples {
            what: "decay fit (positive envelope samples)",
            needed: 3,
            got: pos.len(),
        });
    }
    let (ts, ls, ws): (Vec<f64>, Vec<f64>, Vec<f64>) = {
        let mut ts = Vec::new();
        let mut ls = Vec::new();
        let mut ws = Vec::new();
        for &(ti, ai) in &pos {
            ts.push(ti);
            ls.push(ai.ln());
            ws.push(ai * ai);
        }
        (ts, ls, ws)
    };
    let exp = weighted_line(&ts, &ls, &ws)?;
    let lambda = -exp.slope;
    let exp_a0 = exp.intercept.exp();
    let exp_rms = (t
        .iter()
        .zip(a)
        .map(|(ti, ai)| (ai - exp_a0 * (-lambda * ti).exp()).powi(2))
        .sum::<f64>()
        / t.len() as f64)
        .sqrt();
    let ones = vec![1.0; t.len()];
    let lin = weighted_line(t, a, &ones)?;
    let lin_rms = (t
        .iter()
        .zip(a)
        .map(|(ti, ai)| (ai - lin.intercept - lin.slope * ti).powi(2))
        .sum::<f64>()
        / t.len() as f64)
        .sqrt();
    let span = t[t.len() - 1] - t[0];
    Ok(DecayFit {
        n: t.len(),
        decay_rate_per_s: lambda,
        decay_rate_se: exp.slope_se,
        tau_s: (lambda > 0.0).then(|| 1.0 / lambda),
        exp_a0,
        exp_rms,
        lin_a0: lin.intercept,
        lin_slope_per_s: -lin.slope,
        lin_slope_se: lin.slope_se,
        lin_rms,
        better: if lin_rms < exp_rms {
            EnvelopeShape::Linear
        } else {
            EnvelopeShape::Exponential
        },
        fitted_ratio_over_span: (-lambda * span).exp(),
    })
}

struct Line {
    intercept: f64,
    slope: f64,
    slope_se: f64,
}

/// Weighted straight-line least squares with the slope's standard error
/// scaled by the residual variance (weights are relative).
fn weighted_line(x: &[f64], y: &[f64], w: &[f64]) -> Result<Line, AdequacyError> {
    let n = x.len();
    if n < 3 {
        return Err(AdequacyError::TooFewSamples {
            what: "straight-line fit",
            needed: 3,
            got: n,
        });
    }
    let sw: f64 = w.iter().sum();
    // Centre x and y on their weighted means so the normal equations decouple
    // (no ill-conditioning from large absolute times).
    let xm = x.iter().zip(w).map(|(a, b)| a * b).sum::<f64>() / sw;
    let ym = y.iter().zip(w).map(|(a, b)| a * b).sum::<f64>() / sw;
    let sxx: f64 = x.iter().zip(w).map(|(a, b)| b * (a - xm).powi(2)).sum();
    if sxx <= 0.0 {
        return Err(AdequacyError::ZeroVariance("straight-line fit (abscissa)"));
    }
    let sxy: f64 = x
        .iter()
        .zip(y)
        .zip(w)
        .map(|((a, b), c)| c * (a - xm) * (b - ym))
        .sum();
    let slope = sxy / sxx;
    let intercept = ym - slope * xm;
    let ssr: f64 = x
        .iter()
        .zip(y)
        .zip(w)
        .map(|((a, b), c)| c * (b - intercept - slope * a).powi(2))
        .sum();
    let s2 = ssr / (n - 2) as f64;
    Ok(Line {
        intercept,
        slope,
        slope_se: (s2 / sxx).sqrt(),
    })
}

/// The dominant period of an amplitude envelope.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct EnvelopePeriod {
    /// Period [s].
    pub period_s: f64,
    /// Frequency `1/period` [Hz].
    pub frequency_hz: f64,
    /// Number of such periods in the envelope's span.
    pub n_cycles: f64,
}

/// Dominant modulation period of an envelope: resample onto a uniform grid
/// (median envelope spacing), remove the least-squares straight line (a
/// slow decay would otherwise dominate the lowest bins), Hann window,
/// zero-pad 16 times, and take the largest spectral peak at or above one
/// cycle per span, refined by Gaussian interpolation. Needs at least one
/// full modulation cycle in the record; two or more give a sharper estimate.
pub fn envelope_period(envelope: &Envelope) -> Result<EnvelopePeriod, AdequacyError> {
    let (t, a) = (&envelope.t, &envelope.amplitude);
    check_same_len("envelope time vs amplitude", t, a)?;
    check_min_len("envelope period", a, 16)?;
    check_times(t)?;
    let span = t[t.len() - 1] - t[0];
    let spacing: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let dt = median(&spacing);
    let n = ((span / dt).floor() as usize + 1).max(16);
    let dt = span / (n - 1) as f64;
    let grid: Vec<f64> = (0..n).map(|k| t[0] + k as f64 * dt).collect();
    let values = interpolate_linear(t, a, grid.iter().copied());
    let line = weighted_line(&grid, &values, &vec![1.0; n])?;
    let detrended: Vec<f64> = grid
        .iter()
        .zip(&values)
        .map(|(ti, v)| v - line.intercept - line.slope * ti)
        .collect();
    let spectrum = super::spectrum::amplitude_spectrum(
        &grid,
        &detrended,
        &super::spectrum::SpectrumOptions { zero_pad: 16 },
    )?;
    let peak = super::spectrum::dominant_peak(&spectrum, Some((0.999 / span, f64::INFINITY)))
        .ok_or(AdequacyError::ZeroVariance(
            "envelope period (no modulation)",
        ))?;
    Ok(EnvelopePeriod {
        period_s: 1.0 / peak.frequency_hz,
        frequency_hz: peak.frequency_hz,
        n_cycles: span * peak.frequency_hz,
    })
}

/// Energy exchange between two channels (e.g. swing and bounce).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct EnergyExchange {
    /// Dominant envelope period of the first channel [s].
    pub period_a_s: f64,
    /// Dominant envelope period of the second channel [s].
    pub period_b_s: f64,
    /// Mean of the two [s]: the exchange period.
    pub period_s: f64,
    /// Correlation coefficient of the two envelopes on their common span
    /// (near -1 when energy flows back and forth between the channels).
    pub envelope_correlation: f64,
}

/// Exchange period between two channels from their envelopes (see
/// [`envelope_period`]) and the correlation of the envelopes, which is
/// negative when one channel's amplitude grows as the other's falls.
/// Compute it for measured and predicted signals and compare.
pub fn energy_exchange(a: &Envelope, b: &Envelope) -> Result<EnergyExchange, AdequacyError> {
    let pa = envelope_period(a)?;
    let pb = envelope_period(b)?;
    let lo = a.t[0].max(b.t[0]);
    let hi = a.t[a.t.len() - 1].min(b.t[b.t.len() - 1]);
    if hi <= lo {
        return Err(AdequacyError::TooFewSamples {
            what: "energy exchange (overlapping envelope span)",
            needed: 2,
            got: 0,
        });
    }
    let n = 512;
    let grid: Vec<f64> = (0..n)
        .map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
        .collect();
    let ua = interpolate_linear(&a.t, &a.amplitude, grid.iter().copied());
    let ub = interpolate_linear(&b.t, &b.amplitude, grid.iter().copied());
    let (ma, mb) = (mean(&ua), mean(&ub));
    let cov: f64 = ua.iter().zip(&ub).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = ua.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = ub.iter().map(|y| (y - mb).powi(2)).sum();
    if va == 0.0 || vb == 0.0 {
        return Err(AdequacyError::ZeroVariance("energy exchange (envelope)"));
    }
    Ok(EnergyExchange {
        period_a_s: pa.period_s,
        period_b_s: pb.period_s,
        period_s: 0.5 * (pa.period_s + pb.period_s),
        envelope_correlation: cov / (va * vb).sqrt(),
    })
}
