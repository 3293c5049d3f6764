//! Bounded Levenberg–Marquardt as an argmin [`Solver`].
//!
//! The unconstrained core is MINPACK `lmder` (Moré 1978): a trust-region
//! Gauss–Newton method with Moré's scaling `D = diag(max_k ||J_j||)` (the square
//! root of `diag(J^T J)`, never decreasing), the damping parameter found by
//! `lmpar` on the pivoted QR factor of `J`, and MINPACK's trust-radius update and
//! `ftol`/`xtol`/`gtol` tests.
//!
//! Bounds use the projected Levenberg–Marquardt step of Kanzow, Yamashita &
//! Fukushima (2004, J. Comput. Appl. Math. 172, 375–397): the trial point is the
//! projection `P(x + d)` of the LM step onto the box, with the step computed on the
//! free variables only. A variable is held (left out of the step) when it sits on
//! a bound and the gradient of the cost pushes it outwards, the binding-set rule of
//! Bertsekas' projected Newton method (1982, SIAM J. Control Optim. 20, 221–246).
//! The predicted reduction is that of the projected step, so the trust-region
//! ratio stays honest when the projection clips a step.
//!
//! One argmin iteration is one MINPACK outer iteration: one Jacobian, one QR, and
//! as many trial steps as it takes to get one accepted (or to stop). A failed
//! evaluation is a rejected trial: the radius shrinks tenfold and the damping
//! grows tenfold; the failure is counted and its reason recorded.

use argmin::core::{
    Error, Executor, IterState, KvValue, Problem, Solver, State, TerminationReason, KV,
};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::analysis::{analyze, Uncertainty};
use super::linalg::{compress_jacobian, lmpar, qr_pivot};
use super::{
    BoundSide, Bounds, EvalFailure, Evaluation, FailedEvaluation, FitError, Jacobian,
    LeastSquaresProblem, LmOptions, Termination,
};
use argmin::core::observers::{ObserverMode, Observers};
use step::{scaled_gradient_norm, Factor};

mod step;

/// argmin state of the solver: parameters (`P`) and cost (`F` = robust cost
/// `1/2 sum rho(r_i^2)`, equal to `chi_square / 2` without a robust loss).
pub type LmState = IterState<DVector<f64>, (), (), (), (), f64>;

const EPSMCH: f64 = f64::EPSILON;

/// Residual count above which the Jacobian is row-compressed before its QR.
const COMPRESS_MIN_ROWS: usize = 4096;

/// The bounded Levenberg–Marquardt solver. Built by [`fit`] from a start point
/// whose evaluation succeeded; usable directly with an argmin `Executor`.
#[derive(Debug, Clone)]
pub struct BoundedLm {
    options: LmOptions,
    bounds: Bounds,
    m: usize,
    x: DVector<f64>,
    residuals: DVector<f64>,
    jacobian: Option<Jacobian>,
    /// The weighted system of `jacobian` and `residuals` (see [`weighted_system`]),
    /// kept until they change: the uncertainty analysis at the solution needs it too.
    reduced: Option<WeightedSystem>,
    /// sqrt(sum rho(r^2)) at x (MINPACK `fnorm`).
    fnorm: f64,
    diag: DVector<f64>,
    delta: f64,
    par: f64,
    xnorm: f64,
    first: bool,
    evaluations: usize,
    jacobian_evaluations: usize,
    consecutive_failures: usize,
    failures: Vec<FailedEvaluation>,
    termination: Option<Termination>,
    /// Chi-square after each of the last [`STALL_ITERATIONS`] + 1 iterations.
    recent_costs: std::collections::VecDeque<f64>,
}

/// Check an evaluation's sizes and finiteness; a non-finite value is a failure.
fn check_evaluation(
    e: Evaluation,
    m: usize,
    n: usize,
    want_jacobian: bool,
) -> Result<Evaluation, String> {
    if e.residuals.len() != m {
        return Err(format!(
            "problem returned {} residuals, expected {m}",
            e.residuals.len()
        ));
    }
    if let Some(i) = e.residuals.iter().position(|v| !v.is_finite()) {
        return Err(format!("residual {i} is not finite"));
    }
    match &e.jacobian {
        Some(j) => {
            if let Some(problem) = j.shape_error(m, n) {
                return Err(problem);
            }
            if !j.is_finite() {
                return Err("Jacobian has a non-finite entry".into());
            }
        }
        None if want_jacobian => return Err("problem returned no Jacobian".into()),
        None => {}
    }
    Ok(e)
}

/// The least-squares system `[W J | W r]` of a Jacobian and its residuals, `W`
/// the robust loss's IRLS weights sqrt(rho'(r^2)) (Triggs et al. 2000; Ceres'
/// Corrector: for Huber and Cauchy rho'' <= 0, so the correction reduces to this
/// scaling), reduced to an equivalent short one when tall. Long records give
/// 10^4-10^5 residuals on ~20 columns; they are compressed block by block in
/// parallel ([`compress_jacobian`]) to a system with the same Gram matrix `J^T W^2 J`,
/// `J^T W^2 r` and column norms. Everything the step and the uncertainty analysis
/// need is a Gram-matrix quantity of a column subset (gradient, column norms, R
/// and the first entries of Q^T r of the free columns), so the reduced system
/// serves for all of them.
fn weighted_system(
    jac: &Jacobian,
    residuals: &DVector<f64>,
    loss: super::RobustLoss,
) -> WeightedSystem {
    let (m, n) = (jac.nrows(), jac.ncols());
    let robust = !matches!(loss, super::RobustLoss::Squared);
    let w: DVector<f64> = residuals.map(|r| loss.rho(r * r).1.sqrt());
    let rt = residuals.component_mul(&w);
    let rt_norm = rt.norm();
    let (a, b) = if m > 8 * n + COMPRESS_MIN_ROWS {
        compress_jacobian(jac, &rt, robust.then_some(w.as_slice()))
    } else if robust {
        let mut a = jac.to_dense();
        for mut col in a.column_iter_mut() {
            col.component_mul_assign(&w);
        }
        (a, rt)
    } else {
        (jac.to_dense(), rt)
    };
    WeightedSystem { a, b, rt_norm }
}

/// `[W J | W r]`, possibly row-reduced (see [`weighted_system`]).
#[derive(Debug, Clone)]
struct WeightedSystem {
    /// `W J` or a shorter matrix with the same Gram matrix.
    a: DMatrix<f64>,
    /// `W r` or its image under the same reduction.
    b: DVector<f64>,
    /// `|W r|` of the full system.
    rt_norm: f64,
}

/// Largest rise of chi-square a trial may show and still be taken for the
/// solution when its relative offset meets the tolerance (see its use): a
/// hundredth of the Delta chi^2 = 1 that separates statistically different fits.
const NOISE_CHI_SQUARE: f64 = 0.01;

/// The stall test (see [`Termination::Stalled`]): over this many iterations
/// the cost must fall by at least [`STALL_CHI_SQUARE`] (x s^2, chi-square units
/// of noise-weighted residuals) ...
const STALL_ITERATIONS: usize = 10;
const STALL_CHI_SQUARE: f64 = 0.01;
/// ... unless the Gauss-Newton step promises more than this (x s^2): a
/// decrease of 0.25 in chi-square is a step of half a standard error.
const STALL_PROMISE_CHI_SQUARE: f64 = 0.25;

/// Bates & Watts' relative offset test: the Gauss-Newton decrease |Q1^T r|^2
/// (`qtf_n`: the first entries of Q^T r of the free columns) per parameter
/// against the residual variance |Q2^T r|^2 / (m - n), capped at 1, the variance
/// noise-weighted residuals have at an adequate fit: far from the optimum s^2 is
/// large and must not loosen the test. True when the offset is within `tol`.
fn offset_within(qtf_n: &[f64], rt_norm: f64, m: usize, tol: f64) -> bool {
    let (q1, s2) = gauss_newton_promise(qtf_n, rt_norm, m);
    q1 / qtf_n.len() as f64 <= tol * tol * s2
}

/// The Gauss-Newton decrease |Q1^T r|^2 and the residual variance s^2 of
/// [`offset_within`] (capped at 1).
fn gauss_newton_promise(qtf_n: &[f64], rt_norm: f64, m: usize) -> (f64, f64) {
    let nf = qtf_n.len();
    let q1: f64 = qtf_n.iter().map(|v| v * v).sum();
    let q2 = (rt_norm * rt_norm - q1).max(0.0);
    let dof = m.saturating_sub(nf).max(1) as f64;
    (q1, (q2 / dof).min(1.0))
}

impl BoundedLm {
    /// Variables not pinned at a bound by a gradient pointing out of the box.
    fn free_set(&self, x: &DVector<f64>, grad: &DVector<f64>) -> Vec<usize> {
        (0..x.len())
            .filter(|&j| {
                let lo = x[j] <= self.bounds.lower[j] && grad[j] > 0.0;
                let hi = x[j] >= self.bounds.upper[j] && grad[j] < 0.0;
                !(lo || hi)
            })
            .collect()
    }

    /// The weighted system at `x` (evaluated as `e`) if its relative offset is
    /// within `tol`.
    fn converged_system(
        &self,
        x: &DVector<f64>,
        e: &Evaluation,
        tol: f64,
    ) -> Option<WeightedSystem> {
        let system = weighted_system(e.jacobian.as_ref()?, &e.residuals, self.options.loss);
        let free = self.free_set(x, &system.a.tr_mul(&system.b));
        if free.is_empty() {
            return None;
        }
        let mut qtf = system.b.clone();
        qr_pivot(system.a.select_columns(&free), &mut qtf);
        offset_within(&qtf.as_slice()[..free.len()], system.rt_norm, self.m, tol).then_some(system)
    }

    /// [`Termination::Stalled`] after an accepted step, given the Gauss-Newton
    /// promise `(q1, s^2)` of the point the step left. Integrated costs only:
    /// elsewhere the tolerances end the fit.
    fn stall_test(&mut self, (q1, s2): (f64, f64)) -> Option<Termination> {
        self.options.relative_offset_tol?;
        self.recent_costs.push_back(self.fnorm * self.fnorm);
        if self.recent_costs.len() <= STALL_ITERATIONS {
            return None;
        }
        self.recent_costs.pop_front();
        let gained = self.recent_costs.front()? - self.recent_costs.back()?;
        (gained < STALL_CHI_SQUARE * s2 && q1 <= STALL_PROMISE_CHI_SQUARE * s2)
            .then_some(Termination::Stalled)
    }

    fn robust_fnorm(&self, r: &DVector<f64>) -> f64 {
        r.iter()
            .map(|v| self.options.loss.rho(v * v).0)
            .sum::<f64>()
            .sqrt()
    }

    fn evaluate<O: LeastSquaresProblem>(
        &mut self,
        problem: &mut Problem<O>,
        p: &DVector<f64>,
        want_jacobian: bool,
    ) -> Result<Evaluation, String> {
        self.evaluations += 1;
        if want_jacobian {
            self.jacobian_evaluations += 1;
        }
        let n = self.x.len();
        let out: Result<Result<Evaluation, EvalFailure>, Error> =
            problem.problem("evaluations", |o| Ok(o.evaluate(p, want_jacobian)));
        let checked = match out {
            Ok(Ok(e)) => check_evaluation(e, self.m, n, want_jacobian),
            Ok(Err(f)) => Err(f.reason),
            Err(e) => Err(e.to_string()),
        };
        match &checked {
            Ok(_) => self.consecutive_failures = 0,
            Err(reason) => {
                self.consecutive_failures += 1;
                self.failures.push(FailedEvaluation {
                    evaluation: self.evaluations,
                    reason: reason.clone(),
                });
            }
        }
        checked
    }

    fn kv(&self) -> KV {
        let mut kv = KV::new();
        kv.insert("lambda", KvValue::Float(self.par));
        kv.insert("delta", KvValue::Float(self.delta));
        kv.insert("evaluations", KvValue::Uint(self.evaluations as u64));
        kv.insert("failures", KvValue::Uint(self.failures.len() as u64));
        kv
    }

    fn finish(&mut self, state: LmState, t: Termination) -> LmState {
        self.termination = Some(t);
        let reason = if t.was_successful() {
            TerminationReason::SolverConverged
        } else {
            TerminationReason::SolverExit(t.text().to_string())
        };
        state.terminate_with(reason)
    }
}

impl<O: LeastSquaresProblem> Solver<O, LmState> for BoundedLm {
    fn name(&self) -> &str {
        "bounded Levenberg-Marquardt"
    }

    fn init(
        &mut self,
        _problem: &mut Problem<O>,
        state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        let cost = 0.5 * self.fnorm * self.fnorm;
        Ok((state.param(self.x.clone()).cost(cost), Some(self.kv())))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<O>,
        state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        let n = self.x.len();
        if !self.ensure_jacobian(problem) {
            let st = self.finish(state, Termination::TooManyFailures);
            return Ok((st, Some(self.kv())));
        }
        let Some(jac) = self.jacobian.as_ref() else {
            unreachable!("Jacobian ensured above")
        };

        let WeightedSystem {
            a: wj,
            b: wr,
            rt_norm: rtnorm,
        } = self
            .reduced
            .get_or_insert_with(|| weighted_system(jac, &self.residuals, self.options.loss))
            .clone();
        // A Jacobian whose Gram matrix overflows (entries near 1e154) gives
        // a reduced system with infinities or NaNs; every test below would
        // read it as a zero gradient and call the fit converged.
        if !(wj.iter().all(|v| v.is_finite()) && wr.iter().all(|v| v.is_finite())) {
            let st = self.finish(state, Termination::NonFiniteSystem);
            return Ok((st, Some(self.kv())));
        }
        let free = self.free_set(&self.x, &wj.tr_mul(&wr));
        if free.is_empty() {
            let st = self.finish(state, Termination::Gtol);
            return Ok((st, Some(self.kv())));
        }
        let nf = free.len();
        if self.first {
            for j in 0..n {
                let norm = wj.column(j).norm();
                self.diag[j] = if norm == 0.0 { 1.0 } else { norm };
            }
        }
        let a = if nf == n {
            wj
        } else {
            wj.select_columns(&free)
        };
        let mut qtf = wr;
        let qr = qr_pivot(a, &mut qtf);
        let perm = qr.perm;
        let acnorm = qr.col_norms;
        let mut r = qr.r;
        let qtf_n: Vec<f64> = qtf.as_slice()[..nf].to_vec();

        if self.first {
            self.xnorm = self.x.component_mul(&self.diag).norm();
            self.delta = self.options.initial_step_factor * self.xnorm;
            if self.delta == 0.0 {
                self.delta = self.options.initial_step_factor;
            }
        }

        let gnorm = scaled_gradient_norm(&r, &perm, &acnorm, &qtf_n, rtnorm);
        if gnorm <= self.options.gtol {
            let st = self.finish(state, Termination::Gtol);
            return Ok((st, Some(self.kv())));
        }
        if let Some(tol) = self.options.relative_offset_tol {
            if offset_within(&qtf_n, rtnorm, self.m, tol) {
                let st = self.finish(state, Termination::RelativeOffset);
                return Ok((st, Some(self.kv())));
            }
        }
        for (k, &j) in free.iter().enumerate() {
            self.diag[j] = self.diag[j].max(acnorm[k]);
        }
        let factor = Factor {
            free: &free,
            diag_free: DVector::from_iterator(nf, free.iter().map(|&j| self.diag[j])),
            perm: &perm,
            qtf_n: &qtf_n,
        };
        let termination = self
            .trial_steps(problem, &factor, &mut r, gnorm)
            .or_else(|| self.stall_test(gauss_newton_promise(&qtf_n, rtnorm, self.m)));

        let cost = 0.5 * self.fnorm * self.fnorm;
        let mut state = state.param(self.x.clone()).cost(cost);
        if let Some(t) = termination {
            state = self.finish(state, t);
        }
        Ok((state, Some(self.kv())))
    }
}

/// Outcome of a fit. Not converging is an outcome (see `termination`), not an error.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct FitResult {
    /// Best parameters, in the problem's units.
    pub parameters: Vec<f64>,
    /// `chi_square / 2` (dimensionless).
    pub cost: f64,
    /// `sum r_i^2` of the weighted residuals at `parameters`.
    pub chi_square: f64,
    /// The minimised objective `1/2 sum rho(r_i^2)`; equals `cost` without a robust loss.
    pub robust_cost: f64,
    /// The objective at the start (projected onto the bounds): a descent never
    /// ends above it, so a fit started where a nested model's solution is
    /// reproduced can be held to that model's objective (the climb's nesting
    /// invariant).
    #[serde(skip)]
    pub initial_robust_cost: f64,
    /// Outer iterations (Jacobians used for a step).
    pub iterations: u64,
    /// Residual evaluations, failed ones included.
    pub evaluations: usize,
    /// Evaluations that asked for the Jacobian.
    pub jacobian_evaluations: usize,
    /// Every failed evaluation with its reason.
    pub failed_evaluations: Vec<FailedEvaluation>,
    /// Why the solver stopped.
    pub termination: Termination,
    /// `termination.was_successful()`.
    pub converged: bool,
    /// For each parameter, the bound it sits on at the solution (held fixed for the
    /// uncertainty analysis), if any.
    pub at_bound: Vec<Option<BoundSide>>,
    /// Residuals with `|r| >` the robust loss scale at the solution (0 without a
    /// robust loss).
    pub downweighted: usize,
    /// Covariance, standard errors, correlations, conditioning and identifiability
    /// at the solution; `None` when there are no degrees of freedom left or the
    /// Jacobian at the solution could not be computed (`jacobian_failure`).
    pub uncertainty: Option<Uncertainty>,
    /// Weighted residuals at the solution.
    #[serde(skip)]
    pub residuals: DVector<f64>,
    /// Jacobian at the solution; `None` when its evaluation failed.
    #[serde(skip)]
    pub jacobian: Option<Jacobian>,
    /// Why the Jacobian at the solution could not be computed (the fit is
    /// then an estimate without uncertainty), when it could not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jacobian_failure: Option<String>,
}

/// Fit without observers. See [`fit_with_observers`].
pub fn fit<P: LeastSquaresProblem>(
    problem: &P,
    start: &DVector<f64>,
    bounds: &Bounds,
    options: &LmOptions,
) -> Result<FitResult, FitError> {
    fit_with_observers(problem, start, bounds, options, Observers::new())
}

/// Minimise `1/2 sum rho(r_i(p)^2)` subject to `bounds`, starting from `start`
/// (projected onto the box first). `observers` (progress bar, cost history, any
/// argmin observer) are called after every outer iteration.
pub fn fit_with_observers<P: LeastSquaresProblem>(
    problem: &P,
    start: &DVector<f64>,
    bounds: &Bounds,
    options: &LmOptions,
    observers: Observers<LmState>,
) -> Result<FitResult, FitError> {
    options.validate()?;
    let n = problem.n_params();
    let m = problem.n_residuals();
    if start.len() != n || bounds.len() != n {
        return Err(FitError::Dimension(format!(
            "problem has {n} parameters, start has {}, bounds have {}",
            start.len(),
            bounds.len()
        )));
    }
    if m < n {
        return Err(FitError::Dimension(format!(
            "{m} residuals for {n} parameters"
        )));
    }
    if let Some(j) = start.iter().position(|v| !v.is_finite()) {
        return Err(FitError::NonFiniteStart(j));
    }
    let mut x0 = start.clone();
    bounds.project(&mut x0);
    let e0 = problem
        .evaluate(&x0, true)
        .map_err(|f| FitError::InitialEvaluation(f.reason))
        .and_then(|e| check_evaluation(e, m, n, true).map_err(FitError::InitialEvaluation))?;

    let mut solver = BoundedLm {
        options: options.clone(),
        bounds: bounds.clone(),
        m,
        x: x0,
        residuals: e0.residuals,
        jacobian: e0.jacobian,
        reduced: None,
        fnorm: 0.0,
        diag: DVector::from_element(n, 1.0),
        delta: 0.0,
        par: 0.0,
        xnorm: 0.0,
        first: true,
        evaluations: 1,
        jacobian_evaluations: 1,
        consecutive_failures: 0,
        recent_costs: std::collections::VecDeque::new(),
        failures: Vec::new(),
        termination: None,
    };
    solver.fnorm = solver.robust_fnorm(&solver.residuals);
    let initial_robust_cost = 0.5 * solver.fnorm * solver.fnorm;

    let mut exec = Executor::new(problem, solver)
        .configure(|s| s.max_iters(options.max_iterations))
        .timer(false);
    if let Some(deadline) = options.deadline {
        // argmin reads its timer after every iteration.
        exec = exec.timeout(deadline.saturating_duration_since(std::time::Instant::now()));
    }
    if !observers.is_empty() {
        exec = exec.add_observer(observers, ObserverMode::Always);
    }
    let res = exec.run().map_err(|e| FitError::Framework(e.to_string()))?;
    let iterations = res.state.get_iter();
    let argmin_reason = res.state.get_termination_reason().cloned();
    let mut solver = res.solver;
    let termination = match (solver.termination, argmin_reason) {
        (Some(t), _) => t,
        (None, Some(TerminationReason::MaxItersReached)) => Termination::MaxIterations,
        (None, Some(TerminationReason::Timeout)) => Termination::Deadline,
        (None, _) => Termination::Interrupted,
    };

    // The Jacobian at the solution serves only the uncertainty analysis: when
    // it cannot be computed, the estimate stands (the solver's stopping test
    // was met without it) and comes back without uncertainty, the reason kept.
    let mut jacobian_failure = None;
    let jacobian = match solver.jacobian.take() {
        Some(j) => Some(j),
        None => {
            solver.reduced = None;
            // Non-speculative mode: the last accepted point has no Jacobian yet.
            solver.evaluations += 1;
            solver.jacobian_evaluations += 1;
            match problem
                .evaluate(&solver.x, true)
                .map_err(|f| f.reason)
                .and_then(|e| check_evaluation(e, m, n, true))
            {
                Ok(e) => Some(e.jacobian.unwrap_or_else(|| DMatrix::zeros(m, n).into())),
                Err(reason) => {
                    solver.failures.push(FailedEvaluation {
                        evaluation: solver.evaluations,
                        reason: reason.clone(),
                    });
                    jacobian_failure = Some(reason);
                    None
                }
            }
        }
    };
    let chi_square = solver.residuals.norm_squared();
    let at_bound: Vec<Option<BoundSide>> =
        (0..n).map(|j| bounds.at_bound(j, solver.x[j])).collect();
    let downweighted = solver
        .residuals
        .iter()
        .filter(|r| options.loss.is_downweighted(**r))
        .count();
    let uncertainty = match &jacobian {
        Some(jacobian) if options.analyze => {
            let reduced = solver
                .reduced
                .take()
                .unwrap_or_else(|| weighted_system(jacobian, &solver.residuals, options.loss));
            analyze(&reduced.a, &solver.residuals, &solver.x, &at_bound, options)
        }
        _ => None,
    };
    Ok(FitResult {
        parameters: solver.x.iter().copied().collect(),
        cost: 0.5 * chi_square,
        chi_square,
        robust_cost: 0.5 * solver.fnorm * solver.fnorm,
        initial_robust_cost,
        iterations,
        evaluations: solver.evaluations,
        jacobian_evaluations: solver.jacobian_evaluations,
        failed_evaluations: solver.failures,
        termination,
        converged: termination.was_successful(),
        at_bound,
        downweighted,
        uncertainty,
        residuals: solver.residuals,
        jacobian,
        jacobian_failure,
    })
}

#[cfg(test)]
mod tests;
