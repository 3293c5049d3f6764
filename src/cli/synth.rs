use super::BadInput;
use springid::synth::{synthesize, SynthError, SynthOptions};
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct SynthArgs {
    /// Recipe (rig, truth, runs, sensor effects, random seed), e.g. datasets/craig-2017/recipe.toml.
    recipe: PathBuf,
    /// Dataset folder to write.
    #[arg(long)]
    out: PathBuf,
    /// Replace files that exist with different content.
    #[arg(long)]
    force: bool,
    /// Print what was written as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: &SynthArgs) -> anyhow::Result<()> {
    let opts = SynthOptions {
        recipe: a.recipe.clone(),
        out: a.out.clone(),
        force: a.force,
    };
    let report = synthesize(&opts).map_err(|e| match e {
        // A bad recipe or a refused overwrite is the user's to fix (exit code 2).
        SynthError::Recipe { .. } | SynthError::WouldOverwrite(_) => {
            anyhow::Error::new(BadInput(e.to_string()))
        }
        other => anyhow::Error::new(other),
    })?;
    if a.json {
        let doc =
            springid::estimate::Document::new(springid::estimate::DocumentKind::Synthesis, &report);
        super::emit(&doc.to_json()?)
    } else {
        super::emit(&report.render_text())
    }
}
