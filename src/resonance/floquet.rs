//! The mass band of the autoparametric resonance, computed exactly.
//!
//! A pure bounce (theta = 0) is an exact solution of the spring pendulum: the
//! radial equation alone, a one-degree-of-freedom oscillator, periodic when the
//! radial damping is off. Linearising the swing equation about theta = 0 along
//! that orbit gives a Hill equation whose monodromy over one bounce period
//! decides whether a small swing grows. The monodromy here is the swing block
//! of the model's own variational equations (its exact Jacobian), integrated
//! over the exactly located period of the exact nonlinear orbit: no
//! small-amplitude expansion enters. The classic first-order (Vitt-Gorelik)
//! band is computed beside it only to say how far off it is.
//!
//! Every function takes the model and a parameter vector in the model's order;
//! the bob mass is varied through the model's `m` parameter, everything else
//! (spring mass, pre-tension, a cubic spring term) held at its value.

use super::ResonanceError;
use crate::model::{Model, SpringPendulum};
use crate::sim::{simulate, DryFriction, SensitivitySpec, Tolerances};

/// Integrator tolerances of the orbit and monodromy integrations (relative,
/// absolute in m, rad, m/s, rad/s): the margin is then accurate to ~1e-9.
const ORBIT_TOL: Tolerances = Tolerances {
    rtol: 1e-11,
    atol: 1e-14,
    max_steps: 200_000,
    dry_friction: DryFriction::Smooth,
    deadline: None,
    step_budget: crate::sim::StepBudget::DEFAULT,
};

/// Which dissipation the linearised swing equation carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Damping {
    /// Every dissipation term off: the conservative band.
    Undamped,
    /// The pivot's viscous torque c_theta on the swing. The bounce is held at its
    /// amplitude (c_r off, so the orbit is periodic) and dry friction tau_c is
    /// left out: it has no linearisation at theta' = 0 (it holds an
    /// infinitesimal swing still, whatever the pumping).
    PivotViscous,
}

/// The parameter vector with the dissipation `damping` does not keep set to zero.
pub fn band_parameters(model: &SpringPendulum, p: &[f64], damping: Damping) -> Vec<f64> {
    let mut q = p.to_vec();
    let mut zero = |name: &str| {
        if let Some(i) = model.param_index(name) {
            q[i] = 0.0;
        }
    };
    zero("c_r");
    zero("tau_c");
    // Air drag damps the bounce too (not periodic) and is quadratic (no
    // linear damping of an infinitesimal swing at rest).
    zero("c_d");
    if damping == Damping::Undamped {
        zero("c_theta");
    }
    q
}

/// Index of the bob mass in the parameter vector.
pub fn mass_index(model: &SpringPendulum) -> Result<usize, ResonanceError> {
    model
        .param_index("m")
        .ok_or(ResonanceError::MissingParameter("m"))
}

/// `p` with the bob mass set to `m` [kg].
pub fn with_mass(model: &SpringPendulum, p: &[f64], m: f64) -> Vec<f64> {
    let mut q = p.to_vec();
    if let Some(i) = model.param_index("m") {
        q[i] = m;
    }
    q
}

fn value(model: &SpringPendulum, p: &[f64], name: &str) -> f64 {
    model.param_index(name).map_or(0.0, |i| p[i])
}

/// Radial potential relative to r = 0 [J]: integral of (spring force - mu g) dr,
/// i.e. k r^2/2 + k3 r^4/4 + (Ft - mu g) r. Its minimum is the static stretch.
pub fn radial_potential(model: &SpringPendulum, p: &[f64], r: f64) -> f64 {
    let k = value(model, p, "k");
    let k3 = value(model, p, "k3");
    let ft = value(model, p, "Ft");
    let mu = value(model, p, "m") + value(model, p, "m_s") / 2.0;
    let g = value(model, p, "g");
    0.5 * k * r * r + 0.25 * k3 * r.powi(4) + (ft - mu * g) * r
}

/// The bob mass at which the linearised bounce frequency is twice the swing
/// frequency (omega_r = 2 omega_theta), with the model's spring mass,
/// pre-tension and tangent stiffness. For a linear spring this is
/// m* = (k l - Ft)/(3 g) - m_s/2; here it is the root of omega_r - 2 omega_theta
/// in m, so a cubic spring term is honoured too.
pub fn resonant_mass(model: &SpringPendulum, p: &[f64]) -> Result<f64, ResonanceError> {
    let ms = value(model, p, "m_s");
    let ft = value(model, p, "Ft");
    let g = value(model, p, "g");
    // Below this mass the pre-tension holds the spring closed (no static stretch).
    let m_closed = (ft / g - ms / 2.0).max(0.0);
    let detuning = |m: f64| {
        let (wr, wt) = model.linear_frequencies(&with_mass(model, p, m));
        wr - 2.0 * wt
    };
    let mut lo = m_closed + 1e-9 * (1.0 + m_closed);
    if detuning(lo).is_nan() || detuning(lo) <= 0.0 {
        return Err(ResonanceError::NoResonantMass {
            reason: "even the lightest mass that stretches the spring has omega_r <= 2 omega_theta (k l <= 4 Ft for a linear spring)".into(),
        });
    }
    let mut hi = 2.0 * lo.max(1e-3);
    let mut tries = 0;
    while detuning(hi) > 0.0 {
        lo = hi;
        hi *= 2.0;
        tries += 1;
        if tries > 80 {
            return Err(ResonanceError::NoResonantMass {
                reason: "omega_r stays above 2 omega_theta for every mass".into(),
            });
        }
    }
    Ok(bisect(detuning, lo, hi, 1e-14))
}

/// Root of `f` in `[lo, hi]` where `f(lo)` and `f(hi)` differ in sign (Illinois
/// regula falsi, stopped when the bracket is below `rel_tol` relative).
pub(crate) fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64, rel_tol: f64) -> f64 {
    let mut flo = f(lo);
    let mut fhi = f(hi);
    if flo == 0.0 {
        return lo;
    }
    if fhi == 0.0 {
        return hi;
    }
    let mut side = 0i8;
    for _ in 0..200 {
        if (hi - lo).abs() <= rel_tol * hi.abs().max(lo.abs()) {
            break;
        }
        let mut x = (lo * fhi - hi * flo) / (fhi - flo);
        if !(x > lo.min(hi) && x < lo.max(hi)) {
            x = 0.5 * (lo + hi);
        }
        let fx = f(x);
        if fx == 0.0 {
            return x;
        }
        if (fx < 0.0) == (flo < 0.0) {
            lo = x;
            flo = fx;
            if side == -1 {
                fhi /= 2.0;
            }
            side = -1;
        } else {
            hi = x;
            fhi = fx;
            if side == 1 {
                flo /= 2.0;
            }
            side = 1;
        }
    }
    0.5 * (lo + hi)
}

/// The lowest stretch the bounce released at rest from `rs + a` reaches [m]
/// (the other turning point: equal radial potential), and the static stretch.
pub fn turning_points(model: &SpringPendulum, p: &[f64], a: f64) -> (f64, f64) {
    let rs = model.static_stretch(p);
    let top = rs + a;
    let v_top = radial_potential(model, p, top);
    let f = |r: f64| radial_potential(model, p, r) - v_top;
    // The potential rises monotonically below rs; search down to where it exceeds v_top.
    let mut lo = rs - a;
    let mut step = a.max(1e-6);
    let mut tries = 0;
    while f(lo) < 0.0 && tries < 60 {
        lo -= step;
        step *= 2.0;
        tries += 1;
    }
    (bisect(f, lo, rs, 1e-14), rs)
}

/// Bob mass [kg] below which a bounce of amplitude `a` [m] (released at rest
/// from rs + a) reaches zero stretch: the pre-tensioned spring's coils close
/// (the spring goes slack), which the model's linear spring law does not
/// describe. `None` when no mass that stretches the spring is that light.
pub fn slack_mass(model: &SpringPendulum, p: &[f64], a: f64) -> Option<f64> {
    let ft = value(model, p, "Ft");
    let g = value(model, p, "g");
    let ms = value(model, p, "m_s");
    // Lowest turning point minus zero: increases with mass (heavier bobs hang lower).
    let margin = |m: f64| turning_points(model, &with_mass(model, p, m), a).0;
    let m_closed = (ft / g - ms / 2.0).max(0.0);
    let lo = m_closed + 1e-12 * (1.0 + m_closed);
    if margin(lo) >= 0.0 {
        return None;
    }
    let mut hi = (2.0 * lo).max(1e-3);
    let mut tries = 0;
    while margin(hi) < 0.0 && tries < 80 {
        hi *= 2.0;
        tries += 1;
    }
    Some(bisect(margin, lo, hi, 1e-13))
}

/// The swing block of the monodromy over one bounce period.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct Monodromy {
    /// Bounce period [s] of the exact orbit.
    pub period_s: f64,
    /// Trace of the 2x2 swing monodromy.
    pub trace: f64,
    /// Its determinant (1 without damping: the swing equation is Hamiltonian).
    pub det: f64,
    /// Largest Floquet multiplier modulus: above 1 the swing grows.
    pub spectral_radius: f64,
}

impl Monodromy {
    /// Negative inside the principal (period-doubling) tongue: tr + 1 + det.
    /// A real 2x2 map with 0 < det has a multiplier below -1 exactly when
    /// tr < -(1 + det); the multipliers are then real and negative, the swing
    /// grows at half the bounce frequency (omega_r near 2 omega_theta).
    pub fn margin(&self) -> f64 {
        self.trace + 1.0 + self.det
    }
    /// Growth rate of the swing amplitude [1/s] (negative: decays).
    pub fn growth_rate(&self) -> f64 {
        self.spectral_radius.ln() / self.period_s
    }
}

/// Period [s] of the bounce released at rest from `rs + a`: the first return of
/// r' to zero at the top, located by Newton's method on r'(T) = 0 from the
/// linearised period.
pub fn bounce_period(model: &SpringPendulum, p: &[f64], a: f64) -> Result<f64, ResonanceError> {
    let rs = model.static_stretch(p);
    let x0 = [rs + a, 0.0, 0.0, 0.0];
    let (wr, _) = model.linear_frequencies(p);
    let t_lin = std::f64::consts::TAU / wr;
    // Integrate to 80% of the linear period once, then Newton steps from there:
    // each step is a short integration.
    let t_mid = 0.8 * t_lin;
    let mid = simulate(model, p, &x0, 0.0, &[t_mid], &ORBIT_TOL, None)?;
    let x_mid: Vec<f64> = (0..4).map(|i| mid.state(0, i)).collect();
    // Half-period check: the lowest point must have been passed (r' > 0 before the top).
    let mut t = t_lin;
    let mut dx = [0.0; 4];
    for _ in 0..30 {
        let s = simulate(model, p, &x_mid, t_mid, &[t], &ORBIT_TOL, None)?;
        let x: Vec<f64> = (0..4).map(|i| s.state(0, i)).collect();
        model.rhs(&x, p, &mut dx);
        let step = x[2] / dx[2];
        t -= step;
        if !(t > t_mid && t < 1.5 * t_lin) {
            return Err(ResonanceError::Orbit {
                amplitude_m: a,
                reason:
                    "the bounce period could not be located (the orbit is far from the linear one)"
                        .into(),
            });
        }
        if step.abs() < 1e-13 * t {
            return Ok(t);
        }
    }
    Ok(t)
}

/// Swing monodromy along the pure bounce of amplitude `a` [m] (released at rest
/// from rs + a). `p` is used as given: pass it through [`band_parameters`] first
/// (a damped bounce is not periodic).
pub fn swing_monodromy(
    model: &SpringPendulum,
    p: &[f64],
    a: f64,
) -> Result<Monodromy, ResonanceError> {
    let period_s = bounce_period(model, p, a)?;
    let rs = model.static_stretch(p);
    let spec = SensitivitySpec {
        params: vec![],
        initial_state: true,
    };
    let traj = simulate(
        model,
        p,
        &[rs + a, 0.0, 0.0, 0.0],
        0.0,
        &[period_s],
        &ORBIT_TOL,
        Some(&spec),
    )?;
    // Swing block: rows and columns theta (1) and theta' (3) of d x(T) / d x(0).
    let m11 = traj.sensitivity(0, 1, 1);
    let m12 = traj.sensitivity(0, 1, 3);
    let m21 = traj.sensitivity(0, 3, 1);
    let m22 = traj.sensitivity(0, 3, 3);
    let trace = m11 + m22;
    let det = m11 * m22 - m12 * m21;
    let disc = trace * trace / 4.0 - det;
    let spectral_radius = if disc >= 0.0 {
        (trace.abs() / 2.0 + disc.sqrt()).max((trace.abs() / 2.0 - disc.sqrt()).abs())
    } else {
        det.abs().sqrt()
    };
    Ok(Monodromy {
        period_s,
        trace,
        det,
        spectral_radius,
    })
}

/// The principal instability band at one bounce amplitude.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct Band {
    /// Lightest unstable bob mass [kg] (the slack mass when slack-limited).
    pub lo: f64,
    /// Heaviest unstable bob mass [kg].
    pub hi: f64,
    /// The band's lower edge is the slack-spring limit, not an instability edge.
    pub slack_limited: bool,
    /// Largest growth rate of the swing amplitude in the band [1/s].
    pub peak_growth_rate_per_s: f64,
    /// Mass of the largest growth rate [kg].
    pub peak_mass_kg: f64,
}

/// Where the band search looks: masses between a quarter and four times the
/// resonant mass (the principal tongue only: the ratio omega_r/omega_theta
/// runs from about 3.6 to 1.3 there, so no other tongue with negative
/// multipliers lies inside), and never below the slack mass.
fn search_range(
    model: &SpringPendulum,
    p: &[f64],
    a: f64,
) -> Result<(f64, f64, Option<f64>), ResonanceError> {
    let m_star = resonant_mass(model, p)?;
    let slack = slack_mass(model, p, a);
    let lo = (m_star / 4.0).max(slack.map_or(0.0, |s| s * (1.0 + 1e-9)));
    Ok((lo, 4.0 * m_star, slack))
}

/// The unstable mass range for a bounce of amplitude `a` [m] with the given
/// damping; `None` when no mass in the search range is unstable (the
/// amplitude is below the damped threshold). `p` is the full parameter vector;
/// the dissipation is chosen by `damping`.
pub fn mass_band(
    model: &SpringPendulum,
    p: &[f64],
    a: f64,
    damping: Damping,
) -> Result<Option<Band>, ResonanceError> {
    let q = band_parameters(model, p, damping);
    let (lo, hi, slack) = search_range(model, &q, a)?;
    if lo >= hi {
        return Ok(None);
    }
    let margin = |m: f64| -> Result<f64, ResonanceError> {
        Ok(swing_monodromy(model, &with_mass(model, &q, m), a)?.margin())
    };
    tongue(
        margin,
        lo,
        hi,
        slack.is_some_and(|s| lo <= s * (1.0 + 1e-6)),
    )
    .map(|found| {
        found.map(|(lo, hi, slack_limited, peak)| {
            let mono = swing_monodromy(model, &with_mass(model, &q, peak), a);
            Band {
                lo,
                hi,
                slack_limited,
                peak_growth_rate_per_s: mono.map_or(f64::NAN, |m| m.growth_rate()),
                peak_mass_kg: peak,
            }
        })
    })
}

/// The interval where `margin` is negative around its minimum on [lo, hi]:
/// a geometric grid, a golden-section refinement of the grid's minimum, then
/// regula falsi to each edge. Returns (lo, hi, lower edge is the range's end
/// and that end is the slack limit, mass of the minimum).
pub(crate) fn tongue(
    margin: impl Fn(f64) -> Result<f64, ResonanceError>,
    lo: f64,
    hi: f64,
    lo_is_slack: bool,
) -> Result<Option<(f64, f64, bool, f64)>, ResonanceError> {
    const GRID: usize = 25;
    let ratio = (hi / lo).powf(1.0 / (GRID - 1) as f64);
    let grid: Vec<f64> = (0..GRID).map(|i| lo * ratio.powi(i as i32)).collect();
    let values = grid
        .iter()
        .map(|&m| margin(m))
        .collect::<Result<Vec<_>, _>>()?;
    let imin = (0..GRID)
        .min_by(|&i, &j| values[i].total_cmp(&values[j]))
        .unwrap_or(0);
    // Golden section in the bracket of the grid's minimum: the tongue may be
    // narrower than the grid spacing at small amplitudes.
    let (mut a, mut b) = (grid[imin.saturating_sub(1)], grid[(imin + 1).min(GRID - 1)]);
    let phi = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - phi * (b - a);
    let mut d = a + phi * (b - a);
    let mut fc = margin(c)?;
    let mut fd = margin(d)?;
    let mut best = (values[imin], grid[imin]);
    for _ in 0..80 {
        if fc.min(fd) < 0.0 && best.0 < 0.0 {
            // Inside already: the minimum only needs to be inside, not exact.
            if (b - a) < 1e-3 * b {
                break;
            }
        }
        if (b - a) < 1e-10 * b {
            break;
        }
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - phi * (b - a);
            fc = margin(c)?;
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + phi * (b - a);
            fd = margin(d)?;
        }
        for (f, m) in [(fc, c), (fd, d)] {
            if f < best.0 {
                best = (f, m);
            }
        }
    }
    let (fmin, mmin) = best;
    if fmin >= 0.0 {
        return Ok(None);
    }
    // Edges: the nearest grid point on each side with a positive margin brackets it.
    let eval = |m: f64| margin(m).unwrap_or(f64::NAN);
    let left = (0..GRID).rev().find(|&i| grid[i] < mmin && values[i] > 0.0);
    let right = (0..GRID).find(|&i| grid[i] > mmin && values[i] > 0.0);
    let (edge_lo, slack_limited) = match left {
        Some(i) => (bisect(eval, grid[i], mmin, 1e-12), false),
        None => (lo, lo_is_slack),
    };
    let edge_hi = match right {
        Some(i) => bisect(eval, mmin, grid[i], 1e-12),
        None => hi,
    };
    Ok(Some((edge_lo, edge_hi, slack_limited, mmin)))
}

/// Damping ratio of the swing from the pivot's viscous torque at mass `m`:
/// zeta_theta = c_theta / (2 M L^2 omega_theta).
pub fn swing_damping_ratio(model: &SpringPendulum, p: &[f64]) -> f64 {
    let ct = value(model, p, "c_theta");
    let big_m = value(model, p, "m") + value(model, p, "m_s") / 3.0;
    let len = value(model, p, "l") + model.static_stretch(p);
    let (_, wt) = model.linear_frequencies(p);
    ct / (2.0 * big_m * len * len * wt)
}

/// The classic first-order band (Vitt & Gorelik 1933): a bounce of relative
/// amplitude x0 = a/L pumps the swing when
/// |omega_r - 2 omega_theta| < omega_theta sqrt((3 x0/2)^2 - 4 zeta_theta^2),
/// each quantity at the mass in question. Searched over the same range as
/// [`mass_band`]; `None` when the inequality holds nowhere.
pub fn classic_band(
    model: &SpringPendulum,
    p: &[f64],
    a: f64,
    damping: Damping,
) -> Result<Option<(f64, f64)>, ResonanceError> {
    let q = band_parameters(model, p, damping);
    let (lo, hi, _) = search_range(model, &q, a)?;
    if lo >= hi {
        return Ok(None);
    }
    let margin = |m: f64| -> Result<f64, ResonanceError> {
        let pm = with_mass(model, &q, m);
        let (wr, wt) = model.linear_frequencies(&pm);
        let len = value(model, &pm, "l") + model.static_stretch(&pm);
        let x0 = a / len;
        let zeta = swing_damping_ratio(model, &pm);
        let sigma = wr - 2.0 * wt;
        Ok(sigma * sigma - wt * wt * ((1.5 * x0).powi(2) - 4.0 * zeta * zeta))
    };
    Ok(tongue(margin, lo, hi, false)?.map(|(l, h, _, _)| (l, h)))
}

/// Smallest bounce amplitude [m] at which the damped band is not empty (some
/// mass lets the bounce pump the swing against the pivot's viscous damping),
/// to 0.1% relative. `None` when even the largest amplitude that keeps the
/// spring taut at the resonant mass does not (or the rig has no c_theta, so
/// the threshold is zero).
pub fn threshold_amplitude(
    model: &SpringPendulum,
    p: &[f64],
) -> Result<Option<f64>, ResonanceError> {
    if value(model, p, "c_theta") <= 0.0 {
        return Ok(None);
    }
    let q = band_parameters(model, p, Damping::PivotViscous);
    let m_star = resonant_mass(model, &q)?;
    let rs_star = model.static_stretch(&with_mass(model, &q, m_star));
    let has_band = |a: f64| -> Result<bool, ResonanceError> {
        Ok(mass_band(model, p, a, Damping::PivotViscous)?.is_some())
    };
    let mut hi = 0.98 * rs_star;
    if !has_band(hi)? {
        return Ok(None);
    }
    // Start from the classic threshold x0 = 4 zeta / 3, which is close.
    let zeta = swing_damping_ratio(model, &with_mass(model, &q, m_star));
    let len = value(model, &q, "l") + rs_star;
    let guess = (4.0 * zeta / 3.0 * len).min(hi);
    let mut lo = guess / 2.0;
    while has_band(lo)? {
        hi = lo;
        lo /= 2.0;
        if lo < 1e-9 {
            return Ok(Some(0.0));
        }
    }
    if has_band(guess)? && guess < hi {
        hi = guess;
    } else if guess > lo && guess < hi {
        lo = guess;
    }
    while hi - lo > 1e-3 * hi {
        let mid = 0.5 * (lo + hi);
        if has_band(mid)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(Some(0.5 * (lo + hi)))
}

/// Linear-spring closed form of the resonant bob mass, m* = (k l - Ft)/(3 g) - m_s/2
/// (Olsson 1976 with pre-tension and spring mass), for comparison.
pub fn resonant_mass_closed_form(model: &SpringPendulum, p: &[f64]) -> f64 {
    let k = value(model, p, "k");
    let ft = value(model, p, "Ft");
    let l = value(model, p, "l");
    let g = value(model, p, "g");
    (k * l - ft) / (3.0 * g) - value(model, p, "m_s") / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn craig() -> (SpringPendulum, Vec<f64>) {
        (
            SpringPendulum::truth(),
            vec![172.8, 5.71, 0.0, 0.0, 0.0, 1.815, 0.1445, 0.333, 9.81],
        )
    }

    #[test]
    fn resonant_mass_is_the_closed_form_for_a_linear_spring() {
        let (model, p) = craig();
        let m = resonant_mass(&model, &p).unwrap();
        assert!(
            (m - resonant_mass_closed_form(&model, &p)).abs() < 1e-10,
            "{m}"
        );
        // The anchors' checked value: 1.689 kg with spring mass.
        assert!((m - 1.689).abs() < 5e-4, "{m}");
        let design = SpringPendulum::design();
        let m = resonant_mass(&design, &[172.8, 5.71, 1.815, 0.333, 9.81]).unwrap();
        assert!((m - 1.761).abs() < 5e-4, "{m}");
    }

    #[test]
    fn linear_spring_bounce_period_is_two_pi_sqrt_m_over_k() {
        let (model, p) = craig();
        let t = bounce_period(&model, &p, 0.04).unwrap();
        let big_m = 1.815 + 0.1445 / 3.0;
        let exact = std::f64::consts::TAU * (big_m / 172.8f64).sqrt();
        assert!((t - exact).abs() < 1e-10 * exact, "{t} vs {exact}");
    }

    #[test]
    fn slack_mass_of_a_linear_spring_is_where_the_static_stretch_equals_the_amplitude() {
        let (model, p) = craig();
        let a = 0.045;
        let m = slack_mass(&model, &p, a).unwrap();
        let rs = model.static_stretch(&with_mass(&model, &p, m));
        assert!((rs - a).abs() < 1e-10, "{rs}");
    }

    #[test]
    fn undamped_monodromy_is_symplectic() {
        let (model, p) = craig();
        let mono = swing_monodromy(&model, &p, 0.02).unwrap();
        assert!((mono.det - 1.0).abs() < 1e-8, "{mono:?}");
    }

    #[test]
    fn design_model_band_matches_the_anchors_checked_floquet_values() {
        // turn2-anchors: unstable 1.67-1.85 kg for 10 mm, 1.59-1.94 kg for 20 mm.
        let model = SpringPendulum::design();
        let p = [172.8, 5.71, 1.815, 0.333, 9.81];
        for (a, lo, hi) in [(0.01, 1.67, 1.85), (0.02, 1.59, 1.94)] {
            let band = mass_band(&model, &p, a, Damping::Undamped)
                .unwrap()
                .unwrap();
            assert!(
                (band.lo - lo).abs() < 0.006 && (band.hi - hi).abs() < 0.006,
                "{a}: {band:?}"
            );
        }
    }
}
