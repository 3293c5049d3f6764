//! `springid bench`: timings measured on this machine, printed as JSON.
//!
//! Medians over repeated runs (machines are shared and noisy); every time is
//! given beside the work it did and, where the brief sets a bar, the ratio it
//! is measured against.

use crate::model::{Model, SpringPendulum};
use crate::sim::{simulate, SensitivitySpec, Tolerances};
use serde::Serialize;
use std::time::Instant;

/// Parameters of the shipped rig's truth (for benchmarking only).
pub const BENCH_TRUTH: [f64; 9] = [172.8, 5.71, 0.35, 0.004, 0.002, 1.815, 0.1445, 0.333, 9.81];

/// Median wall time [s] of `repeats` calls of `f`, and the last result.
pub fn median_time<T>(repeats: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut times = vec![];
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let t0 = Instant::now();
        last = Some(f());
        times.push(t0.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], last.expect("at least one run"))
}

/// One simulation benchmark.
#[derive(Debug, Clone, Serialize)]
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
    ]
}
