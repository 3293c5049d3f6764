//! The simulator against physics the model guarantees.

use crate::common::grid;
use springid::model::{Model, SpringPendulum};
use springid::sim::{simulate, SensitivitySpec, Tolerances};

const DESIGN: [f64; 5] = [172.8, 5.71, 1.815, 0.333, 9.81];
const TRUTH: [f64; 9] = [172.8, 5.71, 0.35, 0.004, 0.002, 1.815, 0.1445, 0.333, 9.81];

#[test]
fn conservative_models_conserve_energy_to_1e_8_over_60_s() {
    for name in ["design", "design+spring-mass"] {
        let model = SpringPendulum::from_name(name).unwrap();
        let p: Vec<f64> = if name == "design" {
            DESIGN.to_vec()
        } else {
            vec![172.8, 5.71, 1.815, 0.1445, 0.333, 9.81]
        };
        let times = grid(60.0, 100.0);
        let x0 = [0.115, 0.021, 0.0, 0.0];
        let traj = simulate(&model, &p, &x0, 0.0, &times, &Tolerances::default(), None).unwrap();
        let e0 = model.energy(&x0, &p).unwrap();
        // Energy relative to its scale: kinetic + elastic + gravity terms.
        let scale = e0.abs();
        for k in 0..times.len() {
            let x: Vec<f64> = (0..4).map(|i| traj.state(k, i)).collect();
            let e = model.energy(&x, &p).unwrap();
            assert!(
                (e - e0).abs() <= 1e-8 * scale,
                "{name}: t={} dE/E={}",
                times[k],
                (e - e0) / scale
            );
        }
    }
}

#[test]
fn dissipation_never_adds_energy() {
    let model = SpringPendulum::truth();
    let times = grid(60.0, 100.0);
    let x0 = [0.046, -0.274, 0.0, 0.0];
    let traj = simulate(
        &model,
        &TRUTH,
        &x0,
        0.0,
        &times,
        &Tolerances::default(),
        None,
    )
    .unwrap();
    let mut last = model.energy(&x0, &TRUTH).unwrap();
    for k in 1..times.len() {
        let x: Vec<f64> = (0..4).map(|i| traj.state(k, i)).collect();
        let e = model.energy(&x, &TRUTH).unwrap();
        assert!(
            e <= last + 1e-9 * last.abs(),
            "energy rose at t={}",
            times[k]
        );
        last = e;
    }
}

#[test]
fn static_equilibrium_is_mu_g_minus_ft_over_k_and_stays_put() {
    let model = SpringPendulum::truth();
    let mu = 1.815 + 0.1445 / 2.0;
    let rs = (mu * 9.81 - 5.71) / 172.8;
    assert!((model.static_stretch(&TRUTH) - rs).abs() < 1e-15);
    let traj = simulate(
        &model,
        &TRUTH,
        &[rs, 0.0, 0.0, 0.0],
        0.0,
        &grid(10.0, 10.0),
        &Tolerances::default(),
        None,
    )
    .unwrap();
    for k in 0..traj.times.len() {
        // Within the integration tolerance (rtol 1e-9 of r ~ 7e-11 m); round-off alone starts it moving.
        assert!((traj.state(k, 0) - rs).abs() < 1e-10 && traj.state(k, 1).abs() < 1e-10);
    }
}

/// Period from up-going zero crossings of `y - centre` (linear interpolation).
fn period(times: &[f64], y: &[f64], centre: f64) -> f64 {
    let mut crossings = vec![];
    for k in 1..y.len() {
        let (a, b) = (y[k - 1] - centre, y[k] - centre);
        if a < 0.0 && b >= 0.0 {
            crossings.push(times[k - 1] + (times[k] - times[k - 1]) * (-a) / (b - a));
        }
    }
    (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64
}

#[test]
fn small_amplitude_periods_match_the_linearised_frequencies() {
    for name in ["design", "design+spring-mass"] {
        let model = SpringPendulum::from_name(name).unwrap();
        let p: Vec<f64> = if name == "design" {
            DESIGN.to_vec()
        } else {
            vec![172.8, 5.71, 1.815, 0.1445, 0.333, 9.81]
        };
        let rs = model.static_stretch(&p);
        let (wr, wt) = model.linear_frequencies(&p);
        let times = grid(20.0, 1000.0);
        let tol = Tolerances::default();
        // Pure bounce (theta = 0 exactly decouples the swing).
        let bounce = simulate(
            &model,
            &p,
            &[rs + 1e-5, 0.0, 0.0, 0.0],
            0.0,
            &times,
            &tol,
            None,
        )
        .unwrap();
        let tr = period(&times, &bounce.series(0), rs);
        assert!(
            (tr * wr / std::f64::consts::TAU - 1.0).abs() < 1e-5,
            "{name} bounce period {tr}"
        );
        // Small swing at equilibrium stretch: amplitude error is O(theta^2).
        let swing = simulate(&model, &p, &[rs, 1e-4, 0.0, 0.0], 0.0, &times, &tol, None).unwrap();
        let tt = period(&times, &swing.series(1), 0.0);
        assert!(
            (tt * wt / std::f64::consts::TAU - 1.0).abs() < 1e-5,
            "{name} swing period {tt}"
        );
    }
}

/// Peak |theta| in each window of `w` seconds.
fn window_peaks(times: &[f64], y: &[f64], w: f64) -> Vec<f64> {
    let mut peaks = vec![0.0_f64; (times[times.len() - 1] / w).ceil() as usize];
    for (t, v) in times.iter().zip(y) {
        let i = ((t / w) as usize).min(peaks.len() - 1);
        peaks[i] = peaks[i].max(v.abs());
    }
    peaks
}

#[test]
fn design_model_shows_the_documented_energy_exchange() {
    let model = SpringPendulum::design();
    let times = grid(60.0, 100.0);
    let traj = simulate(
        &model,
        &DESIGN,
        &[0.115, 0.021, 0.0, 0.0],
        0.0,
        &times,
        &Tolerances::default(),
        None,
    )
    .unwrap();
    let theta = traj.series(1);
    let peaks = window_peaks(&times, &theta, 1.0);
    // Swing grows to about 0.2 rad within 10 s ...
    let first_max = peaks[..10].iter().cloned().fold(0.0, f64::max);
    assert!(
        first_max > 0.15 && first_max < 0.3,
        "first swing maximum {first_max}"
    );
    // ... falls back near 0.02 rad ...
    let i_max = peaks.iter().position(|&v| v == first_max).unwrap();
    let next_min_i = (i_max..i_max + 15)
        .min_by(|&a, &b| peaks[a].total_cmp(&peaks[b]))
        .unwrap();
    assert!(
        peaks[next_min_i] < 0.06,
        "swing falls back only to {}",
        peaks[next_min_i]
    );
    // ... and the exchange repeats every 15-20 s.
    let later_max_i = (next_min_i..next_min_i + 15)
        .max_by(|&a, &b| peaks[a].total_cmp(&peaks[b]))
        .unwrap();
    let repeat = (later_max_i - i_max) as f64;
    assert!(
        peaks[later_max_i] > 0.15 && (14.0..=21.0).contains(&repeat),
        "repeat {repeat} s, peak {}",
        peaks[later_max_i]
    );

    // The linearised equations keep the swing at its initial 0.021 rad.
    let (_, wt) = model.linear_frequencies(&DESIGN);
    let max_linear = times
        .iter()
        .map(|t| (0.021 * (wt * t).cos()).abs())
        .fold(0.0, f64::max);
    assert!(max_linear <= 0.021 + 1e-15 && first_max > 5.0 * max_linear);
}

/// Central finite differences of a fixed-step RK4 solution: the step sequence
/// does not depend on the parameters, so the differences are smooth in them
/// (differencing two adaptive runs is not: each picks its own steps, and the
/// sharp Coulomb switch-on near theta' = 0 makes that visible).
#[test]
fn sensitivities_match_central_finite_differences() {
    let model = SpringPendulum::truth();
    let times = grid(20.0, 50.0);
    let x0 = [0.046, -0.274, 0.01, 0.05];
    let tol = Tolerances {
        rtol: 1e-11,
        atol: 1e-14,
        ..Tolerances::default()
    };
    let spec = SensitivitySpec {
        params: (0..5).collect(),
        initial_state: true,
    };
    let traj = simulate(&model, &TRUTH, &x0, 0.0, &times, &tol, Some(&spec)).unwrap();
    let n_cols = spec.columns(4);
    let (h_rk4, every) = (2e-5, 1000);
    for col in 0..n_cols {
        let (mut pp, mut pm, mut xp, mut xm) = (TRUTH.to_vec(), TRUTH.to_vec(), x0, x0);
        let h;
        if col < 5 {
            h = 1e-4 * TRUTH[col].abs();
            pp[col] += h;
            pm[col] -= h;
        } else {
            h = 1e-6;
            xp[col - 5] += h;
            xm[col - 5] -= h;
        }
        let a = rk4(&model, &pp, xp, h_rk4, every, times.len());
        let b = rk4(&model, &pm, xm, h_rk4, every, times.len());
        for i in 0..2 {
            let fd: Vec<f64> = (0..times.len())
                .map(|k| (a[k][i] - b[k][i]) / (2.0 * h))
                .collect();
            let an: Vec<f64> = (0..times.len())
                .map(|k| traj.sensitivity(k, i, col))
                .collect();
            let scale = an.iter().map(|v| v.abs()).fold(0.0, f64::max);
            let worst = fd
                .iter()
                .zip(&an)
                .map(|(f, a)| (f - a).abs())
                .fold(0.0, f64::max);
            assert!(
                worst <= 1e-5 * scale,
                "column {col} state {i}: {worst} vs scale {scale}"
            );
        }
    }
}

/// Classical RK4 at a fixed tiny step: an independent solution.
fn rk4(
    model: &dyn Model,
    p: &[f64],
    x0: [f64; 4],
    h: f64,
    every: usize,
    n_out: usize,
) -> Vec<[f64; 4]> {
    let mut x = x0;
    let mut out = vec![x];
    let f = |x: &[f64; 4]| {
        let mut d = [0.0; 4];
        model.rhs(x, p, &mut d);
        d
    };
    let add = |x: &[f64; 4], k: &[f64; 4], s: f64| {
        [
            x[0] + s * k[0],
            x[1] + s * k[1],
            x[2] + s * k[2],
            x[3] + s * k[3],
        ]
    };
    for _ in 1..n_out {
        for _ in 0..every {
            let k1 = f(&x);
            let k2 = f(&add(&x, &k1, h / 2.0));
            let k3 = f(&add(&x, &k2, h / 2.0));
            let k4 = f(&add(&x, &k3, h));
            for i in 0..4 {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        out.push(x);
    }
    out
}

#[test]
fn adaptive_solution_agrees_with_an_independent_rk4_to_1e_7() {
    for (name, p, x0) in [
        ("design", DESIGN.to_vec(), [0.115, 0.021, 0.0, 0.0]),
        ("truth", TRUTH.to_vec(), [0.046, -0.274, 0.0, 0.0]),
    ] {
        let model = SpringPendulum::from_name(name).unwrap();
        let times = grid(60.0, 100.0);
        let traj = simulate(&model, &p, &x0, 0.0, &times, &Tolerances::default(), None).unwrap();
        // h = 1e-4 s: RK4's global error ~ (h w)^4 t w ~ 1e-11 here.
        let reference = rk4(&model, &p, x0, 1e-4, 100, times.len());
        for (k, xr) in reference.iter().enumerate() {
            for i in 0..2 {
                assert!(
                    (traj.state(k, i) - xr[i]).abs() < 1e-7,
                    "{name} t={} state {i}",
                    times[k]
                );
            }
        }
    }
}
