//! The typed results of a decay analysis: intervals, named estimates,
//! per-method and per-law results, the model choice and the SI damping.

use super::*;

/// An estimate with its 95 % interval. In JSON: `{value, ci95: [lo, hi]}`
/// (the unit is in the field's name, e.g. `omega_d_rad_s`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(into = "IntervalJson")]
pub struct Interval {
    /// Estimate.
    pub value: f64,
    /// Lower 95 % limit.
    pub lo: f64,
    /// Upper 95 % limit.
    pub hi: f64,
}

/// The JSON form of [`Interval`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
#[schemars(rename = "Interval")]
pub struct IntervalJson {
    /// Estimate.
    pub value: f64,
    /// 95 % interval [lo, hi].
    pub ci95: [f64; 2],
}

impl From<Interval> for IntervalJson {
    fn from(i: Interval) -> Self {
        IntervalJson {
            value: i.value,
            ci95: [i.lo, i.hi],
        }
    }
}

impl schemars::JsonSchema for Interval {
    fn inline_schema() -> bool {
        true
    }
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "IntervalRef".into()
    }
    fn json_schema(generator: &mut schemars::SchemaGenerator) -> schemars::Schema {
        generator.subschema_for::<IntervalJson>()
    }
}

impl NamedEstimate {
    /// The one estimate shape ([`crate::estimate::Estimate`]); the interval
    /// may be clipped at a bound, so no standard error is claimed.
    pub fn to_estimate(&self) -> crate::estimate::Estimate {
        let mut e = crate::estimate::Estimate::with_interval(
            self.estimate.value,
            self.estimate.lo,
            self.estimate.hi,
            &self.unit,
        );
        e.meaning = Some(self.meaning.clone());
        e
    }
}

/// Serialise a list of named estimates as the map name -> estimate that
/// every command's JSON uses.
pub fn named_estimates_as_map<S: serde::Serializer>(
    list: &[NamedEstimate],
    s: S,
) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let mut map = s.serialize_map(Some(list.len()))?;
    for e in list {
        map.serialize_entry(&e.name, &e.to_estimate())?;
    }
    map.end()
}

impl Interval {
    /// value +- t se, clipped to [min, max] (a parameter on a bound gets a
    /// one-sided interval).
    pub(super) fn from_se(value: f64, se: f64, t: f64, min: f64, max: f64) -> Self {
        Interval {
            value,
            lo: (value - t * se).max(min),
            hi: (value + t * se).min(max),
        }
    }
    pub(super) fn scaled(self, s: f64) -> Self {
        let (a, b) = (self.lo * s, self.hi * s);
        Interval {
            value: self.value * s,
            lo: a.min(b),
            hi: a.max(b),
        }
    }
    /// True when `x` lies inside the interval.
    pub fn contains(&self, x: f64) -> bool {
        x >= self.lo && x <= self.hi
    }
    /// Half-width (hi - lo)/2.
    pub fn half_width(&self) -> f64 {
        0.5 * (self.hi - self.lo)
    }
}

/// A named quantity with unit and interval (normalised, SI or refined values).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct NamedEstimate {
    /// Short name, e.g. "c_theta".
    pub name: String,
    /// Unit, e.g. "N m s/rad".
    pub unit: String,
    /// Estimate and 95 % interval.
    pub estimate: Interval,
    /// What it is, in words.
    pub meaning: String,
}

pub(super) fn named(name: &str, unit: &str, estimate: Interval, meaning: &str) -> NamedEstimate {
    NamedEstimate {
        name: name.into(),
        unit: unit.into(),
        estimate,
        meaning: meaning.into(),
    }
}

/// Frequency of the decaying oscillation.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Frequency {
    /// Damped angular frequency [rad/s] (small-amplitude for the pendulum map).
    pub omega_d_rad_s: Interval,
    /// Damped frequency [Hz].
    pub f_d_hz: Interval,
    /// Damped period [s].
    pub period_s: Interval,
    /// Undamped natural angular frequency omega_n = omega_d / sqrt(1 - zeta^2)
    /// [rad/s], with the chosen model's zeta.
    pub omega_n_rad_s: Interval,
    /// True when the half-swing times were corrected for amplitude
    /// (pendulum: K(sin(A/2)) / omega per quarter swing). The correction is
    /// first order in the per-swing amplitude loss; a synthetic pendulum from
    /// 1.6 rad with zeta = 0.01 reads omega ~1.4e-5 (relative) low, beyond the
    /// statistical interval when the noise is small.
    pub amplitude_corrected: bool,
}

/// Estimation method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Weighted regression of ln A on the half-cycle index (viscous).
    LogDecrement,
    /// Regression of A on the half-cycle index (Coulomb).
    LinearDecrease,
    /// Constrained least squares on successive amplitude pairs.
    PeakMap,
    /// Nonlinear least squares of the whole turning-point sequence (viscous + Coulomb).
    Envelope,
}

impl Method {
    /// Name for reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::LogDecrement => "log decrement",
            Method::LinearDecrease => "linear decrease",
            Method::PeakMap => "peak map",
            Method::Envelope => "envelope fit",
        }
    }
}

/// One method's estimates.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct MethodResult {
    /// Which method.
    pub method: Method,
    /// Damping ratio zeta [-], when the method gives one.
    pub zeta: Option<Interval>,
    /// Coulomb amplitude drop per half-cycle [channel unit] (small-amplitude:
    /// twice the dead band), when the method gives one.
    pub coulomb_drop_per_half_cycle: Option<Interval>,
    /// Logarithmic decrement per full cycle [-], for the log-decrement method.
    pub log_decrement: Option<Interval>,
    /// How the method was applied and what it assumes.
    pub note: String,
}

/// Candidate damping laws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum DampingModel {
    /// viscous only
    Viscous,
    /// Coulomb only
    Coulomb,
    /// viscous + Coulomb
    ViscousCoulomb,
    /// viscous + quadratic (air) drag
    ViscousQuadratic,
    /// viscous + Coulomb + quadratic drag
    ViscousCoulombQuadratic,
}

impl DampingModel {
    /// All candidates in order of complexity.
    pub const ALL: [DampingModel; 5] = [
        DampingModel::Viscous,
        DampingModel::Coulomb,
        DampingModel::ViscousCoulomb,
        DampingModel::ViscousQuadratic,
        DampingModel::ViscousCoulombQuadratic,
    ];
    /// Name for reports.
    pub fn as_str(self) -> &'static str {
        match self {
            DampingModel::Viscous => "viscous",
            DampingModel::Coulomb => "Coulomb",
            DampingModel::ViscousCoulomb => "viscous + Coulomb",
            DampingModel::ViscousQuadratic => "viscous + quadratic drag",
            DampingModel::ViscousCoulombQuadratic => "viscous + Coulomb + quadratic drag",
        }
    }
    pub(super) fn has(self) -> [bool; 3] {
        match self {
            DampingModel::Viscous => [true, false, false],
            DampingModel::Coulomb => [false, true, false],
            DampingModel::ViscousCoulomb => [true, true, false],
            DampingModel::ViscousQuadratic => [true, false, true],
            DampingModel::ViscousCoulombQuadratic => [true, true, true],
        }
    }
}

/// One candidate law's fit.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ModelFit {
    /// Which law.
    pub model: DampingModel,
    /// Fitted parameters (offset, first amplitude, and the law's terms).
    #[serde(serialize_with = "named_estimates_as_map")]
    #[schemars(with = "crate::estimate::Estimates")]
    pub params: Vec<NamedEstimate>,
    /// Number of parameters (offset, and first amplitude for an envelope fit, included).
    pub n_params: usize,
    /// Number of residuals.
    pub n_obs: usize,
    /// Sum of squared residuals of the turning-point values [unit^2].
    pub sse: f64,
    /// Root-mean-square residual [unit].
    pub rms: f64,
    /// AIC = N ln(SSE/N) + 2p.
    pub aic: f64,
    /// BIC = N ln(SSE/N) + p ln N.
    pub bic: f64,
    /// Levenberg-Marquardt met its convergence test.
    pub converged: bool,
    /// Levenberg-Marquardt iterations used.
    pub iterations: usize,
    /// Parameters that ended on a bound (their intervals are one-sided).
    pub at_bound: Vec<String>,
    #[serde(skip)]
    pub(super) raw: [Option<Interval>; 5],
}

/// A damping term an F-test adds to the smaller law; serialised as
/// "Coulomb", "viscous" or "quadratic drag".
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DampingTerm {
    /// Constant-amplitude-loss (dry friction) term.
    Coulomb,
    /// Linear (viscous) term.
    Viscous,
    /// Velocity-squared (air drag) term.
    QuadraticDrag,
}

impl DampingTerm {
    /// Every term.
    pub const ALL: [DampingTerm; 3] = [
        DampingTerm::Coulomb,
        DampingTerm::Viscous,
        DampingTerm::QuadraticDrag,
    ];

    /// The words of the JSON documents and the printed tables.
    pub fn as_str(self) -> &'static str {
        match self {
            DampingTerm::Coulomb => "Coulomb",
            DampingTerm::Viscous => "viscous",
            DampingTerm::QuadraticDrag => "quadratic drag",
        }
    }
}

crate::words::word_enum!(DampingTerm, "damping term");

/// F-test of a nested pair.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct FTest {
    /// The term tested, e.g. "Coulomb".
    pub term: DampingTerm,
    /// Smaller model.
    pub restricted: DampingModel,
    /// Larger model.
    pub full: DampingModel,
    /// F statistic.
    pub f: f64,
    /// Upper-tail probability.
    pub p: f64,
}

/// The damping-model decision, made on one-step fits of the half-cycle map:
/// each turning value predicted from the previous observed one. Unlike the
/// envelope fit, a one-step fit does not accumulate a law's small misfit
/// over a hundred swings, so the information criteria compare the laws and
/// not their accumulated drift.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ModelChoice {
    /// Chosen law (lowest BIC).
    pub chosen: DampingModel,
    /// Plain-words verdict.
    pub verdict: String,
    /// Each candidate's fit with AIC/BIC.
    pub fits: Vec<ModelFit>,
    /// Nested F-tests.
    pub f_tests: Vec<FTest>,
}

/// The energy-exchange check.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Exchange {
    /// True when the run shows exchange (or a non-monotone envelope).
    pub flagged: bool,
    /// Why, in words.
    pub reason: Option<String>,
    /// Turning points found on the other channel (None: not recorded).
    pub other_channel_turning_points: Option<usize>,
}

/// A later, better estimate (e.g. the full ODE over both channels) attached
/// beside this analysis by another part of the toolkit.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Refinement {
    /// What produced it, e.g. "full-model fit over both channels".
    pub source: String,
    /// Refined values; names matching [`DecayResult::si`] or
    /// [`DecayResult::normalised`] are shown side by side.
    #[serde(serialize_with = "named_estimates_as_map")]
    #[schemars(with = "crate::estimate::Estimates")]
    pub values: Vec<NamedEstimate>,
    /// Samples fitted (all channels).
    pub n_samples: usize,
    /// Samples the robust loss down-weighted (e.g. sensor drop-outs).
    pub downweighted_samples: usize,
    /// Reduced chi-square over the samples not down-weighted.
    pub reduced_chi_square: f64,
    /// Remarks.
    pub note: Option<String>,
}

/// SI damping parameters from rig constants.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct SiDamping {
    /// Converted values.
    #[serde(serialize_with = "named_estimates_as_map")]
    #[schemars(with = "crate::estimate::Estimates")]
    pub values: Vec<NamedEstimate>,
    /// Equations and assumptions used.
    pub basis: String,
    /// Rig constants that were needed but missing.
    pub missing: Vec<String>,
}

/// Full result of one run's decay analysis (`fits/<dataset>/decay-<run>.json`).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct DecayResult {
    /// Run name.
    pub run: String,
    /// Channel analysed.
    pub channel: Coordinate,
    /// Channel unit ("m" or "rad").
    pub unit: String,
    /// Number of samples.
    pub samples: usize,
    /// Record length [s].
    pub duration_s: f64,
    /// Amplitude map used.
    pub map: AmplitudeMap,
    /// Robust white-noise standard deviation of the samples [unit].
    pub noise_sigma: f64,
    /// Hysteresis half-band used for the crossings [unit].
    pub hysteresis: f64,
    /// Turning points (time, value, kind).
    pub peaks: Vec<Peak>,
    /// Amplitudes |value - offset| of the turning points used [unit].
    pub amplitudes: Vec<f64>,
    /// Equilibrium (sensor offset) [unit], from the chosen model's envelope fit.
    pub offset: Interval,
    /// Frequency and period.
    pub frequency: Frequency,
    /// The four methods.
    pub methods: Vec<MethodResult>,
    /// Model comparison.
    pub choice: ModelChoice,
    /// Normalised damping values of the chosen model (no rig constants needed).
    #[serde(serialize_with = "named_estimates_as_map")]
    #[schemars(with = "crate::estimate::Estimates")]
    pub normalised: Vec<NamedEstimate>,
    /// SI values, when rig constants were given.
    pub si: Option<SiDamping>,
    /// Energy-exchange check.
    pub exchange: Exchange,
    /// Non-fatal findings.
    pub warnings: Vec<String>,
    /// The viscous, Coulomb and viscous + Coulomb laws, and the chosen law
    /// when it is another, drawn over the data (for figures).
    pub curves: Vec<LawCurves>,
    /// Slot for a refinement attached later (None from this module).
    pub refinement: Option<Refinement>,
}

/// One damping law drawn over the data: its envelope fit through the turning
/// points and its one-step peak-map line. Computed here so figures only draw.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct LawCurves {
    /// Which law.
    pub model: DampingModel,
    /// Offset (equilibrium) of the law's envelope fit [unit].
    pub envelope_offset: f64,
    /// Envelope amplitude A_k at each turning point's time
    /// ([`DecayResult::peaks`]), from the fitted first amplitude [unit].
    pub envelope_amplitude: Vec<f64>,
    /// Root-mean-square residual of the envelope fit [unit].
    pub envelope_rms: f64,
    /// Peak-map abscissa A(n) [unit] (a grid over the observed amplitudes).
    pub map_a_n: Vec<f64>,
    /// Peak-map ordinate A(n+1) = law's half-cycle map of A(n), with the
    /// one-step fit's parameters [unit].
    pub map_a_next: Vec<f64>,
}
