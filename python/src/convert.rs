//! Python arguments to the library's types: arrays (numpy, lists, pandas
//! columns), rig constants, datasets, and the CLI's options in Python's idiom.

use crate::dataset::PyDataset;
use crate::errors::{data_error, input_error};
use crate::values::warn_all;
use numpy::PyReadonlyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use springid::data::{
    load_dataset, load_rig, Channel, Dataset, InitialState, Limits, Nominal, RigConstants,
};
use springid::entry::{dataset_from_arrays, RunArrays};
use std::path::PathBuf;

/// A one-dimensional float64 copy of anything numpy can read as one.
pub fn float_vec(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let arr = np
        .call_method("asarray", (obj,), Some(&kwargs))
        .map_err(|e| input_error(py, None, format!("{what}: not an array of numbers ({e})")))?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    if ndim != 1 {
        return Err(input_error(
            py,
            None,
            format!("{what}: expected a one-dimensional array, got {ndim} dimensions"),
        ));
    }
    let view: PyReadonlyArray1<f64> = arr.extract()?;
    Ok(view.as_array().to_vec())
}

/// A path from `str` or `os.PathLike`, or `None` when `obj` is neither.
pub fn as_path(obj: &Bound<'_, PyAny>) -> PyResult<Option<PathBuf>> {
    if obj.is_instance_of::<PyString>() || obj.hasattr("__fspath__")? {
        return Ok(Some(obj.extract::<PathBuf>()?));
    }
    Ok(None)
}

/// A dataset folder: a `Dataset` object or a path.
pub fn dataset_arg(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<Option<Dataset>> {
    if let Ok(ds) = obj.cast::<PyDataset>() {
        return Ok(Some(ds.get().inner.clone()));
    }
    match as_path(obj)? {
        Some(path) => Ok(Some(load_dataset_py(py, &path)?)),
        None => Ok(None),
    }
}

/// `load_dataset` with the dataset's warnings issued as Python warnings.
pub fn load_dataset_py(py: Python<'_>, path: &std::path::Path) -> PyResult<Dataset> {
    let ds = py
        .detach(|| load_dataset(path))
        .map_err(|e| data_error(py, &e))?;
    warn_all(py, &ds.warnings)?;
    Ok(ds)
}

const RIG_KEYS: [&str; 4] = [
    "mass_kg",
    "spring_mass_kg",
    "unstretched_length_m",
    "gravity_m_s2",
];
const NOMINAL_KEYS: [&str; 5] = [
    "k_N_per_m",
    "pretension_N",
    "c_r_N_s_per_m",
    "c_theta_N_m_s_per_rad",
    "tau_c_N_m",
];

/// Rig constants and nominal values from a `Dataset`, a rig.toml path or a
/// dict with rig.toml's `[rig]` and `[nominal]` keys (unknown keys refused,
/// as in rig.toml).
pub fn rig_arg(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
) -> PyResult<(RigConstants, Nominal, Limits)> {
    if let Ok(ds) = obj.cast::<PyDataset>() {
        let d = &ds.get().inner;
        return Ok((d.rig.clone(), d.nominal.clone(), d.limits));
    }
    if let Some(path) = as_path(obj)? {
        let path = if path.is_dir() {
            path.join("rig.toml")
        } else {
            path
        };
        let info = load_rig(&path).map_err(|e| data_error(py, &e))?;
        return Ok((info.rig, info.nominal, info.limits));
    }
    let dict = obj.cast::<PyDict>().map_err(|_| {
        input_error(
            py,
            None,
            "rig: expected a dict of rig constants, a rig.toml path or a Dataset",
        )
    })?;
    let mut rig = RigConstants::default();
    let mut nominal = Nominal::default();
    for (key, value) in dict.iter() {
        let key: String = key.extract()?;
        let v: f64 = value
            .extract()
            .map_err(|_| input_error(py, None, format!("rig['{key}']: expected a number")))?;
        let slot = match key.as_str() {
            "mass_kg" => &mut rig.mass_kg,
            "spring_mass_kg" => &mut rig.spring_mass_kg,
            "unstretched_length_m" => &mut rig.unstretched_length_m,
            "gravity_m_s2" => &mut rig.gravity_m_s2,
            "k_N_per_m" => &mut nominal.k_n_per_m,
            "pretension_N" => &mut nominal.pretension_n,
            "c_r_N_s_per_m" => &mut nominal.c_r_n_s_per_m,
            "c_theta_N_m_s_per_rad" => &mut nominal.c_theta_n_m_s_per_rad,
            "tau_c_N_m" => &mut nominal.tau_c_n_m,
            _ => {
                return Err(input_error(
                    py,
                    None,
                    format!(
                        "rig: unknown key '{key}' (expected {} or {})",
                        RIG_KEYS.join(", "),
                        NOMINAL_KEYS.join(", ")
                    ),
                ))
            }
        };
        *slot = Some(v);
    }
    springid::entry::check_rig_constants("<rig dict>", &rig).map_err(|e| data_error(py, &e))?;
    Ok((rig, nominal, Limits::default()))
}

/// `{"r": ..., "theta": ..., "r_dot": ..., "theta_dot": ...}` (any subset).
pub fn initial_arg(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>) -> PyResult<InitialState> {
    let mut state = InitialState::default();
    let Some(obj) = obj else { return Ok(state) };
    for (name, value) in named_values(py, obj, "initial")? {
        let slot = match name.as_str() {
            "r" => &mut state.r,
            "theta" => &mut state.theta,
            "r_dot" => &mut state.r_dot,
            "theta_dot" => &mut state.theta_dot,
            _ => {
                return Err(input_error(
                    py,
                    None,
                    format!(
                        "initial: unknown state '{name}' (expected r, theta, r_dot, theta_dot)"
                    ),
                ))
            }
        };
        *slot = Some(value);
    }
    Ok(state)
}

/// A dict of name -> number, in the dict's order.
pub fn named_values(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    what: &str,
) -> PyResult<Vec<(String, f64)>> {
    let dict = obj.cast::<PyDict>().map_err(|_| {
        input_error(
            py,
            None,
            format!("{what}: expected a dict of name -> number"),
        )
    })?;
    dict.iter()
        .map(|(k, v)| {
            let k: String = k.extract()?;
            let v: f64 = v
                .extract()
                .map_err(|_| input_error(py, None, format!("{what}['{k}']: expected a number")))?;
            Ok((k, v))
        })
        .collect()
}

/// Whether `obj` holds run columns: a mapping or DataFrame with `time_s`.
fn has_time_column(obj: &Bound<'_, PyAny>) -> bool {
    !obj.is_instance_of::<PyString>()
        && obj.hasattr("__getitem__").unwrap_or(false)
        && obj.contains("time_s").unwrap_or(false)
}

/// The columns of one run: a mapping or DataFrame with `time_s` and
/// `stretch_m` and/or `angle_rad`, or a tuple `(time_s, stretch_m, angle_rad)`
/// (either channel may be `None`).
fn run_columns(
    py: Python<'_>,
    name: &str,
    obj: &Bound<'_, PyAny>,
    initial: &InitialState,
) -> PyResult<RunArrays> {
    let column = |key: &str| -> PyResult<Option<Vec<f64>>> {
        if obj.contains(key)? {
            let col = obj.get_item(key)?;
            if col.is_none() {
                return Ok(None);
            }
            return float_vec(&col, &format!("{name}: column '{key}'")).map(Some);
        }
        Ok(None)
    };
    let (time_s, stretch_m, angle_rad) = if let Ok(t) = obj.cast::<PyTuple>() {
        if t.len() != 3 {
            return Err(input_error(
                py,
                None,
                format!(
                    "{name}: a tuple run is (time_s, stretch_m, angle_rad), got {} items",
                    t.len()
                ),
            ));
        }
        let opt = |i: usize| -> PyResult<Option<Vec<f64>>> {
            let item = t.get_item(i)?;
            if item.is_none() {
                Ok(None)
            } else {
                float_vec(&item, &format!("{name}: item {i}")).map(Some)
            }
        };
        (
            float_vec(&t.get_item(0)?, &format!("{name}: time_s"))?,
            opt(1)?,
            opt(2)?,
        )
    } else {
        if obj.hasattr("columns")? {
            // A DataFrame: every column must be one the run format knows, so
            // that nothing is dropped silently.
            for col in obj.getattr("columns")?.try_iter()? {
                let col = col?;
                let label: String = col.str()?.extract()?;
                let known = ["time_s", Channel::Stretch.as_str(), Channel::Angle.as_str()];
                if !known.contains(&label.as_str()) {
                    return Err(input_error(
                        py,
                        None,
                        format!("{name}: column '{label}' is not one of time_s, stretch_m, angle_rad (select the columns to fit)"),
                    ));
                }
            }
        }
        (
            column("time_s")?.unwrap_or_default(),
            column(Channel::Stretch.as_str())?,
            column(Channel::Angle.as_str())?,
        )
    };
    Ok(RunArrays {
        name: name.to_string(),
        time_s,
        stretch_m,
        angle_rad,
        // Runs handed over as arrays are the runs to fit: none is held out
        // (the dataset rule "every free run but the last" is for folders).
        meta: springid::data::RunMeta {
            initial: initial.clone(),
            role: Some(springid::data::Role::Estimate),
            ..Default::default()
        },
    })
}

/// What `fit` and `decay` accept as data: a Dataset or dataset path; one run
/// (a DataFrame, a mapping of columns or a tuple of arrays); a list of runs
/// (named run-1, run-2, ...); or a dict of run name -> run. In-memory runs
/// need `rig`.
pub fn data_arg(
    py: Python<'_>,
    data: &Bound<'_, PyAny>,
    rig: Option<&Bound<'_, PyAny>>,
    initial: &InitialState,
) -> PyResult<Dataset> {
    if let Some(ds) = dataset_arg(py, data)? {
        return Ok(ds);
    }
    let mut runs = vec![];
    if has_time_column(data) || data.is_instance_of::<PyTuple>() && !is_list_of_runs(data)? {
        runs.push(run_columns(py, "run", data, initial)?);
    } else if let Ok(dict) = data.cast::<PyDict>() {
        for (k, v) in dict.iter() {
            let name: String = k
                .extract()
                .map_err(|_| input_error(py, None, "runs given as a dict need string names"))?;
            runs.push(run_columns(py, &name, &v, initial)?);
        }
    } else if data.is_instance_of::<PyList>() || data.is_instance_of::<PyTuple>() {
        for (i, item) in data.try_iter()?.enumerate() {
            runs.push(run_columns(py, &format!("run-{}", i + 1), &item?, initial)?);
        }
    } else {
        return Err(input_error(
            py,
            None,
            "data: expected a Dataset, a dataset path, a DataFrame or mapping with time_s and stretch_m and/or angle_rad, a (time_s, stretch_m, angle_rad) tuple, or a list or dict of those",
        ));
    }
    let rig = rig.ok_or_else(|| {
        input_error(
            py,
            None,
            "runs given as arrays need rig= (a dict with mass_kg, spring_mass_kg, unstretched_length_m, gravity_m_s2, or a rig.toml path)",
        )
    })?;
    let (rig, nominal, limits) = rig_arg(py, rig)?;
    let ds = dataset_from_arrays("arrays", rig, nominal, limits, runs)
        .map_err(|e| data_error(py, &e))?;
    warn_all(py, &ds.warnings)?;
    Ok(ds)
}

fn is_list_of_runs(obj: &Bound<'_, PyAny>) -> PyResult<bool> {
    let t = obj.cast::<PyTuple>()?;
    Ok(t.len() > 0
        && (has_time_column(&t.get_item(0)?) || t.get_item(0)?.is_instance_of::<PyTuple>()))
}
