//! Start values checked against the record, and restarts when they fail.
//!
//! A camera run's fit starts from what its first frames show (the polar
//! track, velocities from a local quadratic) and from k read off the bounce
//! line. Horizon continuation keeps that start in its basin as long as the
//! first window is explained; when it is not (a wrong line taken for the
//! bounce, a state read from frames that were not free motion), the fit can
//! end in a fold of the cost surface that explains the record on average and
//! its first cycle not at all. So after the fit the first swing cycle is
//! checked: its weighted residuals' RMS must be within
//! [`FIRST_CYCLE_FACTOR`] of the whole record's (or at noise level, below
//! [`FIRST_CYCLE_NOISE_RMS`]), and the fitted initial angle within
//! [`START_ANGLE_RAD`] of what the first frames show. When it is not, the fit is restarted from
//! other phases of the initial state (at rest; the rates reversed) and from
//! the bounce line's harmonics (k for half and twice the frequency), and
//! the fit with the least objective is kept. Every start tried is reported,
//! with how many of them reached the kept solution.

use super::*;
use crate::fit::dynamic::{DynamicProblem, MultiStart, StartTried};
use crate::fit::LeastSquaresProblem;

/// The first cycle follows the fit when its weighted-residual RMS is at most
/// this many times the whole record's.
pub const FIRST_CYCLE_FACTOR: f64 = 2.0;

/// ... or at most this (three noise sigmas RMS: a first cycle at noise level).
pub const FIRST_CYCLE_NOISE_RMS: f64 = 3.0;

/// Largest difference [rad] between a camera run's fitted initial angle and
/// the angle its first frames show (the polar track's local quadratic) for
/// the fit to count as following its start.
pub const START_ANGLE_RAD: f64 = 0.05;

/// Largest |fitted - shown| initial angle over the camera runs whose angle
/// was estimated from their first frames.
fn start_angle_miss(setup: &FitSetup, fit: &DynamicFit) -> f64 {
    setup
        .runs
        .iter()
        .zip(&fit.initial_states)
        .filter(|(r, _)| {
            r.initial_free.get(1) == Some(&true)
                && r.channels
                    .iter()
                    .any(|c| c.observes == Observation::MarkerX)
        })
        .map(|(r, x)| (x[1] - r.initial[1]).abs())
        .fold(0.0, f64::max)
}

/// Two starts agree when their objectives differ by less than this fraction
/// (and by less than one chi-square unit, whichever is larger) and their k by
/// less than [`AGREE_K`].
pub const AGREE_OBJECTIVE: f64 = 1e-4;

/// Relative difference of k within which two starts agree.
pub const AGREE_K: f64 = 1e-3;

/// Weighted-residual RMS over the first swing cycle of every run and over
/// the whole records, at the fit's solution.
fn first_cycle_rms(
    model: &SpringPendulum,
    fit: &DynamicFit,
    tol: &crate::sim::Tolerances,
) -> Option<(f64, f64, f64)> {
    let (_, omega_theta) = model.linear_frequencies(&fit.params);
    let cycle = std::f64::consts::TAU / omega_theta;
    if !cycle.is_finite() {
        return None;
    }
    let problem = DynamicProblem::new(model, &fit.solved, f64::INFINITY, *tol);
    let eval = problem.evaluate(&problem.start(), false).ok()?;
    let r = eval.residuals.as_slice();
    let (mut first, mut n_first, mut all, mut n_all) = (0.0, 0usize, 0.0, 0usize);
    let mut row = 0;
    for run in &fit.solved.runs {
        let n = run.time_s.len();
        for _ in &run.channels {
            for (k, v) in r[row..row + n].iter().enumerate() {
                if run.time_s[k] - run.time_s[0] <= cycle {
                    first += v * v;
                    n_first += 1;
                }
                all += v * v;
                n_all += 1;
            }
            row += n;
        }
    }
    (n_first > 0 && n_all > 0).then(|| {
        (
            (first / n_first as f64).sqrt(),
            (all / n_all as f64).sqrt(),
            cycle,
        )
    })
}

/// The other starts: (label, setup).
fn other_starts(model: &SpringPendulum, setup: &FitSetup) -> Vec<(String, FitSetup)> {
    let mut out = vec![];
    let k_free = model.param_index("k").filter(|j| setup.free.contains(j));
    if let Some(j) = k_free {
        // The line read as the bounce may be its harmonic or subharmonic.
        for (label, factor) in [
            ("k for half the bounce frequency", 0.25),
            ("k for twice the bounce frequency", 4.0),
        ] {
            let mut s = setup.clone();
            s.params[j] *= factor;
            // The pre-tension keeps the static stretch the record shows.
            if let Some(f) = model.param_index("Ft").filter(|f| s.free.contains(f)) {
                let rs = model.static_stretch(&setup.params);
                let mu_g = setup.params[j] * rs + setup.params[f];
                s.params[f] = (mu_g - s.params[j] * rs).max(0.0);
            }
            out.push((label.to_string(), s));
        }
    }
    let mut at_rest = setup.clone();
    let mut reversed = setup.clone();
    for (a, b) in at_rest.runs.iter_mut().zip(reversed.runs.iter_mut()) {
        for i in [2usize, 3] {
            if a.initial_free.get(i) == Some(&true) {
                a.initial[i] = 0.0;
                b.initial[i] = -b.initial[i];
            }
        }
    }
    out.push(("released at rest (rates zero)".into(), at_rest));
    out.push(("rates reversed".into(), reversed));
    out
}

fn k_of(model: &SpringPendulum, fit: &DynamicFit) -> f64 {
    model.param_index("k").map_or(f64::NAN, |j| fit.params[j])
}

fn row(
    label: &str,
    model: &SpringPendulum,
    start: &FitSetup,
    fit: &Result<DynamicFit, FitError>,
    tol: &crate::sim::Tolerances,
) -> StartTried {
    let k_start = model.param_index("k").map_or(f64::NAN, |j| start.params[j]);
    match fit {
        Ok(f) => {
            let rms = first_cycle_rms(model, f, tol);
            StartTried {
                label: label.to_string(),
                k_start,
                k: k_of(model, f),
                objective: 2.0 * f.result.robust_cost,
                reduced_chi_square: f.stages.last().map_or(f64::NAN, |s| s.reduced_chi_square),
                first_cycle_rms: rms.map_or(f64::NAN, |r| r.0),
                record_rms: rms.map_or(f64::NAN, |r| r.1),
                converged: f.result.converged,
                failed: None,
                agrees: false,
                chosen: false,
            }
        }
        Err(e) => StartTried {
            label: label.to_string(),
            k_start,
            k: f64::NAN,
            objective: f64::NAN,
            reduced_chi_square: f64::NAN,
            first_cycle_rms: f64::NAN,
            record_rms: f64::NAN,
            converged: false,
            failed: Some(e.to_string()),
            agrees: false,
            chosen: false,
        },
    }
}

/// Fit from the prepared start; for camera runs check the first cycle and
/// restart when the fit does not follow it (see the module's rule).
pub(super) fn fit_checked(
    model: &SpringPendulum,
    setup: &FitSetup,
    options: &DynamicOptions,
) -> Result<DynamicFit, FitError> {
    let first = fit_dynamic(model, setup, options)?;
    let camera = setup.runs.iter().any(|r| {
        r.channels
            .iter()
            .any(|c| c.observes == Observation::MarkerX)
    });
    if !camera {
        return Ok(first);
    }
    let tol = options.tol;
    let check = first_cycle_rms(model, &first, &tol);
    let follows = check
        .is_none_or(|(f, a, _)| f <= FIRST_CYCLE_NOISE_RMS || f <= FIRST_CYCLE_FACTOR * a)
        && start_angle_miss(setup, &first) <= START_ANGLE_RAD;
    let first_result = Ok(first);
    let mut rows = vec![row(
        "from the first frames and the bounce line",
        model,
        setup,
        &first_result,
        &tol,
    )];
    let mut fits = vec![first_result];
    if !follows {
        for (label, start) in other_starts(model, setup) {
            let f = fit_dynamic(model, &start, options);
            rows.push(row(&label, model, &start, &f, &tol));
            fits.push(f);
        }
    }
    // The least objective among the fits that ran (the first one always did).
    let best = (0..fits.len())
        .filter(|&i| fits[i].is_ok())
        .min_by(|&a, &b| rows[a].objective.total_cmp(&rows[b].objective))
        .unwrap_or(0);
    let (best_obj, best_k) = (rows[best].objective, rows[best].k);
    for r in rows.iter_mut() {
        r.agrees = (r.objective - best_obj).abs() <= (AGREE_OBJECTIVE * best_obj).max(1.0)
            && ((r.k - best_k).abs() <= AGREE_K * best_k.abs() || !best_k.is_finite());
    }
    rows[best].chosen = true;
    let agreed = rows.iter().filter(|r| r.agrees).count();
    let mut chosen = fits.swap_remove(best).expect("the chosen fit ran");
    chosen.multistart = Some(MultiStart {
        first_cycle_s: check.map_or(f64::NAN, |c| c.2),
        first_cycle_followed: follows,
        agreed,
        starts: rows,
    });
    Ok(chosen)
}
