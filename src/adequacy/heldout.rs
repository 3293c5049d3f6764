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

use crate::fit::dynamic::{DynamicFit, DynamicProblem, FitSetup};
use crate::fit::LeastSquaresProblem;
use crate::model::Model;
use crate::sim::Tolerances;
use nalgebra::{DMatrix, DVector};

/// Whitened residuals of the validation runs of `validation`, in the channel
/// unit (sigma times the whitened weighted residual), per run and channel.
/// `estimation` gives the parameter covariance; `validation` is the fit of
/// the validation runs with the shared parameters held at the estimation's
/// values (its initial states fitted). `None` when either fit has no
/// covariance or the sensitivities cannot be computed.
pub fn whitened_residuals(
    model: &dyn Model,
    estimation: &DynamicFit,
    validation: &DynamicFit,
    tol: &Tolerances,
    dropout_sigmas: f64,
) -> Option<Vec<Vec<Vec<f64>>>> {
    let u = estimation.result.uncertainty.as_ref()?;
    // The shared columns: free physical parameters, then estimated latencies.
    let n_theta = estimation.layout.free.len() + estimation.layout.latency.len();
    let sigma = DMatrix::from_fn(n_theta, n_theta, |a, b| u.covariance[a][b]);
    // Sigma = Q Lambda Q^T; L = Q Lambda^(1/2) (parameters on a bound have zero rows).
    let eig = sigma.clone().symmetric_eigen();
    let mut l = eig.eigenvectors.clone();
    for (k, mut col) in l.column_iter_mut().enumerate() {
        col *= eig.eigenvalues[k].max(0.0).sqrt();
    }
    // The validation setup with the shared parameters free again, to get
    // their sensitivities at the validation solution.
    let mut setup: FitSetup = validation.solved.clone();
    setup.free = estimation.solved.free.clone();
    for (lat, est) in setup.latency.iter_mut().zip(&estimation.solved.latency) {
        lat.free = est.free;
    }
    if setup.latency.len() != estimation.solved.latency.len() {
        return None;
    }
    let problem = DynamicProblem::new(model, &setup, f64::INFINITY, *tol);
    let eval = problem.evaluate(&problem.start(), true).ok()?;
    let jac = eval.jacobian?.to_dense();
    let r = eval.residuals;
    let m = r.len() - setup.priors.len();
    let keep: Vec<bool> = (0..m).map(|i| r[i].abs() <= dropout_sigmas).collect();
    let mask = |mut a: DMatrix<f64>| {
        for (i, k) in keep.iter().enumerate() {
            if !k {
                a.row_mut(i).fill(0.0);
            }
        }
        a
    };
    let j_theta = mask(jac.view((0, 0), (m, n_theta)).into_owned());
    let j_x = mask(
        jac.view((0, n_theta), (m, jac.ncols() - n_theta))
            .into_owned(),
    );
    // G = (I - H_x) J_theta: what the fitted initial states cannot absorb.
    let g = if j_x.ncols() > 0 {
        let svd = j_x.clone().svd(true, false);
        let ux = svd.u.as_ref()?;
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
    let svd = b.svd(true, false);
    let ub = svd.u.as_ref()?;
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
    // Back to channel units, run by run, channel by channel (the problem's row order).
    let mut row = 0;
    Some(
        setup
            .runs
            .iter()
            .map(|run| {
                run.channels
                    .iter()
                    .map(|ch| {
                        let n = ch.values.len();
                        let out = (row..row + n).map(|i| rv[i] * ch.sigma).collect();
                        row += n;
                        out
                    })
                    .collect()
            })
            .collect(),
    )
}
