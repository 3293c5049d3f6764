//! Weighted linear least squares that reproduces the NIST StRD certified values.
//!
//! Method: scale every column of the (weighted) design to unit 2-norm, factor it by
//! Householder QR, and then refine the solution of the augmented system
//!
//! ```text
//!     [ I   A ] [r]   [y]
//!     [ A^T 0 ] [x] = [0]
//! ```
//!
//! (Björck's refinement for least squares) with residuals accumulated in
//! double-double arithmetic. The normal equations are never formed. The covariance
//! (A^T A)^{-1} is obtained column by column from the same augmented system with
//! right-hand side (0, -e_j), refined the same way, so standard errors are as
//! accurate as the estimates. Refinement converges when cond(A) * eps < 1 after
//! column scaling; every StRD linear set satisfies that.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::dd::{Acc, Dd};

/// Errors of the linear least-squares engine.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinearError {
    /// The design matrix has no rows or no columns.
    #[error("empty design matrix ({rows} x {cols})")]
    Empty {
        /// number of observations
        rows: usize,
        /// number of parameters
        cols: usize,
    },
    /// Lengths of design, response and weights disagree.
    #[error("dimension mismatch: {what}")]
    DimensionMismatch {
        /// which lengths disagree
        what: String,
    },
    /// Fewer observations than parameters.
    #[error("{n_obs} observations cannot determine {n_params} parameters")]
    TooFewObservations {
        /// observations
        n_obs: usize,
        /// parameters
        n_params: usize,
    },
    /// A NaN or infinite entry (row and column are 0-based; column `None` = response).
    #[error("non-finite value in row {row}{}", match .col { Some(c) => format!(", column {c}"), None => ", response".to_string() })]
    NonFinite {
        /// 0-based row
        row: usize,
        /// 0-based column, None for the response
        col: Option<usize>,
    },
    /// A weight that is negative, zero, NaN or infinite.
    #[error("weight {value} in row {row} is not a positive finite number")]
    BadWeight {
        /// 0-based row
        row: usize,
        /// the weight
        value: f64,
    },
    /// The columns are linearly dependent to working precision.
    #[error("design matrix is rank deficient (column {column} depends on the others; |R_jj|/max = {ratio:e})")]
    RankDeficient {
        /// 0-based column where QR found the dependence
        column: usize,
        /// |R_jj| / max |R_ii| after unit-norm column scaling
        ratio: f64,
    },
}

/// Options of a linear fit.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearOptions {
    /// Weights w_i > 0 (minimise sum w_i r_i^2); `None` = all 1. For known
    /// measurement standard deviations sigma_i use w_i = 1 / sigma_i^2.
    pub weights: Option<Vec<f64>>,
    /// Whether the model contains an intercept column: selects the R^2
    /// convention reported in [`LinearFit::r_squared`] (centred when true,
    /// uncentred, i.e. about zero, when false, as NIST does for NoInt1/2).
    pub has_intercept: bool,
    /// Maximum refinement steps per solve (each step one QR solve plus a
    /// double-double residual). 10 is ample: convergence is linear with rate
    /// about cond(A) * 1.1e-16.
    pub max_refinements: usize,
}

impl Default for LinearOptions {
    fn default() -> Self {
        LinearOptions {
            weights: None,
            has_intercept: true,
            max_refinements: 10,
        }
    }
}

/// Result of a linear least-squares fit. Units follow the columns of the design
/// and the response: estimate j is in [response unit / column-j unit].
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct LinearFit {
    /// Parameter estimates beta.
    pub estimates: Vec<f64>,
    /// Standard errors sqrt(s^2 [(A^T W A)^{-1}]_jj), s^2 = RSS / dof
    /// (NaN when dof = 0).
    pub std_errors: Vec<f64>,
    /// Covariance s^2 (A^T W A)^{-1}, row-major (NaN when dof = 0).
    pub covariance: Vec<Vec<f64>>,
    /// Unscaled covariance (A^T W A)^{-1}, row-major: the covariance when the
    /// weights are exact inverse variances.
    pub unscaled_covariance: Vec<Vec<f64>>,
    /// Fitted values A beta [response unit].
    pub fitted: Vec<f64>,
    /// Residuals y - A beta [response unit] (unweighted).
    pub residuals: Vec<f64>,
    /// Leverages h_ii (diagonal of the weighted hat matrix), in [0, 1].
    pub leverage: Vec<f64>,
    /// Weighted residual sum of squares sum w_i r_i^2 [response unit^2].
    pub rss: f64,
    /// Residual standard deviation sqrt(RSS / dof) [response unit] (NaN when dof = 0).
    pub residual_sd: f64,
    /// Degrees of freedom n - p.
    pub dof: usize,
    /// R^2 in the convention chosen by [`LinearOptions::has_intercept`].
    pub r_squared: f64,
    /// 1 - RSS / sum w (y - ybar_w)^2 (models with an intercept).
    pub r_squared_centred: f64,
    /// 1 - RSS / sum w y^2 (models through the origin).
    pub r_squared_uncentred: f64,
    /// Refinement steps used for the estimates.
    pub refinement_steps: usize,
    /// min |R_jj| / max |R_jj| after column scaling: a cheap lower bound on
    /// 1 / cond(A) (dimensionless).
    pub r_diag_ratio: f64,
}

impl LinearFit {
    /// The covariance as a matrix.
    pub fn covariance_matrix(&self) -> DMatrix<f64> {
        let p = self.estimates.len();
        DMatrix::from_fn(p, p, |i, j| self.covariance[i][j])
    }
}

/// A design held in double-double: a_ij = hi_ij + lo_ij. Most designs are exact
/// doubles (lo = None); polynomial powers are not.
pub(crate) struct Design {
    pub hi: DMatrix<f64>,
    pub lo: Option<DMatrix<f64>>,
}

/// Monomial design matrix: columns x^0..x^degree (with intercept) or
/// x^1..x^degree (without). Entries are rounded powers; [`fit_polynomial`]
/// keeps them in double-double instead.
pub fn polynomial_design(x: &[f64], degree: usize, intercept: bool) -> DMatrix<f64> {
    polynomial_design_dd(x, degree, intercept).hi
}

fn polynomial_design_dd(x: &[f64], degree: usize, intercept: bool) -> Design {
    let first = if intercept { 0 } else { 1 };
    let ncol = degree + 1 - first;
    let mut hi = DMatrix::zeros(x.len(), ncol);
    let mut lo = DMatrix::zeros(x.len(), ncol);
    for (i, &xi) in x.iter().enumerate() {
        let xd = Dd { hi: xi, lo: 0.0 };
        let mut p = Dd { hi: 1.0, lo: 0.0 };
        for k in 0..=degree {
            if k >= first {
                hi[(i, k - first)] = p.hi;
                lo[(i, k - first)] = p.lo;
            }
            p = p.mul(xd);
        }
    }
    Design { hi, lo: Some(lo) }
}

/// Fit y ~ A beta by (weighted) least squares. `a` is n x p [column units],
/// `y` has n entries [response unit].
pub fn fit_linear(
    a: &DMatrix<f64>,
    y: &[f64],
    opts: &LinearOptions,
) -> Result<LinearFit, LinearError> {
    let design = Design {
        hi: a.clone(),
        lo: None,
    };
    fit_design(design, y, opts)
}

/// Fit a polynomial y = sum_k beta_k x^k of the given degree (beta_0 only when
/// `opts.has_intercept`). Powers are formed in double-double, which matters for
/// high degrees (NIST Filip, degree 10).
pub fn fit_polynomial(
    x: &[f64],
    y: &[f64],
    degree: usize,
    opts: &LinearOptions,
) -> Result<LinearFit, LinearError> {
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(LinearError::NonFinite {
            row: i,
            col: Some(0),
        });
    }
    let design = polynomial_design_dd(x, degree, opts.has_intercept);
    fit_design(design, y, opts)
}

/// QR factors of the column-scaled weighted design.
struct Factor {
    q: DMatrix<f64>,
    r: DMatrix<f64>,
    /// column scale: A_scaled = A diag(d)
    d: DVector<f64>,
}

impl Factor {
    /// One approximate solve of [I A; A^T 0][dr; dx] = [f; g] with the QR factors.
    fn solve(&self, f: &DVector<f64>, g: &DVector<f64>) -> (DVector<f64>, DVector<f64>) {
        // In scaled variables A = As D^{-1}, x = D z: As^T dr = D g.
        let dg = g.component_mul(&self.d);
        let a = self
            .r
            .tr_solve_upper_triangular(&dg)
            .expect("R checked non-singular");
        let c = self.q.tr_mul(f) - &a;
        let dz = self
            .r
            .solve_upper_triangular(&c)
            .expect("R checked non-singular");
        let dr = f - &self.q * c;
        (dr, dz.component_mul(&self.d))
    }
}

impl Design {
    fn nrows(&self) -> usize {
        self.hi.nrows()
    }
    fn ncols(&self) -> usize {
        self.hi.ncols()
    }

    /// Residuals of the augmented system in double-double:
    /// (f0 - r - A x, g0 - A^T r).
    fn aug_residual(
        &self,
        f0: &DVector<f64>,
        g0: &DVector<f64>,
        r: &DVector<f64>,
        x: &DVector<f64>,
    ) -> (DVector<f64>, DVector<f64>) {
        let (m, n) = (self.nrows(), self.ncols());
        let lo = |i: usize, j: usize| self.lo.as_ref().map_or(0.0, |l| l[(i, j)]);
        let f = DVector::from_fn(m, |i, _| {
            let mut acc = Acc::default();
            acc.add(f0[i]);
            acc.add(-r[i]);
            for j in 0..n {
                acc.add_dd_prod(self.hi[(i, j)], lo(i, j), -x[j]);
            }
            acc.value()
        });
        let g = DVector::from_fn(n, |j, _| {
            let mut acc = Acc::default();
            acc.add(g0[j]);
            for i in 0..m {
                acc.add_dd_prod(self.hi[(i, j)], lo(i, j), -r[i]);
            }
            acc.value()
        });
        (f, g)
    }

    /// A x in double-double, rounded.
    fn mul(&self, x: &DVector<f64>) -> DVector<f64> {
        DVector::from_fn(self.nrows(), |i, _| {
            let mut acc = Acc::default();
            for j in 0..self.ncols() {
                let lo = self.lo.as_ref().map_or(0.0, |l| l[(i, j)]);
                acc.add_dd_prod(self.hi[(i, j)], lo, x[j]);
            }
            acc.value()
        })
    }
}

/// Solve the augmented system with refinement; returns (r, x, steps).
fn refine(
    design: &Design,
    fac: &Factor,
    f0: &DVector<f64>,
    g0: &DVector<f64>,
    max_steps: usize,
) -> (DVector<f64>, DVector<f64>, usize) {
    let (mut r, mut x) = fac.solve(f0, g0);
    let mut steps = 0;
    let mut last = f64::INFINITY;
    while steps < max_steps {
        let (f, g) = design.aug_residual(f0, g0, &r, &x);
        let (dr, dx) = fac.solve(&f, &g);
        steps += 1;
        r += &dr;
        x += &dx;
        // Stop when the correction no longer changes x at double precision, or
        // stops shrinking (the floor set by rounding x itself).
        let size = dx.amax() / x.amax().max(f64::MIN_POSITIVE);
        if size <= f64::EPSILON || size >= last {
            break;
        }
        last = size;
    }
    (r, x, steps)
}

pub(crate) fn fit_design(
    mut design: Design,
    y: &[f64],
    opts: &LinearOptions,
) -> Result<LinearFit, LinearError> {
    let (m, n) = (design.nrows(), design.ncols());
    if m == 0 || n == 0 {
        return Err(LinearError::Empty { rows: m, cols: n });
    }
    if y.len() != m {
        return Err(LinearError::DimensionMismatch {
            what: format!("design has {m} rows, response has {}", y.len()),
        });
    }
    if m < n {
        return Err(LinearError::TooFewObservations {
            n_obs: m,
            n_params: n,
        });
    }
    for (i, yi) in y.iter().enumerate() {
        if !yi.is_finite() {
            return Err(LinearError::NonFinite { row: i, col: None });
        }
        for j in 0..n {
            if !design.hi[(i, j)].is_finite() {
                return Err(LinearError::NonFinite {
                    row: i,
                    col: Some(j),
                });
            }
        }
    }
    // Row weights: scale rows by sqrt(w), keeping the rounding error in `lo`.
    let sqrt_w: Option<Vec<f64>> = match &opts.weights {
        None => None,
        Some(w) => {
            if w.len() != m {
                return Err(LinearError::DimensionMismatch {
                    what: format!("design has {m} rows, weights has {}", w.len()),
                });
            }
            if let Some(i) = w.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(LinearError::BadWeight {
                    row: i,
                    value: w[i],
                });
            }
            Some(w.iter().map(|v| v.sqrt()).collect())
        }
    };
    let mut yw = DVector::from_column_slice(y);
    let mut yw_lo = DVector::zeros(m);
    if let Some(sw) = &sqrt_w {
        let mut lo = design.lo.take().unwrap_or_else(|| DMatrix::zeros(m, n));
        for i in 0..m {
            for j in 0..n {
                let (p, e) = crate::dd::two_prod(design.hi[(i, j)], sw[i]);
                design.hi[(i, j)] = p;
                lo[(i, j)] = e + lo[(i, j)] * sw[i];
            }
            let (p, e) = crate::dd::two_prod(y[i], sw[i]);
            yw[i] = p;
            yw_lo[i] = e;
        }
        design.lo = Some(lo);
    }

    // Unit-norm column scaling: QR's error bound then depends on the scaled
    // condition number, which is what refinement needs to be below 1/eps.
    let d = DVector::from_fn(n, |j, _| {
        let norm = design.hi.column(j).norm();
        if norm > 0.0 {
            1.0 / norm
        } else {
            0.0
        }
    });
    if let Some(j) = d.iter().position(|v| *v == 0.0) {
        return Err(LinearError::RankDeficient {
            column: j,
            ratio: 0.0,
        });
    }
    let mut scaled = design.hi.clone();
    for j in 0..n {
        scaled.column_mut(j).scale_mut(d[j]);
    }
    let qr = scaled.qr();
    let q = qr.q();
    let r = qr.r();
    let rmax = r.diagonal().amax();
    let tol = (m.max(n) as f64) * f64::EPSILON;
    let mut rmin = f64::INFINITY;
    for j in 0..n {
        let ratio = r[(j, j)].abs() / rmax;
        if ratio <= tol {
            return Err(LinearError::RankDeficient { column: j, ratio });
        }
        rmin = rmin.min(r[(j, j)].abs());
    }
    let leverage: Vec<f64> = (0..m).map(|i| q.row(i).norm_squared()).collect();
    let fac = Factor { q, r, d };

    // Estimates. The low part of the weighted response enters the first residual.
    let zero_n = DVector::zeros(n);
    let (rw, beta, steps) = if sqrt_w.is_some() {
        // Fold y_lo in through one extra correction: solve with f0 = yw, then
        // refine against yw + yw_lo by adding yw_lo to the first residual.
        let (r0, x0, s0) = refine(&design, &fac, &yw, &zero_n, opts.max_refinements);
        let (dr, dx, s1) = refine(&design, &fac, &yw_lo, &zero_n, 2);
        (r0 + dr, x0 + dx, s0 + s1)
    } else {
        refine(&design, &fac, &yw, &zero_n, opts.max_refinements)
    };

    // Unscaled covariance (A^T A)^{-1}: column j solves the augmented system with
    // right-hand side (0, -e_j).
    let zero_m = DVector::zeros(m);
    let mut cov0 = DMatrix::zeros(n, n);
    for j in 0..n {
        let mut g = DVector::zeros(n);
        g[j] = -1.0;
        let (_, c, _) = refine(&design, &fac, &zero_m, &g, opts.max_refinements);
        cov0.set_column(j, &c);
    }
    // Symmetrise: the two triangles agree to rounding; average them.
    let cov0 = (&cov0 + cov0.transpose()) * 0.5;

    let mut rss_acc = Acc::default();
    for v in rw.iter() {
        rss_acc.add_prod(*v, *v);
    }
    let rss = rss_acc.value();
    let dof = m - n;
    let s2 = if dof > 0 { rss / dof as f64 } else { f64::NAN };
    let fitted_w = design.mul(&beta);
    let (fitted, residuals): (Vec<f64>, Vec<f64>) = match &sqrt_w {
        None => (
            fitted_w.iter().copied().collect(),
            rw.iter().copied().collect(),
        ),
        Some(sw) => (
            (0..m).map(|i| fitted_w[i] / sw[i]).collect(),
            (0..m).map(|i| rw[i] / sw[i]).collect(),
        ),
    };

    // R^2 denominators, weighted, in double-double.
    let w_of = |i: usize| opts.weights.as_ref().map_or(1.0, |w| w[i]);
    let mut sw_acc = Acc::default();
    let mut swy_acc = Acc::default();
    let mut swyy_acc = Acc::default();
    for (i, &yi) in y.iter().enumerate() {
        let wi = w_of(i);
        sw_acc.add(wi);
        swy_acc.add_prod(wi, yi);
        let (p, e) = crate::dd::two_prod(yi, yi);
        swyy_acc.add_dd_prod(p, e, wi);
    }
    let ybar = swy_acc.value() / sw_acc.value();
    let mut sst_acc = Acc::default();
    for (i, &yi) in y.iter().enumerate() {
        let dy = yi - ybar;
        sst_acc.add_prod(w_of(i) * dy, dy);
    }
    let r2c = 1.0 - rss / sst_acc.value();
    let r2u = 1.0 - rss / swyy_acc.value();

    let cov: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| s2 * cov0[(i, j)]).collect())
        .collect();
    let std_errors = (0..n).map(|j| (s2 * cov0[(j, j)]).sqrt()).collect();
    Ok(LinearFit {
        estimates: beta.iter().copied().collect(),
        std_errors,
        covariance: cov,
        unscaled_covariance: (0..n)
            .map(|i| (0..n).map(|j| cov0[(i, j)]).collect())
            .collect(),
        fitted,
        residuals,
        leverage,
        rss,
        residual_sd: s2.sqrt(),
        dof,
        r_squared: if opts.has_intercept { r2c } else { r2u },
        r_squared_centred: r2c,
        r_squared_uncentred: r2u,
        refinement_steps: steps,
        r_diag_ratio: rmin / rmax,
    })
}
