//! Honest uncertainty: over 50 noise realisations of a synthetic 60 s run (the
//! truth model plus white Gaussian noise at the stated levels, nothing
//! unmodelled; the run length: on 20 s runs the pivot terms c_theta and
//! tau_c are weakly determined and their linearised intervals under-cover, 43 of 50), the fitter's 95% intervals cover the true value of each physical
//! parameter in 88-100% of the realisations. For a calibrated interval the count
//! is Binomial(50, 0.95): 44 or more with probability 0.96 per parameter.

use rayon::prelude::*;
use springid::bench::{synthetic_run, truth_setup, BENCH_FREE, BENCH_RELEASES, BENCH_TRUTH};
use springid::dist::t975 as t95;
use springid::fit::dynamic::{fit_dynamic, DynamicOptions};
use springid::model::{Model, SpringPendulum};

#[test]
fn ninety_five_percent_intervals_cover_the_truth_in_88_to_100_percent_of_realisations() {
    let model = SpringPendulum::truth();
    let n = 50;
    let covered: Vec<Vec<bool>> = (0..n)
        .into_par_iter()
        .map(|seed| {
            let run = synthetic_run(
                "cov",
                &BENCH_TRUTH,
                BENCH_RELEASES[0],
                60.0,
                100.0,
                1000 + seed,
            )
            .expect("synthetic run");
            let fit = fit_dynamic(
                &model,
                &truth_setup(&BENCH_TRUTH, vec![run]),
                &DynamicOptions::default(),
            )
            .expect("fit");
            assert!(
                fit.result.converged,
                "seed {seed}: {}",
                fit.result.termination
            );
            let u = fit.result.uncertainty.as_ref().expect("uncertainty");
            let t = t95(u.dof);
            BENCH_FREE
                .iter()
                .enumerate()
                .map(|(c, &j)| {
                    let se = u.standard_errors[c].expect("identifiable");
                    (fit.params[j] - BENCH_TRUTH[j]).abs() <= t * se
                })
                .collect()
        })
        .collect();
    let names = model.parameters();
    let counts: Vec<(String, usize)> = BENCH_FREE
        .iter()
        .enumerate()
        .map(|(c, &j)| {
            (
                names[j].name.to_string(),
                covered.iter().filter(|v| v[c]).count(),
            )
        })
        .collect();
    eprintln!("coverage of {n}: {counts:?}");
    for (name, count) in &counts {
        assert!(
            (44..=50).contains(count),
            "{name}: covered in {count} of {n} realisations"
        );
    }
}
