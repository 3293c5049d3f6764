//! Typed Python objects over the library's results. Each holds the library's
//! own value; `to_dict()` is the JSON the CLI writes for it, and `repr()` the
//! text the CLI prints.

use crate::values::{array, to_py};
use numpy::PyArray1;
use numpy::PyArray2;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use springid::calib::pull::PullFit;
use springid::data::Channel;
use springid::entry::{CalibrationOutcome, DecayOutcome, FitOutcome, RunPrediction};
use springid::fit::identify::{FitSummary, ParamOut};
use springid::investigate::Investigation;

/// One estimated or held value.
#[pyclass(name = "Parameter", module = "springid", frozen, skip_from_py_object)]
#[derive(Clone)]
pub struct PyParameter {
    /// Name (MODEL.md's: k, Ft, c_r, ...).
    #[pyo3(get)]
    name: String,
    /// Value [unit].
    #[pyo3(get)]
    value: f64,
    /// Standard error [unit], None when not estimated or not available.
    #[pyo3(get)]
    std_err: Option<f64>,
    /// 95 % confidence interval (low, high) [unit], or None.
    #[pyo3(get)]
    ci95: Option<(f64, f64)>,
    /// Unit.
    #[pyo3(get)]
    unit: String,
    /// Whether it was estimated (False: held at `value`).
    #[pyo3(get)]
    free: bool,
}

impl PyParameter {
    fn from_out(name: &str, p: &ParamOut) -> Self {
        PyParameter {
            name: name.to_string(),
            value: p.value,
            std_err: p.std_err,
            ci95: p.ci95.map(|c| (c[0], c[1])),
            unit: p.unit.clone(),
            free: p.is_free(),
        }
    }
}

#[pymethods]
impl PyParameter {
    fn __float__(&self) -> f64 {
        self.value
    }
    fn __repr__(&self) -> String {
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        let held = if self.free { "" } else { " (held)" };
        match (self.std_err, self.ci95) {
            (Some(se), Some((lo, hi))) if se > 0.0 && se.is_finite() => {
                // Two significant digits of the standard error fix the decimals shown.
                let d = (1.0 - se.log10().floor()).clamp(0.0, 15.0) as usize;
                format!(
                    "<Parameter {} = {:.d$} ± {:.d$}{unit}, 95% CI [{:.d$}, {:.d$}]{held}>",
                    self.name, self.value, se, lo, hi
                )
            }
            _ => format!("<Parameter {} = {}{unit}{held}>", self.name, self.value),
        }
    }
}

/// A dynamic fit: parameters with intervals, initial states, goodness of fit,
/// and the model's prediction of every fitted channel.
#[pyclass(name = "FitResult", module = "springid", frozen)]
pub struct PyFitResult {
    pub summary: FitSummary,
    pub predictions: Option<Vec<RunPrediction>>,
    pub adequacy: Option<springid::entry::FitAdequacy>,
}

impl PyFitResult {
    pub fn new(outcome: FitOutcome) -> Self {
        PyFitResult {
            summary: outcome.summary,
            predictions: outcome.predictions,
            adequacy: outcome.adequacy,
        }
    }
    pub fn from_summary(summary: FitSummary) -> Self {
        PyFitResult {
            summary,
            predictions: None,
            adequacy: None,
        }
    }
    /// The document `springid fit` writes: the summary and the verdict.
    fn document(&self) -> springid::entry::FitDocument {
        springid::entry::FitDocument {
            summary: self.summary.clone(),
            adequacy: self.adequacy.clone(),
        }
    }
    fn prediction(&self, py: Python<'_>, run: Option<&str>) -> PyResult<&RunPrediction> {
        let preds = self.predictions.as_ref().ok_or_else(|| {
            crate::errors::analysis_error(
                py,
                "this result carries no predictions (the solution could not be re-simulated, or it came from an investigation or decay document)",
            )
        })?;
        match run {
            None if preds.len() == 1 => Ok(&preds[0]),
            None => Err(crate::errors::input_error(
                py,
                None,
                format!(
                    "the fit has {} runs: name one ({})",
                    preds.len(),
                    self.summary.runs.join(", ")
                ),
            )),
            Some(name) => preds.iter().find(|p| p.run == name).ok_or_else(|| {
                crate::errors::input_error(
                    py,
                    None,
                    format!(
                        "no fitted run '{name}' (fitted: {})",
                        self.summary.runs.join(", ")
                    ),
                )
            }),
        }
    }
}

#[pymethods]
impl PyFitResult {
    /// Model name (e.g. "truth").
    #[getter]
    fn model(&self) -> &str {
        &self.summary.model
    }
    /// Dataset name.
    #[getter]
    fn dataset(&self) -> &str {
        &self.summary.dataset
    }
    /// Runs fitted jointly.
    #[getter]
    fn runs(&self) -> Vec<String> {
        self.summary.runs.clone()
    }
    /// Every model parameter (estimated and held), in the model's order.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for n in &self.summary.parameter_order {
            if let Some(p) = self.summary.parameters.get(n) {
                d.set_item(n, PyParameter::from_out(n, p))?;
            }
        }
        Ok(d)
    }
    /// One parameter by name: `result["k"]`.
    fn __getitem__(&self, name: &str) -> PyResult<PyParameter> {
        self.summary
            .parameters
            .get(name)
            .map(|p| PyParameter::from_out(name, p))
            .ok_or_else(|| {
                pyo3::exceptions::PyKeyError::new_err(format!(
                    "{name} (parameters: {})",
                    self.summary.parameter_order.join(", ")
                ))
            })
    }
    /// Whether the solver met its convergence test.
    #[getter]
    fn converged(&self) -> bool {
        self.summary.converged
    }
    /// Why the solver stopped.
    #[getter]
    fn termination(&self) -> &str {
        self.summary.termination.text()
    }
    /// Chi-square of the inliers.
    #[getter]
    fn chi_square(&self) -> f64 {
        self.summary.chi_square
    }
    /// Reduced chi-square.
    #[getter]
    fn reduced_chi_square(&self) -> f64 {
        self.summary.reduced_chi_square
    }
    /// Akaike information criterion.
    #[getter]
    fn aic(&self) -> f64 {
        self.summary.aic
    }
    /// Bayesian information criterion.
    #[getter]
    fn bic(&self) -> f64 {
        self.summary.bic
    }
    /// Samples fitted (over every run and channel).
    #[getter]
    fn n_samples(&self) -> usize {
        self.summary.n_samples
    }
    /// Noise standard deviation per channel used as weights.
    #[getter]
    fn noise(&self) -> std::collections::BTreeMap<String, f64> {
        self.summary
            .noise
            .iter()
            .map(|(c, &s)| (c.to_string(), s))
            .collect()
    }
    /// Findings about the fit (degeneracy, bounds, ...).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.summary.warnings.clone()
    }
    /// Correlation matrix of the estimated values, in `correlation_order`.
    #[getter]
    fn correlation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        if self.summary.correlation.is_empty() {
            return Ok(PyArray2::zeros(py, [0, 0], false));
        }
        PyArray2::from_vec2(py, &self.summary.correlation)
            .map_err(|e| crate::errors::analysis_error(py, e))
    }
    /// Names of the rows and columns of `correlation`.
    #[getter]
    fn correlation_order(&self) -> Vec<String> {
        self.summary.correlation_order.clone()
    }
    /// Fitted initial state per run: {run: {r, theta, r_dot, theta_dot}}.
    #[getter]
    fn initial_states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.summary.initial_states)
    }
    /// Sample times [s] of a fitted run (`run` may be omitted for a one-run fit).
    #[pyo3(signature = (run=None))]
    fn time<'py>(&self, py: Python<'py>, run: Option<&str>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(array(py, &self.prediction(py, run)?.time_s))
    }
    /// The model's values of `channel` ("stretch_m" or "angle_rad") at the samples.
    #[pyo3(signature = (channel, run=None))]
    fn predicted<'py>(
        &self,
        py: Python<'py>,
        channel: &str,
        run: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = self.prediction(py, run)?;
        let ch = find_channel(py, p, channel)?;
        Ok(array(py, &ch.predicted))
    }
    /// The recorded values of `channel` that were fitted.
    #[pyo3(signature = (channel, run=None))]
    fn measured<'py>(
        &self,
        py: Python<'py>,
        channel: &str,
        run: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = self.prediction(py, run)?;
        let ch = find_channel(py, p, channel)?;
        Ok(array(py, &ch.measured))
    }
    /// Measured minus predicted values of `channel` [channel unit].
    #[pyo3(signature = (channel, run=None))]
    fn residuals<'py>(
        &self,
        py: Python<'py>,
        channel: &str,
        run: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = self.prediction(py, run)?;
        let ch = find_channel(py, p, channel)?;
        let r: Vec<f64> = ch
            .measured
            .iter()
            .zip(&ch.predicted)
            .map(|(y, f)| y - f)
            .collect();
        Ok(array(py, &r))
    }
    /// The document `springid fit --json` prints (fits/<dataset>/<model>.json).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.document())
    }
    /// The same document as JSON text, formatted as the CLI writes it.
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string_pretty(&self.document())
            .map(|s| s + "\n")
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
    }
    /// Whether the model explains the runs it was fitted to (residuals at the
    /// noise floor and white on every channel); `None` when not judged.
    #[getter]
    fn adequate(&self) -> Option<bool> {
        self.adequacy
            .as_ref()
            .filter(|a| a.verdict != springid::entry::Adequacy::NotJudged)
            .map(|a| a.adequate())
    }
    /// The fit's verdict on its runs in a sentence ("" when not judged).
    #[getter]
    fn verdict(&self) -> String {
        self.adequacy
            .as_ref()
            .map(|a| a.sentence.clone())
            .unwrap_or_default()
    }
    /// The verdict in full (`adequacy` of the fit JSON: per run and channel,
    /// reasons), or `None`.
    #[getter]
    fn adequacy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.adequacy)
    }
    /// The fit report as text (lmfit's `fit_report()`): what `springid fit`
    /// prints, ending with the verdict.
    fn fit_report(&self) -> String {
        crate::notebook::report_text(&self.summary, self.adequacy.as_ref())
    }
    /// Rich display in Jupyter: the parameter table and the verdict.
    fn _repr_html_(&self) -> String {
        crate::notebook::report_html(&self.summary, self.adequacy.as_ref())
    }
    /// A pandas DataFrame: `"parameters"` (one row per parameter) or
    /// `"residuals"` (one row per sample: run, time, channel, measured,
    /// predicted, residual, residual in noise sigmas). Needs pandas.
    #[pyo3(signature = (what="parameters"))]
    fn to_dataframe<'py>(slf: &Bound<'py, Self>, what: &str) -> PyResult<Bound<'py, PyAny>> {
        let helpers = slf.py().import("springid._notebook")?;
        helpers.call_method1("to_dataframe", (slf, what))
    }
    /// Measured against predicted, and the residuals in noise sigmas, per
    /// channel of `run` (matplotlib). Returns the figure.
    #[pyo3(signature = (run=None))]
    fn plot<'py>(slf: &Bound<'py, Self>, run: Option<&str>) -> PyResult<Bound<'py, PyAny>> {
        let helpers = slf.py().import("springid._notebook")?;
        helpers.call_method1("plot", (slf, run))
    }
    fn __repr__(&self) -> String {
        self.fit_report()
    }
}

fn find_channel<'a>(
    py: Python<'_>,
    p: &'a RunPrediction,
    channel: &str,
) -> PyResult<&'a springid::entry::ChannelPrediction> {
    p.channels
        .iter()
        .find(|c| c.channel.as_str() == channel)
        .ok_or_else(|| {
            crate::errors::input_error(
                py,
                None,
                format!(
                    "run '{}' has no fitted channel '{channel}' (it has {})",
                    p.run,
                    p.channels
                        .iter()
                        .map(|c| c.channel.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })
}

/// A free-decay analysis: decrements, peak map, envelope fits, the damping
/// law chosen, and the ODE refinement when a rig was known.
#[pyclass(name = "DecayResult", module = "springid", frozen)]
pub struct PyDecayResult {
    pub outcome: DecayOutcome,
    pub time_s: Vec<f64>,
}

#[pymethods]
impl PyDecayResult {
    /// Run name.
    #[getter]
    fn run(&self) -> &str {
        &self.outcome.report.run
    }
    /// Channel analysed ("stretch" or "angle").
    #[getter]
    fn channel(&self) -> &'static str {
        self.outcome.channel.as_str()
    }
    /// Why that channel.
    #[getter]
    fn channel_choice(&self) -> &str {
        &self.outcome.report.channel_choice
    }
    /// Findings of the analysis.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.outcome.report.decay.warnings.clone()
    }
    /// Why there is no ODE refinement, or None when there is one.
    #[getter]
    fn refinement_skipped(&self) -> Option<String> {
        self.outcome.report.refinement_skipped.clone()
    }
    /// The refinement's dynamic fit (no predictions kept), or None.
    #[getter]
    fn refinement_fit(&self) -> Option<PyFitResult> {
        self.outcome
            .report
            .refinement_fit
            .clone()
            .map(PyFitResult::from_summary)
    }
    /// The refined model's prediction of the analysed channel, or None.
    #[getter]
    fn prediction<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.outcome.prediction.as_deref().map(|v| array(py, v))
    }
    /// Sample times [s] of the analysed run.
    #[getter]
    fn time_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, &self.time_s)
    }
    /// The document `springid decay --json` prints.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.outcome.report)
    }
    fn __repr__(&self) -> String {
        let r = &self.outcome.report;
        let mut text = format!("channel: {}\n", r.channel_choice);
        text.push_str(&springid::decay::render_text(&r.decay));
        if let Some(s) = &r.refinement_skipped {
            text.push_str(&format!("\nrefinement: none ({s})\n"));
        }
        text
    }
}

/// A pull-test calibration: k and Ft with intervals, linearity and hysteresis tests.
#[pyclass(name = "Calibration", module = "springid", frozen)]
pub struct PyCalibration {
    pub outcome: CalibrationOutcome,
}

fn estimate(name: &str, unit: &str, e: &springid::calib::stats::Estimate) -> PyParameter {
    let finite = |x: f64| x.is_finite().then_some(x);
    PyParameter {
        name: name.to_string(),
        value: e.value,
        std_err: finite(e.std_error),
        ci95: match (finite(e.ci_low), finite(e.ci_high)) {
            (Some(lo), Some(hi)) => Some((lo, hi)),
            _ => None,
        },
        unit: unit.to_string(),
        free: true,
    }
}

#[pymethods]
impl PyCalibration {
    /// Spring constant k [N/m] (interval at the fit's confidence level).
    #[getter]
    fn k(&self) -> PyParameter {
        estimate("k", "N/m", &self.outcome.fit.k)
    }
    /// Pre-tension Ft [N].
    #[getter]
    #[allow(non_snake_case)]
    fn Ft(&self) -> PyParameter {
        estimate("Ft", "N", &self.outcome.fit.ft)
    }
    /// Whether Ft sits on its lower bound (the constraint is active).
    #[getter]
    fn ft_at_bound(&self) -> bool {
        self.outcome.fit.ft_at_bound
    }
    /// Confidence level of the intervals.
    #[getter]
    fn confidence(&self) -> f64 {
        self.outcome.fit.confidence
    }
    /// The fit alone (the `pull_test` member of `to_dict()`).
    #[getter]
    fn fit<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.outcome.fit)
    }
    /// The document `springid calibrate --json` prints.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.outcome.document)
    }
    fn __repr__(&self) -> String {
        springid::calib::pull::render_text(&self.outcome.fit)
    }
}

impl PyCalibration {
    pub fn fit_ref(&self) -> &PullFit {
        &self.outcome.fit
    }
}

/// The whole loop on a dataset: calibrations, decays, the model climb,
/// verdicts and the conclusion.
#[pyclass(name = "Investigation", module = "springid", frozen)]
pub struct PyInvestigation {
    pub inner: Investigation,
    /// Folder name of the dataset (fits/<folder>/, reports/<folder>/ as the CLI names them).
    pub folder: String,
    /// The dataset investigated (the report's resonance section analyses it).
    pub dataset: springid::data::Dataset,
    /// Fingerprint of the investigation, as `springid investigate` records it.
    pub made_from: String,
}

#[pymethods]
impl PyInvestigation {
    /// Dataset name.
    #[getter]
    fn dataset(&self) -> &str {
        &self.inner.dataset
    }
    /// The conclusion in words.
    #[getter]
    fn conclusion(&self) -> &str {
        &self.inner.conclusion
    }
    /// Label of the simplest adequate model, or None.
    #[getter]
    fn chosen(&self) -> Option<String> {
        self.inner.chosen.clone()
    }
    /// Runs that estimated.
    #[getter]
    fn estimation_runs(&self) -> Vec<String> {
        self.inner.estimation_runs.clone()
    }
    /// Runs held out for validation.
    #[getter]
    fn validation_runs(&self) -> Vec<String> {
        self.inner.validation_runs.clone()
    }
    /// Things that did not work.
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.inner.notes.clone()
    }
    /// The fits of the climb by label, in order (fits/<dataset>/<label>.json each).
    #[getter]
    fn fits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for s in &self.inner.steps {
            d.set_item(s.spec.label(), PyFitResult::from_summary(s.fit.clone()))?;
        }
        Ok(d)
    }
    /// Whether each model of the climb was judged adequate, by label.
    #[getter]
    fn adequate<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for s in &self.inner.steps {
            d.set_item(s.spec.label(), s.adequate)?;
        }
        Ok(d)
    }
    /// Write the files `springid investigate` writes (one JSON per model and
    /// investigation.json under `fits_dir/<dataset>/`, the report under
    /// `reports_dir/<dataset>/`), all or none: without `force`, results that
    /// exist from other inputs stop the write before anything is written.
    /// Returns the paths.
    #[pyo3(signature = (fits_dir=std::path::PathBuf::from("fits"), reports_dir=std::path::PathBuf::from("reports"), *, force=false))]
    fn write(
        &self,
        py: Python<'_>,
        fits_dir: std::path::PathBuf,
        reports_dir: std::path::PathBuf,
        force: bool,
    ) -> PyResult<Vec<String>> {
        let fits = fits_dir.join(&self.folder);
        let reports = reports_dir.join(&self.folder);
        let output = springid::entry::investigation_output(
            &self.dataset,
            &self.inner,
            &fits,
            &reports,
            &self.made_from,
        )
        .map_err(|e| crate::errors::analysis_error(py, e))?;
        if let Some(why) = &output.resonance_left_out {
            crate::values::warn_all(py, &[format!("resonance section left out: {why}")])?;
        }
        springid::entry::write_investigation(&output, &fits, &reports, force).map_err(
            |e| match e {
                springid::entry::WriteError::Commit(
                    springid::staged::CommitError::WouldReplace(_),
                ) => crate::errors::input_error(py, None, e),
                other => crate::errors::analysis_error(py, other),
            },
        )?;
        Ok(output
            .files
            .iter()
            .map(|(p, _)| p.display().to_string())
            .collect())
    }
    /// The document `fits/<dataset>/investigation.json` holds.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner)
    }
    fn __repr__(&self) -> String {
        let mut text = format!("springid investigation: {}\n", self.inner.dataset);
        text.push_str(&format!(
            "estimation runs: {}; validation runs: {}\n",
            self.inner.estimation_runs.join(", "),
            if self.inner.validation_runs.is_empty() {
                "none".to_string()
            } else {
                self.inner.validation_runs.join(", ")
            }
        ));
        for s in &self.inner.steps {
            text.push_str(&format!(
                "  {:<40} {}\n",
                s.spec.label(),
                if s.adequate {
                    "adequate"
                } else {
                    "not adequate"
                }
            ));
        }
        text.push_str(&format!("conclusion: {}\n", self.inner.conclusion));
        for n in &self.inner.notes {
            text.push_str(&format!("note: {n}\n"));
        }
        text
    }
}

/// A simulated trajectory at the requested times (arrays are copies).
#[pyclass(name = "Simulation", module = "springid", frozen)]
pub struct PySimulation {
    pub model: String,
    pub time_s: Vec<f64>,
    pub states: Vec<Vec<f64>>,
    pub steps: usize,
    pub rhs_evals: usize,
}

#[pymethods]
impl PySimulation {
    /// Model simulated.
    #[getter]
    fn model(&self) -> &str {
        &self.model
    }
    /// Output times [s].
    #[getter]
    fn time_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, &self.time_s)
    }
    /// Spring stretch r [m].
    #[getter]
    fn stretch_m<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, &self.states[0])
    }
    /// Angle theta [rad].
    #[getter]
    fn angle_rad<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, &self.states[1])
    }
    /// Stretch rate r' [m/s].
    #[getter]
    fn stretch_rate_m_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, &self.states[2])
    }
    /// Angular rate theta' [rad/s].
    #[getter]
    fn angle_rate_rad_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, &self.states[3])
    }
    /// The state (r, theta, r', theta') at every output time, shape (n, 4).
    #[getter]
    fn states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = (0..self.time_s.len())
            .map(|k| self.states.iter().map(|s| s[k]).collect())
            .collect();
        PyArray2::from_vec2(py, &rows).map_err(|e| crate::errors::analysis_error(py, e))
    }
    /// Accepted integrator steps.
    #[getter]
    fn steps(&self) -> usize {
        self.steps
    }
    /// Right-hand-side evaluations.
    #[getter]
    fn rhs_evals(&self) -> usize {
        self.rhs_evals
    }
    /// The columns of the run CSV `springid simulate` writes (time_s,
    /// stretch_m, angle_rad): `pandas.DataFrame(sim.to_dict())`, or data for `fit`.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("time_s", self.time_s(py))?;
        d.set_item(Channel::Stretch.as_str(), self.stretch_m(py))?;
        d.set_item(Channel::Angle.as_str(), self.angle_rad(py))?;
        Ok(d)
    }
    fn __len__(&self) -> usize {
        self.time_s.len()
    }
    fn __repr__(&self) -> String {
        format!(
            "<springid.Simulation of {}: {} samples over {:.3} s, {} steps, {} evaluations>",
            self.model,
            self.time_s.len(),
            self.time_s.last().unwrap_or(&0.0) - self.time_s.first().unwrap_or(&0.0),
            self.steps,
            self.rhs_evals
        )
    }
}
