//! The dataset and its runs as Python objects (`springid.Dataset`,
//! `springid.Run`): the loaded folder and SI arrays, with the CLI's summary
//! as their `repr()`.

use crate::values::{array, to_py};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use springid::data::{Channel, Dataset, Run};

/// A dataset folder, loaded and validated.
#[pyclass(name = "Dataset", module = "springid", frozen)]
pub struct PyDataset {
    pub inner: Dataset,
}

#[pymethods]
impl PyDataset {
    /// `name` from rig.toml.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }
    /// `description` from rig.toml.
    #[getter]
    fn description(&self) -> &str {
        &self.inner.description
    }
    /// Folder it was loaded from.
    #[getter]
    fn root(&self) -> String {
        self.inner.root.display().to_string()
    }
    /// `[rig]` and `[nominal]` values present in rig.toml, by rig.toml key.
    #[getter]
    fn rig<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let r = &self.inner.rig;
        let n = &self.inner.nominal;
        let entries = [
            ("mass_kg", r.mass_kg),
            ("spring_mass_kg", r.spring_mass_kg),
            ("unstretched_length_m", r.unstretched_length_m),
            ("gravity_m_s2", r.gravity_m_s2),
            ("k_N_per_m", n.k_n_per_m),
            ("pretension_N", n.pretension_n),
            ("c_r_N_s_per_m", n.c_r_n_s_per_m),
            ("c_theta_N_m_s_per_rad", n.c_theta_n_m_s_per_rad),
            ("tau_c_N_m", n.tau_c_n_m),
        ];
        for (k, v) in entries {
            if let Some(v) = v {
                d.set_item(k, v)?;
            }
        }
        Ok(d)
    }
    /// Runs, sorted by name.
    #[getter]
    fn runs(&self) -> Vec<PyRun> {
        self.inner
            .runs
            .iter()
            .map(|r| PyRun { inner: r.clone() })
            .collect()
    }
    /// Run names, sorted.
    #[getter]
    fn run_names(&self) -> Vec<String> {
        self.inner.runs.iter().map(|r| r.name.clone()).collect()
    }
    /// One run by name.
    fn run(&self, py: Python<'_>, name: &str) -> PyResult<PyRun> {
        self.inner
            .runs
            .iter()
            .find(|r| r.name == name)
            .map(|r| PyRun { inner: r.clone() })
            .ok_or_else(|| {
                crate::errors::input_error(
                    py,
                    None,
                    format!(
                        "dataset has no run '{name}' (it has {})",
                        self.run_names().join(", ")
                    ),
                )
            })
    }
    /// The pull test as arrays `{"force_N", "extension_m", "direction"}`, or None.
    #[getter]
    fn pull_test<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(points) = &self.inner.pull_test else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        let f: Vec<f64> = points.iter().map(|p| p.force_n).collect();
        let x: Vec<f64> = points.iter().map(|p| p.extension_m).collect();
        let dir: Vec<Option<&str>> = points
            .iter()
            .map(|p| {
                p.direction.map(|d| match d {
                    springid::data::Direction::Load => "load",
                    springid::data::Direction::Unload => "unload",
                })
            })
            .collect();
        d.set_item("force_N", array(py, &f))?;
        d.set_item("extension_m", array(py, &x))?;
        d.set_item("direction", dir)?;
        Ok(Some(d))
    }
    /// Non-fatal findings of the loader.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings.clone()
    }
    /// The summary `springid check --json` prints.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &springid::data::summarise(&self.inner))
    }
    fn __repr__(&self) -> String {
        format!(
            "<springid.Dataset '{}' from {}>\n{}",
            self.inner.name,
            self.inner.root.display(),
            springid::data::summarise(&self.inner).render_text()
        )
    }
}

/// A recorded run in SI units (arrays are copies).
#[pyclass(name = "Run", module = "springid", frozen, skip_from_py_object)]
#[derive(Clone)]
pub struct PyRun {
    pub inner: Run,
}

#[pymethods]
impl PyRun {
    /// File stem, e.g. "free-1".
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }
    /// Sample times [s].
    #[getter]
    fn time_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, &self.inner.time_s)
    }
    /// Spring stretch r [m], or None.
    #[getter]
    fn stretch_m<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.stretch_m.as_deref().map(|v| array(py, v))
    }
    /// Angle theta from the downward vertical [rad], or None.
    #[getter]
    fn angle_rad<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.angle_rad.as_deref().map(|v| array(py, v))
    }
    /// `kind` from the run's TOML ("free", "bounce-decay", "swing-decay"), or None.
    #[getter]
    fn kind(&self) -> Option<&'static str> {
        self.inner.meta.kind.map(|k| k.as_str())
    }
    /// `role` from the run's TOML ("estimate", "validate"), or None.
    #[getter]
    fn role(&self) -> Option<String> {
        self.inner.meta.role.map(|r| r.as_str().to_string())
    }
    /// `description` from the run's TOML, or None.
    #[getter]
    fn description(&self) -> Option<String> {
        self.inner.meta.description.clone()
    }
    /// Known initial state `{r, theta, r_dot, theta_dot}` (the subset given).
    #[getter]
    fn initial<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let i = &self.inner.meta.initial;
        for (k, v) in [
            ("r", i.r),
            ("theta", i.theta),
            ("r_dot", i.r_dot),
            ("theta_dot", i.theta_dot),
        ] {
            if let Some(v) = v {
                d.set_item(k, v)?;
            }
        }
        Ok(d)
    }
    /// The run's columns as the CSV names them (`pandas.DataFrame(run.to_dict())`).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("time_s", self.time_s(py))?;
        if let Some(s) = self.stretch_m(py) {
            d.set_item(Channel::Stretch.as_str(), s)?;
        }
        if let Some(a) = self.angle_rad(py) {
            d.set_item(Channel::Angle.as_str(), a)?;
        }
        Ok(d)
    }
    fn __len__(&self) -> usize {
        self.inner.time_s.len()
    }
    fn __repr__(&self) -> String {
        let r = &self.inner;
        let channels: Vec<&str> = [Channel::Stretch, Channel::Angle]
            .into_iter()
            .filter(|&c| r.channel(c).is_some())
            .map(Channel::as_str)
            .collect();
        format!(
            "<springid.Run '{}': {} samples over {:.3} s, {}{}>",
            r.name,
            r.time_s.len(),
            r.time_s.last().unwrap_or(&0.0) - r.time_s.first().unwrap_or(&0.0),
            channels.join(", "),
            r.meta
                .kind
                .map(|k| format!(", kind {}", k.as_str()))
                .unwrap_or_default()
        )
    }
}
