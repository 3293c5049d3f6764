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
/// `ctx.scored`, to convergence); the least needed term, if any is not.
pub(super) fn check(ctx: &Context, level: f64) -> (Vec<BackwardCheck>, Option<Unneeded>) {
    let fit = &ctx.scored.summary;
    let scale = fit.reduced_chi_square.max(1.0);
    let present: Vec<Relaxation> = Relaxation::for_dataset(ctx.ds)
        .into_iter()
        .filter(|r| has(ctx.spec, *r))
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
        if !needed && worst.as_ref().is_none_or(|w| test.p_value > w.p_value) {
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

/// The chosen model without `r`, fitted to convergence from its solution.
fn refit_without(ctx: &Context, r: Relaxation) -> Option<(ModelSpec, Solved)> {
    let spec = without_relaxation(ctx.spec, r);
    let mut req = request(
        &spec,
        ctx.estimation_runs.to_vec(),
        start_values(Some(&ctx.scored.summary), ctx.seed_values),
        None,
        None,
        ctx.fit_marker,
        ctx.opts,
    );
    req.options.first_window_s = None;
    let cal = (ctx.calibration_of)(&spec);
    let solved = fit_and_predict_from(ctx.ds, &req, cal.as_ref(), Some(&ctx.scored.fit.solved));
    solved.ok().map(|s| (spec, s))
}
