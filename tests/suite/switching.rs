//! Dry friction by its exact law (`DryFriction::Switched`): the sign held
//! between located switches, sticking included. Checked against what the
//! physics and the maths guarantee: it is the limit of the smooth law as its
//! band shrinks, a stuck pivot holds still, friction never adds energy, and
//! the sensitivities carried across switches and stops are the derivatives of
//! the solution (central differences of independent integrations).

use crate::common::grid;
use springid::data::Channel;
use springid::investigate::RANKING_RTOL;
use springid::model::{Model, ParamSpec, SpringPendulum};
use springid::sim::{simulate, DryFriction, SensitivitySpec, Tolerances, Trajectory};

/// The craig-2017 truth: k, Ft, c_r, c_theta, tau_c, m, m_s, l, g.
const TRUTH: [f64; 9] = [171.4, 5.83, 0.138, 0.010, 0.003, 1.815, 0.1445, 0.333, 9.81];

fn switched(rtol: f64) -> Tolerances {
    Tolerances {
        rtol,
        atol: rtol * 1e-3,
        dry_friction: DryFriction::Switched,
        ..Tolerances::default()
    }
}

/// The truth model with dry friction as `tanh(theta'/eps)` for any `eps`,
/// written here from the held-sign right-hand side (`rhs_switched` with the
/// sign factor `tanh(theta'/eps)` in place of +-1).
struct Smoothed {
    model: SpringPendulum,
    eps: f64,
}

impl Model for Smoothed {
    fn name(&self) -> String {
        format!("truth, dry friction tanh(theta'/{})", self.eps)
    }
    fn state_names(&self) -> &'static [&'static str] {
        self.model.state_names()
    }
    fn parameters(&self) -> Vec<ParamSpec> {
        self.model.parameters()
    }
    fn observed_state(&self, channel: Channel) -> Option<usize> {
        self.model.observed_state(channel)
    }
    fn rhs(&self, x: &[f64], p: &[f64], dx: &mut [f64]) {
        self.model.rhs_switched(x, p, (x[3] / self.eps).tanh(), dx);
    }
}

fn max_abs_difference(a: &Trajectory, b: &Trajectory, state: usize) -> f64 {
    (0..a.times.len())
        .map(|k| (a.state(k, state) - b.state(k, state)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_switched_law_is_the_limit_of_the_smooth_law_as_its_band_shrinks() {
    let times = grid(60.0, 100.0);
    let x0 = [0.115, 0.021, 0.0, 0.0];
    let exact = simulate(
        &SpringPendulum::truth(),
        &TRUTH,
        &x0,
        0.0,
        &times,
        &switched(1e-11),
        None,
    )
    .unwrap();
    let smooth_tol = Tolerances {
        rtol: 1e-11,
        atol: 1e-14,
        ..Tolerances::default()
    };
    let gap = |eps: f64| {
        let model = Smoothed {
            model: SpringPendulum::truth(),
            eps,
        };
        let s = simulate(&model, &TRUTH, &x0, 0.0, &times, &smooth_tol, None).unwrap();
        (
            max_abs_difference(&exact, &s, 0),
            max_abs_difference(&exact, &s, 1),
        )
    };
    let (r_wide, theta_wide) = gap(2.5e-5);
    let (r_narrow, theta_narrow) = gap(2.5e-6);
    // The band's effect is first order in eps: ten times narrower, several
    // times closer (measured 7.7x in theta, 10x in r), and at 2.5e-6 rad/s
    // within 3e-5 rad and 3e-8 m over the minute.
    assert!(
        theta_narrow < theta_wide / 5.0,
        "{theta_narrow} vs {theta_wide}"
    );
    assert!(r_narrow < r_wide / 5.0, "{r_narrow} vs {r_wide}");
    assert!(
        theta_narrow < 3e-5 && r_narrow < 3e-8,
        "{theta_narrow} rad, {r_narrow} m"
    );
}

#[test]
fn a_pivot_within_the_friction_s_reach_holds_exactly_still() {
    // At the static stretch, 1e-4 rad off vertical: the gravity torque, about
    // 8e-4 N m, is within tau_c = 3e-3 N m, so the swing never starts.
    let model = SpringPendulum::truth();
    let rs = model.static_stretch(&TRUTH);
    let x0 = [rs, 1e-4, 0.0, 0.0];
    let times = grid(10.0, 100.0);
    let tr = simulate(&model, &TRUTH, &x0, 0.0, &times, &switched(1e-9), None).unwrap();
    for k in 0..times.len() {
        assert_eq!(tr.state(k, 1), 1e-4, "theta moved at t = {}", times[k]);
        assert_eq!(tr.state(k, 3), 0.0, "theta' moved at t = {}", times[k]);
    }
}

#[test]
fn switched_dry_friction_never_adds_energy() {
    let model = SpringPendulum::truth();
    let times = grid(60.0, 100.0);
    for x0 in [[0.046, -0.274, 0.0, 0.0], [0.16, 0.01, 0.0, 0.0]] {
        let tr = simulate(&model, &TRUTH, &x0, 0.0, &times, &switched(1e-10), None).unwrap();
        let mut last = model.energy(&x0, &TRUTH).unwrap();
        for k in 1..times.len() {
            let x: Vec<f64> = (0..4).map(|i| tr.state(k, i)).collect();
            let e = model.energy(&x, &TRUTH).unwrap();
            assert!(
                e <= last + 1e-9 * last.abs(),
                "energy rose at t = {}",
                times[k]
            );
            last = e;
        }
    }
}

/// A run that sticks and slips: dry friction 0.05 N m (17 times the truth)
/// and a swing of 6.5 mrad started at the top of a 5 cm bounce, where the
/// pendulum is shortest. The gravity torque there is within the friction's
/// reach, so the swing stops; it grows with the pendulum's length as the bob
/// bounces down, and frees the swing again, several times over 20 s.
fn stick_slip() -> (Vec<f64>, [f64; 4]) {
    let mut p = TRUTH.to_vec();
    p[4] = 0.05;
    let rs = SpringPendulum::truth().static_stretch(&p);
    (p, [rs - 0.05, 0.0065, 0.0, 0.001])
}

/// Runs whose swing reverses many times, and one that sticks and slips: every
/// sensitivity column (5 parameters, 4 initial states) against central
/// differences of switched integrations.
#[test]
fn sensitivities_across_switches_and_stops_match_central_differences() {
    let model = SpringPendulum::truth();
    let times = grid(20.0, 50.0);
    let tol = switched(1e-12);
    let spec = SensitivitySpec {
        params: (0..5).collect(),
        initial_state: true,
    };
    let (stick_slip, stick_slip_start) = stick_slip();
    for (p, x0) in [
        (TRUTH.to_vec(), [0.046, -0.274, 0.01, 0.05]),
        (stick_slip, stick_slip_start),
    ] {
        let tr = simulate(&model, &p, &x0, 0.0, &times, &tol, Some(&spec)).unwrap();
        for col in 0..spec.columns(4) {
            let (mut pp, mut pm, mut xp, mut xm) = (p.clone(), p.clone(), x0, x0);
            let h = if col < 5 {
                let h = 1e-6 * p[col].abs();
                pp[col] += h;
                pm[col] -= h;
                h
            } else {
                xp[col - 5] += 1e-7;
                xm[col - 5] -= 1e-7;
                1e-7
            };
            let a = simulate(&model, &pp, &xp, 0.0, &times, &tol, None).unwrap();
            let b = simulate(&model, &pm, &xm, 0.0, &times, &tol, None).unwrap();
            for i in 0..4 {
                let scale = (0..times.len())
                    .map(|k| tr.sensitivity(k, i, col).abs())
                    .fold(0.0, f64::max);
                let worst = (0..times.len())
                    .map(|k| {
                        ((a.state(k, i) - b.state(k, i)) / (2.0 * h) - tr.sensitivity(k, i, col))
                            .abs()
                    })
                    .fold(0.0, f64::max);
                // Differences of two integrations at rtol 1e-12 carry up to
                // about 1e-11 |x| / h of noise (global error, |x| <= 1): 1e-5
                // of the largest sensitivity, or that noise where the
                // sensitivity is that small. (A far larger step would straddle
                // switches: a sample next to one sees the kink in theta'.)
                assert!(
                    worst <= 1e-5 * scale + 1e-11 / h,
                    "tau_c {}: column {col} state {i}: {worst} vs scale {scale}",
                    p[4]
                );
            }
        }
    }
}

/// The stick-slip run does stop and start again: the test above crosses
/// stops and starts, not only reversals.
#[test]
fn the_stick_slip_run_stops_and_starts_again() {
    let (p, x0) = stick_slip();
    let times = grid(20.0, 50.0);
    let tr = simulate(
        &SpringPendulum::truth(),
        &p,
        &x0,
        0.0,
        &times,
        &switched(1e-12),
        None,
    )
    .unwrap();
    let held: Vec<bool> = (0..times.len()).map(|k| tr.state(k, 3) == 0.0).collect();
    let stops = held.windows(2).filter(|w| !w[0] && w[1]).count();
    let starts = held.windows(2).filter(|w| w[0] && !w[1]).count();
    assert!(stops >= 3 && starts >= 3, "{stops} stops, {starts} starts");
}

/// The climb's ranking fits integrate at `RANKING_RTOL`: over a minute of the
/// truth model, small and large swings, the integration error must stay far
/// below the data's noise (sum of (error / noise)^2 under 0.01 per run, so a
/// ranking fit's chi-square is off by a few hundredths at most).
#[test]
fn the_ranking_tolerance_keeps_integration_error_far_below_the_noise() {
    let model = SpringPendulum::truth();
    let times = grid(60.0, 100.0);
    for x0 in [[0.115, 0.021, 0.0, 0.0], [0.07, -0.274, 0.0, 0.0]] {
        let reference = simulate(&model, &TRUTH, &x0, 0.0, &times, &switched(1e-12), None).unwrap();
        let ranking = simulate(
            &model,
            &TRUTH,
            &x0,
            0.0,
            &times,
            &Tolerances {
                rtol: RANKING_RTOL,
                dry_friction: DryFriction::Switched,
                ..Tolerances::default()
            },
            None,
        )
        .unwrap();
        // The craig-2017 sensors' noise: 0.3 mm and 2 mrad.
        let chi: f64 = (0..times.len())
            .map(|k| {
                ((ranking.state(k, 0) - reference.state(k, 0)) / 3e-4).powi(2)
                    + ((ranking.state(k, 1) - reference.state(k, 1)) / 2e-3).powi(2)
            })
            .sum();
        assert!(chi < 0.01, "{x0:?}: {chi}");
    }
}
