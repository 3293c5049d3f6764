//! Experiment design: the next run that most shrinks the intervals a user cares
//! about, within the rig's limits.
//!
//! The runs so far give the Fisher information at the current estimates (from
//! the fitter's exact forward sensitivities, priors included, see [`info`]). A
//! candidate run (release state, duration, sample rate, recorded channels) adds
//! its own information; the predicted covariance is the inverse of the sum. The
//! candidates are ranked by D-, A-, E-optimality or a target criterion (the
//! largest predicted relative half-width of named parameters). The landscape is
//! rugged near the 2:1 resonance, so the search is global: a grid over the
//! release box, then pattern-search refinement from the best few points, all in
//! parallel. [`verify`] checks a prediction by Monte-Carlo refits.

pub mod info;
pub mod report;
pub mod search;
pub mod verify;

pub use search::{
    remedies, score, search, Evaluated, Remedy, Scored, SearchOptions, SearchOutcome, Source,
};

use crate::data::Channel;
use crate::data::Limits;
use crate::dist::t975;
use crate::fit::dynamic::{ChannelData, DynamicFit, FitSetup, Observation, RunData};
use crate::fit::RobustLoss;
use crate::model::{Model, SpringPendulum};
use crate::sim::{simulate, Tolerances};
use nalgebra::DMatrix;
use serde::Serialize;
use std::collections::BTreeMap;

/// Why a plan cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The information of the runs so far could not be computed.
    #[error("information of the runs so far: {0}")]
    Information(String),
    /// A target or channel name is wrong.
    #[error("{0}")]
    BadRequest(String),
    /// The Monte-Carlo check would run, or ran, past its time budget.
    #[error(transparent)]
    OverBudget(#[from] crate::budget::OverBudget),
}

/// A candidate run: how to release the rig and what to record.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Design {
    /// Release stretch r(0) [m].
    pub r0: f64,
    /// Release angle theta(0) [rad].
    pub theta0: f64,
    /// Release radial rate r'(0) [m/s] (0: from rest).
    pub r_dot0: f64,
    /// Release angular rate theta'(0) [rad/s] (0: from rest).
    pub theta_dot0: f64,
    /// Record length [s].
    pub duration_s: f64,
    /// Sample rate [Hz].
    pub rate_hz: f64,
    /// Channels recorded (`stretch_m`, `angle_rad`).
    pub channels: Vec<Channel>,
}

impl Design {
    /// Sample times [s] from 0 to the duration.
    pub fn times(&self) -> Vec<f64> {
        let n = (self.duration_s * self.rate_hz).round() as usize;
        (0..=n).map(|k| k as f64 / self.rate_hz).collect()
    }

    /// Initial state (r, theta, r', theta').
    pub fn state(&self) -> Vec<f64> {
        vec![self.r0, self.theta0, self.r_dot0, self.theta_dot0]
    }

    /// Which initial-state components a fit estimates: the release position
    /// always (a release is aimed, not measured), a velocity when it is not zero
    /// (from rest, zero velocity is known and written to the run's `[initial]`).
    pub fn initial_free(&self) -> Vec<bool> {
        vec![true, true, self.r_dot0 != 0.0, self.theta_dot0 != 0.0]
    }

    fn records(&self, channel: Channel) -> bool {
        self.channels.contains(&channel)
    }
}

/// How candidates are ranked; every value is "lower is better" and in relative
/// units (each parameter scaled by its current value).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub enum Criterion {
    /// D-optimal: `det(F_rel)^(-1/2n)`, the geometric mean of the relative
    /// standard deviations along the principal axes.
    D,
    /// A-optimal: `sqrt(tr(Cov_rel) / n)`, the RMS relative standard deviation.
    A,
    /// E-optimal: `lambda_min(F_rel)^(-1/2)`, the relative standard deviation
    /// along the worst-determined direction.
    E,
    /// The largest predicted relative 95% half-width of these free parameters
    /// (indices into the free parameters).
    Target(Vec<usize>),
}

impl Criterion {
    /// Short name for reports (`D`, `A`, `E`, `target:c_theta,tau_c`).
    pub fn label(&self, names: &[String]) -> String {
        match self {
            Criterion::D => "D".into(),
            Criterion::A => "A".into(),
            Criterion::E => "E".into(),
            Criterion::Target(t) => format!(
                "target:{}",
                t.iter()
                    .map(|&i| names[i].as_str())
                    .collect::<Vec<_>>()
                    .join(",")
            ),
        }
    }
}

/// Why a candidate run is outside the rig's limits.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub enum Infeasible {
    /// The stretch reaches zero: the coils close and the spring goes slack.
    SpringSlack {
        /// First time it happens [s].
        time_s: f64,
    },
    /// A recorded coordinate leaves its sensor's measuring range.
    OutOfRange {
        /// Channel.
        channel: Channel,
        /// First time it happens [s].
        time_s: f64,
        /// Value there (SI).
        value: f64,
    },
    /// The simulation failed.
    Simulation(String),
    /// The bob would hardly move: on every recorded channel the simulated
    /// record spreads (max - min) less than the channel's noise, so the run
    /// carries no information about the dynamics (a release at rest).
    NoMotion {
        /// The largest spread over the noise, of the recorded channels.
        spread_over_noise: f64,
    },
}

/// Fraction of the release box width kept clear of each edge by the grid: a
/// release exactly at a limit touches it at t = 0 (and r0 = 0 is slack).
const BOX_MARGIN: f64 = 0.02;

/// Largest release angle searched when `[limits]` gives no angle range [rad]
/// (30 degrees; the planner says so in its notes).
pub const DEFAULT_MAX_ANGLE_RAD: f64 = std::f64::consts::FRAC_PI_6;

/// The box of release states searched for a set of recorded channels.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ReleaseBox {
    /// r0 range [m].
    pub r: (f64, f64),
    /// theta0 range [rad].
    pub theta: (f64, f64),
    /// Largest |r'(0)| [m/s] when velocities are searched.
    pub r_dot: f64,
    /// Largest |theta'(0)| [rad/s] when velocities are searched.
    pub theta_dot: f64,
}

/// Everything the planner knows: the model at the current estimates, the runs
/// so far and their information.
pub struct PlanContext<'a> {
    /// The model.
    pub model: &'a SpringPendulum,
    /// The runs so far at their fitted values (parameters, initial states,
    /// offsets, latencies: the current estimates).
    pub base: FitSetup,
    /// Free physical parameter names, in fitter order.
    pub names: Vec<String>,
    /// Their current values.
    pub values: Vec<f64>,
    /// Scale of each free parameter for relative measures: its current value,
    /// or, where that is zero (an estimate on its bound), its reference value.
    pub scales: Vec<f64>,
    /// Shared decision columns: free parameters then estimated latencies.
    pub n_shared: usize,
    /// Information of the runs so far (and priors) on the shared columns.
    pub prior_info: DMatrix<f64>,
    /// Noise standard deviation a new run's channel will have (channel unit).
    pub noise: BTreeMap<Channel, f64>,
    /// The sensors' ranges.
    pub limits: Limits,
    /// Integrator tolerances.
    pub tol: Tolerances,
    /// Samples of the runs so far (for the t quantile).
    pub base_samples: usize,
    /// Decision variables of the runs so far.
    pub base_decisions: usize,
    /// Why the planner assumed what it assumed (missing limits, ...).
    pub notes: Vec<String>,
}

impl<'a> PlanContext<'a> {
    /// Build the context from a solved setup (e.g. `DynamicFit::solved`).
    /// `reference` (a full parameter vector, e.g. the fit's start values) scales
    /// relative measures of parameters whose estimate is zero. `noise` gives the
    /// noise of a new run per channel; channels missing there take the median
    /// over the runs so far.
    pub fn new(
        model: &'a SpringPendulum,
        solved: FitSetup,
        reference: &[f64],
        noise: &BTreeMap<Channel, f64>,
        limits: Limits,
        tol: Tolerances,
    ) -> Result<Self, PlanError> {
        let specs = model.parameters();
        let names: Vec<String> = solved
            .free
            .iter()
            .map(|&j| specs[j].name.to_string())
            .collect();
        let values: Vec<f64> = solved.free.iter().map(|&j| solved.params[j]).collect();
        let mut notes = vec![];
        let scales: Vec<f64> = solved
            .free
            .iter()
            .map(|&j| {
                let v = solved.params[j].abs();
                if v > 0.0 {
                    return v;
                }
                notes.push(format!(
                    "{} is estimated at zero (on its bound) from the runs so far: its intervals there are not the asymptotic ones, and relative widths use the reference value {:.4e}",
                    specs[j].name, reference[j]
                ));
                if reference[j].abs() > 0.0 {
                    reference[j].abs()
                } else {
                    1.0
                }
            })
            .collect();
        let n_shared = solved.free.len() + solved.latency.iter().filter(|l| l.free).count();
        let full = info::information(model, &solved, &tol).map_err(PlanError::Information)?;
        let base_decisions = full.nrows();
        let prior_info = info::marginal(&full, n_shared);
        let mut lists: BTreeMap<Channel, Vec<f64>> = BTreeMap::new();
        for run in &solved.runs {
            for ch in &run.channels {
                lists.entry(ch.name).or_default().push(ch.sigma);
            }
        }
        let mut sigma: BTreeMap<Channel, f64> = lists
            .into_iter()
            .map(|(k, v)| (k, crate::signal::median(&v)))
            .collect();
        sigma.extend(noise.iter().map(|(&k, &v)| (k, v)));
        let base_samples = solved
            .runs
            .iter()
            .map(|r| r.time_s.len() * r.channels.len())
            .sum();
        if limits.angle.is_none() {
            notes.push(format!(
                "rig.toml has no [limits.angle]: releases searched within |theta0| <= {:.0} deg",
                DEFAULT_MAX_ANGLE_RAD.to_degrees()
            ));
        }
        if limits.stretch.is_none() {
            notes.push(
                "rig.toml has no [limits.stretch]: releases searched within 0 < r0 < 2 r_s (the spring stays taut)"
                    .into(),
            );
        }
        Ok(Self {
            model,
            base: solved,
            names,
            values,
            scales,
            n_shared,
            prior_info,
            noise: sigma,
            limits,
            tol,
            base_samples,
            base_decisions,
            notes,
        })
    }

    /// Index of a free parameter by name.
    pub fn free_index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Channels the runs so far record (those a new run can record with a known noise).
    pub fn channels(&self) -> Vec<Channel> {
        self.noise.keys().copied().collect()
    }

    /// Static stretch at the current estimates [m].
    pub fn static_stretch(&self) -> f64 {
        self.model.static_stretch(&self.base.params)
    }

    /// The release box for a design that records `channels`: the recorded
    /// coordinates within their sensors' ranges, the stretch above zero.
    pub fn release_box(&self, channels: &[Channel]) -> ReleaseBox {
        let rs = self.static_stretch();
        let stretch = channels
            .contains(&Channel::Stretch)
            .then_some(self.limits.stretch)
            .flatten();
        let angle = channels
            .contains(&Channel::Angle)
            .then_some(self.limits.angle)
            .flatten();
        // From rest, an (undamped) bounce from r0 reaches 2 r_s - r0: beyond 2 r_s
        // the spring would go slack on the way up.
        let (mut r_lo, mut r_hi): (f64, f64) = (0.0, 2.0 * rs);
        if let Some(s) = stretch {
            r_lo = r_lo.max(s.min);
            r_hi = r_hi.min(s.max);
        }
        let (th_lo, th_hi) = match angle {
            Some(a) => (a.min, a.max),
            None => (-DEFAULT_MAX_ANGLE_RAD, DEFAULT_MAX_ANGLE_RAD),
        };
        let shrink = |(lo, hi): (f64, f64)| {
            let w = hi - lo;
            (lo + BOX_MARGIN * w, hi - BOX_MARGIN * w)
        };
        let (w_r, w_th) = self.model.linear_frequencies(&self.base.params);
        let r = shrink((r_lo, r_hi));
        let theta = shrink((th_lo, th_hi));
        ReleaseBox {
            r,
            theta,
            // Velocities that alone would carry the coordinate a quarter of its
            // range: larger ones push the swing or bounce past the limits.
            r_dot: 0.25 * (r.1 - r.0) * w_r,
            theta_dot: 0.25 * (theta.1 - theta.0) * w_th,
        }
    }

    /// Whether a design stays within the rig's limits: simulated from its
    /// release at the current estimates, checked every millisecond or sample.
    pub fn feasibility(&self, d: &Design) -> Result<(), Infeasible> {
        let rate = d.rate_hz.max(1000.0);
        let n = (d.duration_s * rate).round() as usize;
        let times: Vec<f64> = (0..=n).map(|k| k as f64 / rate).collect();
        let traj = simulate(
            self.model,
            &self.base.params,
            &d.state(),
            0.0,
            &times,
            &self.tol,
            None,
        )
        .map_err(|e| Infeasible::Simulation(e.to_string()))?;
        let stretch = d
            .records(Channel::Stretch)
            .then_some(self.limits.stretch)
            .flatten();
        let angle = d
            .records(Channel::Angle)
            .then_some(self.limits.angle)
            .flatten();
        self.check_motion(d, &traj, times.len())?;
        for (k, &t) in times.iter().enumerate() {
            let r = traj.state(k, 0);
            let th = traj.state(k, 1);
            if r.is_nan() || r <= 0.0 {
                return Err(Infeasible::SpringSlack { time_s: t });
            }
            if let Some(s) = stretch {
                if !s.contains(r) {
                    return Err(Infeasible::OutOfRange {
                        channel: Channel::Stretch,
                        time_s: t,
                        value: r,
                    });
                }
            }
            if let Some(a) = angle {
                if !a.contains(th) {
                    return Err(Infeasible::OutOfRange {
                        channel: Channel::Angle,
                        time_s: t,
                        value: th,
                    });
                }
            }
        }
        Ok(())
    }

    /// [`Infeasible::NoMotion`] when no recorded channel of the simulated
    /// run moves by as much as its noise.
    fn check_motion(
        &self,
        d: &Design,
        traj: &crate::sim::Trajectory,
        n: usize,
    ) -> Result<(), Infeasible> {
        let mut most = 0.0f64;
        // Every recorded channel the model observes as a state (the angular
        // rate of a gyroscope too), as the design's run will record it.
        for channel in &d.channels {
            let (Some(&sigma), Some(state)) =
                (self.noise.get(channel), self.model.observed_state(*channel))
            else {
                continue;
            };
            let (lo, hi) = (0..n)
                .map(|k| traj.state(k, state))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(v), b.max(v))
                });
            most = most.max((hi - lo) / sigma);
        }
        if most < 1.0 {
            return Err(Infeasible::NoMotion {
                spread_over_noise: most,
            });
        }
        Ok(())
    }

    /// The setup of a design's run alone (data values zero: only the Jacobian is used).
    pub fn design_run(&self, d: &Design, name: &str) -> Result<RunData, PlanError> {
        let time_s = d.times();
        let mut channels = vec![];
        for c in &d.channels {
            let sigma = *self.noise.get(c).ok_or_else(|| {
                PlanError::BadRequest(format!(
                    "no noise level for channel {c}: no run so far records it; give it with --noise"
                ))
            })?;
            let state = self.model.observed_state(*c).ok_or_else(|| {
                PlanError::BadRequest(format!("the model observes no channel {c}"))
            })?;
            channels.push(ChannelData {
                name: *c,
                observes: Observation::State(state),
                values: vec![0.0; time_s.len()],
                sigma,
            });
        }
        let n_ch = channels.len();
        Ok(RunData {
            name: name.into(),
            time_s,
            channels,
            initial: d.state(),
            initial_free: d.initial_free(),
            offsets: vec![0.0; n_ch],
            bob: None,
            scale: None,
        })
    }

    /// A design's information on the shared columns, after its own nuisance
    /// columns (release state, offsets) are eliminated. Checks the limits
    /// and that the bob moves first.
    pub fn design_information(&self, d: &Design) -> Result<DMatrix<f64>, Infeasible> {
        self.feasibility(d)?;
        self.information_of(d)
    }

    /// [`Self::design_information`] without its checks: what a run made so
    /// would tell, moving or not.
    pub fn information_of(&self, d: &Design) -> Result<DMatrix<f64>, Infeasible> {
        let run = self
            .design_run(d, "candidate")
            .map_err(|e| Infeasible::Simulation(e.to_string()))?;
        let setup = FitSetup {
            params: self.base.params.clone(),
            free: self.base.free.clone(),
            runs: vec![run],
            offsets: self.base.offsets,
            priors: vec![],
            latency: self.base.latency.clone(),
            marker: self.base.marker.clone(),
            limits: self.base.limits.clone(),
            bobs: self.base.bobs.clone(),
        };
        let f = info::information(self.model, &setup, &self.tol).map_err(Infeasible::Simulation)?;
        Ok(info::marginal(&f, self.n_shared))
    }

    /// Predicted uncertainty of the free parameters with `extra` information
    /// (from designs) added to the runs so far.
    pub fn predict(&self, extra: Option<&DMatrix<f64>>) -> info::Predicted {
        let total = match extra {
            Some(e) => &self.prior_info + e,
            None => self.prior_info.clone(),
        };
        // Latencies are nuisance here: eliminate them, keep the physical parameters.
        let phys = info::marginal(&total, self.base.free.len());
        info::predict(&phys, &self.scales)
    }

    /// Two-sided 95% t quantile for the runs so far plus `extra_samples` (at
    /// least one degree of freedom: a design is only ever proposed for data that
    /// outnumber its unknowns, and the rows here are thousands).
    pub fn t95(&self, extra_samples: usize, extra_decisions: usize) -> f64 {
        t975(
            (self.base_samples + extra_samples)
                .saturating_sub(self.base_decisions + extra_decisions)
                .max(1),
        )
    }

    /// Predicted 95% half-widths (parameter units) for a prediction.
    pub fn half_widths(&self, p: &info::Predicted, t: f64) -> Vec<f64> {
        p.sd.iter().map(|s| t * s).collect()
    }

    /// Value of a criterion for a prediction (lower is better; infinite when a
    /// parameter it needs is not identifiable).
    pub fn criterion_value(&self, c: &Criterion, p: &info::Predicted, t: f64) -> f64 {
        let n = p.sd.len().max(1) as f64;
        match c {
            Criterion::D => {
                if p.relative_eigenvalues
                    .iter()
                    .any(|&l| l.is_nan() || l <= 0.0)
                {
                    f64::INFINITY
                } else {
                    (-p.relative_eigenvalues.iter().map(|l| l.ln()).sum::<f64>() / (2.0 * n)).exp()
                }
            }
            Criterion::A => (p.relative_covariance.trace() / n).sqrt(),
            Criterion::E => {
                let l = p.relative_eigenvalues.first().copied().unwrap_or(0.0);
                if l > 0.0 {
                    1.0 / l.sqrt()
                } else {
                    f64::INFINITY
                }
            }
            Criterion::Target(ix) => ix
                .iter()
                .map(|&j| t * p.sd[j] / self.scales[j])
                .fold(0.0, f64::max),
        }
    }

    /// Whether free parameter `j` is identifiable under a prediction: the
    /// fitter's rule (standard error at most its value, on no null direction;
    /// the reference value for an estimate at zero).
    pub fn identifiable(&self, p: &info::Predicted, j: usize) -> bool {
        p.sd[j].is_finite() && p.sd[j] <= self.scales[j]
    }
}

impl PlanContext<'_> {
    /// Note what makes `fit`, the fit to the runs so far with `loss`, a weak
    /// base for a plan: it did not converge, or its reduced chi-square over
    /// the samples the robust loss kept is above 1.5 (the predicted
    /// half-widths are then optimistic).
    pub fn note_base_fit(&mut self, fit: &DynamicFit, loss: RobustLoss) {
        if !fit.result.converged {
            self.notes.push(format!(
                "the fit to the runs so far did not converge ({}): the plan is made at unconverged estimates",
                fit.result.termination
            ));
        }
        // Over the samples the robust loss kept (priors' rows are last and excluded).
        let n_data: usize = self
            .base
            .runs
            .iter()
            .map(|r| r.time_s.len() * r.channels.len())
            .sum();
        let inliers: Vec<f64> = fit.result.residuals.as_slice()[..n_data]
            .iter()
            .filter(|v| !loss.is_downweighted(**v))
            .map(|v| v * v)
            .collect();
        let reduced =
            inliers.iter().sum::<f64>() / inliers.len().saturating_sub(fit.layout.n).max(1) as f64;
        if reduced > 1.5 {
            self.notes.push(format!(
                "the fit to the runs so far has reduced chi-square {reduced:.2}: the model or the noise levels are off, so the predicted half-widths are optimistic"
            ));
        }
    }
}

/// The run TOML of a design, ready for `runs/<name>.toml` beside the recording.
pub fn run_toml(d: &Design, header: &str) -> String {
    let mut s = String::new();
    for line in header.lines() {
        s.push_str(&format!("# {line}\n"));
    }
    s.push_str(&format!(
        "# Release targets: r0 = {:.4} m, theta0 = {:.4} rad ({:.1} deg), r_dot0 = {:.4} m/s, theta_dot0 = {:.4} rad/s.\n",
        d.r0,
        d.theta0,
        d.theta0.to_degrees(),
        d.r_dot0,
        d.theta_dot0
    ));
    s.push_str("# The fit estimates the achieved release position from the record, so r and theta are not held below.\n");
    s.push_str(&format!(
        "# Record {} s at {} Hz: {}; save the record as the .csv of the same name.\n",
        d.duration_s,
        d.rate_hz,
        channel_list(&d.channels, ", ")
    ));
    s.push_str("kind = \"free\"\n");
    let from_rest = d.r_dot0 == 0.0 && d.theta_dot0 == 0.0;
    s.push_str(&format!(
        "description = {}\n",
        toml::Value::String(format!(
            "planned run: released {} at theta0 = {:.4} rad, r0 = {:.4} m; {} s at {} Hz",
            if from_rest {
                "from rest"
            } else {
                "with a velocity"
            },
            d.theta0,
            d.r0,
            d.duration_s,
            d.rate_hz
        ))
    ));
    s.push_str("role = \"estimate\"\n");
    let known: Vec<String> = [("r_dot", d.r_dot0), ("theta_dot", d.theta_dot0)]
        .iter()
        .filter(|(_, v)| *v == 0.0)
        .map(|(k, _)| format!("{k} = 0.0\n"))
        .collect();
    if !known.is_empty() {
        s.push_str("\n[initial]\n");
        s.push_str(&known.concat());
    }
    s
}

/// Channel names joined by `sep` (a design's "stretch_m+angle_rad").
pub(crate) fn channel_list(channels: &[Channel], sep: &str) -> String {
    let names: Vec<&str> = channels.iter().map(|c| c.as_str()).collect();
    names.join(sep)
}
