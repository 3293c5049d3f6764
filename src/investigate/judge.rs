//! The one judge: whether a fitted model is adequate.
//!
//! The climb, [`held_out_verdict`] (and through it `verdict-check` and the
//! Python binding) decide "adequate" here, with the same run roles
//! ([`footing`]), the same pull-test prior, the same marker handling, the same
//! held-out whitening and the same guards. Nothing else decides it.
//!
//! A model is adequate when every channel of every validation run (of every
//! estimation run when there is none) is at the noise floor and white, once
//! the validation residual is whitened against the estimation's parameter
//! uncertainty (`heldout`), and the guards find the motion explained
//! (`guards::not_explained`).

use super::candidates::Precision;
use super::*;
use crate::data::Channel;

/// Static stretch of the documents' rig [m] added to the unstretched length
/// for the pendulum's restoring stiffness `mu g (l + stretch)` that the
/// constant-step (Coulomb) diagnosis compares with. A diagnostic scale only:
/// no estimate depends on it.
const DOCUMENTED_STATIC_STRETCH_M: f64 = 0.07;

/// What every fit and every judgement of one investigation shares: the runs'
/// roles (after a split in time of a lone recording), the physical seeds, the
/// pull-test prior and the marker.
pub(super) struct Footing {
    /// The recording split in time, when one run had to serve both roles.
    pub(super) split_dataset: Option<Dataset>,
    pub(super) splits: Vec<split::TimeSplit>,
    pub(super) estimation_runs: Vec<String>,
    pub(super) validation_runs: Vec<String>,
    pub(super) seed_values: Vec<(String, f64)>,
    /// A camera's marker offset is estimated unless rig.toml gives it.
    pub(super) fit_marker: bool,
    /// The weight the spring carries at rest (bob plus half the spring), for
    /// the tangent of a nonlinear pull-test law.
    pub(super) weight_n: Option<f64>,
    /// The pendulum's restoring stiffness scale for the Coulomb diagnosis.
    pub(super) mu_g_l: Option<f64>,
}

impl Footing {
    /// The dataset the fits see (the split one after a split).
    pub(super) fn dataset<'a>(&'a self, recorded: &'a Dataset) -> &'a Dataset {
        self.split_dataset.as_ref().unwrap_or(recorded)
    }
}

/// The pull test as the prior of a model's fit.
pub(super) fn calibration_for(
    pull_test: Option<&PullFit>,
    spec: &ModelSpec,
    weight_n: Option<f64>,
) -> Option<Calibration> {
    pull_test.and_then(|p| Calibration::for_model(p, &model_of(spec), weight_n))
}

/// Which runs estimate and which validate: `opts.validate`, else the runs
/// declared `role = "validate"`, else the last free run; the estimation runs
/// are the declared ones, else the other free runs. A lone recording is split
/// in time (`split::split_alone`).
pub(super) fn footing(
    ds: &Dataset,
    opts: &InvestigateOptions,
    seed_values: Vec<(String, f64)>,
) -> Result<Footing, InvestigateError> {
    let free_runs: Vec<&str> = ds
        .runs
        .iter()
        .filter(|r| matches!(r.meta.kind, None | Some(RunKind::Free)) && r.channels().len() == 2)
        .map(|r| r.name.as_str())
        .collect();
    let declared = |role: Role| -> Vec<String> {
        ds.runs
            .iter()
            .filter(|r| r.meta.role == Some(role))
            .map(|r| r.name.clone())
            .collect()
    };
    let validation_runs: Vec<String> = match &opts.validate {
        Some(v) => v.clone(),
        None if !declared(Role::Validate).is_empty() => declared(Role::Validate),
        None => free_runs
            .last()
            .map(|s| vec![s.to_string()])
            .unwrap_or_default(),
    };
    check_validation_runs(ds, &validation_runs)?;
    let estimation_runs: Vec<String> = {
        let declared: Vec<String> = declared(Role::Estimate)
            .into_iter()
            .filter(|r| !validation_runs.contains(r))
            .collect();
        if !declared.is_empty() {
            declared
        } else {
            free_runs
                .iter()
                .filter(|r| !validation_runs.iter().any(|v| v == *r))
                .map(|s| s.to_string())
                .collect()
        }
    };
    let (split_dataset, estimation_runs, validation_runs, splits) =
        split::split_alone(ds, estimation_runs, validation_runs, opts.split_fraction)
            .map_err(|e| InvestigateInputError::CannotSplit(e.to_string()))?;
    if estimation_runs.is_empty() {
        return Err(InvestigateInputError::NoEstimationRun.into());
    }
    let rig = &ds.rig;
    let mu_g_l = match (rig.mass_kg, rig.gravity_m_s2, rig.unstretched_length_m) {
        (Some(m), Some(g), Some(l)) => {
            let ms = rig.spring_mass_kg.unwrap_or(0.0);
            Some((m + ms / 2.0) * g * (l + DOCUMENTED_STATIC_STRETCH_M))
        }
        _ => None,
    };
    let weight_n = rig.mass_kg.map(|m| {
        (m + rig.spring_mass_kg.unwrap_or(0.0) / 2.0)
            * rig.gravity_m_s2.unwrap_or(STANDARD_GRAVITY_M_S2)
    });
    Ok(Footing {
        split_dataset,
        splits,
        estimation_runs,
        validation_runs,
        seed_values,
        fit_marker: ds.camera.marker_m.is_none() && ds.runs.iter().any(|r| r.is_camera()),
        weight_n,
        mu_g_l,
    })
}

/// A validation run refitted with the estimation's physical parameters (and
/// marker and latency) held, only its initial state estimated; with its
/// residual whitened against the estimation's parameter uncertainty
/// (`None`: no covariance or sensitivities to whiten with).
pub(super) type HeldOutFit = (
    String,
    Result<(Solved, Option<Vec<Vec<Vec<f64>>>>), InvestigateError>,
);

/// Fit every validation run with `estimation`'s parameters held.
pub(super) fn fit_held_out(
    ds: &Dataset,
    spec: &ModelSpec,
    estimation: &Solved,
    validation_runs: &[String],
    precision: Precision,
    opts: &InvestigateOptions,
) -> Vec<HeldOutFit> {
    let fit = &estimation.summary;
    let held: Vec<(String, f64)> = fit
        .parameter_order
        .iter()
        .map(|n| (n.clone(), fit.parameters[n].value))
        .chain(fit.marker_m.as_ref().map(|m| (MARKER.to_string(), m.value)))
        .collect();
    let latency = fit.latency.get(&Channel::Stretch).map_or(0.0, |p| p.value);
    validation_runs
        .iter()
        .map(|v| {
            let mut req = request(
                spec,
                vec![v.clone()],
                held.clone(),
                Some(vec![]),
                Some(latency),
                false,
                opts,
            );
            precision.apply(&mut req);
            let outcome = fit_and_predict(ds, &req, None).map(|vs| {
                let whitened = super::heldout::whitened_residuals(
                    &req.model,
                    &estimation.fit,
                    &vs.fit,
                    &req.options.tol,
                    opts.dropout_sigmas,
                );
                (vs, whitened)
            });
            (v.clone(), outcome)
        })
        .collect()
}

/// Why a model is or is not adequate, as data.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct StepVerdict {
    /// Adequate on every judged channel, and the motion explained.
    pub adequate: bool,
    /// Judged on the validation runs (else on the estimation runs).
    pub on_validation: bool,
    /// Why not, per failing run-channel (and the guards' reasons).
    pub failing: Vec<String>,
}

impl StepVerdict {
    /// The verdict in words, with the objections to the estimates.
    pub fn sentence(&self, objections: &[Objection]) -> String {
        let mut s = if self.adequate {
            format!(
                "adequate: on the {} run(s) the residuals are at the noise floor and white",
                if self.on_validation {
                    "validation"
                } else {
                    "estimation"
                }
            )
        } else {
            format!("inadequate: {}", self.failing.join(" | "))
        };
        if !objections.is_empty() {
            let o: Vec<String> = objections.iter().map(Objection::sentence).collect();
            s.push_str(&format!("; estimates in question: {}", o.join("; ")));
        }
        s
    }
}

/// One fitted model, judged.
pub(super) struct Judgement {
    /// Every run's channel analyses (estimation runs, then validation runs).
    pub(super) runs: Vec<RunReport>,
    /// The validation runs as re-simulated (for the figures).
    pub(super) validation_fits: Vec<FittedRun>,
    /// What could not be judged, and why.
    pub(super) notes: Vec<String>,
    pub(super) objections: Vec<Objection>,
    pub(super) verdict: StepVerdict,
}

/// Judge `solved` (the estimation fit of `spec`) with its held-out fits.
pub(super) fn judge(
    spec: &ModelSpec,
    solved: &Solved,
    held_out: Vec<HeldOutFit>,
    calibration: Option<&Calibration>,
    opts: &InvestigateOptions,
) -> Judgement {
    let model = model_of(spec);
    let fit = &solved.summary;
    let params: Vec<f64> = fit
        .parameter_order
        .iter()
        .map(|n| fit.parameters[n].value)
        .collect();
    let (wr, wt) = model.linear_frequencies(&params);
    let freqs = (wr / std::f64::consts::TAU, wt / std::f64::consts::TAU);
    let analyse = |fr: &FittedRun, channels: &[FittedChannel], n: usize, role: Role| RunReport {
        run: fr.name.clone(),
        role,
        channels: channels
            .iter()
            .filter_map(|c| analyse_channel(&fr.time_s, c, n, freqs, opts))
            .collect(),
    };
    let mut runs: Vec<RunReport> = solved
        .runs
        .iter()
        .map(|fr| analyse(fr, &fr.channels, fit.n_estimated, Role::Estimate))
        .collect();
    let (mut notes, mut validation_fits) = (vec![], vec![]);
    for (v, outcome) in held_out {
        let (vs, whitened) = match outcome {
            Ok(o) => o,
            Err(e) => {
                notes.push(format!(
                    "{}: validation run {v} could not be re-simulated: {e}",
                    spec.label()
                ));
                continue;
            }
        };
        if whitened.is_none() {
            notes.push(format!(
                "{}: validation run {v} judged without the parameter uncertainty (no covariance or sensitivities)",
                spec.label()
            ));
        }
        for (ri, fr) in vs.runs.into_iter().enumerate() {
            // Judged on the residual whitened against the estimation's
            // parameter uncertainty: the "prediction" is measured - whitened.
            let judged: Vec<FittedChannel> = fr
                .channels
                .iter()
                .enumerate()
                .map(|(ci, c)| FittedChannel {
                    name: c.name,
                    measured: c.measured.clone(),
                    predicted: match &whitened {
                        Some(w) => c
                            .measured
                            .iter()
                            .zip(&w[ri][ci])
                            .map(|(y, wk)| y - wk)
                            .collect(),
                        None => c.predicted.clone(),
                    },
                    sigma: c.sigma,
                })
                .collect();
            runs.push(analyse(
                &fr,
                &judged,
                vs.summary.n_estimated,
                Role::Validate,
            ));
            validation_fits.push(fr);
        }
    }
    let objections = fit_objections(&model, fit, calibration);
    let verdict = verdict_of(&runs, &objections);
    Judgement {
        runs,
        validation_fits,
        notes,
        objections,
        verdict,
    }
}

/// The verdict of analysed runs: the validation runs when there are any.
fn verdict_of(runs: &[RunReport], objections: &[Objection]) -> StepVerdict {
    let on_validation = runs.iter().any(|r| r.role == Role::Validate);
    let judged: Vec<&RunReport> = runs
        .iter()
        .filter(|r| !on_validation || r.role == Role::Validate)
        .collect();
    let mut failing: Vec<String> = judged
        .iter()
        .flat_map(|r| {
            r.channels
                .iter()
                .filter(|c| !c.assessment.verdict.adequate)
                .map(move |c| {
                    let why = c.assessment.verdict.reasons.join("; ");
                    format!("{} {}: {why}", r.run, c.channel)
                })
        })
        .collect();
    // Residuals at the noise floor are not enough: the model must explain
    // the motion and agree with the pull test (see `guards::not_explained`).
    failing.extend(guards::not_explained(
        judged.iter().flat_map(|r| {
            r.channels
                .iter()
                .map(move |c| (r.run.as_str(), c.channel.as_str(), &c.assessment.statistics))
        }),
        objections,
    ));
    let adequate = failing.is_empty() && judged.iter().all(|r| !r.channels.is_empty());
    StepVerdict {
        adequate,
        on_validation,
        failing,
    }
}

/// The held-out verdict of one model, exactly as the climb judges it.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct HeldOutVerdict {
    /// Adequate on every channel of every validation run.
    pub adequate: bool,
    /// Why not, per failing run-channel.
    pub reasons: Vec<String>,
    /// Whether the estimation fit converged.
    pub converged: bool,
    /// The runs fitted.
    pub estimation_runs: Vec<String>,
    /// The runs judged (after a split in time, the later parts).
    pub validation_runs: Vec<String>,
}

/// Fit `spec` from `start` (over the physical seeds of the pull test and the
/// decay runs, which the climb starts from) and judge it as [`investigate`] judges a model at
/// convergence: the same run roles (`opts.validate`, the declared roles, a
/// split in time of a lone recording), the pull test as the same prior, the
/// marker estimated on the estimation runs and held on the validation runs,
/// the plain refit behind a robust loss that overreaches, the same guards.
pub fn held_out_verdict(
    ds: &Dataset,
    spec: &ModelSpec,
    start: &[(String, f64)],
    opts: &InvestigateOptions,
) -> Result<HeldOutVerdict, InvestigateError> {
    let mut notes = vec![];
    let ground = groundwork(ds, opts, &mut notes);
    let mut seeds = seeds(ground.pull_test.as_ref(), &ground.decays);
    seeds.retain(|(n, _)| !start.iter().any(|(s, _)| s == n));
    seeds.extend(start.iter().cloned());
    let footing = footing(ds, opts, seeds)?;
    let ds = footing.dataset(ds);
    let calibration = calibration_for(ground.pull_test.as_ref(), spec, footing.weight_n);
    let estimation = &footing.estimation_runs;
    let req = request(
        spec,
        estimation.clone(),
        footing.seed_values.clone(),
        None,
        None,
        footing.fit_marker,
        opts,
    );
    let scored = fit_and_predict(ds, &req, calibration.as_ref())?;
    let solved = match overreaching(&scored, opts.loss).is_empty() {
        true => scored,
        false => plain_refit(
            ds,
            spec,
            &scored,
            RefitOf {
                runs: estimation,
                calibration: calibration.as_ref(),
                fit_marker: footing.fit_marker,
                precision: Precision::Converged,
            },
            opts,
        )
        .unwrap_or(scored),
    };
    let held = fit_held_out(
        ds,
        spec,
        &solved,
        &footing.validation_runs,
        Precision::Converged,
        opts,
    );
    let judged = judge(spec, &solved, held, calibration.as_ref(), opts);
    Ok(HeldOutVerdict {
        adequate: judged.verdict.adequate,
        reasons: judged.verdict.failing,
        converged: solved.summary.converged,
        estimation_runs: footing.estimation_runs,
        validation_runs: footing.validation_runs,
    })
}

/// That every run named for validation is in `ds`; the error names the first
/// that is not, with the runs there are. The command line asks before any
/// other work, so a typo is told first.
pub fn check_validation_runs(ds: &Dataset, names: &[String]) -> Result<(), InvestigateInputError> {
    match names
        .iter()
        .find(|v| !ds.runs.iter().any(|r| &r.name == *v))
    {
        Some(v) => Err(InvestigateInputError::NoSuchValidationRun(
            v.clone(),
            ds.runs
                .iter()
                .map(|r| r.name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        )),
        None => Ok(()),
    }
}
