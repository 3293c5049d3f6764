//! The one rule by which the climb takes, swaps and drops a relaxation: a
//! likelihood-ratio test at a stated level, with AIC breaking ties among the
//! relaxations that pass it.
//!
//! The fits' objective is a chi-square in noise units (the noise levels are
//! estimated from the data, not fitted), so for nested models the gain of the
//! larger one is chi-square distributed with as many degrees of freedom as it
//! adds, when the added terms are not needed. While the model is not yet
//! adequate its residuals hold misfit as well as noise: the gain is divided by
//! the larger model's reduced chi-square (when above one), the quasi-likelihood
//! scale, so a misfit no relaxation explains does not pass as evidence for one.
//! A fixed AIC margin refuses a term that the test at 5 % takes (a gain of 5
//! with one parameter), even when that term is what makes the model adequate.

use super::*;

/// The level of the test (the chance that a relaxation the data do not need
/// passes it, per test).
pub const SELECTION_LEVEL: f64 = 0.05;

/// The likelihood-ratio test of a larger model against a smaller one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
pub struct RatioTest {
    /// Fall in the objective from the smaller model to the larger one (both at
    /// the same precision and prior; the smaller one's is the larger one's
    /// nested start).
    pub gain: f64,
    /// Parameters the larger model adds (at least one: a swap that adds one
    /// term and drops another is tested as adding one).
    pub dof: usize,
    /// The quasi-likelihood scale the gain is divided by: the larger model's
    /// reduced chi-square, when above one.
    pub scale: f64,
    /// `gain / scale`.
    pub statistic: f64,
    /// Upper tail of chi-square with `dof` degrees of freedom at `statistic`.
    pub p_value: f64,
}

impl RatioTest {
    /// The test of `larger` (fitted) against an objective `reference` of the
    /// smaller model with `smaller_estimated` decision variables.
    pub fn of(reference: f64, larger: &FitSummary, smaller_estimated: usize) -> Self {
        let gain = reference - larger.objective;
        let dof = larger.n_estimated.saturating_sub(smaller_estimated).max(1);
        let scale = if larger.reduced_chi_square.is_finite() {
            larger.reduced_chi_square.max(1.0)
        } else {
            1.0
        };
        let statistic = gain / scale;
        let p_value = if statistic > 0.0 {
            crate::dist::chi_square_upper_p(statistic, dof as f64)
        } else {
            1.0
        };
        Self {
            gain,
            dof,
            scale,
            statistic,
            p_value,
        }
    }

    /// Whether the larger model's gain is significant at `level`.
    pub fn passes(&self, level: f64) -> bool {
        self.statistic > 0.0 && self.p_value < level
    }
}

/// What became of a relaxation the climb tried.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum CandidateOutcome {
    /// Taken: the next model of the climb.
    Chosen,
    /// Passes the test, but another relaxation lowers the AIC more.
    Beaten,
    /// Its gain is within what noise gives a term the data do not need.
    NotSignificant,
    /// Its fit raises objections the current model's did not.
    Refused,
    /// Its fit ended above the model it relaxes even after a second start
    /// from that model: a failed fit, not evidence.
    FailedFit,
    /// Screened only (its AIC an upper bound); others were fitted in full.
    ScreenedOnly,
    /// Not nested in the model it relaxes by a parameter value (the weighed
    /// spring's mass, the hinge), fitted from that model's solution and from
    /// the physical seeds, and worse than that model: evidence against it
    /// here, not a failed fit.
    WorseNotNested,
}

impl CandidateOutcome {
    /// The trail's column, in words. `delta_aic` is the candidate's change
    /// in AIC against the model it relaxes: a screened-only candidate is
    /// either worse than that model or merely ranked below the best. A
    /// refused one's reasons (its objections) follow the words.
    pub fn words(self, delta_aic: f64) -> &'static str {
        match self {
            CandidateOutcome::Chosen => "chosen: the lowest AIC of the significant gains",
            CandidateOutcome::Beaten => {
                "not chosen: significant, but another relaxation lowered the AIC more"
            }
            CandidateOutcome::NotSignificant => {
                "not chosen: its gain is within what noise gives a term the data do not need"
            }
            CandidateOutcome::Refused => "refused",
            CandidateOutcome::FailedFit => {
                "not judged: its fit ended above the model it relaxes (a failed fit, not evidence)"
            }
            CandidateOutcome::ScreenedOnly if delta_aic > 0.0 => {
                "worse: its screening fit raised the AIC, so it was not fitted in full"
            }
            CandidateOutcome::ScreenedOnly => {
                "not fitted in full: its screening gain ranked below the ones fitted"
            }
            CandidateOutcome::WorseNotNested => {
                "worse: it raised the AIC (not nested in the model it relaxes: a measured constant, not a parameter at zero)"
            }
        }
    }
}

/// The relaxation a step takes.
pub(super) struct Accepted {
    pub(super) relaxation: Relaxation,
    pub(super) spec: ModelSpec,
    pub(super) solved: Solved,
    pub(super) test: RatioTest,
    /// Stand-ins of the current model it replaces.
    pub(super) swapped_out: Vec<Relaxation>,
}

/// Every relaxation a step tried, and the one it takes.
pub(super) struct StepChoice {
    pub(super) candidates: Vec<Candidate>,
    pub(super) accepted: Option<Accepted>,
    /// Refused relaxations that would have passed: the trail says why not.
    pub(super) refused_better: Vec<String>,
    /// Candidate fits run (full, retries, swaps).
    pub(super) fits: usize,
    pub(super) notes: Vec<String>,
}

/// A fitted candidate, assessed.
struct Assessed {
    candidate: Candidate,
    eligible: Option<Accepted>,
}

/// Fit the screened relaxations of a step in full, best screening first
/// (`keep` of them, the rest only when none of those passes), and choose by
/// the test at `level`, AIC among those that pass.
pub(super) fn try_relaxations(
    ctx: &candidates::Context,
    order: &[candidates::Screened],
    keep: usize,
    from: Judged<'_>,
    level: f64,
) -> StepChoice {
    let mut choice = StepChoice {
        candidates: vec![],
        accepted: None,
        refused_better: vec![],
        fits: 0,
        notes: vec![],
    };
    let mut fitted_upto = 0;
    while fitted_upto < order.len() && choice.accepted.is_none() {
        let batch_end = if fitted_upto == 0 {
            keep.max(1).min(order.len())
        } else {
            order.len()
        };
        let batch = &order[fitted_upto..batch_end];
        fitted_upto = batch_end;
        for t in candidates::fit_candidates(ctx, batch) {
            choice.fits += t.fits;
            let tried = match swap_if_stand_in(ctx, t, from, &mut choice, level) {
                Ok(a) => a,
                Err(note) => {
                    choice.notes.push(note);
                    continue;
                }
            };
            if let Some(a) = tried.eligible {
                let better = choice
                    .accepted
                    .as_ref()
                    .is_none_or(|b| a.solved.summary.aic < b.solved.summary.aic);
                if better {
                    choice.accepted = Some(a);
                }
            }
            choice.candidates.push(tried.candidate);
        }
    }
    // Screened only: listed with their screening AIC (an upper bound).
    for o in &order[fitted_upto..] {
        if let Some(aic) = o.aic {
            let r = o.relaxation;
            choice.candidates.push(Candidate {
                relaxation: candidate_name(r, ctx.spec, &candidates::candidate_spec(ctx.spec, r)),
                aic,
                fitted: false,
                delta_aic: aic - ctx.scored.summary.aic,
                nested: candidates::nested(r),
                refused: vec![],
                test: None,
                outcome: CandidateOutcome::ScreenedOnly,
                swapped_out: vec![],
            });
        } else if let Some(why) = &o.failure {
            choice.notes.push(format!(
                "{}: its screening fit failed ({why}), and it was not fitted in full",
                o.relaxation.name()
            ));
        }
    }
    mark_outcomes(&mut choice, level);
    choice
}

/// Assess a fitted candidate; when the objections its fit raises are only
/// stand-ins of the current model driven onto their bounds, assess the swap
/// (the candidate without them) too: the refused candidate stays in the trail
/// beside it.
fn swap_if_stand_in(
    ctx: &candidates::Context,
    t: candidates::Tried,
    from: Judged<'_>,
    choice: &mut StepChoice,
    level: f64,
) -> Result<Assessed, String> {
    let refused = objections_of(ctx, &t, from)?;
    let dropped = candidates::stand_ins(ctx, &refused);
    let swap = if refused.is_empty() || dropped.is_empty() {
        None
    } else {
        candidates::fit_swap(ctx, &t, &dropped)
    };
    let first = assess(ctx, t, refused, &[], level)?;
    let Some(swap) = swap else {
        return Ok(first);
    };
    choice.fits += swap.fits;
    let swap_refused = objections_of(ctx, &swap, from)?;
    let swapped = assess(ctx, swap, swap_refused, &dropped, level)?;
    choice.candidates.push(first.candidate);
    Ok(swapped)
}

/// The objections a candidate's fit raises that the current model's did not.
fn objections_of(
    ctx: &candidates::Context,
    t: &candidates::Tried,
    from: Judged<'_>,
) -> Result<Vec<Objection>, String> {
    let s = t
        .result
        .as_ref()
        .map_err(|e| format!("{} + {}: {e}", ctx.spec.label(), t.relaxation.name()))?;
    let next_model = model_of(&t.spec);
    Ok(step_objections(
        from,
        Judged {
            model: &next_model,
            fit: &s.summary,
            calibration: t.calibration.as_ref(),
        },
    ))
}

/// The test and the outcome of one fitted candidate.
fn assess(
    ctx: &candidates::Context,
    t: candidates::Tried,
    refused: Vec<Objection>,
    dropped: &[Relaxation],
    level: f64,
) -> Result<Assessed, String> {
    let parent = &ctx.scored.summary;
    let name = {
        let mut name = candidate_name(t.relaxation, ctx.spec, &t.spec);
        if !dropped.is_empty() {
            let names: Vec<&str> = dropped.iter().map(|r| r.name()).collect();
            name.push_str(&format!(" (replacing {})", names.join(", ")));
        }
        name
    };
    let s = t
        .result
        .map_err(|e| format!("{} + {}: {e}", ctx.spec.label(), t.relaxation.name()))?;
    // A relaxation not nested by a parameter value is tested against the
    // current model's own fit.
    let reference = t.reference.unwrap_or(parent.objective);
    let test = RatioTest::of(reference, &s.summary, parent.n_estimated);
    let nested = candidates::nested(t.relaxation);
    let outcome = if t.reference.is_some() && test.gain < -candidates::NESTING_SLACK {
        CandidateOutcome::FailedFit
    } else if !nested && test.gain < -candidates::NESTING_SLACK {
        CandidateOutcome::WorseNotNested
    } else if !refused.is_empty() {
        CandidateOutcome::Refused
    } else if test.passes(level) {
        // Chosen or beaten: decided once the step has seen them all.
        CandidateOutcome::Beaten
    } else {
        CandidateOutcome::NotSignificant
    };
    let reference_aic = reference + 2.0 * parent.n_estimated as f64;
    let candidate = Candidate {
        relaxation: name,
        aic: s.summary.aic,
        fitted: true,
        delta_aic: s.summary.aic - reference_aic,
        nested,
        refused,
        test: Some(test),
        outcome,
        swapped_out: dropped.iter().map(|r| r.name().to_string()).collect(),
    };
    let eligible = (outcome == CandidateOutcome::Beaten).then(|| Accepted {
        relaxation: t.relaxation,
        spec: t.spec,
        solved: s,
        test,
        swapped_out: dropped.to_vec(),
    });
    Ok(Assessed {
        candidate,
        eligible,
    })
}

/// Outcomes once the step has chosen: the chosen one, and which refused
/// ones would have passed (the trail says why they were not taken).
fn mark_outcomes(choice: &mut StepChoice, level: f64) {
    let chosen_aic = choice.accepted.as_ref().map(|a| a.solved.summary.aic);
    let mut marked = false;
    for c in &mut choice.candidates {
        let passes = c.test.is_some_and(|t| t.passes(level));
        match c.outcome {
            CandidateOutcome::Beaten if !marked && chosen_aic == Some(c.aic) => {
                c.outcome = CandidateOutcome::Chosen;
                marked = true;
            }
            CandidateOutcome::Refused if passes => {
                choice.refused_better.push(format!(
                    "{} would pass the test (p = {:.1e}) but is refused: {}",
                    c.relaxation,
                    c.test.map_or(f64::NAN, |t| t.p_value),
                    c.refused
                        .iter()
                        .map(Objection::sentence)
                        .collect::<Vec<_>>()
                        .join("; ")
                ));
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_level_is_the_five_percent_point_of_chi_square() {
        // chi-square(1) at 5 %: 3.841 (tables); chi-square(2): 5.991.
        let p = |x: f64, dof: f64| crate::dist::chi_square_upper_p(x, dof);
        assert!(p(3.8415, 1.0) < super::SELECTION_LEVEL && p(3.8410, 1.0) > super::SELECTION_LEVEL);
        assert!(p(5.9915, 2.0) < super::SELECTION_LEVEL && p(5.9910, 2.0) > super::SELECTION_LEVEL);
    }
}
