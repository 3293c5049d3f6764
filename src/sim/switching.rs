//! The exact switching law of a model's discontinuous term (dry friction,
//! MODEL.md's `tau_c sgn(theta')`), integrated as a hybrid system: the sign
//! is held at -1, +1 or 0 (stuck) between events that the integrator locates
//! on its interpolant, so every step sees a smooth right-hand side.
//!
//! The rule at `theta' = 0` is Filippov's: with `a+` and `a-` the model's
//! accelerations of the switched state under the signs +1 and -1 (friction
//! opposing motion in that direction), the motion goes on in the direction
//! `a+ > 0` or `a- < 0` allows, and sticks when `a+ <= 0 <= a-` (the free
//! torque is within the friction's reach). A stuck state leaves when one of
//! them changes sign.
//!
//! Sensitivities cross an event by the jump condition of a state-dependent
//! switch on the surface `g(x) = x_v = 0` (Rozenvasser 1967; Hiskens & Pai,
//! "Trajectory sensitivity analysis of hybrid systems", IEEE TCAS-I 47, 2000):
//! `S+ = S- + (f+ - f-) (dg S-) / (dg f-)`. Entering the stuck mode it zeroes
//! the switched state's row (the state is held at zero); leaving it the field
//! is continuous (`a+` or `a-` is zero there), so there is no jump.

use std::cell::Cell;

use super::dop853::Events;
use crate::model::Model;

/// The sign to hold from a state with the switched component at zero, by the
/// rule of the module docs, from the accelerations under +1 and -1.
pub fn sign_at_rest(a_plus: f64, a_minus: f64) -> f64 {
    if a_plus > 0.0 {
        1.0
    } else if a_minus < 0.0 {
        -1.0
    } else if a_plus < a_minus {
        0.0
    } else {
        // a+ = a- = 0: no friction to stick with (tau_c = 0) at an
        // equilibrium; either sign gives the same field.
        1.0
    }
}

/// The model's derivative with the switched term's sign held at `sign`; held
/// at 0 the switched state does not move (stuck).
pub fn held_rhs(model: &dyn Model, x: &[f64], p: &[f64], v: usize, sign: f64, dx: &mut [f64]) {
    model.rhs_switched(x, p, sign, dx);
    if sign == 0.0 {
        dx[v] = 0.0;
    }
}

/// The sign a run starts with: the sign of its switched state, or the rule's
/// choice when it starts at zero.
pub fn initial_sign(model: &dyn Model, x0: &[f64], p: &[f64], v: usize) -> f64 {
    if x0[v] != 0.0 {
        return x0[v].signum();
    }
    let (a_plus, a_minus) = accelerations_at_rest(model, x0, p, v, &mut vec![0.0; x0.len()]);
    sign_at_rest(a_plus, a_minus)
}

/// `a+` and `a-` at `x` with the switched state set to zero (`work` is a
/// buffer of the state's length).
fn accelerations_at_rest(
    model: &dyn Model,
    x: &[f64],
    p: &[f64],
    v: usize,
    work: &mut [f64],
) -> (f64, f64) {
    let mut at_rest = x.to_vec();
    at_rest[v] = 0.0;
    model.rhs_switched(&at_rest, p, 1.0, work);
    let a_plus = work[v];
    model.rhs_switched(&at_rest, p, -1.0, work);
    (a_plus, work[v])
}

/// The events of one run: the held sign (shared with the right-hand-side
/// closures through a `Cell`), and the layout of the sensitivities behind the
/// state in the integrated vector.
pub struct Switches<'a> {
    /// The model and its parameters.
    pub model: &'a dyn Model,
    /// Parameter values.
    pub p: &'a [f64],
    /// Index of the switched state.
    pub v: usize,
    /// Number of states.
    pub n: usize,
    /// Sensitivity columns behind the state (0 without).
    pub n_sens: usize,
    /// The held sign.
    pub sign: &'a Cell<f64>,
}

/// Interior points of a step at which the event function is sampled, as
/// fractions of the step: a sign change of `g` between two of them is a
/// bracket. Four catch a velocity that dips through zero and back within one
/// step (a swing nearly at rest, shaken by the bounce).
const SAMPLES: usize = 4;

/// Bisection-safe regula falsi (Illinois) iterations for an event time.
const MAX_ITERATIONS: usize = 80;

impl Switches<'_> {
    /// The event function at `x`: non-negative while the held sign is valid.
    /// Moving, the switched state times its sign; stuck, the margin by which
    /// the friction still holds (`min(-a+, a-)`).
    fn g(&self, x: &[f64], work: &mut [f64]) -> f64 {
        let sign = self.sign.get();
        if sign != 0.0 {
            return sign * x[self.v];
        }
        let (a_plus, a_minus) = accelerations_at_rest(self.model, x, self.p, self.v, work);
        (-a_plus).min(a_minus)
    }
}

impl Events for Switches<'_> {
    fn locate(
        &mut self,
        t: f64,
        t_new: f64,
        lead_at: &mut dyn FnMut(f64, &mut [f64]),
    ) -> Option<f64> {
        let mut x = vec![0.0; self.n];
        let mut work = vec![0.0; self.n];
        let mut g_at = |tau: f64, x: &mut [f64], work: &mut [f64]| {
            lead_at(tau, x);
            self.g(x, work)
        };
        // The first sample where g is negative, and the one before it.
        let (mut a, mut ga) = (t, 0.0);
        let mut bracket = None;
        for i in 1..=SAMPLES {
            let tau = if i == SAMPLES {
                t_new
            } else {
                t + (t_new - t) * i as f64 / SAMPLES as f64
            };
            let gt = g_at(tau, &mut x, &mut work);
            if gt < 0.0 {
                bracket = Some((tau, gt));
                break;
            }
            (a, ga) = (tau, gt);
        }
        let (mut b, mut gb) = bracket?;
        // Illinois: regula falsi that halves the weight of an end kept twice.
        let width = 1e-13 * t_new.abs().max(1.0);
        let mut kept = 0i8;
        for _ in 0..MAX_ITERATIONS {
            if b - a <= width {
                break;
            }
            let c = if ga - gb > 0.0 {
                (a + (b - a) * ga / (ga - gb)).clamp(a, b)
            } else {
                0.5 * (a + b)
            };
            let c = if c <= a || c >= b { 0.5 * (a + b) } else { c };
            let gc = g_at(c, &mut x, &mut work);
            if gc < 0.0 {
                (b, gb) = (c, gc);
                if kept == -1 {
                    ga *= 0.5;
                }
                kept = -1;
            } else {
                (a, ga) = (c, gc);
                if kept == 1 {
                    gb *= 0.5;
                }
                kept = 1;
            }
        }
        // The end past the switch: the step always advances.
        Some(b)
    }

    fn switch(&mut self, _t: f64, y: &mut [f64]) {
        let (n, v, ns) = (self.n, self.v, self.n_sens);
        let old = self.sign.get();
        if old != 0.0 {
            y[v] = 0.0;
        }
        let mut work = vec![0.0; n];
        let (a_plus, a_minus) = accelerations_at_rest(self.model, &y[..n], self.p, v, &mut work);
        let mut new = sign_at_rest(a_plus, a_minus);
        if old == 0.0 && new == 0.0 {
            // Located as leaving the stuck state but within rounding of the
            // friction's reach: leave towards the free torque (a+ + a- is
            // twice the acceleration without friction), never stay stuck on
            // an event (each would be a step of zero length).
            new = if a_plus + a_minus > 0.0 { 1.0 } else { -1.0 };
        }
        if ns > 0 && old != 0.0 {
            // S+ = S- + (f+ - f-) S-[v] / f-[v]: f- under the old sign, f+
            // under the new one (stuck: the switched state held).
            let mut before = vec![0.0; n];
            let mut after = vec![0.0; n];
            held_rhs(self.model, &y[..n], self.p, v, old, &mut before);
            held_rhs(self.model, &y[..n], self.p, v, new, &mut after);
            let a_before = before[v];
            if a_before != 0.0 {
                let row_v: Vec<f64> = y[n + v * ns..n + (v + 1) * ns].to_vec();
                for i in 0..n {
                    let jump = (after[i] - before[i]) / a_before;
                    if jump != 0.0 {
                        let row = &mut y[n + i * ns..n + (i + 1) * ns];
                        for (s, rv) in row.iter_mut().zip(&row_v) {
                            *s += jump * rv;
                        }
                    }
                }
            }
        }
        self.sign.set(new);
    }
}
