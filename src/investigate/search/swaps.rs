//! Swaps where the climb is stuck: an inadequate model, no relaxation that
//! passes the test without objections, and no term the data do not need. A
//! stand-in taken early (Coulomb friction for air drag, both decaying one
//! swing) can then block the true term: the true term's own parameter runs
//! onto its bound beside the stand-in, so it is refused, while the stand-in
//! is needed, so it is not dropped. Only the two exchanged tell them apart.
//!
//! Every term of the model is exchanged for every relaxation still to try,
//! each exchange fitted from the current solution. The estimation runs alone
//! cannot choose between exchanges they support equally well (an AIC within
//! [`EQUAL_SUPPORT_AIC`] of the stuck model's); the held-out runs, judged by
//! the climb's own judge, do. The swap taken is the adequate one of lowest
//! AIC, else one that lowers the AIC by more than that band. The term swapped
//! out is never offered again, so the climb cannot cycle.
//!
//! Before any swap, the stuck model is refitted once from the physical seeds
//! ([`restart`]): reached by a chain of warm starts, its fit may sit in the
//! basin of a model without its later terms.

use super::super::candidates::{self, Precision};
use super::super::*;
use super::Setting;

/// Exchanges whose estimation-run AIC lies within this of the stuck model's
/// are as well supported by the runs fitted (Burnham and Anderson's band of
/// "substantial support", Delta AIC <= 2): the held-out runs decide.
pub(super) const EQUAL_SUPPORT_AIC: f64 = 2.0;

/// An exchange of one term for another, fitted and judged.
pub(super) struct Swap {
    pub(super) out: Relaxation,
    pub(super) into: Relaxation,
    pub(super) spec: ModelSpec,
    pub(super) solved: Solved,
    /// Judged adequate on the held-out runs.
    pub(super) adequate: bool,
}

/// The swap to take from the stuck model of `ctx` (the relaxations still to
/// try `remaining`, less the terms `dropped` before), and the fits it cost.
pub(super) fn best_swap(
    setting: &Setting<'_>,
    ctx: &candidates::Context<'_>,
    remaining: &[Relaxation],
    dropped: &[Relaxation],
    precision: Precision,
) -> (Option<Swap>, usize) {
    use rayon::prelude::*;
    let terms: Vec<Relaxation> = Relaxation::for_dataset(setting.ds)
        .into_iter()
        .filter(|r| holds(ctx.spec, *r))
        .collect();
    let pairs: Vec<(Relaxation, Relaxation)> = terms
        .iter()
        .flat_map(|t| {
            remaining
                .iter()
                .filter(|r| !dropped.contains(r))
                .map(move |r| (*t, *r))
        })
        // The hinge for the fixed bob is the hinge's own candidate.
        .filter(|(t, r)| {
            !(*t == Relaxation::Switch(Feature::ExtendedBob)
                && *r == Relaxation::Switch(Feature::HingedBob))
        })
        .collect();
    let current_aic = ctx.scored.summary.aic;
    let judged: Vec<Swap> = pairs
        .par_iter()
        .filter_map(|(out, into)| {
            let (spec, cal, solved) = candidates::fit_replacement(ctx, *out, *into);
            let solved = solved.ok()?;
            if solved.summary.aic > current_aic + EQUAL_SUPPORT_AIC {
                return None;
            }
            let held = judge::fit_held_out(
                setting.ds,
                &spec,
                &solved,
                setting.validation_runs,
                precision,
                setting.opts,
            );
            let judgement = judge::judge(&spec, &solved, held, cal.as_ref(), setting.opts);
            Some(Swap {
                out: *out,
                into: *into,
                spec,
                solved,
                adequate: judgement.verdict.adequate,
            })
        })
        .collect();
    let aic = |s: &Swap| s.solved.summary.aic;
    let lowest = |a: &Swap, b: &Swap| aic(a).total_cmp(&aic(b));
    let (adequate, rest): (Vec<Swap>, Vec<Swap>) = judged.into_iter().partition(|s| s.adequate);
    let taken = adequate.into_iter().min_by(lowest).or_else(|| {
        rest.into_iter()
            .filter(|s| aic(s) < current_aic - EQUAL_SUPPORT_AIC)
            .min_by(lowest)
    });
    (taken, pairs.len())
}

/// Why the swap was taken, in words.
pub(super) fn because(swap: &Swap, from: &ModelSpec, current_aic: f64) -> String {
    let aic = swap.solved.summary.aic;
    let support = if swap.adequate {
        format!(
            "fits the estimation runs as well (AIC {aic:.1} against {current_aic:.1}, within {EQUAL_SUPPORT_AIC}) and is adequate on the held-out runs, where {} is not",
            from.label()
        )
    } else {
        format!("lowers the AIC by {:.1}", current_aic - aic)
    };
    format!(
        "no relaxation of {} passes and no term is unneeded; exchanging {} for {} {support}: {} was a stand-in, and it is not offered again",
        from.label(),
        swap.out.name(),
        swap.into.name(),
        swap.out.name()
    )
}

/// The stuck model of `ctx` refitted once from the physical seeds, and why,
/// when that fit ends lower by more than the band of equal support. Its fit
/// from the step before carries the compromise that model made for terms it
/// lacked (a hinge's geometry bent to stand in for the spring's mass), a
/// basin the terms added since need not leave.
pub(super) fn restart(
    ctx: &candidates::Context<'_>,
    calibration: Option<&Calibration>,
) -> Option<(Solved, String)> {
    let refit = candidates::fit_from_seeds(ctx, ctx.spec, calibration).ok()?;
    let (was, now) = (ctx.scored.summary.aic, refit.summary.aic);
    (now < was - EQUAL_SUPPORT_AIC).then(|| {
        let because = format!(
            "no relaxation of {} passes; refitted from the physical seeds, the same model ends {:.1} AIC units lower ({now:.1} against {was:.1}): its fit had stayed in the basin of a model without its later terms, and the climb goes on from the refit",
            ctx.spec.label(),
            was - now
        );
        (refit, because)
    })
}
