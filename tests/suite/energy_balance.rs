//! Energy balance of every switch combination against MODEL.md written out
//! here, independently of the model's code: the energy
//! E = 1/2 M_r r'^2 + 1/2 J theta'^2 + 1/2 k r^2 + k3 r^4/4 + Ft r - g G cos(theta)
//! (L = l + r, rho = L + d_cm, M_r = m + m_s/3, J = m rho^2 + I_cm + (m_s/3) L^2,
//! G = m rho + (m_s/2) L) must fall along the model's own right-hand side at
//! exactly the power MODEL.md's dissipation takes out,
//! P = c_r r'^2 + c_theta theta'^2 + tau_c theta' sgn_eps(theta') + c_d |v|^3,
//! |v| = sqrt(r'^2 + rho^2 theta'^2). A wrong sign, inertia, Coriolis or drag
//! term in the model's equations breaks dE/dt = -P, which a fit to the model's
//! own simulations cannot see. The model's `energy` and `dissipated_power`
//! are checked against the same formulas.

use springid::model::{Feature, Model, SpringPendulum, COULOMB_SMOOTHING_RAD_S};
use std::collections::BTreeMap;

const VALUES: [(&str, f64); 13] = [
    ("k", 30.6),
    ("Ft", 0.8),
    ("c_r", 0.02),
    ("c_theta", 6e-4),
    ("tau_c", 2e-3),
    ("k3", 200.0),
    ("c_d", 0.01),
    ("d_cm", 0.05),
    ("I_cm", 5e-4),
    ("m", 0.5),
    ("m_s", 0.03),
    ("l", 0.3),
    ("g", 9.81),
];

/// Every parameter of the model by name; those a switch leaves out are 0.
fn values(model: &SpringPendulum) -> (Vec<f64>, BTreeMap<&'static str, f64>) {
    let all: BTreeMap<&str, f64> = VALUES.into_iter().collect();
    let p: Vec<f64> = model.parameters().iter().map(|s| all[s.name]).collect();
    let mut used: BTreeMap<&str, f64> = VALUES.iter().map(|(n, _)| (*n, 0.0)).collect();
    for s in model.parameters() {
        used.insert(s.name, all[s.name]);
    }
    (p, used)
}

fn energy(v: &BTreeMap<&str, f64>, x: &[f64]) -> f64 {
    let (r, th, rd, thd) = (x[0], x[1], x[2], x[3]);
    let big_l = v["l"] + r;
    let rho = big_l + v["d_cm"];
    let m_r = v["m"] + v["m_s"] / 3.0;
    let j = v["m"] * rho * rho + v["I_cm"] + v["m_s"] / 3.0 * big_l * big_l;
    let arm = v["m"] * rho + v["m_s"] / 2.0 * big_l;
    0.5 * m_r * rd * rd
        + 0.5 * j * thd * thd
        + 0.5 * v["k"] * r * r
        + 0.25 * v["k3"] * r.powi(4)
        + v["Ft"] * r
        - v["g"] * arm * th.cos()
}

fn power(v: &BTreeMap<&str, f64>, x: &[f64]) -> f64 {
    let (r, rd, thd) = (x[0], x[2], x[3]);
    let rho = v["l"] + r + v["d_cm"];
    let speed = (rd * rd + rho * rho * thd * thd).sqrt();
    v["c_r"] * rd * rd
        + v["c_theta"] * thd * thd
        + v["tau_c"] * thd * (thd / COULOMB_SMOOTHING_RAD_S).tanh()
        + v["c_d"] * speed.powi(3)
}

/// Every combination of the switches but the hinged bob (2^7 models; the
/// hinge's six states have their own test, `hinged_bob.rs`).
fn every_model() -> Vec<SpringPendulum> {
    let hinge = Feature::ALL
        .iter()
        .position(|f| *f == Feature::HingedBob)
        .expect("a switch");
    (0..1u32 << Feature::ALL.len())
        .filter(|mask| mask & (1 << hinge) == 0)
        .map(|mask| {
            let on: Vec<Feature> = Feature::ALL
                .iter()
                .enumerate()
                .filter(|(i, _)| mask & (1 << i) != 0)
                .map(|(_, f)| *f)
                .collect();
            SpringPendulum::new(&on)
        })
        .collect()
}

const STATES: [[f64; 4]; 4] = [
    [0.14, 0.6, 0.3, 2.1],
    [0.18, -0.5, -0.6, -1.2],
    [0.10, 0.1, 0.05, 1e-4], // inside the Coulomb smoothing band
    [0.25, 1.2, -0.9, 3.5],
];

#[test]
fn energy_falls_at_the_dissipated_power_for_every_switch_combination() {
    for model in every_model() {
        let (p, v) = values(&model);
        for x in STATES {
            let mut f = [0.0; 4];
            model.rhs(&x, &p, &mut f);
            // dE/dt along the model's flow, central difference (error ~1e-10 W).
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
            let e = model
                .energy(&x, &p)
                .expect("the spring pendulum defines an energy");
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
