//! Uncertainty at the optimum: covariance `s^2 (J^T J)^-1`, standard errors,
//! correlations, the condition number of the column-scaled Jacobian and the list
//! of parameters the data cannot identify.
//!
//! Computed from the SVD of the triangular factor of the column-scaled Jacobian
//! `J S^-1 = Q R P^T` (S = column norms), so `(J^T J)^-1 = S^-1 V Sigma^-2 V^T S^-1`
//! is formed from singular vectors, never by inverting `J^T J`.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::linalg::qr_pivot;
use super::{BoundSide, LmOptions};

/// Why a parameter is flagged as not identifiable.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub enum NotIdentifiable {
    /// Its column of the Jacobian is zero: the residuals do not depend on it.
    NoSensitivity,
    /// It loads (|V_jk| > 0.1) on a singular direction of the scaled Jacobian
    /// with `sigma_k < singular_threshold * sigma_max`.
    SingularDirection {
        /// `sigma_k / sigma_max` of the weakest such direction.
        relative_singular_value: f64,
    },
    /// Its standard error exceeds `max_relative_se * |value|`.
    LargeRelativeError {
        /// `se / |value|` (infinite for a zero value).
        relative_se: f64,
    },
}

impl NotIdentifiable {
    /// The reason in words, to follow "cannot be identified from these data".
    pub fn sentence(&self) -> String {
        match self {
            NotIdentifiable::NoSensitivity => {
                "the residuals do not depend on it at all (its column of the Jacobian is zero)".into()
            }
            NotIdentifiable::SingularDirection {
                relative_singular_value,
            } => format!(
                "it moves along a direction the data do not resolve (singular value {relative_singular_value:.1e} of the largest), \
                 so a change in it is compensated by the others"
            ),
            NotIdentifiable::LargeRelativeError { relative_se } => {
                if relative_se.is_finite() {
                    format!("its standard error is {relative_se:.3e} times its value")
                } else {
                    "its value is zero within a non-zero standard error".into()
                }
            }
        }
    }
}

/// Uncertainty of the fitted parameters at the solution.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct Uncertainty {
    /// Degrees of freedom `m - p_free` (p_free: parameters not at a bound).
    pub dof: usize,
    /// Residual variance `s^2 = chi_square / dof` (robust: `sum psi(r)^2 / dof`, psi = rho'(r^2) r).
    pub residual_variance: f64,
    /// Covariance `s^2 (J^T J)^-1`, row-major p×p, in parameter units squared;
    /// rows and columns of parameters held at a bound or without a standard
    /// error are zero.
    pub covariance: Vec<Vec<f64>>,
    /// Standard error of each parameter (units of the parameter); `None` when it
    /// sits on a bound or lies in a singular direction.
    pub standard_errors: Vec<Option<f64>>,
    /// Correlation matrix, row-major p×p (zero rows for parameters without SE).
    pub correlation: Vec<Vec<f64>>,
    /// `sigma_max / sigma_min` of the Jacobian of the free parameters with columns
    /// scaled to unit norm (infinite if singular).
    pub condition_number: f64,
    /// Singular values of the scaled Jacobian, descending.
    pub singular_values: Vec<f64>,
    /// Parameters the data cannot identify, with the rule that flagged them.
    pub not_identifiable: Vec<(usize, NotIdentifiable)>,
}

/// Uncertainty analysis at `params`, from the robustly weighted Jacobian `W J`
/// (m×p, `W` = sqrt(rho'(r^2)), the solver's IRLS weights) or any shorter matrix
/// with the same Gram matrix `J^T W^2 J` (the solver's row-reduced system: every
/// quantity below is one of the Gram matrix of a column subset), and the `m`
/// weighted residuals. Parameters with `at_bound[j]` set are treated as fixed.
/// Returns `None` if no degrees of freedom remain.
pub fn analyze(
    weighted_jacobian: &DMatrix<f64>,
    residuals: &DVector<f64>,
    params: &DVector<f64>,
    at_bound: &[Option<BoundSide>],
    options: &LmOptions,
) -> Option<Uncertainty> {
    let m = residuals.len();
    let (rows, p) = weighted_jacobian.shape();
    let loss = options.loss;
    let mut flagged: Vec<(usize, NotIdentifiable)> = Vec::new();
    let mut free = Vec::new();
    let mut scale = Vec::new();
    for (j, bound) in at_bound.iter().enumerate() {
        if bound.is_some() {
            continue;
        }
        let norm = weighted_jacobian.column(j).norm();
        if norm == 0.0 {
            flagged.push((j, NotIdentifiable::NoSensitivity));
        } else {
            free.push(j);
            scale.push(norm);
        }
    }
    let pf = p - at_bound.iter().filter(|b| b.is_some()).count();
    if m <= pf {
        return None;
    }
    let dof = m - pf;
    // M-estimator scale (Huber 1981, sec. 7.6; as in IRLS regression software):
    // s^2 = sum psi(r)^2 / dof with psi(r) = rho'(r^2) r, so a down-weighted
    // drop-out adds at most c^2, not its full square. Equals chi_square / dof
    // without a robust loss.
    let psi2_sum: f64 = residuals
        .iter()
        .map(|r| {
            let psi = loss.rho(r * r).1 * r;
            psi * psi
        })
        .sum();
    let s2 = psi2_sum / dof as f64;

    let nf = free.len();
    let mut cov = DMatrix::zeros(p, p);
    let mut se: Vec<Option<f64>> = vec![None; p];
    let mut singular_values = Vec::new();
    let mut condition_number = f64::INFINITY;
    if nf > 0 {
        let mut a = weighted_jacobian.select_columns(&free);
        for (k, mut column) in a.column_iter_mut().enumerate() {
            column /= scale[k];
        }
        // Only R matters here (its SVD).
        let mut dummy = DVector::zeros(rows);
        let qr = qr_pivot(a, &mut dummy);
        let rmat = qr.r.upper_triangle();
        // A non-finite Jacobian has no analysis (and would hang nalgebra's SVD).
        let svd = crate::svd::bounded_svd(rmat, false, true)?;
        let vt = svd.v_t.as_ref().expect("V requested");
        let sv = &svd.singular_values;
        let mut order: Vec<usize> = (0..nf).collect();
        order.sort_by(|&a, &b| sv[b].total_cmp(&sv[a]));
        singular_values = order.iter().map(|&k| sv[k]).collect();
        let smax = singular_values[0];
        let smin = singular_values[nf - 1];
        condition_number = if smin > 0.0 {
            smax / smin
        } else {
            f64::INFINITY
        };
        // V in the scaled free coordinates: R = U S W^T, J_s P = Q R, so V = P W.
        let mut v = DMatrix::zeros(nf, nf);
        for k in 0..nf {
            for jj in 0..nf {
                v[(qr.perm[jj], k)] = vt[(k, jj)];
            }
        }
        let threshold = options.singular_threshold * smax;
        let mut weak = vec![f64::INFINITY; nf];
        let mut covs = DMatrix::zeros(nf, nf);
        for k in 0..nf {
            if sv[k] > threshold {
                let vk = v.column(k);
                covs += (vk * vk.transpose()) / (sv[k] * sv[k]);
            } else {
                for i in 0..nf {
                    if v[(i, k)].abs() > 0.1 {
                        weak[i] = weak[i].min(sv[k] / smax);
                    }
                }
            }
        }
        for (a_, &ja) in free.iter().enumerate() {
            if weak[a_].is_finite() {
                flagged.push((
                    ja,
                    NotIdentifiable::SingularDirection {
                        relative_singular_value: weak[a_],
                    },
                ));
                continue;
            }
            for (b_, &jb) in free.iter().enumerate() {
                if weak[b_].is_finite() {
                    continue;
                }
                cov[(ja, jb)] = s2 * covs[(a_, b_)] / (scale[a_] * scale[b_]);
            }
            let sd = cov[(ja, ja)].max(0.0).sqrt();
            se[ja] = Some(sd);
            let rel = sd / params[ja].abs();
            if rel > options.max_relative_se {
                flagged.push((ja, NotIdentifiable::LargeRelativeError { relative_se: rel }));
            }
        }
    }
    let mut corr = vec![vec![0.0; p]; p];
    for a in 0..p {
        for b in 0..p {
            if let (Some(sa), Some(sb)) = (se[a], se[b]) {
                if sa > 0.0 && sb > 0.0 {
                    corr[a][b] = cov[(a, b)] / (sa * sb);
                }
            }
        }
    }
    flagged.sort_by_key(|f| f.0);
    Some(Uncertainty {
        dof,
        residual_variance: s2,
        covariance: (0..p)
            .map(|a| (0..p).map(|b| cov[(a, b)]).collect())
            .collect(),
        standard_errors: se,
        correlation: corr,
        condition_number,
        singular_values,
        not_identifiable: flagged,
    })
}
