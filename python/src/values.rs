//! Rust values as Python objects: a serialisable value through the CLI's own
//! JSON, a slice as a NumPy array, findings as warnings.

use numpy::PyArray1;
use pyo3::prelude::*;
use serde::Serialize;

/// A serialisable value as Python objects, through the CLI's own JSON.
pub fn to_py<'py>(py: Python<'py>, value: &impl Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| crate::errors::analysis_error(py, format!("cannot serialise: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}

pub(crate) fn array<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// Issue each finding as a `UserWarning`.
pub fn warn_all(py: Python<'_>, warnings: &[String]) -> PyResult<()> {
    if warnings.is_empty() {
        return Ok(());
    }
    let warn = py.import("warnings")?.getattr("warn")?;
    for w in warnings {
        warn.call1((
            w.as_str(),
            py.get_type::<pyo3::exceptions::PyUserWarning>(),
            2,
        ))?;
    }
    Ok(())
}
