use super::fit::dataset_dir_name;
use super::BadInput;
use springid::data::{load_dataset, load_run, Dataset, Run, Sensors};
use springid::decay::{render_text, Coordinate};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum ChannelArg {
    Stretch,
    Angle,
}

#[derive(Debug, clap::Args)]
pub struct DecayArgs {
    /// A run CSV, or a dataset run (datasets/<name>/runs/<run>[.csv]).
    run: PathBuf,
    /// Channel to analyse (default: from the run kind, else the one that decays more).
    #[arg(long, value_enum)]
    channel: Option<ChannelArg>,
    /// Print the JSON to stdout.
    #[arg(long)]
    json: bool,
    /// Replace existing results from different inputs.
    #[arg(long)]
    force: bool,
    /// Skip the ODE refinement.
    #[arg(long)]
    no_refine: bool,
    /// Output folder for fits (dataset runs; default fits/).
    #[arg(long)]
    fits_dir: Option<PathBuf>,
    /// Output folder for reports (dataset runs; default reports/).
    #[arg(long)]
    reports_dir: Option<PathBuf>,
    /// Output folder for every result (JSON and figures); for a bare run CSV
    /// the default is the CSV's own folder.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// `x/runs/name` or `x/runs/name.csv` -> the CSV path.
fn csv_path(p: &Path) -> PathBuf {
    if p.extension().is_none() && !p.exists() {
        p.with_extension("csv")
    } else {
        p.to_path_buf()
    }
}

/// The dataset root when the CSV sits in `<root>/runs/` beside a rig.toml.
fn dataset_root(csv: &Path) -> Option<PathBuf> {
    let runs = csv.parent()?;
    if runs.file_name()? != "runs" {
        return None;
    }
    let root = runs.parent()?;
    root.join("rig.toml").is_file().then(|| root.to_path_buf())
}

pub fn run(a: &DecayArgs) -> anyhow::Result<()> {
    let csv = csv_path(&a.run);
    if !csv.is_file() {
        return Err(BadInput(format!("{}: no such run CSV", csv.display())).into());
    }
    let stem = csv
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let (ds, run, dataset, hashes): (Option<Dataset>, Run, String, BTreeMap<String, String>) =
        match dataset_root(&csv) {
            Some(root) => {
                let ds = load_dataset(&root)?;
                let run = ds
                    .runs
                    .iter()
                    .find(|r| r.name == stem)
                    .cloned()
                    .ok_or_else(|| BadInput(format!("{}: run not in dataset", csv.display())))?;
                let hashes = ds.input_sha256.clone();
                (Some(ds), run, dataset_dir_name(&root), hashes)
            }
            None => {
                let (run, warnings) = load_run(&csv, &Sensors::default())?;
                for w in warnings {
                    eprintln!("warning: {w}");
                }
                let bytes = springid::io::read_regular(&csv)?;
                let mut hashes = BTreeMap::new();
                hashes.insert(format!("{stem}.csv"), springid::io::sha256_hex(&bytes));
                (
                    None,
                    run,
                    dataset_dir_name(springid::io::folder_of(&csv)),
                    hashes,
                )
            }
        };
    // Where the results go: beside a bare CSV (or --out); for a dataset run,
    // fits/<dataset>/ and reports/<dataset>/ (or --out, --fits-dir, --reports-dir).
    let (json_dir, fig_dir) = match (&a.out, &ds) {
        (Some(out), _) => (out.clone(), out.clone()),
        (None, Some(_)) => (
            a.fits_dir
                .clone()
                .unwrap_or_else(|| "fits".into())
                .join(&dataset),
            a.reports_dir
                .clone()
                .unwrap_or_else(|| "reports".into())
                .join(&dataset),
        ),
        (None, None) => {
            let beside = springid::io::folder_of(&csv).to_path_buf();
            (
                a.fits_dir.clone().unwrap_or_else(|| beside.clone()),
                a.reports_dir.clone().unwrap_or(beside),
            )
        }
    };
    let path = json_dir.join(format!("decay-{}.json", run.name));
    let options = vec![
        ("channel", format!("{:?}", a.channel)),
        ("no_refine", a.no_refine.to_string()),
    ];
    let made_from = super::outputs::fingerprint("decay", &options, &hashes);
    super::outputs::refuse_before_work(&path, &made_from, a.force)?;
    let channel = a.channel.map(|c| match c {
        ChannelArg::Stretch => Coordinate::Stretch,
        ChannelArg::Angle => Coordinate::Angle,
    });
    super::progress::step(&format!("decay analysis of {}", run.name));
    // The library's one decay call (the Python binding makes the same one);
    // the CLI adds only where the results go and what it prints.
    let springid::entry::DecayOutcome {
        report,
        channel,
        prediction,
    } = springid::entry::decay(ds.as_ref(), &run, channel, !a.no_refine, &dataset, hashes)
        .map_err(|e| match e {
            springid::entry::CallError::Decay(e) => {
                anyhow::Error::from(BadInput(format!("{}: {e}", csv.display())))
            }
            e => anyhow::Error::from(e),
        })?;
    let json = springid::estimate::Document::new(springid::estimate::DocumentKind::Decay, &report)
        .made_from(&made_from)
        .to_json()?;
    let y = match channel {
        Coordinate::Stretch => run.stretch_m.as_deref(),
        Coordinate::Angle => run.angle_rad.as_deref(),
    }
    .expect("analysed channel exists");
    let fig = springid::report::decay_views::decay_figure(
        &report.decay,
        &run.time_s,
        y,
        &dataset,
        prediction.as_deref(),
    );
    super::progress::step("figure and writing");
    let saved = super::stage_figure(&fig, &fig_dir, &format!("decay-{}", run.name))?;
    let anchor = springid::io::folder_of(&path).to_path_buf();
    springid::staged::commit_all(
        &[
            (path.clone(), json.clone().into_bytes()),
            (saved.svg_path.clone(), saved.svg),
            (saved.png_path.clone(), saved.png),
        ],
        a.force,
        &anchor,
        &format!(".springid-manifest-decay-{}.json", run.name),
    )?;
    if a.json {
        super::emit(&json)?;
    } else {
        let mut text = format!("channel: {}\n", report.channel_choice);
        text.push_str(&render_text(&report.decay));
        if let Some(s) = &report.refinement_skipped {
            text.push_str(&format!("\nrefinement: none ({s})\n"));
        }
        super::emit(&text)?;
    }
    super::outputs::print_written(&[&path, &saved.svg_path, &saved.png_path]);
    Ok(())
}
