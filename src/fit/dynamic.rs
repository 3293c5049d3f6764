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

mod evaluate;
mod predict;
mod setup;

pub use predict::*;
pub use setup::*;

use super::{
    fit, Bounds, EvalFailure, Evaluation, FitError, FitResult, Jacobian, LeastSquaresProblem,
    LmOptions, RowBlock,
};
use crate::data::Channel;
use crate::model::Model;
use crate::signal::median_in_place;
use crate::sim::{simulate, SensitivitySpec, Tolerances};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::Serialize;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Column layout of the decision vector.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Layout {
    /// Free physical parameters come first, in this order (model indices).
    pub free: Vec<usize>,
    /// Then the estimated latencies: (index into `FitSetup::latency`, column).
    pub latency: Vec<(usize, usize)>,
    /// Then the marker offset's column, when it is estimated.
    pub marker: Option<usize>,
    /// Then per bob of [`FitSetup::bobs`]: its estimated own parameters
    /// (index into `BobSet::params`, column), then its marker's column.
    pub bobs: Vec<BobColumns>,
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
    /// Its camera scale's column, when estimated.
    pub scale: Option<usize>,
}

/// A bob's columns in the decision vector.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct BobColumns {
    /// Its estimated own parameters: (index into `BobSet::params`, column).
    pub params: Vec<(usize, usize)>,
    /// Its marker offset's column, when estimated.
    pub marker: Option<usize>,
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
        let bobs = setup
            .bobs
            .iter()
            .flat_map(|set| &set.bobs)
            .map(|bob| {
                let mut params = vec![];
                for (j, &free) in bob.free.iter().enumerate() {
                    if free {
                        params.push((j, n));
                        n += 1;
                    }
                }
                let marker = bob.marker.as_ref().filter(|m| m.free).map(|_| {
                    n += 1;
                    n - 1
                });
                BobColumns { params, marker }
            })
            .collect();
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
                let scale = run.scale.as_ref().filter(|s| s.free).map(|_| {
                    n += 1;
                    n - 1
                });
                RunBlock {
                    initial,
                    offsets,
                    scale,
                }
            })
            .collect();
        Self {
            free: setup.free.clone(),
            latency,
            marker,
            bobs,
            runs,
            n,
        }
    }
}

/// The bobs' own values and the runs' camera scales of a solution.
pub struct SolutionTerms {
    /// Per bob: its own parameter values and marker offset.
    pub bobs: Vec<(Vec<f64>, Option<f64>)>,
    /// Per run: its camera scale (1 without one).
    pub scales: Vec<f64>,
}

impl SolutionTerms {
    /// Put them into `setup` as its current values.
    pub fn apply(self, setup: &mut FitSetup) {
        if let Some(set) = setup.bobs.as_mut() {
            for (bob, (values, marker)) in set.bobs.iter_mut().zip(self.bobs) {
                bob.values = values;
                if let (Some(m), Some(a)) = (bob.marker.as_mut(), marker) {
                    m.value = a;
                }
            }
        }
        for (run, s) in setup.runs.iter_mut().zip(self.scales) {
            if let Some(scale) = run.scale.as_mut() {
                scale.value = s;
            }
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
        let n_residuals = run_rows.iter().sum::<usize>() + setup.n_prior_rows();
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
        for (bob, cols) in self.bob_terms().zip(&self.layout.bobs) {
            for &(j, c) in &cols.params {
                v[c] = bob.values[j];
            }
            if let (Some(c), Some(m)) = (cols.marker, &bob.marker) {
                v[c] = m.value;
            }
        }
        for (run, block) in self.setup.runs.iter().zip(&self.layout.runs) {
            for &(i, c) in &block.initial {
                v[c] = run.initial[i];
            }
            if let (Some(c), Some(s)) = (block.scale, &run.scale) {
                v[c] = s.value;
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
        for (bob, cols) in self.bob_terms().zip(&self.layout.bobs) {
            for &(j, c) in &cols.params {
                lower[c] = bob.lower[j];
                upper[c] = bob.upper[j];
            }
            if let (Some(c), Some(m)) = (cols.marker, &bob.marker) {
                lower[c] = m.lower;
                upper[c] = m.upper;
            }
        }
        for block in &self.layout.runs {
            if let Some(c) = block.scale {
                lower[c] = 1.0 - MAX_SCALE_ERROR;
                upper[c] = 1.0 + MAX_SCALE_ERROR;
            }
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

    /// The bobs of the setup (none without [`FitSetup::bobs`]).
    fn bob_terms(&self) -> impl Iterator<Item = &BobTerms> {
        self.setup.bobs.iter().flat_map(|set| &set.bobs)
    }

    /// Each bob's own parameter values and marker offset from a decision vector.
    pub fn bob_values(&self, v: &DVector<f64>) -> Vec<(Vec<f64>, Option<f64>)> {
        self.bob_terms()
            .zip(&self.layout.bobs)
            .map(|(bob, cols)| {
                let mut values = bob.values.clone();
                for &(j, c) in &cols.params {
                    values[j] = v[c];
                }
                let marker = match (cols.marker, &bob.marker) {
                    (Some(c), _) => Some(v[c]),
                    (None, m) => m.as_ref().map(|m| m.value),
                };
                (values, marker)
            })
            .collect()
    }

    /// Each run's camera scale from a decision vector (1 when it has none).
    pub fn scales(&self, v: &DVector<f64>) -> Vec<f64> {
        self.setup
            .runs
            .iter()
            .zip(&self.layout.runs)
            .map(|(run, block)| match (block.scale, &run.scale) {
                (Some(c), _) => v[c],
                (None, Some(s)) => s.value,
                (None, None) => 1.0,
            })
            .collect()
    }

    /// The bobs' values and the runs' scales of a decision vector.
    pub fn solution_terms(&self, v: &DVector<f64>) -> SolutionTerms {
        SolutionTerms {
            bobs: self.bob_values(v),
            scales: self.scales(v),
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
        let scales = self.scales(v);
        // Each bob's parameter vector: the shared values with its own put in.
        let bob_values = self.bob_values(v);
        let bob_params: Vec<Vec<f64>> = bob_values
            .iter()
            .map(|(values, _)| {
                let mut q = p.clone();
                for (&j, &val) in self.setup.bobs.iter().flat_map(|s| &s.params).zip(values) {
                    q[j] = val;
                }
                q
            })
            .collect();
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
                    let bob = self.setup.runs[ri].bob;
                    let run_p = bob.map_or(&p, |b| &bob_params[b]);
                    let run_marker = bob.and_then(|b| bob_values[b].1).unwrap_or(marker);
                    let outcome = self
                        .evaluate_run(
                            ri,
                            run_p,
                            &x0s[ri],
                            &offs[ri],
                            (&delays, run_marker, scales[ri]),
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

        let prior_row0 = m - self.setup.n_prior_rows();
        for (k, prior) in self.setup.priors.iter().enumerate() {
            residuals[prior_row0 + k] = prior.residual(&p);
        }
        let scale_row0 = prior_row0 + self.setup.priors.len();
        for (k, (ri, s)) in self.setup.scale_priors().enumerate() {
            residuals[scale_row0 + k] = (scales[ri] - 1.0) / s.sd;
        }
        let jacobian = want_jacobian.then(|| {
            if self.setup.n_prior_rows() > 0 {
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
    #[serde(serialize_with = "crate::fit::termination_as_text")]
    #[schemars(with = "String")]
    pub termination: crate::fit::Termination,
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
    /// The starts tried, when the fit was checked against the first cycle
    /// (camera runs; `fit::identify` fills it).
    pub multistart: Option<MultiStart>,
}

/// One start of a checked fit.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct StartTried {
    /// Where it started.
    pub label: String,
    /// k at the start [N/m].
    pub k_start: f64,
    /// k at its solution [N/m].
    pub k: f64,
    /// Objective at its solution.
    pub objective: f64,
    /// Reduced chi-square of its last stage.
    pub reduced_chi_square: f64,
    /// RMS of the weighted residuals over the first swing cycle.
    pub first_cycle_rms: f64,
    /// RMS of the weighted residuals over the whole records.
    pub record_rms: f64,
    /// Whether its last stage converged.
    pub converged: bool,
    /// Why it could not be fitted, when it could not.
    pub failed: Option<String>,
    /// Whether it reached the chosen solution (objective and k).
    pub agrees: bool,
    /// Whether it is the fit kept.
    pub chosen: bool,
}

/// The multi-start table of a checked fit.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct MultiStart {
    /// Length of the first swing cycle checked [s].
    pub first_cycle_s: f64,
    /// Whether the fit from the first start followed the first cycle (no restarts then).
    pub first_cycle_followed: bool,
    /// Starts that reached the chosen solution.
    pub agreed: usize,
    /// Every start tried, the first one first.
    pub starts: Vec<StartTried>,
}

/// Whether asking for the Jacobian with every trial evaluation pays for
/// `model`: it saves the second simulation of an accepted step and wastes the
/// sensitivities of a rejected one, so it pays while rejections are rare and
/// sensitivities cheap. On the planar models (4 states) both hold (the bench's
/// truth fit: 14 trials, none rejected; sensitivities 3.6 plain simulations).
/// The hinged bob (6 states) needs a sixth state's columns and rows, its
/// sensitivities cost 5.7 plain simulations, and its bench fit rejects 35 of
/// 138 trials: asking afterwards gives the same iterates (the trial's
/// residuals do not depend on whether sensitivities ride along) for about 30 %
/// less time.
fn speculation_pays(model: &dyn Model) -> bool {
    model.n_states() <= 4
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
        let mut lm = lm;
        lm.speculative_jacobian &= speculation_pays(model);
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
            termination: result.termination,
        });
        let solution = DVector::from_column_slice(&result.parameters);
        let (p, x0s, offs) = problem.unpack(&solution);
        let delays = problem.latencies(&solution);
        let marker = problem.marker(&solution);
        let layout = problem.layout().clone();
        let terms = problem.solution_terms(&solution);
        drop(problem);
        current.params = p.clone();
        terms.apply(&mut current);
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
                multistart: None,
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
