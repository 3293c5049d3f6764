//! A covariance that survives model error: the sandwich `H^-1 Omega H^-1`
//! with the scores summed over blocks of time (the cluster-robust form of
//! Liang and Zeger, the clusters being consecutive stretches of a record).
//!
//! The usual covariance `s^2 (J^T J)^-1` assumes residuals independent from
//! sample to sample. An inadequate model leaves coloured residuals (a phase
//! drift, a missing mode): neighbouring samples then carry the same error,
//! and that covariance is too narrow by roughly the square root of the
//! residuals' correlation length in samples. Summing the scores
//! `g_i = J_i^T psi(r_i)` within blocks long against that correlation length
//! before taking their outer products lets any correlation inside a block
//! count, whatever its form; blocks are cut in time and hold every channel's
//! rows of their samples, so the correlation between channels counts too.
//! With adequate residuals (white, at the noise) it agrees with the usual
//! covariance to within its own sampling noise.

use nalgebra::{DMatrix, DVector};

/// Blocks of time each run is cut into: long against a misfit's correlation
/// (a record of 30 s gives blocks of 3 s, several swing periods), and enough
/// of them across runs for the outer products to average.
pub const BLOCKS_PER_RUN: usize = 10;

/// The sandwich covariance of the columns `cols` of the weighted Jacobian
/// (m x n, rows = weighted residuals) at the solution, with the robust
/// loss's `psi` (`weights[i] = rho'(r_i^2)`) and `cluster[i]` the time block
/// of row `i` (`n_clusters` of them). Solved through the Cholesky factor of
/// `H = J^T W J`, never inverted; `None` when `H` is not positive definite
/// or there are fewer than two blocks.
pub fn block_sandwich(
    jacobian: &DMatrix<f64>,
    residuals: &DVector<f64>,
    weights: &[f64],
    cluster: &[usize],
    n_clusters: usize,
    cols: &[usize],
) -> Option<DMatrix<f64>> {
    let p = cols.len();
    if p == 0 || n_clusters < 2 {
        return None;
    }
    let mut h = DMatrix::<f64>::zeros(p, p);
    let mut scores = DMatrix::<f64>::zeros(p, n_clusters);
    for i in 0..jacobian.nrows() {
        let (w, r) = (weights[i], residuals[i]);
        for (a, &ca) in cols.iter().enumerate() {
            let ja = jacobian[(i, ca)];
            if ja == 0.0 {
                continue;
            }
            scores[(a, cluster[i])] += ja * w * r;
            for (b, &cb) in cols.iter().enumerate().skip(a) {
                h[(a, b)] += ja * w * jacobian[(i, cb)];
            }
        }
    }
    for a in 0..p {
        for b in 0..a {
            h[(a, b)] = h[(b, a)];
        }
    }
    let g = n_clusters as f64;
    // Small-sample correction of the cluster sum: G / (G - 1).
    let omega = &scores * scores.transpose() * (g / (g - 1.0));
    let chol = h.cholesky()?;
    let left = chol.solve(&omega);
    let cov = chol.solve(&left.transpose());
    Some((&cov + cov.transpose()) * 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_distr::{Distribution, Normal};

    /// A straight line fitted to `n` points: the usual and the sandwich
    /// variances of the slope, with residuals `e`.
    fn slope_variances(e: &[f64], blocks: usize) -> (f64, f64) {
        let n = e.len();
        let x: Vec<f64> = (0..n).map(|i| i as f64 / n as f64 - 0.5).collect();
        let j = DMatrix::from_fn(n, 2, |i, c| if c == 0 { 1.0 } else { x[i] });
        // Least-squares residuals of e on the line (the fit's own residuals).
        let coef = j
            .clone()
            .svd(true, true)
            .solve(&DVector::from_row_slice(e), 1e-14)
            .unwrap();
        let r = DVector::from_row_slice(e) - &j * coef;
        let s2 = r.norm_squared() / (n - 2) as f64;
        let unit = DVector::from_row_slice(&[0.0, 1.0]);
        let usual = s2 * (j.transpose() * &j).cholesky().unwrap().solve(&unit)[1];
        let cluster: Vec<usize> = (0..n).map(|i| i * blocks / n).collect();
        let w = vec![1.0; n];
        let cov = block_sandwich(&j, &r, &w, &cluster, blocks, &[0, 1]).unwrap();
        (usual, cov[(1, 1)])
    }

    #[test]
    fn white_residuals_give_the_usual_variance_within_its_sampling_noise() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let noise = Normal::new(0.0, 1.0).unwrap();
        let mut ratios = vec![];
        for _ in 0..200 {
            let e: Vec<f64> = (0..2000).map(|_| noise.sample(&mut rng)).collect();
            let (usual, sandwich) = slope_variances(&e, 20);
            ratios.push(sandwich / usual);
        }
        let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
        // With 20 blocks the ratio scatters by about sqrt(2/20) = 0.32 per
        // draw; the mean of 200 by 0.022: 5 of those.
        assert!((mean - 1.0).abs() < 0.11, "mean ratio {mean}");
    }

    #[test]
    fn correlated_residuals_widen_it_by_the_correlation_length() {
        // AR(1) with phi = 0.9: the variance of a mean grows by
        // (1 + phi) / (1 - phi) = 19 against white noise of the same variance.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let phi: f64 = 0.9;
        let mut ratios = vec![];
        for _ in 0..100 {
            let mut e = vec![0.0; 4000];
            for i in 1..e.len() {
                e[i] = phi * e[i - 1] + rng.gen::<f64>() - 0.5;
            }
            let (usual, sandwich) = slope_variances(&e, 20);
            ratios.push(sandwich / usual);
        }
        let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
        let expected = (1.0 + phi) / (1.0 - phi);
        assert!(
            (mean / expected - 1.0).abs() < 0.25,
            "mean ratio {mean}, expected about {expected}"
        );
    }
}
