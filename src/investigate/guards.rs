//! Guards against confident nonsense: what the loop refuses to accept, and
//! what it names in a verdict.
//!
//! - A fitted parameter on a bound of its range (held there by the solver, so
//!   with no interval), a non-physical estimate (a sensor that reports before
//!   the event), or an estimate far from an independent measurement of the
//!   same quantity is an [`Objection`].
//! - A relaxation of the climb is accepted only if its fit raises no objection
//!   the current model did not already have ([`step_objections`]): a model
//!   that fits better only by moving k away from the pull test, or by putting
//!   a parameter on a bound, has traded physics for fit.
//! - A robust loss that down-weights a large share of a channel's samples is
//!   hiding a wrong model, not a few sensor drop-outs ([`overreach`]).
//! - A model is adequate only if it explains the motion: on every judged
//!   channel that moves beyond its noise it must beat the channel's own mean
//!   ([`explains_signal`]), and it may not contradict the pull test.

use super::evidence::{beside, Calibration};
use crate::data::Channel;
use crate::fit::dynamic::MAX_LATENCY_S;
use crate::fit::identify::FitSummary;
use crate::fit::RobustLoss;
use crate::model::{Model, SpringPendulum};
use serde::Serialize;

/// Combined standard errors beyond which a dynamic estimate contradicts its
/// independent measurement.
pub const MAX_CALIBRATION_Z: f64 = 3.0;

/// How much further (combined standard errors) a relaxation may move an
/// estimate that already disagrees with its measurement before the move
/// counts as pulling it away: the comparison's own scatter.
pub const PULL_TOLERANCE_Z: f64 = 1.0;

/// Largest share of a channel's samples a robust loss may down-weight and
/// still be read as handling sensor drop-outs.
pub const MAX_DOWNWEIGHTED_FRACTION: f64 = 0.02;

/// Confidence that a judged channel carries motion beyond its noise, and that
/// a model explains more of it than the channel's mean does.
pub const SIGNAL_CONFIDENCE: f64 = 0.99;

/// What a model's prediction does with one judged channel's signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SignalCheck {
    /// The channel moves beyond its noise and the model explains the motion.
    Explained,
    /// The channel does not move beyond its noise: the residual tests judge it,
    /// this rule cannot (a swing-free bounce's angle, say).
    NoSignal,
    /// The channel moves, but the model's residuals are not significantly
    /// smaller than the channel's spread about its mean: it does not beat a
    /// constant.
    NotBeatingConstant {
        /// The model's fit % (100 (1 - |y - y_hat| / |y - mean y|)).
        fit_percent: f64,
        /// The smallest fit % that beats the mean at [`SIGNAL_CONFIDENCE`].
        needed_percent: f64,
    },
}

/// Whether a model's prediction of a channel beats a constant (the channel's
/// mean). From the statistics a verdict already has: N samples, the residual
/// RMS, the fit % (so the spread about the mean is `rms / (1 - fit/100)`) and
/// the noise floor sigma.
/// - the channel moves when `sum((y - mean)^2) / sigma^2` exceeds the upper
///   [`SIGNAL_CONFIDENCE`] point of chi-square with N - 1 degrees of freedom;
/// - the model beats the mean when the variance ratio
///   `sum((y - mean)^2) / sum((y - y_hat)^2) = 1 / (1 - fit/100)^2` exceeds the
///   upper [`SIGNAL_CONFIDENCE`] point of F(N - 1, N - 1). For 600 samples that
///   is a fit % of about 9, for 6000 about 3: "near zero" made exact.
pub fn explains_signal(s: &crate::adequacy::verdict::ChannelStatistics) -> SignalCheck {
    let n = s.n;
    if n < 3 || s.sigma.is_nan() || s.sigma <= 0.0 || !s.residual_rms.is_finite() {
        return SignalCheck::NoSignal;
    }
    let alpha = 1.0 - SIGNAL_CONFIDENCE;
    let unexplained = 1.0 - s.fit_percent / 100.0;
    let spread_rms = if unexplained > 0.0 {
        s.residual_rms / unexplained
    } else {
        f64::INFINITY
    };
    let spread = n as f64 * (spread_rms / s.sigma).powi(2);
    if spread.is_finite() && crate::dist::chi_square_upper_p(spread, (n - 1) as f64) >= alpha {
        return SignalCheck::NoSignal;
    }
    // Variance-ratio quantile by bisection on the F upper tail (monotone in f).
    let dof = n - 1;
    let (mut lo, mut hi) = (1.0, 2.0);
    while crate::dist::f_upper_p(hi, dof, dof) > alpha {
        hi *= 2.0;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if crate::dist::f_upper_p(mid, dof, dof) > alpha {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let needed_percent = 100.0 * (1.0 - 1.0 / hi.sqrt());
    if unexplained <= 0.0 || 1.0 / (unexplained * unexplained) > hi {
        SignalCheck::Explained
    } else {
        SignalCheck::NotBeatingConstant {
            fit_percent: s.fit_percent,
            needed_percent,
        }
    }
}

impl SignalCheck {
    /// The failure in words (`None` when the rule passes or does not apply).
    pub fn failure(&self) -> Option<String> {
        match self {
            SignalCheck::NotBeatingConstant {
                fit_percent,
                needed_percent,
            } => Some(format!(
                "the model does not beat a constant: fit {fit_percent:.1} %, and only a fit above {needed_percent:.1} % explains more than the channel's mean at {:.0} % confidence",
                100.0 * SIGNAL_CONFIDENCE
            )),
            _ => None,
        }
    }
}

/// Why a model that passes the residual tests is still not adequate: a judged
/// channel that moves but is not explained ([`explains_signal`]), no judged
/// channel that moves at all, or an estimate that contradicts the pull test.
/// `judged` lists (run, channel, statistics) of the judged runs. Empty: no
/// objection.
pub fn not_explained<'a>(
    judged: impl IntoIterator<
        Item = (
            &'a str,
            &'a str,
            &'a crate::adequacy::verdict::ChannelStatistics,
        ),
    >,
    objections: &[Objection],
) -> Vec<String> {
    let mut out = vec![];
    let mut moving = 0;
    let mut channels = 0;
    for (run, channel, stats) in judged {
        channels += 1;
        let check = explains_signal(stats);
        if check != SignalCheck::NoSignal {
            moving += 1;
        }
        if let Some(why) = check.failure() {
            out.push(format!("{run} {channel}: {why}"));
        }
    }
    if channels > 0 && moving == 0 {
        out.push(
            "no judged channel moves beyond its noise: the residual tests pass on noise, and nothing was explained"
                .into(),
        );
    }
    for o in objections {
        if matches!(o, Objection::ContradictsCalibration { .. }) {
            out.push(format!("it contradicts the pull test: {}", o.sentence()));
        }
    }
    out
}

/// Which end of its range a parameter sits on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum BoundSide {
    /// The lower bound.
    Lower,
    /// The upper bound.
    Upper,
}

/// Why an estimate cannot describe a real rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum NonPhysicalKind {
    /// A sensor latency below zero: the reading would come before the motion.
    NegativeLatency,
}

/// Something wrong with a fit's estimates.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Objection {
    /// The estimate disagrees with an independent (static) measurement.
    ContradictsCalibration {
        /// Parameter.
        parameter: String,
        /// Dynamic estimate.
        estimate: f64,
        /// Static measurement.
        measured: f64,
        /// `(estimate - measured) / combined standard error`.
        z: f64,
        /// The same for the model the relaxation started from (`None`: it
        /// had no such parameter or no measurement of it).
        previous_z: Option<f64>,
    },
    /// A free parameter sits on a bound of its range.
    OnBound {
        /// Parameter (or `latency of <channel>`).
        parameter: String,
        /// Its value.
        value: f64,
        /// Which bound.
        side: BoundSide,
    },
    /// An estimate no real rig can have.
    NonPhysical {
        /// Parameter.
        parameter: String,
        /// Estimate.
        value: f64,
        /// Its standard error.
        std_err: Option<f64>,
        /// Why.
        why: NonPhysicalKind,
    },
}

impl Objection {
    /// The objection in a sentence.
    pub fn sentence(&self) -> String {
        match self {
            Objection::ContradictsCalibration {
                parameter,
                estimate,
                measured,
                z,
                previous_z,
            } => format!(
                "{parameter} = {} lies {:.1} combined standard errors from the pull test's {}{}",
                sig(*estimate),
                z.abs(),
                sig(*measured),
                previous_z
                    .map(|p| format!(" (the model it relaxes: {:.1})", p.abs()))
                    .unwrap_or_default()
            ),
            Objection::OnBound {
                parameter,
                value,
                side,
            } => format!(
                "{parameter} = {} sits on its {} bound: the data push it beyond the physical range, and it has no interval",
                sig(*value),
                match side {
                    BoundSide::Lower => "lower",
                    BoundSide::Upper => "upper",
                }
            ),
            Objection::NonPhysical {
                parameter,
                value,
                std_err,
                why,
            } => match why {
                NonPhysicalKind::NegativeLatency => format!(
                    "{parameter} = {} is negative: the sensor would read before the motion happens",
                    match std_err {
                        Some(s) => crate::numfmt::fmt_value_unc(value * 1e3, s * 1e3, "ms"),
                        None => format!("{:.2} ms", value * 1e3),
                    }
                ),
            },
        }
    }

    /// The parameter objected to.
    pub fn parameter(&self) -> &str {
        match self {
            Objection::ContradictsCalibration { parameter, .. }
            | Objection::OnBound { parameter, .. }
            | Objection::NonPhysical { parameter, .. } => parameter,
        }
    }
}

/// Four or five significant figures, in the notation a reader expects.
fn sig(v: f64) -> String {
    if v == 0.0 || (1e-3..1e5).contains(&v.abs()) {
        let decimals = (4 - v.abs().log10().floor() as i32).clamp(0, 7) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.4e}")
    }
}

/// Free physical parameters and latencies on a bound of their range (the
/// model's own range, narrowed by measured geometry in `fit.limits`).
pub fn on_bounds(model: &SpringPendulum, fit: &FitSummary) -> Vec<Objection> {
    let near = |v: f64, b: f64| b.is_finite() && (v - b).abs() <= 1e-12 * b.abs().max(1e-9);
    let mut out = vec![];
    for (j, spec) in model.parameters().iter().enumerate() {
        let Some(p) = fit.parameters.get(spec.name) else {
            continue;
        };
        if !p.is_free() {
            continue;
        }
        let (mut lower, mut upper) = (spec.lower, spec.upper);
        for l in fit.limits.iter().filter(|l| l.param == j) {
            lower = lower.max(l.lower);
            upper = upper.min(l.upper);
        }
        let side = if near(p.value, lower) || p.value < lower {
            Some(BoundSide::Lower)
        } else if near(p.value, upper) || p.value > upper {
            Some(BoundSide::Upper)
        } else {
            None
        };
        if let Some(side) = side {
            out.push(Objection::OnBound {
                parameter: spec.name.to_string(),
                value: p.value,
                side,
            });
        }
    }
    for (channel, p) in &fit.latency {
        let side = if p.value <= -MAX_LATENCY_S * (1.0 - 1e-9) {
            Some(BoundSide::Lower)
        } else if p.value >= MAX_LATENCY_S * (1.0 - 1e-9) {
            Some(BoundSide::Upper)
        } else {
            None
        };
        if let Some(side) = side {
            out.push(Objection::OnBound {
                parameter: format!("latency of {channel}"),
                value: p.value,
                side,
            });
        }
    }
    out
}

/// Estimates no real rig can have: a latency below zero by more than
/// [`MAX_CALIBRATION_Z`] standard errors (a latency consistent with zero is
/// no delay, not a negative one).
pub fn non_physical(fit: &FitSummary) -> Vec<Objection> {
    fit.latency
        .iter()
        .filter(|(_, p)| p.value < -MAX_CALIBRATION_Z * p.std_err.unwrap_or(0.0))
        .map(|(channel, p)| Objection::NonPhysical {
            parameter: format!("latency of {channel}"),
            value: p.value,
            std_err: p.std_err,
            why: NonPhysicalKind::NegativeLatency,
        })
        .collect()
}

/// Estimates that lie more than [`MAX_CALIBRATION_Z`] combined standard
/// errors from the calibration.
pub fn contradictions(cal: &Calibration, fit: &FitSummary) -> Vec<Objection> {
    beside(cal, fit)
        .into_iter()
        .filter(|b| b.z_normal.abs() > MAX_CALIBRATION_Z)
        .map(|b| Objection::ContradictsCalibration {
            parameter: b.parameter,
            estimate: b.dynamic_value.0,
            measured: b.static_value.0,
            z: b.z,
            previous_z: None,
        })
        .collect()
}

/// Everything wrong with one fit's estimates, judged on its own.
pub fn fit_objections(
    model: &SpringPendulum,
    fit: &FitSummary,
    cal: Option<&Calibration>,
) -> Vec<Objection> {
    let mut out = on_bounds(model, fit);
    out.extend(non_physical(fit));
    if let Some(c) = cal {
        out.extend(contradictions(c, fit));
    }
    out
}

/// The model a relaxation starts from, or leads to: its model, fit and the
/// calibration it is compared with.
#[derive(Clone, Copy)]
pub struct Judged<'a> {
    /// The model.
    pub model: &'a SpringPendulum,
    /// Its fit.
    pub fit: &'a FitSummary,
    /// Its calibration.
    pub calibration: Option<&'a Calibration>,
}

/// Objections a relaxation's fit raises that the model it relaxes did not:
/// a parameter newly on a bound, a newly non-physical estimate, or an estimate
/// moved beyond [`MAX_CALIBRATION_Z`] from its measurement and further from
/// it than before by more than [`PULL_TOLERANCE_Z`]. Any of them refuses the step.
pub fn step_objections(from: Judged<'_>, to: Judged<'_>) -> Vec<Objection> {
    let before = fit_objections(from.model, from.fit, from.calibration);
    let had = |o: &Objection| {
        before.iter().any(|b| {
            b.parameter() == o.parameter() && std::mem::discriminant(b) == std::mem::discriminant(o)
        })
    };
    let previous_z = |name: &str| -> Option<f64> {
        let cal = from.calibration?;
        beside(cal, from.fit)
            .into_iter()
            .find(|b| b.parameter == name)
            .map(|b| b.z)
    };
    fit_objections(to.model, to.fit, to.calibration)
        .into_iter()
        .filter_map(|o| match o {
            Objection::ContradictsCalibration {
                parameter,
                estimate,
                measured,
                z,
                ..
            } => {
                let prev = previous_z(&parameter);
                let pulled = z.abs() > prev.map_or(0.0, f64::abs) + PULL_TOLERANCE_Z;
                pulled.then_some(Objection::ContradictsCalibration {
                    parameter,
                    estimate,
                    measured,
                    z,
                    previous_z: prev,
                })
            }
            other => (!had(&other)).then_some(other),
        })
        .collect()
}

/// A robust loss that down-weighted more than [`MAX_DOWNWEIGHTED_FRACTION`]
/// of a run-channel's samples.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Overreach {
    /// Run.
    pub run: String,
    /// Channel.
    pub channel: Channel,
    /// Samples down-weighted.
    pub downweighted: usize,
    /// Samples of the channel.
    pub samples: usize,
}

impl Overreach {
    /// Share down-weighted.
    pub fn fraction(&self) -> f64 {
        self.downweighted as f64 / self.samples.max(1) as f64
    }

    /// In a sentence.
    pub fn sentence(&self) -> String {
        format!(
            "the robust loss down-weighted {} of {} samples ({:.1} %) of {} {}, more than the {:.0} % sensor drop-outs explain: the model, not the sensor, is the likely cause, so the fit was repeated by plain least squares",
            self.downweighted,
            self.samples,
            100.0 * self.fraction(),
            self.run,
            self.channel,
            100.0 * MAX_DOWNWEIGHTED_FRACTION
        )
    }
}

/// Samples of a channel the loss down-weights: `|y - y_hat| / sigma` beyond
/// its scale. `None` when that share is within [`MAX_DOWNWEIGHTED_FRACTION`].
pub fn overreach(
    run: &str,
    channel: Channel,
    measured: &[f64],
    predicted: &[f64],
    sigma: f64,
    loss: RobustLoss,
) -> Option<Overreach> {
    let downweighted = measured
        .iter()
        .zip(predicted)
        .filter(|(y, h)| loss.is_downweighted((*y - *h) / sigma))
        .count();
    let o = Overreach {
        run: run.to_string(),
        channel,
        downweighted,
        samples: measured.len(),
    };
    (o.fraction() > MAX_DOWNWEIGHTED_FRACTION).then_some(o)
}

#[cfg(test)]
mod tests;
