//! Distribution functions for every test and interval in the crate: one home, so
//! one rule for the edge cases.
//!
//! The rule: with no degrees of freedom (or an undefined statistic) the answer is
//! NaN, never a stand-in number; a caller that can do without it says why.
//! Upper tails come from the survival functions, not `1 - cdf`, so p-values far
//! below machine epsilon stay representable (a residual test over thousands of
//! samples produces them).

use statrs::distribution::{ChiSquared, ContinuousCDF, FisherSnedecor, Normal, StudentsT};

/// Quantile of Student's t with `dof` degrees of freedom (NaN for dof = 0).
pub fn t_quantile(p: f64, dof: usize) -> f64 {
    match StudentsT::new(0.0, 1.0, dof as f64) {
        Ok(t) if dof > 0 => t.inverse_cdf(p),
        _ => f64::NAN,
    }
}

/// Half-width multiplier of a two-sided 95 % t interval, t_{0.975, dof} (NaN for dof = 0).
pub fn t975(dof: usize) -> f64 {
    t_quantile(0.975, dof)
}

/// Two-sided p-value of a t statistic (NaN for dof = 0 or a non-finite statistic).
pub fn t_two_sided_p(t: f64, dof: usize) -> f64 {
    match StudentsT::new(0.0, 1.0, dof as f64) {
        Ok(d) if dof > 0 && t.is_finite() => 2.0 * d.sf(t.abs()),
        _ => f64::NAN,
    }
}

/// Upper-tail probability `P(F >= f)` of an F(d1, d2) statistic; 1 for f <= 0, NaN
/// when a dof is zero or f is not finite.
pub fn f_upper_p(f: f64, d1: usize, d2: usize) -> f64 {
    match FisherSnedecor::new(d1 as f64, d2 as f64) {
        Ok(d) if d1 > 0 && d2 > 0 && f.is_finite() => d.sf(f.max(0.0)),
        _ => f64::NAN,
    }
}

/// Upper tail `P(X >= x)` of a chi-square with `dof > 0` degrees of freedom (NaN otherwise).
pub fn chi_square_upper_p(x: f64, dof: f64) -> f64 {
    match ChiSquared::new(dof) {
        Ok(d) if dof > 0.0 && !x.is_nan() => d.sf(x.max(0.0)),
        _ => f64::NAN,
    }
}

/// Standard normal quantile.
pub fn normal_quantile(p: f64) -> f64 {
    Normal::new(0.0, 1.0)
        .map(|d| d.inverse_cdf(p))
        .unwrap_or(f64::NAN)
}

/// Upper tail `P(Z >= z)` of the standard normal (from its survival function).
pub fn normal_sf(z: f64) -> f64 {
    Normal::new(0.0, 1.0).map(|d| d.sf(z)).unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tabulated_values_and_the_one_dof_zero_rule() {
        // Tables: t_{0.975,10} = 2.228139, F_{0.95}(1,10) = 4.964603,
        // chi2_{0.95}(3) = 7.814728, z_{0.975} = 1.959964.
        assert!((t975(10) - 2.228_139).abs() < 1e-5);
        assert!((f_upper_p(4.964_603, 1, 10) - 0.05).abs() < 1e-6);
        assert!((chi_square_upper_p(7.814_728, 3.0) - 0.05).abs() < 1e-6);
        assert!((normal_quantile(0.975) - 1.959_964).abs() < 1e-6);
        assert!((normal_sf(1.959_964) - 0.025).abs() < 1e-7);
        assert!((t_two_sided_p(2.228_139, 10) - 0.05).abs() < 1e-6);
        assert!(t975(0).is_nan() && t_two_sided_p(1.0, 0).is_nan());
        assert!(f_upper_p(1.0, 0, 5).is_nan() && chi_square_upper_p(1.0, 0.0).is_nan());
        assert_eq!(f_upper_p(-1.0, 2, 5), 1.0);
    }

    #[test]
    fn tails_stay_representable_far_below_machine_epsilon() {
        // 1 - cdf would round to 0 here; the survival function does not.
        let p = chi_square_upper_p(400.0, 10.0);
        assert!(p > 0.0 && p < 1e-70, "{p}");
        let q = f_upper_p(500.0, 3, 1000);
        assert!(q > 0.0 && q < 1e-100, "{q}");
    }
}
