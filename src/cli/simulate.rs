use super::BadInput;
use springid::data::{load_rig, run_csv, Channel};
use springid::estimate::{Document, DocumentKind};
use springid::model::params::{parameter_vector, parse_assignments};
use springid::model::{Model, SpringPendulum};
use springid::sim::{simulate, Tolerances};
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// rig.toml with the rig constants (and [nominal] values).
    #[arg(long)]
    rig: PathBuf,
    /// Model: design, truth, or design+<switch>+... (spring-mass, radial-damping, pivot-viscous, pivot-coulomb, spring-cubic, extended-bob, air-drag, hinged-bob).
    #[arg(long, default_value = "truth")]
    model: String,
    /// Parameter values, e.g. k=172.8,Ft=5.71 (override rig.toml).
    #[arg(long, default_value = "")]
    set: String,
    /// Initial state, e.g. r=0.115,theta=0.021 (r_dot, theta_dot default to 0; r defaults to the static stretch).
    #[arg(long, default_value = "")]
    initial: String,
    /// Duration [s].
    #[arg(long, default_value_t = 60.0)]
    duration: f64,
    /// Output sample rate [Hz].
    #[arg(long, default_value_t = 100.0)]
    rate: f64,
    /// Integrator relative tolerance.
    #[arg(long, default_value_t = 1e-9)]
    rtol: f64,
    /// Write the CSV here instead of stdout.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace an existing --out file.
    #[arg(long)]
    force: bool,
    /// Print what was simulated as JSON (with the series when there is no --out).
    #[arg(long)]
    json: bool,
    /// Write what a video tracker records: the marker's x_m,y_m in a frame with
    /// its origin at the pivot, x right, y up (MODEL.md "Camera tracking"),
    /// with the marker offset and pivot position of rig.toml's `[camera]`.
    #[arg(long)]
    camera: bool,
    /// Marker distance beyond the spring's end along its axis [m] (with
    /// --camera; default: `[camera] marker_m` of rig.toml, else 0).
    #[arg(long, allow_hyphen_values = true)]
    marker_m: Option<f64>,
    /// Write the run even where the spring goes slack (stretch below zero:
    /// a real coil spring cannot push) or the bob rises above the pivot
    /// (|theta| > pi/2); without it such a run is refused (exit 2).
    #[arg(long)]
    allow_unphysical: bool,
}

#[derive(Debug, clap::Args)]
pub struct LinearizeArgs {
    /// rig.toml with the rig constants (and [nominal] values).
    #[arg(long)]
    rig: PathBuf,
    /// Model (spring-mass changes the effective masses).
    #[arg(long, default_value = "design")]
    model: String,
    /// Parameter values, e.g. k=172.8,Ft=5.71.
    #[arg(long, default_value = "")]
    set: String,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Repeats behind each simulation median.
    #[arg(long, default_value_t = 21)]
    repeats: usize,
    /// Repeats behind each fit median (the hinged-bob fit: noise
    /// realisations, one fit each).
    #[arg(long, default_value_t = 5)]
    fit_repeats: usize,
    /// Bootstrap replicates to time (0 skips).
    #[arg(long, default_value_t = 200)]
    bootstrap: usize,
    /// Also run the multi-start study with this many random starts (e.g. 100).
    #[arg(long, default_value_t = 0, num_args = 0..=1, default_missing_value = "100")]
    multistart: usize,
    /// Seed of the synthetic noise and of the random starts.
    #[arg(long, default_value_t = 2017)]
    seed: u64,
    /// Print every multi-start outcome, not only the summary.
    #[arg(long)]
    verbose: bool,
    /// Print the timings as JSON (default: lines to read).
    #[arg(long)]
    json: bool,
    /// Also time `investigate` on this dataset folder (e.g. datasets/craig-2017):
    /// the loop and its outputs built in memory, nothing written.
    #[arg(long)]
    investigate: Option<std::path::PathBuf>,
    /// Repeats behind the investigation's median.
    #[arg(long, default_value_t = 5)]
    investigate_repeats: usize,
}

fn model_and_params(
    rig: &std::path::Path,
    model: &str,
    set: &str,
) -> anyhow::Result<(SpringPendulum, Vec<f64>)> {
    let model = SpringPendulum::from_name(model)?;
    let set = super::options::parse_parameter_values("--set", &model, set)?;
    let info = load_rig(rig)?;
    let p = parameter_vector(&model, &info.rig, &info.nominal, &set)?;
    Ok((model, p))
}

/// Most output samples `simulate` writes (a CSV line is ~40 bytes: 400 MB).
pub const MAX_SIMULATED_SAMPLES: f64 = 1e7;
/// Parameter values by MODEL.md name.
fn named_values(model: &SpringPendulum, p: &[f64]) -> std::collections::BTreeMap<String, f64> {
    model
        .parameters()
        .iter()
        .zip(p)
        .map(|(s, v)| (s.name.to_string(), *v))
        .collect()
}

pub fn run(a: &SimulateArgs) -> anyhow::Result<()> {
    if !(a.duration > 0.0 && a.rate > 0.0 && a.duration.is_finite() && a.rate.is_finite()) {
        return Err(BadInput(format!(
            "--duration {} and --rate {}: both must be positive and finite",
            a.duration, a.rate
        ))
        .into());
    }
    // Sizes are checked before anything is allocated.
    let samples = a.duration * a.rate + 1.0;
    if samples > MAX_SIMULATED_SAMPLES {
        return Err(BadInput(format!(
            "--duration {} s at --rate {} Hz is {samples:.3e} samples; at most {MAX_SIMULATED_SAMPLES:.0e} are written (lower the rate or the duration)",
            a.duration, a.rate
        ))
        .into());
    }
    if !(a.rtol >= 1e-14 && a.rtol <= 1e-2) {
        return Err(BadInput(format!(
            "--rtol {}: the integrator's relative tolerance must lie in [1e-14, 1e-2]",
            a.rtol
        ))
        .into());
    }
    let initial = parse_assignments(&a.initial).map_err(|e| BadInput(format!("--initial: {e}")))?;
    let (model, p) = model_and_params(&a.rig, &a.model, &a.set)?;
    let mut x0 = vec![0.0; model.n_states()];
    x0[0] = model.static_stretch(&p);
    let names: Vec<String> = initial.iter().map(|(n, _)| n.clone()).collect();
    for (name, value) in initial {
        let i = model
            .state_names()
            .iter()
            .position(|s| *s == name)
            .ok_or_else(|| {
                BadInput(format!(
                    "unknown initial-state name '{name}' (expected {})",
                    model.state_names().join(", ")
                ))
            })?;
        x0[i] = value;
    }
    if x0.len() == 6 {
        // A hinged bob starts along the spring unless its own angle is given.
        for (bob, spring) in [(4, 1), (5, 3)] {
            if !names.iter().any(|n| n == model.state_names()[bob]) {
                x0[bob] = x0[spring];
            }
        }
        if x0[4].abs() > std::f64::consts::PI {
            return Err(BadInput(format!(
                "--initial phi={}: the bob's angle must lie within +-pi rad",
                x0[4]
            ))
            .into());
        }
    }
    if x0[0] < 0.0 {
        return Err(BadInput(format!(
            "--initial r={}: the spring stretch cannot be negative",
            x0[0]
        ))
        .into());
    }
    if x0[1].abs() > std::f64::consts::PI {
        return Err(BadInput(format!(
            "--initial theta={}: the angle must lie within +-pi rad",
            x0[1]
        ))
        .into());
    }
    // The integration's step budget grows with the record (a few hundred
    // steps per output sample at most), so a stiff or blowing-up case ends
    // quickly with a clear error instead of grinding to the global cap.
    let budget = springid::sim::step_budget(samples as usize).min(Tolerances::default().max_steps);
    let n = (a.duration * a.rate).round() as usize;
    let times: Vec<f64> = (0..=n).map(|i| i as f64 / a.rate).collect();
    let tol = Tolerances {
        rtol: a.rtol,
        max_steps: budget,
        ..Tolerances::default()
    };
    let camera = if a.camera {
        Some(camera_frame(&a.rig, a.marker_m)?)
    } else if a.marker_m.is_some() {
        return Err(BadInput(
            "--marker-m is the marker offset of a camera track: give it with --camera".into(),
        )
        .into());
    } else {
        None
    };
    if !a.allow_unphysical {
        beyond_the_rig("--initial", 0.0, x0[0], x0[1])?;
    }
    let traj = simulate(&model, &p, &x0, 0.0, &times, &tol, None)?;
    if !a.allow_unphysical {
        let (r, theta) = (traj.series(0), traj.series(1));
        for (k, &t) in times.iter().enumerate() {
            beyond_the_rig("the simulated run", t, r[k], theta[k])?;
        }
    }
    let (mut csv, mut series) = match &camera {
        None => (
            run_csv(&times, Some(&traj.series(0)), Some(&traj.series(1))),
            vec![
                (Channel::Stretch.to_string(), traj.series(0)),
                (Channel::Angle.to_string(), traj.series(1)),
            ],
        ),
        Some(frame) => {
            let (xs, ys) = marker_track(&model, &p, &traj, frame)?;
            (
                springid::data::camera_csv(&times, &xs, &ys),
                vec![(Channel::X.to_string(), xs), (Channel::Y.to_string(), ys)],
            )
        }
    };
    if model.n_states() == 6 {
        // The hinged bob's own angle, as simulated (not a recorded channel:
        // drop the column to use the file as a run).
        let phi = traj.series(4);
        csv = with_column(&csv, PHI_COLUMN, &phi);
        series.push((PHI_COLUMN.to_string(), phi));
    }
    if let Some(path) = &a.out {
        springid::io::write_output(path, csv.as_bytes(), a.force)?;
        eprintln!(
            "wrote {} ({} samples, {} steps, {} evaluations)",
            path.display(),
            times.len(),
            traj.stats.steps,
            traj.stats.rhs_evals
        );
    }
    if a.json {
        let body = springid::documents::SimulationBody {
            model: model.name(),
            parameters: named_values(&model, &p),
            initial_state: x0,
            samples: times.len(),
            steps: traj.stats.steps,
            rhs_evals: traj.stats.rhs_evals,
            written: a.out.as_ref().map(|p| p.display().to_string()),
            series: a.out.is_none().then(|| {
                std::iter::once(("time_s".to_string(), times.clone()))
                    .chain(series)
                    .collect()
            }),
        };
        let doc = Document::new(DocumentKind::Simulation, body);
        super::emit(&doc.to_json()?)?;
    } else if a.out.is_none() {
        super::emit(&csv)?;
    }
    Ok(())
}

/// A state the rig cannot take: a slack spring (a coil spring pulls, it
/// cannot push: the model's force law would not hold) or the bob above the
/// pivot's level. Refused naming the time and the way past it.
fn beyond_the_rig(what: &str, t: f64, r: f64, theta: f64) -> anyhow::Result<()> {
    let why = if r < 0.0 {
        format!("the stretch is {r:.4} m: the spring would go slack (a coil spring cannot be shorter than unstretched)")
    } else if theta.abs() > std::f64::consts::FRAC_PI_2 {
        format!("theta is {theta:.4} rad: the bob would rise above the pivot, where the spring would have to push")
    } else {
        return Ok(());
    };
    let when = if what == "--initial" {
        String::new()
    } else {
        format!(" at t = {t:.3} s")
    };
    Err(BadInput(format!(
        "{what}{when}: {why}; nothing written (a smaller release stays on the rig; --allow-unphysical writes it anyway)"
    ))
    .into())
}

/// Where a camera sees the bob: the marker offset along the spring axis and
/// the pivot's position in the tracker's frame.
/// The column of a hinged bob's simulated angle phi [rad].
const PHI_COLUMN: &str = "phi_rad";

/// `csv` with one more column appended (same rows, 10 decimals).
fn with_column(csv: &str, name: &str, values: &[f64]) -> String {
    let mut out = String::with_capacity(csv.len() + 14 * values.len());
    let mut lines = csv.lines();
    if let Some(header) = lines.next() {
        out.push_str(&format!("{header},{name}\n"));
    }
    for (line, v) in lines.zip(values) {
        out.push_str(&format!("{line},{v:.10}\n"));
    }
    out
}

struct CameraFrame {
    marker_m: f64,
    pivot_x_m: f64,
    pivot_y_m: f64,
}

fn camera_frame(rig: &std::path::Path, marker_m: Option<f64>) -> anyhow::Result<CameraFrame> {
    let info = load_rig(rig)?;
    let marker_m = marker_m.or(info.camera.marker_m).unwrap_or(0.0);
    if !marker_m.is_finite() || marker_m.abs() > 10.0 {
        return Err(BadInput(format!(
            "--marker-m {marker_m}: the marker offset must be a finite length in metres (|marker_m| <= 10 m)"
        ))
        .into());
    }
    Ok(CameraFrame {
        marker_m,
        pivot_x_m: info.camera.pivot_x_m.unwrap_or(0.0),
        pivot_y_m: info.camera.pivot_y_m.unwrap_or(0.0),
    })
}

/// The marker's x and y at every output, by the model's own measurement
/// equation (the one the fitter compares with a camera track).
fn marker_track(
    model: &SpringPendulum,
    p: &[f64],
    traj: &springid::sim::Trajectory,
    frame: &CameraFrame,
) -> anyhow::Result<(Vec<f64>, Vec<f64>)> {
    let n = model.state_names().len();
    let (mut d_state, mut d_params) = (vec![0.0; 2 * n], vec![0.0; 2 * p.len()]);
    let (mut xs, mut ys) = (vec![], vec![]);
    for k in 0..traj.times.len() {
        let x: Vec<f64> = (0..n).map(|i| traj.state(k, i)).collect();
        let pos = model
            .marker_position(&x, p, frame.marker_m, &mut d_state, &mut d_params)
            .ok_or_else(|| anyhow::anyhow!("model {} has no marker position", model.name()))?;
        xs.push(pos.x_m + frame.pivot_x_m);
        ys.push(pos.y_m + frame.pivot_y_m);
    }
    Ok((xs, ys))
}

pub fn linearize(a: &LinearizeArgs) -> anyhow::Result<()> {
    let (model, p) = model_and_params(&a.rig, &a.model, &a.set)?;
    let rs = model.static_stretch(&p);
    if rs <= 0.0 {
        return Err(BadInput(format!(
            "the static stretch (m g - Ft)/k = {rs:.4e} m is not positive: the pre-tension holds the bob with the coils closed, so there is no linear oscillation about an equilibrium"
        ))
        .into());
    }
    let (wr, wt) = model.linear_frequencies(&p);
    if !(wr.is_finite() && wt.is_finite() && wr > 0.0 && wt > 0.0) {
        return Err(BadInput(format!(
            "the linearised frequencies are not finite and positive (omega_r = {wr}, omega_theta = {wt}) for these values"
        ))
        .into());
    }
    let tau = std::f64::consts::TAU;
    if a.json {
        let body = springid::documents::LinearizationBody {
            model: model.name(),
            static_stretch_m: rs,
            omega_r_rad_s: wr,
            omega_theta_rad_s: wt,
            f_r_hz: wr / tau,
            f_theta_hz: wt / tau,
            ratio: wr / wt,
            detuning_rad_s: wr - 2.0 * wt,
            parameters: named_values(&model, &p),
        };
        return super::emit(&Document::new(DocumentKind::Linearization, body).to_json()?);
    }
    super::emit(&format!(
        "model        {}\n\
         rs           {rs:.5} m   (static stretch (mu g - Ft)/k)\n\
         omega_r      {wr:.4} rad/s = {:.4} Hz   (bounce, sqrt(k/M))\n\
         omega_theta  {wt:.4} rad/s = {:.4} Hz   (swing, sqrt(mu g / (M (l + rs))))\n\
         ratio        {:.4}   (omega_r / omega_theta; 2 is exact internal resonance)\n\
         detuning     {:+.4} rad/s   (omega_r - 2 omega_theta)\n",
        model.name(),
        wr / tau,
        wt / tau,
        wr / wt,
        wr - 2.0 * wt
    ))
}

pub fn bench(a: &BenchArgs) -> anyhow::Result<()> {
    // A median of no repeats is no timing: refused at once, before any work.
    if a.repeats == 0 || a.fit_repeats == 0 {
        return Err(BadInput(
            "--repeats and --fit-repeats must be at least 1 (a median needs a timing)".into(),
        )
        .into());
    }
    if a.investigate_repeats == 0 {
        return Err(BadInput(
            "--investigate-repeats must be at least 1 (a median needs a timing)".into(),
        )
        .into());
    }
    // The dataset is read before any timing: bad input stops at once.
    let dataset = match &a.investigate {
        Some(dir) => Some(springid::data::load_dataset(dir)?),
        None => None,
    };
    let mut report = springid::bench::run_benchmarks(&springid::bench::BenchOptions {
        repeats: a.repeats,
        fit_repeats: a.fit_repeats,
        bootstrap: a.bootstrap,
        multistart: a.multistart,
        seed: a.seed,
        progress: Some(super::progress::step),
    })?;
    if let Some(ds) = &dataset {
        super::progress::step(&format!(
            "investigate {}: {} repeats",
            ds.name, a.investigate_repeats
        ));
        report.investigate = Some(
            springid::bench::investigate::investigate_bench(ds, a.investigate_repeats)
                .map_err(|e| anyhow::anyhow!("investigate {}: {e}", ds.name))?,
        );
    }
    if !a.verbose {
        // Keep the misses: they are the interesting ones.
        if let Some(m) = report.multistart.as_mut() {
            m.outcomes.retain(|o| !o.reached);
        }
    }
    if a.json {
        super::emit(&Document::new(DocumentKind::Bench, &report).to_json()?)
    } else {
        super::emit(&report.render_text())
    }
}
