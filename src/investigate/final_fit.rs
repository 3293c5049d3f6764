//! After a split in time: the chosen model refitted on the whole recording.
//!
//! When a dataset holds one recording, the climb estimates on its first part
//! and validates on the rest (see [`super::split`]). That is what makes the
//! held-out verdict a prediction test, and the verdict stays the one of the
//! estimation-segment fit. But the segment's numbers waste the validating
//! part: select on held-out data, then estimate from all of it (the usual
//! practice of model selection with a validation set). So the reported
//! parameters of the chosen model come from one more fit of that model on the
//! whole recording, warm-started from the segment fit.
//!
//! A parameter the climb held on a bound (a short segment that did not
//! resolve it) is freed again here: the whole recording may resolve it, and
//! holding it would leave its correlated partners with intervals that are
//! conditional on a value the data never chose (an inertia held at 0 moves
//! into the centre-of-mass distance). If it returns to the bound, it is named
//! as held there, with the one-sided interval of its profile (the profile
//! ends on the bound and crosses the threshold on the other side); so is a
//! relaxation's parameter the climb left free that this fit puts on a bound.
//! The reported intervals are the profile ones (see [`profile_intervals`]).

use super::*;
use crate::data::Channel;

/// A parameter the whole-recording fit left on a bound of its range.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct OnBoundEstimate {
    /// Parameter.
    pub parameter: String,
    /// The bound it sits on (its value).
    pub bound: f64,
    /// Which bound.
    pub side: guards::BoundSide,
    /// The one-sided 95 % interval of its profile: `[bound, limit]` (or
    /// `[limit, bound]`); `None` for a side the profile left open.
    pub ci95_profile: Option<[Option<f64>; 2]>,
    /// Unit.
    pub unit: String,
}

/// The chosen model refitted on the whole recording(s) after a split in time.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct FinalFit {
    /// The chosen model (the climb's step whose held-out verdict stands).
    pub chosen: String,
    /// The model refitted: the chosen one with the parameters it held on a
    /// bound freed again.
    pub model: String,
    /// The whole recordings fitted (the runs that were split).
    pub runs: Vec<String>,
    /// Where the reported numbers come from, in words.
    pub basis: String,
    /// Parameters the climb held on a bound, freed in this fit.
    pub freed: Vec<String>,
    /// Freed parameters that returned to their bound.
    pub on_bound: Vec<OnBoundEstimate>,
    /// The fit (with its profiles).
    pub fit: FitSummary,
    /// The pull test as carried into this fit.
    pub calibration: Option<Calibration>,
    /// The dynamic estimates beside the static ones.
    pub static_beside_dynamic: Vec<StaticBesideDynamic>,
    /// What is wrong with this fit's estimates (a freed parameter back on its
    /// bound is listed in `on_bound` instead).
    pub objections: Vec<Objection>,
    /// Channels where the robust loss down-weighted too many samples; when
    /// any, `fit` is the plain least-squares refit.
    pub overreach: Vec<Overreach>,
}

/// What the final fit needs from the climb.
pub(super) struct Climbed<'a> {
    /// The dataset as recorded (before any split).
    pub recorded: &'a Dataset,
    /// The splits made.
    pub splits: &'a [TimeSplit],
    /// Seed values from the calibrations and decays.
    pub seeds: &'a [(String, f64)],
    /// Whether the camera marker's offset is fitted.
    pub fit_marker: bool,
    /// The runs the climb estimated on (refitted when nothing was split).
    pub estimation_runs: &'a [String],
}

impl<'a> Climbed<'a> {
    /// See the fields.
    pub fn new(
        recorded: &'a Dataset,
        splits: &'a [TimeSplit],
        seeds: &'a [(String, f64)],
        fit_marker: bool,
        estimation_runs: &'a [String],
    ) -> Self {
        Self {
            recorded,
            splits,
            seeds,
            fit_marker,
            estimation_runs,
        }
    }
}

/// The chosen model of `steps` refitted on the whole recordings, when the
/// climb split runs in time and chose a model, or on its estimation runs with
/// its bound-held parameters free when it holds any; `None` otherwise (or when the
/// refit fails, which a note then says: the segment's numbers are reported).
/// The chosen step's fit is marked as the estimation-segment fit.
pub(super) fn after_split(
    climbed: &Climbed<'_>,
    steps: &mut [ModelStep],
    opts: &InvestigateOptions,
    notes: &mut Vec<String>,
) -> Option<FinalFit> {
    let step = steps.iter_mut().rev().find(|s| s.adequate)?;
    // Without a split, a model that holds a parameter on a bound is refitted
    // with it free: the reported intervals of the others must not be
    // conditional on a value the data never chose.
    if climbed.splits.is_empty() && step.spec.held.is_empty() {
        return None;
    }
    match refit(climbed, step, opts) {
        Ok(f) => {
            let basis = if climbed.splits.is_empty() {
                format!(
                    "the fit the held-out verdict comes from, with {} held on a bound; the reported parameters come from its refit with them free ({})",
                    f.freed.join(", "),
                    f.model
                )
            } else {
                format!(
                    "estimation segment(s) {} only: the fit the held-out verdict comes from; the reported parameters come from the refit on the whole recording ({})",
                    step.fit.runs.join(", "),
                    f.model
                )
            };
            step.fit.provenance.options.insert("basis".into(), basis);
            if !f.on_bound.is_empty() {
                step.verdict.push_str(&format!(
                    "; refitted on the whole recording, {} returned to its bound and is held on it",
                    f.on_bound
                        .iter()
                        .map(|b| b.parameter.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
            Some(f)
        }
        Err(e) => {
            notes.push(format!(
                "{}: the refit on the whole recording failed ({e}); the estimation segment's fit is reported",
                step.spec.label()
            ));
            None
        }
    }
}

fn refit(
    climbed: &Climbed<'_>,
    step: &ModelStep,
    opts: &InvestigateOptions,
) -> Result<FinalFit, InvestigateError> {
    let ds = climbed.recorded;
    let spec = ModelSpec {
        held: vec![],
        ..step.spec.clone()
    };
    let freed: Vec<String> = step.spec.held.iter().map(|(n, _)| n.clone()).collect();
    let runs: Vec<String> = if climbed.splits.is_empty() {
        climbed.estimation_runs.to_vec()
    } else {
        climbed.splits.iter().map(|s| s.run.clone()).collect()
    };
    progress(
        opts,
        &format!("refit {} on the whole recording", spec.label()),
    );
    // Warm start from the segment fit; a freed parameter starts from the
    // model's own start value, not from the bound it was held on (a start on
    // a bound gives a bounded solver no gradient into the range).
    let values = start_values(Some(&step.fit), climbed.seeds);
    let latency = step.fit.latency.get(&Channel::Stretch).map(|p| p.value);
    let mut req = request(
        &spec,
        runs.clone(),
        values,
        None,
        None,
        climbed.fit_marker,
        opts,
    );
    for l in &mut req.latency {
        l.seconds = latency.unwrap_or(0.0);
    }
    let calibration = step.calibration.clone();
    let robust = fit_and_predict(ds, &req, calibration.as_ref())?;
    // The same guard as every step of the climb: a robust loss that
    // down-weights much of a channel hides a wrong model.
    let overreach = overreaching(&robust, opts.loss);
    let solved = if overreach.is_empty() {
        robust
    } else {
        plain_refit(
            ds,
            &spec,
            &robust,
            RefitOf {
                runs: &runs,
                calibration: calibration.as_ref(),
                fit_marker: climbed.fit_marker,
                precision: super::candidates::Precision::Converged,
            },
            opts,
        )?
    };
    let model = model_of(&spec);
    let mut fit = solved.summary.clone();
    let mut options = DynamicOptions::default();
    options.lm.loss = if overreach.is_empty() {
        opts.loss
    } else {
        RobustLoss::Squared
    };
    if let Some(p) = crate::fit::profile::profile_all(&model, &solved.fit, &options) {
        fit.attach_profiles(p);
    }
    let split_words: Vec<String> = climbed
        .splits
        .iter()
        .map(|s| {
            format!(
                "{} ({} samples; the climb estimated on its first {} and validated on the remaining {})",
                s.run,
                s.estimate_samples + s.validate_samples,
                s.estimate_samples,
                s.validate_samples
            )
        })
        .collect();
    let recordings = if split_words.is_empty() {
        format!("estimation run(s) {}", runs.join(", "))
    } else {
        format!("whole recording {}", split_words.join(", "))
    };
    let basis = format!(
        "refit of {} on the {recordings}, warm-started from the climb's fit{}{}; the adequacy verdict is the held-out one of the climb's fit",
        spec.label(),
        if freed.is_empty() {
            String::new()
        } else {
            format!(
                "; {} (held on a bound during the climb) freed again",
                freed.join(", ")
            )
        },
        if fit.profiles.is_some() {
            "; its 95 % intervals are profile intervals"
        } else {
            ""
        }
    );
    fit.provenance.options.insert("basis".into(), basis.clone());
    let mut on_bound = vec![];
    let mut objections = vec![];
    // A relaxation's parameter on its bound is what the climb holds there
    // (each candidate decides its holds again, so the chosen model may carry
    // one free that this longer fit puts on the bound): named as held, with
    // its one-sided interval. The design model's own k and Ft on a bound are
    // objections.
    let design = SpringPendulum::new(&[]);
    let holdable = |p: &str| freed.iter().any(|f| f == p) || design.param_index(p).is_none();
    for o in guards::fit_objections(&model, &fit, calibration.as_ref()) {
        match &o {
            Objection::OnBound {
                parameter,
                value,
                side,
            } if holdable(parameter) => on_bound.push(OnBoundEstimate {
                parameter: parameter.clone(),
                bound: *value,
                side: *side,
                ci95_profile: fit.parameters.get(parameter).and_then(|p| p.ci95_profile),
                unit: fit
                    .parameters
                    .get(parameter)
                    .map(|p| p.unit.clone())
                    .unwrap_or_default(),
            }),
            _ => objections.push(o),
        }
    }
    profile_intervals(&mut fit, &on_bound);
    Ok(FinalFit {
        chosen: step.spec.label(),
        model: spec.label(),
        runs,
        basis,
        freed,
        on_bound,
        static_beside_dynamic: calibration
            .as_ref()
            .map(|c| beside(c, &fit))
            .unwrap_or_default(),
        fit,
        calibration,
        objections,
        overreach,
    })
}

/// The reported 95 % intervals are the profile intervals wherever a profile
/// closes on both sides: a profile follows the model's nonlinearity and the
/// parameters' physical ranges (an inertia's interval never goes below 0),
/// where the Wald interval is a straight line at the estimate. With a
/// parameter on its bound the difference is more than a refinement: the
/// covariance holds it fixed there, so every Wald interval is conditional on
/// a value the data did not choose (a centre-of-mass distance absorbs an
/// inertia held at 0, and its Wald interval shrinks to a few per cent of the
/// honest width), while the profile refits every other parameter with the
/// bounded one moving within its range. The standard errors stay the Wald
/// ones; with a parameter on its bound a warning says they are conditional.
fn profile_intervals(fit: &mut FitSummary, on_bound: &[OnBoundEstimate]) {
    let mut replaced = vec![];
    for name in &fit.parameter_order {
        let Some(p) = fit.parameters.get_mut(name).filter(|p| p.is_free()) else {
            continue;
        };
        if let Some([Some(lo), Some(hi)]) = p.ci95_profile {
            p.ci95 = Some([lo, hi]);
            replaced.push(name.clone());
        }
    }
    if replaced.is_empty() {
        return;
    }
    if !on_bound.is_empty() {
        let bounded: Vec<&str> = on_bound.iter().map(|b| b.parameter.as_str()).collect();
        fit.warnings.push(format!(
            "{} on its bound: the standard errors are conditional on it; the 95 % intervals are the profile intervals, along which it moves within its range",
            bounded.join(", ")
        ));
    }
    fit.provenance.options.insert(
        "ci95".into(),
        format!("profile intervals ({})", replaced.join(", ")),
    );
}
