//! The climb: calibrations and decays first, then forward selection up the
//! hierarchy of relaxations until a model is adequate on the validation runs.

use super::*;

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

    // 5. The search, in both directions (see `search`).
    let setting = search::Setting {
        ds,
        opts,
        estimation_runs: &estimation_runs,
        validation_runs: &validation_runs,
        seed_values: &seed_values,
        fit_marker,
        calibration_of: &calibration_of,
        mu_g_l,
    };
    let mut log = search::Log::default();
    let mut steps = search::two_way(&setting, &mut log)?;
    let search::Log {
        notes: search_notes,
        work,
        series,
        directions,
    } = log;
    notes.extend(search_notes);

    // After a split in time, the reported numbers use all of the recording.
    let climbed = final_fit::Climbed::new(
        recorded,
        &splits,
        &seed_values,
        fit_marker,
        &estimation_runs,
    );
    let final_fit = final_fit::after_split(&climbed, &mut steps, opts, &mut notes);
    per_bob_check(
        ds,
        &mut steps,
        &estimation_runs,
        fit_marker,
        opts,
        &mut notes,
    );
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
        directions,
    })
}

/// Several bobs on one spring: k of each bob's estimation runs fitted alone
/// beside the joint value of the chosen model (else the last one fitted),
/// with a note for each bob that disagrees (see `fit::identify::per_bob_k`).
fn per_bob_check(
    ds: &Dataset,
    steps: &mut [ModelStep],
    estimation_runs: &[String],
    fit_marker: bool,
    opts: &InvestigateOptions,
    notes: &mut Vec<String>,
) {
    let Some(i) = steps
        .iter()
        .rposition(|s| s.adequate)
        .or_else(|| steps.len().checked_sub(1))
    else {
        return;
    };
    let step = &mut steps[i];
    let req = request(
        &step.spec,
        estimation_runs.to_vec(),
        vec![],
        None,
        None,
        fit_marker,
        opts,
    );
    let Some(check) = crate::fit::identify::per_bob_k(ds, &req, &step.fit) else {
        return;
    };
    for bob in check.bobs.iter().filter(|b| b.disagrees) {
        notes.push(format!(
            "bob {}: its runs alone give k = {:.4} N/m against the joint {:.4} N/m of {} (z = {:.2}, {}); \
             one spring has one k, so this bob's own terms or runs are in question",
            bob.bob,
            bob.k.as_ref().map_or(f64::NAN, |k| k.value),
            check.joint.value,
            step.spec.label(),
            bob.z.unwrap_or(f64::NAN),
            check.test
        ));
    }
    step.fit.per_bob_k = Some(check);
}
