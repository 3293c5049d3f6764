use super::fit::{dataset_dir_name, parse_loss, parse_priors};
use super::BadInput;
use springid::data::{load_dataset, Channel};
use springid::fit::dynamic::{DynamicOptions, Latency};
use springid::fit::identify::{prepare, solve, IdentifyRequest};
use springid::model::params::parse_assignments;
use springid::model::{Model, SpringPendulum};
use springid::plan::{self, Criterion, Design, PlanContext, SearchOptions};
use springid::signal::median;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// Dataset folder.
    dataset: PathBuf,
    /// Model: design, truth, or design+<switch>+...
    #[arg(long, default_value = "truth")]
    model: String,
    /// Runs so far (comma-separated); default: the estimation runs.
    #[arg(long, value_delimiter = ',')]
    runs: Vec<String>,
    /// Parameters to estimate (comma-separated); default: every non-rig parameter.
    #[arg(long, value_delimiter = ',')]
    free: Option<Vec<String>>,
    /// Hold parameters at values, e.g. tau_c=0.003.
    #[arg(long, default_value = "")]
    fix: String,
    /// Priors as name=mean+-sd, e.g. k=173.7+-0.24 (e.g. from `springid calibrate`).
    #[arg(long, value_delimiter = ',')]
    prior: Vec<String>,
    /// Noise per channel, e.g. stretch_m=3e-4 (default: estimated from the runs so far).
    #[arg(long, default_value = "")]
    noise: String,
    /// Estimate the sensor latency of these channels (e.g. stretch_m).
    #[arg(long, value_delimiter = ',')]
    latency: Vec<String>,
    /// Fit a constant sensor offset per run and channel.
    #[arg(long)]
    offsets: bool,
    /// Robust loss of the fit to the runs so far (huber, cauchy, none).
    #[arg(long, default_value = "huber")]
    robust: String,
    /// Criterion: d, a or e (ignored with --target).
    #[arg(long, default_value = "d")]
    criterion: String,
    /// Minimise the largest predicted relative half-width of these parameters.
    #[arg(long, value_delimiter = ',')]
    target: Vec<String>,
    /// Grid levels per release axis.
    #[arg(long, default_value_t = 5)]
    grid: usize,
    /// Also search release velocities.
    #[arg(long)]
    velocity: bool,
    /// Record lengths [s] (comma-separated); default: the median of the runs so far.
    #[arg(long, value_delimiter = ',')]
    durations: Vec<f64>,
    /// Sample rates [Hz] (comma-separated); default: the median of the runs so far.
    #[arg(long, value_delimiter = ',')]
    rates: Vec<f64>,
    /// Channel sets to consider, comma-separated, channels joined by '+'
    /// (e.g. stretch_m+angle_rad,angle_rad); default: every non-empty subset recorded so far.
    #[arg(long, value_delimiter = ',')]
    sensors: Vec<String>,
    /// A design of your own to score, e.g. r=0.046,theta=-0.274[,r_dot=0,theta_dot=0,duration=60,rate=100] (repeatable).
    #[arg(long)]
    candidate: Vec<String>,
    /// Proposals to report.
    #[arg(long, default_value_t = 3)]
    top: usize,
    /// Grid points refined by pattern search.
    #[arg(long, default_value_t = 3)]
    refine: usize,
    /// Designs scored per refinement at most.
    #[arg(long, default_value_t = 40)]
    refine_budget: usize,
    /// Monte-Carlo check of the best proposal (and of every --candidate) with this many simulated refits.
    #[arg(long, default_value_t = 0)]
    verify: usize,
    /// Seed of the Monte-Carlo check.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Name stem of the proposed runs' TOML files.
    #[arg(long, default_value = "planned")]
    name: String,
    /// Output folder (plan.json and runs/<name>-<rank>.toml under <out>/<dataset>/).
    #[arg(long, default_value = "plans")]
    out: PathBuf,
    /// Replace existing outputs with different contents.
    #[arg(long)]
    force: bool,
    /// Print the JSON to stdout.
    #[arg(long)]
    json: bool,
    /// Wall-clock budget of the command [s] for its long loops (--verify):
    /// a check projected past it is refused after its first batch, one that
    /// overruns is stopped (exit 2, nothing written); raise it to go on.
    #[arg(long, default_value_t = super::limits::DEFAULT_TIME_BUDGET_S)]
    time_budget: f64,
}

fn parse_candidate(
    text: &str,
    durations: &[f64],
    rates: &[f64],
    channels: &[Channel],
) -> anyhow::Result<Design> {
    let bad = |why: &str| BadInput(format!("--candidate '{text}': {why}"));
    let mut d = Design {
        r0: f64::NAN,
        theta0: f64::NAN,
        r_dot0: 0.0,
        theta_dot0: 0.0,
        duration_s: durations[0],
        rate_hz: rates[0],
        channels: channels.to_vec(),
    };
    for item in text.split(',') {
        let (k, v) = item
            .split_once('=')
            .ok_or_else(|| bad("expected key=value pairs"))?;
        let k = k.trim();
        if k == "channels" {
            d.channels = v
                .split('+')
                .map(|c| c.trim().parse::<Channel>())
                .collect::<Result<_, _>>()
                .map_err(|e| bad(&e.to_string()))?;
            continue;
        }
        let v: f64 = v
            .trim()
            .parse()
            .map_err(|_| bad(&format!("{k}: not a number")))?;
        if !v.is_finite() {
            return Err(bad(&format!("{k}: not finite")).into());
        }
        match k {
            "r" => d.r0 = v,
            "theta" => d.theta0 = v,
            "r_dot" => d.r_dot0 = v,
            "theta_dot" => d.theta_dot0 = v,
            "duration" => {
                super::limits::within(&format!("--candidate {k}"), v, PLAN_DURATION_S, " s", "")?;
                d.duration_s = v;
            }
            "rate" => {
                super::limits::within(&format!("--candidate {k}"), v, PLAN_RATE_HZ, " Hz", "")?;
                d.rate_hz = v;
            }
            _ => {
                return Err(bad(&format!(
                    "unknown key '{k}' (r, theta, r_dot, theta_dot, duration, rate, channels)"
                ))
                .into())
            }
        }
    }
    if d.r0.is_nan() || d.theta0.is_nan() {
        return Err(bad("r and theta are required").into());
    }
    Ok(d)
}

/// Ranges of plan's options (README "Ranges"), checked before anything is read.
fn check_ranges(a: &PlanArgs) -> anyhow::Result<()> {
    use super::limits::{count, within};
    for d in &a.durations {
        within(
            "--durations",
            *d,
            PLAN_DURATION_S,
            " s",
            "split a longer record into runs",
        )?;
    }
    for r in &a.rates {
        within("--rates", *r, PLAN_RATE_HZ, " Hz", "")?;
    }
    count("--grid", a.grid as u64, (1, PLAN_MAX_GRID), "")?;
    let further = "run plan again with another --seed for more";
    count("--verify", a.verify as u64, (0, PLAN_MAX_VERIFY), further)?;
    count("--top", a.top as u64, (1, 100), "")?;
    within(
        "--time-budget",
        a.time_budget,
        super::limits::TIME_BUDGET_S,
        " s",
        "",
    )?;
    count("--refine", a.refine as u64, (0, 100), "")?;
    count("--refine-budget", a.refine_budget as u64, (1, 10_000), "")
}

/// Record lengths plan considers [s].
const PLAN_DURATION_S: (f64, f64) = (0.1, 3600.0);
/// Sample rates plan considers [Hz].
const PLAN_RATE_HZ: (f64, f64) = (1.0, 10_000.0);
/// Most grid levels per release axis.
const PLAN_MAX_GRID: u64 = 50;
/// Most Monte-Carlo refits of `--verify` (each is a whole fit).
const PLAN_MAX_VERIFY: u64 = 1000;
/// Most samples the search may simulate (each design is simulated at 1 kHz
/// or its rate for its feasibility, then once with sensitivities): about
/// half a minute on one core.
const PLAN_MAX_SAMPLES: f64 = 1e8;

/// The samples a search simulates, estimated before it starts; refused above
/// [`PLAN_MAX_SAMPLES`].
fn check_work(o: &SearchOptions) -> anyhow::Result<()> {
    let per_axis = if o.velocity { 3.0 } else { 1.0 };
    let releases = (o.grid as f64).powi(2) * per_axis * per_axis;
    let record: f64 = o
        .durations
        .iter()
        .flat_map(|d| o.rates.iter().map(move |r| d * (r.max(1000.0) + r)))
        .sum();
    let grid = releases * o.channel_sets.len() as f64 * record;
    let longest = o.durations.iter().cloned().fold(0.0, f64::max);
    let fastest = o.rates.iter().cloned().fold(0.0, f64::max);
    let refine = (o.refine_starts * o.refine_budget + o.candidates.len()) as f64
        * longest
        * (fastest.max(1000.0) + fastest);
    let samples = grid + refine;
    if samples > PLAN_MAX_SAMPLES {
        return Err(BadInput(format!(
            "this search would simulate about {samples:.2e} samples (at most {PLAN_MAX_SAMPLES:.0e}): \
             {} channel set(s) x {} release(s) x {} duration(s) x {} rate(s), plus {} refinement design(s); \
             use fewer --grid levels, --durations, --rates or --sensors sets, or a smaller --refine-budget",
            o.channel_sets.len(),
            releases,
            o.durations.len(),
            o.rates.len(),
            o.refine_starts * o.refine_budget
        ))
        .into());
    }
    Ok(())
}

/// The search's criterion, record lengths, sample rates and channel sets:
/// from the options, else from the runs so far.
type Axes = (Criterion, Vec<f64>, Vec<f64>, Vec<Vec<Channel>>);

/// The search's [`Axes`], each checked (names, ranges, noise levels known).
fn search_axes(a: &PlanArgs, ctx: &PlanContext<'_>) -> anyhow::Result<Axes> {
    let criterion = if a.target.is_empty() {
        match a.criterion.to_ascii_lowercase().as_str() {
            "d" => Criterion::D,
            "a" => Criterion::A,
            "e" => Criterion::E,
            other => {
                return Err(BadInput(format!("--criterion '{other}': expected d, a or e")).into())
            }
        }
    } else {
        let ix = a
            .target
            .iter()
            .map(|n| {
                ctx.free_index(n).ok_or_else(|| {
                    BadInput(format!(
                        "--target {n}: not a free parameter (free: {})",
                        ctx.names.join(", ")
                    ))
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Criterion::Target(ix)
    };
    let durations = if a.durations.is_empty() {
        let d: Vec<f64> = ctx
            .base
            .runs
            .iter()
            .map(|r| r.time_s[r.time_s.len() - 1] - r.time_s[0])
            .collect();
        vec![(median(&d) * 10.0).round() / 10.0]
    } else {
        a.durations.clone()
    };
    let rates = if a.rates.is_empty() {
        let r: Vec<f64> = ctx
            .base
            .runs
            .iter()
            .map(|r| (r.time_s.len() - 1) as f64 / (r.time_s[r.time_s.len() - 1] - r.time_s[0]))
            .collect();
        vec![median(&r).round().max(1.0)]
    } else {
        a.rates.clone()
    };
    // The defaults come from the runs so far: within the same ranges.
    for d in &durations {
        super::limits::within("--durations", *d, PLAN_DURATION_S, " s", "")?;
    }
    for r in &rates {
        super::limits::within("--rates", *r, PLAN_RATE_HZ, " Hz", "")?;
    }
    let recorded = ctx.channels();
    let channel_sets: Vec<Vec<Channel>> = if a.sensors.is_empty() {
        let n = recorded.len();
        let mut sets: Vec<Vec<Channel>> = (1..(1usize << n))
            .rev()
            .map(|mask| {
                (0..n)
                    .filter(|i| mask & (1 << i) != 0)
                    .map(|i| recorded[i])
                    .collect()
            })
            .collect();
        sets.sort_by_key(|s| std::cmp::Reverse(s.len()));
        sets
    } else {
        a.sensors
            .iter()
            .map(|s| {
                s.split('+')
                    .map(|c| {
                        c.trim()
                            .parse::<Channel>()
                            .map_err(|e| BadInput(format!("--sensors: {e}")))
                    })
                    .collect::<Result<Vec<_>, _>>()
            })
            .collect::<Result<_, _>>()?
    };
    for set in &channel_sets {
        for c in set {
            if !ctx.noise.contains_key(c) {
                return Err(BadInput(format!(
                    "--sensors {c}: no run so far records it and --noise gives no level (known: {})",
                    recorded.iter().map(|c| c.as_str()).collect::<Vec<_>>().join(", ")
                ))
                .into());
            }
        }
    }
    Ok((criterion, durations, rates, channel_sets))
}

/// The request of the fit to the runs so far, from the options.
fn base_request(a: &PlanArgs, model: &SpringPendulum) -> anyhow::Result<IdentifyRequest> {
    let fixed = parse_assignments(&a.fix)?;
    super::options::check_free_fix(a.free.as_deref(), &fixed)?;
    super::options::check_runs(&a.runs)?;
    let free = match &a.free {
        Some(f) => Some(f.clone()),
        None if !fixed.is_empty() => Some(
            model
                .parameters()
                .iter()
                .filter(|s| !s.rig_constant && !fixed.iter().any(|(n, _)| n == s.name))
                .map(|s| s.name.to_string())
                .collect(),
        ),
        None => None,
    };
    let loss = match a.robust.as_str() {
        "none" => springid::fit::RobustLoss::Squared,
        other => parse_loss(Some(other))?,
    };
    let noise: BTreeMap<Channel, f64> = super::options::parse_noise(&a.noise)?;
    Ok(IdentifyRequest {
        model: model.clone(),
        runs: a.runs.clone(),
        free,
        values: fixed,
        offsets: a.offsets,
        priors: parse_priors(&a.prior)?,
        noise,
        loss,
        latency: a
            .latency
            .iter()
            .map(|c| {
                c.parse::<Channel>()
                    .map_err(|e| anyhow::Error::from(BadInput(format!("--latency: {e}"))))
            })
            .collect::<anyhow::Result<Vec<_>>>()?
            .into_iter()
            .map(|channel| Latency {
                channel,
                seconds: 0.0,
                free: true,
            })
            .collect(),
        options: DynamicOptions::default(),
    })
}

/// The search's options: its axes, the --candidate designs, and the
/// search's size checked.
fn search_options(a: &PlanArgs, ctx: &PlanContext<'_>) -> anyhow::Result<SearchOptions> {
    let (criterion, durations, rates, channel_sets) = search_axes(a, ctx)?;
    let candidates = a
        .candidate
        .iter()
        .map(|c| parse_candidate(c, &durations, &rates, &channel_sets[0]))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let search_options = SearchOptions {
        criterion,
        grid: a.grid,
        velocity: a.velocity,
        durations,
        rates,
        channel_sets,
        refine_starts: a.refine,
        refine_budget: a.refine_budget,
        top: a.top.max(1),
        candidates,
    };
    check_work(&search_options)?;
    Ok(search_options)
}

pub fn run(a: &PlanArgs) -> anyhow::Result<()> {
    check_ranges(a)?;
    let ds = load_dataset(&a.dataset)?;
    let model = SpringPendulum::from_name(&a.model)?;
    let req = base_request(a, &model)?;
    let options = req.options.clone();
    super::fit::require_rig_keys(&ds, &super::fit::FIT_RIG_KEYS, "plan")?;
    // Runs without motion above their noise carry no information to plan
    // from: the same refusal as `fit` (exit 1), not confident percentages.
    let run_names = if req.runs.is_empty() {
        springid::fit::identify::estimation_runs(&ds)
    } else {
        req.runs.clone()
    };
    super::fit::refuse_uninformative(&ds, &run_names)?;
    // An unknown run is bad input (exit 2), listed with the runs there are.
    let prepared = prepare(&ds, &req).map_err(|e| match e {
        springid::fit::identify::IdentifyError::NoSuchRun(..) => {
            anyhow::Error::new(BadInput(e.to_string()))
        }
        other => other.into(),
    })?;
    super::progress::step(&format!("fit of {} to the runs so far", model.name()));
    let fit_started = Instant::now();
    let fit = solve(&req.model, &prepared, &req)?;
    let fit_seconds = fit_started.elapsed().as_secs_f64();
    let started = Instant::now();
    let mut ctx = PlanContext::new(
        &model,
        fit.solved.clone(),
        &prepared.setup.params,
        &req.noise,
        ds.limits,
        options.tol,
    )?;
    ctx.note_base_fit(&fit, req.loss);

    let search_options = search_options(a, &ctx)?;
    let criterion = search_options.criterion.clone();
    // A Monte-Carlo check that cannot end within the budget is refused
    // before the search.
    let budget = super::limits::time_budget(a.time_budget)?;
    let refits = a.verify * (1 + search_options.candidates.len());
    budget
        .refuse_projection(
            &format!("the Monte-Carlo check ({refits} refits)"),
            refits,
            plan::verify::refit_seconds(&ctx, fit_seconds),
            rayon::current_num_threads(),
        )
        .map_err(|o| super::limits::over_budget(&o))?;
    super::progress::step("search of candidate runs");
    let outcome = plan::search(&ctx, &search_options);
    let remedies = plan::remedies(&ctx, &search_options, &outcome);
    let elapsed = started.elapsed().as_secs_f64();
    if outcome.proposals.is_empty() {
        anyhow::bail!(
            "no candidate run stays within the rig's limits (spring taut, sensors in range); widen [limits] or the search"
        );
    }

    // The Monte-Carlo checks run before anything is written, so a check
    // refused or stopped by the time budget leaves no half of a plan.
    let verify = |design: &plan::Design| -> anyhow::Result<plan::verify::Verification> {
        plan::verify::verify(
            &ctx,
            Some(design),
            a.verify,
            a.seed,
            &options,
            Some(&budget),
        )
        .map_err(|e| match e {
            plan::PlanError::OverBudget(o) => super::limits::over_budget(&o),
            e => e.into(),
        })
    };
    let verification = if a.verify > 0 {
        super::progress::step(&format!(
            "Monte-Carlo check of the best proposal ({} refits)",
            a.verify
        ));
        Some(verify(&outcome.proposals[0].design)?)
    } else {
        None
    };
    let mut candidate_checks = vec![];
    for e in &outcome.user {
        candidate_checks.push(if a.verify > 0 && e.outcome.is_ok() {
            super::progress::step("Monte-Carlo check of a --candidate");
            Some(verify(&e.design)?)
        } else {
            None
        });
    }
    let dir = a.out.join(dataset_dir_name(&a.dataset));
    let run_tomls = write_run_tomls(a, &dir, &ds.name, &ctx, &criterion, &outcome)?;
    let mut report = ctx.report(
        &ds.name,
        &criterion,
        &outcome,
        &remedies,
        &run_tomls,
        verification,
        elapsed,
    );
    for (c, v) in report.candidates.iter_mut().zip(candidate_checks) {
        c.verification = v;
    }
    let mut stored = report.clone();
    stored.search.elapsed_s = None;
    let path = dir.join("plan.json");
    springid::io::write_output(
        &path,
        (serde_json::to_string_pretty(&stored)? + "\n").as_bytes(),
        a.force,
    )?;
    let json = serde_json::to_string_pretty(&report)? + "\n";
    if a.json {
        super::emit(&json)?;
    } else {
        super::emit(&plan::report::text(&report))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// Write each proposal's run TOML under `dir`/runs; their paths.
fn write_run_tomls(
    a: &PlanArgs,
    dir: &std::path::Path,
    dataset: &str,
    ctx: &PlanContext<'_>,
    criterion: &Criterion,
    outcome: &plan::SearchOutcome,
) -> anyhow::Result<Vec<Option<String>>> {
    let label = criterion.label(&ctx.names);
    let mut run_tomls = vec![];
    for (i, p) in outcome.proposals.iter().enumerate() {
        let path = dir.join("runs").join(format!("{}-{}.toml", a.name, i + 1));
        let header = format!(
            "Planned by `springid plan` for dataset {} (criterion {label}, proposal {} of {}).\nMade at the current estimates of model {} from runs {}.",
            dataset,
            i + 1,
            outcome.proposals.len(),
            ctx.model.name(),
            ctx.base.runs.iter().map(|r| r.name.as_str()).collect::<Vec<_>>().join(", ")
        );
        let text = plan::run_toml(&p.design, &header);
        springid::io::write_output(&path, text.as_bytes(), a.force)?;
        run_tomls.push(Some(path.display().to_string()));
    }
    Ok(run_tomls)
}
