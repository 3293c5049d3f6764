//! Identifiability before fitting: what the data can and cannot resolve,
//! judged at the start point before any iteration is spent.
//!
//! Three checks:
//! - signal: a channel whose variance about its median is within 2.25 times
//!   its noise variance (RMS within 1.5 sigma) carries no motion to identify
//!   anything from; when every channel of every run is like that (pure noise,
//!   a bob that never moves) the data identify nothing and the fit must not
//!   present intervals;
//! - local rank: the sensitivities at the start point, each column scaled to
//!   unit length, and their singular value decomposition. The collinearity
//!   index `1 / sigma_min` (Brun, Reichert & Kuensch 2001, Water Resour. Res.
//!   37(4)) measures how far a unit change of the scaled parameters can be
//!   compensated; directions with `1 / sigma_k` above [`COLLINEARITY_LIMIT`]
//!   are listed with the parameters they load on;
//! - the structural facts of this system, which no local test can prove:
//!   scaling (m, m_s, k, Ft, k3, c_r, c_theta, tau_c) by one factor leaves
//!   every trajectory unchanged, so one mass must be weighed; and a stretch
//!   sensor offset delta leaves only Ft - k delta and l - delta identifiable.

use super::dynamic::{DynamicProblem, FitSetup};
use super::LeastSquaresProblem;
use crate::data::Channel;
use crate::model::Model;
use crate::sim::Tolerances;
use nalgebra::DVector;
use serde::Serialize;

/// Collinearity above which a direction counts as unresolved: a unit change
/// of the column-scaled parameters along it changes the residuals by less
/// than 1/20 of what one parameter alone would (Brun et al. call 10 to 15
/// critical; 20 leaves the moderate cases to the fit's own analysis).
pub const COLLINEARITY_LIMIT: f64 = 20.0;

/// Smallest signal RMS about the median, in noise sigmas, that counts as motion.
pub const MIN_SIGNAL_RMS_SIGMAS: f64 = 1.5;

/// One run-channel's signal against its noise.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct ChannelSignal {
    /// Run name.
    pub run: String,
    /// Channel name.
    pub channel: Channel,
    /// RMS about the median over the noise sigma (dimensionless).
    pub rms_over_sigma: f64,
}

/// A direction of the column-scaled parameters the data barely resolve.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct WeakDirection {
    /// `1 / sigma_k` of the direction (dimensionless).
    pub collinearity: f64,
    /// Decision variables loading on it (|component| > 0.2), with the component.
    pub loadings: Vec<(String, f64)>,
}

/// The pre-fit identifiability report.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct PreFit {
    /// Per run-channel signal.
    pub signal: Vec<ChannelSignal>,
    /// Whether any channel moves beyond its noise.
    pub has_signal: bool,
    /// Collinearity index of all decision variables at the start point
    /// (`None` when the start point could not be simulated).
    pub collinearity_index: Option<f64>,
    /// Rank of the scaled sensitivities at 1e-10 relative.
    pub rank: Option<usize>,
    /// Number of decision variables.
    pub n_variables: usize,
    /// Directions with collinearity above [`COLLINEARITY_LIMIT`].
    pub weak_directions: Vec<WeakDirection>,
    /// The known structural non-identifiabilities, as they apply to this fit.
    pub structural: Vec<String>,
    /// The findings in sentences.
    pub sentences: Vec<String>,
}

impl PreFit {
    /// False when the data identify nothing (no channel moves beyond its noise).
    pub fn identifiable(&self) -> bool {
        self.has_signal
    }
}

/// Names of the decision variables of a setup, in layout order.
pub fn column_names(model: &dyn Model, setup: &FitSetup) -> Vec<String> {
    let specs = model.parameters();
    let mut names: Vec<String> = setup
        .free
        .iter()
        .map(|&j| specs[j].name.to_string())
        .collect();
    for l in setup.latency.iter().filter(|l| l.free) {
        names.push(format!("latency of {}", l.channel));
    }
    if setup.marker.as_ref().is_some_and(|m| m.free) {
        names.push(crate::fit::identify::MARKER.to_string());
    }
    // Several bobs: each bob's own free terms and marker (the layout's order).
    if let Some(set) = &setup.bobs {
        for bob in &set.bobs {
            for (j, _) in bob.free.iter().enumerate().filter(|(_, f)| **f) {
                names.push(crate::fit::dynamic::bob_param_name(
                    specs[set.params[j]].name,
                    &bob.name,
                ));
            }
            if bob.marker.as_ref().is_some_and(|m| m.free) {
                names.push(crate::fit::dynamic::bob_param_name(
                    crate::fit::identify::MARKER,
                    &bob.name,
                ));
            }
        }
    }
    for run in &setup.runs {
        for (i, f) in run.initial_free.iter().enumerate() {
            if *f {
                names.push(format!("{}.{}", run.name, crate::model::STATE_NAMES[i]));
            }
        }
        if setup.offsets {
            for ch in &run.channels {
                names.push(format!("{}.offset_{}", run.name, ch.name));
            }
        }
        if run.scale.as_ref().is_some_and(|s| s.free) {
            names.push(crate::fit::dynamic::scale_name(&run.name));
        }
    }
    names
}

/// The pre-fit report of `setup` (start values as prepared).
pub fn prefit(model: &dyn Model, setup: &FitSetup, tol: &Tolerances) -> PreFit {
    let mut sentences = vec![];
    let mut signal = vec![];
    for run in &setup.runs {
        for ch in &run.channels {
            let med = crate::signal::median(&ch.values);
            let rms = (ch.values.iter().map(|v| (v - med).powi(2)).sum::<f64>()
                / ch.values.len().max(1) as f64)
                .sqrt();
            signal.push(ChannelSignal {
                run: run.name.clone(),
                channel: ch.name,
                rms_over_sigma: if ch.sigma > 0.0 {
                    rms / ch.sigma
                } else {
                    f64::INFINITY
                },
            });
        }
    }
    let has_signal = signal
        .iter()
        .any(|s| s.rms_over_sigma >= MIN_SIGNAL_RMS_SIGMAS);
    if !has_signal {
        sentences.push(format!(
            "not identifiable from these data: no channel moves beyond its noise (largest RMS about the median {:.2} \
             noise sigmas, at least {MIN_SIGNAL_RMS_SIGMAS} needed); the record is pure noise or the bob never moved, \
             so no interval would be valid",
            signal.iter().map(|s| s.rms_over_sigma).fold(0.0, f64::max)
        ));
    }
    let names = column_names(model, setup);
    let problem = DynamicProblem::new(model, setup, f64::INFINITY, *tol);
    let start = problem.start();
    let n = start.len();
    let (mut collinearity_index, mut rank, mut weak_directions) = (None, None, vec![]);
    match problem.evaluate(&start, true) {
        Ok(eval) => {
            if let Some(j) = eval.jacobian {
                let mut a = j.to_dense();
                let mut zero = vec![];
                for (c, mut col) in a.column_iter_mut().enumerate() {
                    let norm = col.norm();
                    if norm > 0.0 {
                        col /= norm;
                    } else {
                        zero.push(c);
                    }
                }
                for &c in &zero {
                    sentences.push(format!(
                        "{}: the data do not depend on it at the start point (zero sensitivity)",
                        names[c]
                    ));
                }
                let gram = a.transpose() * &a;
                let eig = gram.symmetric_eigen();
                let max_eig = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
                let min_eig = eig.eigenvalues.iter().cloned().fold(f64::INFINITY, f64::min);
                collinearity_index = Some(1.0 / min_eig.max(0.0).sqrt());
                rank = Some(
                    eig.eigenvalues
                        .iter()
                        .filter(|&&l| l > 1e-20 * max_eig)
                        .count(),
                );
                let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
                order.sort_by(|&x, &y| eig.eigenvalues[x].total_cmp(&eig.eigenvalues[y]));
                for k in order {
                    let gamma = 1.0 / eig.eigenvalues[k].max(0.0).sqrt();
                    if gamma <= COLLINEARITY_LIMIT {
                        break;
                    }
                    let v: DVector<f64> = eig.eigenvectors.column(k).into_owned();
                    let mut loadings: Vec<(String, f64)> = v
                        .iter()
                        .enumerate()
                        .filter(|(_, x)| x.abs() > 0.2)
                        .map(|(c, x)| (names[c].clone(), *x))
                        .collect();
                    loadings.sort_by(|x, y| y.1.abs().total_cmp(&x.1.abs()));
                    sentences.push(format!(
                        "the data barely resolve the direction {} (collinearity {}): a change along it is compensated \
                         within 1/{} of a single parameter's effect",
                        loadings
                            .iter()
                            .map(|(n, x)| format!("{x:+.2} {n}"))
                            .collect::<Vec<_>>()
                            .join(" "),
                        fmt_big(gamma),
                        fmt_big(gamma)
                    ));
                    weak_directions.push(WeakDirection {
                        collinearity: gamma,
                        loadings,
                    });
                }
            }
        }
        Err(e) => sentences.push(format!(
            "the start point could not be simulated ({}), so the sensitivities were not checked before the fit",
            e.reason
        )),
    }
    let specs = model.parameters();
    let free_name = |name: &str| setup.free.iter().any(|&j| specs[j].name == name);
    let mut structural = vec![];
    let scale_set = ["k", "Ft", "c_r", "c_theta", "tau_c", "k3"];
    if free_name("m") {
        structural.push(
            "m is free: scaling m, m_s, k, Ft, k3, c_r, c_theta and tau_c by one factor leaves every trajectory \
             unchanged, so these are structurally non-identifiable from dynamic data unless the mass is weighed \
             (hold m, or give a prior on k or Ft)"
                .to_string(),
        );
    } else if scale_set.iter().any(|n| free_name(n)) {
        structural.push(
            "the weighed mass m sets the scale: m, m_s, k, Ft, k3, c_r, c_theta and tau_c scaled together give the \
             same trajectories, so the fitted forces are only as good as the weighing"
                .to_string(),
        );
    }
    if setup.offsets
        && free_name("Ft")
        && setup
            .runs
            .iter()
            .any(|r| r.channels.iter().any(|c| c.name == Channel::Stretch))
    {
        structural.push(
            "a stretch-sensor offset delta is free with Ft: only Ft - k delta and l - delta are identifiable from \
             the stretch; with l held, Ft is fixed only through the swing frequency (L = l + r_s), so it and the \
             offset trade against each other"
                .to_string(),
        );
    }
    sentences.extend(structural.iter().cloned());
    PreFit {
        signal,
        has_signal,
        collinearity_index,
        rank,
        n_variables: n,
        weak_directions,
        structural,
        sentences,
    }
}

fn fmt_big(x: f64) -> String {
    if x.is_finite() && x < 1e4 {
        format!("{x:.0}")
    } else {
        format!("{x:.1e}")
    }
}
