//! Subcommands. Each file holds one command's arguments and its thin driver.

mod calibrate;
mod check;
mod decay;
mod fit;
mod import;
mod investigate;
mod limits;
mod nist;
mod options;
mod outputs;
mod plan;
mod progress;
mod resonance;
mod simulate;
mod synth;
mod verdict_check;

use clap::{Parser, Subcommand};

/// Identify a spring pendulum's parameters from recorded experiments and judge
/// whether the fitted model is adequate.
#[derive(Debug, Parser)]
#[command(name = "springid", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
    /// No progress (spinner on a terminal, timestamped step lines on a pipe).
    #[arg(long, global = true)]
    quiet: bool,
}

// Every subcommand takes a negative number as a value (`--rate -100` is
// then refused by its range check, not read as a flag).
#[derive(Debug, Subcommand)]
enum Command {
    /// Load and validate every file of a dataset and summarise it.
    #[command(allow_negative_numbers = true)]
    Check(check::CheckArgs),
    /// Simulate a model of the rig and write a run CSV.
    #[command(allow_negative_numbers = true)]
    Simulate(simulate::SimulateArgs),
    /// Print the linearised frequencies about the static equilibrium.
    #[command(allow_negative_numbers = true)]
    Linearize(simulate::LinearizeArgs),
    /// Time the simulator (and fitter) on this machine; prints JSON.
    #[command(allow_negative_numbers = true)]
    Bench(simulate::BenchArgs),
    /// Fit k and Ft to a dataset's pull test (constrained, with tests of linearity and hysteresis).
    #[command(allow_negative_numbers = true)]
    Calibrate(calibrate::CalibrateArgs),
    /// Fit a sensor calibration line to a volts table; prints the [sensors] TOML.
    #[command(allow_negative_numbers = true)]
    CalibrateSensor(calibrate::CalibrateSensorArgs),
    /// The whole loop: calibrations, decay runs, fits up the hierarchy, adequacy, report.
    #[command(allow_negative_numbers = true)]
    Investigate(investigate::InvestigateArgs),
    /// Damping and friction from a free-decay run (decrement, peak map, law choice, ODE refinement).
    #[command(allow_negative_numbers = true)]
    Decay(decay::DecayArgs),
    /// Fit a model of the hierarchy to recorded runs (parameters, initial states, intervals).
    #[command(allow_negative_numbers = true)]
    Fit(fit::FitArgs),
    /// Certified accuracy of the linear least-squares engine (NIST StRD, LRE table).
    #[command(allow_negative_numbers = true)]
    NistLinear(nist::NistArgs),
    /// Certified accuracy of the nonlinear least-squares engine (NIST StRD, LRE table).
    #[command(allow_negative_numbers = true)]
    NistNonlinear(nist::NistArgs),
    /// Design the next experiment: the run that most shrinks the intervals you care about.
    #[command(allow_negative_numbers = true)]
    Plan(plan::PlanArgs),
    /// Rebuild a synthetic dataset from its recipe (deterministic: same recipe, same bytes).
    #[command(allow_negative_numbers = true)]
    Synth(synth::SynthArgs),
    /// Why energy moves between bounce and swing: the 2:1 mass with its interval, the unstable mass band per bounce amplitude (exact Floquet), predicted vs measured exchange per run.
    #[command(allow_negative_numbers = true)]
    Resonance(resonance::ResonanceArgs),
    /// Size and power of the adequacy verdict over noise realisations of a synthetic recipe.
    #[command(allow_negative_numbers = true)]
    VerdictCheck(verdict_check::VerdictCheckArgs),
    /// Convert a lab file (Tracker, phyphox, Vernier, PASCO, Arduino log, any CSV) into a dataset run.
    #[command(allow_negative_numbers = true)]
    Import(import::ImportArgs),
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    started();
    progress::init(cli.quiet);
    let result = match cli.command {
        Command::Check(a) => check::run(&a),
        Command::Simulate(a) => simulate::run(&a),
        Command::Linearize(a) => simulate::linearize(&a),
        Command::Bench(a) => simulate::bench(&a),
        Command::Synth(a) => synth::run(&a),
        Command::Calibrate(a) => calibrate::run(&a),
        Command::CalibrateSensor(a) => calibrate::run_sensor(&a),
        Command::Fit(a) => fit::run(&a),
        Command::Investigate(a) => investigate::run(&a),
        Command::Decay(a) => decay::run(&a),
        Command::Plan(a) => plan::run(&a),
        Command::NistLinear(a) => nist::linear(&a),
        Command::NistNonlinear(a) => nist::nonlinear(&a),
        Command::Resonance(a) => resonance::run(&a),
        Command::VerdictCheck(a) => verdict_check::run(&a),
        Command::Import(a) => import::run(&a),
    };
    progress::finish();
    result
}

/// Marks an error as the user's input being wrong (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// Marks an error as the analysis finishing without a trustworthy result
/// (exit code 1: did not converge, not identifiable).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct NoTrustworthyResult(pub String);

/// When the command started: the origin of its time budget (`--time-budget`).
pub fn started() -> std::time::Instant {
    static STARTED: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    *STARTED.get_or_init(std::time::Instant::now)
}

/// Whether an error is bad input (exit code 2) rather than a failure of the tool.
pub fn is_bad_input(err: &anyhow::Error) -> bool {
    err.chain().any(|e| {
        e.is::<BadInput>()
            || e.is::<springid::data::DatasetErrors>()
            || e.is::<springid::data::DataError>()
            || e.is::<springid::model::ModelError>()
            || e.is::<springid::model::params::ParamError>()
            || e.downcast_ref::<springid::staged::CommitError>()
                .is_some_and(|c| !matches!(c, springid::staged::CommitError::Output(_)))
    })
}

/// A figure rendered to bytes, not yet written (see [`springid::staged`]).
pub struct StagedFigure {
    pub svg_path: std::path::PathBuf,
    pub png_path: std::path::PathBuf,
    pub svg: Vec<u8>,
    pub png: Vec<u8>,
}

/// Render a figure as SVG and PNG beside `dir/stem`, to be committed with the
/// command's other outputs.
pub fn stage_figure(
    set: &springid::report::FigureSet,
    dir: &std::path::Path,
    stem: &str,
) -> anyhow::Result<StagedFigure> {
    if stem.is_empty() || stem.contains(['/', '\\']) || stem.contains("..") {
        return Err(BadInput(format!("figure name '{stem}' is not a plain file name")).into());
    }
    Ok(StagedFigure {
        svg_path: dir.join(format!("{stem}.svg")),
        png_path: dir.join(format!("{stem}.png")),
        svg: springid::report::render_svg(set)?.into_bytes(),
        png: springid::report::render_png_bytes(set)?,
    })
}

/// Print to stdout; a closed pipe (e.g. `| head`) ends output quietly.
pub fn emit(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    progress::finish();
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}
