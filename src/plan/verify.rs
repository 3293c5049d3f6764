//! Monte-Carlo check of a prediction: simulate the runs so far and the planned
//! run at the current estimates with Gaussian noise of the channels' levels
//! (and prior means drawn about the truth with their standard deviations),
//! refit every replicate, and compare the spread of the estimates with the
//! predicted half-widths. Replicate `b` draws from its own ChaCha stream seeded
//! with `(seed, b)`, so results do not depend on the thread count.

use super::{Design, PlanContext, PlanError};
use crate::fit::dynamic::{fit_dynamic, predictions, DynamicOptions};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::collections::BTreeMap;

/// Predicted against realised half-width of one parameter.
#[derive(Debug, Clone, Serialize, PartialEq, schemars::JsonSchema)]
pub struct Agreement {
    /// Predicted 95% half-width (parameter unit).
    pub predicted: f64,
    /// Realised 95% half-width: the same t quantile times the standard
    /// deviation of the refitted estimates.
    pub realised: f64,
    /// predicted / realised.
    pub ratio: f64,
    /// 99% interval of the true ratio given the replicate count (the sample
    /// standard deviation of n normal estimates has sqrt(chi^2_(n-1) / (n-1))
    /// spread): a ratio of 1 outside it means the prediction is off.
    pub ratio_99: [f64; 2],
    /// Mean of the estimates minus the value simulated with (parameter unit).
    pub bias: f64,
}

/// Result of a Monte-Carlo check.
#[derive(Debug, Clone, Serialize, PartialEq, schemars::JsonSchema)]
pub struct Verification {
    /// Replicates simulated.
    pub replicates: usize,
    /// Replicates whose refit converged (only these count).
    pub converged: usize,
    /// Seed of the replicate streams.
    pub seed: u64,
    /// Per free parameter.
    pub parameters: BTreeMap<String, Agreement>,
}

/// Check the prediction for the runs so far plus `design` (none: the runs so
/// far alone) by `replicates` simulated refits.
pub fn verify(
    ctx: &PlanContext,
    design: Option<&Design>,
    replicates: usize,
    seed: u64,
    options: &DynamicOptions,
    budget: Option<&crate::budget::Budget>,
) -> Result<Verification, PlanError> {
    let mut setup = ctx.base.clone();
    let mut extra = None;
    let (mut samples, mut nuisance) = (0, 0);
    if let Some(d) = design {
        setup.runs.push(ctx.design_run(d, "planned")?);
        extra = Some(
            ctx.design_information(d)
                .map_err(|e| PlanError::BadRequest(format!("the design is infeasible: {e:?}")))?,
        );
        samples = d.times().len() * d.channels.len();
        nuisance = d.initial_free().iter().filter(|f| **f).count()
            + if ctx.base.offsets {
                d.channels.len()
            } else {
                0
            };
    }
    let predicted = ctx.predict(extra.as_ref());
    let t = ctx.t95(samples, nuisance);
    let truth =
        predictions(ctx.model, &setup, &ctx.tol).map_err(|e| PlanError::Information(e.reason))?;
    // Refits start at the values simulated with: no continuation needed.
    let refit_options = DynamicOptions {
        first_window_s: None,
        ..options.clone()
    }
    .within(budget);
    let replicate = |b: usize| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(b as u64 + 1);
        let mut data = setup.clone();
        for (ri, run) in data.runs.iter_mut().enumerate() {
            for (ci, ch) in run.channels.iter_mut().enumerate() {
                let noise = Normal::new(0.0, ch.sigma).expect("sigma is finite and positive");
                for (v, y) in ch.values.iter_mut().zip(&truth[ri][ci]) {
                    *v = y + noise.sample(&mut rng);
                }
            }
        }
        for prior in &mut data.priors {
            let spread = Normal::new(0.0, prior.sd).expect("prior sd is positive");
            prior.mean = setup.params[prior.param] + spread.sample(&mut rng);
        }
        let refit = fit_dynamic(ctx.model, &data, &refit_options).ok()?;
        refit
            .result
            .converged
            .then(|| setup.free.iter().map(|&j| refit.params[j]).collect())
    };
    let estimates: Vec<Option<Vec<f64>>> = match budget {
        Some(b) => b.par_map(
            &format!("the Monte-Carlo check ({replicates} refits)"),
            replicates,
            replicate,
        )?,
        None => (0..replicates).into_par_iter().map(replicate).collect(),
    };
    let ok: Vec<&Vec<f64>> = estimates.iter().flatten().collect();
    let n = ok.len();
    let mut parameters = BTreeMap::new();
    if n >= 3 {
        let chi = ChiSquared::new((n - 1) as f64).expect("n > 1");
        let lo = (chi.inverse_cdf(0.005) / (n - 1) as f64).sqrt();
        let hi = (chi.inverse_cdf(0.995) / (n - 1) as f64).sqrt();
        for (c, name) in ctx.names.iter().enumerate() {
            let v: Vec<f64> = ok.iter().map(|p| p[c]).collect();
            let mean = v.iter().sum::<f64>() / n as f64;
            let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
            let realised = t * sd;
            let pred = t * predicted.sd[c];
            let ratio = pred / realised;
            parameters.insert(
                name.clone(),
                Agreement {
                    predicted: pred,
                    realised,
                    ratio,
                    // realised = truth_sd * s, s ~ sqrt(chi2/(n-1)): the true ratio
                    // pred / truth_sd = ratio * s lies in [ratio lo, ratio hi].
                    ratio_99: [ratio * lo, ratio * hi],
                    bias: mean - ctx.values[c],
                },
            );
        }
    }
    Ok(Verification {
        replicates,
        converged: n,
        seed,
        parameters,
    })
}

/// The seconds one Monte-Carlo refit is expected to take. It fits the runs
/// so far and the planned run from the values simulated with, the whole
/// record at once: at least `fit_seconds` (the fit to the runs so far took
/// that), and at least what its size implies.
pub fn refit_seconds(ctx: &PlanContext<'_>, fit_seconds: f64) -> f64 {
    let (samples, variables) = ctx.base.runs.iter().fold((0, 0), |(s, v), r| {
        (s + r.time_s.len() * r.channels.len(), v + 4)
    });
    let runs_so_far = ctx.base.runs.len().max(1);
    fit_seconds.max(crate::budget::fit_seconds(
        samples + samples / runs_so_far,
        variables + 4 + ctx.base.free.len(),
        false,
    ))
}
