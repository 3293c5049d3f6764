//! The held-out test with the estimation uncertainty carried along.
//!
//! A validation run is re-simulated with the parameters estimated from the
//! other runs, its own initial state fitted. Those parameters are uncertain
//! (covariance `Sigma` from the estimation fit), and their error leaves a
//! smooth residual `-J_theta d_theta` on top of the noise, which a whiteness
//! test over thousands of samples flags although the model is right. So the
//! validation residual is judged against its actual covariance
//!
//! `C = I + G Sigma G^T` (weighted residuals, unit noise),
//!
//! with `G` the validation run's exact sensitivities to the shared
//! parameters (from the simulator's forward sensitivities, weighted by
//! 1/sigma) with the part its own fitted initial state absorbs projected out.
//! The statistics are computed on the whitened residual `w = C^(-1/2) r`:
//! with `G L = U S V^T` (`Sigma = L L^T`),
//! `w = r - U diag(1 - 1/sqrt(1 + s_k^2)) U^T r`, so `|w|^2 = r^T C^-1 r`
//! follows chi-square with N - (initial states) degrees of freedom and `w`
//! is white when the model is right: the rule's stated false-rejection rate
//! holds. Only the `rank(Sigma)` directions the parameter uncertainty can
//! produce are shrunk, each by how much that uncertainty explains, so a
//! missing effect whose signature is not a small parameter change still shows.
//! Drop-out rows (|r| above the drop-out threshold) are left out of the
//! projection and keep their raw residual (the verdict drops them anyway).
//!
//! This module is the statistic alone: residuals, sensitivities and the
//! covariance come in as plain vectors and matrices. Computing the
//! sensitivities at the validation solution is a fit-layer job done by
//! `investigate::heldout`.

use super::AdequacyError;
use nalgebra::{DMatrix, DVector};

/// The whitened residual `w = C^(-1/2) r` of one validation fit, in weighted
/// units (residual / sigma), row for row with `r`.
///
/// - `r`: the validation fit's weighted residuals (m rows, unit noise);
/// - `j_theta`: m x n_theta sensitivities of those rows to the shared
///   parameters (weighted like `r`);
/// - `j_x`: m x n_x sensitivities to what the validation fit itself estimated
///   (its initial states); their span is projected out, since that fit
///   absorbs it;
/// - `sigma`: n_theta x n_theta covariance of the shared parameters from the
///   estimation fit (positive semi-definite; zero rows for parameters on a
///   bound);
/// - `dropout_sigmas`: rows with |r| above it are left out of the projection
///   and keep their raw value.
pub fn whiten(
    r: &[f64],
    j_theta: &DMatrix<f64>,
    j_x: &DMatrix<f64>,
    sigma: &DMatrix<f64>,
    dropout_sigmas: f64,
) -> Result<Vec<f64>, AdequacyError> {
    let m = r.len();
    let rows = |what, a: &DMatrix<f64>| {
        if a.nrows() == m {
            Ok(())
        } else {
            Err(AdequacyError::LengthMismatch {
                what,
                left: m,
                right: a.nrows(),
            })
        }
    };
    rows("held-out residuals vs parameter sensitivities", j_theta)?;
    rows("held-out residuals vs initial-state sensitivities", j_x)?;
    let n_theta = j_theta.ncols();
    if sigma.nrows() != n_theta || sigma.ncols() != n_theta {
        return Err(AdequacyError::LengthMismatch {
            what: "parameter covariance vs sensitivity columns",
            left: n_theta,
            right: sigma.nrows().max(sigma.ncols()),
        });
    }
    // Sigma = Q Lambda Q^T; L = Q Lambda^(1/2) (negative rounding noise in
    // Lambda clipped to zero: the covariance is semi-definite by construction).
    let eig = sigma.clone().symmetric_eigen();
    let mut l = eig.eigenvectors.clone();
    for (k, mut col) in l.column_iter_mut().enumerate() {
        col *= eig.eigenvalues[k].max(0.0).sqrt();
    }
    let keep: Vec<bool> = r.iter().map(|v| v.abs() <= dropout_sigmas).collect();
    let mask = |mut a: DMatrix<f64>| {
        for (i, k) in keep.iter().enumerate() {
            if !k {
                a.row_mut(i).fill(0.0);
            }
        }
        a
    };
    let j_theta = mask(j_theta.clone());
    let j_x = mask(j_x.clone());
    // G = (I - H_x) J_theta: what the fitted initial states cannot absorb.
    let g = if j_x.ncols() > 0 {
        let svd =
            crate::svd::bounded_svd(j_x, true, false).ok_or(AdequacyError::NotDecomposable {
                what: "held-out initial-state sensitivities",
            })?;
        let ux = svd.u.as_ref().expect("U was requested");
        let smax = svd.singular_values.max();
        let cols: Vec<usize> = (0..svd.singular_values.len())
            .filter(|&k| svd.singular_values[k] > 1e-12 * smax)
            .collect();
        let ux = ux.select_columns(&cols);
        &j_theta - &ux * (ux.transpose() * &j_theta)
    } else {
        j_theta
    };
    let b = g * l;
    let svd = crate::svd::bounded_svd(b, true, false).ok_or(AdequacyError::NotDecomposable {
        what: "held-out parameter sensitivities",
    })?;
    let ub = svd.u.as_ref().expect("U was requested");
    let mut rv = DVector::from_iterator(m, (0..m).map(|i| if keep[i] { r[i] } else { 0.0 }));
    let coef = ub.transpose() * &rv;
    let mut shrink = DVector::zeros(coef.len());
    for k in 0..coef.len() {
        let s = svd.singular_values[k];
        shrink[k] = coef[k] * (1.0 - 1.0 / (1.0 + s * s).sqrt());
    }
    rv -= ub * shrink;
    for i in 0..m {
        if !keep[i] {
            rv[i] = r[i];
        }
    }
    Ok(rv.iter().copied().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Small deterministic pseudo-random numbers for the test matrices.
    fn filler(seed: u64) -> impl FnMut() -> f64 {
        let mut x = seed;
        move || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        }
    }

    #[test]
    fn squared_norm_is_the_mahalanobis_distance() {
        // Without initial states, |w|^2 must equal r^T C^-1 r with
        // C = I + J Sigma J^T, computed here by a dense inverse (independent
        // of the SVD route the function takes).
        let (m, n) = (12, 3);
        let mut f = filler(7);
        let j = DMatrix::from_fn(m, n, |_, _| f());
        let a = DMatrix::from_fn(n, n, |_, _| f());
        let sigma = &a * a.transpose() * 4.0;
        let r: Vec<f64> = (0..m).map(|_| f()).collect();
        let w = whiten(&r, &j, &DMatrix::zeros(m, 0), &sigma, f64::INFINITY).unwrap();
        let c = DMatrix::identity(m, m) + &j * &sigma * j.transpose();
        let rv = DVector::from_column_slice(&r);
        let expected = (rv.transpose() * c.try_inverse().unwrap() * &rv)[(0, 0)];
        let got: f64 = w.iter().map(|v| v * v).sum();
        assert!(
            (got - expected).abs() < 1e-12 * expected,
            "{got} vs {expected}"
        );
    }

    #[test]
    fn directions_the_initial_state_absorbs_are_not_shrunk() {
        // A parameter whose sensitivity lies in the initial states' span
        // leaves nothing to whiten: w = r.
        let m = 8;
        let mut f = filler(3);
        let jx = DMatrix::from_fn(m, 2, |_, _| f());
        let jt = &jx * DMatrix::from_row_slice(2, 1, &[0.3, -1.2]);
        let r: Vec<f64> = (0..m).map(|_| f()).collect();
        let sigma = DMatrix::from_element(1, 1, 9.0);
        let w = whiten(&r, &jt, &jx, &sigma, f64::INFINITY).unwrap();
        for (a, b) in w.iter().zip(&r) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn dropouts_keep_their_raw_residual_and_shapes_are_checked() {
        let m = 5;
        let j = DMatrix::from_element(m, 1, 1.0);
        let r = vec![0.1, -0.2, 50.0, 0.3, 0.0];
        let w = whiten(
            &r,
            &j,
            &DMatrix::zeros(m, 0),
            &DMatrix::from_element(1, 1, 1.0),
            5.0,
        )
        .unwrap();
        assert_eq!(w[2], 50.0);
        assert!(
            w[0] != 0.1,
            "an inlier is shrunk along the parameter direction"
        );
        let bad = whiten(
            &r[..4],
            &j,
            &DMatrix::zeros(m, 0),
            &DMatrix::zeros(1, 1),
            5.0,
        );
        assert!(matches!(bad, Err(AdequacyError::LengthMismatch { .. })));
    }
}
