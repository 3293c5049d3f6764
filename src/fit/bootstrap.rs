//! Residual block bootstrap of a dynamic fit: percentile intervals that do not
//! lean on the linearisation behind the Jacobian standard errors.
//!
//! Each replicate adds moving blocks of the fitted residuals (blocks keep the
//! residuals' short-range correlation) to the fitted prediction and refits from
//! the optimum. Replicates run in parallel with rayon; replicate `b` draws from
//! its own ChaCha stream seeded with `(seed, b)`, so results are the same for
//! any thread count.

use super::dynamic::{fit_dynamic, predictions, DynamicFit, DynamicOptions, FitSetup};
use crate::model::Model;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;

/// Options of the bootstrap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BootstrapOptions {
    /// Replicates.
    pub replicates: usize,
    /// Seed of the replicate streams.
    pub seed: u64,
    /// Block length [samples].
    pub block: usize,
    /// Wall-clock budget of the replicates ([`crate::budget`]): refused when
    /// the first batch projects past it, stopped once it is spent. `None`:
    /// no limit.
    pub budget: Option<crate::budget::Budget>,
}

/// Why a bootstrap gave no intervals.
#[derive(Debug, Clone, thiserror::Error)]
pub enum BootstrapError {
    /// The solution could not be re-simulated for the resampled data.
    #[error("{}", .0.reason)]
    Eval(super::EvalFailure),
    /// The replicates would run, or ran, past the time budget.
    #[error(transparent)]
    OverBudget(#[from] crate::budget::OverBudget),
}

/// Bootstrap percentile interval of one parameter.
#[derive(Debug, Clone, Serialize, PartialEq, schemars::JsonSchema)]
pub struct BootstrapInterval {
    /// 2.5th percentile.
    pub lo: f64,
    /// 97.5th percentile.
    pub hi: f64,
    /// Standard deviation of the replicates.
    pub sd: f64,
}

/// Result of a bootstrap.
#[derive(Debug, Clone, Serialize, PartialEq, schemars::JsonSchema)]
pub struct BootstrapSummary {
    /// Replicates asked for.
    pub replicates: usize,
    /// Replicates whose refit converged (the others are left out and counted).
    pub converged: usize,
    /// Seed.
    pub seed: u64,
    /// Block length [samples].
    pub block: usize,
    /// Percentile interval per free physical parameter.
    pub intervals: BTreeMap<String, BootstrapInterval>,
}

/// Percentile of sorted data by linear interpolation (`q` in [0, 1]).
fn percentile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let i = pos.floor() as usize;
    let frac = pos - i as f64;
    if i + 1 < sorted.len() {
        sorted[i] * (1.0 - frac) + sorted[i + 1] * frac
    } else {
        sorted[i]
    }
}

/// Bootstrap a solved fit. `names` are the model's parameter names.
pub fn bootstrap(
    model: &dyn Model,
    setup: &FitSetup,
    fit: &DynamicFit,
    options: &DynamicOptions,
    boot: &BootstrapOptions,
) -> Result<BootstrapSummary, BootstrapError> {
    let fitted = predictions(model, &fit.solved, &options.tol).map_err(BootstrapError::Eval)?;
    let residuals: Vec<Vec<Vec<f64>>> = setup
        .runs
        .iter()
        .zip(&fitted)
        .map(|(run, pred)| {
            run.channels
                .iter()
                .zip(pred)
                .map(|(ch, p)| ch.values.iter().zip(p).map(|(y, yh)| y - yh).collect())
                .collect()
        })
        .collect();
    // Refits start at the optimum: no continuation needed.
    let refit_options = DynamicOptions {
        first_window_s: None,
        ..options.clone()
    }
    .within(boot.budget.as_ref());
    let base = fit.solved.clone();
    let block = boot.block.max(1);
    let replicate = |b: usize| {
        let mut rng = ChaCha8Rng::seed_from_u64(boot.seed);
        rng.set_stream(b as u64 + 1);
        let mut data = base.clone();
        for (ri, run) in data.runs.iter_mut().enumerate() {
            for (ci, ch) in run.channels.iter_mut().enumerate() {
                let e = &residuals[ri][ci];
                let n = e.len();
                let mut k = 0;
                while k < n {
                    let start = rng.gen_range(0..n.saturating_sub(block).max(1));
                    for j in 0..block.min(n - k) {
                        ch.values[k + j] = fitted[ri][ci][k + j] + e[(start + j).min(n - 1)];
                    }
                    k += block;
                }
            }
        }
        let refit = fit_dynamic(model, &data, &refit_options).ok()?;
        refit.result.converged.then_some(refit.params)
    };
    let replicates: Vec<Option<Vec<f64>>> = match &boot.budget {
        Some(budget) => budget.par_map(
            &format!("{} bootstrap refits", boot.replicates),
            boot.replicates,
            replicate,
        )?,
        None => (0..boot.replicates)
            .into_par_iter()
            .map(replicate)
            .collect(),
    };
    let ok: Vec<&Vec<f64>> = replicates.iter().flatten().collect();
    let specs = model.parameters();
    let mut intervals = BTreeMap::new();
    for &j in &setup.free {
        let mut v: Vec<f64> = ok.iter().map(|p| p[j]).collect();
        if v.len() < 2 {
            continue;
        }
        v.sort_by(f64::total_cmp);
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt();
        intervals.insert(
            specs[j].name.to_string(),
            BootstrapInterval {
                lo: percentile(&v, 0.025),
                hi: percentile(&v, 0.975),
                sd,
            },
        );
    }
    Ok(BootstrapSummary {
        replicates: boot.replicates,
        converged: ok.len(),
        seed: boot.seed,
        block,
        intervals,
    })
}
