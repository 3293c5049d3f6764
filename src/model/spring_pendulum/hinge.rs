//! The hinged bob (`hinged-bob`, docs/MODEL.md "Real rigs: the hinged bob"):
//! the bob hangs on a hook at the spring's end and swings about it.
//!
//! Coordinates `q = (r, theta, phi)`, state `[r, theta, r', theta', phi, phi']`.
//! With `L = l + r`, `delta = theta - phi`, `M_r = m + m_s/3`, `mu = m + m_s/2`
//! and `J_b = m d_h^2 + I_h`, Lagrange's equations are `M(q) q'' = F(q, q')`:
//!
//! ```text
//!     | M_r              0                m d_h sin(delta)   |
//! M = | 0                M_r L^2          m d_h L cos(delta) |
//!     | m d_h sin(delta) m d_h L cos(delta)  J_b             |
//!
//! F_r   =  m d_h cos(delta) phi'^2 + M_r L theta'^2 - (Ft + k r + k3 r^3) + mu g cos(theta)
//!          - c_r r' + D_r
//! F_th  = -2 M_r L r' theta' - m d_h L sin(delta) phi'^2 - mu g L sin(theta)
//!          - c_theta theta' - tau_c s + c_h (phi' - theta') + D_th
//! F_phi = -2 m d_h cos(delta) r' theta' + m d_h L sin(delta) theta'^2 - m g d_h sin(phi)
//!          - c_h (phi' - theta') + D_phi
//! ```
//!
//! with the drag `D_q = -c_d |w| (w . dC/dq)`, `w = C'` the velocity of the
//! bob's centre. `M` is symmetric positive definite while `J_b > 0`; it is
//! factored (Cholesky), never inverted. The Jacobians follow from
//! `d q''/dz = M^-1 (dF/dz - (dM/dz) q'')` for every state and parameter `z`.

use super::{DrySign, Full, CD, CH, CR, CT, DH, FT, G, IH, K, K3, L, M, MS, N_SLOTS, TC};
use crate::model::MarkerPosition;
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

/// The state's components with the hinge.
pub(super) const STATE_NAMES: [&str; 6] = crate::model::STATE_NAMES;

/// Index of phi and phi' in the state.
pub(super) const PHI: usize = 4;
/// Index of phi' in the state.
pub(super) const PHI_DOT: usize = 5;

/// How the accelerations are solved for: the full 3x3 system, or a reduced one.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Solve {
    /// `M q'' = F`.
    Full,
    /// The pivot stuck (dry friction holding, the sign held at 0): theta'' = 0,
    /// the friction torque the constraint's multiplier; rows and columns r, phi.
    Stuck,
    /// A bob without inertia (`d_h = I_h = 0`, `J_b = 0`): the phi row is empty,
    /// so r and theta move as the point mass and the bob is carried along
    /// (`phi'' = theta''`; started aligned it stays aligned).
    Massless,
}

/// Everything at one state: the mass matrix, forces and accelerations.
struct At {
    len: f64,
    sin_th: f64,
    cos_th: f64,
    sin_phi: f64,
    cos_phi: f64,
    sd: f64,
    cd: f64,
    big_m: f64,
    mu: f64,
    md: f64,
    /// Drag: the centre's velocity `w`, its speed, and `dC/dq` per coordinate.
    w: Vector2<f64>,
    speed: f64,
    b: [Vector2<f64>; 3],
    s: f64,
    ds: f64,
    mass: Matrix3<f64>,
    force: Vector3<f64>,
    acc: Vector3<f64>,
    solve: Solve,
    /// `J_b - (m d_h sin delta)^2 / M_r - (m d_h L cos delta)^2 / (M_r L^2)`,
    /// the mass matrix's Schur complement on phi: computed once per state and
    /// shared by every solve there (the rhs and all Jacobian columns). `None`
    /// when it is not positive (M not positive definite, solved by LU).
    schur: Option<f64>,
    /// `M02 / M00` and `M12 / M11`, the block elimination's multipliers,
    /// shared like `schur` (each column's solve then waits on two divisions).
    elim: (f64, f64),
}

fn unit(angle_sin: f64, angle_cos: f64) -> Vector2<f64> {
    Vector2::new(angle_sin, -angle_cos)
}

/// The Schur complement `M22 - M20^2 / M00 - M21^2 / M11` of a mass matrix
/// with `M01 = 0`, when it and the two leading diagonal entries are positive
/// (the matrix is then positive definite).
fn schur_on_phi(m: &Matrix3<f64>) -> Option<f64> {
    let (a, b) = (m[(0, 0)], m[(1, 1)]);
    let s = m[(2, 2)] - m[(0, 2)] * m[(0, 2)] / a - m[(1, 2)] * m[(1, 2)] / b;
    (a > 0.0 && b > 0.0 && s > 0.0 && s.is_finite()).then_some(s)
}

impl At {
    fn new(f: &Full, x: &[f64], dry: DrySign) -> Self {
        let (r, th, rd, thd, phi, phid) = (x[0], x[1], x[2], x[3], x[PHI], x[PHI_DOT]);
        let len = f.l + r;
        let (sin_th, cos_th) = th.sin_cos();
        let (sin_phi, cos_phi) = phi.sin_cos();
        let (sd, cd) = (th - phi).sin_cos();
        let big_m = f.m + f.ms / 3.0;
        let mu = f.m + f.ms / 2.0;
        let md = f.m * f.dh;
        let jb = f.m * f.dh * f.dh + f.ih;
        let mass = Matrix3::new(
            big_m,
            0.0,
            md * sd,
            0.0,
            big_m * len * len,
            md * len * cd,
            md * sd,
            md * len * cd,
            jb,
        );
        // e_r = (sin theta, -cos theta), e_theta = (cos theta, sin theta), e_phi likewise.
        let e_r = unit(sin_th, cos_th);
        let e_th = Vector2::new(cos_th, sin_th);
        let e_phi = Vector2::new(cos_phi, sin_phi);
        let b = [e_r, e_th * len, e_phi * f.dh];
        let w = b[0] * rd + b[1] * thd + b[2] * phid;
        let speed = w.norm();
        let stuck = matches!(dry, DrySign::Held(h) if h == 0.0);
        let (s, ds) = dry.at(thd);
        let spring = f.ft + f.k * r + f.k3 * r * r * r;
        let slip = phid - thd;
        let drag = |q: usize| -f.cd * speed * w.dot(&b[q]);
        let force = Vector3::new(
            md * cd * phid * phid + big_m * len * thd * thd - spring + mu * f.g * cos_th
                - f.cr * rd
                + drag(0),
            -2.0 * big_m * len * rd * thd
                - md * len * sd * phid * phid
                - mu * f.g * len * sin_th
                - f.ct * thd
                - f.tc * s
                + f.ch * slip
                + drag(1),
            -2.0 * md * cd * rd * thd + md * len * sd * thd * thd
                - f.m * f.g * f.dh * sin_phi
                - f.ch * slip
                + drag(2),
        );
        let solve = if stuck {
            Solve::Stuck
        } else if jb == 0.0 {
            Solve::Massless
        } else {
            Solve::Full
        };
        let mut at = Self {
            len,
            sin_th,
            cos_th,
            sin_phi,
            cos_phi,
            sd,
            cd,
            big_m,
            mu,
            md,
            w,
            speed,
            b,
            s,
            ds,
            mass,
            force,
            acc: Vector3::zeros(),
            solve,
            schur: schur_on_phi(&mass),
            elim: (mass[(0, 2)] / mass[(0, 0)], mass[(1, 2)] / mass[(1, 1)]),
        };
        at.acc = at.solve(&at.force);
        at
    }

    /// `M^-1 v` in the way `self.solve` says (Cholesky of the positive definite
    /// mass matrix, or of its reduced block). The common case inline: it runs
    /// for the rhs and every Jacobian column.
    #[inline]
    fn solve(&self, v: &Vector3<f64>) -> Vector3<f64> {
        match (self.solve, self.schur) {
            (Solve::Full, Some(schur)) => {
                // Block elimination of the r and theta rows (M's (0, 1) entry
                // is zero): phi'' from the Schur complement, then r'' and
                // theta'' by back substitution.
                let m = &self.mass;
                let (a, b, c, e) = (m[(0, 0)], m[(1, 1)], m[(0, 2)], m[(1, 2)]);
                let (c_over_a, e_over_b) = self.elim;
                let x2 = (v[2] - c_over_a * v[0] - e_over_b * v[1]) / schur;
                Vector3::new((v[0] - c * x2) / a, (v[1] - e * x2) / b, x2)
            }
            _ => self.solve_otherwise(v),
        }
    }

    /// [`Self::solve`] off its common case.
    #[cold]
    fn solve_otherwise(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let m = &self.mass;
        let reduced = |i: usize, j: usize| -> Vector2<f64> {
            let block = Matrix2::new(m[(i, i)], m[(i, j)], m[(j, i)], m[(j, j)]);
            let rhs = Vector2::new(v[i], v[j]);
            match block.cholesky() {
                Some(c) => c.solve(&rhs),
                None => block.lu().solve(&rhs).unwrap_or(Vector2::repeat(f64::NAN)),
            }
        };
        match self.solve {
            // The Schur complement not positive: M not positive definite.
            Solve::Full => m.lu().solve(v).unwrap_or(Vector3::repeat(f64::NAN)),
            Solve::Stuck if m[(2, 2)] == 0.0 => Vector3::new(v[0] / m[(0, 0)], 0.0, 0.0),
            Solve::Stuck => {
                let a = reduced(0, 2);
                Vector3::new(a[0], 0.0, a[1])
            }
            Solve::Massless => {
                let a = reduced(0, 1);
                Vector3::new(a[0], a[1], a[1])
            }
        }
    }

    /// The mass matrix's derivative as the solve sees it: in the massless
    /// case the phi column carries no inertia (it is not solved for).
    fn dm_acc(&self, dm: &Matrix3<f64>) -> Vector3<f64> {
        let mut a = self.acc;
        if self.solve == Solve::Massless {
            a[2] = 0.0;
        }
        dm * a
    }

    /// `dD/dz` from the derivatives of `w` and of `dC/dq` with respect to z.
    fn drag_partial(&self, cd: f64, dw: Vector2<f64>, db: [Vector2<f64>; 3]) -> Vector3<f64> {
        if cd == 0.0 {
            return Vector3::zeros();
        }
        let dv = if self.speed > 0.0 {
            self.w.dot(&dw) / self.speed
        } else {
            0.0
        };
        Vector3::from_fn(|q, _| {
            -cd * (dv * self.w.dot(&self.b[q])
                + self.speed * (dw.dot(&self.b[q]) + self.w.dot(&db[q])))
        })
    }
}

/// The variables the accelerations are differentiated by.
#[derive(Debug, Clone, Copy)]
enum Var {
    R,
    Theta,
    Phi,
    RDot,
    ThetaDot,
    PhiDot,
    Slot(usize),
}

/// `dF/dz` and `dM/dz` at one state.
fn partials(f: &Full, x: &[f64], q: &At, z: Var) -> (Vector3<f64>, Matrix3<f64>) {
    let (r, rd, thd, phid) = (x[0], x[2], x[3], x[PHI_DOT]);
    let (len, sd, cd, bm, mu, md) = (q.len, q.sd, q.cd, q.big_m, q.mu, q.md);
    let (st, ct, sp, cp) = (q.sin_th, q.cos_th, q.sin_phi, q.cos_phi);
    let z2 = Vector2::zeros();
    let e_r = unit(st, ct);
    let e_th = Vector2::new(ct, st);
    let e_phi = Vector2::new(cp, sp);
    let n_phi = Vector2::new(-sp, cp);
    let sym = |rr: f64, tt: f64, pp: f64, rp: f64, tp: f64| {
        Matrix3::new(rr, 0.0, rp, 0.0, tt, tp, rp, tp, pp)
    };
    // The length L = l + r: F's terms in L and the drag's.
    let by_length = |spring_slope: f64| {
        let df = Vector3::new(
            bm * thd * thd - spring_slope,
            -2.0 * bm * rd * thd - md * sd * phid * phid - mu * f.g * st,
            md * sd * thd * thd,
        ) + q.drag_partial(f.cd, e_th * thd, [z2, e_th, z2]);
        (df, sym(0.0, 2.0 * bm * len, 0.0, 0.0, md * cd))
    };
    match z {
        Var::R => by_length(f.k + 3.0 * f.k3 * r * r),
        Var::Slot(L) => by_length(0.0),
        Var::Theta => {
            let df =
                Vector3::new(
                    -md * sd * phid * phid - mu * f.g * st,
                    -md * len * cd * phid * phid - mu * f.g * len * ct,
                    2.0 * md * sd * rd * thd + md * len * cd * thd * thd,
                ) + q.drag_partial(f.cd, e_th * rd - e_r * (len * thd), [e_th, -e_r * len, z2]);
            (df, sym(0.0, 0.0, 0.0, md * cd, -md * len * sd))
        }
        Var::Phi => {
            let df = Vector3::new(
                md * sd * phid * phid,
                md * len * cd * phid * phid,
                -2.0 * md * sd * rd * thd - md * len * cd * thd * thd - f.m * f.g * f.dh * cp,
            ) + q.drag_partial(f.cd, n_phi * (f.dh * phid), [z2, z2, n_phi * f.dh]);
            (df, sym(0.0, 0.0, 0.0, -md * cd, md * len * sd))
        }
        Var::RDot => {
            let df = Vector3::new(-f.cr, -2.0 * bm * len * thd, -2.0 * md * cd * thd)
                + q.drag_partial(f.cd, e_r, [z2; 3]);
            (df, Matrix3::zeros())
        }
        Var::ThetaDot => {
            let df = Vector3::new(
                2.0 * bm * len * thd,
                -2.0 * bm * len * rd - f.ct - f.tc * q.ds - f.ch,
                -2.0 * md * cd * rd + 2.0 * md * len * sd * thd + f.ch,
            ) + q.drag_partial(f.cd, e_th * len, [z2; 3]);
            (df, Matrix3::zeros())
        }
        Var::PhiDot => {
            let df = Vector3::new(
                2.0 * md * cd * phid,
                -2.0 * md * len * sd * phid + f.ch,
                -f.ch,
            ) + q.drag_partial(f.cd, e_phi * f.dh, [z2; 3]);
            (df, Matrix3::zeros())
        }
        Var::Slot(slot) => slot_partials(f, x, q, slot),
    }
}

/// `dF/dp` and `dM/dp` for a parameter slot other than `l`.
fn slot_partials(f: &Full, x: &[f64], q: &At, slot: usize) -> (Vector3<f64>, Matrix3<f64>) {
    let (r, rd, thd, phid) = (x[0], x[2], x[3], x[PHI_DOT]);
    let (len, sd, cd, mu) = (q.len, q.sd, q.cd, q.mu);
    let (st, ct, sp, cp) = (q.sin_th, q.cos_th, q.sin_phi, q.cos_phi);
    let zero = Matrix3::zeros();
    let slip = phid - thd;
    match slot {
        K => (Vector3::new(-r, 0.0, 0.0), zero),
        FT => (Vector3::new(-1.0, 0.0, 0.0), zero),
        K3 => (Vector3::new(-r * r * r, 0.0, 0.0), zero),
        CR => (Vector3::new(-rd, 0.0, 0.0), zero),
        CT => (Vector3::new(0.0, -thd, 0.0), zero),
        TC => (Vector3::new(0.0, -q.s, 0.0), zero),
        CH => (Vector3::new(0.0, slip, -slip), zero),
        CD => (Vector3::from_fn(|i, _| -q.speed * q.w.dot(&q.b[i])), zero),
        M => {
            let d = f.dh;
            let df = Vector3::new(
                d * cd * phid * phid + len * thd * thd + f.g * ct,
                -2.0 * len * rd * thd - d * len * sd * phid * phid - f.g * len * st,
                -2.0 * d * cd * rd * thd + d * len * sd * thd * thd - f.g * d * sp,
            );
            let dm = Matrix3::new(
                1.0,
                0.0,
                d * sd,
                0.0,
                len * len,
                d * len * cd,
                d * sd,
                d * len * cd,
                d * d,
            );
            (df, dm)
        }
        MS => {
            let df = Vector3::new(
                len * thd * thd / 3.0 + f.g * ct / 2.0,
                -2.0 * len * rd * thd / 3.0 - f.g * len * st / 2.0,
                0.0,
            );
            let mut dm = zero;
            dm[(0, 0)] = 1.0 / 3.0;
            dm[(1, 1)] = len * len / 3.0;
            (df, dm)
        }
        G => (
            Vector3::new(mu * ct, -mu * len * st, -f.m * f.dh * sp),
            zero,
        ),
        DH => {
            let m = f.m;
            let e_phi = Vector2::new(cp, sp);
            let df = Vector3::new(
                m * cd * phid * phid,
                -m * len * sd * phid * phid,
                -2.0 * m * cd * rd * thd + m * len * sd * thd * thd - m * f.g * sp,
            ) + q.drag_partial(
                f.cd,
                e_phi * phid,
                [Vector2::zeros(), Vector2::zeros(), e_phi],
            );
            let dm = Matrix3::new(
                0.0,
                0.0,
                m * sd,
                0.0,
                0.0,
                m * len * cd,
                m * sd,
                m * len * cd,
                2.0 * m * f.dh,
            );
            (df, dm)
        }
        IH => {
            let mut dm = zero;
            dm[(2, 2)] = 1.0;
            (Vector3::zeros(), dm)
        }
        // Slots a hinged model does not use (d_cm, I_cm).
        _ => (Vector3::zeros(), zero),
    }
}

/// `dx = f(x, p)` with the hinge.
pub(super) fn rhs(f: &Full, x: &[f64], dry: DrySign, dx: &mut [f64]) {
    let q = At::new(f, x, dry);
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = q.acc[0];
    dx[3] = q.acc[1];
    dx[PHI] = x[PHI_DOT];
    dx[PHI_DOT] = q.acc[2];
}

/// Exact `df/dx` (6 x 6) and `df/dp` (6 x n_p, the model's `slots`); with
/// `wanted` (indices into `slots`), only those `df/dp` columns (the others zero).
pub(super) fn jacobians(
    f: &Full,
    slots: &[usize],
    wanted: Option<&[usize]>,
    x: &[f64],
    dry: DrySign,
    dfdx: &mut [f64],
    dfdp: &mut [f64],
) {
    debug_assert!(slots.iter().all(|&s| s < N_SLOTS));
    let q = At::new(f, x, dry);
    let n = 6;
    let np = slots.len();
    dfdx[..n * n].fill(0.0);
    dfdp[..n * np].fill(0.0);
    dfdx[2] = 1.0;
    dfdx[n + 3] = 1.0;
    dfdx[PHI * n + PHI_DOT] = 1.0;
    // Acceleration rows of the state: r'' -> 2, theta'' -> 3, phi'' -> 5.
    let rows = [2, 3, PHI_DOT];
    let column = |z: Var| -> Vector3<f64> {
        let (df, dm) = partials(f, x, &q, z);
        q.solve(&(df - q.dm_acc(&dm)))
    };
    let state_vars = [
        (0, Var::R),
        (1, Var::Theta),
        (2, Var::RDot),
        (3, Var::ThetaDot),
        (PHI, Var::Phi),
        (PHI_DOT, Var::PhiDot),
    ];
    for (col, z) in state_vars {
        let da = column(z);
        for (k, &row) in rows.iter().enumerate() {
            dfdx[row * n + col] = da[k];
        }
    }
    for (j, &slot) in slots.iter().enumerate() {
        if wanted.is_some_and(|w| !w.contains(&j)) {
            continue;
        }
        let da = column(Var::Slot(slot));
        for (k, &row) in rows.iter().enumerate() {
            dfdp[row * np + j] = da[k];
        }
    }
}

/// `E = 1/2 q'^T M q' + V`, `V = 1/2 k r^2 + k3 r^4/4 + Ft r - m g (L cos(theta) + d_h cos(phi)) - (m_s/2) g L cos(theta)`.
pub(super) fn energy(f: &Full, x: &[f64]) -> f64 {
    let q = At::new(f, x, DrySign::Smooth);
    let u = Vector3::new(x[2], x[3], x[PHI_DOT]);
    let kinetic = 0.5 * u.dot(&(q.mass * u));
    let r = x[0];
    let potential = 0.5 * f.k * r * r + 0.25 * f.k3 * r.powi(4) + f.ft * r
        - f.m * f.g * (q.len * q.cos_th + f.dh * q.cos_phi)
        - f.ms / 2.0 * f.g * q.len * q.cos_th;
    kinetic + potential
}

/// `c_r r'^2 + c_theta theta'^2 + tau_c theta' s + c_h (phi' - theta')^2 + c_d |w|^3`.
pub(super) fn dissipated_power(f: &Full, x: &[f64]) -> f64 {
    let q = At::new(f, x, DrySign::Smooth);
    let (rd, thd) = (x[2], x[3]);
    let slip = x[PHI_DOT] - thd;
    f.cr * rd * rd
        + f.ct * thd * thd
        + f.tc * thd * q.s
        + f.ch * slip * slip
        + f.cd * q.speed.powi(3)
}

/// The marker on the bob, `marker_m` from the hinge along phi:
/// `H + a (sin phi, -cos phi)`, `H = L (sin theta, -cos theta)`.
pub(super) fn marker(
    f: &Full,
    slots: &[usize],
    x: &[f64],
    marker_m: f64,
    d_state: &mut [f64],
    d_params: &mut [f64],
) -> MarkerPosition {
    let n = 6;
    let (st, ct) = x[1].sin_cos();
    let (sp, cp) = x[PHI].sin_cos();
    let len = f.l + x[0];
    d_state[..2 * n].fill(0.0);
    d_state[0] = st;
    d_state[1] = len * ct;
    d_state[PHI] = marker_m * cp;
    d_state[n] = -ct;
    d_state[n + 1] = len * st;
    d_state[n + PHI] = marker_m * sp;
    let np = slots.len();
    d_params[..2 * np].fill(0.0);
    if let Some(jl) = slots.iter().position(|&s| s == L) {
        d_params[jl] = st;
        d_params[np + jl] = -ct;
    }
    MarkerPosition {
        x_m: len * st + marker_m * sp,
        y_m: -len * ct - marker_m * cp,
        d_marker: [sp, -cp],
    }
}

/// The linearised swing and bob modes about the hanging equilibrium (r at
/// `rs`, theta = phi = 0), lower first [rad/s]: the roots of
/// `det(K - omega^2 M) = 0` for `M = [[M_r L^2, m d_h L], [m d_h L, J_b]]`,
/// `K = diag(mu g L, m g d_h)`. `None` when the bob has no pendulum of its own
/// (`d_h = 0`).
pub(super) fn modes(f: &Full, rs: f64) -> Option<(f64, f64)> {
    let len = f.l + rs;
    let big_m = f.m + f.ms / 3.0;
    let mu = f.m + f.ms / 2.0;
    let jb = f.m * f.dh * f.dh + f.ih;
    let (m11, m12, m22) = (big_m * len * len, f.m * f.dh * len, jb);
    let (k11, k22) = (mu * f.g * len, f.m * f.g * f.dh);
    if k22 <= 0.0 || m22 <= 0.0 {
        return None;
    }
    // det(M) w^4 - (k11 m22 + k22 m11) w^2 + k11 k22 = 0.
    let a = m11 * m22 - m12 * m12;
    let b = k11 * m22 + k22 * m11;
    let c = k11 * k22;
    let disc = (b * b - 4.0 * a * c).max(0.0).sqrt();
    // The smaller root by the stable form 2c / (b + disc).
    let low = 2.0 * c / (b + disc);
    let high = (b + disc) / (2.0 * a);
    Some((low.sqrt(), high.sqrt()))
}

#[cfg(test)]
mod tests;
