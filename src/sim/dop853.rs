//! Dormand-Prince 8(5,3) with its 7th-order dense output and the step control
//! of the code DOP853 of Hairer, Norsett & Wanner, "Solving Ordinary
//! Differential Equations I", 2nd ed., Springer 1993, section II.10.
//!
//! Dense output at the data's sample times, error control on the leading
//! components only (sensitivities ride along, computed only on steps that pass
//! the error test: a fifth of the truth model's steps are rejected at its
//! Coulomb switches); at the
//! tolerances the fitter uses (rtol ~1e-9) its 8th order takes far fewer
//! right-hand-side evaluations than DOPRI5 for a smaller error.
//!
//! Written here because no well-kept crate offers what the fitter needs in one
//! piece: dense output at arbitrary sample times, error control restricted to
//! the state (not its sensitivities), allocation-free stepping, and step
//! statistics.

// The coefficients are quoted with the digits Hairer publishes, so they can be
// checked against dop853.f by eye; the compiler rounds them to f64.
#![allow(clippy::excessive_precision)]

use super::{IntegrationError, Stats, Tolerances};

/// Stage count: 12 stages of the 8th-order step, the first-same-as-last
/// evaluation `f(t + h, y1)` (stage 13), and 3 extra stages for dense output.
const STAGES: usize = 16;

/// Nodes `c_i` (0-based stage index), as fractions of the step.
const C: [f64; STAGES] = [
    0.0,
    0.526001519587677318785587544488e-1,
    0.789002279381515978178381316732e-1,
    0.118350341907227396726757197510,
    0.281649658092772603273242802490,
    1.0 / 3.0,
    0.25,
    4.0 / 13.0,
    127.0 / 195.0,
    0.6,
    6.0 / 7.0,
    1.0,
    1.0,
    0.1,
    0.2,
    7.0 / 9.0,
];

/// Runge-Kutta matrix, row `s` = the stage `s` combination as `(stage, a_sj)`
/// pairs (zeros left out). Row 12 is the 8th-order solution itself (the
/// weights `b`), so stage 13 is the FSAL evaluation at the new point.
const A: [&[(usize, f64)]; STAGES] = [
    &[],
    &[(0, 5.26001519587677318785587544488e-2)],
    &[
        (0, 1.97250569845378994544595329183e-2),
        (1, 5.91751709536136983633785987549e-2),
    ],
    &[
        (0, 2.95875854768068491816892993775e-2),
        (2, 8.87627564304205475450678981324e-2),
    ],
    &[
        (0, 2.41365134159266685502369798665e-1),
        (2, -8.84549479328286085344864962717e-1),
        (3, 9.24834003261792003115737966543e-1),
    ],
    &[
        (0, 3.7037037037037037037037037037e-2),
        (3, 1.70828608729473871279604482173e-1),
        (4, 1.25467687566822425016691814123e-1),
    ],
    &[
        (0, 3.7109375e-2),
        (3, 1.70252211019544039314978060272e-1),
        (4, 6.02165389804559606850219397283e-2),
        (5, -1.7578125e-2),
    ],
    &[
        (0, 3.70920001185047927108779319836e-2),
        (3, 1.70383925712239993810214054705e-1),
        (4, 1.07262030446373284651809199168e-1),
        (5, -1.53194377486244017527936158236e-2),
        (6, 8.27378916381402288758473766002e-3),
    ],
    &[
        (0, 6.24110958716075717114429577812e-1),
        (3, -3.36089262944694129406857109825),
        (4, -8.68219346841726006818189891453e-1),
        (5, 2.75920996994467083049415600797e1),
        (6, 2.01540675504778934086186788979e1),
        (7, -4.34898841810699588477366255144e1),
    ],
    &[
        (0, 4.77662536438264365890433908527e-1),
        (3, -2.48811461997166764192642586468),
        (4, -5.90290826836842996371446475743e-1),
        (5, 2.12300514481811942347288949897e1),
        (6, 1.52792336328824235832596922938e1),
        (7, -3.32882109689848629194453265587e1),
        (8, -2.03312017085086261358222928593e-2),
    ],
    &[
        (0, -9.3714243008598732571704021658e-1),
        (3, 5.18637242884406370830023853209),
        (4, 1.09143734899672957818500254654),
        (5, -8.14978701074692612513997267357),
        (6, -1.85200656599969598641566180701e1),
        (7, 2.27394870993505042818970056734e1),
        (8, 2.49360555267965238987089396762),
        (9, -3.0467644718982195003823669022),
    ],
    &[
        (0, 2.27331014751653820792359768449),
        (3, -1.05344954667372501984066689879e1),
        (4, -2.00087205822486249909675718444),
        (5, -1.79589318631187989172765950534e1),
        (6, 2.79488845294199600508499808837e1),
        (7, -2.85899827713502369474065508674),
        (8, -8.87285693353062954433549289258),
        (9, 1.23605671757943030647266201528e1),
        (10, 6.43392746015763530355970484046e-1),
    ],
    B,
    &[
        (0, 5.61675022830479523392909219681e-2),
        (6, 2.53500210216624811088794765333e-1),
        (7, -2.46239037470802489917441475441e-1),
        (8, -1.24191423263816360469010140626e-1),
        (9, 1.5329179827876569731206322685e-1),
        (10, 8.20105229563468988491666602057e-3),
        (11, 7.56789766054569976138603589584e-3),
        (12, -8.298e-3),
    ],
    &[
        (0, 3.18346481635021405060768473261e-2),
        (5, 2.83009096723667755288322961402e-2),
        (6, 5.35419883074385676223797384372e-2),
        (7, -5.49237485713909884646569340306e-2),
        (10, -1.08347328697249322858509316994e-4),
        (11, 3.82571090835658412954920192323e-4),
        (12, -3.40465008687404560802977114492e-4),
        (13, 1.41312443674632500278074618366e-1),
    ],
    &[
        (0, -4.28896301583791923408573538692e-1),
        (5, -4.69762141536116384314449447206),
        (6, 7.68342119606259904184240953878),
        (7, 4.06898981839711007970213554331),
        (8, 3.56727187455281109270669543021e-1),
        (12, -1.39902416515901462129418009734e-3),
        (13, 2.9475147891527723389556272149),
        (14, -9.15095847217987001081870187138),
    ],
];

/// Weights of the 8th-order solution.
const B: &[(usize, f64)] = &[
    (0, 5.42937341165687622380535766363e-2),
    (5, 4.45031289275240888144113950566),
    (6, 1.89151789931450038304281599044),
    (7, -5.8012039600105847814672114227),
    (8, 3.1116436695781989440891606237e-1),
    (9, -1.52160949662516078556178806805e-1),
    (10, 2.01365400804030348374776537501e-1),
    (11, 4.47106157277725905176885569043e-2),
];

/// Weights of the 3rd-order embedded solution (`b - bhh` is its error).
const BHH: [(usize, f64); 3] = [
    (0, 0.244094488188976377952755905512),
    (8, 0.733846688281611857341361741547),
    (11, 0.220588235294117647058823529412e-1),
];

/// Error weights of the 5th-order embedded solution (`b - b5`).
const ER: [(usize, f64); 8] = [
    (0, 0.1312004499419488073250102996e-1),
    (5, -0.1225156446376204440720569753e1),
    (6, -0.4957589496572501915214079952),
    (7, 0.1664377182454986536961530415e1),
    (8, -0.3503288487499736816886487290),
    (9, 0.3341791187130174790297318841),
    (10, 0.8192320648511571246570742613e-1),
    (11, -0.2235530786388629525884427845e-1),
];

/// Dense-output coefficients of the four highest interpolant terms, over
/// stages 1, 6..16 (0-based 0, 5..15).
const D: [[f64; 12]; 4] = [
    [
        -0.84289382761090128651353491142e1,
        0.56671495351937776962531783590,
        -0.30689499459498916912797304727e1,
        0.23846676565120698287728149680e1,
        0.21170345824450282767155149946e1,
        -0.87139158377797299206789907490,
        0.22404374302607882758541771650e1,
        0.63157877876946881815570249290,
        -0.88990336451333310820698117400e-1,
        0.18148505520854727256656404962e2,
        -0.91946323924783554000451984436e1,
        -0.44360363875948939664310572000e1,
    ],
    [
        0.10427508642579134603413151009e2,
        0.24228349177525818288430175319e3,
        0.16520045171727028198505394887e3,
        -0.37454675472269020279518312152e3,
        -0.22113666853125306036270938578e2,
        0.77334326684722638389603898808e1,
        -0.30674084731089398182061213626e2,
        -0.93321305264302278729567221706e1,
        0.15697238121770843886131091075e2,
        -0.31139403219565177677282850411e2,
        -0.93529243588444783865713862664e1,
        0.35816841486394083752465898540e2,
    ],
    [
        0.19985053242002433820987653617e2,
        -0.38703730874935176555105901742e3,
        -0.18917813819516756882830838328e3,
        0.52780815920542364900561016686e3,
        -0.11573902539959630126141871134e2,
        0.68812326946963000169666922661e1,
        -0.10006050966910838403183860980e1,
        0.77771377980534432092869265740,
        -0.27782057523535084065932004339e1,
        -0.60196695231264120758267380846e2,
        0.84320405506677161018159903784e2,
        0.11992291136182789328035130030e2,
    ],
    [
        -0.25693933462703749003312586129e2,
        -0.15418974869023643374053993627e3,
        -0.23152937917604549567536039109e3,
        0.35763911791061412378285349910e3,
        0.93405324183624310003907691704e2,
        -0.37458323136451633156875139351e2,
        0.10409964950896230045147246184e3,
        0.29840293426660503123344363579e2,
        -0.43533456590011143754432175058e2,
        0.96324553959188282948394950600e2,
        -0.39177261675615439165231486172e2,
        -0.14972683625798562581422125276e3,
    ],
];

/// The stages the dense coefficients `D` multiply.
const D_STAGES: [usize; 12] = [0, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15];

// Step controller of DOP853 (Hairer's defaults): no step-size memory (beta = 0),
// new h within [h / 3.003, 6 h] (fac1 = 0.333, fac2 = 6), exponent 1/8.
const SAFE: f64 = 0.9;
const FAC_MIN: f64 = 1.0 / 6.0; // 1 / fac2
const FAC_MAX: f64 = 1.0 / 0.333; // 1 / fac1
const EXPO: f64 = 1.0 / 8.0;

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
}

/// The type of an absent rest.
pub type NoRest = fn(f64, &[f64], &mut [f64]);

impl<L: FnMut(f64, &[f64], &mut [f64])> System<L, NoRest> {
    /// A system that is all leading part: `y' = f(t, y)`.
    pub fn whole(f: L) -> Self {
        Self {
            lead: f,
            rest: None,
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

    let scale = |yi: f64, yj: f64| tol.atol + tol.rtol * yi.abs().max(yj.abs());
    (system.lead)(t0, &y[..e], &mut k[..e]);
    if let Some(rest) = system.rest.as_mut() {
        rest(t0, &y, &mut k[e..n]);
    }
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
    let seconds = super::time_budget(tol.max_steps, n);

    loop {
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
        if t + 1.01 * h >= t_end {
            h = t_end - t;
        }
        for s in 1..12 {
            lead_stage!(s, t, h);
        }
        stats.rhs_evals += 11;
        combine(&mut y1, &y, h, &k, n, B, 0..e);

        // Hairer's combined estimate: the 5th-order error, damped where the
        // 3rd-order one shows it to be a fluke of a small leading coefficient.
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
        let mut err = h.abs() * err5 * (1.0 / (e as f64 * deno)).sqrt();
        if !err.is_finite() || y1[..e].iter().any(|v| !v.is_finite()) {
            err = f64::INFINITY;
        }
        if err <= 1.0 && e < n {
            // Accepted by the error test: now the rest of the step.
            for s in 1..12 {
                rest_stage!(s, t, h);
            }
            combine(&mut y1, &y, h, &k, n, B, e..n);
            if y1[e..].iter().any(|v| !v.is_finite()) {
                err = f64::INFINITY;
            }
        }

        let t_new = if t + h >= t_end { t_end } else { t + h };
        let mut ok = err <= 1.0;
        if ok {
            // First-same-as-last: f at the new point starts the next step.
            (system.lead)(t_new, &y1[..e], &mut k[12 * n..12 * n + e]);
            if let Some(rest) = system.rest.as_mut() {
                rest(t_new, &y1, &mut k[12 * n + e..13 * n]);
            }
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
            while next_out < t_out.len() && t_out[next_out] <= t_stop {
                let row = &mut out[next_out * n..(next_out + 1) * n];
                if t_out[next_out] == t_new {
                    row.copy_from_slice(&y1);
                } else {
                    interpolate(&dense, n, t, h, t_out[next_out], row, 0..n);
                }
                next_out += 1;
            }
            stats.steps += 1;
            if let Some(te) = event {
                // Restart at the event: the state there from the interpolant,
                // mapped across the switch, and the new mode's derivative.
                interpolate(&dense, n, t, h, te, &mut y1, 0..n);
                std::mem::swap(&mut y, &mut y1);
                events.switch(te, &mut y);
                t = te;
                (system.lead)(t, &y[..e], &mut k[..e]);
                if let Some(rest) = system.rest.as_mut() {
                    rest(t, &y, &mut k[e..n]);
                }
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
            let fac = (err.powf(EXPO) / SAFE).clamp(FAC_MIN, FAC_MAX);
            let mut h_new = h / fac;
            if last_rejected {
                h_new = h_new.min(h);
            }
            last_rejected = false;
            h = h_new;
        } else {
            stats.rejected += 1;
            last_rejected = true;
            h /= if err <= 1.0 {
                // Accurate but the new point (or its interpolant) is not finite.
                10.0
            } else if err.is_finite() {
                (err.powf(EXPO) / SAFE).min(FAC_MAX)
            } else {
                10.0
            };
        }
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
