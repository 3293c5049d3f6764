//! Fisher information of runs from the fitter's exact forward sensitivities,
//! marginalised onto the shared parameters, and the predicted intervals it gives.
//!
//! For weighted residuals `r_i / sigma_i` with Jacobian `J`, the information is
//! `F = J^T J` (Cramer-Rao: `Cov >= F^-1`). A run's rows touch the shared
//! columns (physical parameters, latencies) and its own nuisance columns
//! (initial state, offsets) only, so after eliminating each run's nuisance
//! columns (a Schur complement) the information on the shared columns is the
//! sum over runs: a candidate run's contribution can be computed alone and added.

use crate::fit::dynamic::{DynamicProblem, FitSetup};
use crate::fit::LeastSquaresProblem;
use crate::model::Model;
use crate::sim::Tolerances;
use nalgebra::{DMatrix, SymmetricEigen};

/// Eigenvalues of a column-scaled information matrix below this fraction of the
/// largest are treated as zero. `J^T J` squares the Jacobian's condition, so this
/// is the fitter's singular-value threshold for `J` near sqrt(1e-13) = 3e-7 of
/// the largest: still 9 orders above the rounding of the product (1e-16).
pub const EIGEN_THRESHOLD: f64 = 1e-13;

/// Information matrix of the whole decision vector of `setup`, evaluated at the
/// setup's values (the data values do not enter: only the Jacobian does).
/// Priors contribute their rows like any residual.
pub fn information(
    model: &dyn Model,
    setup: &FitSetup,
    tol: &Tolerances,
) -> Result<DMatrix<f64>, String> {
    let problem = DynamicProblem::new(model, setup, f64::INFINITY, *tol);
    let eval = problem
        .evaluate(&problem.start(), true)
        .map_err(|e| e.reason)?;
    let jac = eval.jacobian.ok_or("the problem returned no Jacobian")?;
    let n = jac.ncols();
    let mut f = DMatrix::zeros(n, n);
    match jac {
        crate::fit::Jacobian::Dense(j) => f = j.tr_mul(&j),
        crate::fit::Jacobian::RowBlocks { blocks, .. } => {
            for b in &blocks {
                let local = b.values.tr_mul(&b.values);
                for (a, &ca) in b.columns.iter().enumerate() {
                    for (c, &cc) in b.columns.iter().enumerate() {
                        f[(ca, cc)] += local[(a, c)];
                    }
                }
            }
        }
    }
    // Never rank on garbage: an overflowed sensitivity (issue 25's release at
    // rest, before the integrator controlled the sensitivities' error) makes
    // entries infinite or NaN, and the marginal and eigenvalues built on them
    // mean nothing.
    if f.iter().any(|v| !v.is_finite()) {
        return Err("the sensitivities of this design do not converge: its Fisher information has non-finite entries".into());
    }
    Ok(f)
}

/// The information on the first `keep` columns once the others are eliminated
/// (estimated alongside, not known): `F_kk - F_kn F_nn^+ F_nk`. The pseudo-inverse
/// of the column-scaled `F_nn` drops directions the data do not inform (they
/// carry no information to pass on).
pub fn marginal(f: &DMatrix<f64>, keep: usize) -> DMatrix<f64> {
    let n = f.nrows();
    if keep >= n {
        return f.clone();
    }
    let m = n - keep;
    let fkk = f.view((0, 0), (keep, keep)).into_owned();
    let fkn = f.view((0, keep), (keep, m)).into_owned();
    let fnn = f.view((keep, keep), (m, m)).into_owned();
    let scale: Vec<f64> = (0..m)
        .map(|i| {
            let d = fnn[(i, i)];
            if d > 0.0 {
                1.0 / d.sqrt()
            } else {
                0.0
            }
        })
        .collect();
    let mut scaled = fnn.clone();
    for i in 0..m {
        for j in 0..m {
            scaled[(i, j)] *= scale[i] * scale[j];
        }
    }
    let eig = SymmetricEigen::new(scaled);
    let top = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
    // F_kn D (D F_nn D)^+ D F_nk, with the pseudo-inverse from the eigenpairs.
    let mut b = fkn.clone();
    for i in 0..keep {
        for j in 0..m {
            b[(i, j)] *= scale[j];
        }
    }
    let mut out = fkk;
    for (k, &lam) in eig.eigenvalues.iter().enumerate() {
        if lam.is_nan() || lam <= EIGEN_THRESHOLD * top {
            continue;
        }
        let v = eig.eigenvectors.column(k);
        let bv = &b * v;
        out -= (&bv * bv.transpose()) / lam;
    }
    // Symmetrise the rounding.
    (&out + out.transpose()) * 0.5
}

/// Predicted uncertainty of the free physical parameters from an information matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Predicted {
    /// Standard deviation per free parameter (parameter unit); infinite where
    /// the information does not reach the parameter.
    pub sd: Vec<f64>,
    /// Eigenvalues of the information in relative units (each parameter scaled by
    /// its value), ascending; zeros for uninformed directions.
    pub relative_eigenvalues: Vec<f64>,
    /// Relative covariance `diag(1/|p|) Cov diag(1/|p|)` (infinite rows where unidentifiable).
    pub relative_covariance: DMatrix<f64>,
}

/// Standard deviations of the free parameters from their information `m` (free
/// parameters only, latency already eliminated); `scales` (positive, e.g. the
/// current values) define the relative units.
/// Relative units put parameters of different size on one footing: the
/// criteria (and the eigenvalue threshold) are invariant to unit changes.
pub fn predict(m: &DMatrix<f64>, scales: &[f64]) -> Predicted {
    let n = m.nrows();
    let scale = scales;
    let mut rel = m.clone();
    for i in 0..n {
        for j in 0..n {
            rel[(i, j)] *= scale[i] * scale[j];
        }
    }
    let eig = SymmetricEigen::new(rel);
    let top = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
    let mut cov = DMatrix::zeros(n, n);
    let mut blind = vec![false; n];
    let mut eigenvalues = vec![];
    for (k, &lam) in eig.eigenvalues.iter().enumerate() {
        let v = eig.eigenvectors.column(k);
        if lam > EIGEN_THRESHOLD * top && top > 0.0 {
            cov += (v * v.transpose()) / lam;
            eigenvalues.push(lam);
        } else {
            eigenvalues.push(0.0);
            // The fitter's rule: parameters loading on a null direction get no error.
            for j in 0..n {
                if v[j].abs() > 0.1 {
                    blind[j] = true;
                }
            }
        }
    }
    eigenvalues.sort_by(f64::total_cmp);
    for j in 0..n {
        if blind[j] {
            for i in 0..n {
                cov[(i, j)] = f64::INFINITY;
                cov[(j, i)] = f64::INFINITY;
            }
        }
    }
    let sd = (0..n)
        .map(|j| {
            if blind[j] {
                f64::INFINITY
            } else {
                cov[(j, j)].max(0.0).sqrt() * scale[j]
            }
        })
        .collect();
    Predicted {
        sd,
        relative_eigenvalues: eigenvalues,
        relative_covariance: cov,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The marginal information is the inverse of the kept block of the
    /// covariance (the block-inverse identity), checked against a direct
    /// Cholesky inverse on an ill-scaled positive definite matrix.
    #[test]
    fn marginal_is_the_inverse_of_the_covariance_block() {
        let n = 6;
        // Pseudo-random entries (a linear congruential sequence), columns
        // scaled over four decades.
        let mut state: u64 = 12345;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut a = DMatrix::zeros(9, n);
        for i in 0..9 {
            for j in 0..n {
                a[(i, j)] = next() * 10f64.powi(j as i32 - 2);
            }
        }
        let f = a.tr_mul(&a);
        let cov = f.clone().cholesky().unwrap().inverse();
        let keep = 3;
        let block = cov.view((0, 0), (keep, keep)).into_owned();
        let m = marginal(&f, keep);
        let product = &m * &block;
        for i in 0..keep {
            for j in 0..keep {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((product[(i, j)] - want).abs() < 1e-9, "{product}");
            }
        }
    }

    /// Standard deviations from `predict` are the square roots of the
    /// covariance diagonal; a parameter with no information gets none.
    #[test]
    fn predict_gives_the_covariance_diagonal_and_flags_blind_parameters() {
        let f = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.0, 1.0, 3.0, 0.0, 0.0, 0.0, 0.0]);
        let p = predict(&f, &[2.0, 0.5, 1.0]);
        let cov = f
            .view((0, 0), (2, 2))
            .into_owned()
            .cholesky()
            .unwrap()
            .inverse();
        assert!((p.sd[0] - cov[(0, 0)].sqrt()).abs() < 1e-12);
        assert!((p.sd[1] - cov[(1, 1)].sqrt()).abs() < 1e-12);
        assert!(p.sd[2].is_infinite());
        assert_eq!(p.relative_eigenvalues[0], 0.0);
    }
}
