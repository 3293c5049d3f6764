//! The fit-layer half of the held-out test with the estimation uncertainty
//! carried along: the validation run's exact sensitivities to the shared
//! parameters at its solution, handed with the estimation covariance to
//! [`crate::adequacy::heldout::whiten`] (the statistic and its derivation are
//! documented there).

use crate::adequacy::heldout::whiten;
use crate::fit::dynamic::{DynamicFit, DynamicProblem, FitSetup};
use crate::fit::LeastSquaresProblem;
use crate::model::Model;
use crate::sim::Tolerances;
use nalgebra::DMatrix;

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
    // Prior rows (the pull test as pseudo-observations) are not data.
    let m = r.len() - setup.n_prior_rows();
    if jac.ncols() < n_theta {
        return None;
    }
    let j_theta = jac.view((0, 0), (m, n_theta)).into_owned();
    let j_x = jac
        .view((0, n_theta), (m, jac.ncols() - n_theta))
        .into_owned();
    let rv = whiten(&r.as_slice()[..m], &j_theta, &j_x, &sigma, dropout_sigmas).ok()?;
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
