//! The truth behind a synthetic dataset: MODEL.md's truth model with a slightly
//! stiffening spring, an effect the fitted hierarchy does not contain.

use crate::model::{Model, ParamSpec, SpringPendulum};

/// MODEL.md's truth model (every switch on) whose spring force is
/// `Ft + k r + k3 r^3` instead of `Ft + k r`.
///
/// State `x = [r, theta, r', theta']` (m, rad, m/s, rad/s). Parameters: the
/// truth model's `k, Ft, c_r, c_theta, tau_c, m, m_s, l, g`, then `k3` [N/m^3].
#[derive(Debug, Clone, PartialEq)]
pub struct StiffeningTruth {
    inner: SpringPendulum,
}

/// Number of parameters of [`StiffeningTruth`].
pub const N_TRUTH_PARAMS: usize = 10;
const N_INNER: usize = 9;
const M: usize = 5;
const MS: usize = 6;
const K3: usize = 9;

impl Default for StiffeningTruth {
    fn default() -> Self {
        Self::new()
    }
}

impl StiffeningTruth {
    /// The model (there is one: every switch on plus stiffening).
    pub fn new() -> Self {
        Self {
            inner: SpringPendulum::truth(),
        }
    }

    /// Spring force [N] at stretch `r` [m] with parameters `p`: `Ft + k r + k3 r^3`
    /// once the spring has opened, i.e. for `r > 0`.
    pub fn spring_force(p: &[f64], r: f64) -> f64 {
        p[1] + p[0] * r + p[K3] * r * r * r
    }

    /// Static equilibrium stretch [m]: `Ft + k r + k3 r^3 = mu g` with mu = m + m_s/2,
    /// solved by Newton's method from the linear solution (the cubic is monotone
    /// for k, k3 >= 0, so the root is unique); converged to 1e-15 m.
    pub fn static_stretch(p: &[f64]) -> f64 {
        let target = (p[M] + p[MS] / 2.0) * p[8];
        let mut r = (target - p[1]) / p[0];
        for _ in 0..50 {
            let f = Self::spring_force(p, r) - target;
            let df = p[0] + 3.0 * p[K3] * r * r;
            let step = f / df;
            r -= step;
            if step.abs() < 1e-15 {
                break;
            }
        }
        r
    }
}

impl Model for StiffeningTruth {
    fn name(&self) -> String {
        "truth+stiffening".into()
    }

    fn state_names(&self) -> &'static [&'static str] {
        self.inner.state_names()
    }

    fn parameters(&self) -> Vec<ParamSpec> {
        let mut specs = self.inner.parameters();
        specs.push(ParamSpec {
            name: "k3",
            unit: "N/m^3",
            lower: 0.0,
            upper: f64::INFINITY,
            rig_constant: false,
        });
        specs
    }

    fn rhs(&self, x: &[f64], p: &[f64], dx: &mut [f64]) {
        self.inner.rhs(x, &p[..N_INNER], dx);
        let big_m = p[M] + p[MS] / 3.0;
        dx[2] -= p[K3] * x[0].powi(3) / big_m;
    }

    fn observed_state(&self, channel: &str) -> Option<usize> {
        self.inner.observed_state(channel)
    }

    fn jacobians(&self, x: &[f64], p: &[f64], dfdx: &mut [f64], dfdp: &mut [f64]) {
        let mut inner_p = [0.0; 4 * N_INNER];
        self.inner.jacobians(x, &p[..N_INNER], dfdx, &mut inner_p);
        let big_m = p[M] + p[MS] / 3.0;
        let r = x[0];
        let cubic = p[K3] * r * r * r;
        // d/dr of -k3 r^3 / M.
        dfdx[8] -= 3.0 * p[K3] * r * r / big_m;
        for i in 0..4 {
            dfdp[i * N_TRUTH_PARAMS..i * N_TRUTH_PARAMS + N_INNER]
                .copy_from_slice(&inner_p[i * N_INNER..(i + 1) * N_INNER]);
            dfdp[i * N_TRUTH_PARAMS + K3] = 0.0;
        }
        let row = 2 * N_TRUTH_PARAMS;
        dfdp[row + K3] = -r * r * r / big_m;
        // -k3 r^3 / M with M = m + m_s/3.
        dfdp[row + M] += cubic / (big_m * big_m);
        dfdp[row + MS] += cubic / (3.0 * big_m * big_m);
    }

    fn energy(&self, x: &[f64], p: &[f64]) -> Option<f64> {
        let e = self.inner.energy(x, &p[..N_INNER])?;
        Some(e + 0.25 * p[K3] * x[0].powi(4))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::fd_jacobians;

    const P: [f64; N_TRUTH_PARAMS] = [
        171.6, 5.79, 0.14, 0.01, 0.003, 1.815, 0.1445, 0.333, 9.81, 230.0,
    ];

    #[test]
    fn exact_jacobians_match_central_differences() {
        let model = StiffeningTruth::new();
        for x in [[0.09, -0.2, 0.3, 0.7], [0.05, 0.1, -0.2, 1e-4]] {
            let (mut ax, mut ap) = (vec![0.0; 16], vec![0.0; 40]);
            let (mut nx, mut np) = (vec![0.0; 16], vec![0.0; 40]);
            model.jacobians(&x, &P, &mut ax, &mut ap);
            fd_jacobians(&model, &x, &P, &mut nx, &mut np);
            for (a, n) in ax.iter().zip(&nx).chain(ap.iter().zip(&np)) {
                assert!((a - n).abs() <= 1e-6 * (1.0 + a.abs()), "{a} vs {n}");
            }
        }
    }

    #[test]
    fn static_stretch_balances_the_spring_and_is_an_equilibrium() {
        let model = StiffeningTruth::new();
        let rs = StiffeningTruth::static_stretch(&P);
        let mut dx = [0.0; 4];
        model.rhs(&[rs, 0.0, 0.0, 0.0], &P, &mut dx);
        assert!(dx.iter().all(|d| d.abs() < 1e-12), "{dx:?}");
        // Stiffening shortens the stretch relative to the linear spring.
        let linear = ((P[M] + P[MS] / 2.0) * P[8] - P[1]) / P[0];
        assert!(rs < linear && linear - rs < 1e-3, "{rs} {linear}");
    }
}
