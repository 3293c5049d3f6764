use super::BadInput;
use springid::investigate::InvestigateOptions;
use springid::study::verdict_check::verdict_check;
use std::path::PathBuf;

/// Most noise realisations one `verdict-check` runs.
const MAX_REALISATIONS: u64 = 1000;

#[derive(Debug, clap::Args)]
pub struct VerdictCheckArgs {
    /// Synthetic recipe, e.g. datasets/craig-2017/recipe.toml.
    recipe: PathBuf,
    /// Noise realisations.
    #[arg(long, default_value_t = 20)]
    n: usize,
    /// First seed (realisation i uses seed + i).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Measure instead how often the 95 % profile and Wald intervals of a
    /// single-run truth fit cover the truth (and what the profiles cost).
    #[arg(long)]
    profiles: bool,
    /// With --profiles: the run fitted (default: the recipe's validation run).
    #[arg(long, requires = "profiles")]
    run: Option<String>,
    /// With --profiles: the model fitted (default: the recipe's truth), e.g. truth+spring-cubic.
    #[arg(long, requires = "profiles")]
    model: Option<String>,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
    /// Wall-clock budget of the command [s]: refused up front when the
    /// realisations' estimated cost exceeds it, stopped when it is spent
    /// (exit 2); raise it to go on (a realisation takes about a minute).
    #[arg(long, default_value_t = super::limits::DEFAULT_TIME_BUDGET_S)]
    time_budget: f64,
}

pub fn run(a: &VerdictCheckArgs) -> anyhow::Result<()> {
    // Each realisation fits every model of the hierarchy (about a minute).
    super::limits::count(
        "--n",
        a.n as u64,
        (1, MAX_REALISATIONS),
        "run again with --seed <seed + n> and add up the counts",
    )?;
    let budget = super::limits::time_budget(a.time_budget)?;
    let text = std::fs::read_to_string(&a.recipe)
        .map_err(|e| BadInput(format!("{}: cannot read: {e}", a.recipe.display())))?;
    let recipe =
        springid::synth::parse_recipe(&text, &a.recipe).map_err(|e| BadInput(e.to_string()))?;
    if a.profiles {
        return coverage(a, &recipe, &text);
    }
    let n = a.n;
    // Each realisation's verdicts as they come (true model first, then each
    // effect removed): a long run's partial result survives an interruption.
    let progress = move |k: usize, seed: u64, adequate: &[Option<bool>]| {
        let marks: Vec<&str> = adequate
            .iter()
            .map(|a| match a {
                Some(true) => "adequate",
                Some(false) => "inadequate",
                None => "failed",
            })
            .collect();
        super::progress::keep(&format!(
            "realisation {k} of {n} (seed {seed}): {}",
            marks.join(", ")
        ));
    };
    super::progress::step(&format!(
        "{n} noise realisations, each fitted by every model"
    ));
    let result = verdict_check(
        &recipe,
        &text,
        a.n,
        a.seed,
        &InvestigateOptions::default(),
        Some(&progress),
        Some(&budget),
    )
    .map_err(|e| match e {
        springid::study::verdict_check::VerdictCheckError::OverBudget(o) => {
            super::limits::over_budget(&o)
        }
        e => anyhow::anyhow!("verdict check: {e}"),
    })?;
    if a.json {
        let doc = springid::estimate::Document::new(
            springid::estimate::DocumentKind::VerdictCheck,
            &result,
        );
        super::emit(&doc.to_json()?)
    } else {
        super::emit(&result.render_markdown())
    }
}

fn coverage(
    a: &VerdictCheckArgs,
    recipe: &springid::synth::Recipe,
    text: &str,
) -> anyhow::Result<()> {
    let model = match &a.model {
        Some(label) => Some(
            springid::model::SpringPendulum::from_name(label)
                .map_err(|e| BadInput(format!("--model {label}: {e}")))?,
        ),
        None => None,
    };
    let n = a.n;
    let progress = move |k: usize, seed: u64, covered: Option<&[bool]>| {
        let marks = covered.map_or("fit failed".to_string(), |c| {
            c.iter()
                .map(|x| if *x { "covered" } else { "missed" })
                .collect::<Vec<_>>()
                .join(", ")
        });
        super::progress::keep(&format!("realisation {k} of {n} (seed {seed}): {marks}"));
    };
    let result = springid::study::profile_coverage::profile_coverage(
        recipe,
        text,
        a.run.as_deref(),
        model,
        a.n,
        a.seed,
        Some(&progress),
    )
    .map_err(|e| match e {
        springid::study::profile_coverage::CoverageError::Recipe(m) => {
            anyhow::Error::from(BadInput(format!("{}: {m}", a.recipe.display())))
        }
        other => anyhow::anyhow!("profile coverage: {other}"),
    })?;
    if a.json {
        let doc = springid::estimate::Document::new(
            springid::estimate::DocumentKind::ProfileCoverage,
            &result,
        );
        super::emit(&doc.to_json()?)
    } else {
        super::emit(&result.render_markdown())
    }
}
