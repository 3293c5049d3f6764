//! The simulation benchmarks of `springid bench`: one 60 s truth-model run,
//! plain and with sensitivities, with dry friction by the smooth law and by
//! its exact switching law.

use super::{median_time, BENCH_TRUTH};
use crate::model::{Model, SpringPendulum};
use crate::sim::{simulate, DryFriction, SensitivitySpec, Tolerances};
use serde::Serialize;

/// One simulation benchmark.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct SimBench {
    /// What was simulated.
    pub case: String,
    /// Median wall time [ms].
    pub median_ms: f64,
    /// Repeats behind the median.
    pub repeats: usize,
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub rhs_evals: usize,
    /// Time relative to the plain simulation.
    pub ratio_to_plain: f64,
}

/// Time one 60 s, 100 Hz truth-model simulation at rtol 1e-9, plain and with
/// sensitivities to the 5 physical parameters and 4 initial states.
pub fn simulation_benchmarks(repeats: usize) -> Vec<SimBench> {
    let model = SpringPendulum::truth();
    let times: Vec<f64> = (0..=6000).map(|i| i as f64 / 100.0).collect();
    let x0 = [0.115, 0.021, 0.0, 0.0];
    let tol = Tolerances::default();
    let (plain_s, plain) = median_time(repeats, || {
        simulate(&model, &BENCH_TRUTH, &x0, 0.0, &times, &tol, None).expect("benchmark run")
    });
    let spec = SensitivitySpec {
        params: (0..5).collect(),
        initial_state: true,
    };
    let (sens_s, sens) = median_time(repeats, || {
        simulate(&model, &BENCH_TRUTH, &x0, 0.0, &times, &tol, Some(&spec)).expect("benchmark run")
    });
    // The same runs with dry friction switched at located events (the climb's
    // ranking fits) instead of the smooth tanh(theta'/eps).
    let switched = Tolerances {
        dry_friction: DryFriction::Switched,
        ..tol
    };
    let (switched_s, switched_plain) = median_time(repeats, || {
        simulate(&model, &BENCH_TRUTH, &x0, 0.0, &times, &switched, None).expect("benchmark run")
    });
    let (switched_sens_s, switched_sens) = median_time(repeats, || {
        simulate(
            &model,
            &BENCH_TRUTH,
            &x0,
            0.0,
            &times,
            &switched,
            Some(&spec),
        )
        .expect("benchmark run")
    });
    let row = |case: &str, s: f64, stats: crate::sim::Stats| SimBench {
        case: case.to_string(),
        median_ms: s * 1e3,
        repeats,
        steps: stats.steps,
        rejected: stats.rejected,
        rhs_evals: stats.rhs_evals,
        ratio_to_plain: s / plain_s,
    };
    vec![
        row(
            &format!("{} 60 s @ 100 Hz, rtol 1e-9, plain", model.name()),
            plain_s,
            plain.stats,
        ),
        row(
            &format!(
                "{} 60 s @ 100 Hz, rtol 1e-9, with sensitivities (5 parameters + 4 initial states)",
                model.name()
            ),
            sens_s,
            sens.stats,
        ),
        row(
            &format!(
                "{} as above, plain, dry friction switched at located events",
                model.name()
            ),
            switched_s,
            switched_plain.stats,
        ),
        row(
            &format!(
                "{} as above, with sensitivities, dry friction switched at located events",
                model.name()
            ),
            switched_sens_s,
            switched_sens.stats,
        ),
    ]
}
