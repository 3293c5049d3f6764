//! Nonlinear least squares: the problem interface, bounds, robust losses, the
//! bounded Levenberg–Marquardt solver ([`lm`], an argmin `Solver`), uncertainty at
//! the optimum ([`analysis`]), finite-difference Jacobians ([`fd`]), observers
//! ([`observe`]) and the NIST StRD nonlinear suite ([`nist`]).
//!
//! Vocabulary: residuals are already weighted (`r_i / sigma_i`, dimensionless);
//! `chi_square = sum r_i^2`; `cost = chi_square / 2`.

pub mod analysis;
pub mod bootstrap;

pub mod dynamic;
pub mod fd;
pub mod identify;
mod linalg;
pub mod lm;
pub mod nist;
pub mod observe;
pub mod prefit;
pub mod prior_tension;
pub mod profile;
pub mod sandwich;

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

pub use analysis::Uncertainty;
pub use lm::{fit, fit_with_observers, BoundedLm, FitResult, LmState};

/// One evaluation of a least-squares problem at a parameter vector.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Weighted residuals `r_i / sigma_i` (dimensionless), length `n_residuals`.
    pub residuals: DVector<f64>,
    /// Jacobian `d residual_i / d p_j` (n_residuals × n_params, units 1/[p_j]),
    /// present when it was asked for.
    pub jacobian: Option<Jacobian>,
}

/// The Jacobian of an evaluation, stored densely or by row blocks.
#[derive(Debug, Clone, PartialEq)]
pub enum Jacobian {
    /// Every entry (n_residuals × n_params).
    Dense(DMatrix<f64>),
    /// Consecutive blocks of rows, in row order and covering every row, each
    /// nonzero in a few columns only; every other entry is zero. A joint fit's
    /// Jacobian has this shape: a run's rows depend on the shared parameters and
    /// on that run's own initial state, not on the other runs'. Stored densely,
    /// its zeros would grow with the square of the run count (57% of the
    /// entries for 4 runs) and every pass over them would cost memory traffic.
    RowBlocks {
        /// Columns of the whole Jacobian (n_params).
        n_cols: usize,
        /// The blocks, first rows first.
        blocks: Vec<RowBlock>,
    },
}

/// Rows of a block-sparse [`Jacobian`] and the only columns they touch.
#[derive(Debug, Clone, PartialEq)]
pub struct RowBlock {
    /// Columns of the whole Jacobian these rows are nonzero in, ascending.
    pub columns: Vec<usize>,
    /// The rows' entries in those columns (rows × columns.len()).
    pub values: DMatrix<f64>,
}

impl From<DMatrix<f64>> for Jacobian {
    fn from(m: DMatrix<f64>) -> Self {
        Jacobian::Dense(m)
    }
}

impl Jacobian {
    /// Rows (residuals).
    pub fn nrows(&self) -> usize {
        match self {
            Jacobian::Dense(m) => m.nrows(),
            Jacobian::RowBlocks { blocks, .. } => blocks.iter().map(|b| b.values.nrows()).sum(),
        }
    }

    /// Columns (parameters).
    pub fn ncols(&self) -> usize {
        match self {
            Jacobian::Dense(m) => m.ncols(),
            Jacobian::RowBlocks { n_cols, .. } => *n_cols,
        }
    }

    /// Every entry, zeros included.
    pub fn to_dense(&self) -> DMatrix<f64> {
        match self {
            Jacobian::Dense(m) => m.clone(),
            Jacobian::RowBlocks { n_cols, blocks } => {
                let mut dense = DMatrix::zeros(self.nrows(), *n_cols);
                let mut row = 0;
                for b in blocks {
                    let rows = b.values.nrows();
                    for (c, &j) in b.columns.iter().enumerate() {
                        dense
                            .view_mut((row, j), (rows, 1))
                            .copy_from(&b.values.column(c));
                    }
                    row += rows;
                }
                dense
            }
        }
    }

    /// Why the Jacobian is malformed for `m` residuals and `n` parameters, if it is.
    fn shape_error(&self, m: usize, n: usize) -> Option<String> {
        let (rows, cols) = (self.nrows(), self.ncols());
        if (rows, cols) != (m, n) {
            return Some(format!(
                "problem returned a {rows}x{cols} Jacobian, expected {m}x{n}"
            ));
        }
        if let Jacobian::RowBlocks { blocks, .. } = self {
            for (i, b) in blocks.iter().enumerate() {
                let ascending = b.columns.windows(2).all(|w| w[0] < w[1]);
                if !ascending || b.columns.last().is_some_and(|&c| c >= n) {
                    return Some(format!(
                        "Jacobian block {i}: columns {:?} are not ascending below {n}",
                        b.columns
                    ));
                }
                if b.values.ncols() != b.columns.len() {
                    return Some(format!(
                        "Jacobian block {i}: {} value columns for {} columns",
                        b.values.ncols(),
                        b.columns.len()
                    ));
                }
            }
        }
        None
    }

    /// Whether every stored entry is finite (checked in parallel: a long
    /// record's Jacobian has 10^5-10^6 entries).
    fn is_finite(&self) -> bool {
        use rayon::prelude::*;
        // A sum of v * 0 is NaN exactly when some v is infinite or NaN, and
        // unlike a search with an early exit it compiles to vector instructions.
        let finite = |s: &[f64]| {
            !s.par_chunks(1 << 16)
                .any(|c| c.iter().map(|v| v * 0.0).sum::<f64>().is_nan())
        };
        match self {
            Jacobian::Dense(m) => finite(m.as_slice()),
            Jacobian::RowBlocks { blocks, .. } => {
                blocks.par_iter().all(|b| finite(b.values.as_slice()))
            }
        }
    }
}

/// Why an evaluation could not be completed (e.g. the integrator blew up for a wild
/// step). The solver treats it as a rejected step, never as a crash.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct EvalFailure {
    /// Human-readable reason.
    pub reason: String,
}

impl EvalFailure {
    /// A failure with the given reason.
    pub fn new(reason: impl Into<String>) -> Self {
        Self {
            reason: reason.into(),
        }
    }
}

/// A nonlinear least-squares problem: minimise `1/2 sum r_i(p)^2`.
pub trait LeastSquaresProblem: Sync {
    /// Number of parameters p.
    fn n_params(&self) -> usize;
    /// Number of residuals m (must be ≥ the number of free parameters).
    fn n_residuals(&self) -> usize;
    /// Residuals (and the Jacobian if `want_jacobian`) at `p`. Residuals and
    /// Jacobian come together because they come from one simulation.
    fn evaluate(&self, p: &DVector<f64>, want_jacobian: bool) -> Result<Evaluation, EvalFailure>;
}

impl<T: LeastSquaresProblem + ?Sized> LeastSquaresProblem for &T {
    fn n_params(&self) -> usize {
        (**self).n_params()
    }
    fn n_residuals(&self) -> usize {
        (**self).n_residuals()
    }
    fn evaluate(&self, p: &DVector<f64>, want_jacobian: bool) -> Result<Evaluation, EvalFailure> {
        (**self).evaluate(p, want_jacobian)
    }
}

/// Box constraints `lower_j <= p_j <= upper_j` (bounds may be infinite), respected
/// exactly by every iterate.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Bounds {
    /// Lower bounds, in the units of each parameter (`-inf` for none).
    pub lower: Vec<f64>,
    /// Upper bounds, in the units of each parameter (`+inf` for none).
    pub upper: Vec<f64>,
}

impl Bounds {
    /// No bounds on any of the `n` parameters.
    pub fn unbounded(n: usize) -> Self {
        Self {
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
        }
    }

    /// Bounds from two vectors; errors if lengths differ, a bound is NaN or
    /// `lower > upper`.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self, FitError> {
        if lower.len() != upper.len() {
            return Err(FitError::Dimension(format!(
                "{} lower bounds but {} upper bounds",
                lower.len(),
                upper.len()
            )));
        }
        for (j, (l, u)) in lower.iter().zip(&upper).enumerate() {
            if l.is_nan() || u.is_nan() || l > u {
                return Err(FitError::InvalidBounds {
                    index: j,
                    lower: *l,
                    upper: *u,
                });
            }
        }
        Ok(Self { lower, upper })
    }

    /// Number of parameters these bounds are for.
    pub fn len(&self) -> usize {
        self.lower.len()
    }

    /// True for bounds on zero parameters.
    pub fn is_empty(&self) -> bool {
        self.lower.is_empty()
    }

    /// Clamp `p` into the box, in place.
    pub fn project(&self, p: &mut DVector<f64>) {
        for j in 0..p.len() {
            p[j] = p[j].clamp(self.lower[j], self.upper[j]);
        }
    }

    /// Whether parameter `j` sits exactly on its lower or upper bound.
    pub fn at_bound(&self, j: usize, value: f64) -> Option<BoundSide> {
        if value <= self.lower[j] {
            Some(BoundSide::Lower)
        } else if value >= self.upper[j] {
            Some(BoundSide::Upper)
        } else {
            None
        }
    }
}

/// Which side of its box a parameter sits on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
pub enum BoundSide {
    /// At its lower bound.
    Lower,
    /// At its upper bound.
    Upper,
}

/// Robust loss applied to each weighted residual `r` (dimensionless, sigma units).
/// With `s = r^2`, the fitted objective is `1/2 sum rho(s)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default, schemars::JsonSchema)]
pub enum RobustLoss {
    /// Ordinary least squares, `rho(s) = s`.
    #[default]
    Squared,
    /// Huber: `rho(s) = s` for `|r| <= c`, `2 c |r| - c^2` beyond (`c` in sigma units).
    Huber {
        /// Threshold `c` in sigma units.
        scale: f64,
    },
    /// Cauchy: `rho(s) = c^2 ln(1 + s / c^2)` (`c` in sigma units).
    Cauchy {
        /// Scale `c` in sigma units.
        scale: f64,
    },
}

impl RobustLoss {
    /// `(rho(s), rho'(s))` at `s = r^2`.
    pub fn rho(&self, s: f64) -> (f64, f64) {
        match *self {
            RobustLoss::Squared => (s, 1.0),
            RobustLoss::Huber { scale: c } => {
                if s <= c * c {
                    (s, 1.0)
                } else {
                    let a = s.sqrt();
                    (2.0 * c * a - c * c, c / a)
                }
            }
            RobustLoss::Cauchy { scale: c } => {
                let c2 = c * c;
                (c2 * (s / c2).ln_1p(), 1.0 / (1.0 + s / c2))
            }
        }
    }

    /// Whether the residual `r` (sigma units) is down-weighted: `|r| > c`, where
    /// Huber starts to down-weight and the Cauchy weight `rho'` falls below 1/2.
    /// Always false for [`RobustLoss::Squared`].
    pub fn is_downweighted(&self, r: f64) -> bool {
        match *self {
            RobustLoss::Squared => false,
            RobustLoss::Huber { scale } | RobustLoss::Cauchy { scale } => r.abs() > scale,
        }
    }

    fn validate(&self) -> Result<(), FitError> {
        match *self {
            RobustLoss::Squared => Ok(()),
            RobustLoss::Huber { scale } | RobustLoss::Cauchy { scale } => {
                if scale.is_finite() && scale > 0.0 {
                    Ok(())
                } else {
                    Err(FitError::InvalidOption(format!(
                        "robust loss scale must be finite and > 0, got {scale}"
                    )))
                }
            }
        }
    }
}

/// Options of the bounded Levenberg–Marquardt solver. Defaults follow MINPACK's
/// `lmder` where it has one, with tolerances tighter than MINPACK's sqrt(eps)
/// (1.5e-8) so that parameters get about 10 digits on well-posed problems;
/// [`nist::suite_options`] tightens them further for the NIST certification runs.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct LmOptions {
    /// Relative reduction tolerance (MINPACK `ftol`): stop when both the actual
    /// and the predicted relative reductions of the cost are ≤ `ftol`. Default 1e-10.
    pub ftol: f64,
    /// Relative step tolerance (MINPACK `xtol`): stop when the trust radius is
    /// ≤ `xtol * ||D p||`. Default 1e-10.
    pub xtol: f64,
    /// Gradient tolerance (MINPACK `gtol`): stop when the largest cosine between
    /// the residual vector and a free Jacobian column is ≤ `gtol`. Default 1e-10.
    pub gtol: f64,
    /// Maximum outer iterations (Jacobians). Default 1000.
    pub max_iterations: u64,
    /// Maximum residual evaluations (including failed ones). Default 10000.
    pub max_evaluations: usize,
    /// Stop after this many consecutive failed evaluations. Default 20 (each
    /// failure shrinks the trust radius tenfold, so 20 spans 20 decades).
    pub max_consecutive_failures: usize,
    /// Initial trust radius as a multiple of `||D p0||` (MINPACK `factor`), or the
    /// radius itself if `p0 = 0`. Default 100.
    pub initial_step_factor: f64,
    /// Ask for the Jacobian with every trial evaluation (one simulation gives
    /// both; a rejected trial wastes its Jacobian). If false, the Jacobian is
    /// requested in a second evaluation after a step is accepted. Default true.
    pub speculative_jacobian: bool,
    /// Relative-offset convergence test (Bates & Watts 1981, "A relative offset
    /// orthogonality convergence criterion for nonlinear least squares",
    /// Technometrics 23(2)), for residuals weighted by their noise level: stop
    /// when the Gauss-Newton increment's length per parameter,
    /// `sqrt(|Q1^T r|^2 / n)`, is at most `tol` times the residual scale
    /// `sqrt(min(1, |Q2^T r|^2 / (m - n)))`, i.e. the point is within `tol` of the
    /// radius of the confidence region from the optimum. The scale is capped at
    /// the noise level (1) so that a poor fit's large residuals cannot end the
    /// search early. It needs no trial evaluation, so it also works where the
    /// cost is computed to finite accuracy (an ODE solved to `rtol`) and its last
    /// digits jitter below `ftol`. Default `None`: MINPACK's tests only.
    pub relative_offset_tol: Option<f64>,
    /// Robust loss. Default [`RobustLoss::Squared`].
    pub loss: RobustLoss,
    /// Compute the uncertainty analysis at the solution (covariance, standard
    /// errors, identifiability). Default true; continuation stages that only
    /// steer the next stage skip it.
    pub analyze: bool,
    /// Identifiability rule, part 1: a parameter is flagged when its standard
    /// error exceeds `max_relative_se * |value|`. Default 1 (100 %).
    pub max_relative_se: f64,
    /// Identifiability rule, part 2: singular values of the column-scaled
    /// Jacobian below `singular_threshold * sigma_max` are treated as zero; the
    /// parameters that load on those directions (|V_jk| > 0.1) are flagged and get
    /// no standard error. Default 1e-12.
    pub singular_threshold: f64,
    /// Stop at this instant (a command's time budget, [`crate::budget`]),
    /// with [`Termination::Deadline`]: a fit inside a budgeted loop cannot
    /// run on past the budget however slowly it converges. Default none.
    #[serde(skip)]
    #[schemars(skip)]
    pub deadline: Option<std::time::Instant>,
}

impl Default for LmOptions {
    fn default() -> Self {
        Self {
            ftol: 1e-10,
            xtol: 1e-10,
            gtol: 1e-10,
            max_iterations: 1000,
            max_evaluations: 10_000,
            max_consecutive_failures: 20,
            initial_step_factor: 100.0,
            speculative_jacobian: true,
            relative_offset_tol: None,
            loss: RobustLoss::Squared,
            analyze: true,
            max_relative_se: 1.0,
            singular_threshold: 1e-12,
            deadline: None,
        }
    }
}

impl LmOptions {
    /// Check the options; errors name the offending field.
    pub fn validate(&self) -> Result<(), FitError> {
        for (name, v) in [
            ("ftol", self.ftol),
            ("xtol", self.xtol),
            ("gtol", self.gtol),
            ("max_relative_se", self.max_relative_se),
            ("singular_threshold", self.singular_threshold),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(FitError::InvalidOption(format!(
                    "{name} must be finite and >= 0, got {v}"
                )));
            }
        }
        if !(self.initial_step_factor.is_finite() && self.initial_step_factor > 0.0) {
            return Err(FitError::InvalidOption(format!(
                "initial_step_factor must be finite and > 0, got {}",
                self.initial_step_factor
            )));
        }
        if let Some(t) = self.relative_offset_tol {
            if !(t.is_finite() && t > 0.0) {
                return Err(FitError::InvalidOption(format!(
                    "relative_offset_tol must be finite and > 0, got {t}"
                )));
            }
        }
        if self.max_consecutive_failures == 0 {
            return Err(FitError::InvalidOption(
                "max_consecutive_failures must be >= 1".into(),
            ));
        }
        self.loss.validate()
    }
}

/// Why the solver stopped. MINPACK's `info` codes 1–8 plus limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
pub enum Termination {
    /// Actual and predicted relative cost reductions ≤ `ftol` (MINPACK info 1).
    Ftol,
    /// Relative step ≤ `xtol` (info 2).
    Xtol,
    /// Both `ftol` and `xtol` (info 3).
    FtolAndXtol,
    /// Residual orthogonal to every free Jacobian column within `gtol` (info 4);
    /// also when every parameter is held at a bound by the gradient.
    Gtol,
    /// No further reduction possible at machine precision (info 6).
    FtolMachine,
    /// No further step possible at machine precision (info 7).
    XtolMachine,
    /// Gradient zero at machine precision (info 8).
    GtolMachine,
    /// `max_iterations` reached.
    MaxIterations,
    /// `max_evaluations` reached (info 5).
    MaxEvaluations,
    /// `max_consecutive_failures` failed evaluations in a row.
    TooManyFailures,
    /// The trust radius shrank below `xtol` because trial evaluations failed: the
    /// fit is stuck against a region where the problem cannot be evaluated.
    StuckAtFailure,
    /// Relative offset below `relative_offset_tol` (Bates & Watts).
    RelativeOffset,
    /// A trial whose cost rose by integration noise only (chi-square within
    /// 0.01) and whose relative offset is below `relative_offset_tol`.
    RelativeOffsetAtNoise,
    /// The cost fell by less than 0.01 of chi-square over the last 10
    /// iterations while the Gauss-Newton step still promised a gain, and that
    /// promise is within a quarter of chi-square (the step within half a
    /// standard error): the Jacobian's accuracy floor (sensitivities solved to
    /// a looser tolerance than the cost, a smoothed friction law) is reached,
    /// next to the optimum. Only with `relative_offset_tol` (integrated costs).
    Stalled,
    /// Stopped from outside (argmin interrupt).
    Interrupted,
    /// Stopped at [`LmOptions::deadline`] (the time budget).
    Deadline,
    /// The weighted least-squares system had a non-finite entry (a Jacobian
    /// too large for its Gram matrix in double precision): no step or
    /// convergence test can be computed.
    NonFiniteSystem,
}

impl Termination {
    /// True for the convergence criteria (tolerances, including the
    /// machine-precision forms, which mean the tolerance asked for is below what
    /// double precision can resolve at this point); false for limits and failures.
    pub fn was_successful(&self) -> bool {
        matches!(
            self,
            Termination::Ftol
                | Termination::Xtol
                | Termination::FtolAndXtol
                | Termination::Gtol
                | Termination::FtolMachine
                | Termination::XtolMachine
                | Termination::GtolMachine
                | Termination::RelativeOffset
                | Termination::RelativeOffsetAtNoise
                | Termination::Stalled
        )
    }

    /// Short description.
    pub fn text(&self) -> &'static str {
        match self {
            Termination::Ftol => "relative reduction below ftol",
            Termination::Xtol => "relative step below xtol",
            Termination::FtolAndXtol => "relative reduction below ftol and step below xtol",
            Termination::Gtol => "gradient below gtol",
            Termination::FtolMachine => "no further reduction possible (machine precision)",
            Termination::XtolMachine => "no further step possible (machine precision)",
            Termination::GtolMachine => "gradient zero (machine precision)",
            Termination::MaxIterations => "maximum iterations reached",
            Termination::MaxEvaluations => "maximum evaluations reached",
            Termination::TooManyFailures => "too many consecutive failed evaluations",
            Termination::StuckAtFailure => "stuck: trial evaluations around the point fail",
            Termination::RelativeOffset => "relative offset below tolerance (Bates-Watts)",
            Termination::RelativeOffsetAtNoise => {
                "relative offset below tolerance (Bates-Watts) after a step within the cost's integration noise"
            }
            Termination::Stalled => {
                "stalled within half a standard error of the optimum (the Jacobian's accuracy floor)"
            }
            Termination::Interrupted => "interrupted",
            Termination::Deadline => "stopped at the time budget",
            Termination::NonFiniteSystem => "the least-squares system is not finite (a Jacobian too large to square)",
        }
    }
}

/// Serialise a [`Termination`] as its [`Termination::text`]: the JSON
/// documents carry the words (schema: a string), the program the enum.
pub fn termination_as_text<S: serde::Serializer>(t: &Termination, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(t.text())
}

impl std::fmt::Display for Termination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.text())
    }
}

/// A failed evaluation during a fit.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct FailedEvaluation {
    /// 1-based index of the evaluation among all evaluations of the fit.
    pub evaluation: usize,
    /// Why it failed.
    pub reason: String,
}

impl std::fmt::Display for FailedEvaluation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "evaluation {}: {}", self.evaluation, self.reason)
    }
}

/// Serialise failed evaluations as the sentences the fit documents carry
/// ("evaluation 12: ...", schema: strings).
pub fn failed_evaluations_as_text<S: serde::Serializer>(
    list: &[FailedEvaluation],
    s: S,
) -> Result<S::Ok, S::Error> {
    s.collect_seq(list.iter().map(ToString::to_string))
}

/// Errors that prevent a fit from starting (a fit that runs but does not converge
/// is an outcome, see [`Termination`]).
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// Sizes of problem, start vector, bounds or evaluation disagree.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// A bound pair is NaN or crossed.
    #[error("invalid bounds for parameter {index}: lower {lower} > upper {upper} or NaN")]
    InvalidBounds {
        /// Parameter index.
        index: usize,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// An option is out of range.
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// The start vector has a non-finite entry.
    #[error("start parameter {0} is not finite")]
    NonFiniteStart(usize),
    /// The problem could not be evaluated at the start point.
    #[error("evaluation at the start point failed: {0}")]
    InitialEvaluation(String),
    /// Internal error from the argmin executor.
    #[error("optimisation framework error: {0}")]
    Framework(String),
}
