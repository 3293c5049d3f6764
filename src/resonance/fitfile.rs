//! Reading a fit result (`fits/<dataset>/<model>.json`, written by `fit` and
//! `investigate`): the model, its parameter values, the covariance of the free
//! ones and each fitted run's initial state.

use super::uncertainty::Covariance;
use super::ResonanceError;
use crate::model::{Model, SpringPendulum};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, Deserialize)]
struct ParamIn {
    value: f64,
    std_err: Option<f64>,
}

#[derive(Debug, Deserialize)]
struct InitialIn {
    r: f64,
    theta: f64,
    r_dot: f64,
    theta_dot: f64,
}

#[derive(Debug, Deserialize)]
struct FitFile {
    model: String,
    parameters: BTreeMap<String, ParamIn>,
    #[serde(default)]
    initial_states: BTreeMap<String, InitialIn>,
    #[serde(default)]
    correlation_order: Vec<String>,
    #[serde(default)]
    correlation: Vec<Vec<f64>>,
    #[serde(default)]
    warnings: Vec<String>,
    #[serde(default = "yes")]
    converged: bool,
}

fn yes() -> bool {
    true
}

/// Sensor terms a fit's model name may carry that do not change the dynamics.
const SENSOR_SUFFIXES: [&str; 1] = ["stretch-latency"];

/// A fit result as the resonance analysis uses it.
#[derive(Debug, Clone)]
pub struct FittedModel {
    /// File it was read from.
    pub path: PathBuf,
    /// The fit's model name as written (sensor terms included).
    pub fit_model_name: String,
    /// The dynamics.
    pub model: SpringPendulum,
    /// Parameter values in the model's order.
    pub params: Vec<f64>,
    /// Covariance of the fitted parameters (`None` when the fit gave none).
    pub covariance: Option<Covariance>,
    /// Fitted initial state per run: r, theta, r', theta'.
    pub initial_states: BTreeMap<String, [f64; 4]>,
    /// The fit's own warnings, plus one if it did not converge.
    pub warnings: Vec<String>,
}

/// Read a fit result. A parameter of the model missing from the file, a
/// correlation matrix of the wrong shape or a model name the toolkit does not
/// know is an error naming the file.
pub fn read_fit(path: &Path) -> Result<FittedModel, ResonanceError> {
    let text = std::fs::read_to_string(path).map_err(|e| ResonanceError::FitFile {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    parse_fit(&text, path)
}

/// [`read_fit`] from the JSON text (`path` names it in errors).
pub fn parse_fit(text: &str, path: &Path) -> Result<FittedModel, ResonanceError> {
    let bad = |reason: String| ResonanceError::FitFile {
        path: path.to_path_buf(),
        reason,
    };
    let file: FitFile = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
    let dynamics: Vec<&str> = file
        .model
        .split('+')
        .filter(|part| !SENSOR_SUFFIXES.contains(part))
        .collect();
    let model = SpringPendulum::from_name(&dynamics.join("+")).map_err(|e| bad(e.to_string()))?;
    let specs = model.parameters();
    let params = specs
        .iter()
        .map(|s| {
            file.parameters
                .get(s.name)
                .map(|v| v.value)
                .ok_or_else(|| bad(format!("no value for parameter '{}'", s.name)))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let n = file.correlation_order.len();
    let covariance = if n > 0 && file.correlation.len() == n {
        if file.correlation.iter().any(|row| row.len() != n) {
            return Err(bad("correlation matrix is not square".into()));
        }
        let mut idx = vec![];
        let mut se = vec![];
        let mut lower = vec![];
        let mut keep = vec![];
        for (k, name) in file.correlation_order.iter().enumerate() {
            let j = model
                .param_index(name)
                .ok_or_else(|| bad(format!("correlation names unknown parameter '{name}'")))?;
            // A free parameter without a standard error (unidentifiable, on a
            // bound) carries no interval: leave it out of the propagation.
            if let Some(s) = file.parameters.get(name).and_then(|p| p.std_err) {
                idx.push(j);
                se.push(s);
                lower.push(specs[j].lower);
                keep.push(k);
            }
        }
        let correlation = keep
            .iter()
            .map(|&a| keep.iter().map(|&b| file.correlation[a][b]).collect())
            .collect();
        (!idx.is_empty()).then_some(Covariance {
            params: idx,
            std_err: se,
            correlation,
            lower,
        })
    } else {
        None
    };
    let mut warnings = file.warnings.clone();
    if !file.converged {
        warnings.push("the fit did not converge".into());
    }
    Ok(FittedModel {
        path: path.to_path_buf(),
        fit_model_name: file.model.clone(),
        model,
        params,
        covariance,
        initial_states: file
            .initial_states
            .iter()
            .map(|(k, v)| (k.clone(), [v.r, v.theta, v.r_dot, v.theta_dot]))
            .collect(),
        warnings,
    })
}

/// The model an investigation chose (`chosen` in `investigation.json`), if any.
pub fn chosen_model(fits_dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(fits_dir.join("investigation.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v.get("chosen")?.as_str().map(str::to_string)
}

/// The file `springid fit --model <model>` writes in `fits/<dataset>/`, for
/// the 8-hex-digit tag of its options: `fit-<model, '+' as '_'>-<tag>.json`.
pub fn fit_file_name(model: &str, tag: &str) -> String {
    format!("fit-{}-{tag}.json", model.replace('+', "_"))
}

/// Whether `name` is a file [`fit_file_name`] makes for `model` (any tag).
fn is_fit_file_of(name: &str, model: &str) -> bool {
    let prefix = fit_file_name(model, "");
    let Some(tag) = name
        .strip_suffix(".json")
        .and_then(|n| n.strip_prefix(prefix.trim_end_matches(".json")))
    else {
        return false;
    };
    tag.len() == 8 && tag.bytes().all(|b| b.is_ascii_hexdigit())
}

/// The fits of `model` in `fits_dir`, the one to read first: the
/// investigation's `<model>.json`, then the files `springid fit --model
/// <model>` wrote (one per set of options), the newest first.
pub fn find_fits(fits_dir: &Path, model: &str) -> Vec<PathBuf> {
    let mut out = vec![];
    let investigated = fits_dir.join(format!("{model}.json"));
    if investigated.is_file() {
        out.push(investigated);
    }
    let mut fitted: Vec<(std::time::SystemTime, PathBuf)> = std::fs::read_dir(fits_dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| is_fit_file_of(&e.file_name().to_string_lossy(), model))
        .map(|e| {
            let modified = e
                .metadata()
                .and_then(|m| m.modified())
                .unwrap_or(std::time::UNIX_EPOCH);
            (modified, e.path())
        })
        .collect();
    // Newest first; equal times by name, so the order is deterministic.
    fitted.sort_by(|a, b| b.0.cmp(&a.0).then_with(|| a.1.cmp(&b.1)));
    out.extend(fitted.into_iter().map(|(_, p)| p));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_files_are_matched_by_model_and_tag() {
        let name = fit_file_name("truth+spring-cubic", "0a1b2c3d");
        assert_eq!(name, "fit-truth_spring-cubic-0a1b2c3d.json");
        assert!(is_fit_file_of(&name, "truth+spring-cubic"));
        // Another model whose name starts the same is not this model's fit.
        assert!(!is_fit_file_of(&name, "truth"));
        assert!(!is_fit_file_of("fit-truth-0a1b2c3.json", "truth"));
        assert!(!is_fit_file_of("fit-truth-0a1b2c3x.json", "truth"));
        assert!(is_fit_file_of("fit-truth-0a1b2c3d.json", "truth"));
    }

    #[test]
    fn the_investigation_comes_first_then_the_newest_fit() {
        let dir = tempfile::tempdir().unwrap();
        let old = dir.path().join(fit_file_name("truth", "00000001"));
        let new = dir.path().join(fit_file_name("truth", "00000002"));
        std::fs::write(&old, "{}").unwrap();
        std::fs::write(&new, "{}").unwrap();
        let t = std::time::SystemTime::now();
        std::fs::File::options()
            .write(true)
            .open(&old)
            .unwrap()
            .set_modified(t - std::time::Duration::from_secs(60))
            .unwrap();
        std::fs::File::options()
            .write(true)
            .open(&new)
            .unwrap()
            .set_modified(t)
            .unwrap();
        std::fs::write(
            dir.path().join("fit-truth_spring-cubic-00000003.json"),
            "{}",
        )
        .unwrap();
        assert_eq!(
            find_fits(dir.path(), "truth"),
            vec![new.clone(), old.clone()]
        );
        let inv = dir.path().join("truth.json");
        std::fs::write(&inv, "{}").unwrap();
        assert_eq!(find_fits(dir.path(), "truth"), vec![inv, new, old]);
        assert!(find_fits(&dir.path().join("none"), "truth").is_empty());
    }
}
