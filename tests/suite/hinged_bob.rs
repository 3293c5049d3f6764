//! The hinged bob (`hinged-bob`, MODEL.md "Real rigs") against MODEL.md's
//! formulas written out here in Cartesian form, independently of the model's
//! code: the bob's centre C = H + d_h (sin phi, -cos phi) with the hinge at
//! H = L (sin theta, -cos theta), L = l + r, and
//!
//! E = 1/2 m |C'|^2 + 1/2 I_h phi'^2 + (m_s/6)(r'^2 + L^2 theta'^2)
//!     + 1/2 k r^2 + k3 r^4/4 + Ft r - m g (-C_y) - (m_s/2) g L cos(theta)
//!
//! must fall along the model's own right-hand side at the power MODEL.md's
//! losses take out, P = c_r r'^2 + c_theta theta'^2 + tau_c theta' sgn_eps(theta')
//! + c_h (phi' - theta')^2 + c_d |C'|^3.

use springid::model::{Feature, Model, SpringPendulum, COULOMB_SMOOTHING_RAD_S};
use springid::sim::{simulate, Tolerances};
use std::collections::BTreeMap;

const VALUES: [(&str, f64); 14] = [
    ("k", 30.6),
    ("Ft", 0.8),
    ("c_r", 0.02),
    ("c_theta", 6e-4),
    ("tau_c", 2e-3),
    ("k3", 200.0),
    ("c_d", 0.01),
    ("c_h", 4e-4),
    ("d_h", 0.05),
    ("I_h", 4e-4),
    ("m", 0.5),
    ("m_s", 0.03),
    ("l", 0.3),
    ("g", 9.81),
];

/// The model's parameter vector, and every parameter by name (0 for those off).
fn values(model: &SpringPendulum) -> (Vec<f64>, BTreeMap<&'static str, f64>) {
    let all: BTreeMap<&str, f64> = VALUES.into_iter().collect();
    let p: Vec<f64> = model.parameters().iter().map(|s| all[s.name]).collect();
    let mut used: BTreeMap<&str, f64> = VALUES.iter().map(|(n, _)| (*n, 0.0)).collect();
    for s in model.parameters() {
        used.insert(s.name, all[s.name]);
    }
    (p, used)
}

/// The bob's centre and its velocity, Cartesian.
fn centre(v: &BTreeMap<&str, f64>, x: &[f64]) -> ([f64; 2], [f64; 2]) {
    let (r, th, rd, thd, phi, phid) = (x[0], x[1], x[2], x[3], x[4], x[5]);
    let big_l = v["l"] + r;
    let d = v["d_h"];
    let pos = [
        big_l * th.sin() + d * phi.sin(),
        -big_l * th.cos() - d * phi.cos(),
    ];
    let vel = [
        rd * th.sin() + big_l * thd * th.cos() + d * phid * phi.cos(),
        -rd * th.cos() + big_l * thd * th.sin() + d * phid * phi.sin(),
    ];
    (pos, vel)
}

fn energy(v: &BTreeMap<&str, f64>, x: &[f64]) -> f64 {
    let (r, th, rd, thd, phid) = (x[0], x[1], x[2], x[3], x[5]);
    let big_l = v["l"] + r;
    let (c, w) = centre(v, x);
    let kinetic = 0.5 * v["m"] * (w[0] * w[0] + w[1] * w[1])
        + 0.5 * v["I_h"] * phid * phid
        + v["m_s"] / 6.0 * (rd * rd + big_l * big_l * thd * thd);
    let potential = 0.5 * v["k"] * r * r + 0.25 * v["k3"] * r.powi(4) + v["Ft"] * r
        - v["m"] * v["g"] * (-c[1])
        - v["m_s"] / 2.0 * v["g"] * big_l * th.cos();
    kinetic + potential
}

fn power(v: &BTreeMap<&str, f64>, x: &[f64]) -> f64 {
    let (rd, thd, phid) = (x[2], x[3], x[5]);
    let (_, w) = centre(v, x);
    let speed = (w[0] * w[0] + w[1] * w[1]).sqrt();
    v["c_r"] * rd * rd
        + v["c_theta"] * thd * thd
        + v["tau_c"] * thd * (thd / COULOMB_SMOOTHING_RAD_S).tanh()
        + v["c_h"] * (phid - thd).powi(2)
        + v["c_d"] * speed.powi(3)
}

/// The hinge with every combination of the other switches (2^7: extended-bob
/// among them, which the hinge replaces).
fn every_hinged_model() -> Vec<SpringPendulum> {
    let rest: Vec<Feature> = Feature::ALL
        .into_iter()
        .filter(|f| *f != Feature::HingedBob)
        .collect();
    (0..1u32 << rest.len())
        .map(|mask| {
            let mut on: Vec<Feature> = rest
                .iter()
                .enumerate()
                .filter(|(i, _)| mask & (1 << i) != 0)
                .map(|(_, f)| *f)
                .collect();
            on.push(Feature::HingedBob);
            SpringPendulum::new(&on)
        })
        .collect()
}

/// `[r, theta, r', theta', phi, phi']`: the bob lagging, leading, inside the
/// friction band, and swung far from the spring's axis.
const STATES: [[f64; 6]; 4] = [
    [0.14, 0.6, 0.3, 2.1, 0.4, 2.8],
    [0.18, -0.5, -0.6, -1.2, -0.2, 0.4],
    [0.10, 0.1, 0.05, 1e-4, 0.12, -0.3],
    [0.25, 1.2, -0.9, 3.5, -0.1, -1.5],
];

#[test]
fn hinged_energy_falls_at_the_dissipated_power_for_every_switch_combination() {
    let models = every_hinged_model();
    assert_eq!(models.len(), 128);
    for model in models {
        assert_eq!(model.n_states(), 6, "{}", model.name());
        let (p, v) = values(&model);
        for x in STATES {
            let mut f = [0.0; 6];
            model.rhs(&x, &p, &mut f);
            let h = 1e-6;
            let at = |s: f64| -> f64 {
                let y: Vec<f64> = x.iter().zip(&f).map(|(xi, fi)| xi + s * h * fi).collect();
                energy(&v, &y)
            };
            let rate = (at(1.0) - at(-1.0)) / (2.0 * h);
            let loss = power(&v, &x);
            assert!(
                (rate + loss).abs() <= 1e-6 * (1.0 + loss),
                "{} at {x:?}: dE/dt = {rate} W but MODEL.md dissipates {loss} W",
                model.name()
            );
            let e = model.energy(&x, &p).expect("an energy");
            assert!(
                (e - energy(&v, &x)).abs() <= 1e-12 * (1.0 + e.abs()),
                "{}: energy {e} J against MODEL.md's {} J",
                model.name(),
                energy(&v, &x)
            );
            let d = model.dissipated_power(&x, &p).unwrap();
            assert!(
                (d - loss).abs() <= 1e-12 * (1.0 + loss),
                "{}: dissipated power {d} W against MODEL.md's {loss} W",
                model.name()
            );
        }
    }
}

#[test]
fn the_marker_rides_on_the_bob() {
    // MODEL.md: the marker at marker_m from the hinge along phi, at
    // H + marker_m (sin phi, -cos phi); its derivatives against central differences.
    let model = SpringPendulum::from_name("truth+hinged-bob").unwrap();
    let (p, v) = values(&model);
    let a = 0.07;
    let at = |x: &[f64], p: &[f64], a: f64| -> [f64; 2] {
        let big_l = p[model.param_index("l").unwrap()] + x[0];
        [
            big_l * x[1].sin() + a * x[4].sin(),
            -big_l * x[1].cos() - a * x[4].cos(),
        ]
    };
    let x = STATES[0];
    let (mut ds, mut dp) = (vec![0.0; 12], vec![0.0; 2 * p.len()]);
    let pos = model.marker_position(&x, &p, a, &mut ds, &mut dp).unwrap();
    let want = at(&x, &p, a);
    assert!((pos.x_m - want[0]).abs() < 1e-15 && (pos.y_m - want[1]).abs() < 1e-15);
    assert!(v["l"] > 0.0);
    let h = 1e-6;
    for j in 0..6 {
        let (mut xp, mut xm) = (x, x);
        xp[j] += h;
        xm[j] -= h;
        let (fp, fm) = (at(&xp, &p, a), at(&xm, &p, a));
        for axis in 0..2 {
            let fd = (fp[axis] - fm[axis]) / (2.0 * h);
            assert!(
                (ds[axis * 6 + j] - fd).abs() < 1e-8,
                "state {j} axis {axis}"
            );
        }
    }
    for j in 0..p.len() {
        let (mut pp, mut pm) = (p.clone(), p.clone());
        pp[j] += h;
        pm[j] -= h;
        let (fp, fm) = (at(&x, &pp, a), at(&x, &pm, a));
        for axis in 0..2 {
            let fd = (fp[axis] - fm[axis]) / (2.0 * h);
            assert!(
                (dp[axis * p.len() + j] - fd).abs() < 1e-8,
                "param {j} axis {axis}"
            );
        }
    }
    let (fp, fm) = (at(&x, &p, a + h), at(&x, &p, a - h));
    for axis in 0..2 {
        let fd = (fp[axis] - fm[axis]) / (2.0 * h);
        assert!((pos.d_marker[axis] - fd).abs() < 1e-8);
    }
}

#[test]
fn a_frictionless_hinged_rig_keeps_its_energy_along_a_simulation() {
    // No loss: the integrated six-state flow must conserve E to the
    // integrator's tolerance over 10 s of bounce, swing and bob swing.
    let model = SpringPendulum::from_name("design+spring-mass+hinged-bob").unwrap();
    let (mut p, v) = values(&model);
    p[model.param_index("c_h").unwrap()] = 0.0;
    let x0 = [0.2, 0.4, 0.0, 0.0, -0.1, 0.0];
    let times: Vec<f64> = (0..=1000).map(|k| k as f64 * 0.01).collect();
    let tol = Tolerances {
        rtol: 1e-11,
        atol: 1e-13,
        ..Tolerances::default()
    };
    let traj = simulate(&model, &p, &x0, 0.0, &times, &tol, None).unwrap();
    let e0 = energy(&v, &x0);
    let mut moved = 0.0f64;
    for k in 0..times.len() {
        let x: Vec<f64> = (0..6).map(|i| traj.state(k, i)).collect();
        moved = moved.max((x[4] - x[1]).abs());
        let e = energy(&v, &x);
        assert!(
            (e - e0).abs() < 1e-8,
            "t = {}: E = {e} J, E0 = {e0} J",
            times[k]
        );
    }
    // The bob swung on its hook, relative to the spring.
    assert!(moved > 0.1, "largest phi - theta {moved}");
}
