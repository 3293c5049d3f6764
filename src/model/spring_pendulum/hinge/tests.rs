use super::*;
use crate::model::{Feature, Model, ParamSpec, SpringPendulum};
use nalgebra::{Matrix4, Vector4};

/// Every parameter a hinged model can use (a long bob on a hook; the
/// extended bob's d_cm, I_cm equal to d_h, I_h for the locked limit).
const RIG: [(&str, f64); 16] = [
    ("k", 31.0),
    ("Ft", 1.2),
    ("c_r", 0.02),
    ("c_theta", 0.001),
    ("tau_c", 0.0005),
    ("k3", 40.0),
    ("c_d", 0.002),
    ("d_cm", 0.06),
    ("I_cm", 2e-3),
    ("c_h", 0.0008),
    ("d_h", 0.06),
    ("I_h", 2e-3),
    ("m", 0.6),
    ("m_s", 0.04),
    ("l", 0.3),
    ("g", 9.81),
];

fn params_of(model: &SpringPendulum, table: &[(&str, f64)]) -> Vec<f64> {
    model
        .parameters()
        .iter()
        .map(|s| table.iter().find(|(n, _)| *n == s.name).unwrap().1)
        .collect()
}

/// Every combination of the other switches (extended-bob aside: the hinge replaces it).
fn others() -> Vec<Vec<Feature>> {
    let rest: Vec<Feature> = Feature::ALL
        .into_iter()
        .filter(|f| !matches!(f, Feature::HingedBob | Feature::ExtendedBob))
        .collect();
    (0..1u32 << rest.len())
        .map(|mask| {
            rest.iter()
                .enumerate()
                .filter(|(i, _)| mask & (1 << i) != 0)
                .map(|(_, f)| *f)
                .collect()
        })
        .collect()
}

fn hinged(features: &[Feature]) -> SpringPendulum {
    let mut on = features.to_vec();
    on.push(Feature::HingedBob);
    SpringPendulum::new(&on)
}

/// States `[r, theta, r', theta', phi, phi']`: a fast swing with the bob
/// lagging, one with the bob swung 0.4 rad off the spring's axis, one inside
/// the friction band and one at rest (|w| = 0, where the drag is flat), both
/// with the bob off the spring's axis.
const STATES: [[f64; 6]; 4] = [
    [0.25, -0.4, 0.3, 2.1, -0.3, 1.8],
    [0.12, 0.7, -0.5, -1.1, 0.3, -0.6],
    [0.18, 0.1, -0.2, 1e-4, -0.15, 0.6],
    [0.2, 0.3, 0.0, 0.0, 0.1, 0.0],
];

fn assert_close_jacobians(model: &dyn Model, x: &[f64], p: &[f64], exact: (&[f64], &[f64])) {
    let (n, np) = (x.len(), p.len());
    let mut nx = vec![0.0; n * n];
    let mut nfp = vec![0.0; n * np];
    // Relative step 1e-4: the step this test's tolerance is set for.
    crate::model::fd_jacobians_with_step(model, 1e-4, x, p, &mut nx, &mut nfp);
    let pairs = exact.0.iter().zip(&nx).chain(exact.1.iter().zip(&nfp));
    for (i, (a, c)) in pairs.enumerate() {
        assert!(
            (a - c).abs() <= 1e-6 * (1.0 + a.abs()),
            "{} x={x:?} entry {i}: exact {a} vs central difference {c}",
            model.name()
        );
    }
}

#[test]
fn hinged_state_and_parameters_are_named_in_order() {
    let model = SpringPendulum::from_name("truth+hinged-bob").unwrap();
    assert_eq!(model.name(), "truth+hinged-bob");
    assert_eq!(model.n_states(), 6);
    assert_eq!(
        model.state_names(),
        ["r", "theta", "r_dot", "theta_dot", "phi", "phi_dot"]
    );
    let names: Vec<_> = model.parameters().iter().map(|s| s.name).collect();
    assert_eq!(
        names,
        ["k", "Ft", "c_r", "c_theta", "tau_c", "c_h", "d_h", "I_h", "m", "m_s", "l", "g"]
    );
    let err = SpringPendulum::from_name("design+extended-bob+hinged-bob").unwrap_err();
    assert!(err.to_string().contains("replaces extended-bob"), "{err}");
    // Programmatically the hinge replaces the fixed bob (a climb adding it).
    let both = SpringPendulum::new(&[Feature::ExtendedBob, Feature::HingedBob]);
    assert_eq!(both.name(), "design+hinged-bob");
}

#[test]
fn hinged_jacobians_are_exact_for_every_combination() {
    for features in others() {
        let model = hinged(&features);
        let p = params_of(&model, &RIG);
        let np = p.len();
        for x in STATES {
            let mut ax = vec![0.0; 36];
            let mut ap = vec![0.0; 6 * np];
            model.jacobians(&x, &p, &mut ax, &mut ap);
            assert_close_jacobians(&model, &x, &p, (&ax, &ap));
        }
    }
}

#[test]
fn wanted_columns_are_the_full_jacobians_columns_and_the_rest_zero() {
    let model = SpringPendulum::from_name("truth+hinged-bob+air-drag").unwrap();
    let p = params_of(&model, &RIG);
    let np = p.len();
    let wanted: Vec<usize> = (0..np).filter(|j| j % 3 != 1).collect();
    for sign in [None, Some(-1.0), Some(0.0), Some(1.0)] {
        for x in STATES {
            let (mut fx, mut fp) = (vec![0.0; 36], vec![0.0; 6 * np]);
            match sign {
                Some(s) => model.jacobians_switched(&x, &p, s, &mut fx, &mut fp),
                None => model.jacobians(&x, &p, &mut fx, &mut fp),
            }
            let (mut wx, mut wp) = (vec![f64::NAN; 36], vec![f64::NAN; 6 * np]);
            model.jacobians_wanted(&x, &p, sign, &wanted, &mut wx, &mut wp);
            assert_eq!(wx, fx, "df/dx at {x:?}, sign {sign:?}");
            for i in 0..6 {
                for j in 0..np {
                    let expected = if wanted.contains(&j) {
                        fp[i * np + j]
                    } else {
                        0.0
                    };
                    assert_eq!(wp[i * np + j], expected, "df/dp ({i}, {j}) at {x:?}");
                }
            }
        }
    }
}

/// The model with the dry friction's sign held, as a [`Model`] whose `rhs`
/// central differences can check.
struct Held<'a>(&'a SpringPendulum, f64);

impl Model for Held<'_> {
    fn name(&self) -> String {
        format!("{} (sign held at {})", self.0.name(), self.1)
    }
    fn state_names(&self) -> &'static [&'static str] {
        self.0.state_names()
    }
    fn parameters(&self) -> Vec<ParamSpec> {
        self.0.parameters()
    }
    fn rhs(&self, x: &[f64], p: &[f64], dx: &mut [f64]) {
        self.0.rhs_switched(x, p, self.1, dx);
    }
    fn observed_state(&self, channel: crate::data::Channel) -> Option<usize> {
        self.0.observed_state(channel)
    }
}

#[test]
fn held_sign_and_stuck_pivot_have_exact_jacobians() {
    let model = SpringPendulum::from_name("truth+hinged-bob+air-drag").unwrap();
    let p = params_of(&model, &RIG);
    let np = p.len();
    for sign in [-1.0, 0.0, 1.0] {
        let held = Held(&model, sign);
        for x in STATES {
            let mut ax = vec![0.0; 36];
            let mut ap = vec![0.0; 6 * np];
            model.jacobians_switched(&x, &p, sign, &mut ax, &mut ap);
            assert_close_jacobians(&held, &x, &p, (&ax, &ap));
        }
    }
}

/// The mass matrix and forces of the model at `x` (friction sign `dry`).
fn system(model: &SpringPendulum, p: &[f64], x: &[f64], dry: DrySign) -> At {
    At::new(&model.full(p), x, dry)
}

#[test]
fn a_stuck_pivot_holds_the_spring_with_the_friction_torque_alone() {
    // Stuck, theta'' = 0 and the r and phi rows of M q'' = F hold: the torque
    // the pivot must supply is lambda = (M q'' - F)_theta. A pivot whose dry
    // friction is exactly |lambda|, sliding, must then move as the stuck one
    // does (the field is continuous where the pivot breaks free, which the
    // sensitivities' jump conditions rely on).
    let model = SpringPendulum::from_name("truth+hinged-bob+air-drag").unwrap();
    let mut p = params_of(&model, &RIG);
    let tc = model.param_index("tau_c").unwrap();
    let x = [0.2, 0.25, 0.3, 0.0, -0.2, 1.5];
    let stuck = system(&model, &p, &x, DrySign::Held(0.0));
    assert_eq!(stuck.acc[1], 0.0);
    let residual = stuck.mass * stuck.acc - stuck.force;
    assert!(
        residual[0].abs() < 1e-12 && residual[2].abs() < 1e-12,
        "{residual}"
    );
    let lambda = residual[1];
    assert!(
        lambda.abs() > 1e-3,
        "the test state needs a torque: {lambda}"
    );
    p[tc] = lambda.abs();
    // Friction -tau_c sign supplies +lambda with sign = -sgn(lambda).
    let mut sliding = [0.0; 6];
    model.rhs_switched(&x, &p, -lambda.signum(), &mut sliding);
    let mut held = [0.0; 6];
    model.rhs_switched(&x, &p, 0.0, &mut held);
    for i in 0..6 {
        assert!(
            (sliding[i] - held[i]).abs() < 1e-10 * (1.0 + held[i].abs()),
            "{sliding:?} vs {held:?}"
        );
    }
}

#[test]
fn the_locked_hinge_is_the_extended_bob() {
    // Locking the hinge is the constraint g(q) = phi - theta = 0: with
    // B = dg/dq = (0, -1, 1), the hinged equations with the constraint's torque,
    // M q'' = F + B^T lambda and B q'' = 0, solved at phi = theta and
    // phi' = theta', must give extended-bob's r'' and theta'' (d_cm = d_h,
    // I_cm = I_h), which is coded separately (src/model/spring_pendulum.rs).
    for features in others() {
        let model = hinged(&features);
        let mut fixed = features.clone();
        fixed.push(Feature::ExtendedBob);
        let rigid = SpringPendulum::new(&fixed);
        let p = params_of(&model, &RIG);
        let pr = params_of(&rigid, &RIG);
        for x in STATES {
            let locked = [x[0], x[1], x[2], x[3], x[1], x[3]];
            let q = system(&model, &p, &locked, DrySign::Smooth);
            let mut saddle = Matrix4::zeros();
            saddle.fixed_view_mut::<3, 3>(0, 0).copy_from(&q.mass);
            let b = [0.0, -1.0, 1.0];
            for i in 0..3 {
                saddle[(i, 3)] = b[i];
                saddle[(3, i)] = b[i];
            }
            let rhs = Vector4::new(q.force[0], q.force[1], q.force[2], 0.0);
            let sol = saddle.lu().solve(&rhs).expect("a regular saddle system");
            let mut ext = [0.0; 4];
            rigid.rhs(&x[..4], &pr, &mut ext);
            for (got, want) in [(sol[0], ext[2]), (sol[1], ext[3])] {
                assert!(
                    (got - want).abs() <= 1e-10 * (1.0 + want.abs()),
                    "{} at {x:?}: locked hinge {got} vs extended bob {want}",
                    model.name()
                );
            }
            // The energies agree too: the locked state is the extended bob's.
            let (e1, e2) = (
                model.energy(&locked, &p).unwrap(),
                rigid.energy(&x[..4], &pr).unwrap(),
            );
            assert!((e1 - e2).abs() <= 1e-12 * (1.0 + e2.abs()), "{e1} vs {e2}");
        }
    }
}

#[test]
fn a_bob_without_size_is_the_point_mass() {
    // d_h = I_h = 0: r and theta move as the point-mass model's (the hook
    // still, phi' = theta', or frictionless), the bob is carried along.
    for features in others() {
        let model = hinged(&features);
        let point = SpringPendulum::new(&features);
        let mut table = RIG;
        for (n, v) in table.iter_mut() {
            if ["d_h", "I_h"].contains(n) {
                *v = 0.0;
            }
        }
        let p = params_of(&model, &table);
        let pp = params_of(&point, &table);
        for x in STATES {
            let x = [x[0], x[1], x[2], x[3], x[4], x[3]];
            let mut a = [0.0; 6];
            let mut b = [0.0; 4];
            model.rhs(&x, &p, &mut a);
            point.rhs(&x[..4], &pp, &mut b);
            for i in 0..4 {
                assert!(
                    (a[i] - b[i]).abs() <= 1e-12 * (1.0 + b[i].abs()),
                    "{}: {a:?} vs {b:?}",
                    model.name()
                );
            }
            assert_eq!(a[PHI_DOT], a[3]);
            let e = (
                model.energy(&x, &p).unwrap(),
                point.energy(&x[..4], &pp).unwrap(),
            );
            assert!((e.0 - e.1).abs() <= 1e-12 * (1.0 + e.1.abs()), "{e:?}");
        }
    }
}

#[test]
fn hinge_modes_are_roots_of_the_characteristic_equation() {
    // det(K - w^2 M) = 0 for the (theta, phi) block at rest, and the modes
    // bracket the locked swing and the bob's own mode on a still hook.
    let model = SpringPendulum::from_name("truth+hinged-bob").unwrap();
    let p = params_of(&model, &RIG);
    let (low, high) = model.hinge_modes(&p).unwrap();
    let f = model.full(&p);
    let len = f.l + model.static_stretch(&p);
    let (bm, mu) = (f.m + f.ms / 3.0, f.m + f.ms / 2.0);
    let jb = f.m * f.dh * f.dh + f.ih;
    for w in [low, high] {
        let w2 = w * w;
        let det = (mu * f.g * len - w2 * bm * len * len) * (f.m * f.g * f.dh - w2 * jb)
            - (w2 * f.m * f.dh * len).powi(2);
        let scale = mu * f.g * len * f.m * f.g * f.dh;
        assert!(det.abs() < 1e-10 * scale, "det = {det} at {w}");
    }
    let own = (f.m * f.g * f.dh / jb).sqrt();
    let (_, locked) = model.linear_frequencies(&p);
    assert!(
        low < locked.min(own) && high > locked.max(own),
        "{low} {high} {locked} {own}"
    );
}
