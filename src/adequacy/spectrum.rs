//! Residual amplitude spectrum, its dominant peaks, and peaks that sit near
//! the model's own frequencies.

use super::stats::max_interval_deviation;
use super::{
    check_finite, check_min_len, check_positive, check_same_len, check_times, fmt_num,
    AdequacyError,
};
use crate::signal::median;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;
use serde::{Deserialize, Serialize};

/// Relative interval deviation above which samples are treated as irregular
/// and resampled (1e-6: clock rounding of a uniform logger stays below this).
const IRREGULAR_SAMPLING: f64 = 1e-6;

/// In-place complex FFT (forward, or unnormalised inverse).
pub(crate) fn fft_in_place(buf: &mut [Complex<f64>], inverse: bool) {
    let mut planner = FftPlanner::<f64>::new();
    let plan = if inverse {
        planner.plan_fft_inverse(buf.len())
    } else {
        planner.plan_fft_forward(buf.len())
    };
    plan.process(buf);
}

/// A signal on a uniform time grid `t_k = t0 + k dt`.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct UniformSignal {
    /// First sample time [s].
    pub t0: f64,
    /// Sampling interval [s].
    pub dt: f64,
    /// Values, channel unit.
    pub values: Vec<f64>,
    /// Whether the input was irregular and had to be interpolated.
    pub resampled: bool,
}

/// Put `y(t)` on a uniform grid with the same number of samples and span:
/// unchanged when the intervals agree to 1e-6 relative, otherwise linear
/// interpolation onto `t0 + k (t_end - t0)/(N-1)`. Linear interpolation
/// low-passes slightly (at most `1 - sinc^2` at the frequency of interest),
/// which is negligible for signals well below the Nyquist frequency.
pub fn to_uniform_grid(t: &[f64], y: &[f64]) -> Result<UniformSignal, AdequacyError> {
    check_times(t)?;
    check_same_len("time vs signal", t, y)?;
    check_finite("signal", y)?;
    check_min_len("uniform grid", y, 2)?;
    let n = t.len();
    let t0 = t[0];
    let dt = (t[n - 1] - t0) / (n - 1) as f64;
    if max_interval_deviation(t) <= IRREGULAR_SAMPLING {
        return Ok(UniformSignal {
            t0,
            dt,
            values: y.to_vec(),
            resampled: false,
        });
    }
    Ok(UniformSignal {
        t0,
        dt,
        values: interpolate_linear(t, y, (0..n).map(|k| t0 + k as f64 * dt)),
        resampled: true,
    })
}

/// Linear interpolation of `(t, y)` (t increasing) at increasing query times;
/// queries outside `[t0, t_end]` take the end values.
pub(crate) fn interpolate_linear(
    t: &[f64],
    y: &[f64],
    queries: impl Iterator<Item = f64>,
) -> Vec<f64> {
    let n = t.len();
    let mut j = 0;
    queries
        .map(|tq| {
            if tq <= t[0] {
                return y[0];
            }
            if tq >= t[n - 1] {
                return y[n - 1];
            }
            while t[j + 1] < tq {
                j += 1;
            }
            let w = (tq - t[j]) / (t[j + 1] - t[j]);
            y[j] + w * (y[j + 1] - y[j])
        })
        .collect()
}

/// Options of the amplitude spectrum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct SpectrumOptions {
    /// FFT length is `zero_pad * N` (>= 1). Zero padding interpolates the
    /// spectrum (it does not add resolution) so peak frequencies are located
    /// to a small fraction of the natural resolution `1/(N dt)`. Default 4.
    pub zero_pad: usize,
}

impl Default for SpectrumOptions {
    fn default() -> Self {
        Self { zero_pad: 4 }
    }
}

/// Single-sided amplitude spectrum of a mean-removed, Hann-windowed signal.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct AmplitudeSpectrum {
    /// Number of (uniform) samples N.
    pub n_samples: usize,
    /// Sampling interval [s].
    pub dt: f64,
    /// Natural frequency resolution `1/(N dt)` [Hz].
    pub resolution_hz: f64,
    /// Spacing of the (zero-padded) frequency grid [Hz].
    pub bin_hz: f64,
    /// Frequencies `k bin_hz`, k = 0..=n_fft/2 [Hz].
    pub frequencies_hz: Vec<f64>,
    /// Amplitudes, channel unit: a sinusoid of amplitude A at a bin centre
    /// reads A (coherent-gain correction `2|X_k| / sum w`).
    pub amplitudes: Vec<f64>,
    /// Whether the input had to be resampled onto a uniform grid.
    pub resampled: bool,
}

/// Amplitude spectrum of `y(t)`: resample onto a uniform grid by linear
/// interpolation if sampling is irregular, remove the mean, apply a Hann
/// window `w_k = 0.5 - 0.5 cos(2 pi k/(N-1))`, zero-pad, FFT (rustfft), and
/// scale to single-sided amplitude `A_k = 2 |X_k| / sum_k w_k` (channel
/// unit). The Hann window keeps leakage from a large peak below -31 dB at
/// the first sidelobe and falling 18 dB per octave.
pub fn amplitude_spectrum(
    t: &[f64],
    y: &[f64],
    options: &SpectrumOptions,
) -> Result<AmplitudeSpectrum, AdequacyError> {
    check_min_len("amplitude spectrum", y, 8)?;
    if options.zero_pad == 0 {
        return Err(AdequacyError::InvalidParameter {
            what: "zero padding factor",
            value: 0.0,
            why: "must be >= 1",
        });
    }
    let u = to_uniform_grid(t, y)?;
    let n = u.values.len();
    let m = super::mean(&u.values);
    let n_fft = n * options.zero_pad;
    let mut buf = vec![Complex::new(0.0, 0.0); n_fft];
    let mut wsum = 0.0;
    for (k, v) in u.values.iter().enumerate() {
        let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / (n - 1) as f64).cos();
        wsum += w;
        buf[k] = Complex::new(w * (v - m), 0.0);
    }
    fft_in_place(&mut buf, false);
    let half = n_fft / 2;
    let bin_hz = 1.0 / (n_fft as f64 * u.dt);
    let amplitudes = (0..=half)
        .map(|k| {
            // DC and Nyquist have no mirror image, so they are not doubled.
            let scale = if k == 0 || (k == half && n_fft.is_multiple_of(2)) {
                1.0
            } else {
                2.0
            };
            scale * buf[k].norm() / wsum
        })
        .collect();
    Ok(AmplitudeSpectrum {
        n_samples: n,
        dt: u.dt,
        resolution_hz: 1.0 / (n as f64 * u.dt),
        bin_hz,
        frequencies_hz: (0..=half).map(|k| k as f64 * bin_hz).collect(),
        amplitudes,
        resampled: u.resampled,
    })
}

/// Options of the peak search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct PeakOptions {
    /// Return at most this many peaks. Default 5.
    pub max_peaks: usize,
    /// A peak must exceed this multiple of the median spectral amplitude (a
    /// robust noise level). For white noise the amplitude is Rayleigh, and 5
    /// times its median is exceeded with probability 3e-8 per bin. Default 5.
    pub min_ratio_to_median: f64,
    /// A peak must be at least this fraction of the largest peak; 0.02 keeps
    /// the Hann sidelobes of the largest peak (<= 0.011 beyond 3 bins) out.
    /// Default 0.02.
    pub min_ratio_to_largest: f64,
    /// Peaks closer than this many natural resolution bins `1/(N dt)` to a
    /// larger accepted peak are the same spectral line (the Hann main lobe
    /// is 4 bins wide). Default 3.
    pub min_separation_bins: f64,
    /// Ignore frequencies below this [Hz] (e.g. drift). Default 0.
    pub min_frequency_hz: f64,
    /// Ignore frequencies above this [Hz]; `None` means up to Nyquist.
    pub max_frequency_hz: Option<f64>,
}

impl Default for PeakOptions {
    fn default() -> Self {
        Self {
            max_peaks: 5,
            min_ratio_to_median: 5.0,
            min_ratio_to_largest: 0.02,
            min_separation_bins: 3.0,
            min_frequency_hz: 0.0,
            max_frequency_hz: None,
        }
    }
}

/// A spectral peak.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct SpectralPeak {
    /// Peak frequency [Hz], refined between bins by Gaussian (log-parabolic)
    /// interpolation, exact for a Gaussian-shaped lobe and close for Hann.
    pub frequency_hz: f64,
    /// Peak amplitude, channel unit.
    pub amplitude: f64,
    /// Amplitude divided by the median spectral amplitude.
    pub ratio_to_median: f64,
}

/// The dominant peaks of a spectrum, largest first, by the rules of
/// [`PeakOptions`]. Empty when nothing rises above the noise.
pub fn find_peaks(spectrum: &AmplitudeSpectrum, options: &PeakOptions) -> Vec<SpectralPeak> {
    let a = &spectrum.amplitudes;
    let f = &spectrum.frequencies_hz;
    if a.len() < 3 {
        return Vec::new();
    }
    // Median over bins above DC: the DC bin is zero after mean removal.
    let noise = median(&a[1..]);
    let fmax = options.max_frequency_hz.unwrap_or(f64::INFINITY);
    let mut candidates: Vec<SpectralPeak> = (1..a.len() - 1)
        .filter(|&k| a[k] > a[k - 1] && a[k] >= a[k + 1])
        .filter(|&k| f[k] >= options.min_frequency_hz && f[k] <= fmax)
        .map(|k| {
            let (freq, amp) = refine_peak(a, k, spectrum.bin_hz);
            SpectralPeak {
                frequency_hz: freq,
                amplitude: amp,
                ratio_to_median: if noise > 0.0 {
                    amp / noise
                } else {
                    f64::INFINITY
                },
            }
        })
        .filter(|p| p.ratio_to_median >= options.min_ratio_to_median)
        .collect();
    candidates.sort_by(|x, y| y.amplitude.total_cmp(&x.amplitude));
    let largest = candidates.first().map_or(0.0, |p| p.amplitude);
    let min_sep = options.min_separation_bins * spectrum.resolution_hz;
    let mut accepted: Vec<SpectralPeak> = Vec::new();
    for c in candidates {
        if accepted.len() >= options.max_peaks {
            break;
        }
        if c.amplitude < options.min_ratio_to_largest * largest {
            break;
        }
        if accepted
            .iter()
            .all(|p| (p.frequency_hz - c.frequency_hz).abs() >= min_sep)
        {
            accepted.push(c);
        }
    }
    accepted
}

/// Gaussian interpolation of a local maximum at bin k: returns (Hz, amplitude).
fn refine_peak(a: &[f64], k: usize, bin_hz: f64) -> (f64, f64) {
    let (l, c, r) = (a[k - 1], a[k], a[k + 1]);
    if l <= 0.0 || r <= 0.0 {
        return (k as f64 * bin_hz, c);
    }
    let (l, c, r) = (l.ln(), c.ln(), r.ln());
    let denom = l - 2.0 * c + r;
    if denom >= 0.0 {
        return (k as f64 * bin_hz, a[k]);
    }
    let delta = (0.5 * (l - r) / denom).clamp(-0.5, 0.5);
    (
        (k as f64 + delta) * bin_hz,
        (c - 0.25 * (l - r) * delta).exp(),
    )
}

/// The largest peak within `band` = (low, high) Hz (the whole spectrum above
/// DC when `None`), with no noise threshold: the dominant frequency of a
/// channel. `None` only for a spectrum with no local maximum in the band.
pub fn dominant_peak(
    spectrum: &AmplitudeSpectrum,
    band: Option<(f64, f64)>,
) -> Option<SpectralPeak> {
    let (lo, hi) = band.unwrap_or((0.0, f64::INFINITY));
    let options = PeakOptions {
        max_peaks: 1,
        min_ratio_to_median: 0.0,
        min_ratio_to_largest: 0.0,
        min_separation_bins: 0.0,
        min_frequency_hz: lo,
        max_frequency_hz: Some(hi),
    };
    find_peaks(spectrum, &options).into_iter().next()
}

/// A frequency the model itself produces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ModelFrequency {
    /// Name in words ("the bounce frequency").
    pub name: String,
    /// Frequency [Hz].
    pub frequency_hz: f64,
}

/// The frequencies a spring pendulum's residual can show when the model
/// misses dynamics: the linearised bounce `f_r` and swing `f_theta`
/// frequencies [Hz], twice each (quadratic terms), and their sum and
/// difference (the coupling terms of the second-order expansion in MODEL.md).
pub fn spring_pendulum_frequencies(bounce_hz: f64, swing_hz: f64) -> Vec<ModelFrequency> {
    let named = |name: &str, f: f64| ModelFrequency {
        name: name.to_string(),
        frequency_hz: f,
    };
    vec![
        named("the bounce frequency", bounce_hz),
        named("the swing frequency", swing_hz),
        named("twice the swing frequency", 2.0 * swing_hz),
        named("twice the bounce frequency", 2.0 * bounce_hz),
        named(
            "the sum of bounce and swing frequencies",
            bounce_hz + swing_hz,
        ),
        named(
            "the difference of bounce and swing frequencies",
            (bounce_hz - swing_hz).abs(),
        ),
    ]
}

/// How close a peak must be to a model frequency to be attributed to it:
/// within `max(absolute_hz, relative * f_model)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct FrequencyTolerance {
    /// Relative tolerance (dimensionless). Default 0.03 (3 %): a fit with a
    /// wrong stiffness by a few percent still maps its residual peak here.
    pub relative: f64,
    /// Absolute tolerance [Hz]. Default 0.02 Hz (about one natural bin of a
    /// 60 s run).
    pub absolute_hz: f64,
}

impl Default for FrequencyTolerance {
    fn default() -> Self {
        Self {
            relative: 0.03,
            absolute_hz: 0.02,
        }
    }
}

/// A residual peak that lies near a model frequency.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct PeakFlag {
    /// The residual peak.
    pub peak: SpectralPeak,
    /// Nearest model frequency within tolerance.
    pub model: ModelFrequency,
    /// `peak - model` [Hz].
    pub offset_hz: f64,
    /// Plain-words finding.
    pub sentence: String,
}

/// Attribute residual peaks to the nearest model frequency within
/// `tolerance`. A residual line at a model frequency means the model's
/// oscillation at that frequency is not matched: unmodelled dynamics, or a
/// model frequency that is slightly wrong (the residual of two close
/// sinusoids beats at their common frequency).
pub fn flag_model_peaks(
    peaks: &[SpectralPeak],
    model: &[ModelFrequency],
    tolerance: &FrequencyTolerance,
) -> Vec<PeakFlag> {
    peaks
        .iter()
        .filter_map(|p| {
            let best = model
                .iter()
                .filter(|m| m.frequency_hz.is_finite())
                .map(|m| (m, p.frequency_hz - m.frequency_hz))
                .filter(|(m, d)| {
                    d.abs()
                        <= tolerance
                            .absolute_hz
                            .max(tolerance.relative * m.frequency_hz)
                })
                .min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))?;
            let (m, d) = best;
            Some(PeakFlag {
                peak: p.clone(),
                model: m.clone(),
                offset_hz: d,
                sentence: format!(
                    "residual peak at {} Hz (amplitude {}), {} ({} Hz): unmodelled dynamics or a \
                     wrong frequency",
                    fmt_num(p.frequency_hz),
                    fmt_num(p.amplitude),
                    m.name,
                    fmt_num(m.frequency_hz)
                ),
            })
        })
        .collect()
}

/// Spectrum, dominant peaks and model-frequency flags of a residual in one call.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ResidualSpectrum {
    /// Natural resolution [Hz].
    pub resolution_hz: f64,
    /// Dominant residual peaks, largest first.
    pub peaks: Vec<SpectralPeak>,
    /// Those peaks that sit near a model frequency.
    pub flags: Vec<PeakFlag>,
    /// Whether the samples had to be resampled.
    pub resampled: bool,
}

/// Analyse the residual `r(t)` (channel unit): [`amplitude_spectrum`],
/// [`find_peaks`] and [`flag_model_peaks`].
pub fn residual_spectrum(
    t: &[f64],
    r: &[f64],
    model: &[ModelFrequency],
    spectrum_options: &SpectrumOptions,
    peak_options: &PeakOptions,
    tolerance: &FrequencyTolerance,
) -> Result<ResidualSpectrum, AdequacyError> {
    check_positive(
        "relative tolerance",
        tolerance.relative.max(tolerance.absolute_hz),
    )?;
    let s = amplitude_spectrum(t, r, spectrum_options)?;
    let peaks = find_peaks(&s, peak_options);
    let flags = flag_model_peaks(&peaks, model, tolerance);
    Ok(ResidualSpectrum {
        resolution_hz: s.resolution_hz,
        peaks,
        flags,
        resampled: s.resampled,
    })
}
