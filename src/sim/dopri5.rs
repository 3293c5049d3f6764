//! Dormand-Prince 5(4) with its 4th-order dense output, step control as in
//! Hairer, Norsett & Wanner, "Solving Ordinary Differential Equations I",
//! 2nd ed., Springer 1993, section II.4-II.6 (the code DOPRI5).
//!
//! Written here because no well-kept crate offers what the fitter needs in one
//! piece: dense output at arbitrary sample times, error control restricted to
//! the leading components (the state, not its sensitivities), allocation-free
//! stepping, and step statistics.

/// Relative and absolute tolerances; a component is accurate when its local
/// error is below `atol + rtol * |y|` (in the component's own unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance (dimensionless).
    pub rtol: f64,
    /// Absolute tolerance (unit of each component).
    pub atol: f64,
    /// Give up after this many steps.
    pub max_steps: usize,
}

impl Default for Tolerances {
    fn default() -> Self {
        Self {
            rtol: 1e-9,
            atol: 1e-12,
            max_steps: 2_000_000,
        }
    }
}

/// Work counters of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Stats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub rhs_evals: usize,
}

/// Why an integration stopped early.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntegrationError {
    /// The step size fell below round-off level: the solution is singular or blows up.
    #[error("step size underflow at t = {t} s (the solution blows up or is singular there)")]
    StepSizeUnderflow {
        /// Time reached [s].
        t: f64,
    },
    /// More steps than `max_steps`.
    #[error("more than {max_steps} steps needed (stopped at t = {t} s)")]
    TooManySteps {
        /// Time reached [s].
        t: f64,
        /// The limit.
        max_steps: usize,
    },
    /// Output times out of order or before the start.
    #[error("output times must be non-decreasing and not before the start time")]
    BadOutputTimes,
}

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Integrate `y' = f(t, y)` from `(t0, y0)` and write `y` at every time of
/// `t_out` (non-decreasing, `>= t0`) into `out` (row-major, `t_out.len() x n`).
///
/// Only the first `err_dim` components enter the error estimate (the rest, e.g.
/// sensitivities, ride along). A step whose result is not finite is rejected
/// and retried smaller; persistent failure ends in an error, never in NaN output.
pub fn integrate<F>(
    mut f: F,
    t0: f64,
    y0: &[f64],
    t_out: &[f64],
    err_dim: usize,
    tol: &Tolerances,
    out: &mut [f64],
) -> Result<Stats, IntegrationError>
where
    F: FnMut(f64, &[f64], &mut [f64]),
{
    let n = y0.len();
    assert_eq!(out.len(), n * t_out.len(), "output buffer size");
    if t_out.first().is_some_and(|&t| t < t0) || t_out.windows(2).any(|w| w[1] < w[0]) {
        return Err(IntegrationError::BadOutputTimes);
    }
    let mut stats = Stats::default();
    let mut next_out = 0;
    while next_out < t_out.len() && t_out[next_out] == t0 {
        out[next_out * n..(next_out + 1) * n].copy_from_slice(y0);
        next_out += 1;
    }
    let Some(&t_end) = t_out.last() else {
        return Ok(stats);
    };
    if next_out == t_out.len() {
        return Ok(stats);
    }

    let mut y = y0.to_vec();
    let mut y1 = vec![0.0; n];
    let mut ytmp = vec![0.0; n];
    let mut k = [
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
    ];
    let mut dense = [
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
    ];

    let scale = |yi: f64, yj: f64| tol.atol + tol.rtol * yi.abs().max(yj.abs());
    f(t0, &y, &mut k[0]);
    stats.rhs_evals += 1;
    let (k_first, k_rest) = k.split_at_mut(1);
    let mut h = initial_step(
        &mut f,
        t0,
        &y,
        &k_first[0],
        err_dim,
        tol,
        t_end - t0,
        &mut ytmp,
        &mut k_rest[0],
    );
    stats.rhs_evals += 1;

    let mut t = t0;
    let mut fac_old: f64 = 1e-4;
    let mut last_rejected = false;
    const BETA: f64 = 0.04;
    const SAFE: f64 = 0.9;
    let expo = 0.2 - BETA * 0.75;

    loop {
        if stats.steps + stats.rejected >= tol.max_steps {
            return Err(IntegrationError::TooManySteps {
                t,
                max_steps: tol.max_steps,
            });
        }
        if h.abs() <= 1e-14 * t.abs().max(1.0) {
            return Err(IntegrationError::StepSizeUnderflow { t });
        }
        if t + 1.01 * h >= t_end {
            h = t_end - t;
        }
        let [k1, k2, k3, k4, k5, k6, k7] = &mut k;
        for i in 0..n {
            ytmp[i] = y[i] + h * A21 * k1[i];
        }
        f(t + C2 * h, &ytmp, k2);
        for i in 0..n {
            ytmp[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        f(t + C3 * h, &ytmp, k3);
        for i in 0..n {
            ytmp[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        f(t + C4 * h, &ytmp, k4);
        for i in 0..n {
            ytmp[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        f(t + C5 * h, &ytmp, k5);
        for i in 0..n {
            ytmp[i] =
                y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        f(t + h, &ytmp, k6);
        for i in 0..n {
            y1[i] =
                y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        f(t + h, &y1, k7);
        stats.rhs_evals += 6;

        let mut err2 = 0.0;
        for i in 0..err_dim {
            let e =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            let s = e / scale(y[i], y1[i]);
            err2 += s * s;
        }
        let mut err = (err2 / err_dim as f64).sqrt();
        if !err.is_finite() || y1.iter().any(|v| !v.is_finite()) {
            err = f64::INFINITY;
        }

        if err <= 1.0 {
            // Dense output coefficients for this step (before y is overwritten).
            for i in 0..n {
                let ydiff = y1[i] - y[i];
                let bspl = h * k1[i] - ydiff;
                dense[0][i] = y[i];
                dense[1][i] = ydiff;
                dense[2][i] = bspl;
                dense[3][i] = ydiff - h * k7[i] - bspl;
                dense[4][i] = h
                    * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
            }
            let t_new = if t + h >= t_end { t_end } else { t + h };
            while next_out < t_out.len() && t_out[next_out] <= t_new {
                let theta = (t_out[next_out] - t) / h;
                let theta1 = 1.0 - theta;
                let row = &mut out[next_out * n..(next_out + 1) * n];
                for i in 0..n {
                    row[i] = dense[0][i]
                        + theta
                            * (dense[1][i]
                                + theta1
                                    * (dense[2][i] + theta * (dense[3][i] + theta1 * dense[4][i])));
                }
                next_out += 1;
            }
            stats.steps += 1;
            t = t_new;
            std::mem::swap(&mut y, &mut y1);
            std::mem::swap(k1, k7); // first-same-as-last
            if next_out == t_out.len() {
                return Ok(stats);
            }
            let fac11 = err.powf(expo);
            let mut fac = fac11 / fac_old.powf(BETA);
            fac = (fac / SAFE).clamp(0.1, 5.0);
            let mut h_new = h / fac;
            if last_rejected {
                h_new = h_new.min(h);
            }
            fac_old = err.max(1e-4);
            last_rejected = false;
            h = h_new;
        } else {
            stats.rejected += 1;
            last_rejected = true;
            h /= if err.is_finite() {
                (err.powf(expo) / SAFE).min(5.0)
            } else {
                10.0
            };
        }
    }
}

/// Starting step of Hairer et al. (II.4, "Starting step size"), in time units.
#[allow(clippy::too_many_arguments)]
fn initial_step<F>(
    f: &mut F,
    t0: f64,
    y0: &[f64],
    f0: &[f64],
    err_dim: usize,
    tol: &Tolerances,
    span: f64,
    ytmp: &mut [f64],
    f1: &mut [f64],
) -> f64
where
    F: FnMut(f64, &[f64], &mut [f64]),
{
    let norm = |v: &dyn Fn(usize) -> f64| {
        let mut s = 0.0;
        for (i, yi) in y0.iter().enumerate().take(err_dim) {
            let x = v(i) / (tol.atol + tol.rtol * yi.abs());
            s += x * x;
        }
        (s / err_dim as f64).sqrt()
    };
    let d0 = norm(&|i| y0[i]);
    let d1 = norm(&|i| f0[i]);
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    let h0 = h0.min(span);
    for i in 0..y0.len() {
        ytmp[i] = y0[i] + h0 * f0[i];
    }
    f(t0 + h0, ytmp, f1);
    let d2 = norm(&|i| f1[i] - f0[i]) / h0;
    let h1 = if d1.max(d2) <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(0.2)
    };
    (100.0 * h0).min(h1).min(span)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn harmonic_oscillator_matches_the_exact_solution_at_tolerance() {
        let w = 9.76_f64;
        let times: Vec<f64> = (0..=6000).map(|i| i as f64 * 0.01).collect();
        let mut out = vec![0.0; 2 * times.len()];
        let tol = Tolerances::default();
        let stats = integrate(
            |_, y, dy| {
                dy[0] = y[1];
                dy[1] = -w * w * y[0];
            },
            0.0,
            &[1.0, 0.0],
            &times,
            2,
            &tol,
            &mut out,
        )
        .unwrap();
        let worst = times
            .iter()
            .enumerate()
            .map(|(i, t)| (out[2 * i] - (w * t).cos()).abs())
            .fold(0.0, f64::max);
        // Global error grows roughly linearly over ~93 periods: a few hundred tolerances.
        assert!(worst < 1e-6, "worst error {worst}");
        assert!(stats.rejected < stats.steps / 10);
    }

    #[test]
    fn blow_up_is_an_error_not_nan() {
        // y' = y^2 blows up at t = 1.
        let mut out = vec![0.0; 1];
        let r = integrate(
            |_, y, dy| dy[0] = y[0] * y[0],
            0.0,
            &[1.0],
            &[2.0],
            1,
            &Tolerances::default(),
            &mut out,
        );
        assert!(
            matches!(
                r,
                Err(IntegrationError::StepSizeUnderflow { .. })
                    | Err(IntegrationError::TooManySteps { .. })
            ),
            "{r:?}"
        );
    }
}
