use super::BadInput;
use springid::data::load_dataset;
use springid::estimate::{Document, DocumentKind};
use springid::fit::bootstrap::{bootstrap, BootstrapOptions};
use springid::fit::dynamic::DynamicOptions;
use springid::fit::identify::{prepare, solve, summarise, IdentifyRequest};
use springid::fit::RobustLoss;
use springid::model::params::parse_assignments;
use springid::model::SpringPendulum;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// Dataset folder.
    dataset: PathBuf,
    /// Model: design, truth, or design+<switch>+...
    #[arg(long, default_value = "truth")]
    model: String,
    /// Runs to fit jointly (comma-separated); default: the estimation runs.
    #[arg(long, value_delimiter = ',')]
    runs: Vec<String>,
    /// Parameters to fit (comma-separated); default: every non-rig parameter of the model.
    #[arg(long, value_delimiter = ',')]
    free: Option<Vec<String>>,
    /// Hold parameters at values, e.g. tau_c=0.003 (also frees nothing else).
    #[arg(long, default_value = "")]
    fix: String,
    /// Starting values, e.g. k=150,Ft=4 (fitted from there).
    #[arg(long, default_value = "")]
    start: String,
    /// Fit a constant sensor offset per run and channel.
    #[arg(long)]
    offsets: bool,
    /// Priors as name=mean+-sd, e.g. k=172.8+-0.3 (e.g. from `springid calibrate`).
    #[arg(long, value_delimiter = ',')]
    prior: Vec<String>,
    /// Noise per channel, e.g. stretch_m=3e-4,angle_rad=2e-3 (default: estimated from the data).
    #[arg(long, default_value = "")]
    noise: String,
    /// Robust loss against drop-outs: huber or cauchy, optionally with a scale in sigma units (huber:3).
    #[arg(long)]
    robust: Option<String>,
    /// Estimate the sensor latency of these channels (e.g. stretch_m), shared by all runs.
    #[arg(long, value_delimiter = ',')]
    latency: Vec<String>,
    /// Bootstrap replicates for percentile intervals.
    #[arg(long, default_value_t = 0)]
    bootstrap: usize,
    /// Seed of the bootstrap.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Fit the whole record at once (no horizon continuation).
    #[arg(long)]
    no_continuation: bool,
    /// Print the JSON to stdout.
    #[arg(long)]
    json: bool,
    /// Replace an existing result from different inputs.
    #[arg(long)]
    force: bool,
    /// Skip the profile-likelihood intervals (they cost a few fit times).
    #[arg(long)]
    no_profile: bool,
    /// Fit even when a channel looks like the wrong unit (see `check`).
    #[arg(long)]
    accept_units: bool,
    /// Output folder for fits (default: fits/ beside the working directory).
    #[arg(long, default_value = "fits")]
    fits_dir: PathBuf,
}

/// `huber`, `huber:2.5`, `cauchy`, `cauchy:3`.
pub fn parse_loss(text: Option<&str>) -> anyhow::Result<RobustLoss> {
    let Some(text) = text else {
        return Ok(RobustLoss::Squared);
    };
    let (kind, scale) = match text.split_once(':') {
        Some((k, s)) => (
            k,
            s.parse::<f64>()
                .map_err(|_| BadInput(format!("--robust scale '{s}' is not a number")))?,
        ),
        None => (text, 3.0),
    };
    match kind {
        "huber" => Ok(RobustLoss::Huber { scale }),
        "cauchy" => Ok(RobustLoss::Cauchy { scale }),
        _ => Err(BadInput(format!("--robust '{kind}': expected huber or cauchy")).into()),
    }
}

pub fn parse_priors(items: &[String]) -> anyhow::Result<Vec<(String, f64, f64)>> {
    items
        .iter()
        .map(|item| {
            let bad = || BadInput(format!("--prior '{item}': expected name=mean+-sd"));
            let (name, rest) = item.split_once('=').ok_or_else(bad)?;
            let (mean, sd) = rest.split_once("+-").ok_or_else(bad)?;
            let mean: f64 = mean.trim().parse().map_err(|_| bad())?;
            let sd: f64 = sd.trim().parse().map_err(|_| bad())?;
            if !(sd > 0.0 && sd.is_finite() && mean.is_finite()) {
                return Err(bad().into());
            }
            Ok((name.trim().to_string(), mean, sd))
        })
        .collect()
}

/// Folder name of a dataset, for fits/<dataset>/ and reports/<dataset>/.
pub fn dataset_dir_name(path: &Path) -> String {
    path.canonicalize()
        .ok()
        .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "dataset".into())
}

/// The options that shape a fit's result (not output flags), in a fixed order.
fn result_options(a: &FitArgs) -> Vec<(&'static str, String)> {
    vec![
        ("model", a.model.clone()),
        ("runs", a.runs.join(",")),
        (
            "free",
            a.free.as_ref().map(|f| f.join(",")).unwrap_or_default(),
        ),
        ("fix", a.fix.clone()),
        ("start", a.start.clone()),
        ("offsets", a.offsets.to_string()),
        ("prior", a.prior.join(",")),
        ("noise", a.noise.clone()),
        ("robust", a.robust.clone().unwrap_or_default()),
        ("latency", a.latency.join(",")),
        ("bootstrap", a.bootstrap.to_string()),
        ("seed", a.seed.to_string()),
        ("no_continuation", a.no_continuation.to_string()),
        ("no_profile", a.no_profile.to_string()),
        ("accept_units", a.accept_units.to_string()),
    ]
}

/// Unit slips stop `fit` and `investigate` (exit 2) unless accepted.
pub fn stop_on_unit_slips(ds: &springid::data::Dataset, accept: bool) -> anyhow::Result<()> {
    let slips = springid::data::unit_slips(ds);
    if slips.is_empty() {
        return Ok(());
    }
    if accept {
        for s in &slips {
            eprintln!("warning (accepted with --accept-units): {}", s.sentence);
        }
        return Ok(());
    }
    Err(BadInput(springid::data::unit_slip_message(&slips)).into())
}

pub fn run(a: &FitArgs) -> anyhow::Result<()> {
    let ds = load_dataset(&a.dataset)?;
    // Named by what made it (model and an options tag), so a fit with other
    // options never collides with another fit or with `investigate`'s files;
    // a refusal to replace it is decided here, before the work.
    let options = result_options(a);
    let made_from = super::outputs::fingerprint("fit", &options, &ds.input_sha256);
    let path = a.fits_dir.join(dataset_dir_name(&a.dataset)).join(format!(
        "fit-{}-{}.json",
        a.model.replace('+', "_"),
        super::outputs::options_tag(&options)
    ));
    super::outputs::refuse_before_work(&path, &made_from, a.force)?;
    stop_on_unit_slips(&ds, a.accept_units)?;
    let model = SpringPendulum::from_name(&a.model)?;
    let fixed = parse_assignments(&a.fix)?;
    let mut values = parse_assignments(&a.start)?;
    values.extend(fixed.iter().cloned());
    let free = match &a.free {
        Some(f) => Some(f.clone()),
        None if !fixed.is_empty() => Some(
            springid::model::Model::parameters(&model)
                .iter()
                .filter(|s| !s.rig_constant && !fixed.iter().any(|(n, _)| n == s.name))
                .map(|s| s.name.to_string())
                .collect(),
        ),
        None => None,
    };
    let mut options = DynamicOptions::default();
    if a.no_continuation {
        options.first_window_s = None;
    }
    let req = IdentifyRequest {
        model,
        runs: a.runs.clone(),
        free,
        values,
        offsets: a.offsets,
        priors: parse_priors(&a.prior)?,
        noise: parse_assignments(&a.noise)?
            .into_iter()
            .collect::<BTreeMap<_, _>>(),
        loss: parse_loss(a.robust.as_deref())?,
        latency: a
            .latency
            .iter()
            .map(|c| springid::fit::dynamic::Latency {
                channel: c.clone(),
                seconds: 0.0,
                free: true,
            })
            .collect(),
        options,
    };
    let prepared = prepare(&ds, &req)?;
    let pre = springid::fit::prefit::prefit(&req.model, &prepared.setup, &req.options.tol);
    if !pre.identifiable() {
        if a.json {
            super::emit(&(serde_json::to_string_pretty(&pre)? + "\n"))?;
        }
        anyhow::bail!(
            "{}",
            pre.sentences
                .first()
                .map_or("not identifiable from these data", |s| s.as_str())
        );
    }
    for s in &pre.sentences {
        eprintln!("before fitting: {s}");
    }
    let started = std::time::Instant::now();
    let fit = solve(&req.model, &prepared, &req)?;
    let fit_seconds = started.elapsed().as_secs_f64();
    let mut summary = summarise(&ds, &req, &prepared, &fit);
    summary.warnings.extend(
        pre.sentences
            .iter()
            .map(|s| format!("before fitting: {s}.")),
    );
    summary.prefit = Some(pre);
    if !a.no_profile {
        let started = std::time::Instant::now();
        let mut options = req.options.clone();
        options.lm.loss = req.loss;
        if let Some(p) = springid::fit::profile::profile_all(&req.model, &fit, &options) {
            let seconds = started.elapsed().as_secs_f64();
            eprintln!(
                "profiles of {} parameters: {} refits, {} simulations, {seconds:.1} s against {fit_seconds:.1} s for the fit ({:.1} fit times)",
                p.profiles.len(),
                p.refits,
                p.evaluations,
                seconds / fit_seconds.max(1e-9)
            );
            summary.attach_profiles(p);
        }
    }
    if a.bootstrap > 0 {
        let boot = BootstrapOptions {
            replicates: a.bootstrap,
            seed: a.seed,
            block: 50,
        };
        summary.bootstrap = Some(
            bootstrap(&req.model, &prepared.setup, &fit, &req.options, &boot)
                .map_err(|e| anyhow::anyhow!("bootstrap: {}", e.reason))?,
        );
        summary.refresh_interval_warnings();
        summary.provenance.options.insert(
            "bootstrap".into(),
            format!("{} replicates, seed {}", a.bootstrap, a.seed),
        );
    }
    let converged = summary.converged;
    let doc = Document::new(DocumentKind::Fit, &summary).made_from(&made_from);
    let json = doc.to_json()?;
    springid::io::write_output(&path, json.as_bytes(), a.force)?;
    if a.json {
        super::emit(&json)?;
    } else {
        super::emit(&springid::report::fit_text::fit_table(&summary))?;
    }
    super::outputs::print_written(&[&path]);
    if !converged {
        return Err(super::NoTrustworthyResult(format!(
            "the fit did not converge ({}); the result written is not trustworthy",
            summary.termination
        ))
        .into());
    }
    Ok(())
}
