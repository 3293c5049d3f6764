//! From a dataset to a dynamic fit: choose runs, weights, starting values from
//! physics, run the fitter, and gather the result in the JSON form of
//! `fits/<dataset>/<model>.json`.

mod bobs;
mod prepare;
mod starts;
mod summary;

use bobs::*;
pub use bobs::{base_param_name, is_labelled, per_bob_k, BobK, PerBobK, BOB_PARAMS, PER_BOB_LEVEL};
pub use prepare::*;
pub use summary::summarise;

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
    /// Estimated quantities that ended on a bound of their range, with the
    /// side ("lower" or "upper"): the data ask for a value the model's range
    /// forbids, or cannot set it. Empty when none did.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub on_bound: BTreeMap<String, String>,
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
                 minimum, and its estimates are not the minimum's; the profile intervals are measured from the fit's \
                 own objective, so each holds both points and is wider than the minimum's would be",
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

/// Multiples of the critical damping the hinge's viscous loss may reach
/// (see [`hinge_damping_cap`]).
pub const HINGE_DAMPING_RATIO_CAP: f64 = 10.0;

/// Upper bound of the hinge's damping `c_h` [N m s/rad] for a bob of mass `m`
/// [kg] and size `size` [m] under gravity `g` [m/s^2]:
/// [`HINGE_DAMPING_RATIO_CAP`] times the critical damping `2 sqrt(J m g d_h)`
/// of the largest bob the size allows (`J = I_h + m d_h^2 <= 2 m size^2`,
/// `d_h <= size`), so `c_h <= 10 * 2 m sqrt(2 g size^3)`. A hinge damped
/// past it creeps on its hook more slowly than the record shows; its limit is
/// the bob locked on the hook, the `extended-bob` model the search fits on its
/// own. Unbounded, a hinged fit crawled towards that limit, and its fast
/// relaxation `J / c_h` (76 us at c_h = 49 on a 0.35 kg bottle) cost the
/// integrator 275 000 steps per evaluation.
pub fn hinge_damping_cap(m: f64, size: f64, g: f64) -> f64 {
    HINGE_DAMPING_RATIO_CAP * 2.0 * m * (2.0 * g * size.powi(3)).sqrt()
}

/// Bounds from the bob's measured size (rig.toml `[bob] size_m`): the centre of
/// mass lies within the bob, `0 <= d_cm <= size`, a body's radius of gyration
/// about its centre is at most its size, `I_cm <= m size^2`, and a hinge is
/// damped at most [`hinge_damping_cap`].
pub fn geometry_limits(model: &SpringPendulum, ds: &Dataset) -> Vec<ParamLimit> {
    let (Some(size), Some(m)) = (ds.bob.size_m, ds.rig.mass_kg) else {
        return vec![];
    };
    let g = ds.rig.gravity_m_s2.unwrap_or(9.81);
    let source = format!("the bob's size {size} m ([bob] size_m)");
    let mut out = vec![];
    // The centre within the bob's size of the spring's end (or of the hook),
    // the radius of gyration at most that size.
    for (name, upper) in [
        ("d_cm", size),
        ("I_cm", m * size * size),
        ("d_h", size),
        ("I_h", m * size * size),
        ("c_h", hinge_damping_cap(m, size, g)),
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The cap never binds a hinge damped less than ten times critically:
    /// for every bob the size allows (centre within it, radius of gyration at
    /// most it), the cap is at least HINGE_DAMPING_RATIO_CAP times that bob's
    /// own critical damping 2 sqrt(J m g d_h), J = I_h + m d_h^2.
    #[test]
    fn the_hinge_damping_cap_is_ten_critical_dampings_of_the_largest_bob() {
        let (g, m, size) = (9.81, 0.35, 0.14);
        let cap = hinge_damping_cap(m, size, g);
        let mut tightest = f64::INFINITY;
        for i in 1..=20 {
            for j in 0..=20 {
                let d = size * i as f64 / 20.0;
                let inertia = m * size * size * j as f64 / 20.0;
                let critical = 2.0 * ((inertia + m * d * d) * m * g * d).sqrt();
                tightest = tightest.min(cap / critical);
            }
        }
        // The largest bob (d = size, I = m size^2) meets the cap exactly.
        assert!((tightest - HINGE_DAMPING_RATIO_CAP).abs() < 1e-12 * HINGE_DAMPING_RATIO_CAP);
    }
}
