use super::fit::{dataset_dir_name, stop_on_unit_slips};
use super::BadInput;
use springid::adequacy::verdict::AdequacyThresholds;
use springid::data::load_dataset;
use springid::investigate::{investigate, InvestigateOptions};
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct InvestigateArgs {
    /// Dataset folder.
    dataset: PathBuf,
    /// Runs held out for validation (comma-separated); default: role = "validate" in the runs' TOML, else the last free run.
    #[arg(long, value_delimiter = ',')]
    validate: Option<Vec<String>>,
    /// Verdict thresholds (TOML; see the report for the rule and its defaults).
    #[arg(long)]
    thresholds: Option<PathBuf>,
    /// Replace earlier results made from different inputs or options.
    #[arg(long)]
    force: bool,
    /// Go on even when a channel looks like the wrong unit (see `check`).
    #[arg(long)]
    accept_units: bool,
    /// Output folder for fits.
    #[arg(long, default_value = "fits")]
    fits_dir: PathBuf,
    /// Output folder for reports.
    #[arg(long, default_value = "reports")]
    reports_dir: PathBuf,
    /// Print investigation.json to stdout (instead of the summary).
    #[arg(long)]
    json: bool,
    /// Fit every relaxation of every step in full (an exhaustive forward
    /// selection) instead of the two that screen best.
    #[arg(long)]
    fit_all_candidates: bool,
    /// Keep the frames before a hand release (by default a run that starts in the
    /// experimenter's hand is fitted from its release; `check` lists such runs).
    #[arg(long)]
    keep_start: bool,
    /// Wall-clock budget [s]: an investigation projected past it from the size
    /// of its data is refused before work (exit 2), saying how long it would
    /// take, and the climb stops (exit 2, nothing written) once it is spent:
    /// the clock is read before every step. Raise it to go on.
    #[arg(long, default_value_t = super::limits::INVESTIGATE_TIME_BUDGET_S)]
    time_budget: f64,
}

/// An investigation whose data would take it far past the time budget is
/// refused before work, saying how long it would take.
fn refuse_long_investigation(
    ds: &springid::data::Dataset,
    budget: &springid::budget::Budget,
) -> anyhow::Result<()> {
    let fullest = springid::model::SpringPendulum::new(&springid::model::Feature::ALL);
    let (samples, variables) = super::fit::fit_size(ds.runs.iter(), &fullest);
    let seconds = springid::budget::investigation_seconds(samples, variables);
    let what =
        format!("the investigation of {samples} samples (fits of up to {variables} variables)");
    budget
        .refuse_projection(&what, 1, seconds, 1)
        .map_err(|o| super::limits::over_budget(&o))
}

/// The list of files the last investigation wrote (its stale ones are removed
/// when a new result replaces it).
pub const MANIFEST: &str = springid::entry::INVESTIGATION_MANIFEST;

fn load_thresholds(path: &Path) -> anyhow::Result<AdequacyThresholds> {
    let text = springid::io::read_regular_text(path)
        .map_err(|e| BadInput(format!("{}: cannot read: {e}", path.display())))?;
    AdequacyThresholds::from_toml_str(&text)
        .map_err(|e| BadInput(format!("{}: {e}", path.display())).into())
}

pub fn run(a: &InvestigateArgs) -> anyhow::Result<()> {
    let name = dataset_dir_name(&a.dataset);
    let fits = a.fits_dir.join(&name);
    // An earlier run killed while committing is completed first.
    if fits.is_dir() {
        springid::staged::recover(&fits)?;
    }
    super::progress::step("loading the dataset");
    let mut ds = load_dataset(&a.dataset)?;
    super::fit::require_rig_keys(&ds, &super::fit::FIT_RIG_KEYS, "investigate")?;
    stop_on_unit_slips(&ds, a.accept_units)?;
    ds.exclude_hand_starts(a.keep_start);
    super::fit::refuse_uninformative(
        &ds,
        &ds.runs.iter().map(|r| r.name.clone()).collect::<Vec<_>>(),
    )?;
    let budget = super::limits::time_budget(a.time_budget)?;
    refuse_long_investigation(&ds, &budget)?;
    if let Some(v) = &a.validate {
        springid::investigate::check_validation_runs(&ds, v)
            .map_err(|e| BadInput(e.to_string()))?;
    }
    let mut opts = InvestigateOptions {
        validate: a.validate.clone(),
        ..InvestigateOptions::default()
    };
    if a.fit_all_candidates {
        opts.fit_best_candidates = None;
    }
    if let Some(p) = &a.thresholds {
        opts.thresholds = load_thresholds(p)?;
    }
    let mut options = springid::entry::investigation_options(
        a.validate.as_deref(),
        a.thresholds.as_ref().map(|_| &opts.thresholds),
    );
    if a.fit_all_candidates {
        options.push(("fit_all_candidates", "true".into()));
    }
    if a.keep_start {
        options.push(("keep_start", "true".into()));
    }
    let reports = a.reports_dir.join(&name);
    let made_from = super::outputs::fingerprint("investigate", &options, &ds.input_sha256);
    super::outputs::refuse_before_work(&fits.join("investigation.json"), &made_from, a.force)?;
    opts.progress = Some(super::progress::step);
    opts.budget = Some(budget);
    // The error's type says whose fault it is: bad input (exit 2), or valid
    // input without a trustworthy result (exit 1).
    let inv = investigate(&ds, &opts).map_err(|e| match e.kind() {
        springid::investigate::ErrorKind::BadInput => BadInput(e.to_string()).into(),
        springid::investigate::ErrorKind::NoResult => anyhow::anyhow!(e),
    })?;
    super::progress::step("resonance of the chosen model, report and figures");
    let output = springid::entry::investigation_output(&ds, &inv, &fits, &reports, &made_from)?;
    if let Some(why) = &output.resonance_left_out {
        eprintln!("resonance section left out: {why}");
    }
    let files = &output.files;
    super::progress::step(&format!("writing {} files", files.len()));
    springid::staged::commit_dirs(files, a.force, &[fits.clone(), reports.clone()], MANIFEST)?;
    if a.json {
        super::emit(&output.investigation_json)?;
    } else {
        super::emit(&output.summary_text)?;
    }
    eprintln!(
        "wrote {} files under {} and {}; open {}",
        files.len(),
        fits.display(),
        reports.display(),
        reports.join("index.html").display()
    );
    if let Some(step) = inv
        .chosen
        .as_ref()
        .and_then(|c| inv.steps.iter().find(|s| &s.spec.label() == c))
    {
        // After a split in time the reported numbers are the whole recording's fit.
        if let Some(f) = inv.final_fit.as_ref().filter(|f| !f.fit.converged) {
            anyhow::bail!(
                "the refit of {} on the whole recording did not converge ({}): its values are not estimates",
                f.model,
                f.fit.termination
            );
        }
        if !step.fit.converged {
            anyhow::bail!(
                "the chosen model {} did not converge ({}): its values are not estimates",
                step.spec.label(),
                step.fit.termination
            );
        }
    }
    // Written, but not a result to trust: the exit code says so too.
    match inv.chosen_step() {
        None => anyhow::bail!(
            "no model of the hierarchy is adequate (results written; see the conclusion)"
        ),
        Some(s)
            if !s.objections.is_empty()
                || inv
                    .final_fit
                    .as_ref()
                    .is_some_and(|f| !f.objections.is_empty()) =>
        {
            anyhow::bail!(
            "the adequate model {} has estimates in question (results written; see the conclusion)",
            s.spec.label()
            )
        }
        Some(_) => Ok(()),
    }
}
