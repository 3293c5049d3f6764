//! The plan as JSON (`plans/<dataset>/plan.json`, `springid plan --json`) and as text.

use super::search::{Evaluated, Remedy, SearchOutcome, Source};
use super::verify::Verification;
use super::{Criterion, Design, Infeasible, PlanContext};
use crate::data::{Channel, Limits};
use serde::Serialize;
use std::collections::BTreeMap;

/// Version of the JSON layout below.
pub const SCHEMA_VERSION: u32 = 1;

/// Per-parameter value; `None` (JSON null) where the parameter is not identifiable.
pub type PerParam = BTreeMap<String, Option<f64>>;

/// One proposed run.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct ProposalOut {
    /// 1 is best.
    pub rank: usize,
    /// Release stretch [m].
    pub r0: f64,
    /// Release angle [rad].
    pub theta0: f64,
    /// Release radial rate [m/s].
    pub r_dot0: f64,
    /// Release angular rate [rad/s].
    pub theta_dot0: f64,
    /// Record length [s].
    pub duration_s: f64,
    /// Sample rate [Hz].
    pub rate_hz: f64,
    /// Channels to record.
    pub channels: Vec<Channel>,
    /// Grid point, refined, or the user's.
    pub source: Source,
    /// Predicted 95% half-width per free parameter after the run (parameter unit).
    pub predicted_half_width: PerParam,
    /// The same relative to the current value.
    pub predicted_relative_half_width: PerParam,
    /// Half-width before / after, per parameter (how many times narrower).
    pub narrowing: PerParam,
    /// Criterion value after the run (lower is better).
    pub criterion_value: f64,
    /// Fraction of the criterion value the run removes per second of recording
    /// ((before - after) / before / duration) [1/s]; null when the runs so far
    /// leave the criterion infinite.
    pub gain_per_second: Option<f64>,
    /// Where its run TOML was written, when it was.
    pub run_toml: Option<String>,
}

/// A parameter the runs so far cannot identify, and what would.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct IdentifiabilityOut {
    /// Parameter.
    pub parameter: String,
    /// Predicted relative standard error from the runs so far (null: on a null direction).
    pub relative_std_err_now: Option<f64>,
    /// The best run for it within the limits, when one makes it identifiable.
    pub remedy: Option<ProposalOut>,
    /// The finding in a sentence.
    pub statement: String,
}

/// Counts of the search.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct SearchStats {
    /// Grid designs scored.
    pub grid_designs: usize,
    /// Of those, inside the limits.
    pub feasible: usize,
    /// Outside the limits, by reason.
    pub infeasible: BTreeMap<String, usize>,
    /// Designs scored by the refinement.
    pub refined_designs: usize,
    /// Wall time of the search [s] (left out of the file written, so that a
    /// rerun with the same inputs writes the same bytes).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elapsed_s: Option<f64>,
}

/// The whole plan.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct PlanReport {
    /// Layout version.
    pub schema_version: u32,
    /// `plan`.
    #[schemars(with = "String")]
    pub kind: crate::estimate::DocumentKind,
    /// Dataset name.
    pub dataset: String,
    /// Model name.
    pub model: String,
    /// Runs so far.
    pub runs: Vec<String>,
    /// Criterion.
    pub criterion: String,
    /// Free parameters, in order.
    pub free: Vec<String>,
    /// Current estimates the plan is made at.
    pub current: BTreeMap<String, f64>,
    /// Sensor ranges used.
    pub limits: Limits,
    /// Noise level a new run's channels are assumed to have.
    pub noise: BTreeMap<Channel, f64>,
    /// Predicted 95% half-widths from the runs so far.
    pub before_half_width: PerParam,
    /// The same relative to the current values.
    pub before_relative_half_width: PerParam,
    /// Criterion value from the runs so far.
    pub before_criterion_value: Option<f64>,
    /// Best first.
    pub proposals: Vec<ProposalOut>,
    /// The user's own designs (`--candidate`), scored.
    pub candidates: Vec<CandidateOut>,
    /// Parameters the runs so far leave unidentifiable.
    pub identifiability: Vec<IdentifiabilityOut>,
    /// Search counts and time.
    pub search: SearchStats,
    /// Monte-Carlo check of the best proposal, when asked for.
    pub verification: Option<Verification>,
    /// Assumptions made.
    pub notes: Vec<String>,
}

/// A user's design: scored, or why it is outside the limits.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct CandidateOut {
    /// The design.
    pub design: Design,
    /// Its scores, when feasible.
    pub scored: Option<ProposalOut>,
    /// Why not, when infeasible.
    pub infeasible: Option<Infeasible>,
    /// Monte-Carlo check of it, when asked for.
    pub verification: Option<Verification>,
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

fn infeasible_key(i: &Infeasible) -> String {
    match i {
        Infeasible::SpringSlack { .. } => "spring slack".into(),
        Infeasible::OutOfRange { channel, .. } => format!("{channel} out of range"),
        Infeasible::Simulation(_) => "simulation failed".into(),
        Infeasible::NoMotion { .. } => "no motion".into(),
    }
}

impl PlanContext<'_> {
    fn per_param(&self, f: impl Fn(usize) -> f64) -> PerParam {
        self.names
            .iter()
            .enumerate()
            .map(|(j, n)| (n.clone(), finite(f(j))))
            .collect()
    }

    /// The JSON form of a scored design.
    pub fn proposal_out(
        &self,
        rank: usize,
        e: &Evaluated,
        outcome: &SearchOutcome,
        run_toml: Option<String>,
    ) -> Option<ProposalOut> {
        let s = e.outcome.as_ref().ok()?;
        let before_hw = |j: usize| outcome.before_t * outcome.before.sd[j];
        let hw = |j: usize| s.t * s.predicted.sd[j];
        let gain =
            (outcome.before_criterion.is_finite() && outcome.before_criterion > 0.0).then(|| {
                (outcome.before_criterion - s.criterion)
                    / outcome.before_criterion
                    / e.design.duration_s
            });
        let d = &e.design;
        Some(ProposalOut {
            rank,
            r0: d.r0,
            theta0: d.theta0,
            r_dot0: d.r_dot0,
            theta_dot0: d.theta_dot0,
            duration_s: d.duration_s,
            rate_hz: d.rate_hz,
            channels: d.channels.clone(),
            source: e.source,
            predicted_half_width: self.per_param(hw),
            predicted_relative_half_width: self.per_param(|j| hw(j) / self.scales[j]),
            narrowing: self.per_param(|j| before_hw(j) / hw(j)),
            criterion_value: s.criterion,
            gain_per_second: gain,
            run_toml,
        })
    }

    /// Assemble the report.
    #[allow(clippy::too_many_arguments)]
    pub fn report(
        &self,
        dataset: &str,
        criterion: &Criterion,
        outcome: &SearchOutcome,
        remedies: &[Remedy],
        run_tomls: &[Option<String>],
        verification: Option<Verification>,
        elapsed_s: f64,
    ) -> PlanReport {
        let mut infeasible = BTreeMap::new();
        let mut feasible = 0;
        for e in &outcome.grid {
            match &e.outcome {
                Ok(_) => feasible += 1,
                Err(i) => *infeasible.entry(infeasible_key(i)).or_insert(0) += 1,
            }
        }
        let proposals = outcome
            .proposals
            .iter()
            .enumerate()
            .filter_map(|(i, e)| {
                self.proposal_out(i + 1, e, outcome, run_tomls.get(i).cloned().flatten())
            })
            .collect();
        let candidates = outcome
            .user
            .iter()
            .map(|e| CandidateOut {
                design: e.design.clone(),
                scored: self.proposal_out(0, e, outcome, None),
                infeasible: e.outcome.as_ref().err().cloned(),
                verification: None,
            })
            .collect();
        let identifiability = remedies
            .iter()
            .map(|r| {
                let name = &self.names[r.param];
                let rel = outcome.before.sd[r.param] / self.scales[r.param];
                let (remedy, statement) = match &r.best {
                    Some((e, true)) => (
                        self.proposal_out(0, e, outcome, None),
                        format!(
                            "{name} cannot be identified from the runs so far; a run released at theta0 = {:.3} rad, r0 = {:.4} m ({} s at {} Hz) makes it identifiable (relative standard error {:.2e})",
                            e.design.theta0,
                            e.design.r0,
                            e.design.duration_s,
                            e.design.rate_hz,
                            e.outcome.as_ref().map_or(f64::NAN, |s| s.predicted.sd[r.param] / self.scales[r.param])
                        ),
                    ),
                    Some((e, false)) => (
                        None,
                        format!(
                            "{name} cannot be identified from the runs so far, and no single run within the limits makes it identifiable (the best, theta0 = {:.3} rad, r0 = {:.4} m, leaves its relative standard error at {:.2e})",
                            e.design.theta0,
                            e.design.r0,
                            e.outcome.as_ref().map_or(f64::INFINITY, |s| s.predicted.sd[r.param] / self.scales[r.param])
                        ),
                    ),
                    None => (
                        None,
                        format!("{name} cannot be identified from the runs so far, and no run within the limits is feasible"),
                    ),
                };
                IdentifiabilityOut {
                    parameter: name.clone(),
                    relative_std_err_now: finite(rel),
                    remedy,
                    statement,
                }
            })
            .collect();
        PlanReport {
            schema_version: SCHEMA_VERSION,
            kind: crate::estimate::DocumentKind::Plan,
            dataset: dataset.into(),
            model: crate::model::Model::name(self.model),
            runs: self.base.runs.iter().map(|r| r.name.clone()).collect(),
            criterion: criterion.label(&self.names),
            free: self.names.clone(),
            current: self
                .names
                .iter()
                .cloned()
                .zip(self.values.iter().cloned())
                .collect(),
            limits: self.limits,
            noise: self.noise.clone(),
            before_half_width: self.per_param(|j| outcome.before_t * outcome.before.sd[j]),
            before_relative_half_width: self
                .per_param(|j| outcome.before_t * outcome.before.sd[j] / self.scales[j]),
            before_criterion_value: finite(outcome.before_criterion),
            proposals,
            candidates,
            identifiability,
            search: SearchStats {
                grid_designs: outcome.grid.len(),
                feasible,
                infeasible,
                refined_designs: outcome.refined,
                elapsed_s: Some(elapsed_s),
            },
            verification,
            notes: self.notes.clone(),
        }
    }
}

fn pct(v: Option<f64>) -> String {
    v.map_or("not identifiable".into(), |x| format!("{:.3}%", 100.0 * x))
}

/// The plan as text for a terminal.
pub fn text(r: &PlanReport) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "plan for {} ({}), runs so far: {}; criterion {}\n",
        r.dataset,
        r.model,
        r.runs.join(", "),
        r.criterion
    ));
    s.push_str(&format!(
        "searched {} grid designs ({} inside the limits) and {} refinements{}\n",
        r.search.grid_designs,
        r.search.feasible,
        r.search.refined_designs,
        r.search
            .elapsed_s
            .map_or(String::new(), |t| format!(" in {t:.2} s"))
    ));
    for n in &r.notes {
        s.push_str(&format!("note: {n}\n"));
    }
    s.push_str("\npredicted 95% half-widths (relative to the current value)\n");
    s.push_str(&format!("{:<10} {:>16}", "parameter", "runs so far"));
    for p in &r.proposals {
        s.push_str(&format!(" {:>16}", format!("+ proposal {}", p.rank)));
    }
    for c in &r.candidates {
        if c.scored.is_some() {
            s.push_str(&format!(" {:>16}", "+ candidate"));
        }
    }
    s.push('\n');
    for name in &r.free {
        s.push_str(&format!(
            "{:<10} {:>16}",
            name,
            pct(r.before_relative_half_width[name])
        ));
        for p in &r.proposals {
            s.push_str(&format!(
                " {:>16}",
                pct(p.predicted_relative_half_width[name])
            ));
        }
        for c in r.candidates.iter().filter_map(|c| c.scored.as_ref()) {
            s.push_str(&format!(
                " {:>16}",
                pct(c.predicted_relative_half_width[name])
            ));
        }
        s.push('\n');
    }
    s.push_str("\nproposals, best first (a mirror image theta0 -> -theta0 carries the same information, where the limits allow it)\n");
    for p in &r.proposals {
        s.push_str(&format!(
            "{}. theta0 = {:+.4} rad ({:+.1} deg), r0 = {:.4} m, r_dot0 = {:+.3} m/s, theta_dot0 = {:+.3} rad/s; {} s at {} Hz recording {}; criterion {:.4e}{}{}\n",
            p.rank,
            p.theta0,
            p.theta0.to_degrees(),
            p.r0,
            p.r_dot0,
            p.theta_dot0,
            p.duration_s,
            p.rate_hz,
            super::channel_list(&p.channels, "+"),
            p.criterion_value,
            p.gain_per_second
                .map_or(String::new(), |g| format!(", gain {:.3}%/s", 100.0 * g)),
            p.run_toml
                .as_ref()
                .map_or(String::new(), |t| format!("\n   run file: {t}")),
        ));
    }
    for c in &r.candidates {
        let d = &c.design;
        match (&c.scored, &c.infeasible) {
            (Some(p), _) => s.push_str(&format!(
                "candidate theta0 = {:+.4} rad, r0 = {:.4} m: criterion {:.4e}\n",
                d.theta0, d.r0, p.criterion_value
            )),
            (None, Some(Infeasible::NoMotion { spread_over_noise })) => s.push_str(&format!(
                "candidate theta0 = {:+.4} rad, r0 = {:.4} m: no motion: the simulated record spreads at most \
                 {spread_over_noise:.2} times the noise on its channels, so the run would carry no information \
                 about the dynamics (release the bob away from rest)\n",
                d.theta0, d.r0
            )),
            (None, Some(i)) => s.push_str(&format!(
                "candidate theta0 = {:+.4} rad, r0 = {:.4} m is outside the limits: {i:?}\n",
                d.theta0, d.r0
            )),
            _ => {}
        }
    }
    if !r.identifiability.is_empty() {
        s.push_str("\nidentifiability\n");
        for i in &r.identifiability {
            s.push_str(&format!("{}\n", i.statement));
        }
    }
    let checks = r
        .verification
        .iter()
        .map(|v| ("proposal 1".to_string(), v))
        .chain(r.candidates.iter().filter_map(|c| {
            c.verification.as_ref().map(|v| {
                (
                    format!(
                        "candidate theta0 = {:+.4} rad, r0 = {:.4} m",
                        c.design.theta0, c.design.r0
                    ),
                    v,
                )
            })
        }));
    for (what, v) in checks {
        s.push_str(&format!(
            "\nMonte-Carlo check of {what}: {} of {} refits converged (seed {})\n",
            v.converged, v.replicates, v.seed
        ));
        s.push_str(&format!(
            "{:<10} {:>14} {:>14} {:>8} {:>18}\n",
            "parameter", "predicted", "realised", "ratio", "99% ratio range"
        ));
        for (name, a) in &v.parameters {
            s.push_str(&format!(
                "{:<10} {:>14.4e} {:>14.4e} {:>8.3} {:>18}\n",
                name,
                a.predicted,
                a.realised,
                a.ratio,
                format!("[{:.3}, {:.3}]", a.ratio_99[0], a.ratio_99[1])
            ));
        }
    }
    s
}
