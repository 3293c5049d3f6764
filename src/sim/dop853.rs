//! Dormand-Prince 8(5,3) with its 7th-order dense output and the step control
//! of the code DOP853 of Hairer, Norsett & Wanner, "Solving Ordinary
//! Differential Equations I", 2nd ed., Springer 1993, section II.10.
//!
//! Dense output at the data's sample times, error control on the leading
//! components first (sensitivities are computed only on steps that pass the
//! state's error test: a fifth of the truth model's steps are rejected at its
//! Coulomb switches), then on the sensitivities at a looser tolerance (see
//! [`SENSITIVITY_TOLERANCE_FACTOR`]); at the
//! tolerances the fitter uses (rtol ~1e-9) its 8th order takes far fewer
//! right-hand-side evaluations than DOPRI5 for a smaller error.
//!
//! Written here because no well-kept crate offers what the fitter needs in one
//! piece: dense output at arbitrary sample times, error control staged from
//! the state to its sensitivities, allocation-free stepping, and step
//! statistics.

mod tableau;

use super::{IntegrationError, Stats, Tolerances};
use tableau::*;

/// The sensitivities' tolerances are this many times the state's (relative
/// to each sensitivity column's largest entry, see [`System::rest_columns`]).
///
/// Why they are controlled at all: the variational equations can be stiff
/// where the state is not. A bob at rest in the smooth Coulomb law
/// (`tau_c tanh(theta'/eps)`) does not move, so the state's error is zero
/// and the steps grow to seconds, but the swing's sensitivities obey
/// `s'' = -(tau_c / (eps I)) s' - ...`, a mode decaying at ~40 /s that a step
/// of 1 s takes far outside the method's stability region: left to ride
/// along they grew to 1e305 (issue 25, a planned release at rest). Their
/// error estimate catches that at any tolerance, since an unstable mode grows
/// by orders of magnitude per step. Why looser: the fitter and the planner
/// need the Jacobian to a few digits, not to the state's 1e-9, and a looser
/// test seldom decides a step of a moving run, where the state's steps
/// already resolve the sensitivities. Measured on `springid fit` of all of
/// craig-2017's runs (truth model): at this factor the sensitivities shorten
/// 1074 steps (near the swing's stops, where the sensitivities change
/// fastest) and reject 31; `investigate` moves its fitted values by 1e-8 of
/// their values or less and chooses the same model and k. No factor leaves
/// that fit bit-identical and still catches the stiff case: at 1e8 the fit
/// would keep its steps (from the logged errors) but the bob at rest is
/// still 10 times off in its release-angle column.
pub const SENSITIVITY_TOLERANCE_FACTOR: f64 = 1e3;

/// `out[i] = y[i] + h * sum_j a_j k_j[i]` for `i` in `range`, over the `(j, a_j)`
/// pairs of `row` (`k` holds the stages, `n` values each).
///
/// The sum runs across the components, one stage at a time, so the compiler
/// vectorises it (the stages of the sensitivities are tens of components
/// wide); each component still adds its terms in the row's order, so the
/// result is the same to the bit as summing one component at a time.
#[inline(always)]
fn combine(
    out: &mut [f64],
    y: &[f64],
    h: f64,
    k: &[f64],
    n: usize,
    row: &[(usize, f64)],
    range: std::ops::Range<usize>,
) {
    let out = &mut out[range.clone()];
    let y = &y[range.clone()];
    let stage = |j: usize| &k[j * n + range.start..j * n + range.end];
    // The first term starts the sum (0 + x is x), so no pass clears it.
    match row.split_first() {
        Some((&(j, a), rest)) => {
            for (o, &v) in out.iter_mut().zip(stage(j)) {
                *o = a * v;
            }
            for &(j, a) in rest {
                for (o, &v) in out.iter_mut().zip(stage(j)) {
                    *o += a * v;
                }
            }
        }
        None => out.fill(0.0),
    }
    for (o, &yi) in out.iter_mut().zip(y) {
        *o = yi + h * *o;
    }
}

/// `out[i] = h * sum_j d_j k_{stage_j}[i]` for `i` in `range`: one row of
/// the dense-output coefficients, summed across components as [`combine`] does.
#[inline(always)]
fn dense_row(
    out: &mut [f64],
    h: f64,
    k: &[f64],
    n: usize,
    row: &[f64; 12],
    range: std::ops::Range<usize>,
) {
    let out = &mut out[range.clone()];
    out.fill(0.0);
    for (&j, &d) in D_STAGES.iter().zip(row) {
        for (o, &v) in out
            .iter_mut()
            .zip(&k[j * n + range.start..j * n + range.end])
        {
            *o += d * v;
        }
    }
    for o in out.iter_mut() {
        *o *= h;
    }
}

/// The interpolant's coefficients of the step `(y, h) -> y1` for the
/// components of `range`, from its stages (16 of them, `n` values each).
#[inline(always)]
fn dense_coefficients(
    dense: &mut [f64],
    y: &[f64],
    y1: &[f64],
    k: &[f64],
    n: usize,
    h: f64,
    range: std::ops::Range<usize>,
) {
    let (d0, tail) = dense.split_at_mut(n);
    let (d1, tail) = tail.split_at_mut(n);
    let (d2, tail) = tail.split_at_mut(n);
    let (d3, tail) = tail.split_at_mut(n);
    for i in range.clone() {
        let ydiff = y1[i] - y[i];
        let bspl = h * k[i] - ydiff;
        d0[i] = y[i];
        d1[i] = ydiff;
        d2[i] = bspl;
        d3[i] = ydiff - h * k[12 * n + i] - bspl;
    }
    for (r, drow) in D.iter().enumerate() {
        dense_row(&mut tail[r * n..(r + 1) * n], h, k, n, drow, range.clone());
    }
}

/// Whether the interpolant's coefficients of `range` are all finite.
fn dense_finite(dense: &[f64], n: usize, range: std::ops::Range<usize>) -> bool {
    (0..8).all(|r| all_finite(&dense[r * n + range.start..r * n + range.end]))
}

/// Whether every value is finite, without a branch per value: `x * 0` is 0
/// for a finite `x` and NaN for an infinity or NaN, and NaN survives the sums
/// (four of them, so the loop vectorises).
fn all_finite(values: &[f64]) -> bool {
    let mut lanes = [0.0f64; 4];
    let chunks = values.chunks_exact(4);
    let tail: f64 = chunks.remainder().iter().map(|v| v * 0.0).sum();
    for c in chunks {
        for (lane, v) in lanes.iter_mut().zip(c) {
            *lane += v * 0.0;
        }
    }
    (lanes.iter().sum::<f64>() + tail).is_finite()
}

/// The right-hand side split in two: the leading components (the state, which
/// alone sets the step size) and the rest (sensitivities), whose derivative
/// depends on the leading components but never the other way round. Only the
/// leading part is evaluated on steps the error test rejects.
pub struct System<L, R> {
    /// `lead(t, y_lead, dy_lead)`.
    pub lead: L,
    /// `rest(t, y, dy_rest)`: `y` is the whole vector, leading part first.
    pub rest: Option<R>,
    /// The rest read as a row-major matrix of this many columns (one per
    /// sensitivity: rest component `i * rest_columns + j` is row `i` of
    /// column `j`). Each column's error is scaled by the column's largest
    /// entry, so a column's units and size (a parameter in N/m or in N m)
    /// do not matter, and a large but accurate sensitivity does not stall
    /// the steps. At least 1 when there is a rest.
    pub rest_columns: usize,
}

impl<L, R> System<L, R>
where
    L: FnMut(f64, &[f64], &mut [f64]),
    R: FnMut(f64, &[f64], &mut [f64]),
{
    /// The whole derivative `dy = f(t, y)`: the leading part (the first `e`
    /// components), then the rest.
    #[inline(always)]
    fn derivative(&mut self, t: f64, y: &[f64], e: usize, dy: &mut [f64]) {
        (self.lead)(t, &y[..e], &mut dy[..e]);
        if let Some(rest) = self.rest.as_mut() {
            rest(t, y, &mut dy[e..]);
        }
    }
}

/// The type of an absent rest.
pub type NoRest = fn(f64, &[f64], &mut [f64]);

impl<L: FnMut(f64, &[f64], &mut [f64])> System<L, NoRest> {
    /// A system that is all leading part: `y' = f(t, y)`.
    pub fn whole(f: L) -> Self {
        Self {
            lead: f,
            rest: None,
            rest_columns: 0,
        }
    }
}

/// Discontinuities of the right-hand side that the integration stops at
/// (dry friction switching with the sign of a velocity): the system is smooth
/// between events, so every step is taken with a smooth right-hand side and
/// the error control never has to resolve a jump.
pub trait Events {
    /// The first event inside the accepted step from `t` to `t_new`, if any
    /// (a time in `(t, t_new]`). `lead_at(tau, x)` writes the step's
    /// interpolant of the leading part at `tau` into `x`.
    fn locate(
        &mut self,
        t: f64,
        t_new: f64,
        lead_at: &mut dyn FnMut(f64, &mut [f64]),
    ) -> Option<f64>;
    /// Switch the system at the event time `t`: the closures of the
    /// [`System`] see the new mode from now on, and `y` (the whole vector,
    /// state then rest) is mapped across the event.
    fn switch(&mut self, t: f64, y: &mut [f64]);
    /// Whether there are events to look for (steps without need no interpolant).
    fn active(&self) -> bool {
        true
    }
}

/// No events.
pub struct NoEvents;

impl Events for NoEvents {
    fn locate(&mut self, _: f64, _: f64, _: &mut dyn FnMut(f64, &mut [f64])) -> Option<f64> {
        None
    }
    fn switch(&mut self, _: f64, _: &mut [f64]) {}
    fn active(&self) -> bool {
        false
    }
}

/// The interpolant of the step from `t` with size `h` at `tau`, for the
/// components of `range` (the coefficients in `dense`, `n` values each).
#[inline(always)]
fn interpolate(
    dense: &[f64],
    n: usize,
    t: f64,
    h: f64,
    tau: f64,
    out: &mut [f64],
    range: std::ops::Range<usize>,
) {
    let s = (tau - t) / h;
    let s1 = 1.0 - s;
    // Slices of one length, so the loop runs without bounds checks.
    let d: [&[f64]; 8] = std::array::from_fn(|r| &dense[r * n + range.start..r * n + range.end]);
    let out = &mut out[..range.len()];
    for i in 0..out.len() {
        let high = d[4][i] + s * (d[5][i] + s1 * (d[6][i] + s * d[7][i]));
        out[i] = d[0][i] + s * (d[1][i] + s1 * (d[2][i] + s * (d[3][i] + s1 * high)));
    }
}

/// [`integrate_with_events`] without events.
pub fn integrate<L, R>(
    system: System<L, R>,
    t0: f64,
    y0: &[f64],
    t_out: &[f64],
    err_dim: usize,
    tol: &Tolerances,
    out: &mut [f64],
) -> Result<Stats, IntegrationError>
where
    L: FnMut(f64, &[f64], &mut [f64]),
    R: FnMut(f64, &[f64], &mut [f64]),
{
    integrate_with_events(system, t0, y0, t_out, err_dim, tol, out, &mut NoEvents)
}

/// Integrate `y' = f(t, y)` from `(t0, y0)` and write `y` at every time of
/// `t_out` (non-decreasing, `>= t0`) into `out` (row-major, `t_out.len() x n`).
///
/// Only the first `err_dim` components (the system's leading part) enter the
/// error estimate; the rest, e.g. sensitivities, ride along: they are computed
/// only once a step has passed the error test, from the stage values of the
/// leading part stored for it (the same numbers as integrating everything at
/// once, without spending the rest on rejected steps). A step whose result is
/// not finite is rejected and retried smaller; persistent failure ends in an
/// error, never in NaN output. `Stats::rhs_evals` counts every evaluation of
/// the leading part, the three extra dense-output stages (spent only on steps
/// that contain an output time or an event) included.
///
/// After every accepted step `events` is asked whether an event lies inside
/// it; if so the step ends at the event (its outputs up to there come from
/// the step's interpolant), `events` switches the system, and the
/// integration restarts from there with the step size the controller chose.
#[allow(clippy::too_many_arguments)]
pub fn integrate_with_events<L, R>(
    mut system: System<L, R>,
    t0: f64,
    y0: &[f64],
    t_out: &[f64],
    err_dim: usize,
    tol: &Tolerances,
    out: &mut [f64],
    events: &mut dyn Events,
) -> Result<Stats, IntegrationError>
where
    L: FnMut(f64, &[f64], &mut [f64]),
    R: FnMut(f64, &[f64], &mut [f64]),
{
    let n = y0.len();
    let e = err_dim;
    assert!(e <= n, "error dimension within the system");
    assert!(
        system.rest.is_some() || e == n,
        "a system without rest is all lead"
    );
    let columns = system.rest_columns;
    let rest_is_matrix = columns > 0 && (n - e).is_multiple_of(columns);
    assert!(
        e == n || rest_is_matrix,
        "the rest has rest_columns columns"
    );
    assert_eq!(out.len(), n * t_out.len(), "output buffer size");
    let mut stats = Stats::default();
    let mut next_out = start_outputs(t0, y0, t_out, out)?;
    let Some(&t_end) = t_out.last() else {
        return Ok(stats);
    };
    if next_out == t_out.len() {
        return Ok(stats);
    }

    // All work space up front: the stepping loop allocates nothing.
    let mut y = y0.to_vec();
    let mut y1 = vec![0.0; n];
    let mut ytmp = vec![0.0; n];
    let mut k = vec![0.0; STAGES * n];
    // The leading part of every stage's input, kept for the rest's stages.
    let mut stage_in = vec![0.0; STAGES * e];
    // Interpolant: y + s (ydiff + s1 (bspl + s (r3 + s1 (r4 + s (r5 + s1 (r6 + s r7)))))).
    let mut dense = vec![0.0; 8 * n];

    // Stage `s` of the step (t, h) from `y`: its leading part, input kept.
    macro_rules! lead_stage {
        ($s:expr, $t:expr, $h:expr) => {{
            let s = $s;
            combine(&mut ytmp, &y, $h, &k, n, A[s], 0..e);
            stage_in[s * e..(s + 1) * e].copy_from_slice(&ytmp[..e]);
            (system.lead)($t + C[s] * $h, &ytmp[..e], &mut k[s * n..s * n + e]);
        }};
    }
    // The rest of stage `s`, from the kept leading input.
    macro_rules! rest_stage {
        ($s:expr, $t:expr, $h:expr) => {{
            let s = $s;
            if let Some(rest) = system.rest.as_mut() {
                ytmp[..e].copy_from_slice(&stage_in[s * e..(s + 1) * e]);
                combine(&mut ytmp, &y, $h, &k, n, A[s], e..n);
                rest($t + C[s] * $h, &ytmp, &mut k[s * n + e..(s + 1) * n]);
            }
        }};
    }

    system.derivative(t0, &y, e, &mut k[..n]);
    stats.rhs_evals += 1;
    let mut h = {
        let (k0, tail) = k.split_at_mut(n);
        initial_step(
            &mut system.lead,
            t0,
            &y[..e],
            &k0[..e],
            tol,
            t_end - t0,
            &mut ytmp[..e],
            &mut tail[..e],
        )
    };
    stats.rhs_evals += 1;

    let mut t = t0;
    let mut last_rejected = false;
    let started = std::time::Instant::now();
    let seconds = match tol.deadline {
        Some(d) => super::time_budget(tol.max_steps, n)
            .min(d.saturating_duration_since(started).as_secs_f64()),
        None => super::time_budget(tol.max_steps, n),
    };

    loop {
        check_budget(&stats, tol, t, h, started, seconds)?;
        if t + 1.01 * h >= t_end {
            h = t_end - t;
        }
        for s in 1..12 {
            lead_stage!(s, t, h);
        }
        stats.rhs_evals += 11;
        combine(&mut y1, &y, h, &k, n, B, 0..e);

        let mut err = error_estimate(&y, &y1, &k, n, e, h, tol);
        if !err.is_finite() || y1[..e].iter().any(|v| !v.is_finite()) {
            err = f64::INFINITY;
        }
        if err <= 1.0 && e < n {
            // Passed the state's test: the rest, and its own test (a step it
            // does not decide is the state's alone, to the bit).
            for s in 1..12 {
                rest_stage!(s, t, h);
            }
            combine(&mut y1, &y, h, &k, n, B, e..n);
            err = err.max(rest_error_estimate(&y, &y1, &k, n, e, columns, h, tol));
        }

        let t_new = if t + h >= t_end { t_end } else { t + h };
        let mut ok = err <= 1.0;
        if ok {
            // First-same-as-last: f at the new point starts the next step.
            system.derivative(t_new, &y1, e, &mut k[12 * n..13 * n]);
            stats.rhs_evals += 1;
            ok = k[12 * n..13 * n].iter().all(|v| v.is_finite());
        }
        // Outputs strictly inside the step need the interpolant (one at the
        // step's end is y1 itself), and so does looking for an event: its
        // leading part first, the rest only when an output or an event needs it.
        let outputs_inside = ok && next_out < t_out.len() && t_out[next_out] < t_new;
        let watch = ok && events.active();
        if outputs_inside || watch {
            for s in 13..16 {
                lead_stage!(s, t, h);
            }
            stats.rhs_evals += 3;
            dense_coefficients(&mut dense, &y, &y1, &k, n, h, 0..e);
            ok = dense_finite(&dense, n, 0..e);
        }
        let event = if watch && ok {
            events
                .locate(t, t_new, &mut |tau, x| {
                    interpolate(&dense, n, t, h, tau, x, 0..e)
                })
                .filter(|&te| te > t && te <= t_new)
        } else {
            None
        };
        if ok && e < n && (outputs_inside || event.is_some()) {
            for s in 13..16 {
                rest_stage!(s, t, h);
            }
            dense_coefficients(&mut dense, &y, &y1, &k, n, h, e..n);
            ok = dense_finite(&dense, n, e..n);
        }

        if ok {
            // The step ends at its event, if it has one.
            let t_stop = event.unwrap_or(t_new);
            write_step_outputs(
                out,
                t_out,
                &mut next_out,
                t_stop,
                (t, h, t_new),
                &y1,
                &dense,
            );
            stats.steps += 1;
            if let Some(te) = event {
                // Restart at the event: the state there from the interpolant,
                // mapped across the switch, and the new mode's derivative.
                interpolate(&dense, n, t, h, te, &mut y1, 0..n);
                std::mem::swap(&mut y, &mut y1);
                events.switch(te, &mut y);
                t = te;
                system.derivative(t, &y, e, &mut k[..n]);
                stats.rhs_evals += 1;
                if !k[..n].iter().all(|v| v.is_finite()) {
                    return Err(IntegrationError::StepSizeUnderflow { t });
                }
            } else {
                t = t_new;
                std::mem::swap(&mut y, &mut y1);
                k.copy_within(12 * n..13 * n, 0);
            }
            if next_out == t_out.len() {
                return Ok(stats);
            }
            h = step_after_accept(h, err, last_rejected);
            last_rejected = false;
        } else {
            stats.rejected += 1;
            last_rejected = true;
            h /= shrink_after_reject(err);
        }
    }
}

/// Check the output times and copy `y0` into the rows of those at `t0`;
/// returns the index of the first output still to come.
fn start_outputs(
    t0: f64,
    y0: &[f64],
    t_out: &[f64],
    out: &mut [f64],
) -> Result<usize, IntegrationError> {
    if t_out.first().is_some_and(|&t| t < t0) || t_out.windows(2).any(|w| w[1] < w[0]) {
        return Err(IntegrationError::BadOutputTimes);
    }
    let n = y0.len();
    let mut next_out = 0;
    while next_out < t_out.len() && t_out[next_out] == t0 {
        out[next_out * n..(next_out + 1) * n].copy_from_slice(y0);
        next_out += 1;
    }
    Ok(next_out)
}

/// Whether the integration may try another step from `t` with size `h`:
/// within its step and time budgets and with a step that still moves `t`.
#[inline(always)]
fn check_budget(
    stats: &Stats,
    tol: &Tolerances,
    t: f64,
    h: f64,
    started: std::time::Instant,
    seconds: f64,
) -> Result<(), IntegrationError> {
    if stats.steps + stats.rejected >= tol.max_steps {
        return Err(IntegrationError::TooManySteps {
            t,
            max_steps: tol.max_steps,
        });
    }
    // The clock is read every 64 steps (a read costs about a step of a small system).
    if (stats.steps + stats.rejected) % 64 == 63 && started.elapsed().as_secs_f64() > seconds {
        return Err(IntegrationError::TimeBudget { t, seconds });
    }
    if h.abs() <= 1e-14 * t.abs().max(1.0) {
        return Err(IntegrationError::StepSizeUnderflow { t });
    }
    Ok(())
}

/// The scaled error of the step of size `h` from `y` to `y1` with stages
/// `k`, over the leading `e` components: Hairer's combined estimate, the
/// 5th-order error damped where the 3rd-order one shows it to be a fluke of
/// a small leading coefficient.
#[inline(always)]
fn error_estimate(
    y: &[f64],
    y1: &[f64],
    k: &[f64],
    n: usize,
    e: usize,
    h: f64,
    tol: &Tolerances,
) -> f64 {
    let scale = |yi: f64, yj: f64| tol.atol + tol.rtol * yi.abs().max(yj.abs());
    let (mut err5, mut err3) = (0.0, 0.0);
    for i in 0..e {
        let sk = scale(y[i], y1[i]);
        let bk: f64 = B.iter().map(|&(j, b)| b * k[j * n + i]).sum();
        let e3 = bk - BHH.iter().map(|&(j, b)| b * k[j * n + i]).sum::<f64>();
        let e5: f64 = ER.iter().map(|&(j, c)| c * k[j * n + i]).sum();
        err3 += (e3 / sk) * (e3 / sk);
        err5 += (e5 / sk) * (e5 / sk);
    }
    let deno = err5 + 0.01 * err3;
    let deno = if deno > 0.0 { deno } else { 1.0 };
    h.abs() * err5 * (1.0 / (e as f64 * deno)).sqrt()
}

/// The scaled error of the rest (components `e..n`, a row-major matrix of
/// `columns` columns) over the step of size `h` from `y` to `y1`, Hairer's
/// combined estimate as [`error_estimate`]'s, each component scaled by the
/// tolerances times [`SENSITIVITY_TOLERANCE_FACTOR`] and its column's largest
/// entry at either end of the step (a column-wise relative error, as a
/// sensitivity's size is that of its parameter's unit). Infinite when the
/// step's rest is not finite (never NaN, which `f64::max` would drop).
#[allow(clippy::too_many_arguments)]
fn rest_error_estimate(
    y: &[f64],
    y1: &[f64],
    k: &[f64],
    n: usize,
    e: usize,
    columns: usize,
    h: f64,
    tol: &Tolerances,
) -> f64 {
    let (mut err5, mut err3) = (0.0, 0.0);
    for j in 0..columns {
        let component = |i: usize| e + i * columns + j;
        let rows = (n - e) / columns;
        let largest = (0..rows)
            .map(|i| y[component(i)].abs().max(y1[component(i)].abs()))
            .fold(0.0, f64::max);
        let sk = SENSITIVITY_TOLERANCE_FACTOR * (tol.atol + tol.rtol * largest);
        for i in (0..rows).map(component) {
            let bk: f64 = B.iter().map(|&(j, b)| b * k[j * n + i]).sum();
            let e3 = bk - BHH.iter().map(|&(j, b)| b * k[j * n + i]).sum::<f64>();
            let e5: f64 = ER.iter().map(|&(j, c)| c * k[j * n + i]).sum();
            err3 += (e3 / sk) * (e3 / sk);
            err5 += (e5 / sk) * (e5 / sk);
        }
    }
    let deno = err5 + 0.01 * err3;
    let deno = if deno > 0.0 { deno } else { 1.0 };
    let err = h.abs() * err5 * (1.0 / ((n - e) as f64 * deno)).sqrt();
    if err.is_finite() && all_finite(&y1[e..]) {
        err
    } else {
        f64::INFINITY
    }
}

/// Write the outputs up to `t_stop` of the accepted step `(t, h, t_new)`:
/// one at the step's end is `y1` itself, the others come from the
/// interpolant in `dense`.
#[inline(always)]
fn write_step_outputs(
    out: &mut [f64],
    t_out: &[f64],
    next_out: &mut usize,
    t_stop: f64,
    (t, h, t_new): (f64, f64, f64),
    y1: &[f64],
    dense: &[f64],
) {
    let n = y1.len();
    while *next_out < t_out.len() && t_out[*next_out] <= t_stop {
        let row = &mut out[*next_out * n..(*next_out + 1) * n];
        if t_out[*next_out] == t_new {
            row.copy_from_slice(y1);
        } else {
            interpolate(dense, n, t, h, t_out[*next_out], row, 0..n);
        }
        *next_out += 1;
    }
}

/// The size of the step after an accepted one of size `h` with error
/// `err`, never growing right after a rejection.
#[inline(always)]
fn step_after_accept(h: f64, err: f64, last_rejected: bool) -> f64 {
    let fac = (err.powf(EXPO) / SAFE).clamp(FAC_MIN, FAC_MAX);
    let h_new = h / fac;
    if last_rejected {
        h_new.min(h)
    } else {
        h_new
    }
}

/// The factor a rejected step with error `err` is divided by.
#[inline(always)]
fn shrink_after_reject(err: f64) -> f64 {
    if err <= 1.0 {
        // Accurate but the new point (or its interpolant) is not finite.
        10.0
    } else if err.is_finite() {
        (err.powf(EXPO) / SAFE).min(FAC_MAX)
    } else {
        10.0
    }
}

/// Starting step of Hairer et al. (II.4, "Starting step size") for order 8, in
/// time units, from the leading part (`y0`, `f0` and the work vectors are its length).
#[allow(clippy::too_many_arguments)]
fn initial_step<F>(
    f: &mut F,
    t0: f64,
    y0: &[f64],
    f0: &[f64],
    tol: &Tolerances,
    span: f64,
    ytmp: &mut [f64],
    f1: &mut [f64],
) -> f64
where
    F: FnMut(f64, &[f64], &mut [f64]),
{
    let norm = |v: &dyn Fn(usize) -> f64| {
        let s: f64 = y0
            .iter()
            .enumerate()
            .map(|(i, yi)| (v(i) / (tol.atol + tol.rtol * yi.abs())).powi(2))
            .sum();
        (s / y0.len() as f64).sqrt()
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
    let der = d1.max(d2);
    let h1 = if !der.is_finite() {
        h0 * 1e-3
    } else if der <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / der).powf(1.0 / 8.0)
    };
    (100.0 * h0).min(h1).min(span)
}

#[cfg(test)]
mod tests;
