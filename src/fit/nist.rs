//! The NIST StRD nonlinear least-squares suite (27 certified problems): file
//! parser, the model functions with analytic Jacobians, and a runner that fits
//! each problem from Start 1 and Start 2 and reports the log relative error (LRE,
//! digits of agreement) against the certified parameters and standard deviations.
//!
//! NIST certifies the standard deviations `s sqrt(diag((J^T J)^-1))` with
//! `s^2 = RSS / (n - p)`, which is what [`super::analysis`] computes.

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::{fit, Bounds, EvalFailure, Evaluation, LeastSquaresProblem, LmOptions};
use crate::dd::Dd;
use crate::strd::{read_dat, section_lines};

/// The 27 problems, in NIST's order of difficulty (lower, average, higher).
pub const PROBLEMS: [&str; 27] = [
    "Misra1a", "Chwirut2", "Chwirut1", "Lanczos3", "Gauss1", "Gauss2", "DanWood", "Misra1b",
    "Kirby2", "Hahn1", "Nelson", "MGH17", "Lanczos1", "Lanczos2", "Gauss3", "Misra1c", "Misra1d",
    "Roszman1", "ENSO", "MGH09", "Thurber", "BoxBOD", "Rat42", "MGH10", "Eckerle4", "Rat43",
    "Bennett5",
];

/// LRE cap: NIST certifies 11 significant digits.
pub const MAX_LRE: f64 = 11.0;

/// Errors reading a NIST file.
#[derive(Debug, thiserror::Error)]
pub enum NistError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// File path.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The file does not have the expected layout.
    #[error("{path}: {message}")]
    Format {
        /// File path.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// No model is known for this name.
    #[error("no model for NIST problem {0}")]
    UnknownModel(String),
}

/// The model families of the suite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
pub enum NistModel {
    /// `b1 (1 - exp(-b2 x))` (Misra1a, BoxBOD).
    ExpRise,
    /// `exp(-b1 x) / (b2 + b3 x)` (Chwirut1, Chwirut2).
    Chwirut,
    /// `b1 e^(-b2 x) + b3 e^(-b4 x) + b5 e^(-b6 x)` (Lanczos1-3).
    Lanczos,
    /// `b1 e^(-b2 x) + b3 e^(-(x-b4)^2/b5^2) + b6 e^(-(x-b7)^2/b8^2)` (Gauss1-3).
    Gauss,
    /// `b1 x^b2` (DanWood).
    DanWood,
    /// `b1 (1 - (1 + b2 x/2)^-2)` (Misra1b).
    Misra1b,
    /// `(b1 + b2 x + b3 x^2) / (1 + b4 x + b5 x^2)` (Kirby2).
    Rational22,
    /// `(b1 + b2 x + b3 x^2 + b4 x^3) / (1 + b5 x + b6 x^2 + b7 x^3)` (Hahn1, Thurber).
    Rational33,
    /// `log y = b1 - b2 x1 exp(-b3 x2)` (Nelson; fitted to log y).
    Nelson,
    /// `b1 + b2 e^(-x b4) + b3 e^(-x b5)` (MGH17).
    Mgh17,
    /// `b1 (1 - (1 + 2 b2 x)^-1/2)` (Misra1c).
    Misra1c,
    /// `b1 b2 x / (1 + b2 x)` (Misra1d).
    Misra1d,
    /// `b1 - b2 x - arctan(b3 / (x - b4)) / pi` (Roszman1, principal branch).
    Roszman1,
    /// Three harmonic pairs with periods 12, b4 and b7 (ENSO).
    Enso,
    /// `b1 (x^2 + x b2) / (x^2 + x b3 + b4)` (MGH09).
    Mgh09,
    /// `b1 / (1 + exp(b2 - b3 x))` (Rat42).
    Rat42,
    /// `b1 exp(b2 / (x + b3))` (MGH10).
    Mgh10,
    /// `(b1/b2) exp(-((x - b3)/b2)^2 / 2)` (Eckerle4).
    Eckerle4,
    /// `b1 / (1 + exp(b2 - b3 x))^(1/b4)` (Rat43).
    Rat43,
    /// `b1 (b2 + x)^(-1/b3)` (Bennett5).
    Bennett5,
}

impl NistModel {
    /// The model of the named problem.
    pub fn for_problem(name: &str) -> Option<Self> {
        use NistModel::*;
        Some(match name {
            "Misra1a" | "BoxBOD" => ExpRise,
            "Chwirut1" | "Chwirut2" => Chwirut,
            "Lanczos1" | "Lanczos2" | "Lanczos3" => Lanczos,
            "Gauss1" | "Gauss2" | "Gauss3" => Gauss,
            "DanWood" => DanWood,
            "Misra1b" => Misra1b,
            "Kirby2" => Rational22,
            "Hahn1" | "Thurber" => Rational33,
            "Nelson" => Nelson,
            "MGH17" => Mgh17,
            "Misra1c" => Misra1c,
            "Misra1d" => Misra1d,
            "Roszman1" => Roszman1,
            "ENSO" => Enso,
            "MGH09" => Mgh09,
            "Rat42" => Rat42,
            "MGH10" => Mgh10,
            "Eckerle4" => Eckerle4,
            "Rat43" => Rat43,
            "Bennett5" => Bennett5,
            _ => return None,
        })
    }

    /// Number of predictors per observation.
    pub fn n_predictors(&self) -> usize {
        if *self == NistModel::Nelson {
            2
        } else {
            1
        }
    }

    /// Model value at predictors `x` and parameters `b`; the gradient
    /// `d f / d b` is written into `grad` (length p).
    pub fn eval(&self, b: &[f64], x: &[f64], grad: &mut [f64]) -> f64 {
        use NistModel::*;
        let x0 = x[0];
        match self {
            ExpRise => {
                let e = (-b[1] * x0).exp();
                grad[0] = 1.0 - e;
                grad[1] = b[0] * x0 * e;
                b[0] * (1.0 - e)
            }
            Chwirut => {
                let e = (-b[0] * x0).exp();
                let d = b[1] + b[2] * x0;
                let f = e / d;
                grad[0] = -x0 * f;
                grad[1] = -f / d;
                grad[2] = -x0 * f / d;
                f
            }
            Lanczos => {
                let mut f = 0.0;
                for k in 0..3 {
                    let e = (-b[2 * k + 1] * x0).exp();
                    grad[2 * k] = e;
                    grad[2 * k + 1] = -x0 * b[2 * k] * e;
                    f += b[2 * k] * e;
                }
                f
            }
            Gauss => {
                let e1 = (-b[1] * x0).exp();
                grad[0] = e1;
                grad[1] = -x0 * b[0] * e1;
                let mut f = b[0] * e1;
                for (a, c, w) in [(2, 3, 4), (5, 6, 7)] {
                    let u = x0 - b[c];
                    let g = (-(u * u) / (b[w] * b[w])).exp();
                    grad[a] = g;
                    grad[c] = b[a] * g * 2.0 * u / (b[w] * b[w]);
                    grad[w] = b[a] * g * 2.0 * u * u / (b[w] * b[w] * b[w]);
                    f += b[a] * g;
                }
                f
            }
            DanWood => {
                let t = x0.powf(b[1]);
                grad[0] = t;
                grad[1] = b[0] * t * x0.ln();
                b[0] * t
            }
            Misra1b => {
                let t = 1.0 + b[1] * x0 / 2.0;
                grad[0] = 1.0 - t.powi(-2);
                grad[1] = b[0] * x0 * t.powi(-3);
                b[0] * (1.0 - t.powi(-2))
            }
            Rational22 => {
                let n = b[0] + b[1] * x0 + b[2] * x0 * x0;
                let d = 1.0 + b[3] * x0 + b[4] * x0 * x0;
                grad[0] = 1.0 / d;
                grad[1] = x0 / d;
                grad[2] = x0 * x0 / d;
                grad[3] = -n * x0 / (d * d);
                grad[4] = -n * x0 * x0 / (d * d);
                n / d
            }
            Rational33 => {
                let (x2, x3) = (x0 * x0, x0 * x0 * x0);
                let n = b[0] + b[1] * x0 + b[2] * x2 + b[3] * x3;
                let d = 1.0 + b[4] * x0 + b[5] * x2 + b[6] * x3;
                grad[0] = 1.0 / d;
                grad[1] = x0 / d;
                grad[2] = x2 / d;
                grad[3] = x3 / d;
                let q = -n / (d * d);
                grad[4] = q * x0;
                grad[5] = q * x2;
                grad[6] = q * x3;
                n / d
            }
            Nelson => {
                let x1 = x[1];
                let e = (-b[2] * x1).exp();
                grad[0] = 1.0;
                grad[1] = -x0 * e;
                grad[2] = b[1] * x0 * x1 * e;
                b[0] - b[1] * x0 * e
            }
            Mgh17 => {
                let e4 = (-x0 * b[3]).exp();
                let e5 = (-x0 * b[4]).exp();
                grad[0] = 1.0;
                grad[1] = e4;
                grad[2] = e5;
                grad[3] = -x0 * b[1] * e4;
                grad[4] = -x0 * b[2] * e5;
                b[0] + b[1] * e4 + b[2] * e5
            }
            Misra1c => {
                let t = 1.0 + 2.0 * b[1] * x0;
                grad[0] = 1.0 - t.powf(-0.5);
                grad[1] = b[0] * x0 * t.powf(-1.5);
                b[0] * (1.0 - t.powf(-0.5))
            }
            Misra1d => {
                let t = 1.0 + b[1] * x0;
                grad[0] = b[1] * x0 / t;
                grad[1] = b[0] * x0 / (t * t);
                b[0] * b[1] * x0 / t
            }
            Roszman1 => {
                let dx = x0 - b[3];
                let u = b[2] / dx;
                let k = 1.0 / (PI * (1.0 + u * u));
                grad[0] = 1.0;
                grad[1] = -x0;
                grad[2] = -k / dx;
                grad[3] = -k * b[2] / (dx * dx);
                b[0] - b[1] * x0 - u.atan() / PI
            }
            Enso => {
                let a0 = 2.0 * PI * x0 / 12.0;
                grad[0] = 1.0;
                grad[1] = a0.cos();
                grad[2] = a0.sin();
                let mut f = b[0] + b[1] * a0.cos() + b[2] * a0.sin();
                for (p, c, s) in [(3, 4, 5), (6, 7, 8)] {
                    let a = 2.0 * PI * x0 / b[p];
                    let dadp = -a / b[p];
                    let (sa, ca) = a.sin_cos();
                    grad[c] = ca;
                    grad[s] = sa;
                    grad[p] = (-b[c] * sa + b[s] * ca) * dadp;
                    f += b[c] * ca + b[s] * sa;
                }
                f
            }
            Mgh09 => {
                let n = x0 * x0 + x0 * b[1];
                let d = x0 * x0 + x0 * b[2] + b[3];
                grad[0] = n / d;
                grad[1] = b[0] * x0 / d;
                grad[2] = -b[0] * n * x0 / (d * d);
                grad[3] = -b[0] * n / (d * d);
                b[0] * n / d
            }
            Rat42 => {
                let e = (b[1] - b[2] * x0).exp();
                let t = 1.0 + e;
                grad[0] = 1.0 / t;
                grad[1] = -b[0] * e / (t * t);
                grad[2] = b[0] * x0 * e / (t * t);
                b[0] / t
            }
            Mgh10 => {
                let d = x0 + b[2];
                let e = (b[1] / d).exp();
                grad[0] = e;
                grad[1] = b[0] * e / d;
                grad[2] = -b[0] * e * b[1] / (d * d);
                b[0] * e
            }
            Eckerle4 => {
                let u = (x0 - b[2]) / b[1];
                let g = (-0.5 * u * u).exp();
                grad[0] = g / b[1];
                grad[1] = b[0] * g / (b[1] * b[1]) * (u * u - 1.0);
                grad[2] = b[0] / b[1] * g * u / b[1];
                b[0] / b[1] * g
            }
            Rat43 => {
                let e = (b[1] - b[2] * x0).exp();
                let t = 1.0 + e;
                let f0 = t.powf(-1.0 / b[3]);
                let dft = b[0] * (-1.0 / b[3]) * f0 / t;
                grad[0] = f0;
                grad[1] = dft * e;
                grad[2] = -dft * x0 * e;
                grad[3] = b[0] * f0 * t.ln() / (b[3] * b[3]);
                b[0] * f0
            }
            Bennett5 => {
                let t = b[1] + x0;
                let f0 = t.powf(-1.0 / b[2]);
                grad[0] = f0;
                grad[1] = b[0] * (-1.0 / b[2]) * f0 / t;
                grad[2] = b[0] * f0 * t.ln() / (b[2] * b[2]);
                b[0] * f0
            }
        }
    }
}

/// One parsed NIST problem with its certified values.
#[derive(Debug, Clone)]
pub struct NistProblem {
    /// Dataset name, e.g. `MGH10`.
    pub name: String,
    /// Its model.
    pub model: NistModel,
    /// Start 1 and Start 2.
    pub starts: [Vec<f64>; 2],
    /// Certified parameter values.
    pub certified: Vec<f64>,
    /// Certified standard deviations of the parameters.
    pub certified_sd: Vec<f64>,
    /// Certified residual sum of squares (response units squared).
    pub certified_rss: f64,
    /// Predictors, `n_predictors` per observation.
    pub x: Vec<Vec<f64>>,
    /// Response (for Nelson already `ln y`).
    pub y: Vec<f64>,
    /// Data in double-double where the model is evaluated that way (Lanczos):
    /// `(x, y)` per observation.
    precise: Option<Vec<(Dd, Dd)>>,
}

fn numbers(line: &str) -> Vec<f64> {
    line.split_whitespace()
        .filter_map(|t| t.parse::<f64>().ok())
        .collect()
}

impl NistProblem {
    /// Parse a NIST `.dat` file (by the line ranges in its header).
    pub fn from_file(path: &Path) -> Result<Self, NistError> {
        let dat = read_dat(path).map_err(|source| NistError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&dat.name, &dat.text).map_err(|message| NistError::Format {
            path: path.to_path_buf(),
            message,
        })
    }

    /// Parse the text of the NIST file of problem `name`.
    pub fn parse(name: &str, text: &str) -> Result<Self, String> {
        let model =
            NistModel::for_problem(name).ok_or_else(|| format!("unknown problem {name}"))?;
        let lines: Vec<&str> = text.lines().collect();
        let (s0, s1) = section_lines(text, "Starting Values").ok_or("no Starting Values range")?;
        let (d0, d1) = section_lines(text, "Data").ok_or("no Data range")?;
        let mut starts = [Vec::new(), Vec::new()];
        let mut certified = Vec::new();
        let mut certified_sd = Vec::new();
        for l in lines
            .get(s0 - 1..s1)
            .ok_or("starting values out of range")?
        {
            let after = l.split('=').nth(1).ok_or("parameter line without '='")?;
            let v = numbers(after);
            if v.len() != 4 {
                return Err(format!("parameter line has {} numbers: {l}", v.len()));
            }
            starts[0].push(v[0]);
            starts[1].push(v[1]);
            certified.push(v[2]);
            certified_sd.push(v[3]);
        }
        let certified_rss = lines
            .iter()
            .find(|l| l.contains("Residual Sum of Squares"))
            .and_then(|l| numbers(l.split(':').nth(1)?).first().copied())
            .ok_or("no residual sum of squares")?;
        let k = model.n_predictors();
        let mut x = Vec::new();
        let mut y = Vec::new();
        let mut precise = (model == NistModel::Lanczos).then(Vec::new);
        for l in lines.get(d0 - 1..d1).ok_or("data out of range")? {
            if let Some(pr) = precise.as_mut() {
                let t: Vec<&str> = l.split_whitespace().collect();
                let xy = (t.len() == 2)
                    .then(|| Some((Dd::parse(t[1])?, Dd::parse(t[0])?)))
                    .flatten()
                    .ok_or_else(|| format!("data line not parseable exactly: {l}"))?;
                pr.push(xy);
            }
            let v = numbers(l);
            if v.len() != k + 1 {
                return Err(format!("data line has {} numbers: {l}", v.len()));
            }
            y.push(if model == NistModel::Nelson {
                v[0].ln()
            } else {
                v[0]
            });
            x.push(v[1..].to_vec());
        }
        Ok(Self {
            name: name.to_string(),
            model,
            starts,
            certified,
            certified_sd,
            certified_rss,
            x,
            y,
            precise,
        })
    }
}

/// Lanczos residual `f(x) - y` evaluated in double-double, rounded once.
fn lanczos_precise(b: &[f64], x: Dd, y: Dd) -> f64 {
    let mut f = y.neg();
    for k in 0..3 {
        let e = x.mul_f(-b[2 * k + 1]).exp();
        f = f.add(e.mul_f(b[2 * k]));
    }
    f.hi + f.lo
}

impl LeastSquaresProblem for NistProblem {
    fn n_params(&self) -> usize {
        self.certified.len()
    }
    fn n_residuals(&self) -> usize {
        self.y.len()
    }
    fn evaluate(&self, p: &DVector<f64>, want_jacobian: bool) -> Result<Evaluation, EvalFailure> {
        let (m, n) = (self.y.len(), p.len());
        let mut r = DVector::zeros(m);
        let mut j = DMatrix::zeros(if want_jacobian { m } else { 0 }, n);
        let mut grad = vec![0.0; n];
        for i in 0..m {
            let f = self.model.eval(p.as_slice(), &self.x[i], &mut grad);
            r[i] = match &self.precise {
                Some(pr) => lanczos_precise(p.as_slice(), pr[i].0, pr[i].1),
                None => f - self.y[i],
            };
            if want_jacobian {
                for (c, g) in grad.iter().enumerate() {
                    j[(i, c)] = *g;
                }
            }
        }
        Ok(Evaluation {
            residuals: r,
            jacobian: want_jacobian.then(|| j.into()),
        })
    }
}

/// Log relative error: digits of agreement of `value` with `certified`, in
/// `[0, MAX_LRE]` (absolute error if `certified` is 0).
pub fn lre(value: f64, certified: f64) -> f64 {
    let err = if certified == 0.0 {
        value.abs()
    } else {
        ((value - certified) / certified).abs()
    };
    if !err.is_finite() {
        return 0.0;
    }
    if err == 0.0 {
        return MAX_LRE;
    }
    (-err.log10()).clamp(0.0, MAX_LRE)
}

/// One fit of the suite.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct NistRow {
    /// Dataset name.
    pub problem: String,
    /// Start 1 or 2.
    pub start: usize,
    /// Smallest LRE over the certified parameters.
    pub min_lre_params: f64,
    /// Smallest LRE over the certified standard deviations.
    pub min_lre_sd: f64,
    /// LRE of the residual sum of squares.
    pub lre_rss: f64,
    /// Outer iterations.
    pub iterations: u64,
    /// Residual evaluations.
    pub evaluations: usize,
    /// Termination reason.
    pub status: String,
    /// Whether the solver reported convergence.
    pub converged: bool,
    /// Both minimum LREs ≥ [`SOLVED_LRE`].
    pub solved: bool,
}

/// The accuracy bar: a run is solved with at least this many digits on every
/// parameter and standard deviation.
pub const SOLVED_LRE: f64 = 6.0;

/// The suite's results.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct NistReport {
    /// Solver options used for every run.
    pub options: LmOptions,
    /// One row per problem and start.
    pub rows: Vec<NistRow>,
}

/// Options used for the suite: the library defaults with `ftol = xtol = gtol =
/// 1e-15`. NIST certifies 11 digits and several problems (ENSO, Thurber, MGH09)
/// have parameters with large relative standard errors, whose sixth digit is only
/// settled once the relative cost reduction is near machine precision.
pub fn suite_options() -> LmOptions {
    LmOptions {
        ftol: 1e-15,
        xtol: 1e-15,
        gtol: 1e-15,
        ..LmOptions::default()
    }
}

/// Fit one problem from start 1 or 2 and compare with the certified values.
pub fn run_problem(problem: &NistProblem, start: usize, options: &LmOptions) -> NistRow {
    let n = problem.n_params();
    let p0 = DVector::from_vec(problem.starts[start - 1].clone());
    let mut row = NistRow {
        problem: problem.name.clone(),
        start,
        min_lre_params: 0.0,
        min_lre_sd: 0.0,
        lre_rss: 0.0,
        iterations: 0,
        evaluations: 0,
        status: String::new(),
        converged: false,
        solved: false,
    };
    match fit(problem, &p0, &Bounds::unbounded(n), options) {
        Ok(res) => {
            row.min_lre_params = (0..n)
                .map(|j| lre(res.parameters[j], problem.certified[j]))
                .fold(MAX_LRE, f64::min);
            row.min_lre_sd = match &res.uncertainty {
                Some(u) => (0..n)
                    .map(|j| u.standard_errors[j].map_or(0.0, |s| lre(s, problem.certified_sd[j])))
                    .fold(MAX_LRE, f64::min),
                None => 0.0,
            };
            row.lre_rss = lre(res.chi_square, problem.certified_rss);
            row.iterations = res.iterations;
            row.evaluations = res.evaluations;
            row.status = res.termination.text().to_string();
            row.converged = res.converged;
            row.solved = row.min_lre_params >= SOLVED_LRE && row.min_lre_sd >= SOLVED_LRE;
        }
        Err(e) => row.status = e.to_string(),
    }
    row
}

/// Run all 27 problems from both starts, reading `<folder>/<Name>.dat`.
pub fn run_suite(folder: &Path, options: &LmOptions) -> Result<NistReport, NistError> {
    let mut rows = Vec::new();
    for name in PROBLEMS {
        let problem = NistProblem::from_file(&folder.join(format!("{name}.dat")))?;
        for start in [1, 2] {
            rows.push(run_problem(&problem, start, options));
        }
    }
    Ok(NistReport {
        options: options.clone(),
        rows,
    })
}

/// [`run_suite`] on the copies of the problems carried in the binary.
pub fn run_suite_embedded(options: &LmOptions) -> Result<NistReport, NistError> {
    let mut rows = Vec::new();
    for name in PROBLEMS {
        let text = crate::strd::embedded(name).expect("every StRD nonlinear problem is embedded");
        let problem = NistProblem::parse(name, text).map_err(|message| NistError::Format {
            path: format!("(embedded) {name}.dat").into(),
            message,
        })?;
        for start in [1, 2] {
            rows.push(run_problem(&problem, start, options));
        }
    }
    Ok(NistReport {
        options: options.clone(),
        rows,
    })
}

impl NistReport {
    /// Runs solved from the given start (1 or 2).
    pub fn solved_count(&self, start: usize) -> usize {
        self.rows
            .iter()
            .filter(|r| r.start == start && r.solved)
            .count()
    }

    /// The readable table.
    pub fn render_text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<10} {:>5} {:>10} {:>8} {:>7} {:>5} {:>6}  status",
            "problem", "start", "LRE param", "LRE sd", "LRE rss", "iter", "evals"
        );
        for r in &self.rows {
            let _ = writeln!(
                s,
                "{:<10} {:>5} {:>10.1} {:>8.1} {:>7.1} {:>5} {:>6}  {}{}",
                r.problem,
                r.start,
                r.min_lre_params,
                r.min_lre_sd,
                r.lre_rss,
                r.iterations,
                r.evaluations,
                if r.solved { "" } else { "NOT SOLVED: " },
                r.status
            );
        }
        let _ = writeln!(
            s,
            "solved (>= {SOLVED_LRE} digits on every parameter and SD): start 1 {}/27, start 2 {}/27",
            self.solved_count(1),
            self.solved_count(2)
        );
        s
    }
}
