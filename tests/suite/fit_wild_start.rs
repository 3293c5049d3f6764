//! A wild start that makes the integrator fail: the failure is a rejected step
//! with its reason (or, at the start point itself, a typed error), never a panic
//! or a non-finite number in the output. The step limit is lowered to 2e4 (a 5 s
//! run of the truth needs about 250) so a stiff trial fails quickly: radial
//! damping 7000 times the truth (a 2 ms time constant for the bounce), alone and
//! with Coulomb friction 100 times the truth, whose 2.5e-4 rad/s smoothing band
//! then makes the swing equation stiff too.

use springid::bench::{synthetic_run, truth_setup, BENCH_RELEASES, BENCH_TRUTH};
use springid::fit::dynamic::{fit_dynamic, DynamicOptions};
use springid::fit::FitError;
use springid::model::SpringPendulum;

fn wild(
    c_r: f64,
    tau_c: f64,
    first_window_s: Option<f64>,
) -> Result<springid::fit::dynamic::DynamicFit, FitError> {
    let model = SpringPendulum::truth();
    let run = synthetic_run("wild", &BENCH_TRUTH, BENCH_RELEASES[0], 5.0, 100.0, 5).expect("run");
    let mut p = BENCH_TRUTH.to_vec();
    p[2] = c_r;
    p[4] = tau_c;
    let mut opts = DynamicOptions::default();
    opts.tol.max_steps = 20_000;
    opts.first_window_s = first_window_s;
    fit_dynamic(&model, &truth_setup(&p, vec![run]), &opts)
}

#[test]
fn failed_trials_are_rejected_steps_with_reasons_and_the_output_stays_finite() {
    for (c_r, tau_c) in [(1000.0, 0.003), (1000.0, 0.3)] {
        let f = wild(c_r, tau_c, None).expect("the start itself evaluates");
        assert!(
            !f.result.failed_evaluations.is_empty(),
            "c_r {c_r}, tau_c {tau_c}: expected failed trial steps"
        );
        for fe in &f.result.failed_evaluations {
            assert!(fe.reason.contains("steps needed"), "{}", fe.reason);
        }
        assert!(f.params.iter().all(|v| v.is_finite()));
        assert!(f.result.cost.is_finite() && f.result.chi_square.is_finite());
        assert!(f.result.residuals.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn a_start_the_integrator_cannot_evaluate_is_a_typed_error_with_its_reason() {
    // Radial damping 1e6 N s/m: a bounce time constant of about 2 microseconds, so
    // the 2 s first window needs of the order of 1e6 steps at the start point
    // itself, far beyond the 2e4 allowed. No step can be taken: the fit must
    // return the typed error, never a result.
    match wild(1.0e6, 0.003, Some(2.0)) {
        Err(FitError::InitialEvaluation(reason)) => {
            assert!(reason.contains("steps needed"), "{reason}")
        }
        Ok(f) => panic!(
            "expected the start to fail, got a fit with cost {}",
            f.result.cost
        ),
        Err(e) => panic!("unexpected error: {e}"),
    }
}
