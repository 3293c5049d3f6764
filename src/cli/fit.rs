use super::options;
use super::BadInput;
use springid::data::load_dataset;
use springid::entry::{fit_observed, CallError, FitEvent, FitExtras};
use springid::estimate::{Document, DocumentKind};
use springid::fit::bootstrap::BootstrapOptions;
use springid::fit::dynamic::DynamicOptions;
use springid::fit::identify::{IdentifyError, IdentifyRequest, MARKER};
use springid::fit::RobustLoss;
use springid::model::SpringPendulum;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
#[command(after_help = "\
The pull test: unlike `investigate`, which enters the pull test into every fit as a prior, \
`fit` ignores pull-test.csv unless --prior is given (e.g. --prior k=172.8+-0.3 with the values \
`springid calibrate` prints).

Adequacy: the output ends with the fit's own verdict on the runs it fitted (reduced chi-square \
against the noise, whiteness of the residuals, per run and channel; `adequacy` in the JSON). \
Exit codes: 0 converged and adequate; 1 written but not to be trusted (did not converge, not \
identifiable, or the model does not explain the data; the file says which); 2 bad input.")]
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
    /// Hold these parameters at the values given, e.g. tau_c=0.003; the others are fitted as
    /// without --fix (rig constants stay held at rig.toml's values).
    #[arg(long, default_value = "")]
    fix: String,
    /// Starting values, e.g. k=150,Ft=4 (fitted from there).
    #[arg(long, default_value = "")]
    start: String,
    /// Fit a constant sensor offset per run and channel.
    #[arg(long)]
    offsets: bool,
    /// Priors as name=mean+-sd, e.g. k=172.8+-0.3 (e.g. from `springid calibrate`); the only
    /// way the pull test enters `fit` (investigate uses it as a prior by itself).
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
    /// At most this many Levenberg-Marquardt iterations per stage (default: the fitter's limits);
    /// a fit stopped by it did not converge (exit 1).
    #[arg(long)]
    max_iter: Option<u64>,
    /// Keep the frames before a hand release (by default a run that starts in the
    /// experimenter's hand is fitted from its release; `check` lists such runs).
    #[arg(long)]
    keep_start: bool,
    /// Wall-clock budget of the command [s] for its long loops (--bootstrap):
    /// a loop projected past it is refused after its first batch, one that
    /// overruns is stopped (exit 2, nothing written); raise it to go on.
    #[arg(long, default_value_t = super::limits::DEFAULT_TIME_BUDGET_S)]
    time_budget: f64,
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
    if !(scale > 0.0 && scale.is_finite()) {
        return Err(BadInput(format!(
            "--robust {text}: the scale must be positive and finite (in sigma units, e.g. huber:3)"
        ))
        .into());
    }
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
    .into_iter()
    // Only when given, so fits made without it keep their names.
    .chain(a.max_iter.map(|n| ("max_iter", n.to_string())))
    .chain(a.keep_start.then(|| ("keep_start", "true".to_string())))
    .collect()
}

/// The `[rig]` keys a dynamic fit needs (`fit`, `investigate`, `plan`).
pub const FIT_RIG_KEYS: [&str; 3] = ["mass_kg", "unstretched_length_m", "gravity_m_s2"];

/// What a `[rig]` key holds, for the message that names a missing one.
fn rig_key_meaning(key: &str) -> &'static str {
    match key {
        "mass_kg" => "the bob's mass in kg",
        "spring_mass_kg" => "the spring's own mass in kg",
        "unstretched_length_m" => "the spring's unstretched length in m",
        "gravity_m_s2" => "the local gravity in m/s^2, e.g. 9.81",
        _ => "a rig constant",
    }
}

/// Missing `[rig]` keys that `command` needs stop it (exit 2), naming rig.toml
/// and each key.
pub fn require_rig_keys(
    ds: &springid::data::Dataset,
    keys: &[&str],
    command: &str,
) -> anyhow::Result<()> {
    let missing: Vec<String> = keys
        .iter()
        .filter(|k| ds.rig.require(&[k]).is_err())
        .map(|k| format!("[rig] {k} ({})", rig_key_meaning(k)))
        .collect();
    if missing.is_empty() {
        return Ok(());
    }
    Err(BadInput(format!(
        "{}: {} {}; `springid {command}` needs {}",
        ds.root.join("rig.toml").display(),
        missing.join(", "),
        if missing.len() == 1 {
            "is missing"
        } else {
            "are missing"
        },
        if missing.len() == 1 { "it" } else { "them" }
    ))
    .into())
}

/// The size of a fit of `model` to `runs`, for the up-front time estimates
/// (`springid::budget`): recorded samples, and decision variables (the
/// model's parameters and four initial states a run).
pub fn fit_size<'r>(
    runs: impl Iterator<Item = &'r springid::data::Run>,
    model: &SpringPendulum,
) -> (usize, usize) {
    let (samples, states) = runs.fold((0, 0), |(s, n), r| {
        (s + r.time_s.len() * r.channels().len(), n + 4)
    });
    (
        samples,
        springid::model::Model::parameters(model).len() + states,
    )
}

/// A fit whose size (samples x variables) makes it far longer than the time
/// budget is refused before work, saying how long it would take.
fn refuse_long_fit(
    ds: &springid::data::Dataset,
    runs: &[String],
    req: &IdentifyRequest,
    profiles: bool,
    budget: &springid::budget::Budget,
) -> anyhow::Result<()> {
    let fitted = ds.runs.iter().filter(|r| runs.contains(&r.name));
    let (samples, variables) = fit_size(fitted, &req.model);
    let seconds = springid::budget::fit_seconds(samples, variables, profiles);
    let what = format!(
        "the fit of {samples} samples and about {variables} variables{}",
        if profiles {
            " with its profile intervals (--no-profile skips them)"
        } else {
            ""
        }
    );
    budget
        .refuse_projection(&what, 1, seconds, 1)
        .map_err(|o| super::limits::over_budget(&o))
}

/// Whether the written fit can be trusted: exit 1 when it did not converge,
/// when a prior conflicts with the data, or when the model does not explain
/// the runs it fitted.
fn trusted(document: &springid::entry::FitDocument) -> anyhow::Result<()> {
    let converged = document.summary.converged;
    if !converged {
        return Err(super::NoTrustworthyResult(format!(
            "the fit did not converge ({}); the result written is not trustworthy",
            document.summary.termination
        ))
        .into());
    }
    // A prior the data contradict puts every estimate it pulled in question.
    if let Some(t) = document.summary.prior_tension.iter().find(|t| t.conflicts) {
        return Err(super::NoTrustworthyResult(format!(
            "the prior on {} conflicts with the data ({:.1} standard errors; see prior_tension); \
             the result written is not trustworthy",
            t.parameter,
            t.tension.unwrap_or(f64::NAN)
        ))
        .into());
    }
    // A value on a bound of its range is not an estimate: the data ask for
    // one the model forbids (negative damping) or cannot set it (a short
    // record). Holding it there (--fix) or relaxing the model says which.
    if let Some((name, side)) = document.summary.on_bound.iter().next() {
        return Err(super::NoTrustworthyResult(format!(
            "{name} ended on its {side} bound, so it was not estimated; the result written is not trustworthy (hold it with --fix {name}=<value>, or see `springid investigate`)"
        ))
        .into());
    }
    // A fit of a model that does not explain the data finished without a
    // result to trust (exit 1), as `investigate` without an adequate model.
    if let Some(v) = document.adequacy.as_ref().filter(|v| !v.adequate()) {
        return Err(super::NoTrustworthyResult(format!(
            "{} ({})",
            springid::entry::NOT_ADEQUATE,
            v.reasons
                .first()
                .map(String::as_str)
                .unwrap_or("see [[Adequacy]]")
        ))
        .into());
    }
    Ok(())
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
    match springid::entry::unit_slip_refusal(ds) {
        Some(message) => Err(BadInput(message).into()),
        None => Ok(()),
    }
}

/// Runs that carry no information (no motion above the noise on any channel):
/// when every fitted run is such, no parameter can be identified (exit 1).
pub fn refuse_uninformative(ds: &springid::data::Dataset, runs: &[String]) -> anyhow::Result<()> {
    match springid::entry::no_motion_refusal(ds, runs) {
        Some(message) => anyhow::bail!(message),
        None => Ok(()),
    }
}

pub fn run(a: &FitArgs) -> anyhow::Result<()> {
    // Every option is checked before any work.
    let model = SpringPendulum::from_name(&a.model)?;
    let fixed = options::parse_parameter_values("--fix", &model, &a.fix)?;
    let mut values = options::parse_parameter_values("--start", &model, &a.start)?;
    let started = !values.is_empty();
    if let Some(free) = &a.free {
        options::check_parameter_names("--free", &model, free.iter().map(String::as_str))?;
    }
    options::check_free_fix(a.free.as_deref(), &fixed)?;
    options::check_runs(&a.runs)?;
    let priors = parse_priors(&a.prior)?;
    options::check_parameter_names("--prior", &model, priors.iter().map(|p| p.0.as_str()))?;
    let noise = options::parse_noise(&a.noise)?;
    let latency = options::parse_latency(&a.latency)?;
    let loss = parse_loss(a.robust.as_deref())?;
    options::check_bootstrap(a.bootstrap)?;
    let budget = super::limits::time_budget(a.time_budget)?;
    if a.max_iter == Some(0) {
        return Err(BadInput("--max-iter must be at least 1".into()).into());
    }
    let mut ds = load_dataset(&a.dataset)?;
    // Named by what made it (model and an options tag), so a fit with other
    // options never collides with another fit or with `investigate`'s files;
    // a refusal to replace it is decided here, before the work.
    let options = result_options(a);
    let made_from = super::outputs::fingerprint("fit", &options, &ds.input_sha256);
    // `resonance --model` finds it by this name.
    let path = a.fits_dir.join(dataset_dir_name(&a.dataset)).join(
        springid::resonance::fitfile::fit_file_name(
            &a.model,
            &super::outputs::options_tag(&options),
        ),
    );
    super::outputs::refuse_before_work(&path, &made_from, a.force)?;
    require_rig_keys(&ds, &FIT_RIG_KEYS, "fit")?;
    stop_on_unit_slips(&ds, a.accept_units)?;
    ds.exclude_hand_starts(a.keep_start);
    values.extend(fixed.iter().cloned());
    // --start values are fitted from there (prepare holds every value it is
    // given unless the free list names it).
    let free = match &a.free {
        Some(f) => Some(f.clone()),
        None if !fixed.is_empty() || started => Some(
            springid::model::Model::parameters(&model)
                .iter()
                .filter(|s| !s.rig_constant && !fixed.iter().any(|(n, _)| n == s.name))
                .map(|s| s.name.to_string())
                // The camera's marker offset is fitted from a --start value.
                .chain(
                    values
                        .iter()
                        .any(|(n, _)| n == MARKER && !fixed.iter().any(|(f, _)| f == MARKER))
                        .then(|| MARKER.to_string()),
                )
                .collect(),
        ),
        None => None,
    };
    let mut options = DynamicOptions::default();
    if a.no_continuation {
        options.first_window_s = None;
    }
    if let Some(n) = a.max_iter {
        options.lm.max_iterations = n;
        options.stage_max_iterations = options.stage_max_iterations.min(n);
    }
    let req = IdentifyRequest {
        model,
        runs: a.runs.clone(),
        free,
        values,
        offsets: a.offsets,
        priors,
        noise,
        loss,
        latency: latency
            .into_iter()
            .map(|channel| springid::fit::dynamic::Latency {
                channel,
                seconds: 0.0,
                free: true,
            })
            .collect(),
        options,
    };
    let run_names = if req.runs.is_empty() {
        springid::fit::identify::estimation_runs(&ds)
    } else {
        req.runs.clone()
    };
    refuse_uninformative(&ds, &run_names)?;
    refuse_long_fit(&ds, &run_names, &req, !a.no_profile, &budget)?;
    let boot = (a.bootstrap > 0).then_some(BootstrapOptions {
        replicates: a.bootstrap,
        seed: a.seed,
        block: 50,
        budget: Some(budget),
    });
    let mut extras = FitExtras::default();
    extras.profiles = !a.no_profile;
    // The command line exits 1 on a fit without information, with the
    // pre-fit report on stdout under --json (emitted as it arrives below).
    // The predictions (on by default) make the fit's verdict on its runs.
    extras.refuse_unidentifiable = true;
    // What the library reports while it runs, shown on stderr; a stdout
    // failure while emitting the refused pre-fit report is kept for after.
    let mut emitted: anyhow::Result<()> = Ok(());
    let mut fit_seconds = 0.0;
    let mut observe = |event: FitEvent<'_>| match event {
        FitEvent::Prefit(pre) if pre.identifiable() => {
            for s in &pre.sentences {
                eprintln!("before fitting: {s}");
            }
        }
        FitEvent::Prefit(pre) if a.json => {
            emitted = serde_json::to_string_pretty(pre)
                .map_err(anyhow::Error::from)
                .and_then(|j| super::emit(&(j + "\n")));
        }
        FitEvent::Solving => {
            let runs = run_names.join(", ");
            super::progress::step(&format!("fit of {} to {runs}", a.model));
        }
        FitEvent::Solved { seconds } => fit_seconds = seconds,
        FitEvent::Profiling => super::progress::step("profile-likelihood intervals"),
        FitEvent::Profiled {
            profiles,
            refits,
            evaluations,
            seconds,
        } => {
            let ratio = seconds / fit_seconds.max(1e-9);
            eprintln!(
                "profiles of {profiles} parameters: {refits} refits, {evaluations} simulations, \
                 {seconds:.1} s against {fit_seconds:.1} s for the fit ({ratio:.1} fit times)"
            );
        }
        FitEvent::Bootstrapping { replicates } => {
            super::progress::step(&format!("bootstrap: {replicates} replicates"))
        }
        // A refused pre-fit report without --json: the error says it all.
        _ => {}
    };
    let outcome = fit_observed(&ds, &req, boot.as_ref(), &extras, &mut observe);
    emitted?;
    let (summary, outcome_adequacy) = match outcome {
        Ok(o) => (o.summary, o.adequacy),
        // An unknown run is bad input (exit 2), listed with the runs there are.
        Err(CallError::Identify(e @ IdentifyError::NoSuchRun(..))) => {
            return Err(BadInput(e.to_string()).into())
        }
        // Unwrapped so the error chain (and with it the exit code) is the
        // library error's own, as before.
        Err(CallError::Identify(e)) => return Err(e.into()),
        Err(CallError::NotIdentifiable(why)) => anyhow::bail!("{why}"),
        Err(CallError::OverBudget(o)) => return Err(super::limits::over_budget(&o)),
        Err(e) => return Err(e.into()),
    };
    let document = springid::entry::FitDocument {
        summary,
        adequacy: outcome_adequacy,
    };
    let doc = Document::new(DocumentKind::Fit, &document).made_from(&made_from);
    let json = doc.to_json()?;
    springid::io::write_output(&path, json.as_bytes(), a.force)?;
    if a.json {
        super::emit(&json)?;
    } else {
        let mut text = springid::report::fit_text::fit_table(&document.summary);
        if let Some(v) = &document.adequacy {
            text.push_str(&springid::entry::adequacy_text(v));
        }
        super::emit(&text)?;
    }
    super::outputs::print_written(&[&path]);
    trusted(&document)
}
