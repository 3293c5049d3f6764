//! The `springid` Python module: the library's analyses with Python
//! arguments (numpy arrays, pandas DataFrames, dicts) and typed results.
//! Nothing here computes: each function converts its arguments, calls the
//! library (`springid::entry` and the modules the CLI uses), and wraps the result.

mod convert;
mod dataset;
mod errors;
mod notebook;
mod results;
mod values;

use convert::{
    data_arg, dataset_arg, float_vec, initial_arg, load_dataset_py, named_values, rig_arg,
};
use dataset::{PyDataset, PyRun};
use errors::{analysis_error, call_error, data_error, input_error, model_error};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString, PyTuple};
use results::{
    PyCalibration, PyDecayResult, PyFitResult, PyInvestigation, PyParameter, PySimulation,
};
use springid::data::{Channel, Direction, Run};
use springid::fit::bootstrap::BootstrapOptions;
use springid::fit::dynamic::{DynamicOptions, Latency};
use springid::fit::identify::IdentifyRequest;
use springid::fit::RobustLoss;
use springid::model::params::parameter_vector;
use springid::model::{Model, SpringPendulum};
use std::collections::BTreeMap;

fn model_arg(py: Python<'_>, name: &str) -> PyResult<SpringPendulum> {
    SpringPendulum::from_name(name).map_err(|e| model_error(py, e))
}

/// Load and validate a dataset folder (rig.toml, runs/, pull-test.csv, ...).
/// Every problem is reported together in one `DataError`.
#[pyfunction]
fn load_dataset(py: Python<'_>, path: std::path::PathBuf) -> PyResult<PyDataset> {
    Ok(PyDataset {
        inner: load_dataset_py(py, &path)?,
    })
}

/// Simulate `model` of the rig at the times `t` from `initial`.
#[pyfunction]
#[pyo3(signature = (rig, model="truth", params=None, initial=None, t=None, *, rtol=1e-9))]
fn simulate(
    py: Python<'_>,
    rig: &Bound<'_, PyAny>,
    model: &str,
    params: Option<&Bound<'_, PyAny>>,
    initial: Option<&Bound<'_, PyAny>>,
    t: Option<&Bound<'_, PyAny>>,
    rtol: f64,
) -> PyResult<PySimulation> {
    let (rig, nominal, _limits) = rig_arg(py, rig)?;
    let model = model_arg(py, model)?;
    let overrides = match params {
        Some(p) => named_values(py, p, "params")?,
        None => vec![],
    };
    let p = parameter_vector(&model, &rig, &nominal, &overrides).map_err(|e| model_error(py, e))?;
    let init = initial_arg(py, initial)?;
    let x0 = [
        init.r.unwrap_or_else(|| model.static_stretch(&p)),
        init.theta.unwrap_or(0.0),
        init.r_dot.unwrap_or(0.0),
        init.theta_dot.unwrap_or(0.0),
    ];
    let t = t.ok_or_else(|| input_error(py, None, "simulate needs the output times t"))?;
    let times = float_vec(t, "t")?;
    if times.is_empty() || times.iter().any(|v| !v.is_finite()) {
        return Err(input_error(py, None, "t: needs finite times, at least one"));
    }
    if let Some(k) = (1..times.len()).find(|&k| times[k] <= times[k - 1]) {
        return Err(input_error(
            py,
            None,
            format!(
                "t: times must increase strictly (t[{k}] = {} after {})",
                times[k],
                times[k - 1]
            ),
        ));
    }
    if !(rtol > 0.0 && rtol < 1.0) {
        return Err(input_error(py, None, "rtol must lie in (0, 1)"));
    }
    let tol = springid::sim::Tolerances {
        rtol,
        ..Default::default()
    };
    let t0 = times[0];
    let traj = py
        .detach(|| springid::sim::simulate(&model, &p, &x0, t0, &times, &tol, None))
        .map_err(|e| analysis_error(py, e))?;
    Ok(PySimulation {
        model: model.name(),
        states: (0..4).map(|i| traj.series(i)).collect(),
        steps: traj.stats.steps,
        rhs_evals: traj.stats.rhs_evals,
        time_s: times,
    })
}

/// Folder name of a dataset, as the CLI names fits/<folder>/ and reports/<folder>/.
fn folder_name(ds: &springid::data::Dataset) -> String {
    ds.root
        .canonicalize()
        .ok()
        .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "dataset".into())
}

/// `huber`, `huber:2.5`, `("huber", 2.5)`, `cauchy`, or None.
fn loss_arg(py: Python<'_>, robust: Option<&Bound<'_, PyAny>>) -> PyResult<RobustLoss> {
    let Some(robust) = robust else {
        return Ok(RobustLoss::Squared);
    };
    if robust.is_none() {
        return Ok(RobustLoss::Squared);
    }
    let (kind, scale): (String, f64) = if let Ok(t) = robust.cast::<PyTuple>() {
        t.extract()
            .map_err(|_| input_error(py, None, "robust: expected ('huber' or 'cauchy', scale)"))?
    } else if let Ok(b) = robust.extract::<bool>() {
        if !b {
            return Ok(RobustLoss::Squared);
        }
        ("huber".into(), 3.0)
    } else {
        let text: String = robust.extract().map_err(|_| {
            input_error(py, None, "robust: expected 'huber', 'cauchy' or 'huber:3'")
        })?;
        match text.split_once(':') {
            Some((k, s)) => (
                k.to_string(),
                s.parse().map_err(|_| {
                    input_error(py, None, format!("robust scale '{s}' is not a number"))
                })?,
            ),
            None => (text, 3.0),
        }
    };
    if !(scale > 0.0 && scale.is_finite()) {
        return Err(input_error(
            py,
            None,
            "robust: the scale must be positive (sigma units)",
        ));
    }
    match kind.as_str() {
        "huber" => Ok(RobustLoss::Huber { scale }),
        "cauchy" => Ok(RobustLoss::Cauchy { scale }),
        other => Err(input_error(
            py,
            None,
            format!("robust '{other}': expected huber or cauchy"),
        )),
    }
}

fn strings(
    py: Python<'_>,
    obj: Option<&Bound<'_, PyAny>>,
    what: &str,
) -> PyResult<Option<Vec<String>>> {
    let Some(obj) = obj else { return Ok(None) };
    if obj.is_none() {
        return Ok(None);
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Some(
            s.extract::<String>()?
                .split(',')
                .map(|p| p.trim().to_string())
                .filter(|p| !p.is_empty())
                .collect(),
        ));
    }
    obj.extract::<Vec<String>>()
        .map(Some)
        .map_err(|_| input_error(py, None, format!("{what}: expected a list of names")))
}

/// Fit `model` to recorded runs: physical parameters shared by the runs, an
/// initial state per run, intervals from the Jacobian (and the bootstrap).
#[pyfunction]
#[pyo3(signature = (
    data, model="truth", *, rig=None, runs=None, free=None, fix=None, start=None,
    priors=None, noise=None, robust=None, offsets=false, latency=None,
    bootstrap=0, seed=1, continuation=true, initial=None
))]
#[allow(clippy::too_many_arguments)]
fn fit(
    py: Python<'_>,
    data: &Bound<'_, PyAny>,
    model: &str,
    rig: Option<&Bound<'_, PyAny>>,
    runs: Option<&Bound<'_, PyAny>>,
    free: Option<&Bound<'_, PyAny>>,
    fix: Option<&Bound<'_, PyAny>>,
    start: Option<&Bound<'_, PyAny>>,
    priors: Option<&Bound<'_, PyAny>>,
    noise: Option<&Bound<'_, PyAny>>,
    robust: Option<&Bound<'_, PyAny>>,
    offsets: bool,
    latency: Option<&Bound<'_, PyAny>>,
    bootstrap: usize,
    seed: u64,
    continuation: bool,
    initial: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyFitResult> {
    let initial = initial_arg(py, initial)?;
    let ds = data_arg(py, data, rig, &initial)?;
    let model = model_arg(py, model)?;
    let fixed = match fix {
        Some(f) => named_values(py, f, "fix")?,
        None => vec![],
    };
    let mut values = match start {
        Some(s) => named_values(py, s, "start")?,
        None => vec![],
    };
    values.extend(fixed.iter().cloned());
    // Start values are fitted from; only `fix` holds a parameter (as the CLI's
    // --start and --fix).
    let free = match strings(py, free, "free")? {
        Some(f) => f,
        None => model
            .parameters()
            .iter()
            .filter(|s| !s.rig_constant && !fixed.iter().any(|(n, _)| n == s.name))
            .map(|s| s.name.to_string())
            .collect(),
    };
    let mut prior_list = vec![];
    if let Some(p) = priors {
        let dict = p
            .cast::<PyDict>()
            .map_err(|_| input_error(py, None, "priors: expected a dict name -> (mean, sd)"))?;
        for (k, v) in dict.iter() {
            let name: String = k.extract()?;
            let (mean, sd): (f64, f64) = v.extract().map_err(|_| {
                input_error(py, None, format!("priors['{name}']: expected (mean, sd)"))
            })?;
            if !(sd > 0.0 && sd.is_finite() && mean.is_finite()) {
                return Err(input_error(
                    py,
                    None,
                    format!("priors['{name}']: needs a finite mean and a positive finite sd"),
                ));
            }
            prior_list.push((name, mean, sd));
        }
    }
    let mut options = DynamicOptions::default();
    if !continuation {
        options.first_window_s = None;
    }
    let req = IdentifyRequest {
        model,
        runs: strings(py, runs, "runs")?.unwrap_or_default(),
        free: Some(free),
        values,
        offsets,
        priors: prior_list,
        noise: match noise {
            Some(n) => named_values(py, n, "noise")?
                .into_iter()
                .map(|(name, sigma)| Ok((channel_named(py, &name, "noise")?, sigma)))
                .collect::<PyResult<BTreeMap<_, _>>>()?,
            None => BTreeMap::new(),
        },
        loss: loss_arg(py, robust)?,
        latency: strings(py, latency, "latency")?
            .unwrap_or_default()
            .iter()
            .map(|name| {
                Ok(Latency {
                    channel: channel_named(py, name, "latency")?,
                    seconds: 0.0,
                    free: true,
                })
            })
            .collect::<PyResult<_>>()?,
        options,
    };
    refuse(py, &ds, &req.runs)?;
    let boot = BootstrapOptions {
        replicates: bootstrap,
        seed,
        block: 50,
        budget: None,
    };
    let outcome = py
        .detach(|| springid::entry::fit(&ds, &req, Some(&boot)))
        .map_err(|e| call_error(py, &e, None))?;
    if !outcome.summary.converged {
        // Never confident on garbage: a notebook shows warnings, not only fields.
        values::warn_all(
            py,
            &[format!(
                "springid.fit: the solver did not converge ({}); the values are not an optimum",
                outcome.summary.termination
            )],
        )?;
    }
    Ok(PyFitResult::new(outcome))
}

/// A recorded channel named by a keyword argument's key or item (`noise`, `latency`).
fn channel_named(py: Python<'_>, name: &str, argument: &str) -> PyResult<Channel> {
    name.parse::<Channel>()
        .map_err(|e| input_error(py, None, format!("{argument}: {e}")))
}

fn channel_arg(
    py: Python<'_>,
    channel: Option<&str>,
) -> PyResult<Option<springid::data::Coordinate>> {
    // The coordinate's word ("stretch") or its channel's column ("stretch_m").
    let Some(name) = channel else { return Ok(None) };
    let named = springid::data::Coordinate::parse(name)
        .or_else(|| name.parse::<Channel>().ok().and_then(Channel::coordinate));
    match named {
        Some(c) => Ok(Some(c)),
        None => Err(input_error(
            py,
            None,
            format!("channel '{name}': expected 'stretch' or 'angle'"),
        )),
    }
}

/// Damping and friction from a free-decay record: `decay(t, y, channel=...)`
/// for arrays (with `rig=` for SI values and the ODE refinement), or
/// `decay(dataset, run="name")` for a dataset's run.
#[pyfunction]
#[pyo3(signature = (t, y=None, *, channel=None, run=None, rig=None, kind=None, refine=true))]
#[allow(clippy::too_many_arguments)]
fn decay(
    py: Python<'_>,
    t: &Bound<'_, PyAny>,
    y: Option<&Bound<'_, PyAny>>,
    channel: Option<&str>,
    run: Option<&str>,
    rig: Option<&Bound<'_, PyAny>>,
    kind: Option<&str>,
    refine: bool,
) -> PyResult<PyDecayResult> {
    let channel = channel_arg(py, channel)?;
    let (ds, the_run, dataset_name, hashes) = match (dataset_arg(py, t)?, y) {
        (Some(ds), None) => {
            let name = run.ok_or_else(|| {
                input_error(
                    py,
                    None,
                    format!(
                        "decay of a dataset needs run= (one of {})",
                        ds.runs
                            .iter()
                            .map(|r| r.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            })?;
            let the_run: Run = ds
                .runs
                .iter()
                .find(|r| r.name == name)
                .cloned()
                .ok_or_else(|| input_error(py, None, format!("dataset has no run '{name}'")))?;
            let folder = folder_name(&ds);
            let hashes = ds.input_sha256.clone();
            (Some(ds), the_run, folder, hashes)
        }
        (Some(_), Some(_)) => {
            return Err(input_error(py, None, "decay(dataset, run=...) takes no y"));
        }
        (None, y) => {
            let y = y.ok_or_else(|| input_error(py, None, "decay(t, y): y is missing"))?;
            let channel = channel.ok_or_else(|| {
                input_error(
                    py,
                    None,
                    "decay(t, y) needs channel='stretch' (y in m) or 'angle' (y in rad)",
                )
            })?;
            let time_s = float_vec(t, "t")?;
            let values = float_vec(y, "y")?;
            let name = run.unwrap_or("run").to_string();
            let kind = match kind {
                None => None,
                Some("free") => Some(springid::data::RunKind::Free),
                Some("bounce-decay") => Some(springid::data::RunKind::BounceDecay),
                Some("swing-decay") => Some(springid::data::RunKind::SwingDecay),
                Some(other) => {
                    return Err(input_error(
                        py,
                        None,
                        format!("kind '{other}' is not one of free, bounce-decay, swing-decay"),
                    ))
                }
            };
            let (stretch_m, angle_rad) = match channel {
                springid::data::Coordinate::Stretch => (Some(values), None),
                springid::data::Coordinate::Angle => (None, Some(values)),
            };
            let arrays = springid::entry::RunArrays {
                name: name.clone(),
                time_s,
                stretch_m,
                angle_rad,
                meta: springid::data::RunMeta {
                    kind,
                    ..Default::default()
                },
            };
            match rig {
                Some(rig) => {
                    let (rig, nominal, limits) = rig_arg(py, rig)?;
                    let ds = springid::entry::dataset_from_arrays(
                        "arrays",
                        rig,
                        nominal,
                        limits,
                        vec![arrays],
                    )
                    .map_err(|e| data_error(py, &e))?;
                    values::warn_all(py, &ds.warnings)?;
                    let the_run = ds.runs[0].clone();
                    (Some(ds), the_run, "arrays".to_string(), BTreeMap::new())
                }
                None => {
                    let (the_run, warnings) =
                        springid::entry::run_from_arrays(arrays).map_err(|e| data_error(py, &e))?;
                    values::warn_all(py, &warnings)?;
                    (None, the_run, "arrays".to_string(), BTreeMap::new())
                }
            }
        }
    };
    let file = the_run.path.display().to_string();
    let outcome = py
        .detach(|| {
            springid::entry::decay(
                ds.as_ref(),
                &the_run,
                channel,
                refine,
                &dataset_name,
                hashes,
            )
        })
        .map_err(|e| call_error(py, &e, Some(&file)))?;
    Ok(PyDecayResult {
        outcome,
        time_s: the_run.time_s,
    })
}

/// k and Ft from a pull test: `calibrate(force_N, extension_m)` for arrays,
/// or `calibrate(dataset)` for a dataset's pull-test.csv.
#[pyfunction]
#[pyo3(signature = (force, extension=None, *, direction=None, robust=false, deming=None, mass_kg=None, gravity_m_s2=None, spring_mass_kg=None))]
#[allow(clippy::too_many_arguments)]
fn calibrate(
    py: Python<'_>,
    force: &Bound<'_, PyAny>,
    extension: Option<&Bound<'_, PyAny>>,
    direction: Option<&Bound<'_, PyAny>>,
    robust: bool,
    deming: Option<f64>,
    mass_kg: Option<f64>,
    gravity_m_s2: Option<f64>,
    spring_mass_kg: Option<f64>,
) -> PyResult<PyCalibration> {
    let (name, points, sha, file, rig_mass, rig_g, rig_spring_mass) =
        match (dataset_arg(py, force)?, extension) {
            (Some(ds), None) => {
                let file = ds.root.join("pull-test.csv").display().to_string();
                let points = ds.pull_test.clone().ok_or_else(|| {
                    input_error(
                        py,
                        None,
                        format!("{} has no pull-test.csv", ds.root.display()),
                    )
                })?;
                (
                    ds.name.clone(),
                    points,
                    springid::entry::calibration_inputs(&ds),
                    file,
                    ds.rig.mass_kg,
                    ds.rig.gravity_m_s2,
                    ds.rig.spring_mass_kg,
                )
            }
            (Some(_), Some(_)) => {
                return Err(input_error(
                    py,
                    None,
                    "calibrate(dataset) takes no extension",
                ));
            }
            (None, None) => {
                return Err(input_error(
                    py,
                    None,
                    "calibrate(force, extension): extension is missing",
                ));
            }
            (None, Some(ext)) => {
                let f = float_vec(force, "force")?;
                let x = float_vec(ext, "extension")?;
                let dirs: Option<Vec<Direction>> = match direction {
                    None => None,
                    Some(d) if d.is_none() => None,
                    Some(d) => Some(
                        d.extract::<Vec<String>>()
                            .map_err(|_| {
                                input_error(
                                    py,
                                    None,
                                    "direction: expected a list of 'load'/'unload'",
                                )
                            })?
                            .iter()
                            .enumerate()
                            .map(|(i, s)| match s.as_str() {
                                "load" => Ok(Direction::Load),
                                "unload" => Ok(Direction::Unload),
                                other => Err(input_error(
                                    py,
                                    None,
                                    format!("direction[{i}] = '{other}' is not 'load' or 'unload'"),
                                )),
                            })
                            .collect::<PyResult<_>>()?,
                    ),
                };
                let points = springid::entry::pull_points_from_arrays(&f, &x, dirs.as_deref())
                    .map_err(|e| data_error(py, &e))?;
                (
                    "arrays".to_string(),
                    points,
                    BTreeMap::new(),
                    "<arrays: pull test>".to_string(),
                    None,
                    None,
                    None,
                )
            }
        };
    let opts = springid::calib::pull::PullOptions {
        robust,
        deming_lambda: deming,
        rig_mass_kg: mass_kg.or(rig_mass),
        // The static stretch carries half the spring's weight, as the CLI's.
        spring_mass_kg: spring_mass_kg.or(rig_spring_mass),
        gravity_m_s2: gravity_m_s2.or(rig_g).unwrap_or(9.81),
        ..Default::default()
    };
    let outcome = springid::entry::calibrate(&name, &points, &opts, &sha)
        .map_err(|e| call_error(py, &e, Some(&file)))?;
    Ok(PyCalibration { outcome })
}

/// The refusals every front door makes (`springid::entry`): data in the
/// wrong unit (`InputError`), and no motion above the noise in every run to
/// estimate from (`AnalysisError`, the CLI's exit 1). `runs` empty: the
/// dataset's estimation runs.
fn refuse(py: Python<'_>, ds: &springid::data::Dataset, runs: &[String]) -> PyResult<()> {
    if let Some(message) = springid::entry::unit_slip_refusal(ds) {
        return Err(input_error(py, None, message));
    }
    let runs = if runs.is_empty() {
        springid::fit::identify::estimation_runs(ds)
    } else {
        runs.to_vec()
    };
    match springid::entry::no_motion_refusal(ds, &runs) {
        Some(message) => Err(analysis_error(py, message)),
        None => Ok(()),
    }
}

/// The whole loop on a dataset (calibrations, decays, the model climb,
/// adequacy on held-out runs); returns the investigation without writing files.
#[pyfunction]
#[pyo3(signature = (dataset, *, validate=None, thresholds=None))]
fn investigate(
    py: Python<'_>,
    dataset: &Bound<'_, PyAny>,
    validate: Option<&Bound<'_, PyAny>>,
    thresholds: Option<std::path::PathBuf>,
) -> PyResult<PyInvestigation> {
    let ds = dataset_arg(py, dataset)?
        .ok_or_else(|| input_error(py, None, "investigate: expected a dataset path or Dataset"))?;
    let all_runs: Vec<String> = ds.runs.iter().map(|r| r.name.clone()).collect();
    refuse(py, &ds, &all_runs)?;
    let mut opts = springid::investigate::InvestigateOptions {
        validate: strings(py, validate, "validate")?,
        ..Default::default()
    };
    let thresholds_given = thresholds.is_some();
    if let Some(path) = thresholds {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(&path)
            .map_err(|e| input_error(py, Some(&file), format!("cannot read: {e}")))?;
        opts.thresholds = springid::adequacy::verdict::AdequacyThresholds::from_toml_str(&text)
            .map_err(|e| input_error(py, Some(&file), e))?;
    }
    let inv = py
        .detach(|| springid::investigate::investigate(&ds, &opts))
        .map_err(|e| errors::investigate_error(py, &e))?;
    // The fingerprint `springid investigate` records with the same options,
    // so that the files `write` puts down are the command line's.
    let options = springid::entry::investigation_options(
        opts.validate.as_deref(),
        thresholds_given.then_some(&opts.thresholds),
    );
    let made_from = springid::io::fingerprint("investigate", &options, &ds.input_sha256);
    Ok(PyInvestigation {
        inner: inv,
        folder: folder_name(&ds),
        dataset: ds,
        made_from,
    })
}

/// Whether `model` is adequate on `dataset`, judged exactly as `investigate`
/// judges a model of its climb (and as `springid verdict-check` does): the
/// same run roles, pull-test prior, marker, held-out whitening and guards.
/// `start`: start values over the physical seeds; `held`: parameters held.
#[pyfunction]
#[pyo3(signature = (dataset, model, *, start=None, held=None, stretch_latency=false, validate=None))]
fn judge<'py>(
    py: Python<'py>,
    dataset: &Bound<'py, PyAny>,
    model: &str,
    start: Option<BTreeMap<String, f64>>,
    held: Option<BTreeMap<String, f64>>,
    stretch_latency: bool,
    validate: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let ds = dataset_arg(py, dataset)?
        .ok_or_else(|| input_error(py, None, "judge: expected a dataset path or Dataset"))?;
    let spec = springid::investigate::ModelSpec {
        model: model_arg(py, model)?.name(),
        stretch_latency,
        held: held.unwrap_or_default().into_iter().collect(),
    };
    let opts = springid::investigate::InvestigateOptions {
        validate: strings(py, validate, "validate")?,
        ..Default::default()
    };
    let start: Vec<(String, f64)> = start.unwrap_or_default().into_iter().collect();
    let verdict = py
        .detach(|| springid::investigate::held_out_verdict(&ds, &spec, &start, &opts))
        .map_err(|e| errors::investigate_error(py, &e))?;
    values::to_py(py, &verdict)
}

/// The names of the model switches (`design+<switch>+...`).
#[pyfunction]
fn model_switches() -> Vec<&'static str> {
    springid::model::Feature::ALL.map(|f| f.as_str()).to_vec()
}

/// The parameters of a model: name, unit, whether a rig constant.
#[pyfunction]
fn model_parameters(py: Python<'_>, model: &str) -> PyResult<Vec<(String, String, bool)>> {
    let m = model_arg(py, model)?;
    Ok(m.parameters()
        .iter()
        .map(|s| (s.name.to_string(), s.unit.to_string(), s.rig_constant))
        .collect())
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(load_dataset, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(decay, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(investigate, m)?)?;
    m.add_function(wrap_pyfunction!(judge, m)?)?;
    m.add_function(wrap_pyfunction!(model_switches, m)?)?;
    m.add_function(wrap_pyfunction!(model_parameters, m)?)?;
    m.add_class::<PyDataset>()?;
    m.add_class::<PyRun>()?;
    m.add_class::<PyParameter>()?;
    m.add_class::<PyFitResult>()?;
    m.add_class::<PyDecayResult>()?;
    m.add_class::<PyCalibration>()?;
    m.add_class::<PyInvestigation>()?;
    m.add_class::<PySimulation>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
