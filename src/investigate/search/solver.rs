//! One climb of the search as a solver: a [`Climb`] state whose
//! [`Climb::next_step`] fits and judges the model it stands at and returns
//! the [`Step`] that follows, and [`climb`], the loop that takes the steps
//! until one ends the climb with a typed [`ClimbEnd`].
//!
//! Every step fits the model (or takes the fit the step before made), judges
//! it on the held-out runs, and then:
//! - judged adequate on a ranking fit: [`Step::Converge`], the same model
//!   fitted to convergence and judged again;
//! - adequate, with a term the backward check does not need: [`Step::Reduce`];
//! - not adequate: [`Step::Accept`], the relaxation the one test of `select`
//!   takes; when none passes, [`Step::DropStandIn`], a term the data do not
//!   need dropped (a stand-in taken before the term that explains the data);
//!   when every term is needed, [`Step::Restart`] (the same model refitted
//!   from the physical seeds, when that ends lower) or [`Step::Swap`] (a term
//!   exchanged for one still to try; `swaps`);
//! - else [`Step::Stop`].

use super::super::candidates::Precision;
use super::super::*;
use super::{Log, Setting};
use judge::Judgement;

/// What ended a climb.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum ClimbEnd {
    /// The last model judged is adequate and needs its every term.
    Adequate,
    /// The model the backward check reduced an adequate one to is not
    /// adequate: the adequate one before it stays chosen (adequacy before
    /// parsimony).
    ReducedPastAdequate,
    /// No adequate model: the fullest model is not adequate, and a climb
    /// from it only removes terms.
    FullestInadequate,
    /// No adequate model: no relaxation passes the test without objections,
    /// and no term of the model is a stand-in to drop.
    Stuck,
}

/// What the climb does after judging the model it stands at.
pub(super) enum Step {
    /// Judged adequate on a ranking fit: its fit to convergence (from where
    /// the ranking fit stopped), to be judged next.
    Converge(Solved),
    /// The relaxation the one test takes, and why.
    Accept {
        accepted: select::Accepted,
        because: Vec<String>,
    },
    /// A term the adequate model does not need (the backward check), removed.
    Reduce {
        unneeded: backward::Unneeded,
        because: String,
    },
    /// Stuck at an inadequate model: a term the data do not need by the same
    /// test, dropped and never offered again (so the climb cannot cycle).
    DropStandIn {
        unneeded: backward::Unneeded,
        because: String,
    },
    /// Stuck: the same model refitted from the physical seeds ended lower
    /// (its solution was a compromise carried from a model without the terms
    /// it has now); the climb goes on from that fit.
    Restart { solved: Solved, because: String },
    /// Stuck, with no stand-in to drop: a term exchanged for a relaxation
    /// still to try (see `swaps`), the term never offered again.
    Swap {
        swap: super::swaps::Swap,
        because: String,
    },
    /// The climb ends.
    Stop(ClimbEnd),
}

/// Where one climb stands between two steps.
pub(super) struct Climb<'s, 'a> {
    setting: &'s Setting<'a>,
    /// The start is the fullest model, fitted to convergence from the
    /// physical seeds, and the climb only removes terms.
    from_full: bool,
    /// The models judged so far.
    steps: Vec<ModelStep>,
    /// The model the next step judges, how it was reached, and why.
    spec: ModelSpec,
    because: Vec<String>,
    added: Option<String>,
    removed: Option<String>,
    /// Its fit, when the step that reached it made one.
    current: Option<Solved>,
    /// Stand-ins dropped from an inadequate model where the climb was stuck:
    /// never offered again, so the climb cannot cycle.
    dropped: Vec<Relaxation>,
    /// The last step dropped a stand-in.
    stuck_drop: bool,
    /// Models refitted from the physical seeds where the climb was stuck
    /// (once each).
    restarted: Vec<String>,
    /// Fits of models the climb passes by need only rank them: they are
    /// solved at `Precision::Ranking`. A model judged adequate on a ranking
    /// fit is fitted to convergence and judged again (`converging`).
    converging: bool,
}

/// The fit one step scores, with what its candidates share.
struct Fitted {
    calibration: Option<Calibration>,
    precision: Precision,
    /// The fit the climb scores (with the configured loss).
    scored: Solved,
    /// Channels where a robust loss down-weights much of the data: such a
    /// loss hides a wrong model, so the step is judged on a plain
    /// least-squares refit.
    overreach: Vec<Overreach>,
    model: SpringPendulum,
    /// The relaxations still to try from this model.
    remaining: Vec<Relaxation>,
    /// How many of them are fitted in full.
    keep: usize,
}

impl Fitted {
    /// Fewer are fitted in full than remain: the rest are screened first.
    fn screens(&self) -> bool {
        self.keep < self.remaining.len()
    }
}

/// The judgement of one step's fit.
struct Assessed {
    /// The plain least-squares refit the step is judged on, when the robust
    /// loss overreached (else the scored fit is judged).
    plain: Option<Solved>,
    judgement: Judgement,
    /// The relaxations screened beside the held-out fits, when they were.
    screened: Option<Vec<candidates::Screened>>,
}

/// What the step recorded leaves to decide the next one.
struct Onward {
    adequate: bool,
    symptoms: Vec<Symptom>,
    accepted: Option<select::Accepted>,
    refused_better: Vec<String>,
    unneeded: Option<backward::Unneeded>,
}

/// One climb from `start`: its steps, taken until one ends it.
pub(super) fn climb(
    setting: &Setting<'_>,
    log: &mut Log,
    start: ModelSpec,
    from_full: bool,
) -> Result<Vec<ModelStep>, InvestigateError> {
    let mut climb = Climb::new(setting, start, from_full);
    loop {
        let step = climb.next_step(log)?;
        if let Some(end) = climb.take(step) {
            return Ok(climb.finish(end, log));
        }
    }
}

impl<'s, 'a> Climb<'s, 'a> {
    fn new(setting: &'s Setting<'a>, start: ModelSpec, from_full: bool) -> Self {
        Climb {
            setting,
            from_full,
            steps: vec![],
            spec: start,
            because: vec![],
            added: None,
            removed: None,
            current: None,
            dropped: vec![],
            stuck_drop: false,
            restarted: vec![],
            converging: from_full,
        }
    }

    /// Fit and judge the current model, record it (unless it is to be
    /// fitted to convergence first) and say what follows.
    fn next_step(&mut self, log: &mut Log) -> Result<Step, InvestigateError> {
        if let Some(b) = &self.setting.opts.budget {
            b.spent("the investigation's climb", self.steps.len())?;
        }
        let fitted = self.fit(log)?;
        let assessed = self.assess(&fitted, log);
        if assessed.judgement.verdict.adequate && !self.converging {
            return Ok(Step::Converge(self.converge(&fitted, log)?));
        }
        let onward = self.record(&fitted, assessed, log);
        Ok(self.decide(&fitted, onward, log))
    }

    /// Move to where `step` leads; the end when it ends the climb.
    fn take(&mut self, step: Step) -> Option<ClimbEnd> {
        match step {
            Step::Converge(solved) => {
                self.current = Some(solved);
                self.converging = true;
            }
            Step::Reduce { unneeded, because } => {
                self.because = vec![because];
                self.added = None;
                self.removed = Some(unneeded.relaxation.name().to_string());
                self.spec = unneeded.spec;
                self.current = Some(unneeded.solved);
                self.converging = true;
            }
            Step::Accept { accepted, because } => {
                self.because = because;
                self.added = Some(accepted.relaxation.name().to_string());
                self.spec = accepted.spec;
                self.current = Some(accepted.solved);
                self.converging = false;
                self.stuck_drop = false;
            }
            Step::DropStandIn { unneeded, because } => {
                self.because = vec![because];
                self.dropped.push(unneeded.relaxation);
                self.added = None;
                self.removed = Some(unneeded.relaxation.name().to_string());
                self.spec = unneeded.spec;
                self.current = Some(unneeded.solved);
                self.converging = false;
                self.stuck_drop = true;
            }
            Step::Restart { solved, because } => {
                self.restarted.push(self.spec.label());
                self.because = vec![because];
                self.added = None;
                self.removed = None;
                self.current = Some(solved);
                self.converging = false;
            }
            Step::Swap { swap, because } => {
                self.because = vec![because];
                self.dropped.push(swap.out);
                self.added = Some(swap.into.name().to_string());
                self.removed = Some(swap.out.name().to_string());
                self.spec = swap.spec;
                self.current = Some(swap.solved);
                self.converging = false;
                self.stuck_drop = true;
            }
            Step::Stop(end) => return Some(end),
        }
        None
    }

    /// The steps of the ended climb.
    fn finish(self, end: ClimbEnd, log: &mut Log) -> Vec<ModelStep> {
        match end {
            ClimbEnd::Stuck => log.notes.push(format!(
                "no relaxation of {} passes the likelihood-ratio test at the {} level without objections: the climb stops",
                self.spec.label(),
                self.setting.opts.selection_level
            )),
            ClimbEnd::Adequate | ClimbEnd::ReducedPastAdequate | ClimbEnd::FullestInadequate => {}
        }
        self.steps
    }

    /// What the candidates of the current model share.
    fn context<'x>(&'x self, fitted: &'x Fitted) -> candidates::Context<'x> {
        let s = self.setting;
        candidates::Context {
            ds: s.ds,
            estimation_runs: s.estimation_runs,
            seed_values: s.seed_values,
            fit_marker: s.fit_marker,
            opts: s.opts,
            calibration_of: s.calibration_of,
            spec: &self.spec,
            model: &fitted.model,
            scored: &fitted.scored,
        }
    }

    /// The current model's scored fit: the one the step before made, else a
    /// fit at the climb's precision.
    fn fit(&mut self, log: &mut Log) -> Result<Fitted, InvestigateError> {
        let Setting {
            ds,
            opts,
            estimation_runs,
            seed_values,
            fit_marker,
            calibration_of,
            ..
        } = *self.setting;
        let spec = &self.spec;
        progress(opts, &format!("fit {}", spec.label()));
        let calibration = calibration_of(spec);
        let precision = if self.converging {
            Precision::Converged
        } else {
            Precision::Ranking
        };
        let scored = match self.current.take() {
            Some(s) => s,
            None => {
                log.work.fits += 1;
                let mut req = request(
                    spec,
                    estimation_runs.clone(),
                    seed_values.clone(),
                    None,
                    None,
                    fit_marker,
                    opts,
                );
                precision.apply(&mut req);
                fit_and_predict(ds, &req, calibration.as_ref())?
            }
        };
        let overreach = overreaching(&scored, opts.loss);
        let remaining: Vec<Relaxation> = Relaxation::for_dataset(ds)
            .into_iter()
            .filter(|r| !has(spec, *r) && !self.dropped.contains(r))
            .collect();
        let keep = opts.fit_best_candidates.unwrap_or(remaining.len());
        if !overreach.is_empty() {
            progress(
                opts,
                &format!("plain least-squares refit of {}", spec.label()),
            );
            log.work.fits += 1;
            log.work.warm_started += 1;
        }
        Ok(Fitted {
            calibration,
            precision,
            scored,
            overreach,
            model: model_of(spec),
            remaining,
            keep,
        })
    }

    /// The plain refit (when the robust loss overreaches), the held-out fits
    /// of the fit the step is judged on, and the judgement.
    fn assess(&self, fitted: &Fitted, log: &mut Log) -> Assessed {
        let Setting {
            ds,
            opts,
            estimation_runs,
            validation_runs,
            fit_marker,
            ..
        } = *self.setting;
        let spec = &self.spec;
        let judged_fits = || {
            let plain = (!fitted.overreach.is_empty()).then(|| {
                plain_refit(
                    ds,
                    spec,
                    &fitted.scored,
                    RefitOf {
                        runs: estimation_runs,
                        calibration: fitted.calibration.as_ref(),
                        fit_marker,
                        precision: fitted.precision,
                    },
                    opts,
                )
            });
            let judged_fit = match &plain {
                Some(Ok(p)) => p,
                _ => &fitted.scored,
            };
            let validations = judge::fit_held_out(
                ds,
                spec,
                judged_fit,
                validation_runs,
                fitted.precision,
                opts,
            );
            (plain, validations)
        };
        // A model passed by on a ranking fit is all but never adequate: its
        // relaxations are screened beside those fits (the screening starts
        // from the scored fit, not from them), on the cores they leave idle,
        // and the screening is dropped if the model is adequate after all.
        let ((plain, validations), screened) = if fitted.screens() && !self.converging {
            let ctx = self.context(fitted);
            let (judged, order) = rayon::join(judged_fits, || {
                candidates::screened_order(&ctx, &fitted.remaining)
            });
            log.work.screening_fits += fitted.remaining.len();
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
        let solved = plain.as_ref().unwrap_or(&fitted.scored);
        log.work.fits += validations.len();
        log.work.warm_started += validations.len();
        let mut judgement =
            judge::judge(spec, solved, validations, fitted.calibration.as_ref(), opts);
        log.notes.append(&mut judgement.notes);
        for fr in &solved.runs {
            keep_series(&mut log.series, spec, fr, Role::Estimate);
        }
        for fr in &judgement.validation_fits {
            keep_series(&mut log.series, spec, fr, Role::Validate);
        }
        Assessed {
            plain,
            judgement,
            screened,
        }
    }

    /// Judged adequate on a ranking fit: fit it to convergence from where it
    /// stopped.
    fn converge(&self, fitted: &Fitted, log: &mut Log) -> Result<Solved, InvestigateError> {
        let s = self.setting;
        let mut req = request(
            &self.spec,
            s.estimation_runs.clone(),
            start_values(Some(&fitted.scored.summary), s.seed_values),
            None,
            None,
            s.fit_marker,
            s.opts,
        );
        req.options.first_window_s = None;
        log.work.fits += 1;
        log.work.warm_started += 1;
        fit_and_predict_from(
            s.ds,
            &req,
            fitted.calibration.as_ref(),
            Some(&fitted.scored.fit.solved),
        )
    }

    /// The judged model as a step of the trail: its diagnosis and, when not
    /// adequate, its relaxations tried; when adequate, its backward check
    /// and profile likelihoods.
    fn record(&mut self, fitted: &Fitted, assessed: Assessed, log: &mut Log) -> Onward {
        let Assessed {
            plain,
            judgement,
            screened,
        } = assessed;
        let Judgement {
            runs,
            objections,
            verdict: step_verdict,
            ..
        } = judgement;
        let solved = plain.as_ref().unwrap_or(&fitted.scored);
        let adequate = step_verdict.adequate;
        let verdict = step_verdict.sentence(&objections);
        let symptoms = if adequate {
            vec![]
        } else {
            diagnose(
                &self.spec,
                solved,
                self.setting.mu_g_l,
                &self.setting.ds.bob,
            )
        };
        let choice = (!adequate && !self.from_full).then(|| self.relax(fitted, screened, log));
        let (candidates, accepted, refused_better) = match choice {
            Some(c) => {
                log.notes.extend(c.notes);
                (c.candidates, c.accepted, c.refused_better)
            }
            None => (vec![], None, vec![]),
        };
        // An adequate model's every term must be needed (`backward`).
        let (backward, unneeded) = if adequate {
            self.backward_check(fitted, log)
        } else {
            (vec![], None)
        };
        let mut step_fit = solved.summary.clone();
        if adequate {
            // The chosen model's profile likelihoods, for the report.
            let mut options = DynamicOptions::default();
            options.lm.loss = plain
                .as_ref()
                .map_or(self.setting.opts.loss, |_| RobustLoss::Squared);
            if let Some(p) = crate::fit::profile::profile_all(&fitted.model, &solved.fit, &options)
            {
                step_fit.attach_profiles(p);
            }
        }
        let calibration = fitted.calibration.clone();
        self.steps.push(ModelStep {
            spec: self.spec.clone(),
            added: self.added.clone(),
            because: self.because.clone(),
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
            overreach: fitted.overreach.clone(),
            scoring_aic: fitted.scored.summary.aic,
            scoring_bic: fitted.scored.summary.bic,
            removed: self.removed.take(),
            backward,
        });
        Onward {
            adequate,
            symptoms,
            accepted,
            refused_better,
            unneeded,
        }
    }

    /// Score every remaining relaxation from this model: screen them all,
    /// fit the most promising in full, choose by the one rule (`select`).
    fn relax(
        &self,
        fitted: &Fitted,
        screened: Option<Vec<candidates::Screened>>,
        log: &mut Log,
    ) -> select::StepChoice {
        let opts = self.setting.opts;
        let ctx = self.context(fitted);
        let remaining = &fitted.remaining;
        progress(
            opts,
            &format!(
                "try {} relaxations of {}",
                remaining.len(),
                self.spec.label()
            ),
        );
        let order: Vec<candidates::Screened> = if fitted.screens() {
            screened.unwrap_or_else(|| {
                log.work.screening_fits += remaining.len();
                candidates::screened_order(&ctx, remaining)
            })
        } else {
            remaining
                .iter()
                .map(|r| candidates::Screened::unscreened(*r))
                .collect()
        };
        let from = Judged {
            model: &fitted.model,
            fit: &fitted.scored.summary,
            calibration: fitted.calibration.as_ref(),
        };
        let c = select::try_relaxations(&ctx, &order, fitted.keep, from, opts.selection_level);
        log.work.candidate_fits += c.fits;
        log.work.fits += c.fits;
        log.work.warm_started += c.fits;
        c
    }

    /// The backward check of the current model, its refits counted.
    fn backward_check(
        &self,
        fitted: &Fitted,
        log: &mut Log,
    ) -> (Vec<backward::BackwardCheck>, Option<backward::Unneeded>) {
        let (checks, unneeded) =
            backward::check(&self.context(fitted), self.setting.opts.selection_level);
        let refits = backward::STARTS_PER_REFIT
            * checks.iter().filter(|c| c.by == "likelihood-ratio").count();
        log.work.fits += refits;
        log.work.warm_started += refits;
        (checks, unneeded)
    }

    /// The step after the one just recorded.
    fn decide(&self, fitted: &Fitted, onward: Onward, log: &mut Log) -> Step {
        let level = self.setting.opts.selection_level;
        if let Some(u) = onward.unneeded {
            let because = format!(
                "the backward check does not need \"{}\" ({}): without it the likelihood-ratio test gives p = {:.2} at the {} level; the model without it is judged",
                u.relaxation.assumption(),
                u.relaxation.name(),
                u.p_value,
                level
            );
            return Step::Reduce {
                unneeded: u,
                because,
            };
        }
        if onward.adequate {
            return Step::Stop(ClimbEnd::Adequate);
        }
        if self.steps.last().is_some_and(|s| s.removed.is_some()) && !self.stuck_drop {
            return Step::Stop(ClimbEnd::ReducedPastAdequate);
        }
        match onward.accepted {
            Some(a) => {
                let because = reasons_for(
                    &a,
                    &onward.symptoms,
                    &self.spec,
                    self.steps.last(),
                    onward.refused_better,
                );
                Step::Accept {
                    accepted: a,
                    because,
                }
            }
            None if self.from_full => Step::Stop(ClimbEnd::FullestInadequate),
            None => self.unstick(fitted, onward.refused_better, log),
        }
    }

    /// Stuck at an inadequate model: a term the data do not need by the same
    /// test is a stand-in taken before the term that explains the data (air
    /// drag for the pivot's damping); the climb goes on from the model
    /// without it.
    fn unstick(&self, fitted: &Fitted, refused_better: Vec<String>, log: &mut Log) -> Step {
        let label = self.spec.label();
        log.notes
            .extend(refused_better.iter().map(|w| format!("{label}: {w}")));
        if let Some(step) = self.restart(fitted, log) {
            return step;
        }
        match self.backward_check(fitted, log).1 {
            Some(u) => {
                let because = format!(
                    "no relaxation of {label} passes, and it does not need \"{}\" ({}): without it the likelihood-ratio test gives p = {:.2} at the {} level, a stand-in; the climb goes on without it",
                    u.relaxation.assumption(),
                    u.relaxation.name(),
                    u.p_value,
                    self.setting.opts.selection_level
                );
                log.notes.push(because.clone());
                Step::DropStandIn {
                    unneeded: u,
                    because,
                }
            }
            None => self.swap(fitted, log),
        }
    }

    /// Stuck: the current model refitted once from the physical seeds (see
    /// `swaps::restart`).
    fn restart(&self, fitted: &Fitted, log: &mut Log) -> Option<Step> {
        if self.restarted.contains(&self.spec.label()) {
            return None;
        }
        progress(
            self.setting.opts,
            &format!(
                "stuck at {}: refit it from the physical seeds",
                self.spec.label()
            ),
        );
        log.work.fits += 1;
        let ctx = self.context(fitted);
        let (solved, because) = super::swaps::restart(&ctx, fitted.calibration.as_ref())?;
        log.notes.push(because.clone());
        Some(Step::Restart { solved, because })
    }

    /// Stuck with every term needed: the swap `swaps` takes, if any.
    fn swap(&self, fitted: &Fitted, log: &mut Log) -> Step {
        progress(
            self.setting.opts,
            &format!(
                "stuck at {}: exchange its terms for the relaxations still to try",
                self.spec.label()
            ),
        );
        let ctx = self.context(fitted);
        let (swap, fits) = super::swaps::best_swap(
            self.setting,
            &ctx,
            &fitted.remaining,
            &self.dropped,
            fitted.precision,
        );
        log.work.fits += fits;
        log.work.candidate_fits += fits;
        log.work.warm_started += fits;
        match swap {
            Some(swap) => {
                let because = super::swaps::because(&swap, &self.spec, fitted.scored.summary.aic);
                log.notes.push(because.clone());
                Step::Swap { swap, because }
            }
            None => Step::Stop(ClimbEnd::Stuck),
        }
    }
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
