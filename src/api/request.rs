//! The request of [`identify`](super::identify): a builder whose options are
//! checked when it is built, and lmfit-style [`Parameter`]s.

use super::ApiError;
use crate::data::Channel;
use crate::fit::dynamic::{DynamicOptions, Latency, ParamLimit};
use crate::fit::identify::{IdentifyRequest, MARKER};
use crate::fit::RobustLoss;
use crate::model::params::check_value;
use crate::model::{Model, ParamSpec, SpringPendulum};
use std::collections::BTreeMap;

/// The measured channels a noise level or a latency can be given for.
pub const CHANNELS: [Channel; 2] = [Channel::Stretch, Channel::Angle];

/// Most bootstrap replicates a request may ask for (each is a whole fit,
/// started at the solution: together about this many times the fit's own time).
pub const MAX_BOOTSTRAP: usize = 1000;

/// Robust loss scale used when none is given [sigma units]: the command
/// line's `--robust huber` default.
pub const DEFAULT_ROBUST_SCALE: f64 = 3.0;

/// One model parameter as a request sets it, in the manner of lmfit's
/// `Parameter`: a value (start or held value; `None`: the toolkit's start from
/// the rig file, the priors or the data's physics), whether it is fitted, and
/// bounds that narrow the model's physical range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parameter {
    /// Start value when free, held value when not [parameter unit].
    pub value: Option<f64>,
    /// Whether the fit estimates it.
    pub free: bool,
    /// Lower bound [parameter unit]; `-inf`: the model's own.
    pub min: f64,
    /// Upper bound [parameter unit]; `+inf`: the model's own.
    pub max: f64,
}

impl Parameter {
    /// Fitted, starting from `value`, within the model's range.
    pub fn free(value: f64) -> Self {
        Self {
            value: Some(value),
            free: true,
            min: f64::NEG_INFINITY,
            max: f64::INFINITY,
        }
    }

    /// Fitted, starting where the toolkit would start it.
    pub fn free_from_default() -> Self {
        Self {
            value: None,
            free: true,
            min: f64::NEG_INFINITY,
            max: f64::INFINITY,
        }
    }

    /// Held at `value`.
    pub fn fixed(value: f64) -> Self {
        Self {
            value: Some(value),
            free: false,
            min: f64::NEG_INFINITY,
            max: f64::INFINITY,
        }
    }

    /// The same parameter with bounds `min <= p <= max` (unit of the parameter).
    pub fn bounded(self, min: f64, max: f64) -> Self {
        Self { min, max, ..self }
    }
}

/// What to fit: build with [`Request::new`], set options, then
/// [`RequestBuilder::build`] checks every option against the model before any
/// work and names the first one that is wrong.
#[derive(Debug, Clone)]
pub struct Request {
    pub(crate) identify: IdentifyRequest,
    pub(crate) limits: Vec<ParamLimit>,
    pub(crate) bootstrap: Option<crate::fit::bootstrap::BootstrapOptions>,
    pub(crate) profiles: bool,
}

impl Request {
    /// Start a request for `model` with the command line's defaults: the
    /// dataset's estimation runs, every non-rig parameter free from the
    /// toolkit's start, least squares, noise estimated from the data, horizon
    /// continuation, profile intervals, no bootstrap.
    #[allow(clippy::new_ret_no_self)]
    pub fn new(model: &SpringPendulum) -> RequestBuilder {
        RequestBuilder {
            model: model.clone(),
            runs: vec![],
            free: None,
            parameters: BTreeMap::new(),
            priors: BTreeMap::new(),
            noise: BTreeMap::new(),
            robust: RobustLoss::Squared,
            offsets: false,
            latency: vec![],
            bootstrap: None,
            continuation: true,
            profiles: true,
            rtol: None,
        }
    }

    /// The model this request fits.
    pub fn model(&self) -> &SpringPendulum {
        &self.identify.model
    }

    /// The request in the form the fitting layer takes (what `springid fit`
    /// builds from its flags).
    pub fn as_identify_request(&self) -> &IdentifyRequest {
        &self.identify
    }

    /// Bounds the request adds to the model's, with their source.
    pub fn limits(&self) -> &[ParamLimit] {
        &self.limits
    }
}

/// Options of a [`Request`] being assembled; nothing is checked until
/// [`build`](RequestBuilder::build).
#[derive(Debug, Clone)]
pub struct RequestBuilder {
    model: SpringPendulum,
    runs: Vec<String>,
    free: Option<Vec<String>>,
    parameters: BTreeMap<String, Parameter>,
    priors: BTreeMap<String, (f64, f64)>,
    noise: BTreeMap<String, f64>,
    robust: RobustLoss,
    offsets: bool,
    latency: Vec<String>,
    bootstrap: Option<(usize, u64)>,
    continuation: bool,
    profiles: bool,
    rtol: Option<f64>,
}

fn invalid(field: impl Into<String>, message: impl Into<String>) -> ApiError {
    ApiError::InvalidOption {
        field: field.into(),
        message: message.into(),
    }
}

impl RequestBuilder {
    /// Runs to fit jointly, by name (default: the dataset's estimation runs).
    pub fn runs<I, S>(mut self, runs: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        self.runs = runs.into_iter().map(Into::into).collect();
        self
    }

    /// Exactly these parameters are fitted (and any [`Parameter`] set free);
    /// every other one is held. Default: every non-rig parameter.
    pub fn free<I, S>(mut self, names: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        self.free = Some(names.into_iter().map(Into::into).collect());
        self
    }

    /// Set one parameter (start or held value, free, bounds). The camera's
    /// `marker_m` takes a value and free only.
    pub fn param(mut self, name: impl Into<String>, parameter: Parameter) -> Self {
        self.parameters.insert(name.into(), parameter);
        self
    }

    /// Hold a parameter at `value` (`--fix name=value`).
    pub fn fix(self, name: impl Into<String>, value: f64) -> Self {
        self.param(name, Parameter::fixed(value))
    }

    /// Fit a parameter from `value` (`--start name=value`).
    pub fn start(self, name: impl Into<String>, value: f64) -> Self {
        self.param(name, Parameter::free(value))
    }

    /// A Gaussian prior on a parameter (`--prior name=mean+-sd`), e.g. the
    /// pull test's k with its standard error.
    pub fn prior(mut self, name: impl Into<String>, mean: f64, sd: f64) -> Self {
        self.priors.insert(name.into(), (mean, sd));
        self
    }

    /// The noise standard deviation of a channel (`stretch_m` [m],
    /// `angle_rad` [rad]); channels without one are estimated from the data.
    pub fn noise(mut self, channel: impl Into<String>, sigma: f64) -> Self {
        self.noise.insert(channel.into(), sigma);
        self
    }

    /// Robust loss against drop-outs (default least squares).
    pub fn robust(mut self, loss: RobustLoss) -> Self {
        self.robust = loss;
        self
    }

    /// Fit a constant sensor offset per run and channel.
    pub fn offsets(mut self, on: bool) -> Self {
        self.offsets = on;
        self
    }

    /// Estimate the sensor latency of a channel, shared by all runs.
    pub fn latency(mut self, channel: impl Into<String>) -> Self {
        self.latency.push(channel.into());
        self
    }

    /// Residual block bootstrap with `replicates` refits and a seed.
    pub fn bootstrap(mut self, replicates: usize, seed: u64) -> Self {
        self.bootstrap = Some((replicates, seed));
        self
    }

    /// Horizon continuation (default on; off fits the whole record at once).
    pub fn continuation(mut self, on: bool) -> Self {
        self.continuation = on;
        self
    }

    /// Profile-likelihood intervals of a converged fit (default on; they cost
    /// a few fit times).
    pub fn profiles(mut self, on: bool) -> Self {
        self.profiles = on;
        self
    }

    /// Relative tolerance of the integrator in the final stage (default 1e-9).
    pub fn rtol(mut self, rtol: f64) -> Self {
        self.rtol = Some(rtol);
        self
    }

    fn spec<'a>(
        &self,
        specs: &'a [ParamSpec],
        field: &str,
        name: &str,
    ) -> Result<Option<&'a ParamSpec>, ApiError> {
        if name == MARKER {
            return Ok(None);
        }
        specs.iter().find(|s| s.name == name).map(Some).ok_or_else(|| {
            invalid(
                field,
                format!(
                    "model '{}' has no parameter '{name}' (allowed: {}, and {MARKER} with a camera track)",
                    self.model.name(),
                    specs.iter().map(|s| s.name).collect::<Vec<_>>().join(", ")
                ),
            )
        })
    }

    /// Check every option against the model and assemble the request. The
    /// error names the option (`field`) and, where there is a list, the
    /// allowed values; the options are checked in the order of the fields.
    pub fn build(self) -> Result<Request, ApiError> {
        let specs = self.model.parameters();
        self.check_runs()?;
        if let Some(free) = &self.free {
            for name in free {
                self.spec(&specs, "free", name)?;
            }
        }
        let mut limits = vec![];
        for (name, p) in &self.parameters {
            limits.extend(self.parameter_limit(&specs, name, p)?);
        }
        let priors = self.checked_priors(&specs)?;
        let noise = self.checked_noise()?;
        let latency = self.checked_latency()?;
        let options = self.fit_options()?;
        // Values and the free list as the command line forms them from
        // --start, --fix and --free: a start is fitted from, a fixed value
        // held; given any, every non-rig parameter not held is free.
        let values: Vec<(String, f64)> = self
            .parameters
            .iter()
            .filter_map(|(n, p)| p.value.map(|v| (n.clone(), v)))
            .collect();
        let free = self.free_list(&specs);
        Ok(Request {
            identify: IdentifyRequest {
                model: self.model,
                runs: self.runs,
                free,
                values,
                offsets: self.offsets,
                priors,
                noise,
                loss: self.robust,
                latency,
                options,
            },
            limits,
            bootstrap: self
                .bootstrap
                .filter(|(n, _)| *n > 0)
                .map(
                    |(replicates, seed)| crate::fit::bootstrap::BootstrapOptions {
                        replicates,
                        seed,
                        block: 50,
                        budget: None,
                    },
                ),
            profiles: self.profiles,
        })
    }

    /// Every run named once, none empty.
    fn check_runs(&self) -> Result<(), ApiError> {
        let mut seen = vec![];
        for run in &self.runs {
            if run.trim().is_empty() {
                return Err(invalid("runs", "a run name is empty"));
            }
            if seen.contains(&run) {
                return Err(invalid("runs", format!("run '{run}' is named twice")));
            }
            seen.push(run);
        }
        Ok(())
    }

    /// Check parameter `name`'s setting `p` against the model; the limit it
    /// puts on the fit when it narrows a free parameter's range.
    fn parameter_limit(
        &self,
        specs: &[ParamSpec],
        name: &str,
        p: &Parameter,
    ) -> Result<Option<ParamLimit>, ApiError> {
        let field = format!("param {name}");
        let spec = self.spec(specs, &field, name)?;
        if p.min.is_nan() || p.max.is_nan() || p.min > p.max {
            return Err(invalid(
                &field,
                format!(
                    "bounds [{}, {}]: need min <= max, neither NaN",
                    p.min, p.max
                ),
            ));
        }
        let Some(spec) = spec else {
            // The marker offset is bounded by the bob's size, not here.
            if p.min.is_finite() || p.max.is_finite() {
                return Err(invalid(
                    &field,
                    format!(
                        "{MARKER} takes a value and free only: its bounds come from [bob] size_m"
                    ),
                ));
            }
            if let Some(v) = p.value.filter(|v| !v.is_finite()) {
                return Err(invalid(&field, format!("value {v} is not finite")));
            }
            return Ok(None);
        };
        if let Some(v) = p.value {
            check_value(spec, v).map_err(|e| invalid(&field, e.to_string()))?;
            if v < p.min || v > p.max {
                return Err(invalid(
                    &field,
                    format!(
                        "value {v} {} lies outside its bounds [{}, {}]",
                        spec.unit, p.min, p.max
                    ),
                ));
            }
        }
        let (lower, upper) = (p.min.max(spec.lower), p.max.min(spec.upper));
        if lower > upper {
            return Err(invalid(
                &field,
                format!(
                    "bounds [{}, {}] {} miss the model's range [{}, {}]",
                    p.min, p.max, spec.unit, spec.lower, spec.upper
                ),
            ));
        }
        Ok(
            (p.free && (lower > spec.lower || upper < spec.upper)).then(|| ParamLimit {
                param: self.model.param_index(name).expect("checked above"),
                lower,
                upper,
                source: format!("the request's bounds on {name}"),
            }),
        )
    }

    /// The priors as (name, mean, sd), each on a parameter of the model
    /// with a finite mean and a positive finite sd.
    fn checked_priors(&self, specs: &[ParamSpec]) -> Result<Vec<(String, f64, f64)>, ApiError> {
        let mut priors = vec![];
        for (name, &(mean, sd)) in &self.priors {
            let field = format!("prior {name}");
            self.spec(specs, &field, name)?;
            if !(mean.is_finite() && sd.is_finite() && sd > 0.0) {
                return Err(invalid(
                    &field,
                    format!("mean {mean}, sd {sd}: needs a finite mean and a positive finite sd"),
                ));
            }
            priors.push((name.clone(), mean, sd));
        }
        Ok(priors)
    }

    /// The given noise levels by channel, each positive and finite.
    fn checked_noise(&self) -> Result<BTreeMap<Channel, f64>, ApiError> {
        let mut noise = BTreeMap::new();
        for (name, &sigma) in &self.noise {
            noise.insert(channel("noise", name)?, sigma);
            if !(sigma.is_finite() && sigma > 0.0) {
                return Err(invalid(
                    "noise",
                    format!("{name} = {sigma}: a noise standard deviation must be positive and finite (in the channel's SI unit)"),
                ));
            }
        }
        Ok(noise)
    }

    /// The latencies to estimate, one per channel, each from zero.
    fn checked_latency(&self) -> Result<Vec<Latency>, ApiError> {
        let mut latency: Vec<Latency> = vec![];
        for name in &self.latency {
            let channel = channel("latency", name)?;
            if latency.iter().any(|l| l.channel == channel) {
                return Err(invalid("latency", format!("{name} is given twice")));
            }
            latency.push(Latency {
                channel,
                seconds: 0.0,
                free: true,
            });
        }
        Ok(latency)
    }

    /// Check the robust loss's scale and the bootstrap's size; the fit's
    /// options from continuation and rtol.
    fn fit_options(&self) -> Result<DynamicOptions, ApiError> {
        match self.robust {
            RobustLoss::Squared => {}
            RobustLoss::Huber { scale } | RobustLoss::Cauchy { scale } => {
                if !(scale.is_finite() && scale > 0.0) {
                    return Err(invalid(
                        "robust",
                        format!("scale {scale}: must be positive and finite (sigma units, e.g. 3)"),
                    ));
                }
            }
        }
        if let Some((n, _)) = self.bootstrap {
            if n > MAX_BOOTSTRAP {
                return Err(invalid(
                    "bootstrap",
                    format!("{n} replicates: at most {MAX_BOOTSTRAP} (each is a whole fit)"),
                ));
            }
        }
        let mut options = DynamicOptions::default();
        if !self.continuation {
            options.first_window_s = None;
        }
        if let Some(rtol) = self.rtol {
            if !(rtol.is_finite() && (1e-14..=1e-3).contains(&rtol)) {
                return Err(invalid(
                    "rtol",
                    format!("{rtol}: a relative tolerance between 1e-14 and 1e-3"),
                ));
            }
            options.tol.rtol = rtol;
        }
        Ok(options)
    }

    /// The free list (`None`: the model's default): the `free` list (or,
    /// with parameters set and no list, every non-rig parameter) less the
    /// held ones, then every parameter set free.
    fn free_list(&self, specs: &[ParamSpec]) -> Option<Vec<String>> {
        let held = |name: &str| self.parameters.get(name).is_some_and(|p| !p.free);
        let freed = self
            .parameters
            .iter()
            .filter(|(_, p)| p.free)
            .map(|(n, _)| n.clone());
        let mut list: Vec<String> = match (&self.free, self.parameters.is_empty()) {
            (None, true) => return None,
            (Some(list), _) => list.iter().filter(|n| !held(n)).cloned().collect(),
            (None, false) => specs
                .iter()
                .filter(|s| !s.rig_constant && !held(s.name))
                .map(|s| s.name.to_string())
                .collect(),
        };
        for name in freed {
            if !list.contains(&name) {
                list.push(name);
            }
        }
        Some(list)
    }
}

/// The channel `name` for option `field`: the builder takes names so that a
/// caller's typo is reported here, with the field.
fn channel(field: &str, name: &str) -> Result<Channel, ApiError> {
    match name.parse::<Channel>() {
        Ok(c) if CHANNELS.contains(&c) => Ok(c),
        _ => Err(invalid(
            field,
            format!(
                "'{name}' is not a channel (allowed: {})",
                CHANNELS.map(Channel::as_str).join(", ")
            ),
        )),
    }
}

impl std::str::FromStr for RobustLoss {
    type Err = ApiError;

    /// `none`, `huber`, `huber:2.5`, `cauchy`, `cauchy:3` (scale in sigma
    /// units, [`DEFAULT_ROBUST_SCALE`] when absent), as `--robust` takes them.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let (kind, scale) = match text.trim().split_once(':') {
            Some((k, s)) => (
                k,
                s.trim().parse::<f64>().map_err(|_| {
                    invalid(
                        "robust",
                        format!("scale '{s}' is not a number (e.g. huber:3)"),
                    )
                })?,
            ),
            None => (text.trim(), DEFAULT_ROBUST_SCALE),
        };
        if !(scale.is_finite() && scale > 0.0) {
            return Err(invalid(
                "robust",
                format!(
                    "'{text}': the scale must be positive and finite (sigma units, e.g. huber:3)"
                ),
            ));
        }
        match kind {
            "none" | "squared" => Ok(RobustLoss::Squared),
            "huber" => Ok(RobustLoss::Huber { scale }),
            "cauchy" => Ok(RobustLoss::Cauchy { scale }),
            _ => Err(invalid(
                "robust",
                format!(
                    "'{kind}' is not a loss (allowed: none, huber, cauchy, each optionally :scale)"
                ),
            )),
        }
    }
}
