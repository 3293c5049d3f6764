//! Why energy moves between bounce and swing, and for which bob masses: the
//! autoparametric (2:1) resonance of the spring pendulum, on top of a fitted
//! (or given) model.
//!
//! - the resonance condition: the bob mass at which omega_r = 2 omega_theta,
//!   the rig's frequency ratio and detuning, each with the fit's covariance
//!   carried through ([`uncertainty`]);
//! - the mass band per bounce amplitude from the exact Floquet monodromy of the
//!   swing along the exact bounce orbit, undamped and with the pivot's viscous
//!   damping, with the slack-spring limit and the classic formulas beside it
//!   ([`floquet`]);
//! - predicted (simulated) and measured exchange per run ([`exchange`]).
//!
//! Numbers only: the sentences and figures are in `report::resonance`.

pub mod exchange;
pub mod fitfile;
pub mod floquet;
mod locked;
mod types;
pub mod uncertainty;

pub use types::*;

use crate::model::{Model, SpringPendulum};
use crate::sim::{simulate, DryFriction, IntegrationError, Tolerances};
use exchange::{ExchangeEvidence, ExchangeOptions, ExchangeTrace, StateSeries};
use floquet::{Band, Damping};
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;
use uncertainty::{Covariance, Estimate};

/// Version of the `resonance.json` layout.
pub const SCHEMA_VERSION: u32 = 1;

/// Bounce amplitudes [m] of the mass band when none are asked for.
pub const DEFAULT_AMPLITUDES_M: [f64; 3] = [0.01, 0.02, 0.04];

/// The analysis input for a dataset and a fit of it: every run with an angle
/// record, released from the fit's initial state where the fit has one (else
/// from the record and the run's declared initial values). Also a note for
/// each run left out.
pub fn input_from_dataset(
    ds: &crate::data::Dataset,
    fitted: &fitfile::FittedModel,
    amplitudes_m: &[f64],
    tongue_points: usize,
) -> (ResonanceInput, Vec<String>) {
    let mut notes = vec![];
    let mut runs = vec![];
    for run in &ds.runs {
        let Some(angle) = &run.angle_rad else {
            notes.push(format!(
                "run {}: no angle record, so no swing energy",
                run.name
            ));
            continue;
        };
        let i = &run.meta.initial;
        runs.push(RunInput {
            name: run.name.clone(),
            record: Some(Record {
                time_s: run.time_s.clone(),
                stretch_m: run.stretch_m.clone(),
                angle_rad: angle.clone(),
            }),
            initial: fitted
                .initial_states
                .get(&run.name)
                .map(|x| (*x, InitialSource::Fit)),
            declared: [i.r, i.theta, i.r_dot, i.theta_dot],
            duration_s: 0.0,
        });
    }
    (
        ResonanceInput {
            model: fitted.model.clone(),
            params: fitted.params.clone(),
            covariance: fitted.covariance.clone(),
            amplitudes_m: amplitudes_m.to_vec(),
            runs,
            tongue_points,
        },
        notes,
    )
}

/// Why the resonance analysis could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ResonanceError {
    /// The model has no such parameter (the analysis needs it).
    #[error("the model has no parameter '{0}'")]
    MissingParameter(&'static str),
    /// No bob mass puts the rig at 2:1.
    #[error("no bob mass brings this spring to omega_r = 2 omega_theta: {reason}")]
    NoResonantMass {
        /// Why.
        reason: String,
    },
    /// The bounce orbit could not be followed.
    #[error("bounce of amplitude {amplitude_m} m: {reason}")]
    Orbit {
        /// Amplitude [m].
        amplitude_m: f64,
        /// Why.
        reason: String,
    },
    /// An integration failed.
    #[error(transparent)]
    Integration(#[from] IntegrationError),
    /// A fit result file is unreadable or inconsistent.
    #[error("{path}: {reason}")]
    FitFile {
        /// File.
        path: PathBuf,
        /// Problem.
        reason: String,
    },
    /// A requested amplitude is not a positive length.
    #[error("amplitude {0} m: amplitudes must be positive and finite")]
    BadAmplitude(f64),
}

fn get(model: &SpringPendulum, p: &[f64], name: &str) -> f64 {
    model.param_index(name).map_or(0.0, |i| p[i])
}

/// Tolerances of the run simulations.
const RUN_TOL: Tolerances = Tolerances {
    rtol: 1e-10,
    atol: 1e-13,
    max_steps: 5_000_000,
    dry_friction: DryFriction::Smooth,
    deadline: None,
    step_budget: crate::sim::StepBudget::DEFAULT,
};

/// Simulate a run from its initial state over `times` and return the states.
pub fn simulate_states(
    model: &SpringPendulum,
    p: &[f64],
    x0: &[f64; 4],
    times: &[f64],
) -> Result<StateSeries, IntegrationError> {
    let traj = simulate(model, p, x0, times[0], times, &RUN_TOL, None)?;
    Ok(StateSeries {
        time_s: times.to_vec(),
        r: traj.series(0),
        theta: traj.series(1),
        r_dot: Some(traj.series(2)),
        theta_dot: traj.series(3),
    })
}

/// The state series a recording gives: local quadratics for values and rates
/// (half-width 1/25 of the swing period), the static stretch where no stretch
/// was recorded. Also the mean energy the angle noise adds to the swing
/// energy [J]: a least-squares quadratic through N samples spread over ±h
/// leaves noise sd 1.5 sigma/sqrt(N) in the value and sigma sqrt(3/N)/h in the
/// slope (sigma: the record's noise floor).
pub fn measured_states(
    model: &SpringPendulum,
    p: &[f64],
    record: &Record,
    omega_theta: f64,
) -> (StateSeries, f64) {
    let rs = model.static_stretch(p);
    let half = std::f64::consts::TAU / omega_theta / 25.0;
    let (theta, theta_dot) = exchange::local_quadratic(&record.time_s, &record.angle_rad, half);
    let (r, r_dot) = match &record.stretch_m {
        Some(s) => {
            let (v, d) = exchange::local_quadratic(&record.time_s, s, half);
            (v, Some(d))
        }
        None => (vec![rs; record.time_s.len()], None),
    };
    let t = &record.time_s;
    let dt = crate::signal::median(&t.windows(2).map(|w| w[1] - w[0]).collect::<Vec<_>>());
    let n_window = (2.0 * half / dt).floor() + 1.0;
    let sigma = crate::signal::noise_floor(t, &record.angle_rad).unwrap_or(0.0);
    let sd_value = 1.5 * sigma / n_window.sqrt();
    let sd_rate = sigma * (3.0 / n_window).sqrt() / half;
    let big_m = get(model, p, "m") + get(model, p, "m_s") / 3.0;
    let mu = get(model, p, "m") + get(model, p, "m_s") / 2.0;
    let len = get(model, p, "l") + rs;
    let noise_energy = 0.5 * big_m * len * len * sd_rate * sd_rate
        + 0.5 * mu * get(model, p, "g") * len * sd_value * sd_value;
    (
        StateSeries {
            time_s: record.time_s.clone(),
            r,
            theta,
            r_dot,
            theta_dot,
        },
        noise_energy,
    )
}

/// Standard deviation of the measured exchange period when the record gets
/// fresh noise of its own noise-floor level added (16 replicates, a fixed
/// seed): the scatter the noise gives the maxima times. `None` when a
/// replicate finds a different number of spacings.
fn noise_scatter(
    model: &SpringPendulum,
    p: &[f64],
    record: &Record,
    omega_theta: f64,
    options: &dyn Fn(&[f64], f64) -> ExchangeOptions,
    spacings: usize,
) -> Option<f64> {
    use rand_chacha::rand_core::SeedableRng;
    use rand_distr::Distribution;
    let t = &record.time_s;
    let sd_angle = crate::signal::noise_floor(t, &record.angle_rad)?;
    let sd_stretch = record
        .stretch_m
        .as_ref()
        .and_then(|s| crate::signal::noise_floor(t, s));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2017);
    let unit = rand_distr::StandardNormal;
    let mut periods = vec![];
    for _ in 0..16 {
        let mut noisy = record.clone();
        for v in noisy.angle_rad.iter_mut() {
            let z: f64 = unit.sample(&mut rng);
            *v += sd_angle * z;
        }
        if let (Some(s), Some(sd)) = (noisy.stretch_m.as_mut(), sd_stretch) {
            for v in s.iter_mut() {
                let z: f64 = unit.sample(&mut rng);
                *v += sd * z;
            }
        }
        let (states, noise) = measured_states(model, p, &noisy, omega_theta);
        let (value, _, n) = exchange::analyse(model, p, &states, &options(p, noise)).period?;
        if n != spacings {
            return None;
        }
        periods.push(value);
    }
    let mean = periods.iter().sum::<f64>() / periods.len() as f64;
    let var = periods.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (periods.len() - 1) as f64;
    Some(var.sqrt())
}

/// Value and rate at the first sample from a harmonic fit c + A cos(w t) +
/// B sin(w t) over half a period pi/w (after a 5-sample running median against
/// drop-outs): over half a period the noise averages out, where a short
/// polynomial at the start would turn it into a large rate, and the amplitude
/// has little time to change. A known rate is held (B = rate/w).
pub fn release_from_record(
    t: &[f64],
    y: &[f64],
    omega: f64,
    known_rate: Option<f64>,
) -> (f64, f64) {
    let clean = exchange::running_median(y, 5);
    let end = t.partition_point(|&s| s - t[0] <= std::f64::consts::PI / omega);
    let cols = if known_rate.is_some() { 2 } else { 3 };
    if end < cols + 2 {
        return crate::fit::identify::start_value_and_rate(t, y);
    }
    let b_known = known_rate.map(|v| v / omega);
    let mut a = nalgebra::DMatrix::<f64>::zeros(end, cols);
    let mut rhs = nalgebra::DVector::<f64>::zeros(end);
    for k in 0..end {
        let tau = t[k] - t[0];
        let (sn, cs) = (omega * tau).sin_cos();
        a[(k, 0)] = 1.0;
        a[(k, 1)] = cs;
        rhs[k] = clean[k] - b_known.map_or(0.0, |b| b * sn);
        if cols == 3 {
            a[(k, 2)] = sn;
        }
    }
    match a.svd(true, true).solve(&rhs, 1e-12) {
        Ok(c) => {
            let b = b_known.unwrap_or_else(|| c[2]);
            (c[0] + c[1], omega * b)
        }
        Err(_) => crate::fit::identify::start_value_and_rate(t, y),
    }
}

fn percent_off(value: f64, reference: f64) -> f64 {
    100.0 * (value - reference) / reference
}

/// Run the whole analysis.
pub fn analyse(input: &ResonanceInput) -> Result<Resonance, ResonanceError> {
    if let Some(locked) = locked::locked(input) {
        return locked::analyse_locked(input, &locked);
    }
    let model = &input.model;
    let p = &input.params;
    let cov = input.covariance.as_ref();
    for &a in &input.amplitudes_m {
        if !(a > 0.0 && a.is_finite()) {
            return Err(ResonanceError::BadAmplitude(a));
        }
    }
    let im = floquet::mass_index(model)?;
    let mass = p[im];
    let mut notes = vec![];

    let est = |unit: &str, f: &dyn Fn(&[f64]) -> Option<f64>| {
        Covariance::estimate(cov, p, unit, f).unwrap_or_else(|| Estimate::new(f64::NAN, None, unit))
    };
    let rs = est("m", &|q| Some(model.static_stretch(q)));
    let omega_r = est("rad/s", &|q| Some(model.linear_frequencies(q).0));
    let omega_theta = est("rad/s", &|q| Some(model.linear_frequencies(q).1));
    let ratio = est("", &|q| {
        let (a, b) = model.linear_frequencies(q);
        Some(a / b)
    });
    let detuning = est("rad/s", &|q| {
        let (a, b) = model.linear_frequencies(q);
        Some(a - 2.0 * b)
    });
    // Fails with the reason when no mass reaches 2:1.
    floquet::resonant_mass(model, p)?;
    let mu_star = est("kg", &|q| floquet::resonant_mass(model, q).ok());

    // Mass bands at the requested amplitudes.
    let undamped_p = floquet::band_parameters(model, p, Damping::Undamped);
    // Each band, tongue point and run is independent: computed in parallel,
    // collected in order (and the first failure in that order reported), so
    // the result does not depend on the threads.
    let bands = input
        .amplitudes_m
        .par_iter()
        .map(|&a| band_out(model, p, cov, a, mass))
        .collect::<Vec<_>>()
        .into_iter()
        .collect::<Result<Vec<_>, _>>()?;
    let has_ct = model.param_index("c_theta").is_some();
    let threshold = if has_ct {
        let q = floquet::band_parameters(model, p, Damping::PivotViscous);
        let m_star = floquet::resonant_mass(model, &q)?;
        let at_star = floquet::with_mass(model, &q, m_star);
        let zeta = floquet::swing_damping_ratio(model, &at_star);
        let len = get(model, &q, "l") + model.static_stretch(&at_star);
        let classic = 4.0 * zeta / 3.0 * len;
        let floquet_m = floquet::threshold_amplitude(model, p)?;
        Some(Threshold {
            c_theta: get(model, p, "c_theta"),
            zeta_theta: zeta,
            floquet_m,
            classic_m: classic,
            classic_off_percent: floquet_m
                .filter(|v| *v > 0.0)
                .map(|v| percent_off(classic, v)),
        })
    } else {
        None
    };
    if has_ct {
        notes.push("The damped band carries the pivot's viscous torque c_theta only: dry friction tau_c has no linearisation at rest (it holds an infinitesimal swing still), and the bounce is held at its amplitude (c_r off) so that its orbit is periodic.".into());
    }
    if model.param_index("c_r").is_some() || model.param_index("tau_c").is_some() {
        notes.push("Predicted runs are simulated with every fitted term, damping and dry friction included.".into());
    }
    if model.param_index("k3").is_some() {
        notes.push("The spring's cubic term k3 is kept everywhere: in the bounce orbit (no longer harmonic) and in the resonant mass (tangent stiffness).".into());
    }
    notes.push("Precession of the swing plane is not observable: the hinged potentiometer keeps the rig planar.".into());

    // Tongue figure: amplitudes up to the largest asked for or released.
    let mut tongue = vec![];
    if input.tongue_points > 0 {
        let m_star = floquet::resonant_mass(model, &undamped_p)?;
        let rs_star = model.static_stretch(&floquet::with_mass(model, &undamped_p, m_star));
        let mut a_max = input.amplitudes_m.iter().copied().fold(0.0, f64::max);
        for run in &input.runs {
            if let Some((x0, _)) = run.initial {
                let rs_run = model.static_stretch(p);
                a_max = a_max.max((x0[0] - rs_run).abs());
            }
        }
        let a_max = (1.1 * a_max).min(0.95 * rs_star).max(1e-4);
        tongue = (1..=input.tongue_points)
            .into_par_iter()
            .map(|i| {
                let a = a_max * i as f64 / input.tongue_points as f64;
                Ok(TonguePoint {
                    amplitude_m: a,
                    undamped: floquet::mass_band(model, p, a, Damping::Undamped)?,
                    damped: if has_ct {
                        floquet::mass_band(model, p, a, Damping::PivotViscous)?
                    } else {
                        None
                    },
                    classic: floquet::classic_band(model, p, a, Damping::Undamped)?,
                    slack_mass_kg: floquet::slack_mass(model, &undamped_p, a),
                })
            })
            .collect::<Vec<_>>()
            .into_iter()
            .collect::<Result<Vec<_>, ResonanceError>>()?;
    }

    // Runs.
    let mut runs = vec![];
    let mut traces = vec![];
    let analysed: Vec<_> = input
        .runs
        .par_iter()
        .map(|run| run_out(model, p, cov, run, omega_theta.value))
        .collect();
    for (run, analysed) in input.runs.iter().zip(analysed) {
        match analysed {
            Ok((out, tr)) => {
                runs.push(out);
                traces.push(tr);
            }
            Err(e) => notes.push(format!("run {}: not analysed ({e})", run.name)),
        }
    }
    if cov.is_some() {
        notes.push("Intervals: the fit's covariance of its free parameters carried through by the delta method (central differences of one standard error); the fitted initial states' uncertainty is not in the fit file and is left out.".into());
    } else {
        notes.push("No fit behind these parameters: values only, no intervals.".into());
    }

    let specs = model.parameters();
    let report = ResonanceReport {
        schema_version: SCHEMA_VERSION,
        kind: crate::estimate::DocumentKind::Resonance,
        model: model.name(),
        parameters: specs
            .iter()
            .zip(p)
            .map(|(s, v)| (s.name.to_string(), *v))
            .collect(),
        mass_kg: mass,
        static_stretch_m: rs,
        omega_r_rad_s: omega_r,
        omega_theta_rad_s: omega_theta,
        frequency_ratio: ratio,
        detuning_rad_s: detuning,
        mu_star_kg: mu_star,
        mu_star_closed_form_kg: floquet::resonant_mass_closed_form(model, p),
        mass_band_kg: bands,
        threshold_amplitude: threshold,
        runs,
        notes,
    };
    Ok(Resonance {
        report,
        tongue,
        traces,
    })
}

/// The band at one amplitude with delta-method intervals on its edges.
fn band_out(
    model: &SpringPendulum,
    p: &[f64],
    cov: Option<&Covariance>,
    a: f64,
    mass: f64,
) -> Result<BandOut, ResonanceError> {
    let undamped = floquet::mass_band(model, p, a, Damping::Undamped)?;
    let slack = floquet::slack_mass(
        model,
        &floquet::band_parameters(model, p, Damping::Undamped),
        a,
    );
    let damped = if model.param_index("c_theta").is_some() {
        floquet::mass_band(model, p, a, Damping::PivotViscous)?
    } else {
        None
    };
    let classic = floquet::classic_band(model, p, a, Damping::Undamped)?;
    let inside = |b: &Band| mass >= b.lo && mass <= b.hi;
    // Edge intervals: an instability edge m_e solves margin(m_e, p) = 0, so
    // dm_e/dp = -(d margin/dp)/(d margin/dm) (implicit function theorem); one
    // Newton step from m_e at perturbed parameters is that linearisation.
    let margin = |q: &[f64], m: f64| -> Option<f64> {
        let qq = floquet::band_parameters(model, q, Damping::Undamped);
        floquet::swing_monodromy(model, &floquet::with_mass(model, &qq, m), a)
            .ok()
            .map(|mono| mono.margin())
    };
    let edge = |m_e: f64, slack_edge: bool| -> Option<Estimate> {
        if slack_edge {
            return Covariance::estimate(cov, p, "kg", |q| {
                floquet::slack_mass(
                    model,
                    &floquet::band_parameters(model, q, Damping::Undamped),
                    a,
                )
            });
        }
        let h = 1e-5 * m_e;
        let slope = (margin(p, m_e + h)? - margin(p, m_e - h)?) / (2.0 * h);
        Covariance::estimate(cov, p, "kg", |q| Some(m_e - margin(q, m_e)? / slope)).map(|mut e| {
            // The Newton step at p itself returns m_e up to the root's tolerance.
            e.value = m_e;
            if let (Some(se), Some(ci)) = (e.std_err, e.ci95.as_mut()) {
                *ci = [m_e - 1.96 * se, m_e + 1.96 * se];
            }
            e
        })
    };
    let (lo, hi) = match &undamped {
        Some(b) => (edge(b.lo, b.slack_limited), edge(b.hi, false)),
        None => (None, None),
    };
    Ok(BandOut {
        amplitude_m: a,
        lo,
        hi,
        slack_limited: undamped.is_some_and(|b| b.slack_limited),
        slack_mass_kg: slack,
        peak_growth_rate_per_s: undamped.map(|b| b.peak_growth_rate_per_s),
        peak_mass_kg: undamped.map(|b| b.peak_mass_kg),
        rig_mass_inside: undamped.as_ref().is_some_and(inside),
        damped: damped.map(|b| SimpleBand {
            lo: b.lo,
            hi: b.hi,
            slack_limited: b.slack_limited,
            rig_mass_inside: inside(&b),
        }),
        classic: classic.map(|(lo, hi)| ClassicBand {
            lo,
            hi,
            lo_off_percent: undamped
                .filter(|b| !b.slack_limited)
                .map(|b| percent_off(lo, b.lo)),
            hi_off_percent: undamped.map(|b| percent_off(hi, b.hi)),
        }),
    })
}

/// Predicted and measured exchange of one run.
fn run_out(
    model: &SpringPendulum,
    p: &[f64],
    cov: Option<&Covariance>,
    run: &RunInput,
    omega_theta: f64,
) -> Result<(RunOut, RunTraces), ResonanceError> {
    let rs = model.static_stretch(p);
    let (x0, source) = match (&run.initial, &run.record) {
        (Some(init), _) => *init,
        (None, Some(rec)) => {
            let (wr, wt) = model.linear_frequencies(p);
            let d = run.declared;
            let (th, thd) = release_from_record(&rec.time_s, &rec.angle_rad, wt, d[3]);
            let (r, rd) = rec
                .stretch_m
                .as_ref()
                .map_or((rs, 0.0), |s| release_from_record(&rec.time_s, s, wr, d[2]));
            (
                [
                    d[0].unwrap_or(r),
                    d[1].unwrap_or(th),
                    d[2].unwrap_or(rd),
                    d[3].unwrap_or(thd),
                ],
                InitialSource::Record,
            )
        }
        (None, None) => {
            return Err(ResonanceError::Orbit {
                amplitude_m: f64::NAN,
                reason: "a release without a record needs an initial state".into(),
            })
        }
    };
    let times: Vec<f64> = match &run.record {
        Some(rec) => rec.time_s.clone(),
        None => {
            let n = (run.duration_s * 100.0).round().max(2.0) as usize;
            (0..=n).map(|i| i as f64 / 100.0).collect()
        }
    };
    let options = |q: &[f64], noise_energy_j: f64| ExchangeOptions {
        omega_theta: model.linear_frequencies(q).1,
        c_r: get(model, q, "c_r"),
        big_m: get(model, q, "m") + get(model, q, "m_s") / 3.0,
        release: x0,
        noise_energy_j,
    };
    let predict = |q: &[f64]| -> Result<ExchangeTrace, IntegrationError> {
        let states = simulate_states(model, q, &x0, &times)?;
        Ok(exchange::analyse(model, q, &states, &options(q, 0.0)))
    };
    let states = simulate_states(model, p, &x0, &times)?;
    let predicted = exchange::analyse(model, p, &states, &options(p, 0.0));
    let mut run_notes = vec![];
    {
        let r_min = states.r.iter().copied().fold(f64::INFINITY, f64::min);
        if r_min < 0.0 {
            run_notes.push(format!(
                "run {}: the predicted stretch reaches {:.1} mm, below zero: the spring would go slack, which the model's spring law does not describe",
                run.name,
                r_min * 1000.0
            ));
        }
    }
    let measured = run.record.as_ref().map(|rec| {
        let (states, noise) = measured_states(model, p, rec, omega_theta);
        exchange::analyse(model, p, &states, &options(p, noise))
    });

    let predicted_period = predicted.period.map(|(value, _, count)| {
        // The delta method needs the same maxima at the perturbed parameters.
        let se = cov.and_then(|c| {
            c.propagate(p, |q| {
                let tr = predict(q).ok()?;
                let (v, _, n) = tr.period?;
                (n == count).then_some(v)
            })
        });
        Estimate::new(value, se, "s")
    });
    let measured_period = measured.as_ref().and_then(|m| {
        m.period.map(|(value, se, n)| {
            // One spacing has no spread: the interval then comes from how far
            // the recording's noise moves the maxima times.
            let se = se.or_else(|| {
                run.record
                    .as_ref()
                    .and_then(|rec| noise_scatter(model, p, rec, omega_theta, &options, n))
            });
            let mut e = Estimate::new(value, se, "s");
            if let (Some(se), Some(ci), true) = (se, e.ci95.as_mut(), n >= 2) {
                // Few spacings: Student's t, not the normal quantile.
                let t = crate::dist::t975(n.saturating_sub(1));
                *ci = [value - t * se, value + t * se];
            }
            e
        })
    });
    let a0 = (x0[0] - rs).abs();
    let len = get(model, p, "l") + rs;
    let x_rel = a0 / len;
    let seed = predicted.release_swing_rad;
    let arg = 4.0 * std::f64::consts::SQRT_2 * x_rel / seed;
    let classic = (seed > 0.0 && arg > std::f64::consts::E)
        .then(|| 8.0 / (3.0 * omega_theta * x_rel) * arg.ln());
    let range = |tr: &ExchangeTrace| SwingRange {
        negative: tr.theta_range_rad.0,
        positive: tr.theta_range_rad.1,
    };
    let pv = predicted_period.as_ref().map(|e| e.value);
    // Without a stretch record only a growing swing shows an exchange: a
    // record that shows none cannot tell, so the verdict is the model's.
    let exchange_measured = measured.as_ref().and_then(|m| {
        (m.bounce_energy_j.is_some() || m.evidence.exchange).then_some(m.evidence.exchange)
    });
    if measured.is_some() && exchange_measured.is_none() {
        run_notes.push(format!(
            "run {}: no stretch record and the swing did not grow, so the record cannot show an exchange; the verdict is the model's",
            run.name
        ));
    }
    let out = RunOut {
        run: run.name.clone(),
        exchange: exchange_measured.unwrap_or(predicted.evidence.exchange),
        exchange_predicted: Some(predicted.evidence.exchange),
        exchange_measured,
        exchange_period_s: PeriodOut {
            classic_off_percent: classic.zip(pv).map(|(c, v)| percent_off(c, v)),
            measured_off_percent: measured_period
                .as_ref()
                .zip(pv)
                .map(|(m, v)| percent_off(m.value, v)),
            predicted: predicted_period,
            measured: measured_period,
            classic_small_seed: classic,
        },
        max_swing_rad: MaxSwingOut {
            predicted: Some(range(&predicted)),
            measured: measured.as_ref().map(range),
        },
        release: ReleaseOut {
            r_m: x0[0],
            theta_rad: x0[1],
            bounce_amplitude_m: a0,
            swing_amplitude_rad: seed,
            source,
        },
        envelope_maxima: [
            Some(predicted.maxima_s.len()),
            measured.as_ref().map(|m| m.maxima_s.len()),
        ],
        evidence_predicted: Some(predicted.evidence),
        evidence_measured: measured.as_ref().map(|m| m.evidence),
        notes: run_notes,
    };
    Ok((
        out,
        RunTraces {
            run: run.name.clone(),
            predicted: Some(predicted),
            measured,
        },
    ))
}
