//! One-call entry points for programs that embed the library (the Python
//! package in `python/` is the first): data held in memory become the same
//! validated [`Run`]s, [`Dataset`]s and pull tests the file loaders produce, and
//! each analysis the CLI runs in several steps is one call here that returns
//! the document the CLI writes as JSON.
//!
//! Nothing here adds physics or numerics: every check mirrors the file loader's
//! (so an array is refused for the same reasons a CSV column is), and every
//! analysis is the library's own.

use crate::calib::pull::{fit_pull_test, PullError, PullFit, PullOptions};
use crate::data::{
    Channel, DataError, Dataset, DatasetErrors, Direction, Limits, Nominal, PullPoint,
    RigConstants, Run, RunMeta, Sensors, MIN_RUN_SAMPLES,
};
use crate::decay::{analyse_run, choose_channel, Coordinate, DecayError, DecayOptions, DecayRig};
use crate::fit::identify::IdentifyError;
use crate::investigate::refine::{refine, DecayReport, RefineError, RefineOptions};
use std::collections::BTreeMap;
use std::path::PathBuf;

mod fitting;
mod verdict;
pub use fitting::*;
pub use verdict::*;

/// A run given as arrays: the columns of a run CSV, in SI units.
#[derive(Debug, Clone, Default)]
pub struct RunArrays {
    /// Run name (unique within a dataset).
    pub name: String,
    /// Sample times [s].
    pub time_s: Vec<f64>,
    /// Spring stretch r [m], when recorded.
    pub stretch_m: Option<Vec<f64>>,
    /// Angle theta from the downward vertical [rad], when recorded.
    pub angle_rad: Option<Vec<f64>>,
    /// What `runs/<run>.toml` would say.
    pub meta: RunMeta,
}

/// Where arrays came from, as the `file` of their errors (`<arrays: run-1>`).
fn origin(name: &str) -> PathBuf {
    PathBuf::from(format!("<arrays: {name}>"))
}

fn problem(name: &str, column: Option<&str>, message: String) -> DataError {
    DataError {
        file: origin(name),
        line: None,
        column: column.map(str::to_string),
        message,
    }
}

/// Validate arrays as the loader validates a run CSV (lengths, finite values,
/// strictly increasing time, at least [`MIN_RUN_SAMPLES`] samples, at least
/// one channel). Positions are 0-based indices into the arrays. Returns the
/// run and the loader's warnings (angles that look like degrees, stretches
/// that look like millimetres).
pub fn run_from_arrays(arrays: RunArrays) -> Result<(Run, Vec<String>), DatasetErrors> {
    let name = arrays.name.as_str();
    let mut errors = vec![];
    let mut warnings = vec![];
    if name.is_empty() {
        errors.push(problem("run", None, "a run needs a non-empty name".into()));
    }
    if arrays.stretch_m.is_none() && arrays.angle_rad.is_none() {
        errors.push(problem(
            name,
            None,
            "no measurement: give stretch_m and/or angle_rad".into(),
        ));
    }
    let n = arrays.time_s.len();
    let columns = [
        ("time_s", Some(&arrays.time_s)),
        (Channel::Stretch.as_str(), arrays.stretch_m.as_ref()),
        (Channel::Angle.as_str(), arrays.angle_rad.as_ref()),
    ];
    for (column, values) in columns {
        let Some(values) = values else { continue };
        if values.len() != n {
            errors.push(problem(
                name,
                Some(column),
                format!("{} samples but time_s has {n}", values.len()),
            ));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            let bad = values.iter().filter(|v| !v.is_finite()).count();
            errors.push(problem(
                name,
                Some(column),
                format!(
                    "{column}[{i}] = {} is not a finite number ({bad} such value{} in all; nothing is dropped silently: remove or fill them)",
                    values[i],
                    if bad == 1 { "" } else { "s" }
                ),
            ));
        }
    }
    let t = &arrays.time_s;
    for k in 1..n {
        if !(t[k].is_finite() && t[k - 1].is_finite()) {
            continue;
        }
        if t[k] == t[k - 1] {
            errors.push(problem(
                name,
                Some("time_s"),
                format!(
                    "duplicate time stamp time_s[{k}] = time_s[{}] = {} s",
                    k - 1,
                    t[k]
                ),
            ));
        } else if t[k] < t[k - 1] {
            errors.push(problem(
                name,
                Some("time_s"),
                format!(
                    "time goes backwards: time_s[{k}] = {} s after time_s[{}] = {} s",
                    t[k],
                    k - 1,
                    t[k - 1]
                ),
            ));
        }
    }
    if n < MIN_RUN_SAMPLES {
        errors.push(problem(
            name,
            None,
            format!("only {n} samples; a run needs at least {MIN_RUN_SAMPLES}"),
        ));
    }
    if !errors.is_empty() {
        return Err(DatasetErrors(errors));
    }
    if let Some(a) = &arrays.angle_rad {
        let max = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if max > std::f64::consts::PI {
            warnings.push(format!(
                "{}: angle_rad reaches {max:.3}, beyond pi: the values look like degrees",
                origin(name).display()
            ));
        }
    }
    if let Some(s) = &arrays.stretch_m {
        if let Some(k) = s.iter().position(|v| *v < -1.0 || *v > 10.0) {
            warnings.push(format!(
                "{}: stretch_m[{k}] reads {} m: the values look like millimetres or a faulty channel",
                origin(name).display(),
                s[k]
            ));
        }
    }
    Ok((
        Run {
            name: arrays.name.clone(),
            path: origin(name),
            // Arrays have no file: a sample's "line" is its 1-based row.
            lines: (1..=arrays.time_s.len()).collect(),
            time_s: arrays.time_s,
            stretch_m: arrays.stretch_m,
            angle_rad: arrays.angle_rad,
            theta_dot_rad_s: None,
            x_m: None,
            y_m: None,
            from_volts: false,
            meta: arrays.meta,
        },
        warnings,
    ))
}

/// Check rig constants as the loader checks `[rig]` (finite; positive, the
/// spring mass zero or positive). `source` names them in errors.
pub fn check_rig_constants(source: &str, rig: &RigConstants) -> Result<(), DatasetErrors> {
    let mut errors = vec![];
    let entries = [
        ("mass_kg", rig.mass_kg, false),
        ("spring_mass_kg", rig.spring_mass_kg, true),
        ("unstretched_length_m", rig.unstretched_length_m, false),
        ("gravity_m_s2", rig.gravity_m_s2, false),
    ];
    for (key, value, allow_zero) in entries {
        let Some(x) = value else { continue };
        if !x.is_finite() || x < 0.0 || (x == 0.0 && !allow_zero) {
            errors.push(DataError {
                file: PathBuf::from(source),
                line: None,
                column: Some(format!("rig.{key}")),
                message: format!(
                    "must be {} (got {x})",
                    if allow_zero {
                        "zero or positive"
                    } else {
                        "positive"
                    }
                ),
            });
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(DatasetErrors(errors))
    }
}

/// A dataset held in memory: a rig (constants, nominal values, sensor
/// ranges) and runs given as arrays, validated (every problem of every run
/// reported together, run names unique).
pub fn dataset_from_arrays(
    name: &str,
    rig: RigConstants,
    nominal: Nominal,
    limits: Limits,
    runs: Vec<RunArrays>,
) -> Result<Dataset, DatasetErrors> {
    let mut errors = vec![];
    if let Err(DatasetErrors(e)) = check_rig_constants(&format!("<rig of {name}>"), &rig) {
        errors.extend(e);
    }
    let mut seen: Vec<String> = vec![];
    let mut out = vec![];
    let mut warnings = vec![];
    for arrays in runs {
        if seen.contains(&arrays.name) {
            errors.push(problem(
                &arrays.name,
                None,
                "two runs share this name".into(),
            ));
            continue;
        }
        seen.push(arrays.name.clone());
        match run_from_arrays(arrays) {
            Ok((run, w)) => {
                out.push(run);
                warnings.extend(w);
            }
            Err(DatasetErrors(e)) => errors.extend(e),
        }
    }
    if out.is_empty() && errors.is_empty() {
        errors.push(problem(name, None, "no runs given".into()));
    }
    if !errors.is_empty() {
        return Err(DatasetErrors(errors));
    }
    Ok(Dataset {
        root: PathBuf::from(format!("<arrays: {name}>")),
        name: name.to_string(),
        description: String::new(),
        rig,
        nominal,
        sensors: Sensors::default(),
        limits,
        camera: Default::default(),
        bob: Default::default(),
        pull_test: None,
        sensor_tables: vec![],
        runs: out,
        warnings,
        input_sha256: BTreeMap::new(),
        hand_starts: vec![],
    })
}

/// Pull-test points from arrays, validated as the loader validates
/// `pull-test.csv` (equal lengths, finite, non-negative force and extension,
/// at least 2 points). A point's `line` is its 1-based row (index + 1), so
/// messages that name lines name rows.
pub fn pull_points_from_arrays(
    force_n: &[f64],
    extension_m: &[f64],
    direction: Option<&[Direction]>,
) -> Result<Vec<PullPoint>, DatasetErrors> {
    let name = "pull test";
    let mut errors = vec![];
    if force_n.len() != extension_m.len() {
        errors.push(problem(
            name,
            Some("extension_m"),
            format!(
                "{} extensions but {} forces",
                extension_m.len(),
                force_n.len()
            ),
        ));
    }
    if let Some(d) = direction {
        if d.len() != force_n.len() {
            errors.push(problem(
                name,
                Some("direction"),
                format!("{} directions but {} forces", d.len(), force_n.len()),
            ));
        }
    }
    for (column, values) in [("force_N", force_n), ("extension_m", extension_m)] {
        for (i, v) in values.iter().enumerate() {
            if !v.is_finite() {
                errors.push(problem(
                    name,
                    Some(column),
                    format!("{column}[{i}] = {v} is not a finite number"),
                ));
            } else if *v < 0.0 {
                errors.push(problem(
                    name,
                    Some(column),
                    if column == "force_N" {
                        format!("{column}[{i}]: negative force {v} N (a spring under test pulls, it does not push)")
                    } else {
                        format!("{column}[{i}]: negative extension {v} m (a coil spring cannot be shorter than unstretched)")
                    },
                ));
            }
        }
    }
    if force_n.len() < 2 {
        errors.push(problem(
            name,
            None,
            "a pull test needs at least 2 points".into(),
        ));
    }
    if !errors.is_empty() {
        return Err(DatasetErrors(errors));
    }
    Ok((0..force_n.len())
        .map(|i| PullPoint {
            force_n: force_n[i],
            extension_m: extension_m[i],
            direction: direction.map(|d| d[i]),
            line: i + 1,
        })
        .collect())
}

/// Why an entry-point analysis could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CallError {
    /// The data were refused (file, line or index, column, problem).
    #[error(transparent)]
    Data(#[from] DatasetErrors),
    /// The fit could not start or the solver refused the setup.
    #[error(transparent)]
    Identify(#[from] IdentifyError),
    /// The bootstrap failed.
    #[error("bootstrap: {0}")]
    Bootstrap(String),
    /// A loop would run, or ran, past its wall-clock budget.
    #[error(transparent)]
    OverBudget(#[from] crate::budget::OverBudget),
    /// The decay analysis refused the run.
    #[error("{0}")]
    Decay(#[from] DecayError),
    /// The pull-test fit refused the points.
    #[error("{0}")]
    Pull(#[from] PullError),
    /// The analysis needs something the input lacks.
    #[error("{0}")]
    Missing(String),
    /// The data carry no information on what was asked (the command line's
    /// exit 1): nothing was fitted.
    #[error("{0}")]
    NotIdentifiable(String),
}

/// A finished decay analysis: the document `springid decay` writes, and the
/// refined model's prediction of the analysed channel (when refined).
#[derive(Debug, Clone)]
pub struct DecayOutcome {
    /// What `fits/<dataset>/decay-<run>.json` holds.
    pub report: DecayReport,
    /// The analysed channel.
    pub channel: Coordinate,
    /// The refined model's prediction at the run's samples, when refined.
    pub prediction: Option<Vec<f64>>,
}

/// `springid decay` as one call. `ds` is the dataset the run belongs to (its
/// rig constants allow the ODE refinement); without one the results are
/// normalised only, as for a bare run CSV. `dataset` names the result and
/// `input_sha256` records what it was made from.
pub fn decay(
    ds: Option<&Dataset>,
    run: &Run,
    channel: Option<Coordinate>,
    refine_with_ode: bool,
    dataset: &str,
    input_sha256: BTreeMap<String, String>,
) -> Result<DecayOutcome, CallError> {
    let opts = DecayOptions {
        rig: ds.map(|d| DecayRig::from_dataset(&d.rig, &d.nominal)),
        ..DecayOptions::default()
    };
    let (channel, why) = match channel {
        Some(c) => (c, "given with --channel".to_string()),
        None => choose_channel(run, &opts)?,
    };
    let mut result = analyse_run(run, Some(channel), &opts)?;
    let mut prediction = None;
    let mut report = DecayReport {
        dataset: dataset.to_string(),
        run: run.name.clone(),
        channel_choice: format!("{} ({why})", channel.as_str()),
        toolkit_version: crate::io::toolkit_version(),
        input_sha256,
        decay: result.clone(),
        refinement_case: None,
        refinement_skipped: None,
        refinement_fit: None,
    };
    match (ds, refine_with_ode) {
        (_, false) => report.refinement_skipped = Some("--no-refine given".into()),
        (None, true) => {
            report.refinement_skipped =
                Some("bare run CSV: no rig constants, normalised results only".into())
        }
        (Some(ds), true) => match refine(ds, run, &result, &RefineOptions::default()) {
            Ok(r) => {
                result.refinement = Some(r.refinement);
                report.refinement_case = Some(r.case);
                report.refinement_fit = Some(r.summary);
                prediction = r.prediction;
            }
            Err(e @ RefineError::MissingRig(_)) => {
                report.refinement_skipped = Some(format!("{e}; normalised results only"))
            }
            Err(e) => report.refinement_skipped = Some(e.to_string()),
        },
    }
    report.decay = result;
    Ok(DecayOutcome {
        report,
        channel,
        prediction,
    })
}

/// A finished pull-test calibration: the fit and the document `springid
/// calibrate` writes.
#[derive(Debug, Clone)]
pub struct CalibrationOutcome {
    /// The fit.
    pub fit: PullFit,
    /// What `fits/<dataset>/calibration.json` holds (without the envelope).
    pub body: crate::documents::CalibrationBody,
    /// The same as a JSON value.
    pub document: serde_json::Value,
}

/// The options that shape a calibration, as its fingerprint and provenance
/// record them.
pub fn calibration_options(opts: &PullOptions) -> Vec<(&'static str, String)> {
    vec![
        ("robust", opts.robust.to_string()),
        ("deming", format!("{:?}", opts.deming_lambda)),
    ]
}

/// `springid calibrate` as one call on a dataset's pull test, or on points
/// given directly (`dataset` then names them). `opts` carries robust, Deming
/// ratio, rig mass and gravity; `inputs` are the SHA-256 of the files the
/// points came from (`pull-test.csv`, `rig.toml`; empty for arrays).
pub fn calibrate(
    dataset: &str,
    points: &[PullPoint],
    opts: &PullOptions,
    inputs: &BTreeMap<String, String>,
) -> Result<CalibrationOutcome, CallError> {
    let fit = fit_pull_test(points, opts)?;
    let mut estimates = crate::estimate::Estimates::new();
    estimates.insert("k".into(), fit.k.into());
    estimates.insert("Ft".into(), fit.ft.into());
    if let Some(rs) = fit.static_stretch_m {
        estimates.insert("rs".into(), rs.into());
    }
    let body = crate::documents::CalibrationBody {
        dataset: dataset.to_string(),
        estimates,
        pull_test: fit.clone(),
        provenance: crate::documents::Provenance {
            toolkit_version: crate::io::toolkit_version(),
            input_sha256: inputs.clone(),
            options: calibration_options(opts)
                .into_iter()
                .map(|(k, v)| (k.to_string(), v))
                .collect(),
        },
    };
    let document = serde_json::to_value(&body).map_err(|e| CallError::Missing(e.to_string()))?;
    Ok(CalibrationOutcome {
        fit,
        body,
        document,
    })
}

/// The inputs a dataset's calibration is made from: the SHA-256 of
/// `pull-test.csv` and `rig.toml`, as loaded.
pub fn calibration_inputs(ds: &Dataset) -> BTreeMap<String, String> {
    ["pull-test.csv", "rig.toml"]
        .iter()
        .filter_map(|f| ds.input_sha256.get(*f).map(|h| (f.to_string(), h.clone())))
        .collect()
}

/// Why outputs were not written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WriteError {
    /// Files exist from different inputs or options; nothing was written.
    #[error("these results exist from different inputs or options and would be replaced: {}; rerun with force (nothing was written)", .0.join(", "))]
    WouldReplace(Vec<String>),
    /// The report could not be rendered.
    #[error("report: {0}")]
    Report(#[from] crate::report::ReportError),
    /// A file could not be written.
    #[error(transparent)]
    Output(#[from] crate::io::OutputError),
    /// A result could not be serialised.
    #[error("cannot serialise: {0}")]
    Serialise(#[from] serde_json::Error),
    /// The all-or-none write refused or failed (nothing was written).
    #[error(transparent)]
    Commit(#[from] crate::staged::CommitError),
}

/// Write an investigation's files all or none, as `springid investigate`
/// does: the manifest [`INVESTIGATION_MANIFEST`] in `fits` (the dataset's
/// fits folder), a killed write completed first, and without `force` nothing
/// written when a file exists from other inputs.
pub fn write_investigation(
    output: &InvestigationOutput,
    fits: &std::path::Path,
    reports: &std::path::Path,
    force: bool,
) -> Result<(), WriteError> {
    // The one commit path of `springid investigate`: both folders whole.
    let roots = [fits.to_path_buf(), reports.to_path_buf()];
    crate::staged::commit_dirs(&output.files, force, &roots, INVESTIGATION_MANIFEST)?;
    Ok(())
}

/// Files to write: path and bytes.
pub type OutputFiles = Vec<(PathBuf, Vec<u8>)>;

/// The manifest `investigate` keeps in its fits folder (the files it wrote
/// last, so that a replaced result loses the files it no longer has).
pub const INVESTIGATION_MANIFEST: &str = ".springid-manifest-investigate.json";

/// The options that shape an investigation's result, as its fingerprint
/// records them: the validation runs asked for, and the verdict thresholds
/// when given (`None`: the defaults).
pub fn investigation_options(
    validate: Option<&[String]>,
    thresholds: Option<&crate::adequacy::verdict::AdequacyThresholds>,
) -> Vec<(&'static str, String)> {
    let mut options = vec![(
        "validate",
        validate.map(|v| v.join(",")).unwrap_or_default(),
    )];
    if let Some(t) = thresholds {
        options.push(("thresholds", format!("{t:?}")));
    }
    options
}

/// What `springid investigate` writes for `inv`, and what it prints.
#[derive(Debug, Clone)]
pub struct InvestigationOutput {
    /// One JSON per model and `investigation.json` under `fits`, the report
    /// (with the resonance section of the chosen model) under `reports`.
    pub files: OutputFiles,
    /// `investigation.json` as written.
    pub investigation_json: String,
    /// The report's summary in text.
    pub summary_text: String,
    /// Why the report has no resonance section, when it has none although a
    /// model was chosen.
    pub resonance_left_out: Option<String>,
}

/// The files `springid investigate` writes for `inv` (made from `ds`, with
/// `made_from` its fingerprint, see [`crate::io::fingerprint`] and
/// [`investigation_options`]): every JSON in the schema envelope, the report
/// with the resonance analysis of the adequate model as a section.
pub fn investigation_output(
    ds: &Dataset,
    inv: &crate::investigate::Investigation,
    fits: &std::path::Path,
    reports: &std::path::Path,
    made_from: &str,
) -> Result<InvestigationOutput, WriteError> {
    use crate::estimate::{Document, DocumentKind};
    let mut files = vec![];
    for step in &inv.steps {
        let json = Document::new(DocumentKind::Fit, &step.fit)
            .made_from(made_from)
            .to_json()?;
        files.push((
            fits.join(format!("{}.json", step.spec.label())),
            json.into_bytes(),
        ));
    }
    // After a split in time, the reported fit of the chosen model: the whole recording's.
    if let Some(f) = &inv.final_fit {
        let json = Document::new(DocumentKind::Fit, &f.fit)
            .made_from(made_from)
            .to_json()?;
        files.push((
            fits.join(format!("{}.whole-recording.json", f.model)),
            json.into_bytes(),
        ));
    }
    let investigation_json = Document::new(DocumentKind::Investigation, inv)
        .made_from(made_from)
        .to_json()?;
    files.push((
        fits.join("investigation.json"),
        investigation_json.clone().into_bytes(),
    ));
    let (resonance, resonance_left_out) = match resonance_of_chosen(ds, inv) {
        Ok(r) => (r, None),
        Err(why) => (None, Some(why)),
    };
    let report = crate::report::investigation::render_with(inv, resonance.as_ref())?;
    for (file, bytes) in report.files {
        files.push((reports.join(file), bytes));
    }
    Ok(InvestigationOutput {
        files,
        investigation_json,
        summary_text: report.summary_text,
        resonance_left_out,
    })
}

/// The resonance analysis of the chosen (adequate) model, for the report's
/// section on why the energy moves: `Ok(None)` without an adequate model,
/// `Err` with the reason when the analysis fails (which does not stop an
/// investigation).
pub fn resonance_of_chosen(
    ds: &Dataset,
    inv: &crate::investigate::Investigation,
) -> Result<Option<crate::resonance::Resonance>, String> {
    let Some(step) = inv.chosen_step() else {
        return Ok(None);
    };
    // The reported numbers: after a split in time, the whole recording's fit.
    let (fit, label) = match &inv.final_fit {
        Some(f) => (&f.fit, f.model.clone()),
        None => (&step.fit, step.spec.label()),
    };
    let text = serde_json::to_string(fit).map_err(|e| e.to_string())?;
    crate::resonance::fitfile::parse_fit(&text, std::path::Path::new(&label))
        .and_then(|fitted| {
            let (input, _) = crate::resonance::input_from_dataset(
                ds,
                &fitted,
                &crate::resonance::DEFAULT_AMPLITUDES_M,
                14,
            );
            crate::resonance::analyse(&input)
        })
        .map(Some)
        .map_err(|e| e.to_string())
}

/// The refusal every front door (the CLI's `fit` and `investigate`,
/// [`crate::identify`], Python's `fit` and `investigate`) makes of data in
/// the wrong unit: the message naming each slip, when there is one.
pub fn unit_slip_refusal(ds: &Dataset) -> Option<String> {
    let slips = crate::data::unit_slips(ds);
    (!slips.is_empty()).then(|| crate::data::unit_slip_message(&slips))
}

/// The refusal every front door makes when every run to estimate from
/// shows no motion above its noise: no parameter can be identified (not bad
/// input: the analysis has no result, the CLI's exit 1).
pub fn no_motion_refusal(ds: &Dataset, runs: &[String]) -> Option<String> {
    let silent: Vec<String> = runs
        .iter()
        .filter_map(|name| ds.runs.iter().find(|r| &r.name == name))
        .filter_map(|r| {
            crate::data::plausibility::no_motion(r).map(|why| format!("{}: {why}", r.name))
        })
        .collect();
    (!runs.is_empty() && silent.len() == runs.len()).then(|| {
        format!(
            "not identifiable from these data: every run to estimate from shows no motion above its noise, so no parameter can be identified and nothing is reported as a result:\n  {}",
            silent.join("\n  ")
        )
    })
}
