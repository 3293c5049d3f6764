//! The investigation loop timed on a dataset (`springid bench --investigate
//! <dataset>`): what `springid investigate` computes, the loop and then the
//! report, figures and resonance built in memory (only the disk writes are
//! left out), with how many fits the climb ran and how many of them started
//! from a neighbour in the hierarchy.

use crate::data::Dataset;
use crate::investigate::{investigate, ClimbWork, InvestigateError, InvestigateOptions};
use crate::signal::median;
use serde::Serialize;
use std::time::Instant;

/// The bar of issue 17 on `investigate datasets/craig-2017` [s].
pub const INVESTIGATE_BAR_S: f64 = 5.0;

/// The bar of issue 24: the whole investigation (both directions of the
/// search included) within this many single fits of the model it chose.
pub const SINGLE_FITS_BAR: f64 = 15.0;

/// Timings of the investigation of one dataset.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct InvestigateBench {
    /// Dataset name.
    pub dataset: String,
    /// Repeats behind the medians.
    pub repeats: usize,
    /// Median wall time of the loop (calibrations, decays, the climb) [s].
    pub loop_median_s: f64,
    /// Median wall time of the loop plus the outputs built in memory [s].
    pub median_s: f64,
    /// Fastest and slowest repeat of the loop plus outputs [s].
    pub range_s: [f64; 2],
    /// The bar on `median_s` [s].
    pub bar_s: f64,
    /// Whether the median meets the bar.
    pub meets_bar: bool,
    /// The model the climb chose.
    pub chosen: Option<String>,
    /// Steps of the climb.
    pub steps: usize,
    /// Fits the climb ran (of the last repeat; every repeat runs the same).
    pub work: ClimbWork,
    /// Integrator work of the loop ([`crate::sim::integrator_work`]: right-hand
    /// sides times components), the same on every repeat and on any machine
    /// load: the figure to compare versions by where wall times are noisy.
    pub integrator_work: u64,
    /// Median wall time of one fit of the chosen model from the physical
    /// seeds, judged on the held-out runs as the climb judges
    /// (`investigate::judge::held_out_verdict`, the groundwork included) [s].
    pub final_model_fit_s: Option<f64>,
    /// `median_s` in units of `final_model_fit_s`: the investigation's cost in
    /// single fits of its own answer, a ratio that machine load cancels from.
    pub single_fits: Option<f64>,
    /// The bar on `single_fits`.
    pub single_fits_bar: f64,
}

/// Investigate `ds` `repeats` times with the default options.
pub fn investigate_bench(
    ds: &Dataset,
    repeats: usize,
) -> Result<InvestigateBench, InvestigateError> {
    let repeats = repeats.max(1);
    let opts = InvestigateOptions::default();
    let (mut loop_t, mut total_t) = (vec![], vec![]);
    let mut last = None;
    let mut work = 0;
    let scratch = std::env::temp_dir();
    for _ in 0..repeats {
        let t0 = Instant::now();
        let w0 = crate::sim::integrator_work();
        let inv = investigate(ds, &opts)?;
        loop_t.push(t0.elapsed().as_secs_f64());
        work = crate::sim::integrator_work() - w0;
        // The outputs are built, never written: their paths only name files.
        crate::entry::investigation_output(
            ds,
            &inv,
            &scratch.join("fits"),
            &scratch.join("reports"),
            "bench",
        )
        .map_err(|e| crate::investigate::InvestigateFailure::Outputs(e.to_string()))?;
        total_t.push(t0.elapsed().as_secs_f64());
        last = Some(inv);
    }
    let inv = last.expect("at least one repeat");
    let median_s = median(&total_t);
    let final_model_fit_s = time_final_fit(ds, &inv, &opts, repeats);
    Ok(InvestigateBench {
        dataset: ds.name.clone(),
        repeats,
        loop_median_s: median(&loop_t),
        median_s,
        range_s: [
            total_t.iter().copied().fold(f64::INFINITY, f64::min),
            total_t.iter().copied().fold(0.0, f64::max),
        ],
        bar_s: INVESTIGATE_BAR_S,
        meets_bar: median_s <= INVESTIGATE_BAR_S,
        chosen: inv.chosen.clone(),
        steps: inv.steps.len(),
        work: inv.work,
        integrator_work: work,
        final_model_fit_s,
        single_fits: final_model_fit_s.map(|f| median_s / f),
        single_fits_bar: SINGLE_FITS_BAR,
    })
}

/// Median time of one judged fit of the chosen model (`None`: none chosen,
/// or its fit failed).
fn time_final_fit(
    ds: &Dataset,
    inv: &crate::investigate::Investigation,
    opts: &InvestigateOptions,
    repeats: usize,
) -> Option<f64> {
    let spec = &inv.chosen_step()?.spec;
    let mut times = vec![];
    for _ in 0..repeats {
        let t0 = Instant::now();
        crate::investigate::judge::held_out_verdict(ds, spec, &[], opts).ok()?;
        times.push(t0.elapsed().as_secs_f64());
    }
    Some(median(&times))
}
