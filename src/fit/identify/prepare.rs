//! Preparing a fit: the estimation runs' channels, start values of the
//! physical parameters and initial states, priors and limits.

use super::*;
use start_values::{initial_state, start_params, Shown};

mod start_values;

/// A prepared fit: model, setup and options, before solving.
pub struct Prepared {
    /// The setup the fitter sees.
    pub setup: FitSetup,
    /// Names of free parameters.
    pub free_names: Vec<String>,
    /// Warnings found while preparing.
    pub warnings: Vec<String>,
    /// Channels whose noise floor was raised to their grid's rounding.
    pub quantised: Vec<QuantisedChannel>,
}

/// A channel on a grid whose rounding is larger than the noise its third
/// differences show (see [`crate::signal::grid`]): its weight is set by the
/// step, `step / sqrt(12)`.
#[derive(Debug, Clone, serde::Serialize, schemars::JsonSchema)]
pub struct QuantisedChannel {
    /// The run.
    pub run: String,
    /// The channel.
    pub channel: Channel,
    /// The grid step (channel unit).
    pub step: f64,
    /// The noise floor estimated from third differences, when there was one.
    pub estimated_noise: Option<f64>,
    /// The noise floor used: `step / sqrt(12)`.
    pub noise_floor: f64,
}

/// A channel's noise floor from its data: third differences, or the
/// rounding of its grid where that is larger (recorded in `quantised`).
fn estimated_noise(
    run: &str,
    name: Channel,
    values: &[f64],
    quantised: &mut Vec<QuantisedChannel>,
) -> Result<f64, IdentifyError> {
    let estimated = noise_floor(&[], values);
    // The warning is the data layer's (`check` says it too, and the
    // dataset's warnings come with every fit).
    if let Some(q) = on_grid(run, name, values, estimated) {
        let floor = q.noise_floor;
        quantised.push(q);
        return Ok(floor);
    }
    estimated.ok_or_else(|| {
        IdentifyError::NoStart(
            format!("noise of {name} in run {run}"),
            "cannot estimate it from the data; give --noise".into(),
        )
    })
}

/// The channel's grid when rounding to it exceeds the estimated noise.
fn on_grid(
    run: &str,
    channel: Channel,
    values: &[f64],
    estimated: Option<f64>,
) -> Option<QuantisedChannel> {
    let step = crate::signal::grid::grid_step(values)?;
    let floor = crate::signal::grid::rounding_sd(step);
    (estimated.is_none_or(|e| e < floor)).then(|| QuantisedChannel {
        run: run.to_string(),
        channel,
        step,
        estimated_noise: estimated,
        noise_floor: floor,
    })
}

/// The angle at the first sample of a rate-only record: the trapezoid
/// integral of the rate, less its mean (a swing about the vertical) [rad].
fn angle_from_rate(t: &[f64], w: &[f64]) -> f64 {
    let mut theta = vec![0.0; t.len()];
    for k in 1..t.len() {
        theta[k] = theta[k - 1] + 0.5 * (w[k] + w[k - 1]) * (t[k] - t[k - 1]);
    }
    let mean = theta.iter().sum::<f64>() / theta.len().max(1) as f64;
    theta.first().map_or(0.0, |t0| t0 - mean)
}

/// Value (channel unit) and slope (channel unit per second) at `t[0]` from a
/// least-squares quadratic through the first samples (0.1 s, between 5 and 30
/// samples), robust to a drop-out by a median pre-check: the fitter's start
/// for a run's initial state.
pub fn start_value_and_rate(t: &[f64], y: &[f64]) -> (f64, f64) {
    let n = t
        .iter()
        .take_while(|&&ti| ti - t[0] <= 0.1)
        .count()
        .clamp(5, 30)
        .min(t.len());
    let med = median(&y[..n]);
    let mad = median(&y[..n].iter().map(|v| (v - med).abs()).collect::<Vec<_>>()).max(1e-12);
    let mut rows: Vec<f64> = vec![];
    let mut b = vec![];
    for k in 0..n {
        // A drop-out reads far from its neighbours; leave it out of the start only.
        if (y[k] - med).abs() > 20.0 * mad + 0.05 * med.abs() {
            continue;
        }
        let dt = t[k] - t[0];
        rows.extend_from_slice(&[1.0, dt, dt * dt]);
        b.push(y[k]);
    }
    if b.len() < 3 {
        return (med, 0.0);
    }
    let a = nalgebra::DMatrix::from_row_slice(b.len(), 3, &rows);
    let rhs = nalgebra::DVector::from_vec(b);
    match a.svd(true, true).solve(&rhs, 1e-12) {
        Ok(c) => (c[0], c[1]),
        Err(_) => (med, 0.0),
    }
}

/// Amplitude of the line at `f` [Hz] in `y` (a one-bin Fourier projection of
/// the mean-removed record; irregular times are fine).
fn line_amplitude(t: &[f64], y: &[f64], f: f64) -> f64 {
    let mean = y.iter().sum::<f64>() / y.len().max(1) as f64;
    let w = std::f64::consts::TAU * f;
    let (mut c, mut s) = (0.0, 0.0);
    for (ti, yi) in t.iter().zip(y) {
        c += (yi - mean) * (w * ti).cos();
        s += (yi - mean) * (w * ti).sin();
    }
    2.0 * c.hypot(s) / y.len().max(1) as f64
}

/// When the stretch's strongest line `f` sits at twice the swing's `fs`
/// (within 7.5 %), the strongest line outside that band if it holds at least
/// a fifth of the amplitude: the bounce. `None` keeps `f` (a rig tuned to
/// 2:1 has its bounce there; the restarts of `starts` try the other line).
pub(super) fn bounce_beside_swing_harmonic(t: &[f64], r: &[f64], f: f64, fs: f64) -> Option<f64> {
    if (f / (2.0 * fs) - 1.0).abs() > 0.075 {
        return None;
    }
    let candidates = [
        dominant_frequency_hz(t, r, (0.3, 1.85 * fs)),
        dominant_frequency_hz(t, r, (2.15 * fs, 10.0)),
    ];
    let best = candidates
        .into_iter()
        .flatten()
        .map(|c| (c, line_amplitude(t, r, c)))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    (best.1 >= 0.2 * line_amplitude(t, r, f)).then_some(best.0)
}

/// Build the fit setup: weights, initial states and physics-based starting values.
pub fn prepare(ds: &Dataset, req: &IdentifyRequest) -> Result<Prepared, IdentifyError> {
    let model = &req.model;
    let specs = model.parameters();
    // What loading found doubtful travels with every result.
    let mut warnings = ds.warnings.clone();
    let need = ["mass_kg", "unstretched_length_m", "gravity_m_s2"];
    ds.rig.require(&need).map_err(IdentifyError::MissingRig)?;
    // A spring that was not weighed: m_s is fitted (the bounce frequency fixes
    // k / (m + m_s/3), the swing frequency and the static stretch the rest).
    let spring_mass_unknown = model.has(crate::model::Feature::SpringMass)
        && ds.rig.spring_mass_kg.is_none()
        && !req.values.iter().any(|(n, _)| n == "m_s");
    // marker_m belongs to the camera's measurement model, not to the model's
    // parameters: take it out of the values before they are checked by name.
    let marker_given = req
        .values
        .iter()
        .rev()
        .find(|(n, _)| n == MARKER)
        .map(|(_, v)| *v);
    // So do a bob's and a run's own terms (`d_cm@700g`, `scale@run`).
    let values: Vec<(String, f64)> = req
        .values
        .iter()
        .filter(|(n, _)| n != MARKER && !is_labelled(n))
        .cloned()
        .collect();
    let free_request: Option<Vec<String>> = req.free.as_ref().map(|f| {
        f.iter()
            .filter(|n| *n != MARKER && !is_labelled(n))
            .cloned()
            .collect()
    });
    let asked = Asked {
        values: &req.values,
        free: req.free.as_deref(),
    };

    let runs = runs_to_fit(ds, req)?;
    // Several bobs on one spring: each run's bob, in order of appearance.
    let (bobs, run_bob) = bobs_of(&runs);
    let every_run_has_a_bob = run_bob.iter().all(Option::is_some);

    let free_names = free_names(
        model,
        &values,
        free_request,
        every_run_has_a_bob,
        spring_mass_unknown,
        &mut warnings,
    )?;
    // A start or held value outside a parameter's bounds is refused, not
    // clamped or held there.
    for (name, value) in &req.values {
        if let Some(spec) = specs.iter().find(|s| s.name == name) {
            crate::model::params::check_value(spec, *value)?;
        }
    }

    let scales = Scales::of(ds, model, runs[0]);
    // Camera: the marker offset (held from [camera] marker_m or a --fix/--start
    // value, else fitted) and the pivot's place in the tracker's frame.
    let camera_runs = runs
        .iter()
        .zip(&run_bob)
        .any(|(r, b)| r.is_camera() && b.is_none());
    let marker = camera_runs.then(|| marker_offset(ds, req, marker_given, scales.l));
    let pivot = (
        ds.camera.pivot_x_m.unwrap_or(0.0),
        ds.camera.pivot_y_m.unwrap_or(0.0),
    );
    let filmed: Vec<bool> = (0..bobs.len())
        .map(|b| {
            runs.iter()
                .zip(&run_bob)
                .any(|(r, rb)| *rb == Some(b) && r.is_camera())
        })
        .collect();
    let bob_terms = bob_set(model, ds, &bobs, &filmed, &asked);
    let marker_start = marker.as_ref().map_or(0.0, |m| m.value);
    let polar = polar_tracks(
        &runs,
        &run_bob,
        bob_terms.as_ref(),
        marker_start,
        pivot,
        scales.l,
    );
    let shown = Shown {
        runs: &runs,
        polar: &polar,
    };
    let given = |name: &str| given_value(name, &values, ds, req);
    let params = start_params(model, &given, &shown, &scales, &mut warnings)?;
    let free: Vec<usize> = free_names
        .iter()
        .map(|n| model.param_index(n).expect("checked above"))
        .collect();

    check_latency(req)?;
    let mut run_data = vec![];
    let mut quantised = vec![];
    for (ri, (run, pol)) in runs.iter().zip(&polar).enumerate() {
        let rs = model.static_stretch(&run_params(&params, bob_terms.as_ref(), run_bob[ri]));
        let channels = channels_of(model, req, run, &mut quantised)?;
        let (initial, initial_free) = initial_state(model, run, pol.as_ref(), rs, &mut warnings);
        // Held pivot offsets (start values under --offsets) from [camera].
        let offsets = channels
            .iter()
            .map(|c| match c.observes {
                Observation::MarkerX => pivot.0,
                Observation::MarkerY => pivot.1,
                Observation::State(_) => 0.0,
            })
            .collect();
        run_data.push(RunData {
            name: run.name.clone(),
            time_s: run.time_s.clone(),
            channels,
            initial,
            initial_free,
            offsets,
            bob: run_bob[ri],
            scale: camera_scale(ds, run, &asked),
        });
    }

    let priors = priors_of(model, req);
    if offset_beside_free_ft(req, &free_names, &priors, &runs) {
        warnings.push(
            "Ft and a stretch-sensor offset are both free without the pull-test calibration: dynamic data \
             alone cannot separate them (both shift the static stretch); add the calibration as a prior"
                .into(),
        );
    }
    Ok(Prepared {
        setup: FitSetup {
            params,
            free,
            runs: run_data,
            offsets: req.offsets,
            priors,
            latency: req.latency.clone(),
            marker,
            limits: geometry_limits(model, ds),
            bobs: bob_terms,
        },
        free_names,
        warnings,
        quantised,
    })
}

/// The runs the request names (else the dataset's estimation runs).
fn runs_to_fit<'d>(ds: &'d Dataset, req: &IdentifyRequest) -> Result<Vec<&'d Run>, IdentifyError> {
    let run_names = if req.runs.is_empty() {
        estimation_runs(ds)
    } else {
        req.runs.clone()
    };
    let all: Vec<&str> = ds.runs.iter().map(|r| r.name.as_str()).collect();
    let runs: Vec<&Run> = run_names
        .iter()
        .map(|n| {
            ds.runs
                .iter()
                .find(|r| &r.name == n)
                .ok_or_else(|| IdentifyError::NoSuchRun(n.clone(), all.join(", ")))
        })
        .collect::<Result<_, _>>()?;
    if runs.is_empty() {
        return Err(IdentifyError::NoRuns("the dataset has none".into()));
    }
    Ok(runs)
}

/// The parameters to estimate: those asked for, else every one neither a
/// rig constant nor given a value; with m_s when the spring was not weighed.
fn free_names(
    model: &SpringPendulum,
    values: &[(String, f64)],
    free_request: Option<Vec<String>>,
    every_run_has_a_bob: bool,
    spring_mass_unknown: bool,
    warnings: &mut Vec<String>,
) -> Result<Vec<String>, IdentifyError> {
    check_names(
        model,
        &values.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(),
    )?;
    let mut free_names: Vec<String> = match free_request {
        Some(f) => f,
        None => model
            .parameters()
            .iter()
            .filter(|s| !s.rig_constant && !values.iter().any(|(n, _)| n == s.name))
            .map(|s| s.name.to_string())
            .collect(),
    };
    if every_run_has_a_bob {
        // The rig's bob carried no run: its terms stand for nothing here.
        free_names.retain(|n| !BOB_PARAMS.contains(&n.as_str()));
    }
    if spring_mass_unknown && !free_names.iter().any(|n| n == "m_s") {
        free_names.push("m_s".into());
        warnings.push(
            "m_s is fitted: rig.toml gives no [rig] spring_mass_kg (the bounce and swing \
             frequencies together tell it from k)"
                .into(),
        );
    }
    check_names(
        model,
        &free_names.iter().map(String::as_str).collect::<Vec<_>>(),
    )?;
    Ok(free_names)
}

/// A parameter's value when one is given: by the user, then the rig file,
/// then the mean of its prior.
fn given_value(
    name: &str,
    values: &[(String, f64)],
    ds: &Dataset,
    req: &IdentifyRequest,
) -> Option<f64> {
    values
        .iter()
        .rev()
        .find(|(n, _)| n == name)
        .map(|(_, v)| *v)
        .or_else(|| rig_value(name, &ds.rig, &ds.nominal))
        .or_else(|| {
            req.priors
                .iter()
                .find(|(n, _, _)| n == name)
                .map(|(_, m, _)| *m)
        })
}

/// The rig's scales the start values are read with.
#[derive(Clone, Copy)]
struct Scales {
    /// The mass of the bob: that of the first run (the rig's, unless the run
    /// declares its own bob).
    m: f64,
    /// The bounce's mass `m + m_s / 3`.
    big_m: f64,
    /// The mass that hangs on the spring at rest, `m + m_s / 2`.
    mu: f64,
    g: f64,
    /// The spring's unstretched length.
    l: f64,
    /// Start of the bob's centre offset and inertia.
    bob_start: (f64, f64),
}

impl Scales {
    fn of(ds: &Dataset, model: &SpringPendulum, first: &Run) -> Self {
        let m = first
            .meta
            .bob
            .as_ref()
            .map(|b| b.mass_kg)
            .or(ds.rig.mass_kg)
            .unwrap_or(0.0);
        let ms = if model.has(crate::model::Feature::SpringMass) {
            ds.rig.spring_mass_kg.unwrap_or(0.0)
        } else {
            0.0
        };
        let bob_start = match ds.bob.size_m {
            // A compact bob: centre a quarter of its size below the spring's end,
            // radius of gyration a quarter of its size (a ball: 0.32 of its diameter).
            Some(s) => (s / 4.0, m * (s / 4.0).powi(2)),
            None => (0.02, m * 0.01_f64.powi(2)),
        };
        Scales {
            m,
            big_m: m + ms / 3.0,
            mu: m + ms / 2.0,
            g: ds.rig.gravity_m_s2.unwrap_or(9.81),
            l: ds.rig.unstretched_length_m.unwrap_or(0.0),
            bob_start,
        }
    }
}

/// The camera's marker offset on the rig's bob: held when given, else fitted.
fn marker_offset(
    ds: &Dataset,
    req: &IdentifyRequest,
    marker_given: Option<f64>,
    l: f64,
) -> MarkerOffset {
    let size = ds.bob.size_m;
    let held = marker_given.or(ds.camera.marker_m);
    let free = req
        .free
        .as_ref()
        .map_or(held.is_none(), |f| f.iter().any(|n| n == MARKER));
    MarkerOffset {
        value: held.unwrap_or(0.0),
        free,
        // The marker is on the bob: within its size of the spring's end;
        // without a size, never above the pivot.
        lower: size.map_or(-l, |s| -s),
        upper: size.unwrap_or(f64::INFINITY),
    }
}

/// A latency is estimated for a sensor's channel only.
fn check_latency(req: &IdentifyRequest) -> Result<(), IdentifyError> {
    for l in &req.latency {
        if l.channel.is_camera() {
            return Err(IdentifyError::NoStart(
                format!("latency of {}", l.channel),
                format!(
                    "a latency is estimated for {} or {}; a camera's frames are \
                     time-stamped by the camera itself",
                    Channel::Stretch,
                    Channel::Angle
                ),
            ));
        }
    }
    Ok(())
}

/// A run's channels, each with what it observes and its noise floor.
fn channels_of(
    model: &SpringPendulum,
    req: &IdentifyRequest,
    run: &Run,
    quantised: &mut Vec<QuantisedChannel>,
) -> Result<Vec<ChannelData>, IdentifyError> {
    let mut channels = vec![];
    for name in run.channels() {
        let values = run.channel(name).expect("listed channel").to_vec();
        let sigma = match req.noise.get(&name) {
            Some(s) => *s,
            None => estimated_noise(&run.name, name, &values, quantised)?,
        };
        let observes = match name {
            Channel::X => Observation::MarkerX,
            Channel::Y => Observation::MarkerY,
            _ => Observation::State(
                model
                    .observed_state(name)
                    .expect("spring pendulum observes both channels"),
            ),
        };
        channels.push(ChannelData {
            name,
            observes,
            values,
            sigma,
        });
    }
    Ok(channels)
}

/// The request's priors on the model's parameters.
fn priors_of(model: &SpringPendulum, req: &IdentifyRequest) -> Vec<Prior> {
    req.priors
        .iter()
        .filter_map(|(n, mean, sd)| {
            model.param_index(n).map(|param| Prior {
                param,
                mean: *mean,
                sd: *sd,
                given: vec![],
            })
        })
        .collect()
}

/// Ft and a stretch sensor's offset both free with nothing to tell them
/// apart: no prior on Ft or k (the pull-test calibration).
fn offset_beside_free_ft(
    req: &IdentifyRequest,
    free_names: &[String],
    priors: &[Prior],
    runs: &[&Run],
) -> bool {
    let specs = req.model.parameters();
    req.offsets
        && free_names.iter().any(|n| n == "Ft")
        && !priors
            .iter()
            .any(|p| specs[p.param].name == "Ft" || specs[p.param].name == "k")
        && runs.iter().any(|r| r.stretch_m.is_some())
}

/// Per run, the stretch and angle it shows (for start values only; the fit
/// compares the model with what was measured): a camera track seen from the
/// pivot at the spring's length plus the marker's offset, else the sensors.
fn polar_tracks(
    runs: &[&Run],
    run_bob: &[Option<usize>],
    bob_terms: Option<&crate::fit::dynamic::BobSet>,
    marker_start: f64,
    pivot: (f64, f64),
    l: f64,
) -> Vec<Option<(Vec<f64>, Vec<f64>)>> {
    let marker_of = |ri: usize| {
        run_bob[ri]
            .and_then(|b| bob_terms?.bobs[b].marker.as_ref())
            .map_or(marker_start, |m| m.value)
    };
    runs.iter()
        .enumerate()
        .map(|(ri, run)| match (&run.x_m, &run.y_m) {
            (Some(x), Some(y)) => Some(camera_polar(x, y, pivot, l + marker_of(ri))),
            _ => run
                .stretch_m
                .clone()
                .map(|r| (r, run.angle_rad.clone().unwrap_or_default())),
        })
        .collect()
}
