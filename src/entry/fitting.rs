//! `springid fit` as one library call ([`fit`], [`fit_with`]): prepare,
//! pre-fit check, solve, summarise, profiles, bootstrap. The command line and
//! the Python package call this; what they show while it runs comes through
//! [`FitEvent`]s, so the post-processing exists once.

use super::CallError;
use crate::data::Channel;
use crate::data::Dataset;
use crate::fit::bootstrap::{bootstrap, BootstrapOptions};
use crate::fit::dynamic::predictions;
use crate::fit::identify::{prepare, solve, summarise, FitSummary, IdentifyRequest};
use crate::fit::prefit::PreFit;
use std::time::Instant;

/// The model's prediction of one recorded channel of a fitted run.
#[derive(Debug, Clone)]
pub struct ChannelPrediction {
    /// Channel name (`stretch_m`, `angle_rad`).
    pub channel: Channel,
    /// Recorded values (channel unit).
    pub measured: Vec<f64>,
    /// Model values at the same samples, offsets and latency applied as in the fit.
    pub predicted: Vec<f64>,
}

/// The model's prediction of a fitted run.
#[derive(Debug, Clone)]
pub struct RunPrediction {
    /// Run name.
    pub run: String,
    /// Sample times [s].
    pub time_s: Vec<f64>,
    /// One entry per recorded channel that was fitted.
    pub channels: Vec<ChannelPrediction>,
}

/// A finished fit: the document `springid fit` writes, and the model's
/// predictions of every fitted channel (for residual plots).
#[derive(Debug, Clone)]
pub struct FitOutcome {
    /// What `fits/<dataset>/<model>.json` holds.
    pub summary: FitSummary,
    /// Predictions at the solution; `None` (and a warning in the summary) when
    /// the solution could not be re-simulated, or when the caller asked for
    /// none ([`FitExtras::predictions`]).
    pub predictions: Option<Vec<RunPrediction>>,
    /// The fit's own verdict on the runs it fitted (made from the
    /// predictions; `None` without them).
    pub adequacy: Option<super::FitAdequacy>,
}

impl FitOutcome {
    /// The document `springid fit` writes: the summary and the verdict.
    pub fn document(&self) -> FitDocument {
        FitDocument {
            summary: self.summary.clone(),
            adequacy: self.adequacy.clone(),
        }
    }
}

/// The body of `springid fit`'s JSON (`kind: "fit"`): the summary's fields,
/// then `adequacy`, the fit's verdict on the runs it fitted (absent from the
/// per-model fits `investigate` writes, which its own verdicts judge).
#[derive(Debug, Clone, serde::Serialize, schemars::JsonSchema)]
pub struct FitDocument {
    /// What was fitted and what came out.
    #[serde(flatten)]
    pub summary: FitSummary,
    /// The fit's verdict on the runs it fitted.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adequacy: Option<super::FitAdequacy>,
}

/// A reduced chi-square below this with the noise given means the given noise
/// is far larger than the misfit: a chi-square with hundreds of degrees of
/// freedom falls this low with negligible probability.
pub const REDUCED_CHI_SQUARE_FLOOR: f64 = 0.1;

/// What a caller adds to a fit beyond [`IdentifyRequest`]: bounds narrower
/// than the model's (each with its source) and whether to profile.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct FitExtras {
    /// Bounds the fit respects on top of the model's and the bob's.
    pub limits: Vec<crate::fit::dynamic::ParamLimit>,
    /// Compute profile-likelihood intervals of a converged fit.
    pub profiles: bool,
    /// Refuse (before solving) a fit the pre-fit check finds without
    /// information, as the command line does (exit 1), instead of fitting it
    /// and saying so in the warnings.
    pub refuse_unidentifiable: bool,
    /// Re-simulate the solution for [`FitOutcome::predictions`] and the
    /// verdict [`FitOutcome::adequacy`] made from them.
    pub predictions: bool,
}

impl Default for FitExtras {
    fn default() -> Self {
        Self {
            limits: vec![],
            profiles: true,
            refuse_unidentifiable: false,
            predictions: true,
        }
    }
}

/// `springid fit` as one call: prepare, solve, summarise, and (with
/// `bootstrap`) percentile intervals, recorded in the provenance as the CLI does.
pub fn fit(
    ds: &Dataset,
    req: &IdentifyRequest,
    bootstrap_options: Option<&BootstrapOptions>,
) -> Result<FitOutcome, CallError> {
    fit_with(ds, req, bootstrap_options, &FitExtras::default())
}

/// What [`fit_observed`] reports while it runs, for a shell that shows
/// progress (the command line prints these to stderr).
#[derive(Debug)]
#[non_exhaustive]
pub enum FitEvent<'a> {
    /// The pre-fit identifiability check, before anything is solved (also
    /// when it makes the fit refuse).
    Prefit(&'a PreFit),
    /// The solve starts.
    Solving,
    /// The solve ended after `seconds` of wall clock.
    Solved {
        /// Wall-clock time of the solve [s].
        seconds: f64,
    },
    /// Profile-likelihood intervals start (a converged fit with profiles asked).
    Profiling,
    /// The profiles are done.
    Profiled {
        /// Parameters profiled.
        profiles: usize,
        /// Refits they took.
        refits: usize,
        /// Simulations they took.
        evaluations: usize,
        /// Wall-clock time [s].
        seconds: f64,
    },
    /// The bootstrap starts.
    Bootstrapping {
        /// Replicates asked for.
        replicates: usize,
    },
}

/// [`fit`] with bounds from the caller and profiles optional.
pub fn fit_with(
    ds: &Dataset,
    req: &IdentifyRequest,
    bootstrap_options: Option<&BootstrapOptions>,
    extras: &FitExtras,
) -> Result<FitOutcome, CallError> {
    fit_observed(ds, req, bootstrap_options, extras, &mut |_| {})
}

/// [`fit_with`] reporting its stages to `observe` as it goes.
pub fn fit_observed(
    ds: &Dataset,
    req: &IdentifyRequest,
    bootstrap_options: Option<&BootstrapOptions>,
    extras: &FitExtras,
    observe: &mut dyn FnMut(FitEvent<'_>),
) -> Result<FitOutcome, CallError> {
    let mut prepared = prepare(ds, req)?;
    prepared.setup.limits.extend(extras.limits.iter().cloned());
    // What the command line adds to a fit, in the same order: the pre-fit
    // identifiability sentences, then (for a converged fit) the profiles.
    let pre = crate::fit::prefit::prefit(&req.model, &prepared.setup, &req.options.tol);
    observe(FitEvent::Prefit(&pre));
    if extras.refuse_unidentifiable && !pre.identifiable() {
        return Err(CallError::NotIdentifiable(
            pre.sentences
                .first()
                .cloned()
                .unwrap_or_else(|| "not identifiable from these data".into()),
        ));
    }
    observe(FitEvent::Solving);
    let started = Instant::now();
    let fitted = solve(&req.model, &prepared, req)?;
    observe(FitEvent::Solved {
        seconds: started.elapsed().as_secs_f64(),
    });
    let mut summary = summarise(ds, req, &prepared, &fitted);
    if !req.noise.is_empty() && summary.reduced_chi_square < REDUCED_CHI_SQUARE_FLOOR {
        summary.warnings.push(format!(
            "reduced chi-square {:.3e} is far below 1 with the noise given by --noise: the residuals are much smaller than that noise (the --noise levels are too large, or the record carries no motion to misfit); the intervals do not describe these data",
            summary.reduced_chi_square
        ));
    }
    if !summary.converged {
        // An interval at a point that is not the optimum is no interval.
        for p in summary
            .parameters
            .values_mut()
            .chain(summary.latency.values_mut())
        {
            p.std_err = None;
            p.ci95 = None;
        }
        summary
            .warnings
            .push("no intervals are given: the fit did not converge".into());
    }
    summary.warnings.extend(
        pre.sentences
            .iter()
            .map(|s| format!("before fitting: {s}.")),
    );
    summary.prefit = Some(pre);
    if summary.converged {
        // Several bobs on one spring: each bob's k beside the joint one.
        summary.per_bob_k = crate::fit::identify::per_bob_k(ds, req, &summary);
        if let Some(check) = &summary.per_bob_k {
            for bob in check.bobs.iter().filter(|b| b.disagrees) {
                summary.warnings.push(format!(
                    "bob {}: its runs alone give k = {:.4} N/m against the joint {:.4} N/m (z = {:.2}): \
                     one spring has one k, so this bob's own terms (mass, geometry, marker) or its runs \
                     are in question",
                    bob.bob,
                    bob.k.as_ref().map_or(f64::NAN, |k| k.value),
                    check.joint.value,
                    bob.z.unwrap_or(f64::NAN)
                ));
            }
        }
    }
    if extras.profiles && summary.converged {
        observe(FitEvent::Profiling);
        let started = Instant::now();
        let mut options = req.options.clone();
        options.lm.loss = req.loss;
        if let Some(p) = crate::fit::profile::profile_all(&req.model, &fitted, &options) {
            observe(FitEvent::Profiled {
                profiles: p.profiles.len(),
                refits: p.refits,
                evaluations: p.evaluations,
                seconds: started.elapsed().as_secs_f64(),
            });
            summary.attach_profiles(p);
        }
    }
    let boot = bootstrap_options.filter(|b| b.replicates > 0);
    if boot.is_some() && !summary.converged {
        // Resampling around a point that is not the optimum measures nothing.
        summary
            .warnings
            .push("no bootstrap: the fit did not converge".into());
    }
    if let Some(boot) = boot.filter(|_| summary.converged) {
        observe(FitEvent::Bootstrapping {
            replicates: boot.replicates,
        });
        summary.bootstrap = Some(
            bootstrap(&req.model, &prepared.setup, &fitted, &req.options, boot).map_err(
                |e| match e {
                    crate::fit::bootstrap::BootstrapError::OverBudget(o) => {
                        CallError::OverBudget(o)
                    }
                    e => CallError::Bootstrap(e.to_string()),
                },
            )?,
        );
        summary.refresh_interval_warnings();
        summary.provenance.options.insert(
            "bootstrap".into(),
            format!("{} replicates, seed {}", boot.replicates, boot.seed),
        );
    }
    if !extras.predictions {
        return Ok(FitOutcome {
            summary,
            predictions: None,
            adequacy: None,
        });
    }
    let predictions = match predictions(&req.model, &fitted.solved, &req.options.tol) {
        Ok(pred) => Some(
            fitted
                .solved
                .runs
                .iter()
                .zip(pred)
                .map(|(run, channels)| RunPrediction {
                    run: run.name.clone(),
                    time_s: run.time_s.clone(),
                    channels: run
                        .channels
                        .iter()
                        .zip(channels)
                        .map(|(ch, predicted)| ChannelPrediction {
                            channel: ch.name,
                            measured: ch.values.clone(),
                            predicted,
                        })
                        .collect(),
                })
                .collect(),
        ),
        Err(e) => {
            summary.warnings.push(format!(
                "the solution could not be re-simulated for predictions: {}",
                e.reason
            ));
            None
        }
    };
    let adequacy = predictions
        .as_deref()
        .map(|p| super::judge_fit(&summary, p, req.loss));
    Ok(FitOutcome {
        summary,
        predictions,
        adequacy,
    })
}
