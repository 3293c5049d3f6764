//! Start values from the data: the physical parameters from the runs'
//! frequencies and static stretch, each run's initial state from its first
//! samples.

use super::*;

/// The runs of a fit and, per run, the stretch and angle it shows (for start
/// values only; the fit compares the model with what was measured).
pub(super) struct Shown<'r, 'd> {
    pub(super) runs: &'r [&'d Run],
    pub(super) polar: &'r [Option<(Vec<f64>, Vec<f64>)>],
}

/// Every parameter's start: the value given (see `given_value`), else
/// physics from the data.
pub(super) fn start_params(
    model: &SpringPendulum,
    given: &dyn Fn(&str) -> Option<f64>,
    shown: &Shown,
    scales: &Scales,
    warnings: &mut Vec<String>,
) -> Result<Vec<f64>, IdentifyError> {
    let specs = model.parameters();
    let Scales {
        m,
        big_m,
        mu,
        g,
        l,
        bob_start,
    } = *scales;
    let stretch_runs: Vec<(&&Run, &[f64])> = shown
        .runs
        .iter()
        .zip(shown.polar)
        .filter_map(|(r, pol)| pol.as_ref().map(|(s, _)| (r, s.as_slice())))
        .collect();
    let mut params = vec![0.0; specs.len()];
    for (j, spec) in specs.iter().enumerate() {
        params[j] = match (spec.name, given(spec.name)) {
            (_, Some(v)) => v,
            ("k", None) => k_start(&stretch_runs, shown, big_m, warnings)?,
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
    Ok(params)
}

/// k from the bounce frequency of the first stretch channel: k = M omega_r^2.
fn k_start(
    stretch_runs: &[(&&Run, &[f64])],
    shown: &Shown,
    big_m: f64,
    warnings: &mut Vec<String>,
) -> Result<f64, IdentifyError> {
    let (run, stretch) = stretch_runs.first().ok_or_else(|| {
        IdentifyError::NoStart("k".into(), "no stretch channel to read the bounce frequency from; give [nominal] k_N_per_m or --start k=...".into())
    })?;
    let mut f = dominant_frequency_hz(&run.time_s, stretch, (0.3, 10.0)).ok_or_else(|| {
        IdentifyError::NoStart("k".into(), "no bounce peak in the stretch spectrum".into())
    })?;
    // A camera track's stretch carries the swing's second
    // harmonic (the centrifugal pull and g (1 - cos theta)); a
    // wide swing makes it the strongest line.
    let swing = shown
        .runs
        .iter()
        .zip(shown.polar)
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
    Ok(big_m * (std::f64::consts::TAU * f).powi(2))
}

/// A run's initial state and which of its components are estimated: from
/// its first samples, else held at rest at equilibrium; a value the run's
/// metadata gives is held.
pub(super) fn initial_state(
    model: &SpringPendulum,
    run: &Run,
    pol: Option<&(Vec<f64>, Vec<f64>)>,
    rs: f64,
    warnings: &mut Vec<String>,
) -> (Vec<f64>, Vec<bool>) {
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
    (initial, initial_free)
}
