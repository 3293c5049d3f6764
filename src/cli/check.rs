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
        let mut text = summary.render_text();
        let slips = springid::data::unit_slips(&ds);
        for slip in &slips {
            text.push_str(&format!("  unit slip: {}\n", slip.sentence));
        }
        if !slips.is_empty() {
            text.push_str(
                "  fit and investigate stop on unit slips (exit 2) unless given --accept-units\n",
            );
        }
        // A missing rig constant is a note here (calibrate, decay and the
        // sensor tables do without it); the fits stop on it (exit 2).
        let missing: Vec<&str> = super::fit::FIT_RIG_KEYS
            .into_iter()
            .filter(|k| ds.rig.require(&[k]).is_err())
            .collect();
        if !missing.is_empty() {
            text.push_str(&format!(
                "  note: {} lacks {}: fit, investigate and plan need {} and stop without\n",
                ds.root.join("rig.toml").display(),
                missing
                    .iter()
                    .map(|k| format!("[rig] {k}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                if missing.len() == 1 { "it" } else { "them" }
            ));
        }
        text.push_str(&format!(
            "ok: every file of {} loads and validates\n",
            a.dataset.display()
        ));
        super::emit(&text)?;
    }
    Ok(())
}
