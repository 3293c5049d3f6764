//! Dynamic identification: fit a [`Model`]'s parameters and each run's initial
//! state (and optional sensor offsets) to recorded runs, with exact Jacobians
//! from the simulator's forward sensitivities.
//!
//! Long oscillatory records trap single-shooting least squares in local minima:
//! a parameter error shifts the phase by an amount that grows with time, and
//! once it passes half a cycle the cost surface folds. The fitter therefore uses
//! horizon continuation: it fits a short window (where phase errors stay small
//! for any start within the basin the issue asks for), then lengthens it, each
//! stage starting from the last, until the whole record is in. A stage's window
//! is at least twice the last, and reaches as far as the current estimate
//! already predicts every run at noise level (one plain simulation tells), so a
//! good estimate jumps straight to the whole record. Runs are simulated in
//! parallel (rayon); results do not depend on the thread count because every
//! run writes its own rows in place.

use super::{
    fit, Bounds, EvalFailure, Evaluation, FitError, FitResult, Jacobian, LeastSquaresProblem,
    LmOptions, RowBlock,
};
use crate::model::Model;
use crate::signal::median_in_place;
use crate::sim::{simulate, SensitivitySpec, Tolerances};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::Serialize;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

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
    pub name: String,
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
    pub channel: String,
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

/// Column layout of the decision vector.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Layout {
    /// Free physical parameters come first, in this order (model indices).
    pub free: Vec<usize>,
    /// Then the estimated latencies: (index into `FitSetup::latency`, column).
    pub latency: Vec<(usize, usize)>,
    /// Then the marker offset's column, when it is estimated.
    pub marker: Option<usize>,
    /// Per run: first column of its block, free initial-state components, offset columns.
    pub runs: Vec<RunBlock>,
    /// Total number of decision variables.
    pub n: usize,
}

/// A run's columns in the decision vector.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct RunBlock {
    /// Initial-state components estimated, with their column.
    pub initial: Vec<(usize, usize)>,
    /// Per channel: its offset column, when offsets are fitted.
    pub offsets: Vec<Option<usize>>,
}

impl Layout {
    fn new(setup: &FitSetup) -> Self {
        let mut n = setup.free.len();
        let mut latency = vec![];
        for (i, l) in setup.latency.iter().enumerate() {
            if l.free {
                latency.push((i, n));
                n += 1;
            }
        }
        let marker = setup.marker.as_ref().filter(|m| m.free).map(|_| {
            n += 1;
            n - 1
        });
        let runs = setup
            .runs
            .iter()
            .map(|run| {
                let mut initial = vec![];
                for (i, &f) in run.initial_free.iter().enumerate() {
                    if f {
                        initial.push((i, n));
                        n += 1;
                    }
                }
                let offsets = run
                    .channels
                    .iter()
                    .map(|_| {
                        setup.offsets.then(|| {
                            n += 1;
                            n - 1
                        })
                    })
                    .collect();
                RunBlock { initial, offsets }
            })
            .collect();
        Self {
            free: setup.free.clone(),
            latency,
            marker,
            runs,
            n,
        }
    }
}

/// The least-squares problem of a [`FitSetup`] over the first `window_s`
/// seconds of every run.
pub struct DynamicProblem<'a> {
    model: &'a dyn Model,
    setup: &'a FitSetup,
    layout: Layout,
    /// Samples used per run (those within the window).
    used: Vec<usize>,
    /// Residual rows of each run (its samples in the window times its channels).
    run_rows: Vec<usize>,
    tol: Tolerances,
    n_residuals: usize,
    /// Integrator work of each run's last simulation (right-hand-side
    /// evaluations; the sample count before the first), to schedule the
    /// costliest run first.
    work: Vec<AtomicUsize>,
}

impl<'a> DynamicProblem<'a> {
    /// The problem over the first `window_s` seconds (all samples if infinite).
    pub fn new(model: &'a dyn Model, setup: &'a FitSetup, window_s: f64, tol: Tolerances) -> Self {
        let layout = Layout::new(setup);
        let used: Vec<usize> = setup
            .runs
            .iter()
            .map(|r| {
                r.time_s
                    .iter()
                    .take_while(|&&t| t - r.time_s[0] <= window_s)
                    .count()
            })
            .collect();
        let run_rows: Vec<usize> = setup
            .runs
            .iter()
            .zip(&used)
            .map(|(r, &u)| u * r.channels.len())
            .collect();
        let n_residuals = run_rows.iter().sum::<usize>() + setup.priors.len();
        let work = used.iter().map(|&u| AtomicUsize::new(u)).collect();
        Self {
            model,
            setup,
            layout,
            used,
            run_rows,
            tol,
            n_residuals,
            work,
        }
    }

    /// The decision-vector layout.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Decision vector from the setup's current values.
    pub fn start(&self) -> DVector<f64> {
        let mut v = DVector::zeros(self.layout.n);
        for (c, &p) in self.layout.free.iter().enumerate() {
            v[c] = self.setup.params[p];
        }
        for &(i, c) in &self.layout.latency {
            v[c] = self.setup.latency[i].seconds;
        }
        if let (Some(c), Some(m)) = (self.layout.marker, &self.setup.marker) {
            v[c] = m.value;
        }
        for (run, block) in self.setup.runs.iter().zip(&self.layout.runs) {
            for &(i, c) in &block.initial {
                v[c] = run.initial[i];
            }
            for (ci, c) in block.offsets.iter().enumerate() {
                if let Some(c) = c {
                    v[*c] = run.offsets[ci];
                }
            }
        }
        v
    }

    /// Bounds: the model's parameter ranges; initial states and offsets free.
    pub fn bounds(&self) -> Bounds {
        let specs = self.model.parameters();
        let mut lower = vec![f64::NEG_INFINITY; self.layout.n];
        let mut upper = vec![f64::INFINITY; self.layout.n];
        for (c, &p) in self.layout.free.iter().enumerate() {
            lower[c] = specs[p].lower;
            upper[c] = specs[p].upper;
            for lim in self.setup.limits.iter().filter(|l| l.param == p) {
                lower[c] = lower[c].max(lim.lower);
                upper[c] = upper[c].min(lim.upper);
            }
        }
        for &(_, c) in &self.layout.latency {
            lower[c] = -MAX_LATENCY_S;
            upper[c] = MAX_LATENCY_S;
        }
        if let (Some(c), Some(m)) = (self.layout.marker, &self.setup.marker) {
            lower[c] = m.lower;
            upper[c] = m.upper;
        }
        Bounds { lower, upper }
    }

    /// Latency of every channel of the setup [s] from a decision vector.
    pub fn latencies(&self, v: &DVector<f64>) -> Vec<f64> {
        let mut d: Vec<f64> = self.setup.latency.iter().map(|l| l.seconds).collect();
        for &(i, c) in &self.layout.latency {
            d[i] = v[c];
        }
        d
    }

    /// The marker offset [m] from a decision vector (0 without camera runs).
    pub fn marker(&self, v: &DVector<f64>) -> f64 {
        match (self.layout.marker, &self.setup.marker) {
            (Some(c), _) => v[c],
            (None, Some(m)) => m.value,
            (None, None) => 0.0,
        }
    }

    /// Model parameters and per-run initial states and offsets from a decision vector.
    pub fn unpack(&self, v: &DVector<f64>) -> (Vec<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let mut p = self.setup.params.clone();
        for (c, &j) in self.layout.free.iter().enumerate() {
            p[j] = v[c];
        }
        let mut x0s = vec![];
        let mut offs = vec![];
        for (run, block) in self.setup.runs.iter().zip(&self.layout.runs) {
            let mut x0 = run.initial.clone();
            for &(i, c) in &block.initial {
                x0[i] = v[c];
            }
            x0s.push(x0);
            offs.push(
                block
                    .offsets
                    .iter()
                    .zip(&run.offsets)
                    .map(|(o, held)| o.map_or(*held, |c| v[c]))
                    .collect(),
            );
        }
        (p, x0s, offs)
    }
}

impl LeastSquaresProblem for DynamicProblem<'_> {
    fn n_params(&self) -> usize {
        self.layout.n
    }

    fn n_residuals(&self) -> usize {
        self.n_residuals
    }

    fn evaluate(&self, v: &DVector<f64>, want_jacobian: bool) -> Result<Evaluation, EvalFailure> {
        let (p, x0s, offs) = self.unpack(v);
        let delays = self.latencies(v);
        let marker = self.marker(v);
        let m = self.n_residuals;
        let mut residuals = DVector::zeros(m);

        // Every run writes its own rows of the residual vector in place (disjoint
        // slices, so in parallel and with no assembly copy) and returns its own
        // block of the Jacobian: its rows touch the shared columns and its own
        // only (a block-sparse Jacobian, see `Jacobian::RowBlocks`).
        let mut res_parts = Vec::with_capacity(self.run_rows.len());
        let mut rest = residuals.as_mut_slice();
        for &len in &self.run_rows {
            let (part, tail) = rest.split_at_mut(len);
            res_parts.push(Mutex::new(Some(part)));
            rest = tail;
        }
        // Runs differ in cost (by 1.5x on the bench runs: their Coulomb switches
        // differ), and rayon's halving split would pair the two costliest. So
        // each worker takes the next run when it is free, costliest first by the
        // last evaluation's work (the LPT rule; Graham 1969). The order changes
        // the timing only: every run writes its own rows.
        let n_runs = self.run_rows.len();
        let mut order: Vec<usize> = (0..n_runs).collect();
        order.sort_by_key(|&ri| std::cmp::Reverse(self.work[ri].load(Ordering::Relaxed)));
        let next = AtomicUsize::new(0);
        let workers = rayon::current_num_threads().min(n_runs);
        type Outcome = Result<Option<RowBlock>, EvalFailure>;
        let mut outcomes: Vec<(usize, Outcome)> = (0..workers)
            .into_par_iter()
            .flat_map_iter(|_| {
                let mut mine = vec![];
                while let Some(&ri) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let res = lock(&res_parts[ri]).take().expect("each run is taken once");
                    let outcome = self
                        .evaluate_run(
                            ri,
                            &p,
                            &x0s[ri],
                            &offs[ri],
                            (&delays, marker),
                            res,
                            want_jacobian,
                        )
                        .map(|(rhs_evals, block)| {
                            self.work[ri].store(rhs_evals, Ordering::Relaxed);
                            block
                        });
                    mine.push((ri, outcome));
                }
                mine
            })
            .collect();
        // The first failing run by index, whatever the order they ran in.
        outcomes.sort_by_key(|(ri, _)| *ri);
        let mut blocks = Vec::with_capacity(n_runs + 1);
        for (_, outcome) in outcomes {
            blocks.extend(outcome?);
        }

        let prior_row0 = m - self.setup.priors.len();
        for (k, prior) in self.setup.priors.iter().enumerate() {
            residuals[prior_row0 + k] = prior.residual(&p);
        }
        let jacobian = want_jacobian.then(|| {
            if !self.setup.priors.is_empty() {
                blocks.push(self.prior_block());
            }
            Jacobian::RowBlocks {
                n_cols: self.layout.n,
                blocks,
            }
        });
        Ok(Evaluation {
            residuals,
            jacobian,
        })
    }
}

impl DynamicProblem<'_> {
    /// The priors' rows of the Jacobian: `1 / sd` in the column of the
    /// parameter each is on and `-slope / sd` in the columns it is conditioned
    /// on (none for held parameters).
    fn prior_block(&self) -> RowBlock {
        let column_of = |param: usize| self.layout.free.iter().position(|&f| f == param);
        let mut columns: Vec<usize> = self
            .setup
            .priors
            .iter()
            .flat_map(|prior| {
                std::iter::once(prior.param)
                    .chain(prior.given.iter().map(|c| c.param))
                    .filter_map(column_of)
            })
            .collect();
        columns.sort_unstable();
        columns.dedup();
        let mut values = DMatrix::zeros(self.setup.priors.len(), columns.len());
        for (k, prior) in self.setup.priors.iter().enumerate() {
            let terms = std::iter::once((prior.param, 1.0))
                .chain(prior.given.iter().map(|c| (c.param, -c.slope)));
            for (param, coefficient) in terms {
                if let Some(c) = column_of(param) {
                    let local = columns.binary_search(&c).expect("listed above");
                    values[(k, local)] += coefficient / prior.sd;
                }
            }
        }
        RowBlock { columns, values }
    }

    /// The Jacobian columns run `ri`'s rows can be nonzero in, ascending: the
    /// shared parameters and latencies, then the run's own initial state and offsets.
    fn run_columns(&self, ri: usize) -> Vec<usize> {
        let block = &self.layout.runs[ri];
        let mut columns: Vec<usize> = (0..self.layout.free.len()).collect();
        columns.extend(self.layout.latency.iter().map(|&(_, c)| c));
        columns.extend(self.layout.marker);
        columns.extend(block.initial.iter().map(|&(_, c)| c));
        columns.extend(block.offsets.iter().flatten());
        columns
    }

    /// Simulate run `ri`, write its weighted residuals into `res` and, when
    /// `want_jacobian`, return its block of the Jacobian. Returns also the
    /// simulation's right-hand-side evaluations (its cost). `measurement` holds
    /// the latencies of the setup's channels [s] and the marker offset [m].
    #[allow(clippy::too_many_arguments)]
    fn evaluate_run(
        &self,
        ri: usize,
        p: &[f64],
        x0: &[f64],
        offsets: &[f64],
        measurement: (&[f64], f64),
        res: &mut [f64],
        want_jacobian: bool,
    ) -> Result<(usize, Option<RowBlock>), EvalFailure> {
        let run = &self.setup.runs[ri];
        let columns = self.run_columns(ri);
        // Local column of each global one this run touches.
        let mut local = vec![usize::MAX; self.layout.n];
        for (k, &c) in columns.iter().enumerate() {
            local[c] = k;
        }
        let rows = res.len();
        let mut values = DMatrix::zeros(if want_jacobian { rows } else { 0 }, columns.len());
        let mut cols: Vec<&mut [f64]> = if want_jacobian {
            values.as_mut_slice().chunks_mut(rows).collect()
        } else {
            vec![]
        };
        let n_states = self.model.n_states();
        let n_p = p.len();
        let n_free = self.layout.free.len();
        let spec = SensitivitySpec {
            params: self.layout.free.clone(),
            initial_state: true,
        };
        let times = &run.time_s[..self.used[ri]];
        let tol = Tolerances {
            max_steps: self.tol.max_steps.min(crate::sim::step_budget(times.len())),
            ..self.tol
        };
        let traj = simulate(
            self.model,
            p,
            x0,
            times[0],
            times,
            &tol,
            want_jacobian.then_some(&spec),
        )
        .map_err(|e| EvalFailure::new(format!("run {}: {e}", run.name)))?;
        let block = &self.layout.runs[ri];
        let mut row = 0;
        let mut x = vec![0.0; n_states];
        let mut f = vec![0.0; n_states];
        let mut fx = vec![0.0; n_states * n_states];
        let mut fp = vec![0.0; n_states * n_p];
        let (delays, marker) = measurement;
        for (ci, ch) in run.channels.iter().enumerate() {
            let w = 1.0 / ch.sigma;
            let s = match ch.observes {
                Observation::State(s) => s,
                Observation::MarkerX | Observation::MarkerY => {
                    // Camera: y = h_axis(x(t), p, a) + pivot offset; its
                    // sensitivity is dh/dx S + dh/dp (chain rule through the
                    // state sensitivities), and dh/da along the axis.
                    let axis = usize::from(ch.observes == Observation::MarkerY);
                    let mut dh_dx = vec![0.0; 2 * n_states];
                    let mut dh_dp = vec![0.0; 2 * n_p];
                    for k in 0..times.len() {
                        for i in 0..n_states {
                            x[i] = traj.state(k, i);
                        }
                        let pos = self
                            .model
                            .marker_position(&x, p, marker, &mut dh_dx, &mut dh_dp)
                            .ok_or_else(|| {
                                EvalFailure::new(format!(
                                    "model {} has no camera-tracked point for channel {}",
                                    self.model.name(),
                                    ch.name
                                ))
                            })?;
                        let h = if axis == 0 { pos.x_m } else { pos.y_m };
                        res[row] = (ch.values[k] - h - offsets[ci]) * w;
                        if want_jacobian {
                            let hx = &dh_dx[axis * n_states..(axis + 1) * n_states];
                            let sens = |col: usize| -> f64 {
                                let mut v: f64 = (0..n_states)
                                    .map(|i| hx[i] * traj.sensitivity(k, i, col))
                                    .sum();
                                if col < n_free {
                                    v += dh_dp[axis * n_p + self.layout.free[col]];
                                }
                                v
                            };
                            for c in 0..n_free {
                                cols[local[c]][row] = -w * sens(c);
                            }
                            for &(i, c) in &block.initial {
                                cols[local[c]][row] = -w * sens(n_free + i);
                            }
                            if let Some(c) = block.offsets[ci] {
                                cols[local[c]][row] = -w;
                            }
                            if let Some(c) = self.layout.marker {
                                cols[local[c]][row] = -w * pos.d_marker[axis];
                            }
                        }
                        row += 1;
                    }
                    continue;
                }
            };
            let lat = self.setup.latency.iter().position(|l| l.channel == ch.name);
            let d = lat.map_or(0.0, |i| delays[i]);
            let d_col = lat.and_then(|i| {
                self.layout
                    .latency
                    .iter()
                    .find(|(j, _)| *j == i)
                    .map(|(_, c)| *c)
            });
            for k in 0..times.len() {
                // A late sensor shows x_s(t - d) = x_s - d f_s + d^2/2 (f_x f)_s + O(d^3).
                let (mut predicted, mut dy_dd) = (traj.state(k, s), 0.0);
                if lat.is_some() {
                    for i in 0..n_states {
                        x[i] = traj.state(k, i);
                    }
                    self.model.rhs(&x, p, &mut f);
                    self.model.jacobians(&x, p, &mut fx, &mut fp);
                    let second: f64 = (0..n_states).map(|i| fx[s * n_states + i] * f[i]).sum();
                    predicted += -d * f[s] + 0.5 * d * d * second;
                    dy_dd = -f[s] + d * second;
                }
                predicted += offsets[ci];
                res[row] = (ch.values[k] - predicted) * w;
                if want_jacobian {
                    // d/dtheta of x_s - d f_s(x(theta), p) is S_s - d (f_x S + f_p)_s;
                    // the d^2 term's derivative (relative size d^2 omega^2 / 2 < 1e-3
                    // at 5 ms) is left out of the Jacobian, not of the prediction.
                    let sens = |col: usize| -> f64 {
                        let mut v = traj.sensitivity(k, s, col);
                        if d != 0.0 {
                            let mut fs: f64 = (0..n_states)
                                .map(|i| fx[s * n_states + i] * traj.sensitivity(k, i, col))
                                .sum();
                            if col < n_free {
                                fs += fp[s * n_p + self.layout.free[col]];
                            }
                            v -= d * fs;
                        }
                        v
                    };
                    for c in 0..n_free {
                        cols[local[c]][row] = -w * sens(c);
                    }
                    for &(i, c) in &block.initial {
                        cols[local[c]][row] = -w * sens(n_free + i);
                    }
                    if let Some(c) = block.offsets[ci] {
                        cols[local[c]][row] = -w;
                    }
                    if let Some(c) = d_col {
                        cols[local[c]][row] = -w * dy_dd;
                    }
                }
                row += 1;
            }
        }
        if res.iter().any(|r| !r.is_finite()) {
            return Err(EvalFailure::new(format!(
                "run {}: non-finite prediction",
                run.name
            )));
        }
        let block = want_jacobian.then_some(RowBlock { columns, values });
        Ok((traj.stats.rhs_evals, block))
    }
}

/// Lock a mutex whose holder cannot have left it inconsistent (it only moves
/// a value in or out), even if another worker panicked.
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// One stage of the horizon continuation.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct StageReport {
    /// Window length [s] (infinite: the whole record).
    pub window_s: f64,
    /// Residuals in the stage.
    pub n_residuals: usize,
    /// Solver iterations.
    pub iterations: u64,
    /// Simulations (residual evaluations, with or without sensitivities).
    pub evaluations: usize,
    /// Reduced chi-square at the end of the stage.
    pub reduced_chi_square: f64,
    /// Termination reason.
    pub termination: String,
}

/// Result of a dynamic fit: the final solver result plus the continuation trail.
#[derive(Debug, Clone)]
pub struct DynamicFit {
    /// Solver result of the final (whole-record) stage.
    pub result: FitResult,
    /// Model parameters at the solution.
    pub params: Vec<f64>,
    /// Initial state per run.
    pub initial_states: Vec<Vec<f64>>,
    /// Offsets per run and channel (zero when not fitted).
    pub offsets: Vec<Vec<f64>>,
    /// Latency per entry of `FitSetup::latency` [s].
    pub latencies: Vec<f64>,
    /// The setup with every estimated value at the solution (predict with this).
    pub solved: FitSetup,
    /// Layout of the decision vector.
    pub layout: Layout,
    /// Continuation stages in order.
    pub stages: Vec<StageReport>,
    /// Total solver iterations over all stages.
    pub total_iterations: u64,
    /// Total evaluations over all stages.
    pub total_evaluations: usize,
}

/// Fit `setup` with horizon continuation. Not converging is reported in the
/// result (termination), not as an error; errors are malformed setups.
pub fn fit_dynamic(
    model: &dyn Model,
    setup: &FitSetup,
    options: &DynamicOptions,
) -> Result<DynamicFit, FitError> {
    let longest = setup
        .runs
        .iter()
        .map(|r| r.time_s[r.time_s.len() - 1] - r.time_s[0])
        .fold(0.0, f64::max);
    let mut window = match options.first_window_s {
        Some(first) if first < longest => first,
        _ => f64::INFINITY,
    };
    let mut current = setup.clone();
    let mut stages = vec![];
    let mut total_iterations = 0;
    let mut total_evaluations = 0;
    loop {
        let last = window.is_infinite();
        // Early stages only steer the parameters into the right basin: a looser
        // integrator and solver tolerance there costs nothing in the answer.
        let (tol, lm) = if last {
            (options.tol, options.lm.clone())
        } else {
            (
                Tolerances {
                    rtol: options.tol.rtol.max(1e-7),
                    ..options.tol
                },
                LmOptions {
                    ftol: 1e-6,
                    xtol: 1e-6,
                    gtol: 1e-6,
                    // Within a tenth of the window's confidence radius: the next
                    // stage converges anyway, and at rtol 1e-7 the cost jitters
                    // by ~1e-2 in chi-square.
                    relative_offset_tol: Some(0.1),
                    analyze: false,
                    max_iterations: options.stage_max_iterations.min(options.lm.max_iterations),
                    ..options.lm.clone()
                },
            )
        };
        let problem = DynamicProblem::new(model, &current, window, tol);
        let start = problem.start();
        let bounds = problem.bounds();
        let result = fit(&problem, &start, &bounds, &lm)?;
        total_iterations += result.iterations;
        total_evaluations += result.evaluations;
        let dof = problem
            .n_residuals()
            .saturating_sub(problem.n_params())
            .max(1);
        stages.push(StageReport {
            window_s: window,
            n_residuals: problem.n_residuals(),
            iterations: result.iterations,
            evaluations: result.evaluations,
            reduced_chi_square: result.chi_square / dof as f64,
            termination: result.termination.text().to_string(),
        });
        let solution = DVector::from_column_slice(&result.parameters);
        let (p, x0s, offs) = problem.unpack(&solution);
        let delays = problem.latencies(&solution);
        let marker = problem.marker(&solution);
        let layout = problem.layout().clone();
        drop(problem);
        current.params = p.clone();
        if let Some(m) = current.marker.as_mut() {
            m.value = marker;
        }
        for (l, d) in current.latency.iter_mut().zip(&delays) {
            l.seconds = *d;
        }
        for ((run, x0), off) in current.runs.iter_mut().zip(&x0s).zip(&offs) {
            run.initial = x0.clone();
            run.offsets = off.clone();
        }
        if last {
            return Ok(DynamicFit {
                solved: current.clone(),
                result,
                params: p,
                initial_states: x0s,
                offsets: offs,
                latencies: delays,
                layout,
                stages,
                total_iterations,
                total_evaluations,
            });
        }
        // Grow the window at least geometrically, and straight to where the
        // current estimate still predicts every run at noise level: inside that
        // horizon phase errors are small, so the longer window is in the basin.
        let horizon = prediction_horizon(model, &current, &tol).unwrap_or(0.0);
        window = (window * options.window_growth).max(horizon);
        if window >= longest {
            window = f64::INFINITY;
        }
    }
}

/// Window over which [`prediction_horizon`] judges the fit [s].
const HORIZON_WINDOW_S: f64 = 1.0;

/// Largest median |weighted residual| of a window that still counts as
/// "at noise level": 2 x 0.6745, the median |r| of unit Gaussian noise doubled
/// (a median ignores isolated drop-outs, which a robust loss handles anyway).
const HORIZON_MEDIAN_ABS: f64 = 2.0 * 0.6745;

/// How far (seconds from each run's start, the least over runs) the setup's
/// current values predict every channel at noise level: the start of the
/// first of the consecutive windows of [`HORIZON_WINDOW_S`] whose median
/// |weighted residual| exceeds [`HORIZON_MEDIAN_ABS`]; infinite when none does.
/// Costs one plain simulation per run. `None` when the prediction fails.
pub fn prediction_horizon(model: &dyn Model, setup: &FitSetup, tol: &Tolerances) -> Option<f64> {
    let problem = DynamicProblem::new(model, setup, f64::INFINITY, *tol);
    let eval = problem.evaluate(&problem.start(), false).ok()?;
    let mut horizon = f64::INFINITY;
    let mut row = 0;
    for run in &setup.runs {
        let n = run.time_s.len();
        let dt = (run.time_s[n - 1] - run.time_s[0]) / (n - 1).max(1) as f64;
        let width = ((HORIZON_WINDOW_S / dt).round() as usize).clamp(1, n);
        for _ in &run.channels {
            let r = &eval.residuals.as_slice()[row..row + n];
            row += n;
            let mut buf = vec![0.0; width];
            // Non-overlapping windows: a tenth of the cost of sliding ones and
            // a resolution of one window, all the horizon needs.
            for (w, chunk) in r.chunks_exact(width).enumerate() {
                for (b, v) in buf.iter_mut().zip(chunk) {
                    *b = v.abs();
                }
                if median_in_place(&mut buf) > HORIZON_MEDIAN_ABS {
                    horizon = horizon.min(run.time_s[w * width] - run.time_s[0]);
                    break;
                }
            }
        }
    }
    Some(horizon)
}

/// Model predictions of every channel of every run (run, channel, sample) for
/// a setup holding the values to predict with (e.g. [`DynamicFit::solved`]),
/// with offsets and latencies applied exactly as in the fit.
pub fn predictions(
    model: &dyn Model,
    setup: &FitSetup,
    tol: &Tolerances,
) -> Result<Vec<Vec<Vec<f64>>>, EvalFailure> {
    let problem = DynamicProblem::new(model, setup, f64::INFINITY, *tol);
    let eval = problem.evaluate(&problem.start(), false)?;
    let mut row = 0;
    Ok(setup
        .runs
        .iter()
        .map(|run| {
            run.channels
                .iter()
                .map(|ch| {
                    let out: Vec<f64> = ch
                        .values
                        .iter()
                        .enumerate()
                        .map(|(k, y)| y - eval.residuals[row + k] * ch.sigma)
                        .collect();
                    row += ch.values.len();
                    out
                })
                .collect()
        })
        .collect())
}
