use super::*;
use crate::model::fd_jacobians;

fn truth_params() -> Vec<f64> {
    vec![
        172.8, 5.71, 0.35, 0.004, 0.002, 230.0, 1.815, 0.1445, 0.333, 9.81,
    ]
}

#[test]
fn names_round_trip_and_typos_are_rejected() {
    for name in ["design", "truth", "design+radial-damping+pivot-coulomb"] {
        assert_eq!(SpringPendulum::from_name(name).unwrap().name(), name);
    }
    assert_eq!(
        SpringPendulum::from_name("design+spring-mass+radial-damping+pivot-viscous+pivot-coulomb")
            .unwrap()
            .name(),
        "truth"
    );
    assert!(SpringPendulum::from_name("design+pivot-colomb").is_err());
    assert!(SpringPendulum::from_name("desing").is_err());
}

#[test]
fn parameter_order_is_models_md() {
    let names: Vec<_> = SpringPendulum::truth()
        .parameters()
        .iter()
        .map(|s| s.name)
        .collect();
    assert_eq!(
        names,
        ["k", "Ft", "c_r", "c_theta", "tau_c", "m", "m_s", "l", "g"]
    );
    let names: Vec<_> = SpringPendulum::design()
        .parameters()
        .iter()
        .map(|s| s.name)
        .collect();
    assert_eq!(names, ["k", "Ft", "m", "l", "g"]);
}

#[test]
fn exact_jacobians_match_central_differences() {
    let model = SpringPendulum::from_name("truth+spring-cubic").unwrap();
    let p = truth_params();
    // theta' well outside the friction smoothing band, and inside it.
    for x in [[0.09, -0.2, 0.3, 0.7], [0.05, 0.1, -0.2, 1e-4]] {
        let mut ax = vec![0.0; 16];
        let mut ap = vec![0.0; 40];
        let mut nx = vec![0.0; 16];
        let mut np = vec![0.0; 40];
        model.jacobians(&x, &p, &mut ax, &mut ap);
        fd_jacobians(&model, &x, &p, &mut nx, &mut np);
        for (a, n) in ax.iter().zip(&nx).chain(ap.iter().zip(&np)) {
            assert!((a - n).abs() <= 1e-6 * (1.0 + a.abs()), "{a} vs {n}");
        }
    }
}

#[test]
fn design_model_is_the_documents_equations() {
    // m r'' - m (l + r) theta'^2 + k r + Ft - m g cos(theta) = 0
    // (l + r) theta'' + 2 r' theta' + g sin(theta) = 0
    let model = SpringPendulum::design();
    let p = [172.8, 5.71, 1.815, 0.333, 9.81];
    let x = [0.1, 0.3, -0.2, 0.5];
    let mut dx = [0.0; 4];
    model.rhs(&x, &p, &mut dx);
    let (m, l, k, ft, g) = (1.815, 0.333, 172.8, 5.71, 9.81);
    let eq1 = m * dx[2] - m * (l + x[0]) * x[3] * x[3] + k * x[0] + ft - m * g * x[1].cos();
    let eq2 = (l + x[0]) * dx[3] + 2.0 * x[2] * x[3] + g * x[1].sin();
    assert!(eq1.abs() < 1e-12 && eq2.abs() < 1e-12);
}

#[test]
fn documented_rig_linearises_to_the_documented_frequencies() {
    let model = SpringPendulum::design();
    let p = [172.8, 5.71, 1.815, 0.333, 9.81];
    let rs = model.static_stretch(&p);
    assert!((rs - 0.070).abs() < 5e-4, "rs = {rs}");
    let (wr, wt) = model.linear_frequencies(&p);
    assert!(
        (wr - 9.76).abs() < 0.005 && (wt - 4.93).abs() < 0.005,
        "{wr} {wt}"
    );
}

/// Parameters of `model` from a name -> value table (every slot a model can use).
fn params_of(model: &SpringPendulum, table: &[(&str, f64)]) -> Vec<f64> {
    model
        .parameters()
        .iter()
        .map(|s| table.iter().find(|(n, _)| *n == s.name).unwrap().1)
        .collect()
}

const REAL_RIG: [(&str, f64); 13] = [
    ("k", 31.0),
    ("Ft", 1.2),
    ("c_r", 0.02),
    ("c_theta", 0.001),
    ("tau_c", 0.0005),
    ("k3", 40.0),
    ("c_d", 0.002),
    ("d_cm", 0.05),
    ("I_cm", 6e-4),
    ("m", 0.6),
    ("m_s", 0.04),
    ("l", 0.3),
    ("g", 9.81),
];

#[test]
fn real_rig_switches_have_exact_jacobians() {
    for name in [
        "truth+spring-cubic+extended-bob+air-drag",
        "design+extended-bob",
        "design+air-drag",
        "design+spring-mass+air-drag",
    ] {
        let model = SpringPendulum::from_name(name).unwrap();
        let p = params_of(&model, &REAL_RIG);
        let np = p.len();
        // A fast swing, a state inside the friction band, and one at rest
        // (|v| = 0, where the drag force c_d |v| v is flat).
        for x in [
            [0.25, -0.4, 0.3, 2.1],
            [0.18, 0.1, -0.2, 1e-4],
            [0.2, 0.3, 0.0, 0.0],
        ] {
            let mut ax = vec![0.0; 16];
            let mut ap = vec![0.0; 4 * np];
            let mut nx = vec![0.0; 16];
            let mut nfp = vec![0.0; 4 * np];
            model.jacobians(&x, &p, &mut ax, &mut ap);
            fd_jacobians(&model, &x, &p, &mut nx, &mut nfp);
            for (i, (a, n)) in ax.iter().zip(&nx).chain(ap.iter().zip(&nfp)).enumerate() {
                assert!(
                    (a - n).abs() <= 1e-6 * (1.0 + a.abs()),
                    "{name} x={x:?} entry {i}: exact {a} vs central difference {n}"
                );
            }
        }
    }
}

#[test]
fn general_form_is_the_point_mass_model_when_the_bob_is_a_point_in_vacuum() {
    let point = SpringPendulum::from_name("truth+spring-cubic").unwrap();
    let general = SpringPendulum::from_name("truth+spring-cubic+extended-bob+air-drag").unwrap();
    let mut table = REAL_RIG;
    for (n, v) in table.iter_mut() {
        if ["c_d", "d_cm", "I_cm"].contains(n) {
            *v = 0.0;
        }
    }
    let pp = params_of(&point, &table);
    let pg = params_of(&general, &table);
    let x = [0.22, -0.35, 0.4, 1.7];
    let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
    point.rhs(&x, &pp, &mut a);
    general.rhs(&x, &pg, &mut b);
    for i in 0..4 {
        assert!(
            (a[i] - b[i]).abs() <= 1e-12 * (1.0 + a[i].abs()),
            "{a:?} vs {b:?}"
        );
    }
    let (ea, eb) = (
        point.energy(&x, &pp).unwrap(),
        general.energy(&x, &pg).unwrap(),
    );
    assert!((ea - eb).abs() < 1e-12 * ea.abs().max(1.0));
    assert_eq!(point.static_stretch(&pp), general.static_stretch(&pg));
    let (fa, fb) = (
        point.linear_frequencies(&pp),
        general.linear_frequencies(&pg),
    );
    assert!((fa.0 - fb.0).abs() < 1e-12 && (fa.1 - fb.1).abs() < 1e-12);
}

/// dE/dt along the flow, from E at x -+ h f(x) (central difference; its
/// error, h^2 times the third derivative, is near 1e-12 W here).
fn energy_rate(model: &SpringPendulum, x: &[f64; 4], p: &[f64]) -> f64 {
    let mut f = [0.0; 4];
    model.rhs(x, p, &mut f);
    let h = 1e-6;
    let shifted = |s: f64| -> f64 {
        let y: Vec<f64> = x.iter().zip(&f).map(|(xi, fi)| xi + s * h * fi).collect();
        model.energy(&y, p).unwrap()
    };
    (shifted(1.0) - shifted(-1.0)) / (2.0 * h)
}

#[test]
fn energy_balance_holds_for_every_switch() {
    // dE/dt = -(power dissipated): catches wrong physics (a sign, a wrong
    // inertia term) that fitting the model's own data cannot.
    let mut names: Vec<String> = vec!["design".into(), "truth".into()];
    // The hinged bob's six states have their own test (hinge/tests.rs).
    names.extend(
        Feature::ALL
            .iter()
            .filter(|f| **f != Feature::HingedBob)
            .map(|f| format!("design+{}", f.as_str())),
    );
    names.push("truth+spring-cubic+extended-bob+air-drag".into());
    for name in &names {
        let model = SpringPendulum::from_name(name).unwrap();
        let p = params_of(&model, &REAL_RIG);
        for x in [
            [0.25, -0.4, 0.3, 2.1],
            [0.18, 0.5, -0.6, -1.2],
            [0.2, 0.1, 0.05, 3e-4],
        ] {
            let rate = energy_rate(&model, &x, &p);
            let loss = model.dissipated_power(&x, &p).unwrap();
            assert!(loss >= 0.0, "{name}: negative dissipation {loss}");
            assert!(
                (rate + loss).abs() <= 1e-7 * (1.0 + loss),
                "{name} at {x:?}: dE/dt = {rate} W but {loss} W is dissipated"
            );
        }
    }
}

#[test]
fn extended_bob_swings_at_the_compound_pendulum_frequency() {
    // Small swings about the static stretch of a massless spring: a compound
    // pendulum, omega^2 = m g rho / (m rho^2 + I_cm), rho = l + rs + d_cm.
    let model = SpringPendulum::from_name("design+extended-bob").unwrap();
    let p = params_of(&model, &REAL_RIG);
    let rs = model.static_stretch(&p);
    let rho = 0.3 + rs + 0.05;
    let expected = (0.6 * 9.81 * rho / (0.6 * rho * rho + 6e-4)).sqrt();
    let (_, w) = model.linear_frequencies(&p);
    assert!((w - expected).abs() < 1e-12, "{w} vs {expected}");
}
