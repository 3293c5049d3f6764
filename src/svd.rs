//! A singular value decomposition that always returns. nalgebra's `svd`
//! iterates until it converges and has no iteration limit: on a matrix with
//! a NaN or an infinity it never does, and a fit whose Jacobian went
//! non-finite (a stiff refit in a Monte-Carlo loop) hung there. Here such a
//! matrix, or one whose iteration does not converge within a generous limit,
//! gives `None`, and the caller reports the missing analysis.

use nalgebra::{DMatrix, Dyn, SVD};

/// Sweeps allowed per column: the implicit-shift QR iteration converges in
/// a few sweeps per singular value on any finite matrix, so this limit is
/// reached only by a matrix the iteration cannot resolve.
const SWEEPS_PER_COLUMN: usize = 100;

/// The SVD of `a` (with U and/or V as asked), or `None` when `a` holds a
/// non-finite entry or the iteration does not converge.
pub fn bounded_svd(
    a: DMatrix<f64>,
    compute_u: bool,
    compute_v: bool,
) -> Option<SVD<f64, Dyn, Dyn>> {
    if !a.iter().all(|v| v.is_finite()) {
        return None;
    }
    let limit = SWEEPS_PER_COLUMN * a.nrows().min(a.ncols()).max(1);
    a.try_svd(compute_u, compute_v, f64::EPSILON, limit)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_finite_matrix_is_decomposed_and_rebuilt() {
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.5]);
        let svd = bounded_svd(a.clone(), true, true).expect("finite");
        let back = svd.recompose().expect("U and V were computed");
        assert!((back - a).amax() < 1e-12);
    }

    #[test]
    fn a_matrix_with_a_nan_or_an_infinity_gives_none_at_once() {
        for bad in [f64::NAN, f64::INFINITY] {
            let a = DMatrix::from_row_slice(2, 2, &[1.0, bad, 0.0, 1.0]);
            assert!(bounded_svd(a, false, true).is_none());
        }
    }
}
