//! Where the camera marker sits on a bob hung by its hook, and what the film
//! then tells about the bob's start on the hook: the hinged fit of `springid
//! bench` for noise realisations 2017-2021, with the marker on the bob's
//! centre (4 cm from the hook, hook-rig's place) and on its lower edge (8 cm,
//! the benchmark's), each fit's `phi0` and `phi'0` with their standard errors.
//!
//! ```sh
//! cargo run --release --example hinge_marker
//! ```

use springid::bench::hinge::{hinged_camera_run_at, hinged_setup_at, HINGE_MODEL};
use springid::fit::dynamic::{fit_dynamic, DynamicOptions};
use springid::model::SpringPendulum;

fn main() {
    let model = SpringPendulum::from_name(HINGE_MODEL).expect("a known model");
    let options = DynamicOptions::default();
    println!("truth: phi0 = 0.4 rad, phi'0 = 0 rad/s");
    for (place, marker_m) in [("centre", 0.04), ("lower edge", 0.08)] {
        println!("marker on the bob's {place}, {marker_m} m from the hook:");
        for seed in 2017..2022 {
            let run = hinged_camera_run_at(seed, marker_m).expect("the run integrates");
            let setup = hinged_setup_at(run, marker_m);
            let t0 = std::time::Instant::now();
            let fit = fit_dynamic(&model, &setup, &options).expect("the fit starts");
            let ms = t0.elapsed().as_secs_f64() * 1e3;
            let se = fit
                .result
                .uncertainty
                .as_ref()
                .map(|u| u.standard_errors.clone())
                .unwrap_or_default();
            let shown = |v: Option<&Option<f64>>| match v {
                Some(Some(s)) => format!("{s:.4}"),
                _ => "none".to_string(),
            };
            let n = se.len();
            let x0 = &fit.initial_states[0];
            println!(
                "  seed {seed}: phi0 {:.3} +- {} rad, phi'0 {:.3} +- {} rad/s; {} iterations, {ms:.0} ms, {}",
                x0[4],
                shown(se.get(n.wrapping_sub(2))),
                x0[5],
                shown(se.get(n.wrapping_sub(1))),
                fit.total_iterations,
                fit.result.termination
            );
        }
    }
}
