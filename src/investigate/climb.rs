//! The climb: calibrations and decays first, then forward selection up the
//! hierarchy of relaxations until a model is adequate on the validation runs.

use super::*;

/// Run the whole loop on a loaded dataset.
pub fn investigate(
    ds: &Dataset,
    opts: &InvestigateOptions,
) -> Result<Investigation, InvestigateError> {
    let mut notes: Vec<String> = vec![];
    opts.thresholds
        .validate()
        .map_err(|e| InvestigateInputError::Thresholds(e.to_string()))?;

    // 1-3. Sensor calibrations, the pull test, the decay runs.
    let Groundwork {
        sensors,
        pull_test,
        pull_test_robust,
        decays,
        decay_signals,
    } = groundwork(ds, opts, &mut notes);

    // 4. Which runs estimate and which validate (the judge's footing).
    let footing = judge::footing(ds, opts, seeds(pull_test.as_ref(), &decays))?;
    let (recorded, ds) = (ds, footing.dataset(ds));
    let judge::Footing {
        estimation_runs,
        validation_runs,
        seed_values,
        fit_marker,
        weight_n,
        mu_g_l,
        ..
    } = &footing;
    let (fit_marker, mu_g_l) = (*fit_marker, *mu_g_l);
    let calibration_of =
        |spec: &ModelSpec| judge::calibration_for(pull_test.as_ref(), spec, *weight_n);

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
        estimation_runs,
        validation_runs,
        seed_values,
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
        &footing.splits,
        seed_values,
        fit_marker,
        estimation_runs,
    );
    let final_fit = final_fit::after_split(&climbed, &mut steps, opts, &mut notes);
    per_bob_check(
        ds,
        &mut steps,
        estimation_runs,
        fit_marker,
        opts,
        &mut notes,
    );
    let chosen = chosen_step(&steps).map(|s| s.spec.label());
    let (mut conclusion, best_inadequate) = conclude(&steps, final_fit.as_ref());
    let model_dependence = dependence::model_dependence(&steps, opts.selection_level);
    conclusion.push_str(&dependence::sentence(&model_dependence));
    let audit = audit(&steps, pull_test.as_ref(), &decays, chosen.is_some());
    let mut provenance = BTreeMap::new();
    provenance.insert("toolkit_version".into(), crate::io::toolkit_version());
    // The report is titled with the folder; rig.toml's own name stays on record.
    provenance.insert("rig_name".into(), ds.name.clone());
    provenance.insert("loss".into(), format!("{:?}", opts.loss));
    provenance.insert("dropout_sigmas".into(), opts.dropout_sigmas.to_string());
    provenance.insert("selection_level".into(), opts.selection_level.to_string());
    provenance.insert("validation_runs".into(), validation_runs.join(","));
    if !footing.splits.is_empty() {
        provenance.insert("split_fraction".into(), opts.split_fraction.to_string());
    }
    Ok(Investigation {
        dataset: ds.folder_name(),
        description: ds.description.clone(),
        estimation_runs: estimation_runs.clone(),
        validation_runs: validation_runs.clone(),
        sensors,
        pull_test,
        pull_test_robust,
        decays,
        steps,
        splits: footing.splits.clone(),
        final_fit,
        chosen,
        best_inadequate,
        conclusion,
        model_dependence,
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
