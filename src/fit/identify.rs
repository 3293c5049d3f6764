//! From a dataset to a dynamic fit: choose runs, weights, starting values from
//! physics, run the fitter, and gather the result in the JSON form of
//! `fits/<dataset>/<model>.json`.

mod bobs;
mod prepare;
mod starts;

use bobs::*;
pub use bobs::{base_param_name, is_labelled, per_bob_k, BobK, PerBobK, BOB_PARAMS, PER_BOB_LEVEL};
pub use prepare::*;

use super::dynamic::{
    fit_dynamic, ChannelData, DynamicFit, DynamicOptions, FitSetup, MarkerOffset, Observation,
    ParamLimit, Prior, RunData,
};
use super::{FitError, RobustLoss};
use crate::data::{Channel, Dataset, Role, Run, RunBob, RunKind};
use crate::model::params::{check_names, rig_value};
use crate::model::{Model, SpringPendulum};
use crate::signal::median;
use crate::signal::{dominant_frequency_hz, noise_floor};
use serde::Serialize;
use std::collections::BTreeMap;

/// Why a fit could not start.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    /// A requested run does not exist.
    #[error("dataset has no run '{0}' (it has {1})")]
    NoSuchRun(String, String),
    /// No run to fit.
    #[error("no runs to fit: {0}")]
    NoRuns(String),
    /// Rig constants missing.
    #[error("{0}")]
    MissingRig(String),
    /// Parameter names wrong.
    #[error(transparent)]
    Param(#[from] crate::model::params::ParamError),
    /// A start value cannot be found.
    #[error("no starting value for {0}: {1}")]
    NoStart(String, String),
    /// The solver refused the setup.
    #[error(transparent)]
    Fit(#[from] FitError),
}

/// What to fit, as a user asks for it.
#[derive(Debug, Clone)]
pub struct IdentifyRequest {
    /// Model to fit.
    pub model: SpringPendulum,
    /// Runs by name; empty: the dataset's estimation runs (see [`estimation_runs`]).
    pub runs: Vec<String>,
    /// Free parameters; `None`: every non-rig parameter of the model.
    pub free: Option<Vec<String>>,
    /// Values to hold or start from (`--fix`, `--start`): name, value.
    pub values: Vec<(String, f64)>,
    /// Fit a constant offset per run and channel.
    pub offsets: bool,
    /// Priors (e.g. the pull-test calibration) by parameter name: mean, sd.
    pub priors: Vec<(String, f64, f64)>,
    /// Noise per channel (`stretch_m`, `angle_rad`); missing ones are estimated from the data.
    pub noise: BTreeMap<Channel, f64>,
    /// Robust loss against drop-outs.
    pub loss: RobustLoss,
    /// Sensor latencies (estimated or held), shared by all runs.
    pub latency: Vec<super::dynamic::Latency>,
    /// Fitter options.
    pub options: DynamicOptions,
}

/// Runs used for estimation by default: those declared `role = "estimate"`;
/// else every free run but the last (held out for validation); else all runs.
pub fn estimation_runs(ds: &Dataset) -> Vec<String> {
    let declared: Vec<String> = ds
        .runs
        .iter()
        .filter(|r| r.meta.role == Some(Role::Estimate))
        .map(|r| r.name.clone())
        .collect();
    if !declared.is_empty() {
        return declared;
    }
    // A run declared for validation is never estimated from by default.
    let held_out = |r: &&Run| r.meta.role == Some(Role::Validate);
    let free: Vec<String> = ds
        .runs
        .iter()
        .filter(|r| !held_out(r) && matches!(r.meta.kind, None | Some(RunKind::Free)))
        .map(|r| r.name.clone())
        .collect();
    let any_held_out = ds.runs.iter().any(|r| held_out(&r));
    if free.len() >= 2 && !any_held_out {
        return free[..free.len() - 1].to_vec();
    }
    if !free.is_empty() && any_held_out {
        return free;
    }
    ds.runs
        .iter()
        .filter(|r| !held_out(r))
        .map(|r| r.name.clone())
        .collect()
}

/// A parameter in the JSON output: the one estimate shape of every command.
pub type ParamOut = crate::estimate::Estimate;

/// Initial state in the JSON output.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct InitialOut {
    /// r(0) [m]
    pub r: f64,
    /// theta(0) [rad]
    pub theta: f64,
    /// r'(0) [m/s]
    pub r_dot: f64,
    /// theta'(0) [rad/s]
    pub theta_dot: f64,
    /// phi(0) [rad]: the hinged bob's angle (models with `hinged-bob`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phi: Option<f64>,
    /// phi'(0) [rad/s] (models with `hinged-bob`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phi_dot: Option<f64>,
    /// Which were estimated.
    pub estimated: Vec<String>,
}

/// Provenance of a result.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct Provenance {
    /// Toolkit version.
    pub toolkit_version: String,
    /// SHA-256 of every input file.
    pub input_sha256: BTreeMap<String, String>,
    /// Options as given.
    pub options: BTreeMap<String, String>,
}

/// `fits/<dataset>/<model>.json`.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct FitSummary {
    /// Dataset name.
    pub dataset: String,
    /// Model name.
    pub model: String,
    /// Runs fitted.
    pub runs: Vec<String>,
    /// Parameters in model order.
    pub parameters: BTreeMap<String, ParamOut>,
    /// Parameter order (JSON objects are unordered).
    pub parameter_order: Vec<String>,
    /// Per run.
    pub initial_states: BTreeMap<String, InitialOut>,
    /// Per run and channel offsets (when fitted).
    pub offsets: BTreeMap<String, BTreeMap<Channel, f64>>,
    /// Sensor latency per channel [s], when estimated.
    pub latency: BTreeMap<Channel, ParamOut>,
    /// The camera marker's offset beyond the spring's end [m] (camera runs only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub marker_m: Option<ParamOut>,
    /// Rig constants that were fitted because rig.toml does not give them
    /// (e.g. `m_s` without `[rig] spring_mass_kg`).
    pub fitted_rig_constants: Vec<String>,
    /// Bounds from measured geometry that the fit respected, with their source.
    pub limits: Vec<super::dynamic::ParamLimit>,
    /// Noise level per channel used as weight (median over runs).
    pub noise: BTreeMap<Channel, f64>,
    /// Per run and channel noise used.
    pub noise_per_run: BTreeMap<String, BTreeMap<Channel, f64>>,
    /// `chi_square / 2` of the weighted residuals.
    pub cost: f64,
    /// `sum (r/sigma)^2`.
    pub chi_square: f64,
    /// Reduced chi-square `chi_square / (n - p)` over the samples the loss did not
    /// down-weight (all samples without a robust loss).
    pub reduced_chi_square: f64,
    /// The minimised objective `sum rho(r^2)` (equals `chi_square` without a robust loss).
    pub objective: f64,
    /// Samples the reduced chi-square counts.
    pub n_inliers: usize,
    /// Samples (residuals from data, priors excluded).
    pub n_samples: usize,
    /// Estimated decision variables (parameters, initial states, offsets).
    pub n_estimated: usize,
    /// AIC = objective + 2 p (noise levels known, so the chi-square form; with a
    /// robust loss the objective replaces chi-square, so drop-outs do not swamp it).
    pub aic: f64,
    /// BIC = objective + p ln n.
    pub bic: f64,
    /// Names of the free physical parameters, the order of `correlation`.
    pub correlation_order: Vec<String>,
    /// Correlation matrix of the free physical parameters.
    pub correlation: Vec<Vec<f64>>,
    /// Condition number of the column-scaled Jacobian (all decision variables).
    pub condition_number: f64,
    /// Plain warnings: unidentifiable parameters, degeneracies, parameters at a bound.
    pub warnings: Vec<String>,
    /// Solver iterations over all continuation stages.
    pub iterations: u64,
    /// Evaluations (simulations) over all stages.
    pub evaluations: usize,
    /// Failed evaluations (rejected steps) with reasons.
    #[serde(serialize_with = "super::failed_evaluations_as_text")]
    #[schemars(with = "Vec<String>")]
    pub failed_evaluations: Vec<super::FailedEvaluation>,
    /// Whether the final stage converged.
    pub converged: bool,
    /// Why the final stage stopped.
    #[serde(serialize_with = "super::termination_as_text")]
    #[schemars(with = "String")]
    pub termination: super::Termination,
    /// Residuals down-weighted by the robust loss.
    pub downweighted_samples: usize,
    /// Continuation trail.
    pub stages: Vec<super::dynamic::StageReport>,
    /// Bootstrap percentile intervals, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bootstrap: Option<super::bootstrap::BootstrapSummary>,
    /// Identifiability judged at the start point, before fitting, when checked.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prefit: Option<super::prefit::PreFit>,
    /// Profile-likelihood intervals of every free parameter, when computed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub profiles: Option<super::profile::Profiles>,
    /// Standard errors of the free physical parameters from the time-block
    /// sandwich covariance ([`super::sandwich`]): they hold when the
    /// residuals are coloured (an inadequate model), where `std_err` does not.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub robust_std_err: BTreeMap<String, f64>,
    /// Runs that started in the experimenter's hand: where each was
    /// released and whether the frames before it were left out.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hand_held_start: Vec<crate::data::release::HandStart>,
    /// The starts tried (camera runs): the fit checked against the first
    /// cycle, restarts when it did not follow it, how many agreed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub multistart: Option<super::dynamic::MultiStart>,
    /// Several bobs on one spring: k of each bob's runs fitted alone beside
    /// the joint value, and which bobs disagree ([`per_bob_k`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub per_bob_k: Option<PerBobK>,
    /// Each prior against the data: its tension in standard errors
    /// ([`super::prior_tension`]); a conflicting one puts the estimates in
    /// question.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub prior_tension: Vec<super::prior_tension::PriorTension>,
    /// Channels on a grid whose rounding set their noise floor
    /// (`step / sqrt(12)`, above what their differences show).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub quantised: Vec<QuantisedChannel>,
    /// Where the inputs came from.
    pub provenance: Provenance,
}

/// The sandwich standard errors of the free physical parameters (see
/// [`super::sandwich`]): each run cut into time blocks across its channels,
/// each prior row a block of its own.
fn robust_std_errors(
    req: &IdentifyRequest,
    prepared: &Prepared,
    fit: &DynamicFit,
) -> BTreeMap<String, f64> {
    use super::sandwich::{block_sandwich, BLOCKS_PER_RUN};
    let r = &fit.result;
    let Some(jacobian) = r.jacobian.as_ref().map(|j| j.to_dense()) else {
        return BTreeMap::new();
    };
    let m = r.residuals.len();
    let mut cluster = Vec::with_capacity(m);
    for (ri, run) in prepared.setup.runs.iter().enumerate() {
        let n = run.time_s.len().max(1);
        for _ in &run.channels {
            cluster.extend((0..n).map(|k| ri * BLOCKS_PER_RUN + k * BLOCKS_PER_RUN / n));
        }
    }
    let mut next = prepared.setup.runs.len() * BLOCKS_PER_RUN;
    while cluster.len() < m {
        cluster.push(next);
        next += 1;
    }
    if cluster.len() != m || jacobian.nrows() != m {
        return BTreeMap::new();
    }
    let weights: Vec<f64> = r.residuals.iter().map(|v| req.loss.rho(v * v).1).collect();
    let cols: Vec<usize> = (0..jacobian.ncols())
        .filter(|&c| r.at_bound.get(c).is_some_and(|b| b.is_none()))
        .collect();
    let Some(cov) = block_sandwich(&jacobian, &r.residuals, &weights, &cluster, next, &cols) else {
        return BTreeMap::new();
    };
    let specs = req.model.parameters();
    fit.layout
        .free
        .iter()
        .enumerate()
        .filter_map(|(c, &j)| {
            let i = cols.iter().position(|&cc| cc == c)?;
            let v = cov[(i, i)];
            (v.is_finite() && v >= 0.0).then(|| (specs[j].name.to_string(), v.sqrt()))
        })
        .collect()
}

/// The channel of a latency's parameter name ("latency of stretch_m"), the
/// name profiles and interval warnings give it.
pub fn latency_channel(name: &str) -> Option<Channel> {
    name.strip_prefix("latency of ")?.parse().ok()
}

impl FitSummary {
    /// Put profiles into the summary: each profiled parameter's
    /// `ci95_profile` and `identifiability`, a parameter without a two-sided
    /// profile interval loses its Wald interval (it would be presented as
    /// valid), and warnings where the interval kinds disagree.
    pub fn attach_profiles(&mut self, profiles: super::profile::Profiles) {
        for p in &profiles.profiles {
            let out = match latency_channel(&p.name) {
                Some(channel) => self.latency.get_mut(&channel),
                None => self.parameters.get_mut(&p.name),
            };
            if let Some(out) = out {
                out.ci95_profile = Some(p.ci95);
                out.identifiability = Some(p.identifiability);
                if p.identifiability != super::profile::Identifiability::Identifiable {
                    out.ci95 = None;
                }
            }
        }
        if let Some(b) = profiles.better_minimum {
            self.warnings.push(format!(
                "a profile found a lower objective ({b:.6e}) than the fit's ({:.6e}): the fit stopped short of its \
                 minimum; the profile deltas are measured from the lower one",
                self.objective
            ));
        }
        self.profiles = Some(profiles);
        self.refresh_interval_warnings();
    }

    /// Warnings where Wald, profile and bootstrap widths disagree (call again
    /// after attaching a bootstrap); earlier such warnings are replaced.
    pub fn refresh_interval_warnings(&mut self) {
        let marker = |w: &String| w.starts_with("interval: ");
        self.warnings.retain(|w| !marker(w));
        let mut names: Vec<String> = self.parameter_order.clone();
        names.extend(self.latency.keys().map(|c| format!("latency of {c}")));
        for name in names {
            let out = match latency_channel(&name) {
                Some(c) => self.latency.get(&c),
                None => self.parameters.get(&name),
            };
            let Some(out) = out.filter(|o| o.is_free()) else {
                continue;
            };
            let profile = self
                .profiles
                .as_ref()
                .and_then(|ps| ps.profiles.iter().find(|p| p.name == name));
            let boot = self
                .bootstrap
                .as_ref()
                .and_then(|b| b.intervals.get(&name))
                .map(|i| [i.lo, i.hi]);
            for w in super::profile::width_warnings(&name, out.ci95, profile, boot) {
                self.warnings.push(format!("interval: {w}"));
            }
        }
    }
}

/// Name of the camera's marker offset in `--fix`, `--start`, `--free` and the JSON.
pub const MARKER: &str = "marker_m";

/// Stretch r and angle theta a camera track shows, for start values: the
/// marker at distance `reach` = l + marker_m from the pivot along the spring.
pub fn camera_polar(x: &[f64], y: &[f64], pivot: (f64, f64), reach: f64) -> (Vec<f64>, Vec<f64>) {
    x.iter()
        .zip(y)
        .map(|(x, y)| {
            let (dx, dy) = (x - pivot.0, y - pivot.1);
            (dx.hypot(dy) - reach, dx.atan2(-dy))
        })
        .unzip()
}

/// Bounds from the bob's measured size (rig.toml `[bob] size_m`): the centre of
/// mass lies within the bob, `0 <= d_cm <= size`, and a body's radius of
/// gyration about its centre is at most its size, `I_cm <= m size^2`.
pub fn geometry_limits(model: &SpringPendulum, ds: &Dataset) -> Vec<ParamLimit> {
    let (Some(size), Some(m)) = (ds.bob.size_m, ds.rig.mass_kg) else {
        return vec![];
    };
    let source = format!("the bob's size {size} m ([bob] size_m)");
    let mut out = vec![];
    // The centre within the bob's size of the spring's end (or of the hook),
    // the radius of gyration at most that size.
    for (name, upper) in [
        ("d_cm", size),
        ("I_cm", m * size * size),
        ("d_h", size),
        ("I_h", m * size * size),
    ] {
        if let Some(param) = model.param_index(name) {
            out.push(ParamLimit {
                param,
                lower: 0.0,
                upper,
                source: source.clone(),
            });
        }
    }
    out
}

/// Solve a prepared fit.
pub fn solve(
    model: &SpringPendulum,
    prepared: &Prepared,
    req: &IdentifyRequest,
) -> Result<DynamicFit, IdentifyError> {
    let mut options = req.options.clone();
    options.lm.loss = req.loss;
    Ok(starts::fit_checked(model, &prepared.setup, &options)?)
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
        let std_err = col.and_then(se);
        parameters.insert(
            spec.name.to_string(),
            ParamOut {
                value: fit.params[j],
                std_err,
                ci95: std_err.map(|s| [fit.params[j] - t * s, fit.params[j] + t * s]),
                unit: spec.unit.to_string(),
                ci95_profile: None,
                free: Some(col.is_some()),
                meaning: None,
                identifiability: None,
            },
        );
    }
    let mut parameter_order: Vec<String> = specs.iter().map(|s| s.name.to_string()).collect();
    // Several bobs: each bob's own terms beside the spring's, and the base
    // slots (the rig's bob) said to stand for nothing when no run carried it.
    let labelled = labelled_estimates(model, &prepared.setup, fit, &se, t);
    let mut warnings_extra: Vec<String> = vec![];
    if prepared.setup.runs.iter().all(|r| r.bob.is_some()) {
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
    for (name, out) in &labelled {
        if let Some(sentence) = scale_sentence(name, out) {
            warnings_extra.push(sentence);
        }
    }
    for (name, out) in labelled {
        parameter_order.push(name.clone());
        parameters.insert(name, out);
    }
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
            if req.offsets {
                off.insert(ch.name, fit.offsets[ri][ci]);
            }
        }
        noise_per_run.insert(run.name.clone(), per);
        if req.offsets {
            offsets.insert(run.name.clone(), off);
        }
    }
    let noise = noise_lists
        .into_iter()
        .map(|(k, v)| (k, median(&v)))
        .collect();
    let mut latency = BTreeMap::new();
    for &(i, c) in &fit.layout.latency {
        let value = fit.latencies[i];
        let std_err = se(c);
        latency.insert(
            prepared.setup.latency[i].channel,
            ParamOut {
                value,
                std_err,
                ci95: std_err.map(|s| [value - t * s, value + t * s]),
                unit: "s".into(),
                ci95_profile: None,
                free: Some(true),
                meaning: None,
                identifiability: None,
            },
        );
    }

    let marker_m = prepared.setup.marker.as_ref().map(|m| {
        let value = fit.solved.marker.as_ref().map_or(m.value, |s| s.value);
        let std_err = fit.layout.marker.and_then(se);
        ParamOut {
            value,
            std_err,
            ci95: std_err.map(|s| [value - t * s, value + t * s]),
            unit: "m".into(),
            free: m.free.into(),
            ci95_profile: None,
            identifiability: None,
            meaning: None,
        }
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
    let col_name = |c: usize| -> String {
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
    };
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
                super::BoundSide::Lower => "lower",
                super::BoundSide::Upper => "upper",
            };
            warnings.push(format!(
                "{} sits on its {side} bound{source}: held there, so it has no Wald interval (a profile interval, when computed, is one-sided there).",
                col_name(c)
            ));
        }
    }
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
    let prior_tension =
        super::prior_tension::prior_tensions(&prepared.setup, fit, &|j| specs[j].name.to_string());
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
    let mut options = BTreeMap::new();
    options.insert("model".into(), model.name());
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
    FitSummary {
        dataset: ds.name.clone(),
        model: model.name(),
        runs: prepared.setup.runs.iter().map(|r| r.name.clone()).collect(),
        parameters,
        parameter_order,
        initial_states,
        offsets,
        latency,
        marker_m,
        fitted_rig_constants,
        limits: prepared.setup.limits.clone(),
        noise,
        noise_per_run,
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
            options,
        },
    }
}
