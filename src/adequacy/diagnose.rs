//! Diagnoses in physical terms: compare measured and predicted signals of a
//! channel and say what the model is missing.
//!
//! Each function returns `Ok(None)` when it finds nothing and a
//! [`Diagnosis`] (a structured [`Finding`] with its numbers plus a sentence)
//! otherwise. The envelope-based diagnoses assume a run in which the
//! channel's amplitude is not modulated by energy exchange (decoupled runs,
//! or windows between exchanges): the exchange alone would read as decay.

use super::envelope::{
    fit_decay, peak_envelope, EnergyExchange, Envelope, EnvelopeShape, PeakEnvelopeOptions,
};
use super::spectrum::{amplitude_spectrum, dominant_peak, SpectrumOptions};
use super::{check_positive, check_same_len, fmt_num, AdequacyError};
pub use crate::data::Channel;
use serde::{Deserialize, Serialize};

/// The model parameter that damps the channel's mode, as named in sentences.
fn damping_term(channel: Channel) -> &'static str {
    match channel {
        Channel::Stretch => "radial damping (c_r)",
        Channel::Angle => "pivot damping (c_theta)",
    }
}

/// What a diagnosis found, with its numbers.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Finding {
    /// The measurement loses energy faster than the prediction.
    MissingDamping {
        /// Measured envelope time constant [s].
        measured_tau_s: f64,
        /// Predicted envelope time constant [s] (`None`: no decay).
        predicted_tau_s: Option<f64>,
        /// Measured decay rate minus predicted [1/s].
        rate_difference_per_s: f64,
    },
    /// The prediction loses energy faster than the measurement.
    ExcessDamping {
        /// Measured envelope time constant [s] (`None`: no decay).
        measured_tau_s: Option<f64>,
        /// Predicted envelope time constant [s].
        predicted_tau_s: f64,
        /// Measured decay rate minus predicted [1/s] (negative).
        rate_difference_per_s: f64,
    },
    /// The envelope falls by a constant step per cycle (dry friction).
    ConstantStep {
        /// Amplitude lost per oscillation cycle, channel unit.
        step_per_cycle: f64,
        /// Oscillation period [s].
        period_s: f64,
        /// RMS of the straight-line envelope fit, channel unit.
        linear_rms: f64,
        /// RMS of the exponential envelope fit, channel unit.
        exponential_rms: f64,
        /// Coulomb torque `tau_c = S step / 4` [N m] when the restoring
        /// stiffness S [N m/rad] was given (angle channel).
        tau_c_nm: Option<f64>,
    },
    /// The channel's dominant frequency differs between measurement and model.
    FrequencyOffset {
        /// Measured dominant frequency [Hz].
        measured_hz: f64,
        /// Predicted dominant frequency [Hz].
        predicted_hz: f64,
        /// `(measured - predicted) / predicted` (dimensionless).
        relative_offset: f64,
    },
    /// The energy-exchange period differs between measurement and model.
    ExchangePeriodOffset {
        /// Measured exchange period [s].
        measured_s: f64,
        /// Predicted exchange period [s].
        predicted_s: f64,
        /// `(measured - predicted) / predicted` (dimensionless).
        relative_offset: f64,
    },
}

/// A diagnosis: channel, finding and the finding in words.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Diagnosis {
    /// Channel diagnosed.
    pub channel: Channel,
    /// What was found.
    pub finding: Finding,
    /// Plain-words sentence for the report.
    pub sentence: String,
}

/// Options of [`diagnose_energy_trend`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct EnergyTrendOptions {
    /// The decay rates must differ by this many combined standard errors.
    /// Default 3.
    pub min_sigmas: f64,
    /// ... and by this fraction of the larger of the two rates. Default 0.2.
    pub min_relative: f64,
    /// The prediction "conserves energy" when its fitted envelope changes by
    /// less than this fraction over the record. Default 0.02.
    pub conserving_change: f64,
    /// Envelope extraction.
    pub envelope: PeakEnvelopeOptions,
}

impl Default for EnergyTrendOptions {
    fn default() -> Self {
        Self {
            min_sigmas: 3.0,
            min_relative: 0.2,
            conserving_change: 0.02,
            envelope: PeakEnvelopeOptions::default(),
        }
    }
}

/// Compare the exponential decay of the measured and predicted amplitude
/// envelopes ([`peak_envelope`], [`fit_decay`]) of one channel. A measured
/// decay rate significantly above the predicted one means missing
/// dissipation: "the measured amplitudes decay (time constant 14 s) and the
/// model conserves energy: add radial damping (c_r)"; the reverse means too
/// much model damping.
pub fn diagnose_energy_trend(
    t: &[f64],
    measured: &[f64],
    predicted: &[f64],
    channel: Channel,
    options: &EnergyTrendOptions,
) -> Result<Option<Diagnosis>, AdequacyError> {
    check_same_len("measured vs predicted", measured, predicted)?;
    let em = peak_envelope(t, measured, &options.envelope)?;
    let ep = peak_envelope(t, predicted, &options.envelope)?;
    let fm = fit_decay(&em)?;
    let fp = fit_decay(&ep)?;
    let diff = fm.decay_rate_per_s - fp.decay_rate_per_s;
    let se = fm.decay_rate_se.hypot(fp.decay_rate_se);
    let scale = fm.decay_rate_per_s.abs().max(fp.decay_rate_per_s.abs());
    if diff.abs() <= options.min_sigmas * se || diff.abs() <= options.min_relative * scale {
        return Ok(None);
    }
    let span = t[t.len() - 1] - t[0];
    let conserving = |rate: f64| (rate * span).abs() < options.conserving_change;
    let tau = |v: Option<f64>| v.map_or("none".to_string(), |x| format!("{} s", fmt_num(x)));
    let mode = channel.mode();
    if diff > 0.0 {
        let Some(measured_tau_s) = fm.tau_s else {
            return Ok(None);
        };
        let sentence = if conserving(fp.decay_rate_per_s) {
            format!(
                "the measured {mode} amplitudes decay (time constant {} s) and the model \
                 conserves energy: add {}",
                fmt_num(measured_tau_s),
                damping_term(channel)
            )
        } else {
            format!(
                "the measured {mode} amplitudes decay faster than predicted (time constant {} s \
                 against {}): increase {}",
                fmt_num(measured_tau_s),
                tau(fp.tau_s),
                damping_term(channel)
            )
        };
        Ok(Some(Diagnosis {
            channel,
            finding: Finding::MissingDamping {
                measured_tau_s,
                predicted_tau_s: fp.tau_s,
                rate_difference_per_s: diff,
            },
            sentence,
        }))
    } else {
        let Some(predicted_tau_s) = fp.tau_s else {
            return Ok(None);
        };
        let sentence = if conserving(fm.decay_rate_per_s) {
            format!(
                "the predicted {mode} amplitudes decay (time constant {} s) while the measured \
                 ones hold: reduce {}",
                fmt_num(predicted_tau_s),
                damping_term(channel)
            )
        } else {
            format!(
                "the predicted {mode} amplitudes decay faster than measured (time constant {} s \
                 against {}): reduce {}",
                fmt_num(predicted_tau_s),
                tau(fm.tau_s),
                damping_term(channel)
            )
        };
        Ok(Some(Diagnosis {
            channel,
            finding: Finding::ExcessDamping {
                measured_tau_s: fm.tau_s,
                predicted_tau_s,
                rate_difference_per_s: diff,
            },
            sentence,
        }))
    }
}

/// Options of [`diagnose_constant_step`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct ConstantStepOptions {
    /// The straight-line envelope must fit with an RMS at most this fraction
    /// of the exponential's. Default 0.7.
    pub max_rms_ratio: f64,
    /// The linear slope must exceed this many standard errors. Default 3.
    pub min_sigmas: f64,
    /// Restoring stiffness of the swing `S = mu g L` [N m/rad]; when given,
    /// the Coulomb torque is estimated from `Delta theta per cycle = 4 tau_c / S`.
    pub restoring_stiffness_nm_per_rad: Option<f64>,
    /// Envelope extraction.
    pub envelope: PeakEnvelopeOptions,
}

impl Default for ConstantStepOptions {
    fn default() -> Self {
        Self {
            max_rms_ratio: 0.7,
            min_sigmas: 3.0,
            restoring_stiffness_nm_per_rad: None,
            envelope: PeakEnvelopeOptions::default(),
        }
    }
}

/// Look for a straight-line (constant step per cycle) decay of the measured
/// envelope, the signature of Coulomb friction: each half cycle loses
/// `2 tau_c / S` of amplitude, i.e. `4 tau_c / S` per cycle, whereas viscous
/// damping loses a constant fraction (anchors-features.md §4.3–4.4).
/// Reported when the straight line fits clearly better than the exponential.
pub fn diagnose_constant_step(
    t: &[f64],
    measured: &[f64],
    channel: Channel,
    options: &ConstantStepOptions,
) -> Result<Option<Diagnosis>, AdequacyError> {
    let env = peak_envelope(t, measured, &options.envelope)?;
    let fit = fit_decay(&env)?;
    let Some(period_s) = env.period_s else {
        return Ok(None);
    };
    if fit.better != EnvelopeShape::Linear
        || fit.lin_rms > options.max_rms_ratio * fit.exp_rms
        || fit.lin_slope_per_s <= options.min_sigmas * fit.lin_slope_se
    {
        return Ok(None);
    }
    let step = fit.lin_slope_per_s * period_s;
    let tau_c_nm = match (channel, options.restoring_stiffness_nm_per_rad) {
        (Channel::Angle, Some(s)) => {
            check_positive("restoring stiffness", s)?;
            Some(s * step / 4.0)
        }
        _ => None,
    };
    let unit = channel.unit();
    let cause = match (channel, tau_c_nm) {
        (Channel::Angle, Some(tc)) => {
            format!("Coulomb pivot friction (tau_c about {} N m)", fmt_num(tc))
        }
        (Channel::Angle, None) => "Coulomb pivot friction (tau_c)".to_string(),
        (Channel::Stretch, _) => "dry (Coulomb) friction in the radial motion".to_string(),
    };
    Ok(Some(Diagnosis {
        channel,
        finding: Finding::ConstantStep {
            step_per_cycle: step,
            period_s,
            linear_rms: fit.lin_rms,
            exponential_rms: fit.exp_rms,
            tau_c_nm,
        },
        sentence: format!(
            "the {} amplitude falls by a constant {} {unit} per cycle (a straight-line envelope \
             fits better than an exponential: RMS {} against {} {unit}): {cause}",
            channel.mode(),
            fmt_num(step),
            fmt_num(fit.lin_rms),
            fmt_num(fit.exp_rms),
        ),
    }))
}

/// Options of [`diagnose_frequency_offset`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct FrequencyOffsetOptions {
    /// Search band (low, high) [Hz] for the dominant peak; `None`: all
    /// frequencies above DC. Set it to isolate one mode in a coupled run.
    pub band: Option<(f64, f64)>,
    /// Report offsets of at least this relative size. Default 0.005 (0.5 %),
    /// well above the peak-location precision of a 60 s record (about 0.01 %
    /// for a clean line with 4x zero padding).
    pub min_relative_offset: f64,
}

impl Default for FrequencyOffsetOptions {
    fn default() -> Self {
        Self {
            band: None,
            min_relative_offset: 0.005,
        }
    }
}

/// Compare the dominant frequency of measured and predicted signals of one
/// channel (amplitude spectrum, Gaussian-interpolated peak). "The bounce
/// frequency is 1.5 % low against the model: more moving mass or a softer
/// spring than modelled (the spring's own mass, or k too high)."
pub fn diagnose_frequency_offset(
    t: &[f64],
    measured: &[f64],
    predicted: &[f64],
    channel: Channel,
    options: &FrequencyOffsetOptions,
) -> Result<Option<Diagnosis>, AdequacyError> {
    check_same_len("measured vs predicted", measured, predicted)?;
    check_positive("minimum relative offset", options.min_relative_offset)?;
    let so = SpectrumOptions::default();
    let sm = amplitude_spectrum(t, measured, &so)?;
    let sp = amplitude_spectrum(t, predicted, &so)?;
    let (Some(pm), Some(pp)) = (
        dominant_peak(&sm, options.band),
        dominant_peak(&sp, options.band),
    ) else {
        return Ok(None);
    };
    let rel = (pm.frequency_hz - pp.frequency_hz) / pp.frequency_hz;
    if rel.abs() < options.min_relative_offset {
        return Ok(None);
    }
    let cause = match (channel, rel < 0.0) {
        (Channel::Stretch, true) => {
            "more moving mass or a softer spring than modelled (the spring's own mass, or k too \
             high)"
        }
        (Channel::Stretch, false) => {
            "less moving mass or a stiffer spring than modelled (k too low, or the spring's mass \
             over-counted)"
        }
        (Channel::Angle, true) => {
            "a longer effective pendulum than modelled (the spring's mass, the bob's moment of \
             inertia, or the length l or static stretch too short)"
        }
        (Channel::Angle, false) => {
            "a shorter effective pendulum than modelled (the length l or the static stretch too \
             long)"
        }
    };
    Ok(Some(Diagnosis {
        channel,
        finding: Finding::FrequencyOffset {
            measured_hz: pm.frequency_hz,
            predicted_hz: pp.frequency_hz,
            relative_offset: rel,
        },
        sentence: format!(
            "the {} frequency is {} % {} against the model ({} Hz measured, {} Hz predicted): {cause}",
            channel.mode(),
            fmt_num(100.0 * rel.abs()),
            if rel < 0.0 { "low" } else { "high" },
            fmt_num(pm.frequency_hz),
            fmt_num(pp.frequency_hz),
        ),
    }))
}

/// Compare measured and predicted energy-exchange periods (from
/// [`super::envelope::energy_exchange`]); reported when they differ by at
/// least `min_relative_offset` (e.g. 0.05). The exchange period depends on
/// the detuning `omega_r - 2 omega_theta` and on the amplitudes (MODEL.md),
/// so a mismatch points at the frequency ratio of the model.
pub fn diagnose_exchange_period(
    measured: &EnergyExchange,
    predicted: &EnergyExchange,
    min_relative_offset: f64,
) -> Result<Option<Diagnosis>, AdequacyError> {
    check_positive("minimum relative offset", min_relative_offset)?;
    check_positive("predicted exchange period", predicted.period_s)?;
    let rel = (measured.period_s - predicted.period_s) / predicted.period_s;
    if rel.abs() < min_relative_offset {
        return Ok(None);
    }
    Ok(Some(Diagnosis {
        channel: Channel::Angle,
        finding: Finding::ExchangePeriodOffset {
            measured_s: measured.period_s,
            predicted_s: predicted.period_s,
            relative_offset: rel,
        },
        sentence: format!(
            "energy passes between bounce and swing every {} s measured against {} s predicted \
             ({} % {}): the model's detuning between the bounce frequency and twice the swing \
             frequency is off",
            fmt_num(measured.period_s),
            fmt_num(predicted.period_s),
            fmt_num(100.0 * rel.abs()),
            if rel > 0.0 { "slower" } else { "faster" }
        ),
    }))
}

/// Convenience: both envelopes of a channel (measured, predicted) by the
/// peak-to-peak method, for plotting next to the diagnoses.
pub fn envelopes(
    t: &[f64],
    measured: &[f64],
    predicted: &[f64],
    options: &PeakEnvelopeOptions,
) -> Result<(Envelope, Envelope), AdequacyError> {
    check_same_len("measured vs predicted", measured, predicted)?;
    Ok((
        peak_envelope(t, measured, options)?,
        peak_envelope(t, predicted, options)?,
    ))
}
