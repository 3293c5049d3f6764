//! Estimates with intervals: a fit's parameter covariance carried through any
//! derived quantity by the delta method.

use serde::Serialize;

/// A derived value with its standard error and 95% interval (both absent when
/// no covariance is known, e.g. for a rig file's nominal values).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Estimate {
    /// Value at the fitted (or given) parameters.
    pub value: f64,
    /// Delta-method standard error.
    pub std_err: Option<f64>,
    /// value ± 1.96 std_err (normal: the fits behind it have thousands of degrees of freedom).
    pub ci95: Option<[f64; 2]>,
    /// Unit.
    pub unit: String,
}

impl Estimate {
    /// A value with an optional standard error.
    pub fn new(value: f64, std_err: Option<f64>, unit: &str) -> Self {
        let std_err = std_err.filter(|s| s.is_finite());
        Self {
            value,
            std_err,
            ci95: std_err.map(|s| [value - 1.96 * s, value + 1.96 * s]),
            unit: unit.to_string(),
        }
    }
}

/// Covariance of some of a model's parameters (the free ones of a fit).
#[derive(Debug, Clone, PartialEq)]
pub struct Covariance {
    /// Indices of the covered parameters in the model's parameter vector.
    pub params: Vec<usize>,
    /// Their standard errors.
    pub std_err: Vec<f64>,
    /// Their correlation matrix (row-major, `params.len()` square).
    pub correlation: Vec<Vec<f64>>,
    /// Lower bounds of the covered parameters (a step below one is taken one-sided).
    pub lower: Vec<f64>,
}

impl Covariance {
    /// Standard error of `f(p)` by the delta method: central differences with
    /// a step of one standard error in each covered parameter (the
    /// linearisation the delta method assumes, tested at the scale it claims),
    /// one-sided where the step would cross the parameter's lower bound.
    /// `None` when `f` fails at a perturbed point.
    pub fn propagate(&self, p: &[f64], f: impl Fn(&[f64]) -> Option<f64>) -> Option<f64> {
        let f0 = f(p)?;
        let mut scaled = Vec::with_capacity(self.params.len());
        for (k, &j) in self.params.iter().enumerate() {
            let h = self.std_err[k];
            if !(h > 0.0 && h.is_finite()) {
                scaled.push(0.0);
                continue;
            }
            let mut q = p.to_vec();
            q[j] = p[j] + h;
            let up = f(&q)?;
            // d = (df/dp_j) * se_j
            let d = if p[j] - h >= self.lower[k] {
                q[j] = p[j] - h;
                (up - f(&q)?) / 2.0
            } else {
                up - f0
            };
            scaled.push(d);
        }
        let mut var = 0.0;
        for a in 0..scaled.len() {
            for b in 0..scaled.len() {
                var += scaled[a] * scaled[b] * self.correlation[a][b];
            }
        }
        Some(var.max(0.0).sqrt())
    }

    /// An [`Estimate`] of `f` at `p` (no interval without a covariance, or if `f`
    /// fails at a perturbed point).
    pub fn estimate(
        cov: Option<&Covariance>,
        p: &[f64],
        unit: &str,
        f: impl Fn(&[f64]) -> Option<f64>,
    ) -> Option<Estimate> {
        let value = f(p)?;
        let se = cov.and_then(|c| c.propagate(p, &f));
        Some(Estimate::new(value, se, unit))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delta_method_of_a_linear_function_is_exact() {
        // f = 2 p0 - 3 p1 with se 0.1, 0.2 and correlation 0.5:
        // var = 4*0.01 + 9*0.04 - 2*2*3*0.5*0.1*0.2 = 0.04 + 0.36 - 0.12 = 0.28.
        let cov = Covariance {
            params: vec![0, 1],
            std_err: vec![0.1, 0.2],
            correlation: vec![vec![1.0, 0.5], vec![0.5, 1.0]],
            lower: vec![f64::NEG_INFINITY; 2],
        };
        let se = cov
            .propagate(&[1.0, 2.0, 7.0], |p| Some(2.0 * p[0] - 3.0 * p[1] + p[2]))
            .unwrap();
        assert!((se - 0.28f64.sqrt()).abs() < 1e-12, "{se}");
    }
}
