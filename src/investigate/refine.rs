//! Refinement of a decay analysis by a full ODE fit of the run (here, above
//! `decay` and `fit`, because it combines both; `decay` itself never runs a
//! dynamic fit): the classic
//! (envelope) estimates start a dynamic fit of MODEL.md's truth model
//! ([`crate::fit::identify`]) and the fitted values, with their 95 %
//! intervals, go into [`DecayResult::refinement`] beside the classic ones.
//!
//! Three cases:
//! - bounce (stretch channel, no exchange): free k, Ft, c_r over the stretch
//!   channel; the pivot terms are held (swing is negligible);
//! - swing (angle channel, no exchange): free Ft, c_theta, tau_c over the
//!   angle channel, k held. Ft is freed because it sets the static stretch and
//!   so the pendulum length L = l + rs: a 1e-3 relative error in L shifts the
//!   phase by ~0.2 rad over 50 swings, enough to wreck a fit held at a nominal Ft;
//! - full (2:1 exchange seen, or a single-mode fit that does not fit): free k,
//!   Ft, c_r, c_theta, tau_c over every recorded channel, because the exchange
//!   carries energy between the modes and a single-mode decrement is then
//!   unreliable.
//!
//! A Huber loss (scale 3 sigma by default) keeps ultrasonic drop-outs from
//! pulling the fit; the number of down-weighted samples is reported.

use crate::data::Channel;
use crate::data::{Coordinate, Dataset, Run};
use crate::decay::{DecayResult, Interval, NamedEstimate, Refinement};
use crate::fit::dynamic::{predictions, DynamicOptions};
use crate::fit::identify::{prepare, solve, summarise, FitSummary, IdentifyError, IdentifyRequest};
use crate::fit::RobustLoss;
use crate::model::{Feature, Model, SpringPendulum};
use serde::Serialize;
use std::collections::BTreeMap;

/// Why a refinement could not be made.
#[derive(Debug, thiserror::Error)]
pub enum RefineError {
    /// Rig constants (or nominal values) the ODE fit needs are missing.
    #[error("no refinement: rig.toml lacks {}", .0.join(", "))]
    MissingRig(Vec<String>),
    /// The dynamic fit could not be set up.
    #[error("no refinement: {0}")]
    Identify(#[from] IdentifyError),
}

/// Options of [`refine`].
#[derive(Debug, Clone)]
pub struct RefineOptions {
    /// Huber threshold in units of the channel noise sigma (default 3).
    pub huber_scale: f64,
    /// Add the cubic spring term k3 (free) beyond MODEL.md's truth model.
    pub spring_cubic: bool,
    /// Estimate the stretch sensor's latency [s] when the stretch channel is
    /// fitted (default true: a run released from rest holds r'(0) = 0, so an
    /// ultrasonic delay cannot hide in the initial phase and would otherwise
    /// leave residuals of several sigma at every zero crossing).
    pub stretch_latency: bool,
    /// A single-mode fit whose reduced chi-square (inliers) exceeds this, or
    /// that down-weights more than `max_downweighted_fraction` of the samples,
    /// is redone with the full model (default 2).
    pub max_reduced_chi_square: f64,
    /// See `max_reduced_chi_square` (default 0.05).
    pub max_downweighted_fraction: f64,
    /// Fitter options.
    pub fit: DynamicOptions,
}

impl Default for RefineOptions {
    fn default() -> Self {
        RefineOptions {
            huber_scale: 3.0,
            spring_cubic: false,
            stretch_latency: true,
            max_reduced_chi_square: 2.0,
            max_downweighted_fraction: 0.05,
            fit: DynamicOptions::default(),
        }
    }
}

/// Which refinement was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum RefineCase {
    /// Bounce: k, Ft, c_r over the stretch channel.
    Bounce,
    /// Swing: Ft, c_theta, tau_c over the angle channel.
    Swing,
    /// Full model over every recorded channel.
    Full,
}

/// A refinement with the dynamic fit behind it.
#[derive(Debug, Clone)]
pub struct Refined {
    /// What goes into [`DecayResult::refinement`].
    pub refinement: Refinement,
    /// The case finally used.
    pub case: RefineCase,
    /// The dynamic fit's summary (as `springid fit` writes it).
    pub summary: FitSummary,
    /// The fitted model's prediction of the analysed channel at the run's
    /// sample times (channel unit), latency applied; `None` if it could not
    /// be simulated.
    pub prediction: Option<Vec<f64>>,
}

/// The rig constants the ODE fit needs, by name, that `ds` lacks.
pub fn missing_rig(ds: &Dataset) -> Vec<String> {
    let mut v = vec![];
    for (name, val) in [
        ("[rig] mass_kg", ds.rig.mass_kg),
        ("[rig] unstretched_length_m", ds.rig.unstretched_length_m),
        ("[rig] gravity_m_s2", ds.rig.gravity_m_s2),
    ] {
        if val.is_none() {
            v.push(name.to_string());
        }
    }
    v
}

fn si_value(decay: &DecayResult, name: &str) -> Option<f64> {
    decay
        .si
        .as_ref()
        .and_then(|s| s.values.iter().find(|v| v.name == name))
        .map(|v| v.estimate.value)
        .filter(|v| v.is_finite() && *v > 0.0)
}

/// The run reduced to the channels a case fits.
fn sub_run(run: &Run, case: RefineCase, channel: Coordinate) -> Run {
    let mut r = run.clone();
    match (case, channel) {
        (RefineCase::Full, _) => {}
        (_, Coordinate::Stretch) => {
            r.angle_rad = None;
            r.theta_dot_rad_s = None;
        }
        (_, Coordinate::Angle) => r.stretch_m = None,
    }
    r
}

/// Refine `decay` (the analysis of `run`, a run of `ds`) by an ODE fit.
pub fn refine(
    ds: &Dataset,
    run: &Run,
    decay: &DecayResult,
    opts: &RefineOptions,
) -> Result<Refined, RefineError> {
    let missing = missing_rig(ds);
    if !missing.is_empty() {
        return Err(RefineError::MissingRig(missing));
    }
    let both = run.stretch_m.is_some() && run.angle_rad.is_some();
    let first = if decay.exchange.flagged {
        RefineCase::Full
    } else if decay.channel == Coordinate::Stretch {
        RefineCase::Bounce
    } else {
        RefineCase::Swing
    };
    let (mut summary, mut held, mut prediction) = fit_case(ds, run, decay, first, opts)?;
    let mut case = first;
    let mut escalated = None;
    if first != RefineCase::Full {
        let frac = summary.downweighted_samples as f64 / summary.n_samples.max(1) as f64;
        if summary.reduced_chi_square > opts.max_reduced_chi_square
            || frac > opts.max_downweighted_fraction
            || !summary.converged
        {
            escalated = Some(format!(
                "the {} fit did not fit (reduced chi-square {:.3}, {} of {} samples down-weighted{}), so the full model was fitted instead",
                match first {
                    RefineCase::Bounce => "bounce-only",
                    _ => "swing-only",
                },
                summary.reduced_chi_square,
                summary.downweighted_samples,
                summary.n_samples,
                if summary.converged { "" } else { ", not converged" }
            ));
            let (s, h, p) = fit_case(ds, run, decay, RefineCase::Full, opts)?;
            summary = s;
            held = h;
            prediction = p;
            case = RefineCase::Full;
        }
    }

    let model = SpringPendulum::from_name(&summary.model).expect("model named by this module");
    let mut values = vec![];
    for spec in model.parameters() {
        let Some(p) = summary.parameters.get(spec.name) else {
            continue;
        };
        if !p.is_free() {
            continue;
        }
        let (lo, hi) = p.ci95.map_or((f64::NAN, f64::NAN), |c| (c[0], c[1]));
        values.push(NamedEstimate {
            name: spec.name.to_string(),
            unit: spec.unit.to_string(),
            estimate: Interval {
                value: p.value,
                lo,
                hi,
            },
            meaning: meaning(spec.name).to_string(),
        });
    }
    for (ch, p) in &summary.latency {
        let (lo, hi) = p.ci95.map_or((f64::NAN, f64::NAN), |c| (c[0], c[1]));
        values.push(NamedEstimate {
            name: format!("latency_{ch}"),
            unit: "s".into(),
            estimate: Interval {
                value: p.value,
                lo,
                hi,
            },
            meaning: "sensor latency".into(),
        });
    }
    let channels: Vec<&str> = summary
        .noise
        .keys()
        .map(|k| k.coordinate().map_or(k.as_str(), Coordinate::as_str))
        .collect();
    let mut note = vec![];
    if let Some(e) = escalated {
        note.push(e);
    }
    if decay.exchange.flagged {
        note.push(
            "2:1 energy exchange seen: the single-mode decrement is unreliable; trust the full-model values"
                .to_string(),
        );
        if !both {
            note.push(format!(
                "only the {} channel is recorded: the exchange is fitted through its imprint on that channel",
                decay.channel.as_str()
            ));
        }
    }
    note.push(format!(
        "Huber loss: residuals beyond {} sigma are down-weighted",
        opts.huber_scale
    ));
    if !held.is_empty() {
        note.push(format!("held: {}", held.join(", ")));
    }
    note.extend(
        summary
            .warnings
            .iter()
            .filter(|w| !w.contains("started from"))
            .cloned(),
    );
    let source = format!(
        "ODE fit of the run ({} model, {} case, {} channel{}, Huber loss)",
        summary.model,
        match case {
            RefineCase::Bounce => "bounce",
            RefineCase::Swing => "swing",
            RefineCase::Full => "full",
        },
        channels.join(" + "),
        if channels.len() == 1 { "" } else { "s" }
    );
    Ok(Refined {
        refinement: Refinement {
            source,
            values,
            n_samples: summary.n_samples,
            downweighted_samples: summary.downweighted_samples,
            reduced_chi_square: summary.reduced_chi_square,
            note: Some(note.join("\n")),
        },
        case,
        summary,
        prediction,
    })
}

fn meaning(name: &str) -> &'static str {
    match name {
        "k" => "spring constant",
        "Ft" => "spring pre-tension",
        "c_r" => "radial viscous damping",
        "c_theta" => "pivot viscous damping",
        "tau_c" => "pivot Coulomb torque",
        "k3" => "cubic spring coefficient",
        _ => "",
    }
}

/// A case's fit: summary, held values (in words), prediction of the analysed channel.
type CaseFit = (FitSummary, Vec<String>, Option<Vec<f64>>);

/// Fit one case; returns the summary, the held values (in words) and the
/// prediction of the analysed channel.
fn fit_case(
    ds: &Dataset,
    run: &Run,
    decay: &DecayResult,
    case: RefineCase,
    opts: &RefineOptions,
) -> Result<CaseFit, RefineError> {
    let rig = &ds.rig;
    let nom = &ds.nominal;
    let mut features = Feature::MODEL_MD.to_vec();
    if rig.spring_mass_kg.is_none() {
        // Without m_s the spring's inertia cannot enter (prepare would refuse).
        features.retain(|f| *f != Feature::SpringMass);
    }
    if opts.spring_cubic {
        features.push(Feature::SpringCubic);
    }
    let model = SpringPendulum::new(&features);
    let m = rig.mass_kg.expect("checked");
    let ms = rig.spring_mass_kg.unwrap_or(0.0);
    let (big_m, mu) = (m + ms / 3.0, m + ms / 2.0);
    let g = rig.gravity_m_s2.expect("checked");
    let l = rig.unstretched_length_m.expect("checked");
    let omega = decay.frequency.omega_n_rad_s.value;
    let zeta = decay
        .normalised
        .iter()
        .find(|v| v.name == "zeta")
        .map(|v| v.estimate.value);

    let mut values: Vec<(String, f64)> = vec![];
    let mut free: Vec<&str> = vec![];
    let mut held: Vec<String> = vec![];
    let mut hold = |name: &str, v: f64, why: &str, values: &mut Vec<(String, f64)>| {
        values.push((name.to_string(), v));
        held.push(format!("{name} = {v} ({why})"));
    };
    // k: [nominal], else from the bounce frequency k = M omega_r^2 when the
    // analysed channel is the bounce.
    let k = match (nom.k_n_per_m, decay.channel) {
        (Some(k), _) => Some(k),
        (None, Coordinate::Stretch) => Some(big_m * omega * omega),
        (None, Coordinate::Angle) => None,
    };
    match case {
        RefineCase::Bounce => {
            let k = k.expect("stretch channel gives k");
            // Ft from the equilibrium stretch (the decay offset): mu g = Ft + k rs.
            let ft = nom
                .pretension_n
                .unwrap_or_else(|| (mu * g - k * decay.offset.value).max(0.0));
            let cr = si_value(decay, "c_r")
                .or(zeta.map(|z| 2.0 * z * omega * big_m))
                .unwrap_or(2.0 * big_m / 60.0);
            values.extend([("k".into(), k), ("Ft".into(), ft), ("c_r".into(), cr)]);
            free.extend(["k", "Ft", "c_r"]);
            // Swing is negligible in a bounce run: its pivot terms are held.
            hold(
                "c_theta",
                nom.c_theta_n_m_s_per_rad.unwrap_or(0.0),
                "pivot terms do not act on a vertical bounce",
                &mut values,
            );
            hold(
                "tau_c",
                nom.tau_c_n_m.unwrap_or(0.0),
                "pivot terms do not act on a vertical bounce",
                &mut values,
            );
        }
        RefineCase::Swing => {
            let Some(k) = k else {
                return Err(RefineError::MissingRig(vec![
                    "[nominal] k_N_per_m (a swing run alone does not give k)".into(),
                ]));
            };
            // Ft from the measured small-swing frequency: omega^2 = mu g / (M L),
            // L = l + rs, rs = (mu g - Ft) / k.
            let len = mu * g / (big_m * omega * omega);
            let ft = (mu * g - k * (len - l)).max(0.0);
            values.extend([("Ft".into(), ft)]);
            hold("k", k, "a swing hardly depends on k", &mut values);
            hold(
                "c_r",
                nom.c_r_n_s_per_m.unwrap_or(0.0),
                "no bounce in a swing run",
                &mut values,
            );
            values.extend([
                (
                    "c_theta".into(),
                    si_value(decay, "c_theta").unwrap_or(2.0 * big_m * len * len / 60.0),
                ),
                (
                    "tau_c".into(),
                    si_value(decay, "tau_c").unwrap_or(1e-4 * mu * g * len),
                ),
            ]);
            free.extend(["Ft", "c_theta", "tau_c"]);
        }
        RefineCase::Full => {
            if let Some(k) = k {
                values.push(("k".into(), k));
            }
            if let Some(ft) = nom.pretension_n {
                values.push(("Ft".into(), ft));
            }
            for (name, v) in [
                ("c_r", si_value(decay, "c_r").or(nom.c_r_n_s_per_m)),
                (
                    "c_theta",
                    si_value(decay, "c_theta").or(nom.c_theta_n_m_s_per_rad),
                ),
                ("tau_c", si_value(decay, "tau_c").or(nom.tau_c_n_m)),
            ] {
                if let Some(v) = v {
                    values.push((name.into(), v));
                }
            }
            free.extend(["k", "Ft", "c_r", "c_theta", "tau_c"]);
        }
    }
    if opts.spring_cubic {
        free.push("k3");
    }
    let sub = sub_run(run, case, decay.channel);
    let fitted_stretch = sub.stretch_m.is_some();
    let ds_one = Dataset {
        runs: vec![sub],
        ..ds_without_runs(ds)
    };
    let req = IdentifyRequest {
        model,
        runs: vec![run.name.clone()],
        free: Some(free.iter().map(|s| s.to_string()).collect()),
        values,
        offsets: false,
        priors: vec![],
        noise: BTreeMap::new(),
        loss: RobustLoss::Huber {
            scale: opts.huber_scale,
        },
        latency: if opts.stretch_latency && fitted_stretch {
            vec![crate::fit::dynamic::Latency {
                channel: Channel::Stretch,
                seconds: 0.0,
                free: true,
            }]
        } else {
            vec![]
        },
        options: opts.fit.clone(),
    };
    let prepared = prepare(&ds_one, &req)?;
    let fit = solve(&req.model, &prepared, &req)?;
    let column = decay.channel.channel();
    let prediction = predictions(&req.model, &fit.solved, &req.options.tol)
        .ok()
        .and_then(|mut p| {
            let ci = fit.solved.runs[0]
                .channels
                .iter()
                .position(|c| c.name == column)?;
            Some(p[0].swap_remove(ci))
        });
    Ok((summarise(&ds_one, &req, &prepared, &fit), held, prediction))
}

/// A copy of the dataset's header (rig, nominal, sensors, hashes) without runs.
fn ds_without_runs(ds: &Dataset) -> Dataset {
    Dataset {
        root: ds.root.clone(),
        name: ds.name.clone(),
        description: ds.description.clone(),
        rig: ds.rig.clone(),
        nominal: ds.nominal.clone(),
        sensors: ds.sensors.clone(),
        limits: ds.limits,
        camera: ds.camera.clone(),
        bob: ds.bob.clone(),
        pull_test: None,
        sensor_tables: vec![],
        runs: vec![],
        warnings: vec![],
        input_sha256: ds.input_sha256.clone(),
        hand_starts: vec![],
    }
}

/// `fits/<dataset>/decay-<run>.json`: the analysis, with the refinement's fit
/// behind it when one was made.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct DecayReport {
    /// Dataset name (the CSV's folder name for a bare run).
    pub dataset: String,
    /// Run name.
    pub run: String,
    /// Why this channel was analysed.
    pub channel_choice: String,
    /// Toolkit version.
    pub toolkit_version: String,
    /// SHA-256 of the input files, keyed by path relative to the dataset root.
    pub input_sha256: BTreeMap<String, String>,
    /// The decay analysis (its `refinement` slot filled when refined).
    pub decay: DecayResult,
    /// Refinement case, when refined.
    pub refinement_case: Option<RefineCase>,
    /// Why no refinement was made, when none was.
    pub refinement_skipped: Option<String>,
    /// The dynamic fit behind the refinement.
    pub refinement_fit: Option<FitSummary>,
}
