//! `springid bench`: timings measured on this machine, printed as JSON, and the
//! synthetic runs and multi-start study behind them (the tests reuse both).
//!
//! Medians over repeated runs (machines are shared and noisy); every time is
//! given beside the work it did and, where the brief sets a bar, the ratio it
//! is measured against. The synthetic runs are made here: the truth model of
//! MODEL.md at [`BENCH_TRUTH`], sampled at 100 Hz, plus seeded white Gaussian
//! noise ([`STRETCH_NOISE_M`], [`ANGLE_NOISE_RAD`]); nothing unmodelled, so the
//! truth is the global optimum up to the noise.

use crate::data::Channel;
use crate::fit::bootstrap::{bootstrap, BootstrapOptions};
use crate::fit::dynamic::{
    fit_dynamic, ChannelData, DynamicFit, DynamicOptions, FitSetup, Observation, RunData,
};
use crate::fit::identify::start_value_and_rate;
use crate::model::SpringPendulum;
use crate::signal::median;
use crate::sim::{simulate, IntegrationError, Tolerances};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

pub mod hinge;
pub mod investigate;
mod render;
mod simulation;
pub use simulation::{simulation_benchmarks, SimBench};

/// Truth-model parameters of the benchmark runs, in the truth model's order
/// `k [N/m], Ft [N], c_r [N s/m], c_theta [N m s/rad], tau_c [N m], m [kg],
/// m_s [kg], l [m], g [m/s^2]` (the craig-2017 truth without its cubic term).
pub const BENCH_TRUTH: [f64; 9] = [171.4, 5.83, 0.138, 0.010, 0.003, 1.815, 0.1445, 0.333, 9.81];

/// Physical parameters the benchmark fits (indices into [`BENCH_TRUTH`]).
pub const BENCH_FREE: [usize; 5] = [0, 1, 2, 3, 4];

/// Releases from rest of the benchmark runs: `(theta0 [rad], r0 [m])`, the
/// documents' two starts first.
pub const BENCH_RELEASES: [(f64, f64); 4] =
    [(0.021, 0.115), (-0.274, 0.046), (0.15, 0.09), (0.3, 0.074)];

/// Standard deviation of the stretch noise of the synthetic runs [m].
pub const STRETCH_NOISE_M: f64 = 3e-4;

/// Standard deviation of the angle noise of the synthetic runs [rad].
pub const ANGLE_NOISE_RAD: f64 = 2e-3;

/// Median wall time [s] of `repeats` calls of `f`, and the last result.
pub fn median_time<T>(repeats: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut times = vec![];
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let t0 = Instant::now();
        last = Some(f());
        times.push(t0.elapsed().as_secs_f64());
    }
    (median(&times), last.expect("at least one run"))
}

/// A synthetic run of the truth model at `params` released from rest at
/// `theta0` [rad], `r0` [m], sampled at `rate_hz` for `duration_s`, with seeded
/// white Gaussian noise of [`STRETCH_NOISE_M`] and [`ANGLE_NOISE_RAD`]. The data
/// are simulated at rtol 1e-11 (integration error far below the noise); the
/// run's initial state starts from the data, as a real fit's would.
pub fn synthetic_run(
    name: &str,
    params: &[f64],
    release: (f64, f64),
    duration_s: f64,
    rate_hz: f64,
    seed: u64,
) -> Result<RunData, IntegrationError> {
    let model = SpringPendulum::truth();
    let n = (duration_s * rate_hz).round() as usize;
    let times: Vec<f64> = (0..=n).map(|i| i as f64 / rate_hz).collect();
    let tol = Tolerances {
        rtol: 1e-11,
        atol: 1e-13,
        ..Tolerances::default()
    };
    let x0 = [release.1, release.0, 0.0, 0.0];
    let traj = simulate(&model, params, &x0, 0.0, &times, &tol, None)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut noisy = |state: usize, sd: f64| -> Vec<f64> {
        let normal = Normal::new(0.0, sd).expect("positive noise level");
        (0..times.len())
            .map(|k| traj.state(k, state) + normal.sample(&mut rng))
            .collect()
    };
    let stretch = noisy(0, STRETCH_NOISE_M);
    let angle = noisy(1, ANGLE_NOISE_RAD);
    let (r, r_dot) = start_value_and_rate(&times, &stretch);
    let (theta, theta_dot) = start_value_and_rate(&times, &angle);
    Ok(RunData {
        name: name.to_string(),
        time_s: times,
        channels: vec![
            ChannelData {
                name: Channel::Stretch,
                observes: Observation::State(0),
                values: stretch,
                sigma: STRETCH_NOISE_M,
            },
            ChannelData {
                name: Channel::Angle,
                observes: Observation::State(1),
                values: angle,
                sigma: ANGLE_NOISE_RAD,
            },
        ],
        initial: vec![r, theta, r_dot, theta_dot],
        initial_free: vec![true; 4],
        offsets: vec![0.0, 0.0],
        bob: None,
        scale: None,
    })
}

/// The benchmark's runs: one per release of [`BENCH_RELEASES`] (the first `n`),
/// 60 s at 100 Hz, noise stream `seed + i` for run `i`.
pub fn bench_runs(n: usize, seed: u64) -> Result<Vec<RunData>, IntegrationError> {
    BENCH_RELEASES
        .iter()
        .take(n)
        .enumerate()
        .map(|(i, &rel)| {
            synthetic_run(
                &format!("run-{}", i + 1),
                &BENCH_TRUTH,
                rel,
                60.0,
                100.0,
                seed + i as u64,
            )
        })
        .collect()
}

/// A truth-model setup over `runs` with the five physical parameters free,
/// starting from `params` (rig constants taken from it too).
pub fn truth_setup(params: &[f64], runs: Vec<RunData>) -> FitSetup {
    FitSetup {
        params: params.to_vec(),
        free: BENCH_FREE.to_vec(),
        runs,
        offsets: false,
        priors: vec![],
        latency: vec![],
        marker: None,
        limits: vec![],
        bobs: None,
    }
}

/// The physics-based start `identify::prepare` uses, from the first run's
/// stretch: k = M omega_r^2 from the bounce frequency, Ft = mu g - k median(r),
/// light damping (60 s time constants); rig constants from [`BENCH_TRUTH`].
pub fn physics_start(runs: &[RunData]) -> Vec<f64> {
    let p = BENCH_TRUTH;
    let (m, ms, l, g) = (p[5], p[6], p[7], p[8]);
    let big_m = m + ms / 3.0;
    let mu = m + ms / 2.0;
    let run = &runs[0];
    let f = crate::signal::dominant_frequency_hz(&run.time_s, &run.channels[0].values, (0.3, 10.0))
        .unwrap_or(1.5);
    let k = big_m * (std::f64::consts::TAU * f).powi(2);
    let r_med = median(&run.channels[0].values);
    let ft = (mu * g - k * r_med).max(0.0);
    vec![
        k,
        ft,
        2.0 * big_m / 60.0,
        2.0 * big_m * (l + 0.07).powi(2) / 60.0,
        1e-4 * mu * g * (l + 0.07),
        m,
        ms,
        l,
        g,
    ]
}

/// Options of the fit benchmarks.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// Repeats behind each simulation median.
    pub repeats: usize,
    /// Repeats behind each fit median.
    pub fit_repeats: usize,
    /// Bootstrap replicates (0: skip).
    pub bootstrap: usize,
    /// Random starts of the multi-start study (0: skip).
    pub multistart: usize,
    /// Seed of the noise and of the random starts.
    pub seed: u64,
    /// Called with a short description as each benchmark starts (progress).
    pub progress: Option<fn(&str)>,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            repeats: 21,
            fit_repeats: 5,
            bootstrap: 200,
            multistart: 0,
            seed: 2017,
            progress: None,
        }
    }
}

/// The joint fit's ratio to the single-run fit, split into the code's part and
/// the machine's: `ratio on 2 threads = work_ratio / parallel_speedup`.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct JointScaling {
    /// Median of the joint fit's time on 1 thread [ms].
    pub joint_one_thread_ms: f64,
    /// Joint fit on 1 thread over the single-run fit on 1 thread (paired median):
    /// the work of fitting 4 runs together, in single fits (4 would be no saving
    /// or loss from fitting them jointly).
    pub work_ratio: f64,
    /// Joint fit on 1 thread over the joint fit on 2 threads (paired median):
    /// what the second thread gives (2 at best).
    pub parallel_speedup: f64,
}

/// A timed fit.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct FitBench {
    /// What was fitted.
    pub case: String,
    /// Threads of the rayon pool it ran in.
    pub threads: usize,
    /// Median wall time of the fit [ms].
    pub median_ms: f64,
    /// Repeats behind the median.
    pub repeats: usize,
    /// What the time is measured against (a plain simulation or the single-run fit).
    pub reference: String,
    /// The reference time [ms].
    pub reference_ms: f64,
    /// Median over the repeats of the fit's time over its reference's, both
    /// timed within the same repeat.
    pub ratio: f64,
    /// The bar of issue 5 on `ratio` (or on seconds, see `bar_on`).
    pub bar: f64,
    /// Which figure the bar is on.
    pub bar_on: BarOn,
    /// Whether the bar is met.
    pub meets_bar: bool,
    /// Solver iterations over all stages.
    pub iterations: u64,
    /// Simulations over all stages.
    pub evaluations: usize,
    /// Failed evaluations (rejected steps).
    pub failed_evaluations: usize,
    /// Reduced chi-square of the final stage.
    pub reduced_chi_square: f64,
    /// Whether the final stage converged (a row over noise realisations:
    /// every realisation's).
    pub converged: bool,
    /// When the row times one fit per noise realisation (the median then is
    /// over realisations, not over repeats of one deterministic fit): each
    /// realisation's time and outcome.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub realisations: Option<Vec<RealisationFit>>,
}

/// One noise realisation's fit in a [`FitBench`] row.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct RealisationFit {
    /// Seed of the realisation's noise.
    pub seed: u64,
    /// Wall time of its fit [ms].
    pub ms: f64,
    /// Solver iterations over all stages.
    pub iterations: u64,
    /// Whether its final stage converged.
    pub converged: bool,
    /// Why its final stage stopped.
    pub termination: String,
}

/// A timed bootstrap.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct BootstrapBench {
    /// What was bootstrapped.
    pub case: String,
    /// Threads of the rayon pool.
    pub threads: usize,
    /// Replicates.
    pub replicates: usize,
    /// Replicates whose refit converged.
    pub converged: usize,
    /// Wall time [s].
    pub seconds: f64,
    /// Bar of issue 5 [s].
    pub bar_s: f64,
    /// Whether the bar is met.
    pub meets_bar: bool,
    /// Time per replicate as a multiple of the single-run fit time (1 thread).
    pub per_replicate_over_single_fit: f64,
}

/// The multi-start study's rule for "reached the global optimum".
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
pub struct OptimumRule {
    /// Final cost within this relative tolerance of the best cost found
    /// (over every start and the fit from the truth).
    pub relative_cost_tol: f64,
    /// Every free physical parameter within this many standard errors (of the
    /// fit from the truth) of that fit's value.
    pub parameter_tol_se: f64,
}

impl Default for OptimumRule {
    fn default() -> Self {
        Self {
            relative_cost_tol: 1e-6,
            parameter_tol_se: 0.01,
        }
    }
}

/// One start of the multi-start study.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct StartOutcome {
    /// Start values of the free physical parameters.
    pub start: Vec<f64>,
    /// Final values of the free physical parameters.
    pub end: Vec<f64>,
    /// Final cost `chi_square / 2`.
    pub cost: f64,
    /// Largest distance of a free parameter from the reference fit [standard errors].
    pub max_se_distance: f64,
    /// Whether it reached the global optimum (see [`OptimumRule`]).
    pub reached: bool,
    /// Wall time of the fit [s].
    pub seconds: f64,
    /// Failed evaluations (rejected steps) during the fit.
    pub failed_evaluations: usize,
    /// Why the final stage stopped; `None` when an error stopped the fit.
    pub termination: Option<crate::fit::Termination>,
    /// The error that stopped the fit, if one did.
    pub error: Option<String>,
}

impl StartOutcome {
    /// Why the fit from this start ended, in words.
    pub fn ending(&self) -> &str {
        match (&self.termination, &self.error) {
            (_, Some(e)) => e,
            (Some(t), None) => t.text(),
            (None, None) => "not run",
        }
    }
}

/// Which figure of a fit timing its bar is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum BarOn {
    /// The fit's time over its reference's.
    Ratio,
    /// The fit's own time.
    Seconds,
}

impl std::fmt::Display for BarOn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(match self {
            BarOn::Ratio => "ratio",
            BarOn::Seconds => "seconds",
        })
    }
}

/// Result of a multi-start study.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct MultistartSummary {
    /// How the starts were drawn.
    pub distribution: String,
    /// Seed of the start streams (start `i` uses ChaCha8 stream `i + 1`).
    pub seed: u64,
    /// Starts.
    pub starts: usize,
    /// Starts that reached the global optimum.
    pub reached: usize,
    /// The rule applied.
    pub rule: OptimumRule,
    /// Cost of the fit started from the truth.
    pub reference_cost: f64,
    /// Best cost found over all starts and the reference.
    pub best_cost: f64,
    /// Median wall time per fit [s] (starts run concurrently on the pool's threads).
    pub median_seconds_per_fit: f64,
    /// Longest fit [s].
    pub max_seconds_per_fit: f64,
    /// Wall time of the whole study, reference fit included [s].
    pub wall_seconds: f64,
    /// Threads the starts ran on.
    pub threads: usize,
    /// Every start (`springid bench` prints only the misses unless `--verbose`).
    pub outcomes: Vec<StartOutcome>,
}

/// A random start: k and Ft uniformly within +-50% of `truth`, each damping term
/// log-uniformly within a factor of 10 of it; stream `i + 1` of `seed`.
pub fn random_start(truth: &[f64], seed: u64, i: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(i as u64 + 1);
    let mut p = truth.to_vec();
    for v in p.iter_mut().take(2) {
        *v *= 1.0 + rng.gen_range(-0.5..0.5);
    }
    for v in p.iter_mut().take(5).skip(2) {
        *v *= 10f64.powf(rng.gen_range(-1.0..1.0));
    }
    p
}

/// Fit `runs` from `starts` random starts ([`random_start`]) and from the truth,
/// and count the starts that reach the global optimum. Starts run in parallel on
/// the current rayon pool; outcomes are in start order whatever the thread count.
pub fn multistart(
    runs: &[RunData],
    starts: usize,
    seed: u64,
    rule: OptimumRule,
    options: &DynamicOptions,
) -> MultistartSummary {
    let wall = Instant::now();
    let model = SpringPendulum::truth();
    let reference = fit_dynamic(&model, &truth_setup(&BENCH_TRUTH, runs.to_vec()), options)
        .expect("the fit from the truth starts");
    let ref_se: Vec<f64> = (0..BENCH_FREE.len())
        .map(|c| {
            reference
                .result
                .uncertainty
                .as_ref()
                .and_then(|u| u.standard_errors[c])
                .unwrap_or(f64::NAN)
        })
        .collect();
    let runs_fit: Vec<(Vec<f64>, Result<DynamicFit, String>, f64)> = (0..starts)
        .into_par_iter()
        .map(|i| {
            let start = random_start(&BENCH_TRUTH, seed, i);
            let t0 = Instant::now();
            let fit = fit_dynamic(&model, &truth_setup(&start, runs.to_vec()), options)
                .map_err(|e| e.to_string());
            (start, fit, t0.elapsed().as_secs_f64())
        })
        .collect();
    let best_cost = runs_fit
        .iter()
        .filter_map(|(_, f, _)| f.as_ref().ok().map(|f| f.result.cost))
        .fold(reference.result.cost, f64::min);
    let outcomes: Vec<StartOutcome> = runs_fit
        .into_iter()
        .map(|(start, fit, seconds)| {
            let free_start: Vec<f64> = BENCH_FREE.iter().map(|&j| start[j]).collect();
            match fit {
                Ok(f) => {
                    let end: Vec<f64> = BENCH_FREE.iter().map(|&j| f.params[j]).collect();
                    let max_se_distance = BENCH_FREE
                        .iter()
                        .enumerate()
                        .map(|(c, &j)| (f.params[j] - reference.params[j]).abs() / ref_se[c])
                        .fold(0.0, f64::max);
                    let cost_ok = (f.result.cost - best_cost) <= rule.relative_cost_tol * best_cost;
                    StartOutcome {
                        start: free_start,
                        end,
                        cost: f.result.cost,
                        max_se_distance,
                        reached: cost_ok
                            && max_se_distance <= rule.parameter_tol_se
                            && f.result.converged,
                        seconds,
                        failed_evaluations: f.result.failed_evaluations.len(),
                        termination: Some(f.result.termination),
                        error: None,
                    }
                }
                Err(e) => StartOutcome {
                    start: free_start,
                    end: vec![],
                    cost: f64::NAN,
                    max_se_distance: f64::NAN,
                    reached: false,
                    seconds,
                    failed_evaluations: 0,
                    termination: None,
                    error: Some(e),
                },
            }
        })
        .collect();
    MultistartSummary {
        distribution: "k, Ft uniform within +-50% of the truth; c_r, c_theta, tau_c log-uniform within a factor of 10; initial states from the data".into(),
        seed,
        starts,
        reached: outcomes.iter().filter(|o| o.reached).count(),
        rule,
        reference_cost: reference.result.cost,
        best_cost,
        median_seconds_per_fit: median(&outcomes.iter().map(|o| o.seconds).collect::<Vec<_>>()),
        max_seconds_per_fit: outcomes.iter().map(|o| o.seconds).fold(0.0, f64::max),
        wall_seconds: wall.elapsed().as_secs_f64(),
        threads: rayon::current_num_threads(),
        outcomes,
    }
}

/// Everything `springid bench` prints.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct BenchReport {
    /// Threads rayon would use by default on this machine.
    pub machine_threads: usize,
    /// 1-minute load average when the benchmark started (from /proc/loadavg;
    /// the machine may be shared, and times scale with it).
    pub load_average_1min: Option<f64>,
    /// Simulation timings.
    pub simulation: Vec<SimBench>,
    /// Fit timings: one run on one thread, four runs jointly on two.
    pub fit: Vec<FitBench>,
    /// What the joint fit's ratio is made of: its work, and what the second
    /// thread gives on this machine.
    pub joint_scaling: JointScaling,
    /// Bootstrap timing (when asked for).
    pub bootstrap: Option<BootstrapBench>,
    /// Multi-start study (when asked for).
    pub multistart: Option<MultistartSummary>,
    /// The investigation loop on a dataset (when asked for).
    pub investigate: Option<investigate::InvestigateBench>,
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a rayon pool")
}

/// A fit timing: `(case, threads, repeats)`, `((median seconds, median
/// reference seconds, median paired ratio), reference description)`, the bar
/// and what it is on.
fn fit_row(
    (case, threads, repeats): (String, usize, usize),
    ((seconds, reference_s, ratio), reference): ((f64, f64, f64), String),
    bar: (f64, BarOn),
    f: &DynamicFit,
) -> FitBench {
    let value = match bar.1 {
        BarOn::Seconds => seconds,
        BarOn::Ratio => ratio,
    };
    FitBench {
        case,
        threads,
        median_ms: seconds * 1e3,
        repeats,
        reference,
        reference_ms: reference_s * 1e3,
        ratio,
        bar: bar.0,
        bar_on: bar.1,
        meets_bar: value <= bar.0,
        iterations: f.total_iterations,
        evaluations: f.total_evaluations,
        failed_evaluations: f.result.failed_evaluations.len(),
        reduced_chi_square: f.stages.last().map_or(f64::NAN, |s| s.reduced_chi_square),
        converged: f.result.converged,
        realisations: None,
    }
}

/// Run every benchmark of issue 5 and gather the figures.
pub fn run_benchmarks(options: &BenchOptions) -> Result<BenchReport, IntegrationError> {
    let load = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok()));
    let progress = |what: &str| {
        if let Some(f) = options.progress {
            f(what)
        }
    };
    progress(&format!(
        "simulation: plain and with sensitivities, {} repeats each",
        options.repeats
    ));
    let simulation = simulation_benchmarks(options.repeats);
    let model = SpringPendulum::truth();
    let dyn_options = DynamicOptions::default();
    let runs = bench_runs(4, options.seed)?;
    let one = vec![runs[0].clone()];
    let single_setup = truth_setup(&physics_start(&one), one.clone());
    let joint_setup = truth_setup(&physics_start(&runs), runs.clone());
    let x0 = [BENCH_RELEASES[0].1, BENCH_RELEASES[0].0, 0.0, 0.0];
    let (one_thread, two_threads) = (pool(1), pool(2));
    // Each repeat times the plain simulation, the single-run fit and the joint
    // fit back to back, and the ratios are taken within a repeat: a slow spell of
    // the shared machine then slows a fit and its reference alike.
    let timed_fit = |threads: &rayon::ThreadPool, setup: &FitSetup| {
        threads.install(|| {
            median_time(1, || {
                fit_dynamic(&model, setup, &dyn_options).expect("the fit starts")
            })
        })
    };
    let (mut plain_t, mut single_t, mut joint_t) = (vec![], vec![], vec![]);
    let mut joint_one_t = vec![];
    let (mut single_fit, mut joint_fit) = (None, None);
    for repeat in 0..options.fit_repeats.max(1) {
        progress(&format!(
            "fits: repeat {} of {} (plain simulation, single-run fit, joint fit on 2 and 1 threads)",
            repeat + 1,
            options.fit_repeats.max(1)
        ));
        let (plain_s, _) = one_thread.install(|| {
            median_time(options.repeats, || {
                simulate(
                    &model,
                    &BENCH_TRUTH,
                    &x0,
                    0.0,
                    &one[0].time_s,
                    &dyn_options.tol,
                    None,
                )
                .expect("benchmark run")
            })
        });
        let (s, f) = timed_fit(&one_thread, &single_setup);
        let (j, g) = timed_fit(&two_threads, &joint_setup);
        let (j1, _) = timed_fit(&one_thread, &joint_setup);
        plain_t.push(plain_s);
        single_t.push(s);
        joint_t.push(j);
        joint_one_t.push(j1);
        single_fit = Some(f);
        joint_fit = Some(g);
    }
    let (single_fit, joint_fit) = (
        single_fit.expect("at least one repeat"),
        joint_fit.expect("at least one repeat"),
    );
    let paired = |a: &[f64], b: &[f64]| -> f64 {
        median(&a.iter().zip(b).map(|(x, y)| x / y).collect::<Vec<_>>())
    };
    let single_s = median(&single_t);
    let mut fit = vec![
        fit_row(
            (
            "truth, 1 run 60 s @ 100 Hz, both channels, k Ft c_r c_theta tau_c + 4 initial states free, physics-based start, rtol 1e-9".into(),
            1,
            options.fit_repeats,
        ),
        (
            (single_s, median(&plain_t), paired(&single_t, &plain_t)),
            "one plain simulation of the same run at the same tolerance (1 thread)".into(),
        ),
            (100.0, BarOn::Ratio),
            &single_fit,
        ),
        fit_row(
            (
            "truth, 4 runs jointly (60 s @ 100 Hz each), 5 parameters + 16 initial states, physics-based start".into(),
            2,
            options.fit_repeats,
        ),
        (
            (median(&joint_t), single_s, paired(&joint_t, &single_t)),
            "the single-run fit on 1 thread".into(),
        ),
            (2.5, BarOn::Ratio),
            &joint_fit,
        ),
    ];
    progress("fit: the hinged bob on a 25 s camera track");
    fit.push(hinge::hinged_realisations_bench(
        options.fit_repeats,
        options.seed,
        &dyn_options,
    )?);
    let joint_scaling = JointScaling {
        joint_one_thread_ms: median(&joint_one_t) * 1e3,
        work_ratio: paired(&joint_one_t, &single_t),
        parallel_speedup: paired(&joint_one_t, &joint_t),
    };
    let bootstrap_bench = (options.bootstrap > 0).then(|| {
        progress(&format!("bootstrap: {} replicates", options.bootstrap));
        pool(2).install(|| {
            let t0 = Instant::now();
            let b = bootstrap(
                &model,
                &single_setup,
                &single_fit,
                &dyn_options,
                &BootstrapOptions {
                    replicates: options.bootstrap,
                    seed: options.seed,
                    block: 25,
                    budget: None,
                },
            )
            .expect("the fitted prediction evaluates");
            let seconds = t0.elapsed().as_secs_f64();
            BootstrapBench {
                case: "residual block bootstrap (block 25 samples) of the single-run fit, refits from the optimum".into(),
                threads: 2,
                replicates: options.bootstrap,
                converged: b.converged,
                seconds,
                bar_s: 30.0,
                meets_bar: seconds <= 30.0,
                per_replicate_over_single_fit: seconds / options.bootstrap as f64 / single_s,
            }
        })
    });
    let multistart = (options.multistart > 0).then(|| {
        progress(&format!(
            "multi-start: {} random starts",
            options.multistart
        ));
        pool(2).install(|| {
            multistart(
                &one,
                options.multistart,
                options.seed,
                OptimumRule::default(),
                &dyn_options,
            )
        })
    });
    Ok(BenchReport {
        machine_threads: rayon::current_num_threads(),
        load_average_1min: load,
        simulation,
        fit,
        joint_scaling,
        bootstrap: bootstrap_bench,
        multistart,
        investigate: None,
    })
}
