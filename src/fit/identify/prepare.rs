//! Preparing a fit: the estimation runs' channels, start values of the
//! physical parameters and initial states, priors and limits.

use super::*;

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
    // Several bobs on one spring: each run's bob, in order of appearance.
    let (bobs, run_bob) = bobs_of(&runs);
    let every_run_has_a_bob = run_bob.iter().all(Option::is_some);

    check_names(
        model,
        &values.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(),
    )?;
    let mut free_names: Vec<String> = match &free_request {
        Some(f) => f.clone(),
        None => specs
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
    // A start or held value outside a parameter's bounds is refused, not
    // clamped or held there.
    for (name, value) in &req.values {
        if let Some(spec) = specs.iter().find(|s| s.name == name) {
            crate::model::params::check_value(spec, *value)?;
        }
    }

    // Starting values: user, then the rig file, then physics from the data.
    let given = |name: &str| {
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
    };
    // The mass of the bob the spring's start values are read with: that of
    // the first run (the rig's, unless the run declares its own bob).
    let m = runs[0]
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
    let big_m = m + ms / 3.0;
    let mu = m + ms / 2.0;
    let g = ds.rig.gravity_m_s2.unwrap_or(9.81);
    let l = ds.rig.unstretched_length_m.unwrap_or(0.0);
    let bob_start = (0.02, m * 0.01_f64.powi(2));
    // Camera: the marker offset (held from [camera] marker_m or a --fix/--start
    // value, else fitted) and the pivot's place in the tracker's frame.
    let camera_runs = runs
        .iter()
        .zip(&run_bob)
        .any(|(r, b)| r.is_camera() && b.is_none());
    let size = ds.bob.size_m;
    let marker = camera_runs.then(|| {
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
    });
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
    let marker_of = |ri: usize| {
        run_bob[ri]
            .and_then(|b| bob_terms.as_ref()?.bobs[b].marker.as_ref())
            .map_or(marker_start, |m| m.value)
    };
    // Per run, the stretch and angle it shows (for start values only; the fit
    // compares the model with what was measured).
    let polar: Vec<Option<(Vec<f64>, Vec<f64>)>> = runs
        .iter()
        .enumerate()
        .map(|(ri, run)| match (&run.x_m, &run.y_m) {
            (Some(x), Some(y)) => Some(camera_polar(x, y, pivot, l + marker_of(ri))),
            _ => run
                .stretch_m
                .clone()
                .map(|r| (r, run.angle_rad.clone().unwrap_or_default())),
        })
        .collect();
    let stretch_runs: Vec<(&&Run, &[f64])> = runs
        .iter()
        .zip(&polar)
        .filter_map(|(r, pol)| pol.as_ref().map(|(s, _)| (r, s.as_slice())))
        .collect();
    let bob_start = match size {
        // A compact bob: centre a quarter of its size below the spring's end,
        // radius of gyration a quarter of its size (a ball: 0.32 of its diameter).
        Some(s) => (s / 4.0, m * (s / 4.0).powi(2)),
        None => bob_start,
    };
    let mut params = vec![0.0; specs.len()];
    for (j, spec) in specs.iter().enumerate() {
        params[j] = match (spec.name, given(spec.name)) {
            (_, Some(v)) => v,
            ("k", None) => {
                // Bounce frequency from the stretch spectrum: k = M omega_r^2.
                let (run, stretch) = stretch_runs.first().ok_or_else(|| {
                    IdentifyError::NoStart("k".into(), "no stretch channel to read the bounce frequency from; give [nominal] k_N_per_m or --start k=...".into())
                })?;
                let mut f =
                    dominant_frequency_hz(&run.time_s, stretch, (0.3, 10.0)).ok_or_else(|| {
                        IdentifyError::NoStart(
                            "k".into(),
                            "no bounce peak in the stretch spectrum".into(),
                        )
                    })?;
                // A camera track's stretch carries the swing's second
                // harmonic (the centrifugal pull and g (1 - cos theta)); a
                // wide swing makes it the strongest line.
                let swing = runs
                    .iter()
                    .zip(&polar)
                    .find(|(r, _)| r.name == run.name && r.is_camera())
                    .and_then(|(_, p)| p.as_ref())
                    .and_then(|(_, th)| dominant_frequency_hz(&run.time_s, th, (0.1, 10.0)));
                if let Some(fs) = swing {
                    if let Some(other) = bounce_beside_swing_harmonic(&run.time_s, stretch, f, fs) {
                        warnings.push(format!(
                            "the stretch's strongest line {f:.3} Hz of run {} is the swing's second harmonic \
                             (swing {fs:.3} Hz): k started from the next line, {other:.3} Hz",
                            run.name
                        ));
                        f = other;
                    }
                }
                warnings.push(format!(
                    "k started from the bounce frequency {f:.3} Hz of run {}",
                    run.name
                ));
                big_m * (std::f64::consts::TAU * f).powi(2)
            }
            ("Ft", None) => {
                let k = params[0];
                let r_mean = stretch_runs
                    .first()
                    .map(|(_, s)| median(s))
                    .ok_or_else(|| {
                        IdentifyError::NoStart(
                            "Ft".into(),
                            "no stretch channel; give [nominal] pretension_N".into(),
                        )
                    })?;
                (mu * g - k * r_mean).max(0.0)
            }
            // Light damping (time constant 60 s) as a neutral start off the bound.
            ("c_r", None) => 2.0 * big_m / 60.0,
            ("c_theta", None) => 2.0 * big_m * (l + 0.07).powi(2) / 60.0,
            ("tau_c", None) => 1e-4 * mu * g * (l + 0.07),
            // A linear spring is the neutral start of the cubic term.
            ("k3", None) => 0.0,
            // Drag whose energy time constant is 300 s at 1 m/s: M / (150 s x 1 m/s)
            // (c_d |v| plays the part of a viscous 2 M / tau).
            ("c_d", None) => big_m / 150.0,
            // A bob a few centimetres across, off the bounds (see bob_bounds).
            ("d_cm" | "d_h", None) => bob_start.0,
            ("I_cm" | "I_h", None) => bob_start.1,
            // A hook's friction: the bob's swing on it decays in about 60 s.
            ("c_h", None) => 2.0 * (m * bob_start.0.powi(2) + bob_start.1) / 60.0,
            ("m_s", None) => {
                // From the bounce frequency when k is known (M = k / omega_r^2),
                // else a light spring (5 % of the bob): either way off the bound.
                let known_k = given("k");
                let bounce = stretch_runs
                    .first()
                    .and_then(|(run, s)| dominant_frequency_hz(&run.time_s, s, (0.3, 10.0)));
                match (known_k, bounce) {
                    (Some(k), Some(f)) => {
                        (3.0 * (k / (std::f64::consts::TAU * f).powi(2) - m)).clamp(0.01 * m, m)
                    }
                    _ => 0.05 * m,
                }
            }
            (name, None) => {
                return Err(IdentifyError::NoStart(
                    name.into(),
                    "give it in rig.toml or with --start".into(),
                ))
            }
        };
    }
    let free: Vec<usize> = free_names
        .iter()
        .map(|n| model.param_index(n).expect("checked above"))
        .collect();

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
    let mut run_data = vec![];
    let mut quantised = vec![];
    for (ri, (run, pol)) in runs.iter().zip(&polar).enumerate() {
        let rs = model.static_stretch(&run_params(&params, bob_terms.as_ref(), run_bob[ri]));
        let mut channels = vec![];
        for name in run.channels() {
            let values = run.channel(name).expect("listed channel").to_vec();
            let sigma = match req.noise.get(&name) {
                Some(s) => *s,
                None => estimated_noise(&run.name, name, &values, &mut quantised)?,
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
        let known = &run.meta.initial;
        // The spring's (r, theta, r', theta'), then with the hinged bob its (phi, phi').
        let n_states = model.n_states();
        let mut initial = vec![0.0; n_states];
        initial[0] = rs;
        let mut initial_free = vec![true; n_states];
        for (i, ch) in [(0usize, Channel::Stretch), (1, Channel::Angle)] {
            // A camera run shows both coordinates through its track.
            let shown = match (run.is_camera(), pol) {
                (true, Some((r, th))) => Some(if i == 0 { r.as_slice() } else { th.as_slice() }),
                _ => run.channel(ch),
            };
            match shown {
                Some(y) => {
                    let (v, rate) = start_value_and_rate(&run.time_s, y);
                    initial[i] = v;
                    initial[i + 2] = rate;
                }
                None if i == 1 && run.theta_dot_rad_s.is_some() => {
                    // A gyroscope records the rate only: the angle starts
                    // from its integral about a swing centred on the vertical.
                    let w = run.theta_dot_rad_s.as_deref().expect("checked");
                    initial[1] = angle_from_rate(&run.time_s, w);
                    initial[3] = start_value_and_rate(&run.time_s, w).0;
                }
                None if i == 0 && run.theta_dot_rad_s.is_some() => {
                    // A rate record (a phone or rotary sensor on the bob,
                    // started by hand) begins at an arbitrary moment, so the
                    // bounce's state at its first sample is unknown. It is
                    // estimated through the bounce-swing coupling: holding it at
                    // rest at the static stretch biased c_theta 5 % low (tau_c
                    // 17 % high) on a simulated phone 10 ms after release
                    // (tests/suite/import_readers.rs), while estimating it
                    // recovers both.
                    warnings.push(format!(
                        "run {} has no stretch_m: its initial r and rate are estimated from the \
                         swing's rate through the bounce-swing coupling",
                        run.name
                    ));
                }
                None => {
                    // An unobserved coordinate starts at rest at equilibrium and is held.
                    initial_free[i] = false;
                    initial_free[i + 2] = false;
                    warnings.push(format!(
                        "run {} has no {ch}: its initial {} and rate are held at {}",
                        run.name,
                        ["r", "theta"][i],
                        if i == 0 { "the static stretch" } else { "zero" }
                    ));
                }
            }
        }
        if n_states == 6 {
            // The bob starts along the spring (what the first frames show of
            // both); held with the spring's angle when that is held.
            initial[4] = initial[1];
            initial[5] = initial[3];
            initial_free[4] = initial_free[1];
            initial_free[5] = initial_free[3];
        }
        let given = [
            known.r,
            known.theta,
            known.r_dot,
            known.theta_dot,
            known.phi,
            known.phi_dot,
        ];
        for (i, v) in given.iter().enumerate().take(n_states) {
            if let Some(v) = v {
                initial[i] = *v;
                initial_free[i] = false;
            }
        }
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

    let priors: Vec<Prior> = req
        .priors
        .iter()
        .filter_map(|(n, mean, sd)| {
            model.param_index(n).map(|param| Prior {
                param,
                mean: *mean,
                sd: *sd,
                given: vec![],
            })
        })
        .collect();
    if req.offsets
        && free_names.iter().any(|n| n == "Ft")
        && !priors
            .iter()
            .any(|p| specs[p.param].name == "Ft" || specs[p.param].name == "k")
        && runs.iter().any(|r| r.stretch_m.is_some())
    {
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
