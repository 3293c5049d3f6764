//! What a dynamic fit is given: observed channels and runs, priors, the fit
//! setup (marker offset, parameter limits, latencies) and its options.

use super::*;

/// What a recorded channel measures, as a function of the model's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
pub enum Observation {
    /// One state component directly (`stretch_m` reads r, `angle_rad` theta).
    State(usize),
    /// The horizontal position of a camera-tracked marker (`x_m`, see
    /// [`Model::marker_position`]), plus the run's pivot offset.
    MarkerX,
    /// The vertical position of the marker (`y_m`), plus the run's pivot offset.
    MarkerY,
}

/// One recorded channel of a run, with its noise level.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelData {
    /// Column name (`stretch_m`, `angle_rad`, `x_m`, `y_m`).
    pub name: Channel,
    /// What it measures.
    pub observes: Observation,
    /// Measured values (channel unit).
    pub values: Vec<f64>,
    /// Noise standard deviation (channel unit): the residual weight is 1/sigma.
    pub sigma: f64,
}

/// A run prepared for fitting.
#[derive(Debug, Clone, PartialEq)]
pub struct RunData {
    /// Run name.
    pub name: String,
    /// Sample times [s].
    pub time_s: Vec<f64>,
    /// Recorded channels.
    pub channels: Vec<ChannelData>,
    /// Initial state at `time_s[0]`: starting value of each component.
    pub initial: Vec<f64>,
    /// Which initial-state components are estimated (the others are held).
    pub initial_free: Vec<bool>,
    /// Sensor offset per channel (start value when fitted, held value otherwise).
    pub offsets: Vec<f64>,
    /// The bob this run carried, an index into [`FitSetup::bobs`]; `None`:
    /// the rig's bob (the model's own parameter values and shared marker).
    pub bob: Option<usize>,
    /// The camera's length scale of this run, when it is a nuisance
    /// parameter (camera runs with rig.toml `[camera] scale_sd`).
    pub scale: Option<CameraScale>,
}

/// A camera run's length-calibration scale `s`: the tracker reports `s`
/// times the true lengths about its origin, so the predicted marker is
/// `s h(x) + pivot` (MODEL.md "Camera tracking"). Estimated with the prior
/// `s ~ N(1, sd)` (a residual `(s - 1) / sd`), which with the pull test and
/// the weighed mass breaks its degeneracy with the lengths of the model.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct CameraScale {
    /// Start value when estimated, held value otherwise (1: a true calibration).
    pub value: f64,
    /// Whether it is estimated.
    pub free: bool,
    /// Standard deviation of its prior about 1 (relative).
    pub sd: f64,
}

/// Largest relative calibration error a camera scale may take: a tracker
/// calibrated 30 % wrong is a wrong calibration, not a nuisance to estimate.
pub const MAX_SCALE_ERROR: f64 = 0.3;

/// One of several bobs hung in turn on the spring: its own values of the
/// model parameters listed in [`BobSet::params`] and its own marker offset.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct BobTerms {
    /// The bob's label (`d_cm@<name>` names its parameters).
    pub name: String,
    /// Value of each parameter of [`BobSet::params`] (start value when free).
    pub values: Vec<f64>,
    /// Whether each is estimated.
    pub free: Vec<bool>,
    /// Lower bound of each.
    pub lower: Vec<f64>,
    /// Upper bound of each.
    pub upper: Vec<f64>,
    /// Its camera marker offset (camera runs).
    pub marker: Option<MarkerOffset>,
}

/// Several bobs on one spring: runs share the spring's parameters and each
/// bob has its own values of `params` (its mass, d_cm, I_cm, ...).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct BobSet {
    /// Indices in the model's parameter vector that each bob has its own value of.
    pub params: Vec<usize>,
    /// The bobs.
    pub bobs: Vec<BobTerms>,
}

impl BobSet {
    /// The model's parameters with bob `b`'s own values put in.
    pub fn params_of(&self, b: usize, shared: &[f64]) -> Vec<f64> {
        let mut p = shared.to_vec();
        for (&j, &v) in self.params.iter().zip(&self.bobs[b].values) {
            p[j] = v;
        }
        p
    }
}

/// The name of a bob's own parameter: `d_cm@700g`.
pub fn bob_param_name(param: &str, bob: &str) -> String {
    format!("{param}@{bob}")
}

/// The name of a run's camera scale: `scale@bob700-1`.
pub fn scale_name(run: &str) -> String {
    format!("scale@{run}")
}

/// A Gaussian prior on a parameter (e.g. the pull-test calibration of k and Ft),
/// entering the cost as one more residual
/// `(p - mean - sum_j slope_j (p_j - mean_j)) / sd`.
///
/// With `given` empty it is the marginal `(p - mean) / sd`. With `given` it is
/// the conditional distribution of `p` given earlier parameters of a jointly
/// Gaussian measurement, so that a chain of priors p(a) p(b | a) ... carries a
/// full covariance (the factorisation of a multivariate normal into
/// conditionals; see [`joint_gaussian_priors`]).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Prior {
    /// Index in the model's parameter vector.
    pub param: usize,
    /// Prior mean (parameter unit), conditional when `given` is not empty.
    pub mean: f64,
    /// Prior standard deviation (parameter unit), conditional when `given` is not empty.
    pub sd: f64,
    /// The parameters this prior is conditioned on.
    pub given: Vec<PriorCondition>,
}

/// One parameter a [`Prior`] is conditioned on.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct PriorCondition {
    /// Index in the model's parameter vector.
    pub param: usize,
    /// Its mean (parameter unit).
    pub mean: f64,
    /// Regression slope of the prior's parameter on it (ratio of units).
    pub slope: f64,
}

impl Prior {
    /// The prior's residual at parameters `p`.
    pub fn residual(&self, p: &[f64]) -> f64 {
        let shift: f64 = self
            .given
            .iter()
            .map(|c| c.slope * (p[c.param] - c.mean))
            .sum();
        (p[self.param] - self.mean - shift) / self.sd
    }
}

/// Why a joint prior could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PriorError {
    /// Means, indices and covariance disagree in size.
    #[error("a joint prior needs one mean per parameter and a square covariance of that size")]
    Shape,
    /// The covariance is not symmetric positive definite.
    #[error("the covariance of a joint prior is not positive definite")]
    NotPositiveDefinite,
}

/// Priors for a jointly Gaussian measurement of several parameters (indices
/// `params`, means, covariance in parameter units): the chain of conditionals
/// p(x_0) p(x_1 | x_0) p(x_2 | x_0, x_1) ... Their squared residuals sum to the
/// Mahalanobis distance `(x - mean)' C^-1 (x - mean)`, so no covariance is
/// inverted: each conditional is solved from the leading block of `C`.
pub fn joint_gaussian_priors(
    params: &[usize],
    means: &[f64],
    covariance: &[Vec<f64>],
) -> Result<Vec<Prior>, PriorError> {
    let n = params.len();
    if means.len() != n || covariance.len() != n || covariance.iter().any(|r| r.len() != n) {
        return Err(PriorError::Shape);
    }
    let c = DMatrix::from_fn(n, n, |i, j| covariance[i][j]);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        if c[(i, i)].is_nan() || c[(i, i)] <= 0.0 {
            return Err(PriorError::NotPositiveDefinite);
        }
        if i == 0 {
            out.push(Prior {
                param: params[0],
                mean: means[0],
                sd: c[(0, 0)].sqrt(),
                given: vec![],
            });
            continue;
        }
        let lead = c.view((0, 0), (i, i)).into_owned();
        let cross = c.view((0, i), (i, 1)).into_owned();
        let chol = lead.cholesky().ok_or(PriorError::NotPositiveDefinite)?;
        let slopes = chol.solve(&cross);
        let variance = c[(i, i)] - (cross.transpose() * &slopes)[(0, 0)];
        if variance.is_nan() || variance <= 0.0 {
            return Err(PriorError::NotPositiveDefinite);
        }
        out.push(Prior {
            param: params[i],
            mean: means[i],
            sd: variance.sqrt(),
            given: (0..i)
                .map(|j| PriorCondition {
                    param: params[j],
                    mean: means[j],
                    slope: slopes[j],
                })
                .collect(),
        });
    }
    Ok(out)
}

/// What is fitted and how the decision vector is laid out.
#[derive(Debug, Clone)]
pub struct FitSetup {
    /// Values of every model parameter (start values of the free ones).
    pub params: Vec<f64>,
    /// Indices of the free parameters in the model's parameter vector.
    pub free: Vec<usize>,
    /// Runs fitted jointly (physical parameters shared).
    pub runs: Vec<RunData>,
    /// Estimate a constant offset per run and channel (sensor zero error).
    pub offsets: bool,
    /// Priors on parameters.
    pub priors: Vec<Prior>,
    /// Sensor latency per channel name [s] (the sensor reports the state `d`
    /// seconds late), shared by all runs: value and whether it is estimated.
    pub latency: Vec<Latency>,
    /// The camera marker's offset beyond the spring's end, shared by all runs
    /// (camera-tracked runs only).
    pub marker: Option<MarkerOffset>,
    /// Bounds tighter than the model's physical ranges, from measured facts
    /// (e.g. the bob's size bounds d_cm and I_cm).
    pub limits: Vec<ParamLimit>,
    /// Several bobs on one spring (runs declaring their `[bob]`), if any.
    pub bobs: Option<BobSet>,
}

impl FitSetup {
    /// Rows of the problem that are priors, not data: the parameter priors
    /// and one per estimated camera scale.
    pub fn n_prior_rows(&self) -> usize {
        self.priors.len() + self.scale_priors().count()
    }

    /// The runs whose camera scale is estimated (each has a prior row).
    pub fn scale_priors(&self) -> impl Iterator<Item = (usize, &CameraScale)> {
        self.runs
            .iter()
            .enumerate()
            .filter_map(|(ri, r)| r.scale.as_ref().filter(|s| s.free).map(|s| (ri, s)))
    }
}

/// The marker offset `marker_m` of camera-tracked runs [m] (MODEL.md "Camera tracking").
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct MarkerOffset {
    /// Start value when estimated, held value otherwise [m].
    pub value: f64,
    /// Whether it is estimated.
    pub free: bool,
    /// Lower bound [m].
    pub lower: f64,
    /// Upper bound [m].
    pub upper: f64,
}

/// A bound on a model parameter from a measurement, with where it comes from.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ParamLimit {
    /// Index in the model's parameter vector.
    pub param: usize,
    /// Lower bound (parameter unit).
    pub lower: f64,
    /// Upper bound (parameter unit).
    pub upper: f64,
    /// Where the bound comes from, e.g. "the bob's size 0.1 m ([bob] size_m)".
    pub source: String,
}

/// A channel's sensor latency.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Latency {
    /// Channel name (`stretch_m`, `angle_rad`).
    pub channel: Channel,
    /// Delay [s]: start value when estimated, held value otherwise.
    pub seconds: f64,
    /// Whether it is estimated.
    pub free: bool,
}

/// Largest latency the fitter considers [s]: the prediction `x(t - d)` is
/// expanded to second order in `d`, whose truncation error d^3/6 times the third
/// derivative stays below 1e-6 of the signal for d < 50 ms at the rig's 1.6 Hz bounce.
pub const MAX_LATENCY_S: f64 = 0.05;

/// Options of a dynamic fit.
#[derive(Debug, Clone)]
pub struct DynamicOptions {
    /// Solver options (robust loss lives here).
    pub lm: LmOptions,
    /// Integrator tolerances of the final stage.
    pub tol: Tolerances,
    /// First continuation window [s]; `None` fits the whole record at once.
    pub first_window_s: Option<f64>,
    /// Least window growth factor per stage (the window also reaches as far as
    /// the estimate predicts at noise level, see [`prediction_horizon`]).
    pub window_growth: f64,
    /// Iteration cap of the early (partial-window) stages: they only steer into
    /// the right basin, the final stage converges.
    pub stage_max_iterations: u64,
}

impl DynamicOptions {
    /// These options with the fit stopped where `budget` is spent (none: as
    /// they are), for the refits of a budgeted loop.
    pub fn within(mut self, budget: Option<&crate::budget::Budget>) -> Self {
        if let Some(b) = budget {
            self.lm.deadline = Some(b.deadline());
            self.tol.deadline = Some(b.deadline());
        }
        self
    }
}

impl Default for DynamicOptions {
    fn default() -> Self {
        Self {
            lm: LmOptions {
                ftol: 1e-10,
                xtol: 1e-10,
                gtol: 1e-10,
                max_iterations: 200,
                // The cost comes from an ODE solved to rtol 1e-9, whose last
                // digits jitter by 1e-5 to 2e-4 in chi-square (measured on the
                // bench runs), so ftol alone cannot end the fit. Stop within 0.003
                // of the confidence radius instead: for 9 free values, each is
                // then within sqrt(9) x 0.003 < 0.01 standard errors of the optimum.
                relative_offset_tol: Some(0.003),
                ..LmOptions::default()
            },
            // The default step cap (2e6) on purpose: a lower cap makes some wild
            // intermediate stages fail to start (measured: 95 instead of 100 of
            // 100 random starts reach the optimum with a 2e5 cap).
            tol: Tolerances::default(),
            first_window_s: Some(2.0),
            window_growth: 2.0,
            stage_max_iterations: 40,
        }
    }
}
