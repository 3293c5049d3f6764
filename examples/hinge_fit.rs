//! The hinged-bob fit of `springid bench` on its own, for profiling:
//! one timed fit with its iteration and evaluation counts.
//!
//! ```sh
//! cargo run --release --example hinge_fit
//! ```

use springid::bench::hinge::{hinged_fit_bench, HINGE_TRUTH};
use springid::fit::dynamic::DynamicOptions;

fn main() {
    let repeats = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let t0 = std::time::Instant::now();
    let (_, fit) = hinged_fit_bench(repeats, 2017, &DynamicOptions::default())
        .expect("the benchmark run integrates");
    println!(
        "{repeats} fit(s) in {:.2} s; iterations {}, evaluations {}, stages {}",
        t0.elapsed().as_secs_f64(),
        fit.total_iterations,
        fit.total_evaluations,
        fit.stages.len()
    );
    println!(
        "termination {:?}, cost {:.6}",
        fit.result.termination, fit.result.cost
    );
    for s in &fit.stages {
        println!(
            "stage window {:>6.1} s: {} iterations, {} evaluations, chi2/dof {:.4}, {:?}",
            s.window_s, s.iterations, s.evaluations, s.reduced_chi_square, s.termination
        );
    }
    for (p, t) in fit.params.iter().zip(HINGE_TRUTH) {
        println!("{p:.9e}  (truth {t:e})");
    }
}
