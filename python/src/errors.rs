//! The library's errors as the Python exceptions of `springid._errors`.

use pyo3::prelude::*;
use pyo3::types::PyList;
use springid::data::DatasetErrors;
use springid::entry::CallError;
use springid::fit::identify::IdentifyError;
use springid::investigate::{ErrorKind, InvestigateError};

fn class<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("springid._errors")?.getattr(name)
}

/// An exception of class `name` with `message` and attributes set on it.
fn raise(py: Python<'_>, name: &str, message: String, attrs: &[(&str, Bound<'_, PyAny>)]) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let value = class(py, name)?.call1((message.clone(),))?;
        for (key, v) in attrs {
            value.setattr(*key, v)?;
        }
        Ok(PyErr::from_value(value))
    };
    build().unwrap_or_else(|e| e)
}

/// `springid.DataError` with every problem (file, line, column, message).
pub fn data_error(py: Python<'_>, errors: &DatasetErrors) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let problem = class(py, "Problem")?;
        let list = PyList::empty(py);
        for e in &errors.0 {
            list.append(problem.call1((
                e.file.display().to_string(),
                e.line,
                e.column.clone(),
                e.message.clone(),
            ))?)?;
        }
        let first = errors.0.first();
        let message = match errors.0.len() {
            1 => errors.0[0].to_string(),
            _ => errors.to_string().trim_end().to_string(),
        };
        let attrs = [
            ("problems", list.into_any()),
            (
                "file",
                first
                    .map(|e| e.file.display().to_string())
                    .into_pyobject(py)?,
            ),
            ("line", first.and_then(|e| e.line).into_pyobject(py)?),
            (
                "column",
                first.and_then(|e| e.column.clone()).into_pyobject(py)?,
            ),
            (
                "message",
                first
                    .map(|e| e.message.clone())
                    .unwrap_or_default()
                    .into_pyobject(py)?
                    .into_any(),
            ),
        ];
        Ok(raise(py, "DataError", message, &attrs))
    };
    build().unwrap_or_else(|e| e)
}

/// `springid.InputError` (bad input or option), naming the file when there is one.
pub fn input_error(py: Python<'_>, file: Option<&str>, message: impl std::fmt::Display) -> PyErr {
    let text = match file {
        Some(f) => format!("{f}: {message}"),
        None => message.to_string(),
    };
    match file.map(|f| f.into_pyobject(py)) {
        Some(Ok(f)) => raise(py, "InputError", text, &[("file", f.into_any())]),
        _ => raise(py, "InputError", text, &[]),
    }
}

/// `springid.ModelError`.
pub fn model_error(py: Python<'_>, message: impl std::fmt::Display) -> PyErr {
    raise(py, "ModelError", message.to_string(), &[])
}

/// `springid.AnalysisError`.
pub fn analysis_error(py: Python<'_>, message: impl std::fmt::Display) -> PyErr {
    raise(py, "AnalysisError", message.to_string(), &[])
}

/// A fit that could not start or run, classed as the CLI classes it.
pub fn identify_error(py: Python<'_>, e: &IdentifyError) -> PyErr {
    match e {
        IdentifyError::Param(p) => model_error(py, p),
        IdentifyError::Fit(f) => analysis_error(py, f),
        other => input_error(py, None, other),
    }
}

/// Any error of an entry-point call; `file` names the input for the kinds the
/// CLI reports with a file name (decay run, pull test).
pub fn call_error(py: Python<'_>, e: &CallError, file: Option<&str>) -> PyErr {
    match e {
        CallError::Data(d) => data_error(py, d),
        CallError::Identify(i) => identify_error(py, i),
        CallError::Bootstrap(_) => analysis_error(py, e),
        CallError::Decay(_) | CallError::Pull(_) => input_error(py, file, e),
        CallError::Missing(_) => input_error(py, None, e),
        _ => analysis_error(py, e),
    }
}

/// An investigation that could not run, classed by its type as the CLI
/// classes it: bad input (`InputError`, `ModelError`) or no result from valid
/// input (`AnalysisError`).
pub fn investigate_error(py: Python<'_>, e: &InvestigateError) -> PyErr {
    match (e, e.kind()) {
        (InvestigateError::Identify(i), _) => identify_error(py, i),
        (_, ErrorKind::BadInput) => input_error(py, None, e),
        (_, ErrorKind::NoResult) => analysis_error(py, e),
    }
}
