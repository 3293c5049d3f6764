//! The camera measurement model: marker positions x = (l + r + a) sin(theta),
//! y = -(l + r + a) cos(theta) plus the pivot offset, whose Jacobian (chain
//! rule through the simulator's state sensitivities, the marker offset's and
//! the pivot's columns) is checked against central differences.

use nalgebra::DVector;
use springid::data::Channel;
use springid::fit::dynamic::{
    ChannelData, DynamicProblem, FitSetup, MarkerOffset, Observation, RunData,
};
use springid::fit::{fd, LeastSquaresProblem};
use springid::model::{Model, SpringPendulum};
use springid::sim::{simulate, Tolerances};

// Without the Coulomb switch: its tanh band (2.5e-4 rad/s wide) at every turning
// point makes the integrator's step sequence, and so the difference quotients,
// jump with the parameters (measured: 4e-2 of a column at some steps, 2e-5 at
// others); the measurement model under test does not involve it.
const MODEL: &str = "design+spring-mass+radial-damping+pivot-viscous+extended-bob+air-drag";

/// k, Ft, c_r, c_theta, c_d, d_cm, I_cm, m, m_s, l, g of a student rig.
const TRUE: [f64; 11] = [
    31.0, 1.2, 0.02, 0.001, 0.002, 0.05, 6e-4, 0.6, 0.04, 0.3, 9.81,
];

fn camera_run(model: &SpringPendulum, marker: f64) -> RunData {
    let times: Vec<f64> = (0..90).map(|i| i as f64 / 30.0).collect();
    let x0 = [0.12, 0.45, 0.0, 0.0];
    let traj = simulate(model, &TRUE, &x0, 0.0, &times, &Tolerances::default(), None).unwrap();
    let reach = |k: usize| TRUE[9] + traj.state(k, 0) + marker;
    let xs = (0..times.len())
        .map(|k| reach(k) * traj.state(k, 1).sin())
        .collect();
    let ys = (0..times.len())
        .map(|k| -reach(k) * traj.state(k, 1).cos())
        .collect();
    RunData {
        name: "cam".into(),
        time_s: times,
        channels: vec![
            ChannelData {
                name: Channel::X,
                observes: Observation::MarkerX,
                values: xs,
                sigma: 1e-3,
            },
            ChannelData {
                name: Channel::Y,
                observes: Observation::MarkerY,
                values: ys,
                sigma: 1.2e-3,
            },
        ],
        initial: x0.to_vec(),
        initial_free: vec![true; 4],
        offsets: vec![0.01, -0.02],
        bob: None,
        scale: None,
    }
}

#[test]
fn camera_jacobian_matches_central_differences() {
    let model = SpringPendulum::from_name(MODEL).unwrap();
    let names: Vec<&str> = model.parameters().iter().map(|s| s.name).collect();
    assert_eq!(
        names,
        ["k", "Ft", "c_r", "c_theta", "c_d", "d_cm", "I_cm", "m", "m_s", "l", "g"]
    );
    let setup = FitSetup {
        params: TRUE.to_vec(),
        // Every physical parameter, and the spring mass and length as well.
        free: vec![0, 1, 2, 3, 4, 5, 6, 8, 9],
        runs: vec![camera_run(&model, 0.03)],
        offsets: true,
        priors: vec![],
        latency: vec![],
        marker: Some(MarkerOffset {
            value: 0.03,
            free: true,
            lower: -0.1,
            upper: 0.1,
        }),
        limits: vec![],
        bobs: None,
    };
    let tol = Tolerances {
        rtol: 1e-12,
        atol: 1e-14,
        ..Tolerances::default()
    };
    let problem = DynamicProblem::new(&model, &setup, f64::INFINITY, tol);
    assert_eq!(problem.layout().marker, Some(9));
    // Away from the data's own values, so residuals and columns are not
    // degenerate; released moving (r' = 0.05 m/s, theta' = 0.3 rad/s), outside
    // the Coulomb smoothing band |theta'| < 2.5e-4 rad/s, where a difference
    // quotient of a tanh that steep measures the integrator's steps, not the slope.
    let mut x = problem.start();
    x[12] = 0.05;
    x[13] = 0.3;
    for (k, v) in x.iter_mut().enumerate() {
        *v += 1e-2 * (1.0 + k as f64 / 7.0) * v.abs().max(1e-2);
    }
    let e = problem.evaluate(&x, true).expect("evaluates");
    let dense = e.jacobian.expect("asked for").to_dense();
    let x_vec = DVector::from_column_slice(x.as_slice());
    let numeric = fd::jacobian(
        |q| problem.evaluate(q, false).map(|e| e.residuals),
        &x_vec,
        None,
    )
    .expect("finite differences evaluate");
    let discrepancy = fd::check_jacobian(&dense, &numeric, &e.residuals, &x_vec);
    // The same bound as the stretch/angle problem's test (fit_jacobian.rs):
    // the integrator's step sequence moves the difference quotients by up to
    // a few 1e-5 of a column's largest entry; a wrong term would be O(1).
    assert!(
        discrepancy < 1e-4,
        "camera Jacobian vs central differences: worst discrepancy {discrepancy:e}"
    );
    // The pivot columns are exactly -1/sigma: x and y each move with their own.
    let col_x = problem.layout().runs[0].offsets[0].unwrap();
    assert!((dense[(0, col_x)] + 1e3).abs() < 1e-9);
    assert!(dense[(90, col_x)].abs() < 1e-15);
}

#[test]
fn a_noise_free_camera_track_is_fitted_back_to_its_truth() {
    // The fitter compares the model with x and y themselves: started 5 % off
    // (and the marker 1 cm off), it returns to the values that made the track.
    let model = SpringPendulum::from_name(MODEL).unwrap();
    let mut start = TRUE.to_vec();
    for j in [0, 1, 4, 5] {
        start[j] *= 1.05;
    }
    let mut run = camera_run(&model, 0.03);
    run.offsets = vec![0.0, 0.0];
    run.initial = vec![0.125, 0.44, 0.0, 0.0];
    run.initial_free = vec![true, true, false, false];
    let setup = FitSetup {
        params: start,
        free: vec![0, 1, 4, 5],
        runs: vec![run],
        offsets: false,
        priors: vec![],
        latency: vec![],
        marker: Some(MarkerOffset {
            value: 0.04,
            free: true,
            lower: -0.1,
            upper: 0.1,
        }),
        limits: vec![],
        bobs: None,
    };
    let fit = springid::fit::dynamic::fit_dynamic(
        &model,
        &setup,
        &springid::fit::dynamic::DynamicOptions::default(),
    )
    .unwrap();
    for j in [0, 1, 4, 5] {
        assert!(
            (fit.params[j] - TRUE[j]).abs() <= 1e-5 * TRUE[j],
            "parameter {j}: {} vs {}",
            fit.params[j],
            TRUE[j]
        );
    }
    let marker = fit.solved.marker.unwrap().value;
    assert!((marker - 0.03).abs() < 1e-7, "marker {marker}");
}
