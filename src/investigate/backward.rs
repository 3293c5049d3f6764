//! The backward check of an adequate model: every relaxation in it must be
//! needed. Each is tested by the one rule of `select` (the model without it
//! against the model with it): a term whose parameters sit many standard
//! errors from where its effect is off is needed by the Wald form of the
//! test already; any other is refitted without, at the chosen model's own
//! precision, and tested by the likelihood ratio. A term the test does not
//! need is a stand-in the climb took before the term that explains the data
//! arrived: the model without it is judged next, and replaces the chosen one
//! when it is adequate too.

use super::candidates::Context;
use super::select::RatioTest;
use super::*;

/// How far below the selection level the Wald test's p-value must lie for a
/// term to count as needed without a refit: the Wald statistic approximates
/// the likelihood ratio, so only a decisive one stands in for it.
const WALD_DECISIVE: f64 = 1e-3;

/// One relaxation of the chosen model, tested.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct BackwardCheck {
    /// The relaxation.
    pub relaxation: String,
    /// `wald` (decisive from the standard errors) or `likelihood-ratio` (the
    /// model refitted without it).
    pub by: &'static str,
    /// The test's p-value (the Wald test's, or the likelihood ratio's).
    pub p_value: f64,
    /// Whether the data need it at the selection level.
    pub needed: bool,
}

/// The model without an unneeded term, fitted to convergence.
pub(super) struct Unneeded {
    pub(super) relaxation: Relaxation,
    pub(super) spec: ModelSpec,
    pub(super) solved: Solved,
    pub(super) p_value: f64,
}

/// Test every relaxation of the adequate model `ctx.spec` (fitted in
/// `ctx.scored`, to convergence); of the terms not needed, the one whose removal leaves the lowest AIC.
pub(super) fn check(ctx: &Context, level: f64) -> (Vec<BackwardCheck>, Option<Unneeded>) {
    let fit = &ctx.scored.summary;
    let scale = fit.reduced_chi_square.max(1.0);
    let present: Vec<Relaxation> = Relaxation::for_dataset(ctx.ds)
        .into_iter()
        .filter(|r| holds(ctx.spec, *r))
        .collect();
    let mut checks = vec![];
    let mut worst: Option<Unneeded> = None;
    for r in present {
        if let Some(p) = wald_p(ctx, r, scale).filter(|p| *p < level * WALD_DECISIVE) {
            checks.push(BackwardCheck {
                relaxation: r.name().into(),
                by: "wald",
                p_value: p,
                needed: true,
            });
            continue;
        }
        let Some((spec, solved)) = refit_without(ctx, r) else {
            continue;
        };
        let test = RatioTest::of(solved.summary.objective, fit, solved.summary.n_estimated);
        let needed = test.passes(level);
        checks.push(BackwardCheck {
            relaxation: r.name().into(),
            by: "likelihood-ratio",
            p_value: test.p_value,
            needed,
        });
        // Of the terms the test does not need, the one whose removal leaves
        // the lowest AIC goes first: where several are each unneeded only
        // because another stands in for them, the best reduced model decides,
        // not the order in which p-values near 1 happen to fall.
        let aic = solved.summary.aic;
        if !needed && worst.as_ref().is_none_or(|w| aic < w.solved.summary.aic) {
            worst = Some(Unneeded {
                relaxation: r,
                spec,
                solved,
                p_value: test.p_value,
            });
        }
    }
    (checks, worst)
}

/// The Wald test of a relaxation's free parameters against zero (their
/// effect off), scaled like the likelihood ratio; `None` when it has none
/// with a standard error (the spring's mass, held values).
fn wald_p(ctx: &Context, r: Relaxation, scale: f64) -> Option<f64> {
    let fit = &ctx.scored.summary;
    let estimates: Vec<&crate::estimate::Estimate> = match r {
        Relaxation::StretchLatency => fit.latency.values().collect(),
        Relaxation::Switch(_) => {
            let reduced = model_of(&without_relaxation(ctx.spec, r));
            fit.parameter_order
                .iter()
                .filter(|n| {
                    let base = crate::fit::identify::base_param_name(n);
                    reduced.param_index(base).is_none() && base != "scale"
                })
                .map(|n| &fit.parameters[n])
                .collect()
        }
    };
    let mut w = 0.0;
    let mut dof = 0;
    for e in estimates.iter().filter(|e| e.is_free()) {
        let se = e.std_err.filter(|s| *s > 0.0 && s.is_finite())?;
        w += (e.value / se).powi(2);
        dof += 1;
    }
    (dof > 0).then(|| crate::dist::chi_square_upper_p(w / scale, dof as f64))
}

/// Fits behind each likelihood-ratio check: from the chosen model's
/// solution and from the physical seeds (see [`refit_without`]).
pub(super) const STARTS_PER_REFIT: usize = 2;

/// The chosen model without `r`, fitted to convergence twice: from the chosen
/// model's solution (its other terms where they are) and from the physical
/// seeds the fullest model starts from; the lower objective is kept. Where
/// two terms stand in for each other (air drag for radial and pivot damping
/// on a camera rig, say), the chosen model's solution sits anywhere in a
/// flat valley between them, and the start from it stays on the side it
/// came from: the model without the stand-in is then refitted beside the
/// one without the true term, and the better of the two wins (`check`).
fn refit_without(ctx: &Context, r: Relaxation) -> Option<(ModelSpec, Solved)> {
    let spec = without_relaxation(ctx.spec, r);
    let cal = (ctx.calibration_of)(&spec);
    let fit_from = |start: Vec<(String, f64)>, warm: bool| {
        let mut req = request(
            &spec,
            ctx.estimation_runs.to_vec(),
            start,
            None,
            None,
            ctx.fit_marker,
            ctx.opts,
        );
        req.options.first_window_s = None;
        let neighbour = warm.then_some(&ctx.scored.fit.solved);
        fit_and_predict_from(ctx.ds, &req, cal.as_ref(), neighbour).ok()
    };
    let warm = fit_from(
        start_values(Some(&ctx.scored.summary), ctx.seed_values),
        true,
    );
    let fresh = fit_from(ctx.seed_values.to_vec(), false);
    let best = match (warm, fresh) {
        (Some(w), Some(f)) if f.summary.objective < w.summary.objective => Some(f),
        (Some(w), _) => Some(w),
        (None, f) => f,
    };
    best.map(|s| (spec, s))
}
