//! A release at rest (the static stretch, theta = 0, no velocity) with the
//! smooth Coulomb law: nothing moves, but the swing's sensitivities obey a
//! mode damped at tau_c / (eps I) ~ 40 /s that the integrator's steps must
//! stay stable for (issue 25: they reached 1e305 and the planner ranked the
//! release first). The sensitivities are checked against central
//! differences of simulations at far tighter tolerances.

use springid::bench::BENCH_TRUTH;
use springid::model::SpringPendulum;
use springid::sim::{simulate, SensitivitySpec, Tolerances};

#[test]
fn sensitivities_of_a_release_at_rest_match_central_differences() {
    let model = SpringPendulum::truth();
    let p = BENCH_TRUTH.to_vec();
    let x0 = [model.static_stretch(&p), 0.0, 0.0, 0.0];
    let times: Vec<f64> = (0..=6000).map(|i| i as f64 / 100.0).collect();
    let spec = SensitivitySpec {
        params: vec![0, 1, 2, 3, 4],
        initial_state: true,
    };
    let tol = Tolerances::default();
    let analytic = simulate(&model, &p, &x0, 0.0, &times, &tol, Some(&spec)).unwrap();
    // The differences at rtol 1e-12 and an atol far below the perturbed
    // swing (1e-7 rad): their own error is below 1e-7 of a column.
    let fine = Tolerances {
        rtol: 1e-12,
        atol: 1e-18,
        ..Tolerances::default()
    };
    let plain = |p: &[f64], x: &[f64]| simulate(&model, p, x, 0.0, &times, &fine, None).unwrap();
    for j in 0..analytic.n_sens {
        let (mut p_up, mut p_down, mut x_up, mut x_down) = (p.clone(), p.clone(), x0, x0);
        let step = if j < 5 {
            let h = 1e-6 * p[j].abs();
            p_up[j] += h;
            p_down[j] -= h;
            h
        } else {
            // Far inside the friction band |theta'| < 2.5e-4 rad/s, where
            // the linearisation the sensitivities are holds.
            let h = 1e-7;
            x_up[j - 5] += h;
            x_down[j - 5] -= h;
            h
        };
        let (up, down) = (plain(&p_up, &x_up), plain(&p_down, &x_down));
        let (mut largest, mut worst) = (0.0f64, 0.0f64);
        for k in 0..times.len() {
            for i in 0..4 {
                let s = analytic.sensitivity(k, i, j);
                let fd = (up.state(k, i) - down.state(k, i)) / (2.0 * step);
                assert!(s.is_finite(), "column {j}, state {i}, t = {} s", times[k]);
                largest = largest.max(fd.abs());
                worst = worst.max((s - fd).abs());
            }
        }
        // Measured 2.6e-5 of the column at worst (the release stretch's and
        // its rate's columns); 1e305 garbage or a wrong column is O(1) off
        // or worse. Columns with nothing to follow (c_theta, tau_c: the swing
        // stays at zero) must stay at zero to the atol.
        assert!(
            worst <= 1e-4 * largest + 1e-12,
            "column {j}: worst |S - FD| {worst:e} of a largest |FD| {largest:e}"
        );
    }
}
