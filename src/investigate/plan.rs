//! Planning a fit: the model of a specification, the next candidate, start
//! values seeded from calibrations and decays, and the identification request.

use super::*;
use crate::data::Channel;

pub(super) fn progress(opts: &InvestigateOptions, what: &str) {
    if let Some(f) = opts.progress {
        f(what);
    }
}

pub(super) fn model_of(spec: &ModelSpec) -> SpringPendulum {
    SpringPendulum::from_name(&spec.model).expect("the loop only builds known models")
}

pub(super) fn with_relaxation(spec: &ModelSpec, r: Relaxation) -> ModelSpec {
    match r {
        Relaxation::StretchLatency => ModelSpec {
            model: spec.model.clone(),
            stretch_latency: true,
            held: spec.held.clone(),
        },
        Relaxation::Switch(f) => {
            let mut m = model_of(spec).features().to_vec();
            m.push(f);
            // A switch may replace another (the hinge replaces the fixed
            // extended bob): values held for parameters the new model no
            // longer has go with the replaced switch.
            let relaxed = SpringPendulum::new(&m);
            ModelSpec {
                model: relaxed.name(),
                stretch_latency: spec.stretch_latency,
                held: spec
                    .held
                    .iter()
                    .filter(|(n, _)| relaxed.param_index(n).is_some())
                    .cloned()
                    .collect(),
            }
        }
    }
}

/// The specification without a relaxation (a swap's dropped term, the
/// backward check's removed one); values held for its parameters go with it.
pub(super) fn without_relaxation(spec: &ModelSpec, r: Relaxation) -> ModelSpec {
    let (model, stretch_latency) = match r {
        Relaxation::StretchLatency => (spec.model.clone(), false),
        Relaxation::Switch(f) => {
            let m: Vec<Feature> = model_of(spec)
                .features()
                .iter()
                .copied()
                .filter(|g| *g != f)
                .collect();
            (SpringPendulum::new(&m).name(), spec.stretch_latency)
        }
    };
    let reduced = SpringPendulum::from_name(&model).expect("a model of the hierarchy");
    ModelSpec {
        held: spec
            .held
            .iter()
            .filter(|(n, _)| reduced.param_index(n).is_some())
            .cloned()
            .collect(),
        model,
        stretch_latency,
    }
}

/// The relaxation of `spec` that brings in the model parameter `name`.
pub(super) fn owner_of(spec: &ModelSpec, name: &str) -> Option<Relaxation> {
    let model = model_of(spec);
    model.param_index(name)?;
    model.features().iter().copied().find_map(|f| {
        let r = Relaxation::Switch(f);
        model_of(&without_relaxation(spec, r))
            .param_index(name)
            .is_none()
            .then_some(r)
    })
}

/// A candidate's name in the trail: the relaxation, plus what of it is held.
pub(super) fn candidate_name(r: Relaxation, from: &ModelSpec, next: &ModelSpec) -> String {
    let mut name = r.name().to_string();
    for (p, _) in next.held.iter().filter(|h| !from.held.contains(h)) {
        name.push_str(&format!(" ({p} held)"));
    }
    name
}

/// Whether `spec` has relaxed `r`'s assumption: holds the relaxation or one
/// that generalises it (the hinged bob holds the fixed extended bob as its
/// locked limit, so a hinged model is never offered `extended-bob`).
pub(super) fn has(spec: &ModelSpec, r: Relaxation) -> bool {
    let model = model_of(spec);
    match r {
        Relaxation::Switch(Feature::ExtendedBob) if model.has(Feature::HingedBob) => true,
        _ => holds(spec, r),
    }
}

/// Whether `spec` holds the relaxation `r` itself (a term it can be refitted
/// without).
pub(super) fn holds(spec: &ModelSpec, r: Relaxation) -> bool {
    match r {
        Relaxation::StretchLatency => spec.stretch_latency,
        Relaxation::Switch(f) => model_of(spec).has(f),
    }
}

/// Starting values carried from a previous fit, plus the decay estimates for
/// damping terms the previous model did not have.
pub(super) fn start_values(
    previous: Option<&FitSummary>,
    seeds: &[(String, f64)],
) -> Vec<(String, f64)> {
    let mut v: Vec<(String, f64)> = seeds.to_vec();
    if let Some(prev) = previous {
        for name in &prev.parameter_order {
            let p = &prev.parameters[name];
            if p.is_free() {
                v.retain(|(n, _)| n != name);
                v.push((name.clone(), p.value));
            }
        }
        if let Some(m) = prev.marker_m.as_ref().filter(|m| m.is_free()) {
            v.retain(|(n, _)| n != MARKER);
            v.push((MARKER.to_string(), m.value));
        }
    }
    v
}

/// Physical starting values from the static and decay analyses.
pub(super) fn seeds(pull: Option<&PullFit>, decays: &[DecayResult]) -> Vec<(String, f64)> {
    let mut s = vec![];
    if let Some(p) = pull {
        s.push(("k".to_string(), p.k.value));
        s.push(("Ft".to_string(), p.ft.value));
    }
    for d in decays {
        if let Some(si) = &d.si {
            for v in &si.values {
                if ["c_r", "c_theta", "tau_c"].contains(&v.name.as_str())
                    && v.estimate.value.is_finite()
                    && v.estimate.value > 0.0
                {
                    s.retain(|(n, _)| n != &v.name);
                    s.push((v.name.clone(), v.estimate.value));
                }
            }
        }
    }
    s
}

/// What a fit of the climb estimates. `fit_marker`: the camera marker's
/// offset is estimated too (camera runs without `[camera] marker_m`).
#[allow(clippy::too_many_arguments)]
pub(super) fn request(
    spec: &ModelSpec,
    runs: Vec<String>,
    values: Vec<(String, f64)>,
    free: Option<Vec<String>>,
    latency: Option<f64>,
    fit_marker: bool,
    opts: &InvestigateOptions,
) -> IdentifyRequest {
    let model = model_of(spec);
    // Seeds for terms this model does not have are simply not used.
    let values: Vec<(String, f64)> = values
        .into_iter()
        .filter(|(n, _)| {
            let base = crate::fit::identify::base_param_name(n);
            model.param_index(base).is_some() || base == MARKER || n.starts_with("scale@")
        })
        .collect();
    let latency = if spec.stretch_latency {
        vec![Latency {
            channel: Channel::Stretch,
            seconds: latency.unwrap_or(0.0),
            free: latency.is_none(),
        }]
    } else {
        vec![]
    };
    // `values` are starting values: every non-rig parameter is fitted unless told.
    let free = free.or_else(|| {
        Some(
            model
                .parameters()
                .iter()
                .filter(|s| !s.rig_constant && !spec.held.iter().any(|(n, _)| n == s.name))
                .map(|s| s.name.to_string())
                .chain(fit_marker.then(|| MARKER.to_string()))
                // A spring mass fitted before (not weighed) is started from
                // that fit and fitted again, not held at its start.
                .chain(
                    (model.param_index("m_s").is_some()
                        && values.iter().any(|(n, _)| n == "m_s")
                        && !spec.held.iter().any(|(n, _)| n == "m_s"))
                    .then(|| "m_s".to_string()),
                )
                .collect(),
        )
    });
    // Held parameters take their held value whatever the start values say
    // (the last value given for a name wins).
    let mut values = values;
    values.extend(spec.held.iter().cloned());
    IdentifyRequest {
        model,
        runs,
        free,
        values,
        offsets: false,
        priors: vec![],
        noise: BTreeMap::new(),
        loss: opts.loss,
        latency,
        options: DynamicOptions::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hinge replaces the fixed extended bob: a value held for the
    /// extended bob's inertia goes with it, so the relaxed specification is a
    /// model the loop can build (it used to carry `I_cm` into the hinged
    /// model, and the hinge's screening failed on every step after the
    /// extended bob was taken).
    #[test]
    fn a_replacing_switch_takes_the_replaced_ones_held_values_with_it() {
        let spec = ModelSpec {
            model: "design+air-drag+extended-bob".into(),
            stretch_latency: false,
            held: vec![("I_cm".into(), 0.0), ("c_d".into(), 0.0)],
        };
        let hinged = with_relaxation(&spec, Relaxation::Switch(Feature::HingedBob));
        let model = model_of(&hinged);
        assert!(model.has(Feature::HingedBob) && !model.has(Feature::ExtendedBob));
        assert_eq!(hinged.held, vec![("c_d".to_string(), 0.0)]);
        for (name, _) in &hinged.held {
            assert!(model.param_index(name).is_some(), "{name} held");
        }
    }
}
