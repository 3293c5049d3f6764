use springid::data::{load_dataset, summarise};
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// Dataset folder (holds rig.toml, runs/, ...).
    dataset: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: &CheckArgs) -> anyhow::Result<()> {
    let ds = load_dataset(&a.dataset)?;
    let summary = summarise(&ds);
    if a.json {
        let doc =
            springid::estimate::Document::new(springid::estimate::DocumentKind::Check, &summary);
        super::emit(&doc.to_json()?)?;
    } else {
        print!("{}", summary.render_text());
        println!(
            "ok: every file of {} loads and validates",
            a.dataset.display()
        );
    }
    Ok(())
}
