//! The search of the hierarchy: one climb from a start model, judged at
//! every step by the same rule, run in both directions.
//!
//! **Forward** from the design model, taking at each step the relaxation the
//! one test of `select` takes (with swaps), until a model is adequate; then
//! the backward check of `backward` removes any term the test does not need.
//! **Backward** from the fullest model the dataset supports, fitted from the
//! physical seeds and judged; when adequate, the same backward check removes
//! its unneeded terms one at a time while the model stays adequate. A fit of
//! the full model first is cheap here (the hierarchy has eight switches) and
//! does not depend on the order in which the forward climb met the terms:
//! a stand-in taken early forward (air drag for pivot damping, a held inertia)
//! cannot send the backward direction into its basin.
//!
//! The two meet in [`two_way`]: the simplest adequate model of the two
//! (fewest estimated values, then the lower AIC), and the trail of the other
//! direction kept beside it, with a note where they disagree. The backward
//! direction runs when the forward one did not end at an adequate model
//! without objections: an adequate forward model has passed the backward
//! check of its every term already, and the fullest model's fit from the
//! seeds is the dearest of the search (it tripled the work on craig-2017,
//! where both directions agree).

use super::candidates::Precision;
use super::*;

/// What every climb of one investigation shares.
#[derive(Clone, Copy)]
pub(super) struct Setting<'a> {
    pub(super) ds: &'a Dataset,
    pub(super) opts: &'a InvestigateOptions,
    pub(super) estimation_runs: &'a Vec<String>,
    pub(super) validation_runs: &'a Vec<String>,
    pub(super) seed_values: &'a Vec<(String, f64)>,
    pub(super) fit_marker: bool,
    pub(super) calibration_of: &'a (dyn Fn(&ModelSpec) -> Option<Calibration> + Sync),
    pub(super) mu_g_l: Option<f64>,
}

/// What the climbs write as they go.
#[derive(Default)]
pub(super) struct Log {
    pub(super) notes: Vec<String>,
    pub(super) work: ClimbWork,
    pub(super) series: Vec<RunSeries>,
    pub(super) directions: Vec<Direction>,
}

/// One direction of the search, summarised.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct Direction {
    /// `forward` (from the design model) or `backward` (from the fullest).
    pub direction: &'static str,
    /// The models it judged, in order.
    pub models: Vec<String>,
    /// Its adequate model, if it reached one.
    pub chosen: Option<String>,
    /// Estimated values of that model.
    pub n_estimated: Option<usize>,
    /// AIC of that model.
    pub aic: Option<f64>,
    /// Whether the investigation reports this direction's trail.
    pub reported: bool,
}

fn summary(direction: &'static str, steps: &[ModelStep]) -> Direction {
    let chosen = chosen_step(steps);
    Direction {
        direction,
        models: steps.iter().map(|s| s.spec.label()).collect(),
        chosen: chosen.map(|s| s.spec.label()),
        n_estimated: chosen.map(|s| s.fit.n_estimated),
        aic: chosen.map(|s| s.fit.aic),
        reported: false,
    }
}

/// The fullest model the dataset supports: every relaxation it may try.
fn fullest(ds: &Dataset) -> ModelSpec {
    Relaxation::for_dataset(ds).into_iter().fold(
        ModelSpec {
            model: "design".into(),
            stretch_latency: false,
            held: vec![],
        },
        |s, r| with_relaxation(&s, r),
    )
}

/// Both directions; the trail of the one whose model is chosen.
pub(super) fn two_way(
    setting: &Setting<'_>,
    log: &mut Log,
) -> Result<Vec<ModelStep>, InvestigateError> {
    let design = ModelSpec {
        model: "design".into(),
        stretch_latency: false,
        held: vec![],
    };
    let forward = climb(setting, log, design, false)?;
    // The forward climb's adequate model, its every term backward-checked and
    // no estimate in question, is the answer the backward direction would
    // have to beat on simplicity; the fullest model's fit from the physical
    // seeds (the dearest fit of the search) is run when it is not there.
    if chosen_step(&forward).is_some_and(|s| s.objections.is_empty()) {
        let mut f = summary("forward", &forward);
        f.reported = true;
        log.directions = vec![f];
        return Ok(forward);
    }
    progress(
        setting.opts,
        "backward search from the fullest model (the forward climb reached no adequate model without objections)",
    );
    let backward = match climb(setting, log, fullest(setting.ds), true) {
        Ok(b) => b,
        Err(e) => {
            log.notes.push(format!(
                "the backward search from the fullest model failed ({e}); the forward climb is reported"
            ));
            vec![]
        }
    };
    let (f, b) = (summary("forward", &forward), summary("backward", &backward));
    let simpler = |x: &Direction, y: &Direction| match (x.n_estimated, y.n_estimated) {
        (Some(nx), Some(ny)) => {
            nx < ny
                || (nx == ny && x.aic.unwrap_or(f64::INFINITY) <= y.aic.unwrap_or(f64::INFINITY))
        }
        (Some(_), None) => true,
        (None, Some(_)) => false,
        (None, None) => true,
    };
    let take_forward = simpler(&f, &b);
    if f.chosen != b.chosen {
        log.notes.push(format!(
            "the two directions of the search disagree: forward from the design model {}, backward from the fullest model {}; the {} one is reported",
            f.chosen.as_deref().map_or("reached no adequate model".to_string(), |c| format!("chose {c}")),
            b.chosen.as_deref().map_or("reached no adequate model".to_string(), |c| format!("chose {c}")),
            if take_forward { "forward" } else { "backward" }
        ));
    }
    let mut dirs = vec![f, b];
    dirs[usize::from(!take_forward)].reported = true;
    log.directions = dirs;
    Ok(if take_forward { forward } else { backward })
}

/// One climb from `start`: judged, then relaxed (forward) or, once adequate,
/// reduced by the backward check. `from_full`: the start is the fullest
/// model, fitted to convergence from the physical seeds, and the climb only
/// removes terms.
fn climb(
    setting: &Setting<'_>,
    log: &mut Log,
    start: ModelSpec,
    from_full: bool,
) -> Result<Vec<ModelStep>, InvestigateError> {
    let Setting {
        ds,
        opts,
        estimation_runs,
        validation_runs,
        seed_values,
        fit_marker,
        calibration_of,
        mu_g_l,
    } = *setting;
    let mut steps: Vec<ModelStep> = vec![];
    let mut spec = start;
    let mut because: Vec<String> = vec![];
    let mut added: Option<String> = None;
    let mut removed: Option<String> = None;
    let mut current: Option<Solved> = None;
    // Stand-ins dropped from an inadequate model where the climb was stuck
    // (see below): never offered again, so the climb cannot cycle.
    let mut dropped: Vec<Relaxation> = vec![];
    let mut stuck_drop = false;
    // Fits of models the climb passes by need only rank them: they are solved
    // at `Precision::Ranking`. A model judged adequate on a ranking fit is
    // fitted to convergence and judged again (`converging`).
    let mut converging = from_full;
    loop {
        progress(opts, &format!("fit {}", spec.label()));
        let calibration = calibration_of(&spec);
        let precision = if converging {
            Precision::Converged
        } else {
            Precision::Ranking
        };
        let at_precision = |mut req: IdentifyRequest| {
            precision.apply(&mut req);
            req
        };
        // The fit the climb scores (with the configured loss).
        let scored = match current.take() {
            Some(s) => s,
            None => {
                log.work.fits += 1;
                fit_and_predict(
                    ds,
                    &at_precision(request(
                        &spec,
                        estimation_runs.clone(),
                        seed_values.clone(),
                        None,
                        None,
                        fit_marker,
                        opts,
                    )),
                    calibration.as_ref(),
                )?
            }
        };
        let (scoring_aic, scoring_bic) = (scored.summary.aic, scored.summary.bic);
        // A robust loss that down-weights much of a channel hides a wrong
        // model: the step is reported from a plain least-squares refit.
        let overreach = overreaching(&scored, opts.loss);
        let model = model_of(&spec);
        let remaining: Vec<Relaxation> = Relaxation::for_dataset(ds)
            .into_iter()
            .filter(|r| !has(&spec, *r) && !dropped.contains(r))
            .collect();
        let keep = opts.fit_best_candidates.unwrap_or(remaining.len());
        let ctx = candidates::Context {
            ds,
            estimation_runs,
            seed_values,
            fit_marker,
            opts,
            calibration_of: &calibration_of,
            spec: &spec,
            model: &model,
            scored: &scored,
        };
        let screens = keep < remaining.len();
        if !overreach.is_empty() {
            progress(
                opts,
                &format!("plain least-squares refit of {}", spec.label()),
            );
            log.work.fits += 1;
            log.work.warm_started += 1;
        }
        // The plain refit (when the robust loss overreaches), then the
        // held-out fits of the fit the step is judged on.
        let judged_fits = || {
            let plain = (!overreach.is_empty()).then(|| {
                plain_refit(
                    ds,
                    &spec,
                    &scored,
                    RefitOf {
                        runs: estimation_runs,
                        calibration: calibration.as_ref(),
                        fit_marker,
                        precision,
                    },
                    opts,
                )
            });
            let judged_fit = match &plain {
                Some(Ok(p)) => p,
                _ => &scored,
            };
            let validations =
                judge::fit_held_out(ds, &spec, judged_fit, validation_runs, precision, opts);
            (plain, validations)
        };
        // A model passed by on a ranking fit is all but never adequate: its
        // relaxations are screened beside those fits (the screening starts
        // from the scored fit, not from them), on the cores they leave idle,
        // and the screening is dropped if the model is adequate after all.
        let ((plain, validations), mut screened) = if screens && !converging {
            let (judged, order) =
                rayon::join(judged_fits, || candidates::screened_order(&ctx, &remaining));
            log.work.screening_fits += remaining.len();
            (judged, Some(order))
        } else {
            (judged_fits(), None)
        };
        let plain = match plain {
            Some(Err(e)) => {
                log.notes.push(format!(
                    "{}: the plain least-squares refit failed ({e}); the robust fit is reported",
                    spec.label()
                ));
                None
            }
            Some(Ok(p)) => Some(p),
            None => None,
        };
        let solved = plain.as_ref().unwrap_or(&scored);
        log.work.fits += validations.len();
        log.work.warm_started += validations.len();
        let judge::Judgement {
            runs,
            validation_fits,
            notes,
            objections,
            verdict: step_verdict,
        } = judge::judge(&spec, solved, validations, calibration.as_ref(), opts);
        log.notes.extend(notes);
        for fr in &solved.runs {
            keep_series(&mut log.series, &spec, fr, Role::Estimate);
        }
        for fr in &validation_fits {
            keep_series(&mut log.series, &spec, fr, Role::Validate);
        }
        let adequate = step_verdict.adequate;
        let verdict = step_verdict.sentence(&objections);
        if adequate && !converging {
            // Judged adequate on a ranking fit: fit it to convergence from
            // where it stopped, and judge that.
            converging = true;
            let mut req = request(
                &spec,
                estimation_runs.clone(),
                start_values(Some(&scored.summary), seed_values),
                None,
                None,
                fit_marker,
                opts,
            );
            req.options.first_window_s = None;
            log.work.fits += 1;
            log.work.warm_started += 1;
            current = Some(fit_and_predict_from(
                ds,
                &req,
                calibration.as_ref(),
                Some(&scored.fit.solved),
            )?);
            continue;
        }
        let symptoms = if adequate {
            vec![]
        } else {
            diagnose(&spec, solved, mu_g_l, &ds.bob)
        };

        // Score every remaining relaxation from this model: screen them all,
        // fit the most promising in full, choose by the one rule (`select`).
        let mut choice = None;
        if !adequate && !from_full {
            progress(
                opts,
                &format!("try {} relaxations of {}", remaining.len(), spec.label()),
            );
            let order: Vec<candidates::Screened> = if screens {
                screened.take().unwrap_or_else(|| {
                    log.work.screening_fits += remaining.len();
                    candidates::screened_order(&ctx, &remaining)
                })
            } else {
                remaining
                    .iter()
                    .map(|r| candidates::Screened::unscreened(*r))
                    .collect()
            };
            let from = Judged {
                model: &model,
                fit: &scored.summary,
                calibration: calibration.as_ref(),
            };
            let c = select::try_relaxations(&ctx, &order, keep, from, opts.selection_level);
            log.work.candidate_fits += c.fits;
            log.work.fits += c.fits;
            log.work.warm_started += c.fits;
            choice = Some(c);
        }
        let (candidates, accepted, refused_better) = match choice {
            Some(c) => {
                log.notes.extend(c.notes);
                (c.candidates, c.accepted, c.refused_better)
            }
            None => (vec![], None, vec![]),
        };
        // An adequate model's every term must be needed (`backward`).
        let (backward, unneeded) = if adequate {
            let (checks, u) = backward::check(&ctx, opts.selection_level);
            let refits = backward::STARTS_PER_REFIT
                * checks.iter().filter(|c| c.by == "likelihood-ratio").count();
            log.work.fits += refits;
            log.work.warm_started += refits;
            (checks, u)
        } else {
            (vec![], None)
        };
        let mut step_fit = solved.summary.clone();
        if adequate {
            // The chosen model's profile likelihoods, for the report.
            let mut options = DynamicOptions::default();
            options.lm.loss = plain.as_ref().map_or(opts.loss, |_| RobustLoss::Squared);
            if let Some(p) = crate::fit::profile::profile_all(&model, &solved.fit, &options) {
                step_fit.attach_profiles(p);
            }
        }
        steps.push(ModelStep {
            spec: spec.clone(),
            added: added.clone(),
            because: because.clone(),
            fit: step_fit,
            runs,
            adequate,
            verdict,
            diagnoses: symptoms.iter().map(Symptom::sentence).collect(),
            symptoms: symptoms.clone(),
            candidates,
            static_beside_dynamic: calibration
                .as_ref()
                .map(|c| beside(c, &solved.summary))
                .unwrap_or_default(),
            calibration,
            objections,
            overreach,
            scoring_aic,
            scoring_bic,
            removed: removed.take(),
            backward,
        });
        if let Some(u) = unneeded {
            because = vec![format!(
                "the backward check does not need \"{}\" ({}): without it the likelihood-ratio test gives p = {:.2} at the {} level; the model without it is judged",
                u.relaxation.assumption(),
                u.relaxation.name(),
                u.p_value,
                opts.selection_level
            )];
            added = None;
            removed = Some(u.relaxation.name().to_string());
            spec = u.spec;
            current = Some(u.solved);
            converging = true;
            continue;
        }
        if adequate || (steps.last().is_some_and(|s| s.removed.is_some()) && !stuck_drop) {
            // A model without an unneeded term that is not adequate: the
            // adequate one before it stays chosen (adequacy before parsimony).
            break;
        }
        stuck_drop = false;
        match accepted {
            Some(a) => {
                because = reasons_for(&a, &symptoms, &spec, steps.last(), refused_better);
                added = Some(a.relaxation.name().to_string());
                spec = a.spec;
                current = Some(a.solved);
                converging = false;
            }
            None if from_full => break,
            None => {
                log.notes.extend(
                    refused_better
                        .iter()
                        .map(|w| format!("{}: {w}", spec.label())),
                );
                // Stuck at an inadequate model: a term the data do not need
                // by the same test is a stand-in taken before the term that
                // explains the data (air drag for the pivot's damping); the
                // climb goes on from the model without it.
                let (checks, u) = backward::check(&ctx, opts.selection_level);
                let refits = backward::STARTS_PER_REFIT
                    * checks.iter().filter(|c| c.by == "likelihood-ratio").count();
                log.work.fits += refits;
                log.work.warm_started += refits;
                if let Some(u) = u {
                    because = vec![format!(
                        "no relaxation of {} passes, and it does not need \"{}\" ({}): without it the likelihood-ratio test gives p = {:.2} at the {} level, a stand-in; the climb goes on without it",
                        spec.label(),
                        u.relaxation.assumption(),
                        u.relaxation.name(),
                        u.p_value,
                        opts.selection_level
                    )];
                    log.notes.push(because[0].clone());
                    dropped.push(u.relaxation);
                    added = None;
                    removed = Some(u.relaxation.name().to_string());
                    spec = u.spec;
                    current = Some(u.solved);
                    converging = false;
                    stuck_drop = true;
                    continue;
                }
                log.notes.push(format!(
                    "no relaxation of {} passes the likelihood-ratio test at the {} level without objections: the climb stops",
                    spec.label(),
                    opts.selection_level
                ));
                break;
            }
        }
    }

    Ok(steps)
}

/// Keep a run's measured series (once) and `spec`'s prediction of it.
fn keep_series(series: &mut Vec<RunSeries>, spec: &ModelSpec, fr: &FittedRun, role: Role) {
    let entry = match series.iter().position(|s| s.run == fr.name) {
        Some(i) => &mut series[i],
        None => {
            series.push(RunSeries {
                run: fr.name.clone(),
                role,
                time_s: fr.time_s.clone(),
                channels: fr
                    .channels
                    .iter()
                    .map(|c| SeriesChannel {
                        name: c.name,
                        measured: c.measured.clone(),
                        predicted: BTreeMap::new(),
                    })
                    .collect(),
            });
            series.last_mut().expect("just pushed")
        }
    };
    for c in &fr.channels {
        if let Some(sc) = entry.channels.iter_mut().find(|sc| sc.name == c.name) {
            sc.predicted.insert(spec.label(), c.predicted.clone());
        }
    }
}

/// Why the climb takes a relaxation: the symptoms it answers, its test, the
/// parameters held on a bound, the stand-ins it replaces, the refused ones.
fn reasons_for(
    a: &select::Accepted,
    symptoms: &[Symptom],
    spec: &ModelSpec,
    step: Option<&ModelStep>,
    refused_better: Vec<String>,
) -> Vec<String> {
    let r = a.relaxation;
    let mut why: Vec<String> = symptoms
        .iter()
        .filter(|d| r.answers(d))
        .map(Symptom::sentence)
        .collect();
    let tried = step.map_or(&[][..], |s| &s.candidates[..]);
    let fitted = tried.iter().filter(|c| c.fitted).count();
    why.push(format!(
        "relaxing \"{}\" ({}) lowers the objective by {:.1} with {} more parameter(s) (likelihood-ratio p = {:.1e}{}), the lowest AIC of the {} relaxations tried{}",
        r.assumption(),
        r.adds(),
        a.test.gain,
        a.test.dof,
        a.test.p_value,
        if a.test.scale > 1.0 {
            format!(", the gain scaled by the reduced chi-square {:.2}", a.test.scale)
        } else {
            String::new()
        },
        tried.len(),
        if fitted < tried.len() {
            format!(" (the {fitted} that screened best fitted in full)")
        } else {
            String::new()
        },
    ));
    for d in &a.swapped_out {
        why.push(format!(
            "it replaces \"{}\": with it added, that term's parameters run to where its effect is off",
            d.name()
        ));
    }
    for (name, value) in a.spec.held.iter().filter(|h| !spec.held.contains(h)) {
        why.push(format!(
            "{name} ran onto its bound {value} when fitted: the data do not resolve it, so it is held there"
        ));
    }
    why.extend(refused_better);
    why
}
