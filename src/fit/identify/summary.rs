//! The JSON summary of a solved fit: estimates with their intervals, each
//! run's initial state, offsets and noise, the correlations, and the
//! warnings a reader must see beside the numbers.

use super::*;

/// A fitted value with its Wald interval (`t` standard errors either side).
fn estimate(value: f64, std_err: Option<f64>, unit: &str, free: Option<bool>, t: f64) -> ParamOut {
    ParamOut {
        value,
        std_err,
        ci95: std_err.map(|s| [value - t * s, value + t * s]),
        unit: unit.into(),
        ci95_profile: None,
        free,
        meaning: None,
        identifiability: None,
    }
}

/// Gather the JSON summary of a solved fit.
pub fn summarise(
    ds: &Dataset,
    req: &IdentifyRequest,
    prepared: &Prepared,
    fit: &DynamicFit,
) -> FitSummary {
    let model = &req.model;
    let specs = model.parameters();
    let r = &fit.result;
    let n_params = fit.layout.n;
    let n_samples: usize = prepared
        .setup
        .runs
        .iter()
        .map(|run| run.time_s.len() * run.channels.len())
        .sum();
    let dof = n_samples.saturating_sub(n_params).max(1);
    let t = crate::dist::t975(dof);
    let se = |c: usize| r.uncertainty.as_ref().and_then(|u| u.standard_errors[c]);
    let mut parameters = BTreeMap::new();
    for (j, spec) in specs.iter().enumerate() {
        let col = fit.layout.free.iter().position(|&f| f == j);
        parameters.insert(
            spec.name.to_string(),
            estimate(
                fit.params[j],
                col.and_then(se),
                spec.unit,
                Some(col.is_some()),
                t,
            ),
        );
    }
    let mut parameter_order: Vec<String> = specs.iter().map(|s| s.name.to_string()).collect();
    // Several bobs: each bob's own terms beside the spring's, and the base
    // slots (the rig's bob) said to stand for nothing when no run carried it.
    let labelled = labelled_estimates(model, &prepared.setup, fit, &se, t);
    mark_unused_base_slots(&mut parameters, prepared, model);
    let warnings_extra: Vec<String> = labelled
        .iter()
        .filter_map(|(name, out)| scale_sentence(name, out))
        .collect();
    for (name, out) in labelled {
        parameter_order.push(name.clone());
        parameters.insert(name, out);
    }
    let per_run = per_run(model, prepared, fit, req.offsets);
    let latency = latency_estimates(prepared, fit, &se, t);
    let marker_m = prepared.setup.marker.as_ref().map(|m| {
        let value = fit.solved.marker.as_ref().map_or(m.value, |s| s.value);
        estimate(value, fit.layout.marker.and_then(se), "m", m.free.into(), t)
    });
    let fitted_rig_constants: Vec<String> = fit
        .layout
        .free
        .iter()
        .filter(|&&j| specs[j].rig_constant)
        .map(|&j| specs[j].name.to_string())
        .collect();

    let mut warnings = prepared.warnings.clone();
    warnings.extend(warnings_extra);
    let free_cols: Vec<usize> = (0..fit.layout.free.len()).collect();
    let correlation = r
        .uncertainty
        .as_ref()
        .map(|u| {
            free_cols
                .iter()
                .map(|&a| free_cols.iter().map(|&b| u.correlation[a][b]).collect())
                .collect()
        })
        .unwrap_or_default();
    let cond = r
        .uncertainty
        .as_ref()
        .map_or(f64::INFINITY, |u| u.condition_number);
    solution_warnings(ds, prepared, fit, model, &mut warnings);
    let prior_tension = super::super::prior_tension::prior_tensions(&prepared.setup, fit, &|j| {
        specs[j].name.to_string()
    });
    warnings.extend(prior_tension.iter().filter_map(|t| t.sentence()));
    let p = n_params as f64;
    let n_data_rows = n_samples;
    let inlier_chi: Vec<f64> = r
        .residuals
        .iter()
        .take(n_data_rows)
        .filter(|v| !req.loss.is_downweighted(**v))
        .map(|v| v * v)
        .collect();
    let n_inliers = inlier_chi.len();
    let objective = 2.0 * r.robust_cost;
    FitSummary {
        dataset: ds.name.clone(),
        model: model.name(),
        runs: prepared.setup.runs.iter().map(|r| r.name.clone()).collect(),
        parameters,
        parameter_order,
        initial_states: per_run.initial_states,
        offsets: per_run.offsets,
        latency,
        marker_m,
        fitted_rig_constants,
        limits: prepared.setup.limits.clone(),
        noise: per_run.noise,
        noise_per_run: per_run.noise_per_run,
        cost: r.cost,
        chi_square: r.chi_square,
        reduced_chi_square: inlier_chi.iter().sum::<f64>()
            / n_inliers.saturating_sub(n_params).max(1) as f64,
        objective,
        n_inliers,
        n_samples,
        n_estimated: n_params,
        aic: objective + 2.0 * p,
        bic: objective + p * (n_samples as f64).ln(),
        correlation_order: fit
            .layout
            .free
            .iter()
            .map(|&j| specs[j].name.to_string())
            .collect(),
        correlation,
        condition_number: cond,
        warnings,
        on_bound: on_bound(prepared, fit, model),
        iterations: fit.total_iterations,
        evaluations: fit.total_evaluations,
        failed_evaluations: r.failed_evaluations.clone(),
        converged: r.converged,
        termination: r.termination,
        downweighted_samples: r.downweighted,
        stages: fit.stages.clone(),
        bootstrap: None,
        prefit: None,
        profiles: None,
        robust_std_err: robust_std_errors(req, prepared, fit),
        hand_held_start: ds
            .hand_starts
            .iter()
            .filter(|h| prepared.setup.runs.iter().any(|r| r.name == h.run))
            .cloned()
            .collect(),
        multistart: fit.multistart.clone(),
        per_bob_k: None,
        prior_tension,
        quantised: prepared.quantised.clone(),
        provenance: Provenance {
            toolkit_version: crate::io::toolkit_version(),
            input_sha256: ds.input_sha256.clone(),
            options: fit_options(req, prepared),
        },
    }
}

/// Every run carried its own bob: the rig's bob's slots stand for nothing,
/// and say so.
fn mark_unused_base_slots(
    parameters: &mut BTreeMap<String, ParamOut>,
    prepared: &Prepared,
    model: &SpringPendulum,
) {
    if !prepared.setup.runs.iter().all(|r| r.bob.is_some()) {
        return;
    }
    let specs = model.parameters();
    if let Some(set) = &prepared.setup.bobs {
        for &j in &set.params {
            if let Some(p) = parameters.get_mut(specs[j].name) {
                p.std_err = None;
                p.ci95 = None;
                p.free = Some(false);
                p.meaning = Some(format!(
                    "not used: every run carried its own bob (see {}@<bob>)",
                    specs[j].name
                ));
            }
        }
    }
}

/// Each run's fitted initial state, offsets and noise floors.
struct PerRun {
    initial_states: BTreeMap<String, InitialOut>,
    offsets: BTreeMap<String, BTreeMap<Channel, f64>>,
    noise_per_run: BTreeMap<String, BTreeMap<Channel, f64>>,
    /// The median over the runs of each channel's noise floor.
    noise: BTreeMap<Channel, f64>,
}

fn per_run(
    model: &SpringPendulum,
    prepared: &Prepared,
    fit: &DynamicFit,
    with_offsets: bool,
) -> PerRun {
    let mut initial_states = BTreeMap::new();
    let mut offsets = BTreeMap::new();
    let mut noise_per_run = BTreeMap::new();
    let mut noise_lists: BTreeMap<Channel, Vec<f64>> = BTreeMap::new();
    for (ri, run) in prepared.setup.runs.iter().enumerate() {
        let x = &fit.initial_states[ri];
        let names = model.state_names();
        initial_states.insert(
            run.name.clone(),
            InitialOut {
                r: x[0],
                theta: x[1],
                r_dot: x[2],
                theta_dot: x[3],
                phi: x.get(4).copied(),
                phi_dot: x.get(5).copied(),
                estimated: run
                    .initial_free
                    .iter()
                    .enumerate()
                    .filter(|(_, f)| **f)
                    .map(|(i, _)| names[i].to_string())
                    .collect(),
            },
        );
        let mut per = BTreeMap::new();
        let mut off = BTreeMap::new();
        for (ci, ch) in run.channels.iter().enumerate() {
            per.insert(ch.name, ch.sigma);
            noise_lists.entry(ch.name).or_default().push(ch.sigma);
            if with_offsets {
                off.insert(ch.name, fit.offsets[ri][ci]);
            }
        }
        noise_per_run.insert(run.name.clone(), per);
        if with_offsets {
            offsets.insert(run.name.clone(), off);
        }
    }
    let noise = noise_lists
        .into_iter()
        .map(|(k, v)| (k, median(&v)))
        .collect();
    PerRun {
        initial_states,
        offsets,
        noise_per_run,
        noise,
    }
}

/// The estimated latency of each channel that has one.
fn latency_estimates(
    prepared: &Prepared,
    fit: &DynamicFit,
    se: &dyn Fn(usize) -> Option<f64>,
    t: f64,
) -> BTreeMap<Channel, ParamOut> {
    let mut latency = BTreeMap::new();
    for &(i, c) in &fit.layout.latency {
        latency.insert(
            prepared.setup.latency[i].channel,
            estimate(fit.latencies[i], se(c), "s", Some(true), t),
        );
    }
    latency
}

/// The name of the solver's column `c` in a warning.
fn column_name(prepared: &Prepared, fit: &DynamicFit, model: &SpringPendulum, c: usize) -> String {
    let specs = model.parameters();
    if c < fit.layout.free.len() {
        return specs[fit.layout.free[c]].name.to_string();
    }
    if let Some((i, _)) = fit.layout.latency.iter().find(|(_, cc)| *cc == c) {
        return format!("latency of {}", prepared.setup.latency[*i].channel);
    }
    if fit.layout.marker == Some(c) {
        return MARKER.to_string();
    }
    if let Some(name) = labelled_column_name(fit, model, c) {
        return name;
    }
    for (ri, block) in fit.layout.runs.iter().enumerate() {
        let run = &prepared.setup.runs[ri];
        if let Some((i, _)) = block.initial.iter().find(|(_, cc)| *cc == c) {
            return format!("{}.{}", run.name, crate::model::STATE_NAMES[*i]);
        }
        if let Some(ci) = block.offsets.iter().position(|o| *o == Some(c)) {
            return format!("{}.offset_{}", run.name, run.channels[ci].name);
        }
    }
    format!("column {c}")
}

/// What the solution itself says is doubtful: values the data cannot
/// identify, values on a bound, no convergence, no Jacobian.
/// The estimated quantities on a bound, by name, with the side.
fn on_bound(
    prepared: &Prepared,
    fit: &DynamicFit,
    model: &SpringPendulum,
) -> BTreeMap<String, String> {
    let r = &fit.result;
    r.at_bound
        .iter()
        .enumerate()
        .filter_map(|(c, side)| {
            let side = match (*side)? {
                super::super::BoundSide::Lower => "lower",
                super::super::BoundSide::Upper => "upper",
            };
            Some((column_name(prepared, fit, model, c), side.to_string()))
        })
        .collect()
}

fn solution_warnings(
    ds: &Dataset,
    prepared: &Prepared,
    fit: &DynamicFit,
    model: &SpringPendulum,
    warnings: &mut Vec<String>,
) {
    let r = &fit.result;
    let col_name = |c: usize| column_name(prepared, fit, model, c);
    if let Some(u) = &r.uncertainty {
        for (c, why) in &u.not_identifiable {
            warnings.push(format!(
                "{} cannot be identified from these data: {}.",
                col_name(*c),
                why.sentence()
            ));
        }
    }
    for (c, side) in r.at_bound.iter().enumerate() {
        if let Some(side) = side {
            // A bound from measured geometry says where it comes from.
            let source = fit
                .layout
                .free
                .get(c)
                .and_then(|&j| prepared.setup.limits.iter().find(|l| l.param == j))
                .map(|l| format!(" (set by {})", l.source))
                .or_else(|| bob_bound_source(fit, c))
                .or_else(|| {
                    (fit.layout.marker == Some(c) && ds.bob.size_m.is_some()).then(|| {
                        " (the marker is on the bob: within [bob] size_m of the spring's end)"
                            .to_string()
                    })
                })
                .unwrap_or_default();
            let side = match side {
                super::super::BoundSide::Lower => "lower",
                super::super::BoundSide::Upper => "upper",
            };
            warnings.push(format!(
                "{} sits on its {side} bound{source}: held there, so it has no Wald interval (a profile interval, when computed, is one-sided there).",
                col_name(c)
            ));
        }
    }
    warnings.extend(unseen_hook_swing(fit, model));
    if !r.converged {
        warnings.push(format!(
            "the fit did not converge: {}",
            r.termination.text()
        ));
    }
    if let Some(why) = &r.jacobian_failure {
        warnings.push(format!(
            "no standard errors or intervals are given: the Jacobian at the solution could not be computed ({why}); the values are the fit's estimate without uncertainty."
        ));
    }
}

/// Largest standard error of a run's estimated start angle on the hook
/// (`phi`) that goes without a warning [rad] (6 degrees).
const PHI_START_SE_RAD: f64 = 0.1;

/// A warning per filmed run whose bob's start angle on its hook the data do
/// not fix (standard error above [`PHI_START_SE_RAD`], or none). In the bob's
/// own mode the bob turns about a point near its centre, so a marker on the
/// centre hardly sees it (docs/MODEL.md, the hinged bob).
fn unseen_hook_swing(fit: &DynamicFit, model: &SpringPendulum) -> Vec<String> {
    use crate::model::{Feature, Model};
    let Some(u) = &fit.result.uncertainty else {
        return vec![];
    };
    let (Some(marker), Some(d_h)) = (
        fit.solved.marker.as_ref(),
        model.param_index("d_h").map(|j| fit.params[j]),
    ) else {
        return vec![];
    };
    if !model.has(Feature::HingedBob) {
        return vec![];
    }
    let Some(phi) = crate::model::STATE_NAMES.iter().position(|n| *n == "phi") else {
        return vec![];
    };
    let mut out = vec![];
    for (run, block) in fit.solved.runs.iter().zip(&fit.layout.runs) {
        let filmed = run
            .channels
            .iter()
            .any(|c| matches!(c.observes, Observation::MarkerX | Observation::MarkerY));
        let Some(&(_, c)) = block.initial.iter().find(|(i, _)| *i == phi) else {
            continue;
        };
        let se = u.standard_errors.get(c).copied().flatten();
        if !filmed || se.is_some_and(|s| s <= PHI_START_SE_RAD) {
            continue;
        }
        let se = se.map_or("no standard error".to_string(), |s| {
            format!("+- {s:.2} rad")
        });
        out.push(format!(
            "{}: the bob's start angle on its hook (phi = {:.2} rad, {se}) is not fixed by the film, which hardly sees the bob swing about its hook. The marker is {:.3} m from the hook, the bob's centre {:.3} m: in the bob's own mode it turns about a point near its centre, so a marker near the centre barely moves. A marker on the bob's lower edge sees it (docs/MODEL.md, the hinged bob).",
            run.name,
            run.initial[phi],
            marker.value,
            d_h
        ));
    }
    out
}

/// The options of the fit, for its provenance.
fn fit_options(req: &IdentifyRequest, prepared: &Prepared) -> BTreeMap<String, String> {
    let mut options = BTreeMap::new();
    options.insert("model".into(), req.model.name());
    options.insert("free".into(), prepared.free_names.join(","));
    options.insert("offsets".into(), req.offsets.to_string());
    options.insert("loss".into(), format!("{:?}", req.loss));
    options.insert("rtol".into(), format!("{:e}", req.options.tol.rtol));
    options.insert(
        "priors".into(),
        req.priors
            .iter()
            .map(|(n, m, s)| format!("{n}={m}+-{s}"))
            .collect::<Vec<_>>()
            .join(","),
    );
    options
}
