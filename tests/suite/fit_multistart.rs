//! Robustness from poor starts: random starts in issue 5's ranges (k and Ft
//! within +-50% of the truth, each damping term within a factor of 10) on a
//! 60 s synthetic run all reach the global optimum, and the fitter's answer does
//! not depend on the number of threads.

use springid::bench::{
    bench_runs, multistart, random_start, synthetic_run, truth_setup, OptimumRule, BENCH_TRUTH,
};
use springid::fit::dynamic::{fit_dynamic, DynamicOptions};
use springid::model::SpringPendulum;

#[test]
fn twelve_random_starts_all_reach_the_global_optimum() {
    let runs = bench_runs(1, 11).expect("synthetic run");
    let rule = OptimumRule::default();
    let m = multistart(&runs, 12, 99, rule, &DynamicOptions::default());
    let misses: Vec<_> = m.outcomes.iter().filter(|o| !o.reached).collect();
    assert!(
        misses.is_empty(),
        "{} of 12 missed: {misses:#?}",
        misses.len()
    );
    // The best cost found is the one from the truth (to the tolerance): no start
    // found a lower minimum, so the truth's basin is the global one.
    assert!(m.reference_cost - m.best_cost <= rule.relative_cost_tol * m.best_cost);
}

#[test]
fn the_joint_fit_is_the_same_on_one_thread_and_on_two() {
    let model = SpringPendulum::truth();
    let runs: Vec<_> = [(0.021, 0.115), (-0.274, 0.046)]
        .iter()
        .enumerate()
        .map(|(i, &rel)| {
            synthetic_run(
                &format!("r{i}"),
                &BENCH_TRUTH,
                rel,
                20.0,
                100.0,
                40 + i as u64,
            )
            .expect("synthetic run")
        })
        .collect();
    let setup = truth_setup(&random_start(&BENCH_TRUTH, 3, 0), runs);
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| fit_dynamic(&model, &setup, &DynamicOptions::default()).expect("fit"))
    };
    let (a, b) = (on(1), on(2));
    assert_eq!(a.result.parameters, b.result.parameters);
    assert_eq!(a.result.cost.to_bits(), b.result.cost.to_bits());
    assert_eq!(a.total_evaluations, b.total_evaluations);
}
