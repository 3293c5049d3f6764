//! Tests of the DOP853 integrator.
use super::*;

fn oscillator(w: f64) -> impl FnMut(f64, &[f64], &mut [f64]) {
    move |_, y, dy| {
        dy[0] = y[1];
        dy[1] = -w * w * y[0];
    }
}

/// Worst |y0 - cos(w t)| on `times` and the work, at tolerance `rtol`.
fn oscillator_error(w: f64, times: &[f64], rtol: f64) -> (f64, Stats) {
    let mut out = vec![0.0; 2 * times.len()];
    let tol = Tolerances {
        rtol,
        atol: 1e-16,
        ..Tolerances::default()
    };
    let stats = integrate(
        System::whole(oscillator(w)),
        0.0,
        &[1.0, 0.0],
        times,
        2,
        &tol,
        &mut out,
    )
    .unwrap();
    let worst = times
        .iter()
        .enumerate()
        .map(|(i, t)| (out[2 * i] - (w * t).cos()).abs())
        .fold(0.0, f64::max);
    (worst, stats)
}

#[test]
fn harmonic_oscillator_matches_the_exact_solution_at_tolerance() {
    let w = 9.76_f64;
    let times: Vec<f64> = (0..=6000).map(|i| i as f64 * 0.01).collect();
    let mut out = vec![0.0; 2 * times.len()];
    let stats = integrate(
        System::whole(oscillator(w)),
        0.0,
        &[1.0, 0.0],
        &times,
        2,
        &Tolerances::default(),
        &mut out,
    )
    .unwrap();
    let worst = times
        .iter()
        .enumerate()
        .map(|(i, t)| (out[2 * i] - (w * t).cos()).abs())
        .fold(0.0, f64::max);
    // Global error grows roughly linearly over ~93 periods; the 8th order
    // keeps it near a hundred tolerances (DOPRI5 needs the 1e-6 allowance).
    assert!(worst < 1e-7, "worst error {worst}");
    assert!(stats.rejected < stats.steps / 10);
}

#[test]
fn the_rest_rides_along_without_changing_the_lead() {
    // Oscillator y'' = -w^2 y with its sensitivity to w as the rest:
    // s'' = -2 w y - w^2 s, exactly s = d cos(w t) / dw = -t sin(w t).
    let w = 9.76_f64;
    let times: Vec<f64> = (0..=1000).map(|i| i as f64 * 0.01).collect();
    let tol = Tolerances::default();
    let mut alone = vec![0.0; 2 * times.len()];
    integrate(
        System::whole(oscillator(w)),
        0.0,
        &[1.0, 0.0],
        &times,
        2,
        &tol,
        &mut alone,
    )
    .unwrap();
    let system = System {
        lead: oscillator(w),
        rest: Some(move |_: f64, z: &[f64], ds: &mut [f64]| {
            ds[0] = z[3];
            ds[1] = -2.0 * w * z[0] - w * w * z[2];
        }),
        rest_columns: 1,
    };
    let mut both = vec![0.0; 4 * times.len()];
    integrate(
        system,
        0.0,
        &[1.0, 0.0, 0.0, 0.0],
        &times,
        2,
        &tol,
        &mut both,
    )
    .unwrap();
    for (k, t) in times.iter().enumerate() {
        // The step sequence is the lead's alone, so its values are the same bits.
        assert_eq!(both[4 * k], alone[2 * k]);
        assert_eq!(both[4 * k + 1], alone[2 * k + 1]);
        let exact = -t * (w * t).sin();
        assert!(
            (both[4 * k + 2] - exact).abs() < 1e-6,
            "t {t}: {}",
            both[4 * k + 2]
        );
    }
}

#[test]
fn blow_up_is_an_error_not_nan() {
    // y' = y^2 blows up at t = 1.
    let mut out = vec![0.0; 1];
    let r = integrate(
        System::whole(|_: f64, y: &[f64], dy: &mut [f64]| dy[0] = y[0] * y[0]),
        0.0,
        &[1.0],
        &[2.0],
        1,
        &Tolerances::default(),
        &mut out,
    );
    assert!(
        matches!(
            r,
            Err(IntegrationError::StepSizeUnderflow { .. })
                | Err(IntegrationError::TooManySteps { .. })
        ),
        "{r:?}"
    );
}

#[test]
fn dense_output_inside_steps_matches_integrating_to_that_point() {
    // Lotka-Volterra: nonlinear, no closed form. Output times off any grid.
    let lv = |_: f64, y: &[f64], dy: &mut [f64]| {
        dy[0] = 1.5 * y[0] - y[0] * y[1];
        dy[1] = -3.0 * y[1] + y[0] * y[1];
    };
    let y0 = [1.0, 1.0];
    let times: Vec<f64> = (1..=200).map(|i| 0.0513 * i as f64 + 0.0007).collect();
    let tol = Tolerances {
        rtol: 1e-10,
        atol: 1e-12,
        ..Tolerances::default()
    };
    let mut dense = vec![0.0; 2 * times.len()];
    let stats = integrate(System::whole(lv), 0.0, &y0, &times, 2, &tol, &mut dense).unwrap();
    // Fewer steps than outputs: most outputs come from the interpolant.
    assert!(stats.steps < times.len(), "{stats:?}");
    let tight = Tolerances {
        rtol: 1e-13,
        atol: 1e-15,
        ..Tolerances::default()
    };
    let mut worst: f64 = 0.0;
    for (k, &t) in times.iter().enumerate().step_by(7) {
        // A single output time: the last step lands on it, no interpolation.
        let mut direct = [0.0; 2];
        integrate(System::whole(lv), 0.0, &y0, &[t], 2, &tight, &mut direct).unwrap();
        for i in 0..2 {
            worst = worst.max((dense[2 * k + i] - direct[i]).abs() / direct[i].abs());
        }
    }
    // Global error of a 1e-10 run over ~10 time units: tens of tolerances.
    assert!(worst < 1e-8, "worst relative difference {worst}");
}

#[test]
fn error_falls_as_the_eighth_power_of_the_step_count() {
    // Tolerance proportionality makes the global error ~ rtol whatever the
    // order, so the order shows in error against work: with h ~ 1/N,
    // e ~ h^8 ~ N^-8. Span long enough that step counts are large.
    let w = 2.0 * std::f64::consts::PI;
    let times: Vec<f64> = (0..=500).map(|i| i as f64 * 0.1).collect();
    let (e1, s1) = oscillator_error(w, &times, 1e-6);
    let (e2, s2) = oscillator_error(w, &times, 1e-10);
    let order = (e1 / e2).ln() / (s2.steps as f64 / s1.steps as f64).ln();
    assert!((7.0..9.5).contains(&order), "observed order {order}");
    // Halving the tolerance roughly halves the error (proportionality).
    let (e3, _) = oscillator_error(w, &times, 0.5e-10);
    assert!((1.4..2.9).contains(&(e2 / e3)), "ratio {}", e2 / e3);
}

#[test]
fn a_stalled_integration_ends_at_its_time_budget() {
    // A right-hand side that takes 0.2 ms (the model's takes well under a
    // microsecond): the thousands of steps of 160 periods at 1e-12 would
    // take over 10 s; the budget of 20000 steps of 2 components is 1.4 s.
    let tol = Tolerances {
        max_steps: 20_000,
        rtol: 1e-12,
        atol: 1e-14,
        ..Tolerances::default()
    };
    let times: Vec<f64> = (0..=1000).map(|i| i as f64).collect();
    let mut out = vec![0.0; 2 * times.len()];
    let slow = |_: f64, y: &[f64], dy: &mut [f64]| {
        std::thread::sleep(std::time::Duration::from_micros(200));
        dy[0] = y[1];
        dy[1] = -y[0];
    };
    let started = std::time::Instant::now();
    let res = integrate(
        System::whole(slow),
        0.0,
        &[1.0, 0.0],
        &times,
        2,
        &tol,
        &mut out,
    );
    let took = started.elapsed().as_secs_f64();
    let budget = crate::sim::time_budget(20_000, 2);
    assert!(
        matches!(res, Err(IntegrationError::TimeBudget { seconds, .. }) if seconds == budget),
        "{res:?}"
    );
    // It stops within 64 steps (the clock is read every 64) of the budget.
    assert!(took >= budget, "{took} s");
}

#[test]
fn an_integration_past_its_deadline_stops_with_the_time_budget_error() {
    // 6000 s of a 10 rad/s oscillator: far more than 64 steps, so the clock
    // is read before the end.
    let times: Vec<f64> = (0..=6000).map(|i| i as f64).collect();
    let mut out = vec![0.0; 2 * times.len()];
    let tol = Tolerances {
        deadline: Some(std::time::Instant::now()),
        ..Tolerances::default()
    };
    let e = integrate(
        System::whole(oscillator(10.0)),
        0.0,
        &[1.0, 0.0],
        &times,
        2,
        &tol,
        &mut out,
    )
    .unwrap_err();
    assert!(matches!(e, IntegrationError::TimeBudget { .. }), "{e:?}");
}

/// The rest can be stiff where the lead is not (issue 25: a bob at rest in
/// the smooth Coulomb law, its swing's sensitivities damped at ~40 /s): a
/// lead at rest (y' = 0, zero error on any step) with the rest
/// s' = -lambda s, exactly s = exp(-lambda t). Riding on the lead's steps,
/// which grow to the whole record, the rest left the method's stability
/// region (|lambda h| below about 6) and grew to 1e305; its own error test
/// keeps it within the tolerance of the exact decay.
#[test]
fn a_stiff_rest_under_a_lead_at_rest_stays_on_its_exact_decay() {
    let lambda = 40.0_f64;
    let times: Vec<f64> = (0..=6000).map(|i| i as f64 * 0.01).collect();
    let system = System {
        lead: |_: f64, _: &[f64], dy: &mut [f64]| dy[0] = 0.0,
        rest: Some(move |_: f64, z: &[f64], ds: &mut [f64]| ds[0] = -lambda * z[1]),
        rest_columns: 1,
    };
    let mut out = vec![0.0; 2 * times.len()];
    let tol = Tolerances::default();
    let stats = integrate(system, 0.0, &[0.0, 1.0], &times, 1, &tol, &mut out).unwrap();
    let worst = times
        .iter()
        .enumerate()
        .map(|(k, t)| (out[2 * k + 1] - (-lambda * t).exp()).abs())
        .fold(0.0, f64::max);
    // Local errors of 1e3 * rtol = 1e-6 of the column's size, over a decay
    // that damps them as it goes.
    assert!(worst < 1e-5, "worst error {worst:e} ({stats:?})");
    // Stability, not accuracy, sets the steps: about 60 s / (6 / lambda).
    assert!(stats.steps < 2000, "{stats:?}");
}
