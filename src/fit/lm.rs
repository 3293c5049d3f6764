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

/// Bates & Watts' relative offset test: the Gauss-Newton decrease |Q1^T r|^2
/// (`qtf_n`: the first entries of Q^T r of the free columns) per parameter
/// against the residual variance |Q2^T r|^2 / (m - n), capped at 1, the variance
/// noise-weighted residuals have at an adequate fit: far from the optimum s^2 is
/// large and must not loosen the test. True when the offset is within `tol`.
fn offset_within(qtf_n: &[f64], rt_norm: f64, m: usize, tol: f64) -> bool {
    let nf = qtf_n.len();
    let q1: f64 = qtf_n.iter().map(|v| v * v).sum();
    let q2 = (rt_norm * rt_norm - q1).max(0.0);
    let dof = m.saturating_sub(nf).max(1) as f64;
    q1 / nf as f64 <= tol * tol * (q2 / dof).min(1.0)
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
        let m = self.m;
        if self.jacobian.is_none() {
            let x = self.x.clone();
            match self.evaluate(problem, &x, true) {
                Ok(e) => {
                    self.residuals = e.residuals;
                    self.jacobian = e.jacobian;
                    self.reduced = None;
                }
                Err(_) => {
                    let st = self.finish(state, Termination::TooManyFailures);
                    return Ok((st, Some(self.kv())));
                }
            }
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

        // Scaled gradient norm: largest cosine between r~ and a free column.
        let mut gnorm: f64 = 0.0;
        if rtnorm != 0.0 {
            for jj in 0..nf {
                let l = perm[jj];
                if acnorm[l] != 0.0 {
                    let mut sum = 0.0;
                    for i in 0..=jj {
                        sum += r[(i, jj)] * (qtf_n[i] / rtnorm);
                    }
                    gnorm = gnorm.max((sum / acnorm[l]).abs());
                }
            }
        }
        if gnorm <= self.options.gtol {
            let st = self.finish(state, Termination::Gtol);
            return Ok((st, Some(self.kv())));
        }
        if let Some(tol) = self.options.relative_offset_tol {
            if offset_within(&qtf_n, rtnorm, m, tol) {
                let st = self.finish(state, Termination::RelativeOffset);
                return Ok((st, Some(self.kv())));
            }
        }
        for (k, &j) in free.iter().enumerate() {
            self.diag[j] = self.diag[j].max(acnorm[k]);
        }
        let diag_free = DVector::from_iterator(nf, free.iter().map(|&j| self.diag[j]));

        let mut step = DVector::zeros(nf);
        let mut d_free = DVector::zeros(nf);
        let mut termination = None;
        loop {
            self.par = lmpar(
                &mut r, &perm, &diag_free, &qtf_n, self.delta, self.par, &mut step,
            );
            // MINPACK's lmpar solves J s = r; the step is -s. Project onto the box.
            let mut trial = self.x.clone();
            for (k, &j) in free.iter().enumerate() {
                trial[j] -= step[k];
            }
            let unprojected = trial.clone();
            self.bounds.project(&mut trial);
            // Compared before and after projection: `(x - s) - x` differs from
            // `-s` by round-off, so the step itself cannot tell.
            let clipped = trial != unprojected;
            for (k, &j) in free.iter().enumerate() {
                d_free[k] = trial[j] - self.x[j];
            }
            let pnorm = d_free.component_mul(&diag_free).norm();
            if self.first {
                self.delta = self.delta.min(pnorm);
            }

            // wv = R P^T d: the model's change of the residual in Q coordinates.
            let mut wv = vec![0.0; nf];
            for (i, wvi) in wv.iter_mut().enumerate() {
                let mut s = 0.0;
                for jj in i..nf {
                    s += r[(i, jj)] * d_free[perm[jj]];
                }
                *wvi = s;
            }
            let f2 = self.fnorm * self.fnorm;
            let (prered, dirder) = if clipped {
                let qw: f64 = qtf_n.iter().zip(&wv).map(|(a, b)| a * b).sum();
                let ww: f64 = wv.iter().map(|v| v * v).sum();
                (-(2.0 * qw + ww) / f2, qw / f2)
            } else {
                let t1 = wv.iter().map(|v| v * v).sum::<f64>().sqrt() / self.fnorm;
                let t2 = self.par.sqrt() * pnorm / self.fnorm;
                (t1 * t1 + 2.0 * t2 * t2, -(t1 * t1 + t2 * t2))
            };
            // A step the model says cannot decrease the cost (projection onto the
            // box can turn a descent step into an ascent one) is rejected without
            // spending an evaluation on it, like a failed one: the radius shrinks.
            let (fnorm1, new_eval) = if prered > 0.0 {
                let want_j = self.options.speculative_jacobian;
                match self.evaluate(problem, &trial, want_j) {
                    Ok(e) => (self.robust_fnorm(&e.residuals), Some(e)),
                    Err(_) => (f64::INFINITY, None),
                }
            } else {
                (f64::INFINITY, None)
            };
            let actred = if 0.1 * fnorm1 < self.fnorm {
                1.0 - (fnorm1 / self.fnorm).powi(2)
            } else {
                -1.0
            };
            let ratio = if prered > 0.0 { actred / prered } else { 0.0 };

            if ratio <= 0.25 {
                let mut temp = if actred >= 0.0 {
                    0.5
                } else {
                    0.5 * dirder / (dirder + 0.5 * actred)
                };
                if prered <= 0.0 {
                    // Not evaluated (above): halve the radius, as for a poor step.
                    temp = 0.5;
                } else if 0.1 * fnorm1 >= self.fnorm || !temp.is_finite() || temp < 0.1 {
                    temp = 0.1;
                }
                self.delta = temp * self.delta.min(pnorm / 0.1);
                self.par /= temp;
            } else if self.par == 0.0 || ratio >= 0.75 {
                self.delta = pnorm / 0.5;
                self.par *= 0.5;
            }

            // A cost computed by an adaptive integrator is a step function at the
            // scale of its error (the step sequence changes with the parameters:
            // on the bench's 4-run fit at rtol 1e-9, 0.0045 confidence radii from
            // the optimum, every trial step, predicted to lower chi-square by 4e-4
            // down to 1e-5, raised it by 3e-3), so next to the optimum a step can
            // fail the ratio test for noise. A trial whose chi-square is within
            // NOISE_CHI_SQUARE of the current one (far below the Delta chi^2 = 1
            // of a confidence region) and whose own relative offset meets the
            // tolerance is the solution: accept it and stop.
            let at_noise = match (&new_eval, self.options.relative_offset_tol) {
                (Some(e), Some(tol)) if ratio < 1e-4 && fnorm1.is_finite() => {
                    let rise = fnorm1 * fnorm1 - self.fnorm * self.fnorm;
                    (rise <= NOISE_CHI_SQUARE)
                        .then(|| self.converged_system(&trial, e, tol))
                        .flatten()
                }
                _ => None,
            };
            let stop_at_noise = at_noise.is_some();
            let accepted = (ratio >= 1e-4 || stop_at_noise) && new_eval.is_some();
            if accepted {
                if let Some(e) = new_eval {
                    self.x = trial;
                    self.residuals = e.residuals;
                    self.jacobian = e.jacobian;
                    // The trial's weighted system when the noise rule built it.
                    self.reduced = at_noise;
                }
                self.fnorm = fnorm1;
                self.xnorm = self.x.component_mul(&self.diag).norm();
                self.first = false;
            }

            let o = &self.options;
            let ftol_hit = actred.abs() <= o.ftol && prered <= o.ftol && 0.5 * ratio <= 1.0;
            let xtol_hit = self.delta <= o.xtol * self.xnorm;
            if stop_at_noise {
                termination = Some(Termination::RelativeOffsetAtNoise);
            } else if xtol_hit && self.consecutive_failures > 0 {
                termination = Some(Termination::StuckAtFailure);
            } else if ftol_hit && xtol_hit {
                termination = Some(Termination::FtolAndXtol);
            } else if ftol_hit {
                termination = Some(Termination::Ftol);
            } else if xtol_hit {
                termination = Some(Termination::Xtol);
            } else if self.evaluations >= o.max_evaluations {
                termination = Some(Termination::MaxEvaluations);
            } else if self.consecutive_failures >= o.max_consecutive_failures {
                termination = Some(Termination::TooManyFailures);
            } else if actred.abs() <= EPSMCH && prered <= EPSMCH && 0.5 * ratio <= 1.0 {
                termination = Some(Termination::FtolMachine);
            } else if self.delta <= EPSMCH * self.xnorm {
                termination = Some(Termination::XtolMachine);
            } else if gnorm <= EPSMCH {
                termination = Some(Termination::GtolMachine);
            }
            if termination.is_some() || accepted {
                break;
            }
        }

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
    /// at the solution; `None` when there are no degrees of freedom left.
    pub uncertainty: Option<Uncertainty>,
    /// Weighted residuals at the solution.
    #[serde(skip)]
    pub residuals: DVector<f64>,
    /// Jacobian at the solution.
    #[serde(skip)]
    pub jacobian: Jacobian,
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
        failures: Vec::new(),
        termination: None,
    };
    solver.fnorm = solver.robust_fnorm(&solver.residuals);

    let mut exec = Executor::new(problem, solver)
        .configure(|s| s.max_iters(options.max_iterations))
        .timer(false);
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
        (None, _) => Termination::Interrupted,
    };

    let jacobian = match solver.jacobian.take() {
        Some(j) => j,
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
                Ok(e) => e.jacobian.unwrap_or_else(|| DMatrix::zeros(m, n).into()),
                Err(reason) => {
                    solver.failures.push(FailedEvaluation {
                        evaluation: solver.evaluations,
                        reason: reason.clone(),
                    });
                    return Err(FitError::InitialEvaluation(format!(
                        "Jacobian at the solution failed: {reason}"
                    )));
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
    let uncertainty = if options.analyze {
        let reduced = solver
            .reduced
            .take()
            .unwrap_or_else(|| weighted_system(&jacobian, &solver.residuals, options.loss));
        analyze(&reduced.a, &solver.residuals, &solver.x, &at_bound, options)
    } else {
        None
    };
    Ok(FitResult {
        parameters: solver.x.iter().copied().collect(),
        cost: 0.5 * chi_square,
        chi_square,
        robust_cost: 0.5 * solver.fnorm * solver.fnorm,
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
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::observe::CostHistory;
    use crate::fit::RobustLoss;
    use std::sync::Mutex;

    /// Rosenbrock as least squares; records every evaluated point.
    struct Rosen {
        seen: Mutex<Vec<DVector<f64>>>,
        fail_above: f64,
    }

    impl LeastSquaresProblem for Rosen {
        fn n_params(&self) -> usize {
            2
        }
        fn n_residuals(&self) -> usize {
            2
        }
        fn evaluate(&self, p: &DVector<f64>, want: bool) -> Result<Evaluation, EvalFailure> {
            self.seen.lock().unwrap().push(p.clone());
            if p.amax() > self.fail_above {
                return Err(EvalFailure::new(format!("blow-up at |p| = {}", p.amax())));
            }
            let r = DVector::from_vec(vec![10.0 * (p[1] - p[0] * p[0]), 1.0 - p[0]]);
            let j = DMatrix::from_row_slice(2, 2, &[-20.0 * p[0], 10.0, -1.0, 0.0]);
            Ok(Evaluation {
                residuals: r,
                jacobian: want.then(|| j.into()),
            })
        }
    }

    fn rosen(fail_above: f64) -> Rosen {
        Rosen {
            seen: Mutex::new(Vec::new()),
            fail_above,
        }
    }

    #[test]
    fn unbounded_rosenbrock_reaches_minimum() {
        let p = rosen(f64::INFINITY);
        let x0 = DVector::from_vec(vec![-1.2, 1.0]);
        let r = fit(&p, &x0, &Bounds::unbounded(2), &LmOptions::default()).unwrap();
        assert!(r.converged, "{:?}", r.termination);
        assert!((r.parameters[0] - 1.0).abs() < 1e-9 && (r.parameters[1] - 1.0).abs() < 1e-9);
        assert!(r.chi_square < 1e-20);
        assert_eq!(r.evaluations, p.seen.lock().unwrap().len());
    }

    #[test]
    fn bounds_hold_at_every_iterate_and_active_bound_is_reported() {
        let p = rosen(f64::INFINITY);
        let b = Bounds::new(vec![-2.0, -2.0], vec![0.5, 2.0]).unwrap();
        let x0 = DVector::from_vec(vec![-1.2, 1.0]);
        let r = fit(&p, &x0, &b, &LmOptions::default()).unwrap();
        for q in p.seen.lock().unwrap().iter() {
            assert!(q[0] >= -2.0 && q[0] <= 0.5 && q[1] >= -2.0 && q[1] <= 2.0);
        }
        // Constrained minimum: x1 = 0.5 on the bound, x2 = x1^2.
        assert!(r.converged, "{:?}", r.termination);
        assert_eq!(r.parameters[0], 0.5);
        assert!((r.parameters[1] - 0.25).abs() < 1e-9);
        assert_eq!(r.at_bound[0], Some(BoundSide::Upper));
        assert_eq!(r.at_bound[1], None);
        let u = r.uncertainty.unwrap();
        assert!(u.standard_errors[0].is_none());
    }

    #[test]
    fn failed_evaluations_are_rejected_steps_with_reasons() {
        // A huge initial trust region makes the first trials leave the region
        // where the problem can be evaluated.
        let p = rosen(3.0);
        let x0 = DVector::from_vec(vec![-1.2, 1.0]);
        let opts = LmOptions {
            initial_step_factor: 1e4,
            ..LmOptions::default()
        };
        let r = fit(&p, &x0, &Bounds::unbounded(2), &opts).unwrap();
        assert!(!r.failed_evaluations.is_empty());
        assert!(r.failed_evaluations[0].reason.contains("blow-up"));
        assert!(r.converged, "{:?}", r.termination);
        assert!((r.parameters[0] - 1.0).abs() < 1e-9);
        assert!(r.parameters.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn always_failing_trials_stop_with_a_failure_termination() {
        // Anything other than the start fails.
        struct OnlyStart;
        impl LeastSquaresProblem for OnlyStart {
            fn n_params(&self) -> usize {
                1
            }
            fn n_residuals(&self) -> usize {
                2
            }
            fn evaluate(&self, p: &DVector<f64>, want: bool) -> Result<Evaluation, EvalFailure> {
                if p[0] != 2.0 {
                    return Err(EvalFailure::new("integrator step size underflow"));
                }
                Ok(Evaluation {
                    residuals: DVector::from_vec(vec![p[0], p[0] - 1.0]),
                    jacobian: want.then(|| DMatrix::from_element(2, 1, 1.0).into()),
                })
            }
        }
        let r = fit(
            &OnlyStart,
            &DVector::from_vec(vec![2.0]),
            &Bounds::unbounded(1),
            &LmOptions::default(),
        )
        .unwrap();
        assert!(!r.converged);
        assert!(matches!(
            r.termination,
            Termination::TooManyFailures | Termination::StuckAtFailure
        ));
        assert_eq!(r.parameters, vec![2.0]);
        assert_eq!(r.failed_evaluations.len(), r.evaluations - 1);
    }

    /// Straight line y = a + b t with sigma = 1 and three gross outliers.
    struct Line {
        t: Vec<f64>,
        y: Vec<f64>,
    }
    impl LeastSquaresProblem for Line {
        fn n_params(&self) -> usize {
            2
        }
        fn n_residuals(&self) -> usize {
            self.t.len()
        }
        fn evaluate(&self, p: &DVector<f64>, want: bool) -> Result<Evaluation, EvalFailure> {
            let m = self.t.len();
            let r = DVector::from_fn(m, |i, _| p[0] + p[1] * self.t[i] - self.y[i]);
            let j = DMatrix::from_fn(m, 2, |i, c| if c == 0 { 1.0 } else { self.t[i] });
            Ok(Evaluation {
                residuals: r,
                jacobian: want.then(|| j.into()),
            })
        }
    }

    /// An exponential decay `y = A exp(-k t)` whose residuals carry a step
    /// function of the parameters, as an adaptive integrator's do: each moves by
    /// `eps u_i g(k)`, `g` a sawtooth of period 1e-9 in the rate and `u` the data's
    /// noise, so chi-square jumps by up to 2 eps sum u_i^2 = 2e-3 for a step of
    /// any length. The Jacobian is the smooth model's, as the sensitivities are
    /// the smooth problem's.
    struct JitteryDecay {
        t: Vec<f64>,
        y: Vec<f64>,
        u: Vec<f64>,
        /// Size of the jitter (1e-6; 0 for the smooth problem).
        eps: f64,
    }
    impl LeastSquaresProblem for JitteryDecay {
        fn n_params(&self) -> usize {
            2
        }
        fn n_residuals(&self) -> usize {
            self.t.len()
        }
        fn evaluate(&self, p: &DVector<f64>, want: bool) -> Result<Evaluation, EvalFailure> {
            let m = self.t.len();
            let g = (p[1] * 1e9).rem_euclid(1.0);
            let r = DVector::from_fn(m, |i, _| {
                p[0] * (-p[1] * self.t[i]).exp() - self.y[i] + self.eps * self.u[i] * g
            });
            let j = DMatrix::from_fn(m, 2, |i, c| {
                let e = (-p[1] * self.t[i]).exp();
                if c == 0 {
                    e
                } else {
                    -p[0] * self.t[i] * e
                }
            });
            Ok(Evaluation {
                residuals: r,
                jacobian: want.then(|| j.into()),
            })
        }
    }

    #[test]
    fn a_cost_with_integration_noise_ends_at_the_relative_offset_not_at_xtol() {
        let m = 1000;
        let t: Vec<f64> = (0..m).map(|i| 3.0 * i as f64 / m as f64).collect();
        let mut seed = 21u64;
        let u: Vec<f64> = (0..m)
            .map(|_| {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                // Uniform on [-sqrt 3, sqrt 3]: unit variance.
                (((seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5) * 12f64.sqrt()
            })
            .collect();
        let y: Vec<f64> = t
            .iter()
            .zip(&u)
            .map(|(t, u)| 50.0 * (-1.3 * t).exp() + u)
            .collect();
        let smooth = JitteryDecay { t, y, u, eps: 0.0 };
        let tight = LmOptions {
            relative_offset_tol: Some(1e-6),
            ..LmOptions::default()
        };
        let start = |i: usize| DVector::from_vec(vec![20.0 + 2.0 * i as f64, 0.5 + 0.1 * i as f64]);
        let optimum = fit(&smooth, &start(0), &Bounds::unbounded(2), &tight).unwrap();
        let se: Vec<f64> = optimum
            .uncertainty
            .as_ref()
            .unwrap()
            .standard_errors
            .iter()
            .map(|s| s.unwrap())
            .collect();
        let jittery = JitteryDecay {
            eps: 1e-6,
            ..smooth
        };
        let opts = LmOptions {
            ftol: 1e-10,
            xtol: 1e-10,
            gtol: 1e-10,
            relative_offset_tol: Some(0.003),
            ..LmOptions::default()
        };
        // Without the noise rule 6 of these 40 starts grind down to xtol (11 to 16
        // evaluations instead of 3 to 6).
        for i in 0..40 {
            let r = fit(&jittery, &start(i), &Bounds::unbounded(2), &opts).unwrap();
            assert!(
                matches!(
                    r.termination,
                    Termination::RelativeOffset | Termination::RelativeOffsetAtNoise
                ) && r.evaluations <= 8,
                "start {i}: {:?} after {} evaluations",
                r.termination,
                r.evaluations
            );
            // Within sqrt(2) x 0.003 standard errors of the smooth optimum, plus
            // what the jitter itself moves it.
            for j in 0..2 {
                let off = (r.parameters[j] - optimum.parameters[j]) / se[j];
                assert!(
                    off.abs() < 0.005,
                    "start {i}: parameter {j} {off} standard errors off"
                );
            }
        }
    }

    #[test]
    fn huber_and_cauchy_resist_outliers_and_count_them() {
        let t: Vec<f64> = (0..40).map(|i| i as f64 * 0.25).collect();
        // Deterministic +-0.5 "noise" plus three outliers of +30.
        let mut y: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(i, t)| 1.0 + 2.0 * t + if i % 2 == 0 { 0.5 } else { -0.5 })
            .collect();
        for i in [5, 17, 33] {
            y[i] += 30.0;
        }
        let line = Line { t, y };
        let x0 = DVector::from_vec(vec![0.0, 0.0]);
        let plain = fit(&line, &x0, &Bounds::unbounded(2), &LmOptions::default()).unwrap();
        assert_eq!(plain.downweighted, 0);
        for loss in [
            RobustLoss::Huber { scale: 2.0 },
            RobustLoss::Cauchy { scale: 2.0 },
        ] {
            let opts = LmOptions {
                loss,
                ..LmOptions::default()
            };
            let r = fit(&line, &x0, &Bounds::unbounded(2), &opts).unwrap();
            assert!(r.converged, "{loss:?}: {:?}", r.termination);
            assert_eq!(r.downweighted, 3, "{loss:?}");
            let err_robust = (r.parameters[0] - 1.0).abs() + (r.parameters[1] - 2.0).abs();
            let err_plain = (plain.parameters[0] - 1.0).abs() + (plain.parameters[1] - 2.0).abs();
            assert!(
                err_robust < 0.3 * err_plain,
                "{loss:?}: {err_robust} vs {err_plain}"
            );
        }
    }

    #[test]
    fn cost_history_is_recorded_and_non_increasing() {
        let p = rosen(f64::INFINITY);
        let history = CostHistory::new();
        let mut obs = Observers::new();
        obs.push(history.clone(), ObserverMode::Always);
        let x0 = DVector::from_vec(vec![-1.2, 1.0]);
        let r =
            fit_with_observers(&p, &x0, &Bounds::unbounded(2), &LmOptions::default(), obs).unwrap();
        let h = history.entries();
        assert_eq!(h.len() as u64, r.iterations + 1);
        assert!((h[0].cost - 0.5 * (4.4f64.powi(2) + 2.2f64.powi(2))).abs() < 1e-13);
        for w in h.windows(2) {
            assert!(w[1].cost <= w[0].cost);
        }
        assert_eq!(h.last().unwrap().cost, r.robust_cost);
    }

    #[test]
    fn covariance_of_linear_fit_matches_closed_form() {
        let t: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|t| 3.0 - 0.5 * t + 0.1 * (t * 7.0).sin())
            .collect();
        let line = Line { t: t.clone(), y };
        let r = fit(
            &line,
            &DVector::zeros(2),
            &Bounds::unbounded(2),
            &LmOptions::default(),
        )
        .unwrap();
        let u = r.uncertainty.unwrap();
        // OLS: var(b) = s^2 / Sxx, var(a) = s^2 (1/n + tbar^2 / Sxx).
        let n = t.len() as f64;
        let tbar = t.iter().sum::<f64>() / n;
        let sxx: f64 = t.iter().map(|v| (v - tbar).powi(2)).sum();
        let s2 = r.chi_square / (n - 2.0);
        let sb = (s2 / sxx).sqrt();
        let sa = (s2 * (1.0 / n + tbar * tbar / sxx)).sqrt();
        assert!((u.standard_errors[1].unwrap() - sb).abs() < 1e-10 * sb);
        assert!((u.standard_errors[0].unwrap() - sa).abs() < 1e-10 * sa);
        let corr = -tbar / (1.0 / n * sxx + tbar * tbar).sqrt();
        assert!((u.correlation[0][1] - corr).abs() < 1e-10);
        assert!(u.not_identifiable.is_empty());
    }
}
