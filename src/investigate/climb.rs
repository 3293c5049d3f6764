//! The climb: calibrations and decays first, then forward selection up the
//! hierarchy of relaxations until a model is adequate on the validation runs.

use super::candidates::Precision;
use super::*;
use crate::data::Channel;

/// Static stretch of the documents' rig [m] added to the unstretched length
/// for the pendulum's restoring stiffness `mu g (l + stretch)` that the
/// constant-step (Coulomb) diagnosis compares with. A diagnostic scale only:
/// no estimate depends on it.
const DOCUMENTED_STATIC_STRETCH_M: f64 = 0.07;

/// Run the whole loop on a loaded dataset.
pub fn investigate(
    ds: &Dataset,
    opts: &InvestigateOptions,
) -> Result<Investigation, InvestigateError> {
    let mut notes: Vec<String> = vec![];
    opts.thresholds
        .validate()
        .map_err(|e| InvestigateError::Setup(format!("verdict thresholds: {e}")))?;

    // 1-3. Sensor calibrations, the pull test, the decay runs.
    let Groundwork {
        sensors,
        pull_test,
        pull_test_robust,
        decays,
        decay_signals,
    } = groundwork(ds, opts, &mut notes);

    // 4. Which runs estimate and which validate.
    let free_runs: Vec<&str> = ds
        .runs
        .iter()
        .filter(|r| matches!(r.meta.kind, None | Some(RunKind::Free)) && r.channels().len() == 2)
        .map(|r| r.name.as_str())
        .collect();
    let validation_runs: Vec<String> = match &opts.validate {
        Some(v) => v.clone(),
        None => {
            let declared: Vec<String> = ds
                .runs
                .iter()
                .filter(|r| r.meta.role == Some(Role::Validate))
                .map(|r| r.name.clone())
                .collect();
            if !declared.is_empty() {
                declared
            } else {
                free_runs
                    .last()
                    .map(|s| vec![s.to_string()])
                    .unwrap_or_default()
            }
        }
    };
    for v in &validation_runs {
        if !ds.runs.iter().any(|r| &r.name == v) {
            return Err(InvestigateError::Setup(format!(
                "no run '{v}' to validate on"
            )));
        }
    }
    let estimation_runs: Vec<String> = {
        let declared: Vec<String> = ds
            .runs
            .iter()
            .filter(|r| r.meta.role == Some(Role::Estimate) && !validation_runs.contains(&r.name))
            .map(|r| r.name.clone())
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
    // One recording is enough (see `split::split_alone`).
    let why = "no other run to estimate from, and the validation run cannot be split in time";
    let (split_dataset, estimation_runs, validation_runs, splits) =
        split::split_alone(ds, estimation_runs, validation_runs, opts.split_fraction)
            .map_err(|e| InvestigateError::Setup(format!("{why}: {e}")))?;
    let (recorded, ds) = (ds, split_dataset.as_ref().unwrap_or(ds));
    if estimation_runs.is_empty() {
        return Err(InvestigateError::Setup(
            "no free run with both channels to estimate from (declare role = \"estimate\" in a run's TOML)".into(),
        ));
    }
    let mu_g_l = match (
        ds.rig.mass_kg,
        ds.rig.gravity_m_s2,
        ds.rig.unstretched_length_m,
    ) {
        (Some(m), Some(g), Some(l)) => {
            let ms = ds.rig.spring_mass_kg.unwrap_or(0.0);
            Some((m + ms / 2.0) * g * (l + DOCUMENTED_STATIC_STRETCH_M))
        }
        _ => None,
    };
    let seed_values = seeds(pull_test.as_ref(), &decays);
    // The weight the spring carries at rest (bob plus half the spring), for
    // the tangent of a nonlinear pull-test law.
    let weight_n = ds.rig.mass_kg.map(|m| {
        (m + ds.rig.spring_mass_kg.unwrap_or(0.0) / 2.0)
            * ds.rig.gravity_m_s2.unwrap_or(STANDARD_GRAVITY_M_S2)
    });
    // A camera's marker offset is estimated unless rig.toml gives it.
    let fit_marker = ds.camera.marker_m.is_none() && ds.runs.iter().any(|r| r.is_camera());
    let calibration_of = |spec: &ModelSpec| {
        pull_test
            .as_ref()
            .and_then(|p| Calibration::for_model(p, &model_of(spec), weight_n))
    };

    // Before any fit: do the estimation runs carry anything to identify?
    {
        let design = ModelSpec {
            model: "design".into(),
            stretch_latency: false,
            held: vec![],
        };
        let req = request(
            &design,
            estimation_runs.clone(),
            seed_values.clone(),
            None,
            None,
            fit_marker,
            opts,
        );
        let prepared = prepare(ds, &req)?;
        let pre = crate::fit::prefit::prefit(&req.model, &prepared.setup, &req.options.tol);
        if !pre.identifiable() {
            return Err(InvestigateError::NotIdentifiable(
                pre.sentences.first().cloned().unwrap_or_default(),
            ));
        }
    }

    // 5. The climb.
    let mut steps: Vec<ModelStep> = vec![];
    let mut spec = ModelSpec {
        model: "design".into(),
        stretch_latency: false,
        held: vec![],
    };
    let mut because: Vec<String> = vec![];
    let mut added: Option<String> = None;
    let mut removed: Option<String> = None;
    let mut current: Option<Solved> = None;
    let mut series: Vec<RunSeries> = vec![];
    let mut work = ClimbWork::default();
    // Fits of models the climb passes by need only rank them: they are solved
    // at `Precision::Ranking`. A model judged adequate on a ranking fit is
    // fitted to convergence and judged again (`converging`).
    let mut converging = false;
    loop {
        progress(opts, &format!("fit {}", spec.label()));
        let calibration = calibration_of(&spec);
        let precision = if converging {
            Precision::Converged
        } else {
            Precision::Ranking
        };
        let at_precision = |mut req: IdentifyRequest| {
            precision.apply(&mut req);
            req
        };
        // The fit the climb scores (with the configured loss).
        let scored = match current.take() {
            Some(s) => s,
            None => {
                work.fits += 1;
                fit_and_predict(
                    ds,
                    &at_precision(request(
                        &spec,
                        estimation_runs.clone(),
                        seed_values.clone(),
                        None,
                        None,
                        fit_marker,
                        opts,
                    )),
                    calibration.as_ref(),
                )?
            }
        };
        let (scoring_aic, scoring_bic) = (scored.summary.aic, scored.summary.bic);
        // A robust loss that down-weights much of a channel hides a wrong
        // model: the step is reported from a plain least-squares refit.
        let overreach = overreaching(&scored, opts.loss);
        let model = model_of(&spec);
        let remaining: Vec<Relaxation> = Relaxation::for_dataset(ds)
            .into_iter()
            .filter(|r| !has(&spec, *r))
            .collect();
        let keep = opts.fit_best_candidates.unwrap_or(remaining.len());
        let ctx = candidates::Context {
            ds,
            estimation_runs: &estimation_runs,
            seed_values: &seed_values,
            fit_marker,
            opts,
            calibration_of: &calibration_of,
            spec: &spec,
            model: &model,
            scored: &scored,
        };
        let screens = keep < remaining.len();
        if !overreach.is_empty() {
            progress(
                opts,
                &format!("plain least-squares refit of {}", spec.label()),
            );
            work.fits += 1;
            work.warm_started += 1;
        }
        // Held-out runs: physical parameters held, only the start estimated
        // (fitted here, judged below).
        let validate = |solved: &Solved| {
            let fit = &solved.summary;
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
                    let req = at_precision(request(
                        &spec,
                        vec![v.clone()],
                        held.clone(),
                        Some(vec![]),
                        Some(latency),
                        false,
                        opts,
                    ));
                    let outcome = fit_and_predict(ds, &req, None).map(|vs| {
                        // Judged on the residual whitened against the
                        // estimation's parameter uncertainty (see `heldout`).
                        let whitened = super::heldout::whitened_residuals(
                            &req.model,
                            &solved.fit,
                            &vs.fit,
                            &req.options.tol,
                            opts.dropout_sigmas,
                        );
                        (vs, whitened)
                    });
                    (v.clone(), outcome)
                })
                .collect::<Vec<_>>()
        };
        // The plain refit (when the robust loss overreaches), then the
        // held-out fits of the fit the step is judged on.
        let judged_fits = || {
            let plain = (!overreach.is_empty()).then(|| {
                plain_refit(
                    ds,
                    &spec,
                    &scored,
                    RefitOf {
                        runs: &estimation_runs,
                        calibration: calibration.as_ref(),
                        fit_marker,
                        precision,
                    },
                    opts,
                )
            });
            let validations = validate(match &plain {
                Some(Ok(p)) => p,
                _ => &scored,
            });
            (plain, validations)
        };
        // A model passed by on a ranking fit is all but never adequate: its
        // relaxations are screened beside those fits (the screening starts
        // from the scored fit, not from them), on the cores they leave idle,
        // and the screening is dropped if the model is adequate after all.
        let ((plain, validations), mut screened) = if screens && !converging {
            let (judged, order) =
                rayon::join(judged_fits, || candidates::screened_order(&ctx, &remaining));
            work.screening_fits += remaining.len();
            (judged, Some(order))
        } else {
            (judged_fits(), None)
        };
        let plain = match plain {
            Some(Err(e)) => {
                notes.push(format!(
                    "{}: the plain least-squares refit failed ({e}); the robust fit is reported",
                    spec.label()
                ));
                None
            }
            Some(Ok(p)) => Some(p),
            None => None,
        };
        let solved = plain.as_ref().unwrap_or(&scored);
        let fit = &solved.summary;
        let params: Vec<f64> = fit
            .parameter_order
            .iter()
            .map(|n| fit.parameters[n].value)
            .collect();
        let (wr, wt) = model.linear_frequencies(&params);
        let freqs = (wr / std::f64::consts::TAU, wt / std::f64::consts::TAU);
        let mut runs: Vec<RunReport> = vec![];
        let mut keep_series = |fr: &FittedRun, role: Role| {
            let entry = match series.iter_mut().position(|s| s.run == fr.name) {
                Some(i) => &mut series[i],
                None => {
                    series.push(RunSeries {
                        run: fr.name.clone(),
                        role,
                        time_s: fr.time_s.clone(),
                        channels: fr
                            .channels
                            .iter()
                            .map(|c| SeriesChannel {
                                name: c.name,
                                measured: c.measured.clone(),
                                predicted: BTreeMap::new(),
                            })
                            .collect(),
                    });
                    series.last_mut().expect("just pushed")
                }
            };
            for c in &fr.channels {
                if let Some(sc) = entry.channels.iter_mut().find(|sc| sc.name == c.name) {
                    sc.predicted.insert(spec.label(), c.predicted.clone());
                }
            }
        };
        for fr in &solved.runs {
            keep_series(fr, Role::Estimate);
            runs.push(RunReport {
                run: fr.name.clone(),
                role: Role::Estimate,
                channels: fr
                    .channels
                    .iter()
                    .filter_map(|c| analyse_channel(&fr.time_s, c, fit.n_estimated, freqs, opts))
                    .collect(),
            });
        }
        for (v, outcome) in validations {
            work.fits += 1;
            work.warm_started += 1;
            match outcome {
                Ok((vs, whitened)) => {
                    if whitened.is_none() {
                        notes.push(format!(
                            "{}: validation run {v} judged without the parameter uncertainty (no covariance or sensitivities)",
                            spec.label()
                        ));
                    }
                    for (ri, fr) in vs.runs.iter().enumerate() {
                        keep_series(fr, Role::Validate);
                        let judged_channels: Vec<FittedChannel> = fr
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
                        runs.push(RunReport {
                            run: fr.name.clone(),
                            role: Role::Validate,
                            channels: judged_channels
                                .iter()
                                .filter_map(|c| {
                                    analyse_channel(
                                        &fr.time_s,
                                        c,
                                        vs.summary.n_estimated,
                                        freqs,
                                        opts,
                                    )
                                })
                                .collect(),
                        });
                    }
                }
                Err(e) => notes.push(format!(
                    "{}: validation run {v} could not be re-simulated: {e}",
                    spec.label()
                )),
            }
        }
        let validation: Vec<&RunReport> =
            runs.iter().filter(|r| r.role == Role::Validate).collect();
        let judged = if validation.is_empty() {
            runs.iter().collect::<Vec<_>>()
        } else {
            validation
        };
        let failing: Vec<String> = judged
            .iter()
            .flat_map(|r| {
                r.channels
                    .iter()
                    .filter(|c| !c.assessment.verdict.adequate)
                    .map(move |c| {
                        format!(
                            "{} {}: {}",
                            r.run,
                            c.channel,
                            c.assessment.verdict.reasons.join("; ")
                        )
                    })
            })
            .collect();
        let objections = fit_objections(&model, fit, calibration.as_ref());
        // Residuals at the noise floor are not enough: the model must explain
        // the motion and agree with the pull test (see `guards::not_explained`).
        let mut failing = failing;
        failing.extend(guards::not_explained(
            judged.iter().flat_map(|r| {
                r.channels
                    .iter()
                    .map(move |c| (r.run.as_str(), c.channel.as_str(), &c.assessment.statistics))
            }),
            &objections,
        ));
        let adequate = failing.is_empty() && judged.iter().all(|r| !r.channels.is_empty());
        let mut verdict = if adequate {
            format!(
                "adequate: on the {} run(s) the residuals are at the noise floor and white",
                if judged.iter().any(|r| r.role == Role::Validate) {
                    "validation"
                } else {
                    "estimation"
                }
            )
        } else {
            format!("inadequate: {}", failing.join(" | "))
        };
        if !objections.is_empty() {
            verdict.push_str(&format!(
                "; estimates in question: {}",
                objections
                    .iter()
                    .map(Objection::sentence)
                    .collect::<Vec<_>>()
                    .join("; ")
            ));
        }
        if adequate && !converging {
            // Judged adequate on a ranking fit: fit it to convergence from
            // where it stopped, and judge that.
            converging = true;
            let mut req = request(
                &spec,
                estimation_runs.clone(),
                start_values(Some(&scored.summary), &seed_values),
                None,
                None,
                fit_marker,
                opts,
            );
            req.options.first_window_s = None;
            work.fits += 1;
            work.warm_started += 1;
            current = Some(fit_and_predict_from(
                ds,
                &req,
                calibration.as_ref(),
                Some(&scored.fit.solved),
            )?);
            continue;
        }
        let symptoms = if adequate {
            vec![]
        } else {
            diagnose(&spec, solved, mu_g_l)
        };

        // Score every remaining relaxation from this model: screen them all,
        // fit the most promising in full, choose by the one rule (`select`).
        let mut choice = None;
        if !adequate {
            progress(
                opts,
                &format!("try {} relaxations of {}", remaining.len(), spec.label()),
            );
            let order: Vec<candidates::Screened> = if screens {
                screened.take().unwrap_or_else(|| {
                    work.screening_fits += remaining.len();
                    candidates::screened_order(&ctx, &remaining)
                })
            } else {
                remaining
                    .iter()
                    .map(|r| candidates::Screened::unscreened(*r))
                    .collect()
            };
            let from = Judged {
                model: &model,
                fit: &scored.summary,
                calibration: calibration.as_ref(),
            };
            let c = select::try_relaxations(&ctx, &order, keep, from, opts.selection_level);
            work.candidate_fits += c.fits;
            work.fits += c.fits;
            work.warm_started += c.fits;
            choice = Some(c);
        }
        let (candidates, accepted, refused_better) = match choice {
            Some(c) => {
                notes.extend(c.notes);
                (c.candidates, c.accepted, c.refused_better)
            }
            None => (vec![], None, vec![]),
        };
        // An adequate model's every term must be needed (`backward`).
        let (backward, unneeded) = if adequate {
            let (checks, u) = backward::check(&ctx, opts.selection_level);
            let refits = checks.iter().filter(|c| c.by == "likelihood-ratio").count();
            work.fits += refits;
            work.warm_started += refits;
            (checks, u)
        } else {
            (vec![], None)
        };
        let mut step_fit = solved.summary.clone();
        if adequate {
            // The chosen model's profile likelihoods, for the report.
            let mut options = DynamicOptions::default();
            options.lm.loss = plain.as_ref().map_or(opts.loss, |_| RobustLoss::Squared);
            if let Some(p) = crate::fit::profile::profile_all(&model, &solved.fit, &options) {
                step_fit.attach_profiles(p);
            }
        }
        steps.push(ModelStep {
            spec: spec.clone(),
            added: added.clone(),
            because: because.clone(),
            fit: step_fit,
            runs,
            adequate,
            verdict,
            diagnoses: symptoms.iter().map(Symptom::sentence).collect(),
            symptoms: symptoms.clone(),
            candidates,
            static_beside_dynamic: calibration
                .as_ref()
                .map(|c| beside(c, &solved.summary))
                .unwrap_or_default(),
            calibration,
            objections,
            overreach,
            scoring_aic,
            scoring_bic,
            removed: removed.take(),
            backward,
        });
        if let Some(u) = unneeded {
            because = vec![format!(
                "the backward check does not need \"{}\" ({}): without it the likelihood-ratio test gives p = {:.2} at the {} level; the model without it is judged",
                u.relaxation.assumption(),
                u.relaxation.name(),
                u.p_value,
                opts.selection_level
            )];
            added = None;
            removed = Some(u.relaxation.name().to_string());
            spec = u.spec;
            current = Some(u.solved);
            converging = true;
            continue;
        }
        if adequate || steps.last().is_some_and(|s| s.removed.is_some()) {
            // A model without an unneeded term that is not adequate: the
            // adequate one before it stays chosen (adequacy before parsimony).
            break;
        }
        match accepted {
            Some(a) => {
                because = reasons_for(&a, &symptoms, &spec, steps.last(), refused_better);
                added = Some(a.relaxation.name().to_string());
                spec = a.spec;
                current = Some(a.solved);
                converging = false;
            }
            None => {
                notes.extend(
                    refused_better
                        .iter()
                        .map(|w| format!("{}: {w}", spec.label())),
                );
                notes.push(format!(
                    "no relaxation of {} passes the likelihood-ratio test at the {} level without objections: the climb stops",
                    spec.label(),
                    opts.selection_level
                ));
                break;
            }
        }
    }

    // After a split in time, the reported numbers use all of the recording.
    let climbed = final_fit::Climbed::new(recorded, &splits, &seed_values, fit_marker);
    let final_fit = final_fit::after_split(&climbed, &mut steps, opts, &mut notes);
    let chosen = chosen_step(&steps).map(|s| s.spec.label());
    let (conclusion, best_inadequate) = conclude(&steps, final_fit.as_ref());
    let audit = audit(&steps, pull_test.as_ref(), &decays, chosen.is_some());
    let mut provenance = BTreeMap::new();
    provenance.insert("toolkit_version".into(), crate::io::toolkit_version());
    provenance.insert("loss".into(), format!("{:?}", opts.loss));
    provenance.insert("dropout_sigmas".into(), opts.dropout_sigmas.to_string());
    provenance.insert("selection_level".into(), opts.selection_level.to_string());
    provenance.insert("validation_runs".into(), validation_runs.join(","));
    if !splits.is_empty() {
        provenance.insert("split_fraction".into(), opts.split_fraction.to_string());
    }
    Ok(Investigation {
        dataset: ds.name.clone(),
        description: ds.description.clone(),
        estimation_runs,
        validation_runs,
        sensors,
        pull_test,
        pull_test_robust,
        decays,
        steps,
        splits,
        final_fit,
        chosen,
        best_inadequate,
        conclusion,
        rule: opts.thresholds.describe(),
        audit,
        notes,
        provenance,
        input_sha256: ds.input_sha256.clone(),
        work,
        series,
        decay_signals,
    })
}

/// Why the climb takes a relaxation: the symptoms it answers, its test, the
/// parameters held on a bound, the stand-ins it replaces, the refused ones.
fn reasons_for(
    a: &select::Accepted,
    symptoms: &[Symptom],
    spec: &ModelSpec,
    step: Option<&ModelStep>,
    refused_better: Vec<String>,
) -> Vec<String> {
    let r = a.relaxation;
    let mut why: Vec<String> = symptoms
        .iter()
        .filter(|d| r.answers(d))
        .map(Symptom::sentence)
        .collect();
    let tried = step.map_or(&[][..], |s| &s.candidates[..]);
    let fitted = tried.iter().filter(|c| c.fitted).count();
    why.push(format!(
        "relaxing \"{}\" ({}) lowers the objective by {:.1} with {} more parameter(s) (likelihood-ratio p = {:.1e}{}), the lowest AIC of the {} relaxations tried{}",
        r.assumption(),
        r.adds(),
        a.test.gain,
        a.test.dof,
        a.test.p_value,
        if a.test.scale > 1.0 {
            format!(", the gain scaled by the reduced chi-square {:.2}", a.test.scale)
        } else {
            String::new()
        },
        tried.len(),
        if fitted < tried.len() {
            format!(" (the {fitted} that screened best fitted in full)")
        } else {
            String::new()
        },
    ));
    for d in &a.swapped_out {
        why.push(format!(
            "it replaces \"{}\": with it added, that term's parameters run to where its effect is off",
            d.name()
        ));
    }
    for (name, value) in a.spec.held.iter().filter(|h| !spec.held.contains(h)) {
        why.push(format!(
            "{name} ran onto its bound {value} when fitted: the data do not resolve it, so it is held there"
        ));
    }
    why.extend(refused_better);
    why
}
