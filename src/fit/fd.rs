//! Finite-difference Jacobians: for checking analytic Jacobians in tests and for
//! problems without one.
//!
//! Step rule: `h_j = eps^(1/3) * |p_j|`, or `eps^(1/3)` if `p_j = 0`
//! (eps = 2.2e-16, so eps^(1/3) = 6.1e-6), rounded so that `p_j + h_j` is exactly
//! representable. That balances the O(h^2) truncation error of the central
//! difference `(f(p + h) - f(p - h)) / 2h` against the O(eps / h) rounding error,
//! giving about 10 correct digits for smooth, well-scaled functions. If one side
//! of the central stencil would leave the box, the one-sided second-order formula
//! `(-3 f(p) + 4 f(p + h) - f(p + 2h)) / 2h` (or its mirror) is used instead.

use nalgebra::{DMatrix, DVector};

use super::{Bounds, EvalFailure, Evaluation, LeastSquaresProblem};

/// The relative step `eps^(1/3)`.
pub fn relative_step() -> f64 {
    f64::EPSILON.cbrt()
}

/// Jacobian of `f` at `p` by finite differences (rule in the module docs). `f`
/// returns the residual vector; `bounds`, if given, keeps every evaluation point
/// inside the box. Costs 2 evaluations per parameter (one more per one-sided column).
pub fn jacobian<F>(
    f: F,
    p: &DVector<f64>,
    bounds: Option<&Bounds>,
) -> Result<DMatrix<f64>, EvalFailure>
where
    F: Fn(&DVector<f64>) -> Result<DVector<f64>, EvalFailure>,
{
    let n = p.len();
    let mut f0: Option<DVector<f64>> = None;
    let mut cols: Vec<DVector<f64>> = Vec::with_capacity(n);
    for j in 0..n {
        let raw = if p[j] == 0.0 {
            relative_step()
        } else {
            relative_step() * p[j].abs()
        };
        let (lo, hi) = match bounds {
            Some(b) => (b.lower[j], b.upper[j]),
            None => (f64::NEG_INFINITY, f64::INFINITY),
        };
        let mut q = p.clone();
        let col = if p[j] + raw <= hi && p[j] - raw >= lo {
            q[j] = p[j] + raw;
            let h = q[j] - p[j];
            let fp = f(&q)?;
            q[j] = p[j] - h;
            let fm = f(&q)?;
            (fp - fm) / (2.0 * h)
        } else {
            // One-sided, towards the interior.
            let sign = if p[j] + 2.0 * raw <= hi { 1.0 } else { -1.0 };
            q[j] = p[j] + sign * raw;
            let h = q[j] - p[j];
            let f1 = f(&q)?;
            q[j] = p[j] + 2.0 * h;
            let f2 = f(&q)?;
            if f0.is_none() {
                f0 = Some(f(p)?);
            }
            let base = f0.as_ref().expect("set above");
            (f1 * 4.0 - base * 3.0 - f2) / (2.0 * h)
        };
        cols.push(col);
    }
    let m = cols.first().map_or(0, |c| c.len());
    Ok(DMatrix::from_fn(m, n, |i, j| cols[j][i]))
}

/// Wraps a problem so that its Jacobian comes from [`jacobian`] (the inner
/// problem is only asked for residuals).
pub struct FiniteDifference<P> {
    /// The wrapped problem.
    pub inner: P,
    /// Box the stencil must stay inside (use the fit's bounds).
    pub bounds: Option<Bounds>,
}

impl<P: LeastSquaresProblem> LeastSquaresProblem for FiniteDifference<P> {
    fn n_params(&self) -> usize {
        self.inner.n_params()
    }
    fn n_residuals(&self) -> usize {
        self.inner.n_residuals()
    }
    fn evaluate(&self, p: &DVector<f64>, want_jacobian: bool) -> Result<Evaluation, EvalFailure> {
        let residuals = self.inner.evaluate(p, false)?.residuals;
        let jacobian = if want_jacobian {
            Some(
                jacobian(
                    |q| self.inner.evaluate(q, false).map(|e| e.residuals),
                    p,
                    self.bounds.as_ref(),
                )?
                .into(),
            )
        } else {
            None
        };
        Ok(Evaluation {
            residuals,
            jacobian,
        })
    }
}

/// Largest entry-wise discrepancy `|a_ij - b_ij| / max_i |a_ij|` between two
/// Jacobians: each error relative to the largest entry of its column of `a`
/// (finite differences are accurate relative to the column's scale, not for
/// entries many decades below it).
pub fn max_relative_discrepancy(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    let mut worst: f64 = 0.0;
    for j in 0..a.ncols() {
        let colmax = a.column(j).amax().max(f64::MIN_POSITIVE);
        for i in 0..a.nrows() {
            worst = worst.max((a[(i, j)] - b[(i, j)]).abs() / colmax);
        }
    }
    worst
}

/// Discrepancy of an analytic Jacobian `a` from the finite-difference one `b`
/// computed by [`jacobian`] at `p`, net of what finite differences cannot resolve:
/// for each entry, `max(0, |a_ij - b_ij| - 10 eps max_k |r_k| / h_j) / max_i |a_ij|`,
/// where `r` are the residuals at `p` and `h_j` the step of the rule above
/// (rounding of the residuals, `eps |r|`, is amplified by `1/h_j`). A correct
/// analytic Jacobian gives values around 1e-9 or below.
pub fn check_jacobian(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    residuals: &DVector<f64>,
    p: &DVector<f64>,
) -> f64 {
    let rmax = residuals.amax();
    let mut worst: f64 = 0.0;
    for j in 0..a.ncols() {
        let h = if p[j] == 0.0 {
            relative_step()
        } else {
            relative_step() * p[j].abs()
        };
        let allowance = 10.0 * f64::EPSILON * rmax / h;
        let colmax = a.column(j).amax().max(f64::MIN_POSITIVE);
        for i in 0..a.nrows() {
            let e = ((a[(i, j)] - b[(i, j)]).abs() - allowance).max(0.0);
            worst = worst.max(e / colmax);
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn central_difference_of_smooth_function_has_ten_digits() {
        let f = |p: &DVector<f64>| {
            Ok(DVector::from_vec(vec![
                p[0].sin() * p[1],
                (p[0] * p[1]).exp(),
                p[1].powi(3),
            ]))
        };
        let p = DVector::from_vec(vec![0.7, -1.3]);
        let j = jacobian(f, &p, None).unwrap();
        let exact = DMatrix::from_row_slice(
            3,
            2,
            &[
                p[0].cos() * p[1],
                p[0].sin(),
                p[1] * (p[0] * p[1]).exp(),
                p[0] * (p[0] * p[1]).exp(),
                0.0,
                3.0 * p[1] * p[1],
            ],
        );
        assert!(max_relative_discrepancy(&exact, &j) < 1e-9);
    }

    #[test]
    fn one_sided_stencil_stays_inside_bounds() {
        let f = |p: &DVector<f64>| {
            assert!(p[0] >= 0.0, "stencil left the box");
            Ok(DVector::from_vec(vec![p[0].sqrt() + p[0] * p[0]]))
        };
        let p = DVector::from_vec(vec![0.0]);
        let b = Bounds::new(vec![0.0], vec![1.0]).unwrap();
        let j = jacobian(f, &DVector::from_vec(vec![0.25]), Some(&b)).unwrap();
        assert!((j[(0, 0)] - (1.0 + 0.5)).abs() < 1e-8);
        // At the bound itself the stencil goes inwards only (sqrt is infinite-slope
        // at 0, so only check that it stays inside and is finite).
        let j0 = jacobian(f, &p, Some(&b)).unwrap();
        assert!(j0[(0, 0)].is_finite());
    }
}
