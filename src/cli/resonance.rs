use super::fit::dataset_dir_name;
use super::BadInput;
use springid::data::{load_dataset, load_rig};
use springid::model::params::{parameter_vector, parse_assignments};
use springid::model::{Model, SpringPendulum};
use springid::resonance::fitfile::{chosen_model, find_fits, read_fit};
use springid::resonance::uncertainty::Covariance;
use springid::resonance::{analyse, InitialSource, ResonanceInput, RunInput};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct ResonanceArgs {
    /// Dataset folder (its fitted model is read from fits/<dataset>/).
    dataset: Option<PathBuf>,
    /// A rig.toml instead of a dataset: the model from --model and --set, no fit, no records.
    #[arg(long, conflicts_with = "dataset")]
    rig: Option<PathBuf>,
    /// Model: with a dataset, which fit to read from <fits-dir>/<dataset>/ (default: the
    /// investigation's choice): investigate's <model>.json, else the newest
    /// fit-<model>-<options>.json that `springid fit --model <model>` wrote; with --rig, the
    /// model to build (default design+spring-mass).
    #[arg(long)]
    model: Option<String>,
    /// With a dataset: read this fit file (any `springid fit` or `investigate` result) instead
    /// of looking one up by --model.
    #[arg(long, conflicts_with_all = ["rig", "model"])]
    fit: Option<PathBuf>,
    /// Parameter values, e.g. m=1.6,k=172.8 (override the fit or rig.toml; an
    /// overridden parameter loses its interval).
    #[arg(long, default_value = "")]
    set: String,
    /// Bounce amplitudes [m] for the mass band (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "0.01,0.02,0.04")]
    amplitudes: Vec<f64>,
    /// With --rig: releases to predict, e.g. --release r=0.115,theta=0.021 (repeatable;
    /// default: one per amplitude, r = rs + a, theta = 0.02 rad, at rest).
    #[arg(long)]
    release: Vec<String>,
    /// With --rig: duration of each predicted release [s].
    #[arg(long, default_value_t = 60.0)]
    duration: f64,
    /// Amplitudes drawn in the mass-amplitude figure.
    #[arg(long, default_value_t = 14)]
    tongue_points: usize,
    /// Print the JSON to stdout.
    #[arg(long)]
    json: bool,
    /// Replace results made from different inputs.
    #[arg(long)]
    force: bool,
    /// Output folder for fits (dataset mode: resonance.json goes to <fits-dir>/<dataset>/).
    #[arg(long, default_value = "fits")]
    fits_dir: PathBuf,
    /// Output folder for reports (dataset mode: figures go to <reports-dir>/<dataset>/).
    #[arg(long, default_value = "reports")]
    reports_dir: PathBuf,
    /// With --rig: write resonance.json and the figures into this folder.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write no figures.
    #[arg(long)]
    no_figures: bool,
}

/// Apply `--set` to a parameter vector; overridden parameters leave the covariance.
fn apply_overrides(
    model: &SpringPendulum,
    params: &mut [f64],
    cov: &mut Option<Covariance>,
    set: &str,
) -> anyhow::Result<Vec<String>> {
    let overrides = parse_assignments(set)?;
    springid::model::params::check_names(
        model,
        &overrides
            .iter()
            .map(|(n, _)| n.as_str())
            .collect::<Vec<_>>(),
    )?;
    let mut names = vec![];
    for (name, value) in &overrides {
        let j = model.param_index(name).expect("checked above");
        params[j] = *value;
        names.push(name.clone());
        if let Some(c) = cov.as_mut() {
            if let Some(k) = c.params.iter().position(|&i| i == j) {
                c.params.remove(k);
                c.std_err.remove(k);
                c.lower.remove(k);
                c.correlation.remove(k);
                for row in c.correlation.iter_mut() {
                    row.remove(k);
                }
            }
        }
    }
    if cov.as_ref().is_some_and(|c| c.params.is_empty()) {
        *cov = None;
    }
    Ok(names)
}

/// The fit file `resonance <dataset>` reads: the one `--model` names (or the
/// investigation's choice) in `fits` (see [`springid::resonance::fitfile::find_fits`]).
/// None there is bad input whose message is the exact command that makes one.
fn find_fit(a: &ResonanceArgs, ds_path: &Path, fits: &Path) -> anyhow::Result<PathBuf> {
    let model_name = match &a.model {
        Some(m) => m.clone(),
        None => chosen_model(fits).ok_or_else(|| {
            BadInput(format!(
                "{}: no investigation.json naming a chosen model; run `springid investigate {}`, or `springid fit {} --model <model>` and pass the same --model",
                fits.display(),
                ds_path.display(),
                ds_path.display()
            ))
        })?,
    };
    let found = find_fits(fits, &model_name);
    let Some(first) = found.first() else {
        let fits_dir = if a.fits_dir == Path::new("fits") {
            String::new()
        } else {
            format!(" --fits-dir {}", a.fits_dir.display())
        };
        return Err(BadInput(format!(
            "{}: no fit of model '{model_name}' ({model_name}.json from investigate, or fit-{}-<options>.json from fit); run `springid fit {} --model {model_name}{fits_dir}` first",
            fits.display(),
            model_name.replace('+', "_"),
            ds_path.display()
        ))
        .into());
    };
    if found.len() > 1 {
        eprintln!(
            "reading {} (the {}); also there: {} (choose one with --fit)",
            first.display(),
            if first.ends_with(format!("{model_name}.json")) {
                "investigation's fit"
            } else {
                "newest fit"
            },
            found[1..]
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(first.clone())
}

/// The list of files `resonance` wrote last time, beside its JSON.
const MANIFEST: &str = ".springid-manifest-resonance.json";

/// Ranges of resonance's options (README "Ranges"), checked before anything is read.
fn check_ranges(a: &ResonanceArgs) -> anyhow::Result<()> {
    use super::limits::{count, within};
    if a.amplitudes.len() > 50 {
        return Err(BadInput(format!(
            "--amplitudes: {} given; at most 50",
            a.amplitudes.len()
        ))
        .into());
    }
    for amp in &a.amplitudes {
        within("--amplitudes", *amp, (1e-4, 1.0), " m", "")?;
    }
    within("--duration", a.duration, (0.1, 3600.0), " s", "")?;
    count("--tongue-points", a.tongue_points as u64, (2, 200), "")
}

pub fn run(a: &ResonanceArgs) -> anyhow::Result<()> {
    check_ranges(a)?;
    let mut options = BTreeMap::new();
    options.insert(
        "amplitudes_m".to_string(),
        a.amplitudes
            .iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(","),
    );
    options.insert("set".into(), a.set.clone());
    let mut input_sha256 = BTreeMap::new();
    let (input, name, json_path, fig_dir, mut extra_notes) = if let Some(ds_path) = &a.dataset {
        let ds = load_dataset(ds_path)?;
        let dir_name = dataset_dir_name(ds_path);
        let fits = a.fits_dir.join(&dir_name);
        let fit_path = match &a.fit {
            Some(path) => path.clone(),
            None => find_fit(a, ds_path, &fits)?,
        };
        let model_name = fit_path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let fitted = read_fit(&fit_path).map_err(|e| BadInput(e.to_string()))?;
        let mut params = fitted.params.clone();
        let mut cov = fitted.covariance.clone();
        let overridden = apply_overrides(&fitted.model, &mut params, &mut cov, &a.set)?;
        // Keyed by the file name, so the provenance does not depend on where fits/ is.
        input_sha256.insert(
            format!("fit {model_name}.json"),
            springid::io::sha256_hex(&std::fs::read(&fit_path)?),
        );
        for (k, v) in &ds.input_sha256 {
            if k.starts_with("runs/") || k == "rig.toml" {
                input_sha256.insert(k.clone(), v.clone());
            }
        }
        options.insert("fit".into(), fitted.fit_model_name.clone());
        let mut notes: Vec<String> = fitted
            .warnings
            .iter()
            .map(|w| format!("the fit behind these numbers warns: {w}"))
            .collect();
        if !overridden.is_empty() {
            notes.push(format!(
                "set by hand, no interval: {}",
                overridden.join(", ")
            ));
        }
        let (mut input, mut skipped) = springid::resonance::input_from_dataset(
            &ds,
            &fitted,
            &a.amplitudes,
            if a.no_figures { 0 } else { a.tongue_points },
        );
        notes.append(&mut skipped);
        input.params = params;
        input.covariance = cov;
        (
            input,
            ds.name.clone(),
            Some(fits.join("resonance.json")),
            (!a.no_figures).then(|| a.reports_dir.join(&dir_name)),
            notes,
        )
    } else if let Some(rig_path) = &a.rig {
        let info = load_rig(rig_path)?;
        let model = SpringPendulum::from_name(a.model.as_deref().unwrap_or("design+spring-mass"))?;
        let params = parameter_vector(
            &model,
            &info.rig,
            &info.nominal,
            &parse_assignments(&a.set)?,
        )?;
        input_sha256.insert(
            "rig.toml".to_string(),
            springid::io::sha256_hex(&std::fs::read(rig_path)?),
        );
        if !(a.duration > 0.0 && a.duration.is_finite()) {
            return Err(BadInput("--duration must be positive".into()).into());
        }
        let rs = model.static_stretch(&params);
        let mut runs = vec![];
        if a.release.is_empty() {
            for &amp in &a.amplitudes {
                runs.push(RunInput {
                    name: format!("release-{:.0}mm", amp * 1000.0),
                    record: None,
                    initial: Some(([rs + amp, 0.02, 0.0, 0.0], InitialSource::Given)),
                    declared: [None; 4],
                    duration_s: a.duration,
                });
            }
        }
        for (i, text) in a.release.iter().enumerate() {
            let mut x0 = [rs, 0.0, 0.0, 0.0];
            for (n, v) in parse_assignments(text)? {
                let k = model.state_names().iter().position(|s| *s == n).ok_or_else(|| {
                    BadInput(format!(
                        "--release '{text}': unknown state '{n}' (expected r, theta, r_dot, theta_dot)"
                    ))
                })?;
                x0[k] = v;
            }
            runs.push(RunInput {
                name: format!("release-{}", i + 1),
                record: None,
                initial: Some((x0, InitialSource::Given)),
                declared: [None; 4],
                duration_s: a.duration,
            });
        }
        let input = ResonanceInput {
            model,
            params,
            covariance: None,
            amplitudes_m: a.amplitudes.clone(),
            runs,
            tongue_points: if a.no_figures || a.out.is_none() {
                0
            } else {
                a.tongue_points
            },
        };
        (
            input,
            info.name.clone(),
            a.out.as_ref().map(|d| d.join("resonance.json")),
            a.out.clone().filter(|_| !a.no_figures),
            vec![],
        )
    } else {
        return Err(BadInput("give a dataset folder or --rig rig.toml".into()).into());
    };

    super::progress::step(&format!(
        "Floquet bands at {} amplitude(s), {} run(s)",
        input.amplitudes_m.len(),
        input.runs.len()
    ));
    let mut result = analyse(&input).map_err(|e| match e {
        springid::resonance::ResonanceError::BadAmplitude(_)
        | springid::resonance::ResonanceError::NoResonantMass { .. } => {
            anyhow::Error::new(BadInput(e.to_string()))
        }
        other => other.into(),
    })?;
    extra_notes.append(&mut result.report.notes);
    result.report.notes = extra_notes;
    let document = springid::documents::ResonanceDocument {
        report: result.report.clone(),
        name,
        provenance: springid::documents::Provenance {
            toolkit_version: springid::io::toolkit_version(),
            input_sha256,
            options,
        },
    };
    // Through a JSON map: the keys come out sorted, as they always have.
    let json = serde_json::to_string_pretty(&serde_json::to_value(&document)?)? + "\n";

    let mut files: Vec<(PathBuf, Vec<u8>)> = vec![];
    if let Some(path) = &json_path {
        files.push((path.clone(), json.clone().into_bytes()));
    }
    if let Some(dir) = &fig_dir {
        super::progress::step("figures");
        for (stem, fig) in springid::report::resonance::figures(&result) {
            files.push((
                dir.join(format!("{stem}.svg")),
                springid::report::render_svg(&fig)?.into_bytes(),
            ));
            files.push((
                dir.join(format!("{stem}.png")),
                springid::report::render_png_bytes(&fig)?,
            ));
        }
    }
    // All or none, anchored where the JSON goes (the journal and the list of
    // what this command wrote last time live there).
    if let Some(anchor) = files
        .first()
        .and_then(|(p, _)| p.parent())
        .map(Path::to_path_buf)
    {
        springid::staged::commit_all(&files, a.force, &anchor, MANIFEST)?;
    }
    if a.json {
        super::emit(&json)?;
    } else {
        super::emit(&springid::report::resonance::text(&result.report))?;
        for (p, _) in &files {
            eprintln!("wrote {}", p.display());
        }
    }
    Ok(())
}
