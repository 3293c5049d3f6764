use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct NistArgs {
    /// Folder with the NIST StRD .dat files.
    #[arg(long, default_value = "tests/data/nist")]
    dir: PathBuf,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn linear(a: &NistArgs) -> anyhow::Result<()> {
    let rows = springid::calib::nist::nist_linear_table(&a.dir)?;
    if a.json {
        super::emit(&(serde_json::to_string_pretty(&rows)? + "\n"))
    } else {
        super::emit(&springid::calib::nist::render_lre_table(&rows))
    }
}

pub fn nonlinear(a: &NistArgs) -> anyhow::Result<()> {
    let report = springid::fit::nist::run_suite(&a.dir, &springid::fit::nist::suite_options())?;
    if a.json {
        super::emit(&(serde_json::to_string_pretty(&report)? + "\n"))
    } else {
        super::emit(&report.render_text())
    }
}
