//! The bodies of the JSON documents that no library type already is, and
//! the provenance they carry. The schemas of every document are in
//! [`crate::schema`].

use crate::estimate::Estimates;
use serde::Serialize;
use std::collections::BTreeMap;

/// Where an input came from and what made an output.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct Provenance {
    /// `springid <version>`.
    pub toolkit_version: String,
    /// SHA-256 of each input file, by file name.
    pub input_sha256: BTreeMap<String, String>,
    /// Options that shaped the result, as given.
    pub options: BTreeMap<String, String>,
}

/// `springid calibrate`: the pull test's k and Ft (and the full fit).
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct CalibrationBody {
    /// Dataset name.
    pub dataset: String,
    /// The headline estimates by MODEL.md name (`k`, `Ft`, and `rs` when the mass is known).
    pub estimates: Estimates,
    /// The whole pull-test analysis (linearity, hysteresis, outliers).
    pub pull_test: crate::calib::pull::PullFit,
    /// Inputs and options.
    pub provenance: Provenance,
}

/// `springid linearize`: linearised frequencies about the static equilibrium.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct LinearizationBody {
    /// Model name.
    pub model: String,
    /// Static stretch rs = (mu g - Ft)/k [m].
    pub static_stretch_m: f64,
    /// Bounce angular frequency sqrt(k/M) [rad/s].
    pub omega_r_rad_s: f64,
    /// Swing angular frequency sqrt(mu g / (M (l + rs))) [rad/s].
    pub omega_theta_rad_s: f64,
    /// Bounce frequency [Hz].
    pub f_r_hz: f64,
    /// Swing frequency [Hz].
    pub f_theta_hz: f64,
    /// omega_r / omega_theta (2 is exact internal resonance) [-].
    pub ratio: f64,
    /// omega_r - 2 omega_theta [rad/s].
    pub detuning_rad_s: f64,
    /// Parameter values used, by MODEL.md name.
    pub parameters: BTreeMap<String, f64>,
}

/// `springid simulate --json`: what was simulated and where it went.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct SimulationBody {
    /// Model name.
    pub model: String,
    /// Parameter values used, by MODEL.md name.
    pub parameters: BTreeMap<String, f64>,
    /// Initial state in the model's order: (r, theta, r_dot, theta_dot)
    /// [m, rad, m/s, rad/s], then (phi, phi_dot) [rad, rad/s] with the hinged bob.
    pub initial_state: Vec<f64>,
    /// Samples written.
    pub samples: usize,
    /// Integrator steps taken.
    pub steps: usize,
    /// Right-hand-side evaluations.
    pub rhs_evals: usize,
    /// The CSV written (null: it went to stdout, or the series are below).
    pub written: Option<String>,
    /// The series when no file was written: time_s, stretch_m, angle_rad.
    pub series: Option<BTreeMap<String, Vec<f64>>>,
}

/// `springid nist-linear`: the LRE table.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct NistLinearBody {
    /// One row per certified value.
    pub rows: Vec<crate::calib::nist::LreRow>,
}

/// `springid resonance`'s document: the analysis, the rig's name and what it
/// was made from (serialised through a JSON map, so its keys are sorted).
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct ResonanceDocument {
    /// The analysis (carries `schema_version` and `kind`).
    #[serde(flatten)]
    pub report: crate::resonance::ResonanceReport,
    /// Dataset or rig name.
    pub name: String,
    /// Inputs and options.
    pub provenance: Provenance,
}
