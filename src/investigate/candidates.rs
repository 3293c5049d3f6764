//! Scoring the relaxations of a model: every remaining relaxation is first
//! screened by a short fit of the whole record started from the current
//! model's solution, and only the most promising are fitted in full.
//!
//! Why this is safe: the screening fit is a Levenberg-Marquardt descent from a
//! start every candidate shares (the current model's estimate, initial states,
//! latency and marker carried over), so its AIC is an upper bound on what the
//! candidate reaches; the relaxations the data ask for lower it by orders of
//! magnitude more than the noise in that bound. The full fits then decide, with
//! the objections of [`guards`] (a candidate that wins only by contradicting the
//! pull test or running onto a bound is refused). When none of the fitted
//! candidates is accepted with a real gain, the rest are fitted in full before
//! the climb gives up, so a stop is decided exactly as an exhaustive search
//! would decide it.

use super::*;
use crate::fit::dynamic::FitSetup;

/// Iteration cap of the fits that score a candidate relaxation: the choice
/// needs each candidate's AIC to a few units, not full convergence of models
/// the data will reject anyway. The accepted candidate's scoring fit is
/// reused as the next step's fit.
pub(super) const CANDIDATE_MAX_ITERATIONS: u64 = 60;

/// Relative-offset tolerance of a ranking fit (see
/// [`crate::fit::LmOptions::relative_offset_tol`]): the fit stops when the
/// Gauss-Newton step would lower chi-square by at most `n tol^2` (0.035 for
/// 14 free values), so its AIC is within a few hundredths of the optimum's
/// (the climb's smallest accepted gain is 10) and each value within about
/// `sqrt(n) tol` = 0.2 standard errors of it. A converged fit uses 0.003.
pub const RANKING_OFFSET_TOL: f64 = 0.05;

/// Relative integrator tolerance of a ranking (and screening) fit. Over 60 s
/// of the truth model (swings of 0.02 and 0.27 rad) the integration error is
/// then at most 1.3e-6 rad and 4e-7 m, and the sum of (error / noise)^2 at
/// the craig-2017 sensors' noise is under 3e-3 per run (a test holds it under
/// 0.01), so chi-square moves by about 0.1: below the AIC precision the
/// offset test gives and far below the AIC differences that rank
/// relaxations, at 45 % of the steps of 1e-9 (DOP853's steps grow as
/// tol^(-1/8); 580 against 1297 for that run).
pub const RANKING_RTOL: f64 = 1e-6;

/// How precisely a fit of the climb is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Precision {
    /// Enough to rank models the climb passes by: capped at
    /// [`CANDIDATE_MAX_ITERATIONS`], stopped at [`RANKING_OFFSET_TOL`], the
    /// model integrated to [`RANKING_RTOL`] with dry friction by its exact
    /// law ([`crate::sim::DryFriction::Switched`]). A model judged adequate on
    /// a ranking fit is fitted again at [`Precision::Converged`].
    Ranking,
    /// The configured fit options, to convergence: the chosen model's numbers.
    Converged,
}

impl Precision {
    /// Set a request's solver and integrator options to this precision.
    pub(super) fn apply(self, req: &mut IdentifyRequest) {
        if self == Precision::Ranking {
            let lm = &mut req.options.lm;
            lm.max_iterations = lm.max_iterations.min(CANDIDATE_MAX_ITERATIONS);
            lm.relative_offset_tol = Some(
                lm.relative_offset_tol
                    .map_or(RANKING_OFFSET_TOL, |t| t.max(RANKING_OFFSET_TOL)),
            );
            req.options.tol.rtol = req.options.tol.rtol.max(RANKING_RTOL);
            // Dry friction by its exact law (the smooth law's limit, at half
            // the steps): ranking needs no smooth objective, a fit to
            // convergence does (see `DryFriction`).
            req.options.tol.dry_friction = crate::sim::DryFriction::Switched;
        }
    }
}

/// Iterations of a screening fit: enough for the descent from a shared start
/// to show which relaxations the data want (the cost falls by orders of
/// magnitude within the first few steps for those), far fewer than a fit.
const SCREEN_ITERATIONS: u64 = 8;

/// What the candidates of one step share.
pub(super) struct Context<'a> {
    pub(super) ds: &'a Dataset,
    pub(super) estimation_runs: &'a [String],
    pub(super) seed_values: &'a [(String, f64)],
    pub(super) fit_marker: bool,
    pub(super) opts: &'a InvestigateOptions,
    /// The pull test as a prior, for a model specification.
    pub(super) calibration_of: &'a (dyn Fn(&ModelSpec) -> Option<Calibration> + Sync),
    /// The current model, its specification and its scored fit.
    pub(super) spec: &'a ModelSpec,
    pub(super) model: &'a SpringPendulum,
    pub(super) scored: &'a Solved,
}

/// A candidate fitted in full.
pub(super) struct Tried {
    pub(super) relaxation: Relaxation,
    /// The specification fitted (with any new parameter held on its bound).
    pub(super) spec: ModelSpec,
    pub(super) calibration: Option<Calibration>,
    pub(super) result: Result<Solved, InvestigateError>,
    /// Fits it took (a second one when a new parameter ran onto its bound, a
    /// retry when a fit broke the nesting invariant).
    pub(super) fits: usize,
    /// The objective (`2 x robust cost`) of the fit's start: the current
    /// model reproduced (the relaxation off), at the candidate's precision and
    /// with its prior. A nested candidate's descent never ends above it; the
    /// gain the selection rule tests is measured from it. `None` when the
    /// relaxation is not nested in the current model by a parameter value
    /// (the spring's mass is a rig constant, not a parameter at zero).
    pub(super) reference: Option<f64>,
}

/// How much fitting a climb did (the bench reports it).
#[derive(Debug, Clone, Copy, Default, Serialize, schemars::JsonSchema)]
pub struct ClimbWork {
    /// Fits of every kind (steps, candidates, plain refits, held-out runs).
    pub fits: usize,
    /// Of those, started from a neighbour's estimate in the hierarchy rather
    /// than from the physical seeds.
    pub warm_started: usize,
    /// Short screening fits (counted in `fits`).
    pub screening_fits: usize,
    /// Candidates fitted in full (counted in `fits`).
    pub candidate_fits: usize,
}

/// The request for a candidate specification, started from `from` (the
/// current model's fit, or the candidate's own screening fit).
fn candidate_request(ctx: &Context, next: &ModelSpec, from: &FitSummary) -> IdentifyRequest {
    let mut values = start_values(Some(from), ctx.seed_values);
    // A parameter the current model does not have starts where its effect is
    // off (zero: no damping, no drag, a linear spring, a point bob, no delay),
    // not at a decay run's estimate: started there the candidate reproduces
    // the current model, so its fit cannot end above it (the nesting
    // invariant of `select`). A value `from` carries (a screening fit's) wins.
    let next_model = model_of(next);
    let hinge_new = next_model.has(Feature::HingedBob) && !ctx.model.has(Feature::HingedBob);
    for p in next_model.parameters() {
        let new = ctx.model.param_index(p.name).is_none();
        let carried = from.parameters.get(p.name).is_some_and(|e| e.is_free());
        // The hinge is not nested at zero (see `nested`): its bob starts
        // where `hinge_start` puts it.
        let hinge_param = hinge_new && HINGE_PARAMS.contains(&p.name);
        if new && !p.rig_constant && !carried && !hinge_param && p.lower <= 0.0 && p.upper >= 0.0 {
            values.retain(|(n, _)| n != p.name);
            values.push((p.name.to_string(), 0.0));
        }
    }
    // A parameter the current model holds starts at its held value (unless
    // `from`, a screening fit, freed it): the start is the current model.
    for (name, v) in &ctx.spec.held {
        let carried = from.parameters.get(name).is_some_and(|e| e.is_free());
        if !carried && next_model.param_index(name).is_some() {
            values.retain(|(n, _)| n != name);
            values.push((name.clone(), *v));
        }
    }
    // A screening fit of the hinge (`from`) carries its own values.
    if hinge_new && !from.parameters.contains_key("d_h") {
        hinge_start(&mut values, from);
    }
    let mut req = request(
        next,
        ctx.estimation_runs.to_vec(),
        values,
        None,
        None,
        ctx.fit_marker,
        ctx.opts,
    );
    Precision::Ranking.apply(&mut req);
    // A candidate's trial points, not a model's judgement: the held-out fits
    // that judge a model keep the full budget.
    req.options.tol.step_budget = crate::sim::StepBudget::RANKING;
    req
}

/// The specification a candidate is fitted as: the current one with `r`
/// relaxed and every hold released. A hold is a decision the current model's
/// fit made (the data did not resolve the parameter *then*); the new term may
/// change that (an extended bob's inertia held at zero until the spring's
/// mass arrives), so each candidate decides its holds again: it starts at the
/// held values (reproducing the current model, so nesting holds) and holds
/// again only what its own fit drives back onto a bound.
pub(super) fn candidate_spec(current: &ModelSpec, r: Relaxation) -> ModelSpec {
    ModelSpec {
        held: vec![],
        ..with_relaxation(current, r)
    }
}

/// The parameters the hinged bob adds.
const HINGE_PARAMS: [&str; 3] = ["c_h", "d_h", "I_h"];

/// Start values of a hinge fitted from a model without it. Its parameters at
/// zero are no start: a bob whose inertia about the hook vanishes has an own
/// mode `sqrt(g / d_h)` without bound (the integration grows stiff), and at
/// `d_h = I_h = 0` the hinge's gradient is zero. From an extended bob, the
/// hinge starts at its locked limit's geometry (`d_h = d_cm`, `I_h = I_cm`,
/// the bob released along the spring, no hook friction); otherwise at the
/// compact bob of `identify::prepare` (from the declared size).
fn hinge_start(values: &mut Vec<(String, f64)>, from: &FitSummary) {
    let value = |name: &str| {
        from.parameters
            .get(name)
            .map(|e| e.value)
            .filter(|v| v.is_finite() && *v > 0.0)
    };
    for (hinge, fixed) in [("d_h", "d_cm"), ("I_h", "I_cm")] {
        if let Some(v) = value(fixed) {
            values.retain(|(n, _)| n != hinge);
            values.push((hinge.to_string(), v));
        }
    }
    values.retain(|(n, _)| n != "c_h");
    values.push(("c_h".to_string(), 0.0));
}

/// Carry the neighbour's fitted initial states, offsets, latencies and marker
/// into a prepared setup of the same runs (the parameters come through the
/// request's start values). A neighbour without the hinge gives the hinge
/// its spring's start, the bob along the spring (`phi = theta`).
pub(super) fn warm_start(setup: &mut FitSetup, neighbour: &FitSetup) {
    for run in &mut setup.runs {
        if let Some(n) = neighbour.runs.iter().find(|n| n.name == run.name) {
            if n.initial.len() == run.initial.len() {
                run.initial = n.initial.clone();
            } else if n.initial.len() == 4 && run.initial.len() == 6 {
                let (theta, theta_dot) = (n.initial[1], n.initial[3]);
                run.initial = n.initial.clone();
                run.initial.extend([theta, theta_dot]);
            }
            if n.offsets.len() == run.offsets.len() {
                run.offsets = n.offsets.clone();
            }
        }
    }
    for l in setup.latency.iter_mut().filter(|l| l.free) {
        if let Some(n) = neighbour.latency.iter().find(|n| n.channel == l.channel) {
            l.seconds = n.seconds;
        }
    }
    if let (Some(m), Some(n)) = (setup.marker.as_mut(), neighbour.marker.as_ref()) {
        if m.free {
            m.value = n.value.clamp(m.lower, m.upper);
        }
    }
}

/// Where a candidate's screening fit stopped: its full fit goes on from there
/// (the descent the screening began is not repeated).
pub(super) struct ScreenedStart {
    summary: FitSummary,
    setup: FitSetup,
    /// The objective of the screening's nested start (see [`Tried::reference`]).
    reference: Option<f64>,
}

/// A relaxation after screening.
pub(super) struct Screened {
    pub(super) relaxation: Relaxation,
    /// The screening fit's AIC (an upper bound on the candidate's); `None`
    /// when it failed or was not screened.
    pub(super) aic: Option<f64>,
    pub(super) start: Option<ScreenedStart>,
    /// Why its screening fit failed, when it did (said in the trail's notes
    /// if the candidate is then not fitted in full: never silently dropped).
    pub(super) failure: Option<String>,
}

impl Screened {
    /// A relaxation fitted without screening (the exhaustive climb).
    pub(super) fn unscreened(relaxation: Relaxation) -> Self {
        Self {
            relaxation,
            aic: None,
            start: None,
            failure: None,
        }
    }
}

/// A short fit of the whole record, started from the current model's
/// solution: its AIC is an upper bound on the candidate's that ranks it.
fn screen(ctx: &Context, r: Relaxation) -> Result<(f64, ScreenedStart), InvestigateError> {
    let next = candidate_spec(ctx.spec, r);
    // Started where the relaxation is off (see `candidate_request`): the
    // screening AIC cannot exceed the current model's by more than the
    // penalty of the new parameters.
    let mut req = candidate_request(ctx, &next, &ctx.scored.summary);
    req.options.first_window_s = None;
    req.options.lm.max_iterations = SCREEN_ITERATIONS;
    req.options.lm.analyze = false;
    let mut prepared = prepare_with_prior(ctx.ds, &req, (ctx.calibration_of)(&next).as_ref())?;
    warm_start(&mut prepared.setup, &ctx.scored.fit.solved);
    let fit = solve(&req.model, &prepared, &req)?;
    let summary = summarise(ctx.ds, &req, &prepared, &fit);
    let reference = nested(r).then_some(2.0 * fit.result.initial_robust_cost);
    Ok((
        summary.aic,
        ScreenedStart {
            summary,
            setup: fit.solved,
            reference,
        },
    ))
}

/// Whether a relaxation is nested in the model it relaxes by a parameter
/// value (its parameters at zero reproduce the model): every one but the
/// spring's mass, whose `m_s` is a measured rig constant.
/// Nor is the hinged bob: at `d_h = I_h = 0` it is the point bob, but a
/// singular one (see `hinge_start`), and it is not nested in the extended
/// bob by any parameter value (the locked limit is a stiff hook); it is
/// tested against the model it relaxes at that model's objective.
pub(super) fn nested(r: Relaxation) -> bool {
    !matches!(
        r,
        Relaxation::Switch(Feature::SpringMass) | Relaxation::Switch(Feature::HingedBob)
    )
}

/// Fit a candidate in full (within [`CANDIDATE_MAX_ITERATIONS`]). Parameters
/// the relaxation adds that run onto a bound are not resolved by the data:
/// held there, the rest of the relaxation is scored (unless nothing of it
/// would be left). A nested candidate whose fit ends above its nested start
/// broke the invariant (it cannot, by descent, unless the start was not the
/// current model): it is fitted again from the current model itself.
fn fit_candidate(ctx: &Context, r: Relaxation, screened: Option<&ScreenedStart>) -> Tried {
    let next = candidate_spec(ctx.spec, r);
    let cal = (ctx.calibration_of)(&next);
    // A screening that kept no nested start is not continued (its end could
    // not be held to the invariant).
    let screened = screened.filter(|s| s.reference.is_some() || !nested(r));
    let first = fit_from(ctx, r, &next, cal.as_ref(), screened);
    let mut fits = 1;
    let (mut solved, reference) = if first.breaks_nesting() {
        fits += 1;
        fit_from(ctx, r, &next, cal.as_ref(), None).into_parts()
    } else {
        first.into_parts()
    };
    // A relaxation not nested by a parameter value (the weighed spring's
    // mass, the hinge) has no privileged start in the current model's
    // solution: started there its fit can stay in the basin of a compromise
    // the model made for the missing term (an extended bob's inertia held at
    // zero for a spring mass not yet modelled, the design model's frequencies
    // bent to fit a decaying record), so it is fitted from the physical seeds
    // as well, and the lower of the two is its result.
    if !nested(r) {
        fits += 1;
        solved = lower_of(solved, fit_from_seeds(ctx, &next, cal.as_ref()));
    }
    let next_model = model_of(&next);
    let new_on_bound: Vec<(String, f64)> = solved
        .as_ref()
        .map(|s| {
            guards::on_bounds(&next_model, &s.summary)
                .into_iter()
                .filter_map(|o| match o {
                    Objection::OnBound {
                        parameter, value, ..
                    } if undecided(ctx, &parameter)
                        && next_model.param_index(&parameter).is_some() =>
                    {
                        Some((parameter, value))
                    }
                    _ => None,
                })
                .collect()
        })
        .unwrap_or_default();
    // The relaxation's own parameters (the hinge brings three and replaces
    // the extended bob's two).
    let added_params = next_model
        .parameters()
        .iter()
        .filter(|p| ctx.model.param_index(p.name).is_none())
        .count();
    let relaxation_on_bound = new_on_bound
        .iter()
        .filter(|(n, _)| ctx.model.param_index(n).is_none())
        .count();
    if new_on_bound.is_empty() || relaxation_on_bound >= added_params {
        return Tried {
            relaxation: r,
            spec: next,
            calibration: cal,
            result: solved,
            fits,
            reference,
        };
    }
    let mut held = next;
    held.held.extend(new_on_bound);
    // Restarted from the current model, not from a fit that ran onto the
    // bound; its gain is measured from the same reference as the free fit's
    // (the current model at this precision and prior: a held value need not
    // be the one that switches its effect off).
    let (solved, _) = fit_from(ctx, r, &held, cal.as_ref(), None).into_parts();
    Tried {
        relaxation: r,
        spec: held,
        calibration: cal,
        result: solved,
        fits: fits + 1,
        reference,
    }
}

/// Whether a candidate's fit decides `parameter`'s hold: a parameter the
/// relaxation adds, or one the current model holds (see [`candidate_spec`]).
fn undecided(ctx: &Context, parameter: &str) -> bool {
    ctx.model.param_index(parameter).is_none() || ctx.spec.held.iter().any(|(n, _)| n == parameter)
}

/// `spec` fitted from the physical seeds (decay runs, pull test), not from
/// the current model's solution.
pub(super) fn fit_from_seeds(
    ctx: &Context,
    spec: &ModelSpec,
    cal: Option<&Calibration>,
) -> Result<Solved, InvestigateError> {
    let mut req = request(
        spec,
        ctx.estimation_runs.to_vec(),
        start_values(None, ctx.seed_values),
        None,
        None,
        ctx.fit_marker,
        ctx.opts,
    );
    Precision::Ranking.apply(&mut req);
    fit_and_predict_from(ctx.ds, &req, cal, None)
}

/// The fit with the lower objective (a failed one loses).
fn lower_of(
    a: Result<Solved, InvestigateError>,
    b: Result<Solved, InvestigateError>,
) -> Result<Solved, InvestigateError> {
    match (&a, &b) {
        (Ok(x), Ok(y)) if y.summary.objective < x.summary.objective => b,
        (Err(_), Ok(_)) => b,
        _ => a,
    }
}

/// One fit of a candidate and the objective of its nested start.
struct Attempt {
    solved: Result<Solved, InvestigateError>,
    reference: Option<f64>,
}

impl Attempt {
    /// Whether the fit ended above its nested start by more than the
    /// integrator's noise in the objective (a descent cannot: the start was
    /// not what it claims, or the fit failed).
    fn breaks_nesting(&self) -> bool {
        match (&self.solved, self.reference) {
            (Ok(s), Some(r)) => s.summary.objective > r + NESTING_SLACK,
            _ => false,
        }
    }

    fn into_parts(self) -> (Result<Solved, InvestigateError>, Option<f64>) {
        (self.solved, self.reference)
    }
}

/// Objective units a nested candidate may end above its start before it is
/// a broken fit: the objective is a sum of squared residuals in noise units,
/// and the ranking integrator's error moves it by about 0.1 (see
/// [`RANKING_RTOL`]); a descent itself never rises.
pub(super) const NESTING_SLACK: f64 = 1.0;

/// Fit `spec` (the relaxation `r` of the current model) from the screening
/// fit's end, or from the current model with the relaxation off.
fn fit_from(
    ctx: &Context,
    r: Relaxation,
    spec: &ModelSpec,
    cal: Option<&Calibration>,
    screened: Option<&ScreenedStart>,
) -> Attempt {
    let (from, warm) = match screened {
        Some(s) => (&s.summary, &s.setup),
        None => (&ctx.scored.summary, &ctx.scored.fit.solved),
    };
    let req = candidate_request(ctx, spec, from);
    let solved = fit_and_predict_from(ctx.ds, &req, cal, Some(warm));
    let reference = match screened {
        Some(s) => s.reference,
        None => solved
            .as_ref()
            .ok()
            .filter(|_| nested(r))
            .map(|s| 2.0 * s.fit.result.initial_robust_cost),
    };
    Attempt { solved, reference }
}

/// Screen every relaxation (in parallel) and order them by their screening
/// AIC, best first; a relaxation whose screening fit failed goes last (its
/// full fit still decides, if it is reached).
pub(super) fn screened_order(ctx: &Context, remaining: &[Relaxation]) -> Vec<Screened> {
    use rayon::prelude::*;
    let mut order: Vec<Screened> = remaining
        .par_iter()
        .map(|r| match screen(ctx, *r) {
            Ok((aic, start)) if aic.is_finite() => Screened {
                relaxation: *r,
                aic: Some(aic),
                start: Some(start),
                failure: None,
            },
            Ok(_) => Screened {
                failure: Some("its AIC was not finite".into()),
                ..Screened::unscreened(*r)
            },
            Err(e) => Screened {
                failure: Some(e.to_string()),
                ..Screened::unscreened(*r)
            },
        })
        .collect();
    // Stable: ties keep the hierarchy's order.
    order.sort_by(|a, b| match (a.aic, b.aic) {
        (Some(x), Some(y)) => x.total_cmp(&y),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => std::cmp::Ordering::Equal,
    });
    order
}

/// Fit candidates in full, in parallel, each from where its screening stopped.
pub(super) fn fit_candidates(ctx: &Context, batch: &[Screened]) -> Vec<Tried> {
    use rayon::prelude::*;
    batch
        .par_iter()
        .map(|s| fit_candidate(ctx, s.relaxation, s.start.as_ref()))
        .collect()
}

/// The relaxations of the current model whose parameters a candidate's fit
/// drove onto a bound (the objections it raised that the current model's fit
/// did not): stand-ins the relaxation replaces. Empty when any objection is
/// of another kind, or names a parameter of the relaxation itself.
pub(super) fn stand_ins(ctx: &Context, objections: &[Objection]) -> Vec<Relaxation> {
    let mut out = vec![];
    for o in objections {
        let Objection::OnBound { parameter, .. } = o else {
            return vec![];
        };
        let owner = if parameter.starts_with("latency of") {
            ctx.spec
                .stretch_latency
                .then_some(Relaxation::StretchLatency)
        } else {
            owner_of(ctx.spec, parameter)
        };
        match owner {
            Some(r) if !out.contains(&r) => out.push(r),
            Some(_) => {}
            None => return vec![],
        }
    }
    out
}

/// The current model with the term `out` exchanged for the relaxation
/// `into`, fitted from the current solution (`into`'s parameters where its
/// effect is off; `out`'s gone): the specification, its prior and the fit.
pub(super) fn fit_replacement(
    ctx: &Context,
    out: Relaxation,
    into: Relaxation,
) -> (
    ModelSpec,
    Option<Calibration>,
    Result<Solved, InvestigateError>,
) {
    let spec = candidate_spec(&without_relaxation(ctx.spec, out), into);
    let cal = (ctx.calibration_of)(&spec);
    let mut req = candidate_request(ctx, &spec, &ctx.scored.summary);
    let model = model_of(&spec);
    req.values
        .retain(|(n, _)| model.param_index(n).is_some() || n == MARKER);
    let result = fit_and_predict_from(ctx.ds, &req, cal.as_ref(), Some(&ctx.scored.fit.solved));
    (spec, cal, result)
}

/// A swap: the candidate `tried` with the stand-ins it drove to their bound
/// removed, fitted from the candidate's solution (the stand-ins were off
/// there, so it starts where the candidate ended). Its gain is measured from
/// the candidate's reference (the current model at the same precision).
pub(super) fn fit_swap(ctx: &Context, tried: &Tried, dropped: &[Relaxation]) -> Option<Tried> {
    let from = tried.result.as_ref().ok()?;
    let spec = dropped
        .iter()
        .fold(tried.spec.clone(), |s, r| without_relaxation(&s, *r));
    let cal = (ctx.calibration_of)(&spec);
    let mut req = candidate_request(ctx, &spec, &from.summary);
    req.values
        .retain(|(n, _)| model_of(&spec).param_index(n).is_some() || n == MARKER);
    let result = fit_and_predict_from(ctx.ds, &req, cal.as_ref(), Some(&from.fit.solved));
    Some(Tried {
        relaxation: tried.relaxation,
        spec,
        calibration: cal,
        result,
        fits: 1,
        reference: tried.reference,
    })
}
