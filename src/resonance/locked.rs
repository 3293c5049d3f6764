//! Resonance of a hinged-bob model (`hinged-bob`): analysed with the bob
//! locked to the spring (phi = theta), its locked limit the extended bob with
//! `d_cm = d_h`, `I_cm = I_h` (docs/MODEL.md "the hinged bob"). The bob's own
//! mode on its hook is named beside the swing, not analysed: the 2:1 bounce
//! and swing analysis of this module is of the two-mode system.

use super::{Resonance, ResonanceError, ResonanceInput};
use crate::model::{Feature, Model, SpringPendulum};

/// The parameter of the locked model a hinged model's parameter becomes
/// (`None`: the hook's friction, which a locked bob does not have).
fn locked_name(name: &str) -> Option<&str> {
    match name {
        "d_h" => Some("d_cm"),
        "I_h" => Some("I_cm"),
        "c_h" => None,
        other => Some(other),
    }
}

/// The input with the bob locked, or `None` when the model has no hinge.
pub(super) fn locked(input: &ResonanceInput) -> Option<ResonanceInput> {
    let hinged = &input.model;
    if !hinged.has(Feature::HingedBob) {
        return None;
    }
    let mut features: Vec<Feature> = hinged
        .features()
        .iter()
        .copied()
        .filter(|f| *f != Feature::HingedBob)
        .collect();
    features.push(Feature::ExtendedBob);
    let model = SpringPendulum::new(&features);
    let from = hinged.parameters();
    let index_in_locked = |j: usize| locked_name(from[j].name).and_then(|n| model.param_index(n));
    let mut params = vec![0.0; model.parameters().len()];
    for (j, value) in input.params.iter().enumerate() {
        if let Some(i) = index_in_locked(j) {
            params[i] = *value;
        }
    }
    let covariance = input.covariance.as_ref().map(|c| {
        let kept: Vec<usize> = (0..c.params.len())
            .filter(|&k| index_in_locked(c.params[k]).is_some())
            .collect();
        super::uncertainty::Covariance {
            params: kept
                .iter()
                .map(|&k| index_in_locked(c.params[k]).expect("kept"))
                .collect(),
            std_err: kept.iter().map(|&k| c.std_err[k]).collect(),
            correlation: kept
                .iter()
                .map(|&a| kept.iter().map(|&b| c.correlation[a][b]).collect())
                .collect(),
            lower: kept.iter().map(|&k| c.lower[k]).collect(),
        }
    });
    Some(ResonanceInput {
        model,
        params,
        covariance,
        amplitudes_m: input.amplitudes_m.clone(),
        runs: input.runs.clone(),
        tongue_points: input.tongue_points,
    })
}

/// Analyse a hinged model locked, and say so in the notes.
pub(super) fn analyse_locked(
    input: &ResonanceInput,
    locked: &ResonanceInput,
) -> Result<Resonance, ResonanceError> {
    let mut out = super::analyse(locked)?;
    let modes = input.model.hinge_modes(&input.params);
    let mode_words = match modes {
        Some((swing, bob)) => format!(
            "; linearised with the hook free, the swing is at {:.3} Hz and the bob's own mode at {:.3} Hz",
            swing / std::f64::consts::TAU,
            bob / std::f64::consts::TAU
        ),
        None => String::new(),
    };
    out.report.notes.insert(
        0,
        format!(
            "The hinged bob is treated as locked to the spring (phi = theta): every number here is of {} \
             (d_cm = d_h, I_cm = I_h, the hook's friction c_h left out), the two-mode bounce and swing; \
             the bob's own mode on its hook, which can couple 1:1 or 2:1 with the swing, is not analysed{}, \
             and the runs are predicted with the bob locked.",
            locked.model.name(),
            mode_words
        ),
    );
    Ok(out)
}
