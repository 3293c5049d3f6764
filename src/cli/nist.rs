use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct NistArgs {
    /// Folder with NIST StRD .dat files (default: the copies inside the binary).
    #[arg(long)]
    dir: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn linear(a: &NistArgs) -> anyhow::Result<()> {
    let rows = match &a.dir {
        Some(dir) => springid::calib::nist::nist_linear_table(dir)
            .map_err(|e| super::BadInput(e.to_string()))?,
        None => springid::calib::nist::nist_linear_table_embedded()?,
    };
    if a.json {
        let doc = springid::estimate::Document::new(
            springid::estimate::DocumentKind::NistLinear,
            springid::documents::NistLinearBody { rows },
        );
        super::emit(&doc.to_json()?)
    } else {
        super::emit(&springid::calib::nist::render_lre_table(&rows))
    }
}

pub fn nonlinear(a: &NistArgs) -> anyhow::Result<()> {
    let options = springid::fit::nist::suite_options();
    let report = match &a.dir {
        Some(dir) => springid::fit::nist::run_suite(dir, &options)
            .map_err(|e| super::BadInput(e.to_string()))?,
        None => springid::fit::nist::run_suite_embedded(&options)?,
    };
    if a.json {
        let doc = springid::estimate::Document::new(
            springid::estimate::DocumentKind::NistNonlinear,
            &report,
        );
        super::emit(&doc.to_json()?)
    } else {
        super::emit(&report.render_text())
    }
}
