//! Small statistics helpers shared by the calibration fits.

use serde::Serialize;

/// An estimate with its standard error and a two-sided confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// Point estimate [unit of the quantity].
    pub value: f64,
    /// Standard error [same unit] (NaN when there are no residual degrees of freedom).
    pub std_error: f64,
    /// Lower confidence limit [same unit] (for a pull-test Ft, cut at its lower bound).
    pub ci_low: f64,
    /// Upper confidence limit [same unit].
    pub ci_high: f64,
}

impl Estimate {
    /// value +- t_{(1+confidence)/2, dof} * se (NaN limits when dof = 0).
    pub fn with_t(value: f64, std_error: f64, dof: usize, confidence: f64) -> Estimate {
        let t = t_quantile((1.0 + confidence) / 2.0, dof);
        Estimate {
            value,
            std_error,
            ci_low: value - t * std_error,
            ci_high: value + t * std_error,
        }
    }

    /// True when `x` lies inside the confidence interval.
    pub fn covers(&self, x: f64) -> bool {
        self.ci_low <= x && x <= self.ci_high
    }
}

pub use crate::dist::{f_upper_p, t_quantile, t_two_sided_p};
