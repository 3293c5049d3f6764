//! What every synthetic file is made with: the dataset's output types, the
//! random stream of each file, the way numbers and strings are written, and
//! the fixed decimals. Both kinds of recipe (sensors, camera) use these.

use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::Normal;
use sha2::{Digest, Sha256};

/// Decimals of the written time stamps (1 us).
pub const TIME_DECIMALS: usize = 6;

/// Decimals of the written marker positions (10 um, far below the tracking noise).
pub const POSITION_DECIMALS: usize = 5;

/// Decimals of the written volts (1 uV; far below one ADC step).
pub const VOLTS_DECIMALS: usize = 6;

/// Jitter is clipped to this fraction of the nominal interval, so times stay strictly increasing.
pub const JITTER_CLIP_FRACTION: f64 = 0.25;

/// One file of the dataset: path relative to the dataset folder (with `/`) and its text.
#[derive(Debug, Clone, PartialEq)]
pub struct GeneratedFile {
    /// Relative path, e.g. `runs/free-1.csv`.
    pub path: String,
    /// File contents.
    pub contents: String,
}

/// What was done to one run (also recorded in TRUTH.toml).
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct RunTruth {
    /// Run name.
    pub name: String,
    /// Samples written.
    pub samples: usize,
    /// 0-based data-row indices of the ultrasonic drop-outs.
    pub dropout_indices: Vec<usize>,
    /// The voltage each drop-out reads [V] (the ADC's low or high end).
    pub dropout_volts: Vec<f64>,
    /// Accepted integrator steps of the truth simulation.
    pub steps: usize,
}

/// A generated dataset: files (in writing order) and per-run records.
#[derive(Debug, Clone, PartialEq)]
pub struct Generated {
    /// Every file, rig.toml first.
    pub files: Vec<GeneratedFile>,
    /// Per-run records.
    pub runs: Vec<RunTruth>,
}

/// The random stream of one file: ChaCha8 keyed by SHA-256 of seed and path.
pub fn file_stream(seed: u64, path: &str) -> ChaCha8Rng {
    let digest = Sha256::digest(format!("springid-synth/{seed}/{path}").as_bytes());
    ChaCha8Rng::from_seed(digest.into())
}

/// A float as TOML writes it (shortest round-trip form, always with a `.` or exponent).
pub(super) fn toml_f64(v: f64) -> String {
    format!("{v:?}")
}

pub(super) fn toml_str(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

pub(super) fn toml_f64_array(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| toml_f64(*x)).collect();
    format!("[{}]", parts.join(", "))
}

pub(super) fn normal(sd: f64) -> Normal<f64> {
    Normal::new(0.0, sd).expect("standard deviations are validated finite and >= 0")
}

pub(super) const SYNTHETIC_NOTE: &str =
    "# SYNTHETIC: made by `springid synth` from recipe.toml (simulation), not a recording";

pub(super) fn decimals_for(resolution: f64) -> usize {
    (-resolution.log10()).ceil().clamp(0.0, 10.0) as usize
}
