//! Synthetic datasets: `springid synth <recipe.toml> --out <dir>` rebuilds a
//! dataset from a recipe (rig, truth, runs, sensor effects, seed), byte for
//! byte the same every time.
//!
//! The truth is MODEL.md's truth model plus effects the fitted hierarchy does
//! not contain (a stiffening spring, sensor noise, ADC quantisation, ultrasonic
//! drop-outs, latency, sampling jitter), so no fit is trivially perfect. Every
//! true value is written to TRUTH.toml beside the data.

mod camera;
mod files;
mod generate;
mod recipe;
mod toml_files;
mod truth;

pub use files::{
    file_stream, Generated, GeneratedFile, RunTruth, JITTER_CLIP_FRACTION, POSITION_DECIMALS,
    TIME_DECIMALS, VOLTS_DECIMALS,
};
pub use generate::generate;
pub use recipe::{
    load_recipe, parse_recipe, EffectsRecipe, NominalRecipe, PullTestRecipe, Recipe, RigRecipe,
    RunRecipe, SensorRecipe, SensorTablesRecipe, SensorsRecipe, TableRecipe, TruthRecipe,
};
pub use truth::{camera_truth_model, camera_truth_parameters, truth_model, truth_parameters};

use crate::io::{sha256_hex, write_output, OutputError, WriteOutcome};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Why a dataset could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// The recipe is unreadable or invalid.
    #[error("{}", located(file, *line, key.as_deref(), message))]
    Recipe {
        /// Recipe file.
        file: PathBuf,
        /// 1-based line, when known.
        line: Option<usize>,
        /// Key path, e.g. `runs[2].rate_hz`, when known.
        key: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// The truth simulation of a run failed.
    #[error("truth simulation of run '{run}' failed: {source}")]
    Simulation {
        /// Run name.
        run: String,
        /// Integrator error.
        source: crate::sim::IntegrationError,
    },
    /// Files exist with other content and `force` was not given; nothing was written.
    #[error("{} already exist{} with different content; nothing written (rerun with --force to replace)", list(.0), if .0.len() == 1 { "s" } else { "" })]
    WouldOverwrite(Vec<PathBuf>),
    /// Writing failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

fn located(file: &Path, line: Option<usize>, key: Option<&str>, message: &str) -> String {
    let mut s = file.display().to_string();
    if let Some(l) = line {
        s.push_str(&format!(":{l}"));
    }
    if let Some(k) = key {
        s.push_str(&format!(": key '{k}'"));
    }
    format!("{s}: {message}")
}

fn list(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// What `springid synth` was asked to do.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthOptions {
    /// Recipe file.
    pub recipe: PathBuf,
    /// Dataset folder to write.
    pub out: PathBuf,
    /// Replace files that exist with different content.
    pub force: bool,
}

/// One file written.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct FileReport {
    /// Path relative to the dataset folder.
    pub path: String,
    /// `created`, `unchanged` or `replaced`.
    pub outcome: WriteOutcome,
    /// Size [bytes].
    pub bytes: usize,
    /// SHA-256 of the contents.
    pub sha256: String,
}

/// What `springid synth` did.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct SynthReport {
    /// Dataset name.
    pub dataset: String,
    /// Output folder.
    pub out: PathBuf,
    /// Recipe seed.
    pub seed: u64,
    /// Files, in writing order.
    pub files: Vec<FileReport>,
    /// Per-run records (samples, drop-outs, integrator steps).
    pub runs: Vec<RunTruth>,
    /// Files in `runs/` of the output folder that this recipe does not make (left alone).
    pub stale: Vec<String>,
}

impl SynthReport {
    /// A readable table of what was written.
    pub fn render_text(&self) -> String {
        let mut s = format!(
            "synthetic dataset '{}' (seed {}) in {}\n",
            self.dataset,
            self.seed,
            self.out.display()
        );
        for f in &self.files {
            s.push_str(&format!(
                "  {:<10} {:<24} {:>9} bytes  sha256 {}\n",
                f.outcome,
                f.path,
                f.bytes,
                &f.sha256[..16]
            ));
        }
        for r in &self.runs {
            s.push_str(&format!(
                "  run {:<14} {:>6} samples  {} drop-outs  {} integrator steps\n",
                r.name,
                r.samples,
                r.dropout_indices.len(),
                r.steps
            ));
        }
        for f in &self.stale {
            s.push_str(&format!(
                "  note: {f} is not made by this recipe (left as it is)\n"
            ));
        }
        s
    }
}

/// Build the dataset of a recipe and write it to `opts.out`. Every file is
/// checked before any is written, so a refused overwrite leaves the folder as it was.
pub fn synthesize(opts: &SynthOptions) -> Result<SynthReport, SynthError> {
    let text = crate::io::read_regular_text(&opts.recipe).map_err(|e| SynthError::Recipe {
        file: opts.recipe.clone(),
        line: None,
        key: None,
        message: format!("cannot read: {e}"),
    })?;
    let recipe = parse_recipe(&text, &opts.recipe)?;
    let generated = generate(&recipe, &text)?;
    if !opts.force {
        let clashes: Vec<PathBuf> = generated
            .files
            .iter()
            .map(|f| opts.out.join(&f.path))
            .zip(&generated.files)
            .filter(|(path, f)| {
                std::fs::read(path).is_ok_and(|existing| existing != f.contents.as_bytes())
            })
            .map(|(path, _)| path)
            .collect();
        if !clashes.is_empty() {
            return Err(SynthError::WouldOverwrite(clashes));
        }
    }
    let mut files = vec![];
    for f in &generated.files {
        let outcome = write_output(&opts.out.join(&f.path), f.contents.as_bytes(), opts.force)?;
        files.push(FileReport {
            path: f.path.clone(),
            outcome,
            bytes: f.contents.len(),
            sha256: sha256_hex(f.contents.as_bytes()),
        });
    }
    let mut stale = vec![];
    if let Ok(entries) = std::fs::read_dir(opts.out.join("runs")) {
        let mut names: Vec<String> = entries
            .filter_map(|e| e.ok())
            .map(|e| format!("runs/{}", e.file_name().to_string_lossy()))
            .filter(|n| !generated.files.iter().any(|f| &f.path == n))
            .collect();
        names.sort();
        stale = names;
    }
    Ok(SynthReport {
        dataset: recipe.name.clone(),
        out: opts.out.clone(),
        seed: recipe.seed,
        files,
        runs: generated.runs,
        stale,
    })
}
