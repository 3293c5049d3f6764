//! The one shape every estimate takes in springid's JSON, and the envelope
//! every JSON document carries.
//!
//! Every estimate, whichever command made it, serialises as
//! `{value, std_err, ci95: [lo, hi], unit}` (plus `ci95_profile`, `free`,
//! `meaning` where they apply), keyed by the MODEL.md name of the quantity
//! (`k`, `Ft`, `c_r`, ...). Every document is `{schema_version, kind, ...}`;
//! the JSON Schemas in `schema/` are generated from these types.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Version of the JSON layout; raised when a field changes meaning or goes away.
pub const SCHEMA_VERSION: u32 = 1;

/// An estimated (or held) quantity with its uncertainty.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Estimate {
    /// Point estimate [unit].
    pub value: f64,
    /// Standard error [unit]; null when the quantity was held or has none
    /// (no residual degrees of freedom, not identifiable).
    pub std_err: Option<f64>,
    /// 95 % confidence interval [unit] (Wald, t distribution unless stated);
    /// null when there is no standard error.
    pub ci95: Option<[f64; 2]>,
    /// Unit, e.g. "N/m" ("" for a dimensionless quantity).
    pub unit: String,
    /// 95 % profile-likelihood interval [unit], where one was computed:
    /// `[lo, hi]`, null for an open side; a side on a physical bound ends at the bound.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ci95_profile: Option<[Option<f64>; 2]>,
    /// Identifiability from the profile, where one was computed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub identifiability: Option<Identifiability>,
    /// Whether it was fitted (false: held at `value`), where that applies.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub free: Option<bool>,
    /// What it is, in words, where the producer says.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub meaning: Option<String>,
}

impl Estimate {
    /// A value with a standard error and its interval `value -+ t se`.
    pub fn with_se(value: f64, std_err: f64, t: f64, unit: &str) -> Estimate {
        let known = std_err.is_finite() && t.is_finite();
        Estimate {
            value,
            std_err: std_err.is_finite().then_some(std_err),
            ci95: known.then_some([value - t * std_err, value + t * std_err]),
            unit: unit.to_string(),
            ci95_profile: None,
            identifiability: None,
            free: None,
            meaning: None,
        }
    }

    /// True when the quantity was fitted (not held).
    pub fn is_free(&self) -> bool {
        self.free == Some(true)
    }

    /// A value with an interval whose standard error is not given (e.g. one
    /// clipped at a physical bound, or from a percentile bootstrap).
    pub fn with_interval(value: f64, lo: f64, hi: f64, unit: &str) -> Estimate {
        Estimate {
            value,
            std_err: None,
            ci95: (lo.is_finite() || hi.is_finite()).then_some([lo, hi]),
            unit: unit.to_string(),
            ci95_profile: None,
            identifiability: None,
            free: None,
            meaning: None,
        }
    }
}

/// What a JSON document holds (its `kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum DocumentKind {
    /// `springid check`: a dataset's summary.
    Check,
    /// `springid fit`: one model fitted to runs.
    Fit,
    /// `springid calibrate`: k and Ft from the pull test.
    Calibration,
    /// `springid calibrate-sensor`: a sensor calibration line.
    SensorCalibration,
    /// `springid decay`: damping from a free-decay run.
    Decay,
    /// `springid investigate`: the decision trail.
    Investigation,
    /// `springid linearize`: linearised frequencies.
    Linearization,
    /// `springid simulate`: what was simulated and written.
    Simulation,
    /// `springid synth`: the files of a rebuilt dataset.
    Synthesis,
    /// `springid bench`: timings.
    Bench,
    /// `springid nist-linear`: certified-accuracy table of the linear engine.
    NistLinear,
    /// `springid nist-nonlinear`: certified-accuracy table of the nonlinear engine.
    NistNonlinear,
    /// `springid import`: a lab file converted into a dataset run.
    Import,
    /// `springid resonance`: the 2:1 mass, the unstable band, exchange per run.
    Resonance,
    /// `springid plan`: the next experiment.
    Plan,
    /// `springid verdict-check`: size and power of the adequacy verdict.
    VerdictCheck,
    /// `springid verdict-check --profiles`: coverage of profile and Wald intervals.
    ProfileCoverage,
}

impl DocumentKind {
    /// The `kind` string, also the schema file's stem (`schema/<kind>.json`).
    pub fn as_str(self) -> &'static str {
        match self {
            DocumentKind::Check => "check",
            DocumentKind::Fit => "fit",
            DocumentKind::Calibration => "calibration",
            DocumentKind::SensorCalibration => "sensor-calibration",
            DocumentKind::Decay => "decay",
            DocumentKind::Investigation => "investigation",
            DocumentKind::Linearization => "linearization",
            DocumentKind::Simulation => "simulation",
            DocumentKind::Synthesis => "synthesis",
            DocumentKind::Bench => "bench",
            DocumentKind::NistLinear => "nist-linear",
            DocumentKind::NistNonlinear => "nist-nonlinear",
            DocumentKind::Import => "import",
            DocumentKind::Resonance => "resonance",
            DocumentKind::Plan => "plan",
            DocumentKind::VerdictCheck => "verdict-check",
            DocumentKind::ProfileCoverage => "profile-coverage",
        }
    }
}

/// A JSON document: the envelope fields, then the body's own fields.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct Document<T> {
    /// [`SCHEMA_VERSION`] of the layout.
    pub schema_version: u32,
    /// What the document holds.
    pub kind: DocumentKind,
    /// Fingerprint of what made it (command, options, input hashes, toolkit
    /// version), for documents written to files: a rerun that would make a
    /// different one is refused before any work unless forced.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub made_from: Option<String>,
    /// The content.
    #[serde(flatten)]
    pub body: T,
}

impl<T: Serialize> Document<T> {
    /// Wrap `body` as a document of `kind`.
    pub fn new(kind: DocumentKind, body: T) -> Self {
        Document {
            schema_version: SCHEMA_VERSION,
            kind,
            made_from: None,
            body,
        }
    }

    /// The same document, stamped with the fingerprint of what made it.
    pub fn made_from(mut self, fingerprint: &str) -> Self {
        self.made_from = Some(fingerprint.to_string());
        self
    }

    /// Pretty JSON with a final newline (the form every file and `--json` print takes).
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        Ok(serde_json::to_string_pretty(self)? + "\n")
    }
}

/// Estimates by name (the JSON form of every list of named estimates).
pub type Estimates = BTreeMap<String, Estimate>;

/// How a parameter's profile classifies it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Identifiability {
    /// Both sides of the profile are closed (a crossing or a bound), at least one by a crossing.
    Identifiable,
    /// A side stays under the threshold as far as searched, or only bounds close it.
    PracticallyNonIdentifiable,
    /// The profile is flat: the data do not depend on the parameter once the others adjust.
    StructurallyNonIdentifiable,
}

impl Identifiability {
    /// The classification as written in the JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Identifiability::Identifiable => "identifiable",
            Identifiability::PracticallyNonIdentifiable => "practically-non-identifiable",
            Identifiability::StructurallyNonIdentifiable => "structurally-non-identifiable",
        }
    }
}
