//! Half-cycle amplitude maps: how one turning-point amplitude leads to the next.
//!
//! Linear oscillator (stretch channel): with viscous damping ratio zeta and a
//! Coulomb dead band Delta = F_c / k, each half-cycle is a linear damped
//! oscillation about the shifted equilibrium +-Delta, so exactly
//! `A' = a A - Delta (1 + a)`, `a = exp(-pi zeta / sqrt(1 - zeta^2))`.
//! A quadratic-drag term `- (4/3) q A^2` (from the energy lost per half-cycle,
//! `(4/3) c2 omega^2 A^3`, with q = c2 / M) is added as an amplitude-dependent
//! loss.
//!
//! Pendulum (angle channel): energy per unit `mu g L`, `E(A) = 1 - cos A`; over a
//! half swing from A to A'
//!
//! `E(A) - E(A') = zeta (W(A) + W(A')) + kappa (A + A') + q (Q(A) + Q(A')) / 2`
//!
//! with `W(A) = int_{-A}^{A} sqrt(2 (cos th - cos A)) d th = 8 (E(k) - (1-k^2) K(k))`,
//! `k = sin(A/2)` (viscous loss), `Q(A) = 4 (sin A - A cos A)` (quadratic drag) and
//! `kappa = tau_c / (mu g L)`. The Coulomb part is exact at any amplitude (work
//! of a constant torque over the angle swept). The viscous and drag parts use the
//! undamped trajectory's velocity at the mean of the end-point losses
//! (trapezoid), with the viscous coefficient mapped so that the small-swing
//! limit is the exact linear map (see [`zeta_trapezoid`]; the plain trapezoid
//! would overstate the loss by a relative (pi zeta)^2 / 3).

use std::f64::consts::PI;

/// Complete elliptic integrals K(k) and E(k) of modulus k (0 <= k < 1), by the
/// arithmetic-geometric mean (quadratic convergence; 1e-15 relative).
pub fn elliptic_ke(k: f64) -> (f64, f64) {
    let mut a = 1.0;
    let mut b = (1.0 - k * k).max(0.0).sqrt();
    let mut c = k;
    let mut sum = 0.5 * c * c;
    let mut pow = 0.5;
    for _ in 0..40 {
        if c.abs() < 1e-16 {
            break;
        }
        let an = 0.5 * (a + b);
        let bn = (a * b).sqrt();
        c = 0.5 * (a - b);
        a = an;
        b = bn;
        pow *= 2.0;
        sum += pow * c * c;
    }
    let kk = PI / (2.0 * a);
    (kk, kk * (1.0 - sum))
}

/// Viscous loss integral W(A) (dimensionless): see the module comment.
pub(crate) fn w_visc(a: f64) -> f64 {
    let k = (0.5 * a).sin();
    if k < 1e-4 {
        // Series: W = pi A^2 / 2 (1 + A^2 / 16); the AGM form loses digits to
        // cancellation at tiny k.
        return PI * a * a / 2.0 * (1.0 + a * a / 16.0);
    }
    let (kk, ee) = elliptic_ke(k);
    8.0 * (ee - (1.0 - k * k) * kk)
}

/// dW/dA = 2 sin A K(sin(A/2)) (checked against finite differences in the tests).
#[cfg(test)]
fn w_visc_d(a: f64) -> f64 {
    let (kk, _) = elliptic_ke((0.5 * a).sin());
    2.0 * a.sin() * kk
}

/// Quadratic-drag loss integral Q(A) = 4 (sin A - A cos A).
pub(crate) fn q_drag(a: f64) -> f64 {
    if a < 1e-3 {
        // Series 4 (A^3/3 - A^5/30): avoids cancellation.
        return 4.0 * (a * a * a / 3.0 - a.powi(5) / 30.0);
    }
    4.0 * (a.sin() - a * a.cos())
}

/// Half-period factor: the time of a half swing of amplitude A is
/// `2 K(sin(A/2)) / omega0` (pi / omega0 at small amplitude).
pub(crate) fn half_period_factor(a: f64) -> f64 {
    2.0 * elliptic_ke((0.5 * a).sin().min(1.0 - 1e-15)).0
}

/// Which amplitude map a run's channel follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum AmplitudeMap {
    /// Linear oscillator (exact viscous + Coulomb map).
    Linear,
    /// Pendulum, energy-consistent map valid for amplitudes below pi.
    Pendulum,
}

/// Damping parameters of a half-cycle map, normalised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MapParams {
    /// Viscous damping ratio zeta [-] (small-amplitude).
    pub zeta: f64,
    /// Coulomb dead band [channel unit]: F_c/k or tau_c/(mu g L).
    pub delta: f64,
    /// Quadratic drag q = c2/M [1/m] or c2/I [1/rad^2].
    pub q: f64,
}

/// Viscous ratio per half-cycle of a linear oscillator.
pub(crate) fn a_of_zeta(zeta: f64) -> f64 {
    let z = zeta.clamp(0.0, 0.999_999);
    (-PI * z / (1.0 - z * z).sqrt()).exp()
}

/// Inverse of [`a_of_zeta`].
pub(crate) fn zeta_of_a(a: f64) -> f64 {
    let l = -a.ln();
    l / (PI * PI + l * l).sqrt()
}

/// One half-cycle: amplitude after a turning point of amplitude `amp` (>= 0).
/// Returns 0 when the motion stops (amplitude inside the dead band).
pub(crate) fn step(map: AmplitudeMap, p: MapParams, amp: f64) -> f64 {
    match map {
        AmplitudeMap::Linear => {
            let a = a_of_zeta(p.zeta);
            (a * amp - p.delta * (1.0 + a) - 4.0 / 3.0 * p.q * amp * amp).max(0.0)
        }
        AmplitudeMap::Pendulum => pendulum_step(p, amp),
    }
}

/// Viscous coefficient used in the trapezoid energy balance so that the map is
/// exact for small swings: the linear oscillator's energy ratio per half-cycle
/// a^2 = exp(-2 pi zeta / sqrt(1 - zeta^2)) equals (1 - pi z)/(1 + pi z) for
/// pi z = tanh(pi zeta / sqrt(1 - zeta^2)). This removes the O((pi zeta)^2)
/// bias of the plain trapezoid; what remains is O(zeta^2) times the (small)
/// amplitude dependence of the loss ratio, and -2 Delta (1-a)^2/(1+a^2) in the
/// Coulomb cross-term.
pub(crate) fn zeta_trapezoid(zeta: f64) -> f64 {
    let z = zeta.clamp(0.0, 0.999_999);
    (PI * z / (1.0 - z * z).sqrt()).tanh() / PI
}

/// Inverse of [`zeta_trapezoid`].
pub(crate) fn zeta_from_trapezoid(zt: f64) -> f64 {
    let u = (PI * zt).clamp(0.0, 1.0 - 1e-15).atanh();
    u / (PI * PI + u * u).sqrt()
}

fn pendulum_step(p: MapParams, amp: f64) -> f64 {
    let amp = amp.min(PI - 1e-9);
    let p = MapParams {
        zeta: zeta_trapezoid(p.zeta),
        ..p
    };
    let c0 = amp.cos();
    let w0 = w_visc(amp);
    let q0 = q_drag(amp);
    // g(A') = cos A' - cos A - loss(A'): decreasing in A' on (0, pi), g(A) < 0.
    // One AGM per evaluation gives W and W' together.
    let eval = |x: f64| {
        let (w, dw) = w_and_derivative(x);
        let g =
            x.cos() - c0 - p.zeta * (w0 + w) - p.delta * (amp + x) - 0.5 * p.q * (q0 + q_drag(x));
        let d = -x.sin() - p.zeta * dw - p.delta - 2.0 * p.q * x * x.sin();
        (g, d)
    };
    if eval(0.0).0 <= 0.0 {
        return 0.0;
    }
    // Newton from A with a bisection bracket [lo, hi] kept as a safeguard.
    let (mut lo, mut hi) = (0.0, amp);
    let mut x = amp;
    for _ in 0..60 {
        let (gx, d) = eval(x);
        if gx > 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let mut xn = if d < 0.0 { x - gx / d } else { 0.5 * (lo + hi) };
        if !(xn > lo && xn < hi) {
            xn = 0.5 * (lo + hi);
        }
        // 1e-14 rad relative: far below any measurable amplitude difference
        // and above the round-off floor of g.
        if (xn - x).abs() < 1e-14 * (1.0 + amp) {
            return xn;
        }
        x = xn;
    }
    x
}

/// W(A) and dW/dA from one AGM.
fn w_and_derivative(a: f64) -> (f64, f64) {
    let k = (0.5 * a).sin();
    let (kk, ee) = elliptic_ke(k);
    let w = if k < 1e-4 {
        PI * a * a / 2.0 * (1.0 + a * a / 16.0)
    } else {
        8.0 * (ee - (1.0 - k * k) * kk)
    };
    (w, 2.0 * a.sin() * kk)
}

/// Iterate the map: amplitudes of `n` successive turning points from `a0`.
pub(crate) fn sequence(map: AmplitudeMap, p: MapParams, a0: f64, n: usize, out: &mut Vec<f64>) {
    out.clear();
    let mut a = a0;
    for _ in 0..n {
        out.push(a);
        a = step(map, p, a);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elliptic_reference_values() {
        // K(1/sqrt 2) = 1.854074677301372, E(1/sqrt 2) = 1.350643881047675 (DLMF 19.20).
        let (k, e) = elliptic_ke(std::f64::consts::FRAC_1_SQRT_2);
        assert!((k - 1.854_074_677_301_372).abs() < 1e-13);
        assert!((e - 1.350_643_881_047_675).abs() < 1e-13);
        let (k0, e0) = elliptic_ke(0.0);
        assert!((k0 - PI / 2.0).abs() < 1e-15 && (e0 - PI / 2.0).abs() < 1e-15);
    }

    #[test]
    fn w_matches_quadrature_and_its_derivative() {
        for &a in &[0.05f64, 0.5, 1.2, 1.7, 2.5] {
            // Midpoint rule in phi with sin(th/2) = k sin(phi): smooth integrand.
            let k = (0.5 * a).sin();
            let n = 20000;
            let mut s = 0.0;
            for i in 0..n {
                let phi = (i as f64 + 0.5) / n as f64 * PI / 2.0;
                let c = phi.cos();
                s += 8.0 * k * k * c * c / (1.0 - k * k * phi.sin().powi(2)).sqrt();
            }
            s *= PI / 2.0 / n as f64;
            assert!((w_visc(a) - s).abs() < 1e-9 * s, "a={a}");
            let h = 1e-6;
            let fd = (w_visc(a + h) - w_visc(a - h)) / (2.0 * h);
            assert!((w_visc_d(a) - fd).abs() < 1e-6 * fd.abs());
        }
    }

    #[test]
    fn pendulum_coulomb_step_satisfies_energy_relation() {
        let p = MapParams {
            zeta: 0.0,
            delta: 0.01,
            q: 0.0,
        };
        let a = 1.6;
        let b = pendulum_step(p, a);
        let lhs = (1.0 - a.cos()) - (1.0 - b.cos());
        // The solve stops at a step below 1e-14 (1 + A) rad in A', i.e. an
        // energy residual below sin(A') x 2.6e-14.
        assert!((lhs - 0.01 * (a + b)).abs() < 3e-14);
    }

    #[test]
    fn small_amplitude_pendulum_map_approaches_linear() {
        let a = 0.01;
        let one = |zeta, delta| {
            let p = MapParams {
                zeta,
                delta,
                q: 0.0,
            };
            (
                step(AmplitudeMap::Linear, p, a),
                step(AmplitudeMap::Pendulum, p, a),
            )
        };
        // Coulomb only: exact in both. From 1 - cos A = A^2/2 - A^4/24 the
        // pendulum's drop is 2 Delta / (1 - (A^2 + A'^2)/12),
        // larger by 3.3e-9 here; the next term is O(A^4), ~1e-13.
        let (lin, pen) = one(0.0, 1e-4);
        let expect = 2.0 * 1e-4 * (a * a + lin * lin) / 12.0;
        assert!(((lin - pen) - expect).abs() < 1e-11, "{lin} {pen}");
        // Viscous only: the trapezoid coefficient makes the small-swing limit
        // exact; left are the pendulum's own relative A^2 terms (A^2/16 in W,
        // A^2/12 in the energy) on the drop (1 - a) A: below (1 - a) A^3 / 4.
        let (lin, pen) = one(0.05, 0.0);
        let drop = (1.0 - a_of_zeta(0.05)) * a;
        assert!((lin - pen).abs() < drop * a * a / 4.0, "{lin} {pen}");
        // Both: the trapezoid's cross-term 2 Delta (1-a)^2/(1+a^2) (module doc),
        // here 9.5e-8, plus O(Delta^2 / A) of the same order.
        let (lin, pen) = one(0.01, 1e-4);
        let av = a_of_zeta(0.01);
        let cross = 2.0 * 1e-4 * (1.0 - av).powi(2) / (1.0 + av * av);
        assert!((lin - pen).abs() < 2.0 * cross, "{lin} {pen} {cross}");
    }
}
