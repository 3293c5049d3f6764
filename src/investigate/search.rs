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

use super::*;
use solver::climb;

mod solver;
mod swaps;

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

/// The fullest models the dataset supports: every relaxation it may try, and
/// where that holds the hinge, the same with the bob fixed to the spring
/// instead (`extended-bob`). The hinge's locked limit is no parameter value
/// (a stiff hook), so a fixed bob is not inside the hinged fullest model and
/// the backward direction starts from each.
fn fullest(ds: &Dataset) -> Vec<(&'static str, ModelSpec)> {
    let every = Relaxation::for_dataset(ds).into_iter().fold(
        ModelSpec {
            model: "design".into(),
            stretch_latency: false,
            held: vec![],
        },
        |s, r| with_relaxation(&s, r),
    );
    let mut out = vec![];
    if model_of(&every).has(Feature::HingedBob) {
        let fixed = with_relaxation(
            &without_relaxation(&every, Relaxation::Switch(Feature::HingedBob)),
            Relaxation::Switch(Feature::ExtendedBob),
        );
        out.push(("backward", every));
        out.push(("backward-fixed-bob", fixed));
    } else {
        out.push(("backward", every));
    }
    out
}

/// Whether the direction that reached `other` replaces the one that reached
/// `current`: an adequate model where `current` has none; of two adequate
/// ones with as many estimated values, the lower AIC; else the simpler one,
/// unless the larger one's gain over it passes the likelihood-ratio test at
/// `level` (the test the climb takes a relaxation by; the two need not be
/// nested by a parameter value, as a relaxation that is not nested is tested
/// in the climb). A model the data support by the search's own rule is not
/// given up for having more parameters.
fn replaces(current: &[ModelStep], other: &[ModelStep], level: f64) -> bool {
    let (Some(a), Some(b)) = (chosen_step(current), chosen_step(other)) else {
        return chosen_step(current).is_none() && chosen_step(other).is_some();
    };
    let (na, nb) = (a.fit.n_estimated, b.fit.n_estimated);
    if na == nb {
        return b.fit.aic < a.fit.aic;
    }
    let (small, large) = if na < nb { (a, b) } else { (b, a) };
    let larger_wins =
        RatioTest::of(small.fit.objective, &large.fit, small.fit.n_estimated).passes(level);
    // `other` replaces when it is the one the rule prefers.
    (larger_wins && nb > na) || (!larger_wins && nb < na)
}

/// Why the reported direction's model is larger than another adequate one,
/// when it is: its likelihood-ratio test against the simplest.
fn why_larger(directions: &[(Direction, Vec<ModelStep>)], taken: usize, level: f64) -> String {
    let Some(t) = chosen_step(&directions[taken].1) else {
        return String::new();
    };
    let simplest = directions
        .iter()
        .filter_map(|(_, steps)| chosen_step(steps))
        .min_by_key(|s| s.fit.n_estimated);
    match simplest {
        Some(s) if s.fit.n_estimated < t.fit.n_estimated => {
            let test = RatioTest::of(s.fit.objective, &t.fit, s.fit.n_estimated);
            format!(
                " (against the simpler {}, its gain of {:.1} in chi-square with {} more estimated values has p = {:.3} < {level})",
                s.spec.label(),
                test.gain,
                test.dof,
                test.p_value
            )
        }
        _ => String::new(),
    }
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
    let mut directions = vec![(summary("forward", &forward), forward)];
    for (name, start) in fullest(setting.ds) {
        match climb(setting, log, start, true) {
            Ok(b) => directions.push((summary(name, &b), b)),
            // The budget is no failure of one direction: nothing is reported.
            Err(e @ InvestigateError::OverBudget(_)) => return Err(e),
            Err(e) => log.notes.push(format!(
                "the {name} search from the fullest model failed ({e}); it is not reported"
            )),
        }
    }
    // The first of the simplest, unless a larger adequate model passes the
    // search's one test against it: forward wins a tie.
    let level = setting.opts.selection_level;
    let mut taken = 0;
    for i in 1..directions.len() {
        if replaces(&directions[taken].1, &directions[i].1, level) {
            taken = i;
        }
    }
    let chosen: Vec<Option<&str>> = directions
        .iter()
        .map(|(d, _)| d.chosen.as_deref())
        .collect();
    if chosen.iter().any(|c| *c != chosen[0]) {
        let said: Vec<String> = directions
            .iter()
            .map(|(d, _)| {
                let from = if d.direction == "forward" {
                    "from the design model"
                } else {
                    "from the fullest model"
                };
                match &d.chosen {
                    Some(c) => format!("{} {from} chose {c}", d.direction),
                    None => format!("{} {from} reached no adequate model", d.direction),
                }
            })
            .collect();
        log.notes.push(format!(
            "the directions of the search disagree: {}; the {} one is reported{}",
            said.join(", "),
            directions[taken].0.direction,
            why_larger(&directions, taken, level)
        ));
    }
    directions[taken].0.reported = true;
    log.directions = directions.iter().map(|(d, _)| d.clone()).collect();
    Ok(directions.swap_remove(taken).1)
}
