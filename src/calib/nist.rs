//! NIST StRD linear-regression files: parser, fit and the LRE table.
//!
//! LRE (log relative error) = -log10(|estimate - certified| / |certified|), or
//! -log10 |estimate| when the certified value is 0; capped at 15, the number of
//! significant digits NIST certifies. "LRE >= 9" means nine agreeing digits.

use std::path::Path;

use serde::Serialize;

use super::linear::{fit_linear, fit_polynomial, LinearError, LinearFit, LinearOptions};
use crate::strd::{read_dat, section_lines};

/// Errors reading a NIST StRD file.
#[derive(Debug, thiserror::Error)]
pub enum NistError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// file
        path: String,
        /// cause
        source: std::io::Error,
    },
    /// The file does not follow the StRD layout.
    #[error("{path}:{line}: {problem}")]
    Format {
        /// file
        path: String,
        /// 1-based line (0 when not tied to a line)
        line: usize,
        /// what is wrong
        problem: String,
    },
    /// The fit itself failed.
    #[error("{name}: {source}")]
    Fit {
        /// dataset
        name: String,
        /// cause
        source: LinearError,
    },
}

/// One certified parameter.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct CertifiedParameter {
    /// "B0", "B1", ...
    pub name: String,
    /// Certified estimate.
    pub estimate: f64,
    /// Certified standard deviation of the estimate.
    pub std_dev: f64,
}

/// A parsed StRD linear dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct NistLinear {
    /// Dataset name (file stem).
    pub name: String,
    /// Certified parameters, in file order.
    pub parameters: Vec<CertifiedParameter>,
    /// Certified residual standard deviation.
    pub residual_sd: f64,
    /// Certified R^2.
    pub r_squared: f64,
    /// Response y.
    pub y: Vec<f64>,
    /// Predictor columns x1..xk (one column for the polynomial sets).
    pub x: Vec<Vec<f64>>,
}

impl NistLinear {
    /// True when the first parameter is B0 (model with intercept).
    pub fn has_intercept(&self) -> bool {
        self.parameters.first().is_some_and(|p| p.name == "B0")
    }

    /// Fit the model the file certifies: with one predictor, a polynomial whose
    /// degree follows from the number of parameters; with several, a multiple
    /// linear regression (Longley).
    pub fn fit(&self) -> Result<LinearFit, LinearError> {
        let opts = LinearOptions {
            has_intercept: self.has_intercept(),
            ..LinearOptions::default()
        };
        let p = self.parameters.len();
        if self.x.len() == 1 {
            let degree = if opts.has_intercept { p - 1 } else { p };
            fit_polynomial(&self.x[0], &self.y, degree, &opts)
        } else {
            let off = usize::from(opts.has_intercept);
            let a = nalgebra::DMatrix::from_fn(self.y.len(), self.x.len() + off, |i, j| {
                if j < off {
                    1.0
                } else {
                    self.x[j - off][i]
                }
            });
            fit_linear(&a, &self.y, &opts)
        }
    }
}

fn format_err(path: &str, line: usize, problem: impl Into<String>) -> NistError {
    NistError::Format {
        path: path.to_string(),
        line,
        problem: problem.into(),
    }
}

/// Parse an StRD linear `.dat` file from text; `path` is used in messages.
pub fn parse_nist_linear(name: &str, path: &str, text: &str) -> Result<NistLinear, NistError> {
    let lines: Vec<&str> = text.lines().map(|l| l.trim_end()).collect();
    let (c0, c1) = section_lines(text, "Certified Values")
        .ok_or_else(|| format_err(path, 0, "no 'Certified Values (lines X to Y)'"))?;
    let (d0, d1) = section_lines(text, "Data")
        .ok_or_else(|| format_err(path, 0, "no 'Data (lines X to Y)'"))?;
    if c1 > lines.len() || d1 > lines.len() || c0 == 0 || d0 == 0 {
        return Err(format_err(path, 0, "line ranges exceed the file"));
    }
    let num = |s: &str, ln: usize| -> Result<f64, NistError> {
        s.parse::<f64>()
            .map_err(|_| format_err(path, ln, format!("'{s}' is not a number")))
    };
    let mut parameters = Vec::new();
    let mut residual_sd = None;
    let mut r_squared = None;
    for (k, l) in lines[c0 - 1..c1].iter().enumerate() {
        let ln = c0 + k;
        let toks: Vec<&str> = l.split_whitespace().collect();
        match toks.as_slice() {
            [b, est, sd] if b.starts_with('B') && b[1..].chars().all(|c| c.is_ascii_digit()) => {
                parameters.push(CertifiedParameter {
                    name: b.to_string(),
                    estimate: num(est, ln)?,
                    std_dev: num(sd, ln)?,
                })
            }
            ["Standard", "Deviation", v] => residual_sd = Some(num(v, ln)?),
            ["R-Squared", v] => r_squared = Some(num(v, ln)?),
            _ => {}
        }
    }
    if parameters.is_empty() {
        return Err(format_err(path, c0, "no certified parameters"));
    }
    let residual_sd =
        residual_sd.ok_or_else(|| format_err(path, c0, "no certified residual SD"))?;
    let r_squared = r_squared.ok_or_else(|| format_err(path, c0, "no certified R-Squared"))?;
    let mut y = Vec::new();
    let mut x: Vec<Vec<f64>> = Vec::new();
    for (k, l) in lines[d0 - 1..d1].iter().enumerate() {
        let ln = d0 + k;
        let toks: Vec<&str> = l.split_whitespace().collect();
        if toks.len() < 2 {
            return Err(format_err(path, ln, "data row needs y and at least one x"));
        }
        if x.is_empty() {
            x = vec![Vec::new(); toks.len() - 1];
        } else if x.len() != toks.len() - 1 {
            return Err(format_err(
                path,
                ln,
                "data row has a different column count",
            ));
        }
        y.push(num(toks[0], ln)?);
        for (j, t) in toks[1..].iter().enumerate() {
            x[j].push(num(t, ln)?);
        }
    }
    Ok(NistLinear {
        name: name.to_string(),
        parameters,
        residual_sd,
        r_squared,
        y,
        x,
    })
}

/// Read and parse an StRD linear `.dat` file.
pub fn read_nist_linear(path: &Path) -> Result<NistLinear, NistError> {
    let p = path.display().to_string();
    let dat = read_dat(path).map_err(|source| NistError::Io {
        path: p.clone(),
        source,
    })?;
    parse_nist_linear(&dat.name, &p, &dat.text)
}

/// Log relative error of `value` against `certified`, capped at 15 digits.
pub fn lre(value: f64, certified: f64) -> f64 {
    const CAP: f64 = 15.0;
    if !value.is_finite() {
        return 0.0;
    }
    let err = if certified == 0.0 {
        value.abs()
    } else {
        (value - certified).abs() / certified.abs()
    };
    if err == 0.0 {
        CAP
    } else {
        (-err.log10()).clamp(0.0, CAP)
    }
}

/// One row of the LRE table.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct LreRow {
    /// Dataset name.
    pub dataset: String,
    /// "B0".. for parameters, "residual SD" and "R^2" for the summary rows.
    pub parameter: String,
    /// Computed estimate (or summary statistic).
    pub estimate: f64,
    /// Certified estimate (or summary statistic).
    pub certified_estimate: f64,
    /// LRE of the estimate [digits].
    pub estimate_lre: f64,
    /// Computed standard deviation (NaN for summary rows).
    pub std_dev: f64,
    /// Certified standard deviation (NaN for summary rows).
    pub certified_std_dev: f64,
    /// LRE of the standard deviation [digits] (NaN for summary rows).
    pub std_dev_lre: f64,
}

/// Fit one dataset and compare every certified value.
pub fn lre_rows(ds: &NistLinear) -> Result<Vec<LreRow>, NistError> {
    let fit = ds.fit().map_err(|source| NistError::Fit {
        name: ds.name.clone(),
        source,
    })?;
    let mut rows: Vec<LreRow> = ds
        .parameters
        .iter()
        .enumerate()
        .map(|(j, p)| LreRow {
            dataset: ds.name.clone(),
            parameter: p.name.clone(),
            estimate: fit.estimates[j],
            certified_estimate: p.estimate,
            estimate_lre: lre(fit.estimates[j], p.estimate),
            std_dev: fit.std_errors[j],
            certified_std_dev: p.std_dev,
            std_dev_lre: lre(fit.std_errors[j], p.std_dev),
        })
        .collect();
    for (label, value, cert) in [
        ("residual SD", fit.residual_sd, ds.residual_sd),
        ("R^2", fit.r_squared, ds.r_squared),
    ] {
        rows.push(LreRow {
            dataset: ds.name.clone(),
            parameter: label.to_string(),
            estimate: value,
            certified_estimate: cert,
            estimate_lre: lre(value, cert),
            std_dev: f64::NAN,
            certified_std_dev: f64::NAN,
            std_dev_lre: f64::NAN,
        });
    }
    Ok(rows)
}

/// The StRD linear sets, in NIST's order of difficulty.
pub const NIST_LINEAR_SETS: [&str; 11] = [
    "Norris", "Pontius", "NoInt1", "NoInt2", "Filip", "Longley", "Wampler1", "Wampler2",
    "Wampler3", "Wampler4", "Wampler5",
];

/// Fit every StRD linear set found as `<dir>/<Name>.dat` and return the LRE table.
pub fn nist_linear_table(dir: &Path) -> Result<Vec<LreRow>, NistError> {
    let mut rows = Vec::new();
    for name in NIST_LINEAR_SETS {
        let ds = read_nist_linear(&dir.join(format!("{name}.dat")))?;
        rows.extend(lre_rows(&ds)?);
    }
    Ok(rows)
}

/// [`nist_linear_table`] on the copies of the sets carried in the binary.
pub fn nist_linear_table_embedded() -> Result<Vec<LreRow>, NistError> {
    let mut rows = Vec::new();
    for name in NIST_LINEAR_SETS {
        let text = crate::strd::embedded(name).expect("every StRD linear set is embedded");
        let ds = parse_nist_linear(name, &format!("(embedded) {name}.dat"), text)?;
        rows.extend(lre_rows(&ds)?);
    }
    Ok(rows)
}

/// Render the LRE table as fixed-width text.
pub fn render_lre_table(rows: &[LreRow]) -> String {
    let mut out = String::new();
    out.push_str(&format!(
        "{:<9} {:<12} {:>24} {:>6} {:>24} {:>6}\n",
        "dataset", "parameter", "estimate", "LRE", "std dev", "LRE"
    ));
    for r in rows {
        let (sd, sd_lre) = if r.std_dev_lre.is_nan() {
            ("-".to_string(), "-".to_string())
        } else {
            (
                format!("{:.15e}", r.std_dev),
                format!("{:.1}", r.std_dev_lre),
            )
        };
        out.push_str(&format!(
            "{:<9} {:<12} {:>24.15e} {:>6.1} {:>24} {:>6}\n",
            r.dataset, r.parameter, r.estimate, r.estimate_lre, sd, sd_lre
        ));
    }
    out
}
