//! The verdict rule's size and power, measured: noise realisations of a
//! synthetic recipe, each judged with the true model (how often it is
//! adequate: the size) and with each of the recipe's effects removed in turn
//! (how often that model is inadequate: the power), by the held-out test of
//! [`crate::investigate::held_out_verdict`]. Every fit starts from the
//! recipe's truth: this measures the rule, not the fitter's basin.

use crate::data::load_dataset;
use crate::investigate::{held_out_verdict, InvestigateOptions, ModelSpec};
use crate::model::{Feature, Model, SpringPendulum};
use crate::synth::{generate, truth_model, truth_parameters, Recipe};
use rayon::prelude::*;
use serde::Serialize;

/// One row of the table: a model judged over the realisations.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct VerdictRow {
    /// `true model` or `without <effect>`.
    pub model: String,
    /// Model label fitted.
    pub label: String,
    /// Realisations judged as expected (adequate for the true model, inadequate otherwise).
    pub expected: usize,
    /// Realisations judged.
    pub judged: usize,
    /// Realisations whose fit failed (counted as not as expected).
    pub failed: usize,
    /// `expected / judged`.
    pub rate: f64,
    /// One-sided 95 % Clopper-Pearson lower bound of the rate.
    pub rate_lower95: f64,
}

/// The whole measurement.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct VerdictCheck {
    /// Recipe name.
    pub recipe: String,
    /// Realisations (seeds `first_seed..first_seed + n`).
    pub n: usize,
    /// First seed.
    pub first_seed: u64,
    /// The rule's nominal false-rejection rate per channel.
    pub nominal_false_rejection_per_channel: f64,
    /// Size first, then one row per removed effect.
    pub rows: Vec<VerdictRow>,
    /// Wall time [s].
    pub seconds: f64,
}

/// The effects a recipe's truth contains, as (name, relaxation to remove).
pub(crate) fn effects(r: &Recipe) -> Vec<(&'static str, Option<Feature>)> {
    let t = &r.truth;
    let mut e = vec![];
    if r.rig.spring_mass_kg > 0.0 {
        e.push(("spring mass", Some(Feature::SpringMass)));
    }
    if t.c_r_N_s_per_m > 0.0 {
        e.push(("radial damping", Some(Feature::RadialDamping)));
    }
    if t.c_theta_N_m_s_per_rad > 0.0 {
        e.push(("pivot viscous", Some(Feature::PivotViscous)));
    }
    if t.tau_c_N_m > 0.0 {
        e.push(("pivot Coulomb", Some(Feature::PivotCoulomb)));
    }
    if t.k3_N_per_m3 != 0.0 {
        e.push(("spring stiffening", Some(Feature::SpringCubic)));
    }
    if r.sensors
        .as_ref()
        .is_some_and(|s| s.stretch.latency_s > 0.0)
    {
        e.push(("sensor latency", None));
    }
    if t.c_d_N_s2_per_m2 > 0.0 {
        e.push(("air drag", Some(Feature::AirDrag)));
    }
    if t.d_cm_m > 0.0 || t.I_cm_kg_m2 > 0.0 {
        e.push(("extended bob", Some(Feature::ExtendedBob)));
    }
    e
}

/// Lower one-sided 95 % Clopper-Pearson bound of a binomial proportion.
pub fn clopper_pearson_lower95(successes: usize, n: usize) -> f64 {
    use statrs::distribution::{Beta, ContinuousCDF};
    if successes == 0 || n == 0 {
        return 0.0;
    }
    Beta::new(successes as f64, (n - successes + 1) as f64)
        .map(|b| b.inverse_cdf(0.05))
        .unwrap_or(0.0)
}

/// Called after each realisation with (count done, seed, verdict per model:
/// `Some(adequate)` or `None` where the fit failed).
pub type Progress = dyn Fn(usize, u64, &[Option<bool>]) + Sync;

/// Run the check: `n` realisations from seed `first_seed`, in parallel.
pub fn verdict_check(
    recipe: &Recipe,
    recipe_text: &str,
    n: usize,
    first_seed: u64,
    opts: &InvestigateOptions,
    progress: Option<&Progress>,
    budget: Option<&crate::budget::Budget>,
) -> Result<VerdictCheck, VerdictCheckError> {
    let started = std::time::Instant::now();
    let effects = effects(recipe);
    let all: Vec<Feature> = effects.iter().filter_map(|e| e.1).collect();
    let latency = effects.iter().any(|e| e.1.is_none());
    let spec_without = |drop: Option<Option<Feature>>| -> ModelSpec {
        let features: Vec<Feature> = all
            .iter()
            .copied()
            .filter(|f| drop != Some(Some(*f)))
            .collect();
        ModelSpec {
            model: SpringPendulum::new(&features).name(),
            stretch_latency: latency && drop != Some(None),
            held: vec![],
        }
    };
    let mut specs = vec![("true model".to_string(), spec_without(None))];
    for (name, f) in &effects {
        specs.push((format!("without {name}"), spec_without(Some(*f))));
    }
    let names: Vec<String> = truth_model()
        .parameters()
        .iter()
        .map(|s| s.name.to_string())
        .collect();
    let start: Vec<(String, f64)> = names.into_iter().zip(truth_parameters(recipe)).collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let one = |i: usize| {
        let mut r = recipe.clone();
        r.seed = first_seed + i as u64;
        let out = realisation(&r, recipe_text, &specs, &start, opts);
        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        if let (Some(p), Ok(o)) = (progress, &out) {
            p(k, r.seed, o);
        }
        out
    };
    let outcomes: Vec<Result<Vec<Option<bool>>, String>> = match budget {
        Some(b) => {
            let what = format!(
                "{n} noise realisations, each fitted by {} models",
                specs.len()
            );
            let each = estimated_seconds_per_realisation(recipe, specs.len());
            b.refuse_projection(&what, n, each, rayon::current_num_threads())?;
            b.par_map(&what, n, one)?
        }
        None => (0..n).into_par_iter().map(one).collect(),
    };
    let outcomes: Vec<Vec<Option<bool>>> = outcomes
        .into_iter()
        .collect::<Result<_, String>>()
        .map_err(VerdictCheckError::Failed)?;
    let rows = specs
        .iter()
        .enumerate()
        .map(|(k, (model, spec))| {
            let want = k != 0;
            let failed = outcomes.iter().filter(|o| o[k].is_none()).count();
            // Expected: the true model adequate; a model missing an effect inadequate.
            let expected = outcomes
                .iter()
                .filter(|o| o[k].is_some_and(|adequate| adequate != want))
                .count();
            VerdictRow {
                model: model.clone(),
                label: spec.label(),
                expected,
                judged: n,
                failed,
                rate: expected as f64 / n.max(1) as f64,
                rate_lower95: clopper_pearson_lower95(expected, n),
            }
        })
        .collect();
    Ok(VerdictCheck {
        recipe: recipe.name.clone(),
        n,
        first_seed,
        nominal_false_rejection_per_channel: opts.thresholds.nominal_false_rejection(),
        rows,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Why a verdict check gave no table.
#[derive(Debug, thiserror::Error)]
pub enum VerdictCheckError {
    /// A realisation could not be made or fitted.
    #[error("{0}")]
    Failed(String),
    /// The realisations would run, or ran, past the time budget.
    #[error(transparent)]
    OverBudget(#[from] crate::budget::OverBudget),
}

/// Seconds of one model's fit per recorded sample, measured on this
/// project's reference machine (one core of two: craig-2017's recipe, 5 runs
/// of 6001 samples on two channels, about a minute per realisation of 6
/// models); the up-front estimate of a check's cost scales it by the
/// recipe's samples and the models fitted.
const FIT_SECONDS_PER_SAMPLE: f64 = 1.7e-4;

/// The up-front estimate of one realisation's cost [s]: every model fitted
/// to every sample of the recipe's runs.
pub fn estimated_seconds_per_realisation(recipe: &Recipe, models: usize) -> f64 {
    let samples: f64 = recipe
        .runs
        .iter()
        .map(|r| r.duration_s * r.rate_hz * 2.0)
        .sum();
    samples * models as f64 * FIT_SECONDS_PER_SAMPLE
}

/// One realisation: `Some(adequate)` per spec, `None` where the fit failed.
fn realisation(
    r: &Recipe,
    recipe_text: &str,
    specs: &[(String, ModelSpec)],
    start: &[(String, f64)],
    opts: &InvestigateOptions,
) -> Result<Vec<Option<bool>>, String> {
    let generated = generate(r, recipe_text).map_err(|e| e.to_string())?;
    let dir = std::env::temp_dir().join(format!(
        "springid-verdict-check-{}-{}",
        std::process::id(),
        r.seed
    ));
    for f in &generated.files {
        let path = dir.join(&f.path);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| e.to_string())?;
        }
        std::fs::write(&path, &f.contents).map_err(|e| e.to_string())?;
    }
    let ds = load_dataset(&dir).map_err(|e| e.to_string());
    let _ = std::fs::remove_dir_all(&dir);
    let ds = ds?;
    Ok(specs
        .iter()
        .map(|(_, spec)| {
            held_out_verdict(&ds, spec, start, opts)
                .ok()
                .map(|v| v.adequate)
        })
        .collect())
}

impl VerdictCheck {
    /// The table as Markdown.
    pub fn render_markdown(&self) -> String {
        let mut s = format!(
            "Verdict check of `{}`: {} noise realisations (seeds {}..{}), {:.0} s. Nominal false-rejection rate {:.2} % per channel.\n\n\
             | model | judged as expected | rate | 95 % lower bound |\n|---|---|---|---|\n",
            self.recipe,
            self.n,
            self.first_seed,
            self.first_seed + self.n as u64 - 1,
            self.seconds,
            100.0 * self.nominal_false_rejection_per_channel
        );
        for r in &self.rows {
            let what = if r.model == "true model" {
                "true model adequate (size)".to_string()
            } else {
                format!("{} judged inadequate (power)", r.model)
            };
            s.push_str(&format!(
                "| {what} | {}/{}{} | {:.1} % | {:.1} % |\n",
                r.expected,
                r.judged,
                if r.failed > 0 {
                    format!(" ({} fits failed)", r.failed)
                } else {
                    String::new()
                },
                100.0 * r.rate,
                100.0 * r.rate_lower95
            ));
        }
        s
    }
}
