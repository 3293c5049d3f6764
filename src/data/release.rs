//! The hand release: the frames at a record's start where the bob is still in
//! the experimenter's hand (held nearly still, drifting, or pushed to a
//! release speed), found from the record itself.
//!
//! Rule: after the release the bob moves freely, so its accelerations obey
//! the pendulum's equations; in the hand they do not (a bob held 25 degrees
//! out does not accelerate, one pushed accelerates the wrong way). The polar
//! track (rho, theta) about the pivot is differentiated by a least-squares
//! quadratic over a 0.2 s window (at least 7 frames), and the free-motion
//! equations linearised in their parameters,
//!
//! ```text
//! rho'' - rho theta'^2 + g (1 - cos theta) = a0 + a1 rho          (bounce)
//! theta''                             = b0 sin theta + b1 rho' theta' / rho   (swing)
//! ```
//!
//! are fitted by least squares to the record after its first tenth (one
//! pass dropping residuals beyond 5 robust sigmas, so tracker jumps do not
//! steer it); their residual spread (1.4826 MAD) is the yardstick. The record
//! starts in the hand when its first windows miss those equations by more
//! than [`RELEASE_SIGMAS`] in either line; the release is placed halfway
//! between the first frame and the centre of the first window from which
//! [`CONSISTENT_WINDOWS`] windows in a row obey them (a window straddling a
//! release from rest still obeys them with frames of the hand in it). No mass, spring constant or length is needed: the equations'
//! coefficients come from the record, so `import` can tell before a rig
//! file is filled in. A start whose accelerations the equations predict to
//! be small (a bob held near its rest position) is not told apart from free
//! motion; there the hand's frames are as good as free ones.

pub use super::hand::{HandMotion, HandStart};
use super::types::Run;

/// Robust sigmas of the free-motion residual beyond which a window is in the hand.
pub const RELEASE_SIGMAS: f64 = 5.0;

/// Consecutive windows obeying the free-motion equations that mark the release.
pub const CONSISTENT_WINDOWS: usize = 4;

/// Value, rate and acceleration at sample `c` from a least-squares quadratic
/// over samples `c - h ..= c + h` (centred times, so the normal equations
/// are well conditioned).
fn local_quadratic(t: &[f64], y: &[f64], c: usize, h: usize) -> (f64, f64, f64) {
    let mut rows = Vec::with_capacity(3 * (2 * h + 1));
    let mut b = Vec::with_capacity(2 * h + 1);
    for k in c - h..=c + h {
        let d = t[k] - t[c];
        rows.extend_from_slice(&[1.0, d, d * d]);
        b.push(y[k]);
    }
    let a = nalgebra::DMatrix::from_row_slice(b.len(), 3, &rows);
    let rhs = nalgebra::DVector::from_vec(b);
    match a.svd(true, true).solve(&rhs, 1e-14) {
        Ok(s) => (s[0], s[1], 2.0 * s[2]),
        Err(_) => (y[c], 0.0, 0.0),
    }
}

/// Least squares of `rows` (two regressors) against `b`, then residuals.
fn fit_two(rows: &[[f64; 2]], b: &[f64], keep: &[bool]) -> Option<[f64; 2]> {
    let (mut a11, mut a12, mut a22, mut r1, mut r2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for ((x, y), &k) in rows.iter().zip(b).zip(keep) {
        if k {
            a11 += x[0] * x[0];
            a12 += x[0] * x[1];
            a22 += x[1] * x[1];
            r1 += x[0] * y;
            r2 += x[1] * y;
        }
    }
    let m = nalgebra::Matrix2::new(a11, a12, a12, a22);
    let c = m.lu().solve(&nalgebra::Vector2::new(r1, r2))?;
    c.iter().all(|v| v.is_finite()).then(|| [c[0], c[1]])
}

/// Residuals of one free-motion line fitted robustly over `fit_from..`, and its robust sigma.
fn robust_line(rows: &[[f64; 2]], b: &[f64], fit_from: usize) -> Option<(Vec<f64>, f64)> {
    let n = rows.len();
    let mut keep: Vec<bool> = (0..n).map(|i| i >= fit_from).collect();
    let mut sigma = f64::NAN;
    let mut res = vec![];
    for _ in 0..2 {
        let c = fit_two(rows, b, &keep)?;
        res = rows
            .iter()
            .zip(b)
            .map(|(x, y)| y - c[0] * x[0] - c[1] * x[1])
            .collect::<Vec<f64>>();
        let used: Vec<f64> = (fit_from..n).filter(|&i| keep[i]).map(|i| res[i]).collect();
        let med = crate::signal::median(&used);
        let mad = crate::signal::median(&used.iter().map(|r| (r - med).abs()).collect::<Vec<_>>());
        sigma = 1.4826 * mad;
        if !(sigma > 0.0 && sigma.is_finite()) {
            return None;
        }
        for i in fit_from..n {
            keep[i] = (res[i] - med).abs() <= 5.0 * sigma;
        }
    }
    Some((res, sigma))
}

/// The polar track of a run about the pivot: rho (distance) and theta.
fn polar_track(
    run: &Run,
    length_m: Option<f64>,
    pivot: (f64, f64),
) -> Option<(Vec<f64>, Vec<f64>)> {
    match (&run.x_m, &run.y_m, &run.stretch_m, &run.angle_rad) {
        (Some(x), Some(y), _, _) => Some(
            x.iter()
                .zip(y)
                .map(|(x, y)| {
                    let (dx, dy) = (x - pivot.0, y - pivot.1);
                    (dx.hypot(dy), dx.atan2(-dy))
                })
                .unzip(),
        ),
        (_, _, Some(r), Some(th)) => {
            let l = length_m?;
            Some((r.iter().map(|r| l + r).collect(), th.clone()))
        }
        _ => None,
    }
}

/// The hand's frames at the start of `run`, when its first windows miss the
/// free-motion equations (see the module's rule); `None` when the record
/// starts in free motion, is too short (under 60 samples), or shows no free
/// motion to compare with. `length_m` (the spring's natural length) is needed
/// only for stretch-and-angle runs; `excluded` is left false.
pub fn detect_hand_start(
    run: &Run,
    length_m: Option<f64>,
    pivot: (f64, f64),
    gravity: f64,
) -> Option<HandStart> {
    let t = &run.time_s;
    let n = t.len();
    if n < 60 {
        return None;
    }
    let (rho, th) = polar_track(run, length_m, pivot)?;
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    let h = ((0.1 / dt).round() as usize).max(3);
    if n < 2 * h + 30 {
        return None;
    }
    let centres: Vec<usize> = (h..n - h).collect();
    let mut radial_rows = vec![];
    let mut radial_b = vec![];
    let mut swing_rows = vec![];
    let mut swing_b = vec![];
    let mut scale = vec![];
    for &c in &centres {
        let (p, pd, pdd) = local_quadratic(t, &rho, c, h);
        let (a, ad, add) = local_quadratic(t, &th, c, h);
        radial_rows.push([1.0, p]);
        radial_b.push(pdd - p * ad * ad + gravity * (1.0 - a.cos()));
        swing_rows.push([a.sin(), pd * ad / p]);
        swing_b.push(add);
        scale.push((pdd.abs(), add.abs() * p));
    }
    let fit_from = (centres.len() / 10)
        .max((1.0 / dt) as usize)
        .min(centres.len() / 2);
    let (res_r, sd_r) = robust_line(&radial_rows, &radial_b, fit_from)?;
    let (res_s, sd_s) = robust_line(&swing_rows, &swing_b, fit_from)?;
    let miss: Vec<f64> = (0..centres.len())
        .map(|i| (res_r[i] / sd_r).abs().max((res_s[i] / sd_s).abs()))
        .collect();
    if miss[0] <= RELEASE_SIGMAS {
        return None;
    }
    // A hand's start is at most the first third of the record.
    let limit = centres.len() / 3;
    let first_free = (0..limit).find(|&i| {
        (i..i + CONSISTENT_WINDOWS).all(|j| miss.get(j).is_some_and(|&m| m <= RELEASE_SIGMAS))
    })?;
    // A release from rest is even in time about it, so a window that
    // straddles it still obeys the equations with up to half its frames in
    // the hand: the release is placed halfway between the first obeying
    // window's first frame and its centre.
    let release_index = centres[first_free] - h / 2;
    if release_index == 0 {
        return None;
    }
    let largest = miss[..first_free].iter().cloned().fold(0.0, f64::max);
    // Still: accelerations in the hand's windows below a third of what the
    // free equations would give there.
    let predicted: f64 = (0..first_free)
        .map(|i| (radial_b[i] - res_r[i]).abs() + (swing_b[i] - res_s[i]).abs() * rho[centres[i]])
        .sum();
    let measured: f64 = scale[..first_free].iter().map(|(a, b)| a + b).sum();
    let motion = if measured < predicted / 3.0 {
        HandMotion::HeldStill
    } else {
        HandMotion::MovedByHand
    };
    Some(HandStart {
        run: run.name.clone(),
        release_index,
        release_time_s: t[release_index],
        motion,
        largest_miss_sigmas: largest,
        excluded: false,
    })
}

impl Run {
    /// The run without its first `from` samples (the hand's frames).
    pub fn without_first(&self, from: usize) -> Run {
        let cut = |v: &Option<Vec<f64>>| v.as_ref().map(|v| v[from..].to_vec());
        Run {
            name: self.name.clone(),
            path: self.path.clone(),
            lines: self.lines[from.min(self.lines.len())..].to_vec(),
            time_s: self.time_s[from..].to_vec(),
            stretch_m: cut(&self.stretch_m),
            angle_rad: cut(&self.angle_rad),
            theta_dot_rad_s: cut(&self.theta_dot_rad_s),
            x_m: cut(&self.x_m),
            y_m: cut(&self.y_m),
            from_volts: self.from_volts,
            meta: self.meta.clone(),
        }
    }
}

/// Why a rig whose bob hangs on a hook is not searched for a hand release.
pub const HOOK_HAND_RELEASE_NOTE: &str = "hand release not looked for: the bob hangs on a hook \
([bob] mount = \"hook\"), and a bob swinging about its hook moves in three coordinates that \
the test's two free-motion equations do not describe (its own swing would read as the \
experimenter's hand); if a run starts in the hand, give its [initial] state or cut those frames";

impl super::types::Dataset {
    /// Every run's hand start (see [`detect_hand_start`]), none left out yet.
    /// None on a rig whose bob may swing on a hook ([`HOOK_HAND_RELEASE_NOTE`]):
    /// on the independent hook-camera rig (gen_hook.py) a bottle released at
    /// rest was taken to be in the hand for its first 2.2 s.
    pub fn detect_hand_starts(&self) -> Vec<HandStart> {
        if self.bob.may_swing() {
            return vec![];
        }
        let pivot = (
            self.camera.pivot_x_m.unwrap_or(0.0),
            self.camera.pivot_y_m.unwrap_or(0.0),
        );
        let g = self.rig.gravity_m_s2.unwrap_or(9.81);
        self.runs
            .iter()
            .filter_map(|run| detect_hand_start(run, self.rig.unstretched_length_m, pivot, g))
            .collect()
    }

    /// Leave out the hand's frames of every run that starts in the hand,
    /// unless its `[initial]` gives any of its state (the user's state at
    /// the first sample wins: those frames are kept). Each finding is kept
    /// in [`Dataset::hand_starts`] and said in the warnings, which travel
    /// into the fit JSON and the report. With `keep_start` (`--keep-start`)
    /// the frames are kept and the finding is still said.
    pub fn exclude_hand_starts(&mut self, keep_start: bool) {
        if self.bob.may_swing() {
            self.warnings.push(HOOK_HAND_RELEASE_NOTE.to_string());
        }
        let mut found = self.detect_hand_starts();
        for hs in &mut found {
            let Some(run) = self.runs.iter_mut().find(|r| r.name == hs.run) else {
                continue;
            };
            let i = &run.meta.initial;
            let declared = [i.r, i.theta, i.r_dot, i.theta_dot, i.phi, i.phi_dot]
                .iter()
                .any(Option::is_some);
            hs.excluded = !declared && !keep_start;
            if hs.excluded {
                *run = run.without_first(hs.release_index);
            }
            let mut s = hs.sentence();
            if declared {
                s.push_str(" (the run's [initial] gives its state at the first sample)");
            } else if keep_start {
                s.push_str(" (--keep-start)");
            }
            self.warnings.push(s);
        }
        self.hand_starts = found;
    }
}
