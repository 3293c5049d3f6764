//! The stages run for every candidate: fit and predict every run, analyse
//! each channel against the adequacy rules, diagnose the misfit, and the plain
//! least-squares refit that checks a robust loss.

use super::candidates::warm_start;
use super::*;
use crate::data::Channel;

/// A channel of a fitted run: what was measured, what the model predicts.
pub(super) struct FittedChannel {
    pub(super) name: Channel,
    pub(super) measured: Vec<f64>,
    pub(super) predicted: Vec<f64>,
    pub(super) sigma: f64,
}

/// A fitted run.
pub(super) struct FittedRun {
    pub(super) name: String,
    pub(super) time_s: Vec<f64>,
    pub(super) channels: Vec<FittedChannel>,
}

pub(super) struct Solved {
    pub(super) summary: FitSummary,
    pub(super) runs: Vec<FittedRun>,
    /// The solver's result (covariance, sensitivities) for the held-out test.
    pub(super) fit: crate::fit::dynamic::DynamicFit,
}

/// Fit a request and re-simulate its runs. With a calibration, the pull test
/// enters the fit as the jointly Gaussian prior of the parameters it measures.
pub(super) fn fit_and_predict(
    ds: &Dataset,
    req: &IdentifyRequest,
    calibration: Option<&Calibration>,
) -> Result<Solved, InvestigateError> {
    fit_and_predict_from(ds, req, calibration, None)
}

/// [`fit_and_predict`] started from a neighbour in the hierarchy: its fitted
/// initial states, offsets, latencies and marker start this fit (the
/// parameters come through the request's start values), and the whole record
/// is fitted at once. The horizon continuation exists to keep a fit from
/// physical seeds out of phase-slip minima; a neighbour's solution already
/// predicts the whole record as well as a nested model can, so it starts
/// inside the basin the continuation would lead to.
pub(super) fn fit_and_predict_from(
    ds: &Dataset,
    req: &IdentifyRequest,
    calibration: Option<&Calibration>,
    neighbour: Option<&crate::fit::dynamic::FitSetup>,
) -> Result<Solved, InvestigateError> {
    let mut prepared = prepare_with_prior(ds, req, calibration)?;
    let mut warm;
    let req = match neighbour {
        Some(n) => {
            warm_start(&mut prepared.setup, n);
            warm = req.clone();
            warm.options.first_window_s = None;
            &warm
        }
        None => req,
    };
    let fit = solve(&req.model, &prepared, req)?;
    let mut summary = summarise(ds, req, &prepared, &fit);
    if let Some(cal) = calibration {
        summary
            .provenance
            .options
            .insert("priors".into(), cal.describe());
    }
    let predicted = predictions(&req.model, &fit.solved, &req.options.tol)
        .map_err(|e| InvestigateFailure::Resimulation(e.reason))?;
    let runs = fit
        .solved
        .runs
        .iter()
        .zip(predicted)
        .map(|(run, pred)| FittedRun {
            name: run.name.clone(),
            time_s: run.time_s.clone(),
            channels: run
                .channels
                .iter()
                .zip(pred)
                .map(|(ch, p)| FittedChannel {
                    name: ch.name,
                    measured: ch.values.clone(),
                    predicted: p,
                    sigma: ch.sigma,
                })
                .collect(),
        })
        .collect();
    Ok(Solved { summary, runs, fit })
}

/// Prepare a request, with the pull test (when given) as the jointly
/// Gaussian prior of the parameters it measures.
pub(super) fn prepare_with_prior(
    ds: &Dataset,
    req: &IdentifyRequest,
    calibration: Option<&Calibration>,
) -> Result<crate::fit::identify::Prepared, InvestigateError> {
    let mut prepared = prepare(ds, req)?;
    if let Some(cal) = calibration {
        let priors = cal
            .priors(&req.model)
            .map_err(|e| InvestigateFailure::PullTestPrior(e.to_string()))?;
        prepared.setup.priors.extend(priors);
    }
    Ok(prepared)
}

/// The channels on which a robust loss down-weights so much that it hides a
/// wrong model ([`guards::overreach`]); none under plain least squares.
pub(super) fn overreaching(solved: &Solved, loss: RobustLoss) -> Vec<Overreach> {
    if loss == RobustLoss::Squared {
        return vec![];
    }
    solved
        .runs
        .iter()
        .flat_map(|fr| {
            fr.channels.iter().filter_map(move |c| {
                guards::overreach(&fr.name, c.name, &c.measured, &c.predicted, c.sigma, loss)
            })
        })
        .collect()
}

/// Residual analysis of one run-channel.
pub(super) fn analyse_channel(
    t: &[f64],
    fc: &FittedChannel,
    n_params: usize,
    frequencies_hz: (f64, f64),
    opts: &InvestigateOptions,
) -> Option<ChannelReport> {
    let (channel, y, y_hat, sigma) = (fc.name, &fc.measured, &fc.predicted, fc.sigma);
    let flagged = crate::signal::spikes(t, y, sigma, opts.dropout_sigmas);
    let keep: Vec<usize> = (0..y.len())
        .filter(|k| flagged.binary_search(k).is_err())
        .collect();
    let dropouts: Vec<f64> = flagged.iter().map(|&k| t[k]).collect();
    let pick = |v: &[f64]| keep.iter().map(|&k| v[k]).collect::<Vec<f64>>();
    let (tk, yk, hk) = (pick(t), pick(y), pick(y_hat));
    let assessment = assess_channel(&tk, &yk, &hk, sigma, n_params, &opts.thresholds).ok()?;
    let residual: Vec<f64> = yk.iter().zip(&hk).map(|(a, b)| a - b).collect();
    let model_f = spring_pendulum_frequencies(frequencies_hz.0, frequencies_hz.1);
    let spectral_flags = residual_spectrum(
        &tk,
        &residual,
        &model_f,
        &SpectrumOptions::default(),
        &PeakOptions::default(),
        &FrequencyTolerance::default(),
    )
    .map(|s| s.flags.iter().map(|f| f.sentence.clone()).collect())
    .unwrap_or_default();
    Some(ChannelReport {
        channel,
        assessment,
        dropouts,
        spectral_flags,
    })
}

/// Stretch latency estimate from a residual: the regression of the residual on
/// the predicted stretch rate, d = -sum(r v) / sum(v^2) (a late sensor reads
/// r(t - d) = r(t) - d r'(t)).
pub(super) fn latency_from_residual(
    t: &[f64],
    y: &[f64],
    y_hat: &[f64],
    sigma: f64,
) -> Option<(f64, f64)> {
    let n = t.len();
    if n < 5 {
        return None;
    }
    let (mut rv, mut vv, mut rr) = (0.0, 0.0, 0.0);
    for k in 1..n - 1 {
        let r = y[k] - y_hat[k];
        if r.abs() > 5.0 * sigma {
            continue;
        }
        let v = (y_hat[k + 1] - y_hat[k - 1]) / (t[k + 1] - t[k - 1]);
        rv += r * v;
        vv += v * v;
        rr += r * r;
    }
    if vv <= 0.0 || rr <= 0.0 {
        return None;
    }
    let d = rv / vv;
    let correlation = rv / (vv * rr).sqrt();
    Some((-d, -correlation))
}

/// Physical diagnoses of a model's misfit on the estimation runs.
pub(super) fn diagnose(
    spec: &ModelSpec,
    solved: &Solved,
    rig_mu_g_l: Option<f64>,
    bob: &crate::data::BobGeometry,
) -> Vec<Symptom> {
    let mut out: Vec<Symptom> = vec![];
    // Each channel's line is compared with the model's line of the same mode.
    let fit = &solved.summary;
    let params: Vec<f64> = fit
        .parameter_order
        .iter()
        .map(|n| fit.parameters[n].value)
        .collect();
    let (wr, wt) = model_of(spec).linear_frequencies(&params);
    let (bounce_hz, swing_hz) = (wr / std::f64::consts::TAU, wt / std::f64::consts::TAU);
    // The bob's own line on its hook: looked for where the rig may have one
    // (a declared size, not declared rigid) and the model does not make it.
    let model = model_of(spec);
    let bob_band = bob
        .size_m
        .filter(|_| bob.may_swing() && !model.has(crate::model::Feature::HingedBob))
        .map(|size| {
            let g = model.param_index("g").map_or(9.81, |j| params[j]);
            (size, g)
        });
    for fr in &solved.runs {
        let (run, t) = (&fr.name, &fr.time_s);
        for fc in &fr.channels {
            let (name, y, y_hat, sigma) = (fc.name, &fc.measured, &fc.predicted, &fc.sigma);
            // A camera's vertical coordinate follows the bounce, its
            // horizontal one the swing.
            let ch = if name == Channel::Stretch || name == Channel::Y {
                Coordinate::Stretch
            } else {
                Coordinate::Angle
            };
            let flagged = crate::signal::spikes(t, y, *sigma, 8.0);
            let keep: Vec<usize> = (0..y.len())
                .filter(|k| flagged.binary_search(k).is_err())
                .collect();
            let pick = |v: &[f64]| keep.iter().map(|&k| v[k]).collect::<Vec<f64>>();
            let (tk, yk, hk) = (pick(t), pick(y), pick(y_hat));
            let mut push = |s: Symptom| {
                if !out.iter().any(|o| o.sentence() == s.sentence()) {
                    out.push(s);
                }
            };
            let diagnosed = |diagnosis| Symptom::Diagnosed {
                run: run.clone(),
                diagnosis,
            };
            if let Ok(Some(d)) =
                diagnose_energy_trend(&tk, &yk, &hk, ch, &EnergyTrendOptions::default())
            {
                push(diagnosed(d));
            }
            if ch == Coordinate::Angle {
                let opts = ConstantStepOptions {
                    restoring_stiffness_nm_per_rad: rig_mu_g_l,
                    ..ConstantStepOptions::default()
                };
                if let Ok(Some(d)) = diagnose_constant_step(&tk, &yk, ch, &opts) {
                    push(diagnosed(d));
                }
            }
            if let Ok(Some(d)) = crate::adequacy::diagnose::diagnose_amplitude_dependent_damping(
                &tk, &yk, &hk, ch, 4.0,
            ) {
                push(diagnosed(d));
            }
            let offset_opts = FrequencyOffsetOptions {
                mode_hz: Some(match ch {
                    Coordinate::Stretch => (bounce_hz, swing_hz),
                    Coordinate::Angle => (swing_hz, bounce_hz),
                }),
                ..FrequencyOffsetOptions::default()
            };
            if let Ok(Some(d)) = diagnose_frequency_offset(&tk, &yk, &hk, ch, &offset_opts) {
                push(diagnosed(d));
            }
            if let Some((size, g)) = bob_band {
                let residual: Vec<f64> = yk.iter().zip(&hk).map(|(a, b)| a - b).collect();
                let band = super::symptoms::bob_line_band_hz(size, g);
                if let Some((line_hz, ratio_to_median)) =
                    super::symptoms::bob_line(&tk, &residual, band, (bounce_hz, swing_hz))
                {
                    push(Symptom::BobSwing {
                        run: run.clone(),
                        channel: name,
                        line_hz,
                        ratio_to_median,
                        expected_hz: super::symptoms::bob_pendulum_hz(size, g),
                    });
                }
            }
            if name == Channel::Stretch && !spec.stretch_latency {
                if let Some((d, c)) = latency_from_residual(&tk, &yk, &hk, *sigma) {
                    if c.abs() > 0.3 {
                        push(Symptom::SensorLag {
                            run: run.clone(),
                            channel: name,
                            at_least_s: d,
                            correlation: c,
                        });
                    }
                }
            }
        }
    }
    out
}

/// What a plain refit fits: the runs, the pull-test prior, whether the
/// camera marker is estimated, and how precisely it is solved.
pub(super) struct RefitOf<'a> {
    pub(super) runs: &'a [String],
    pub(super) calibration: Option<&'a Calibration>,
    pub(super) fit_marker: bool,
    pub(super) precision: super::candidates::Precision,
}

/// The step refitted by plain least squares: the samples the data themselves
/// flag as sensor drop-outs ([`crate::signal::spikes`], the same list the
/// residual statistics leave out) are removed, every other sample counts with
/// full weight. The prediction is brought back onto the full record by linear
/// interpolation at the removed instants (figures only: the statistics leave
/// those samples out).
pub(super) fn plain_refit(
    ds: &Dataset,
    spec: &ModelSpec,
    robust: &Solved,
    of: RefitOf<'_>,
    opts: &InvestigateOptions,
) -> Result<Solved, InvestigateError> {
    let RefitOf {
        runs,
        calibration,
        fit_marker,
        precision,
    } = of;
    let mut clean = ds.clone();
    for fr in &robust.runs {
        let mut flagged: Vec<usize> = fr
            .channels
            .iter()
            .flat_map(|c| {
                crate::signal::spikes(&fr.time_s, &c.measured, c.sigma, opts.dropout_sigmas)
            })
            .collect();
        flagged.sort_unstable();
        flagged.dedup();
        if let Some(run) = clean.runs.iter_mut().find(|r| r.name == fr.name) {
            *run = without_samples(run, &flagged);
        }
    }
    let values = start_values(Some(&robust.summary), &[]);
    let latency = robust
        .summary
        .latency
        .get(&Channel::Stretch)
        .map(|p| p.value);
    let mut req = request(spec, runs.to_vec(), values, None, None, fit_marker, opts);
    req.loss = RobustLoss::Squared;
    precision.apply(&mut req);
    for l in &mut req.latency {
        l.seconds = latency.unwrap_or(0.0);
    }
    // The same model with another loss: the robust fit is its neighbour.
    let mut plain = fit_and_predict_from(&clean, &req, calibration, Some(&robust.fit.solved))?;
    for fr in &mut plain.runs {
        let full = ds
            .runs
            .iter()
            .find(|r| r.name == fr.name)
            .ok_or_else(|| InvestigateFailure::FittedRunMissing(fr.name.clone()))?;
        for c in &mut fr.channels {
            let measured =
                full.channel(c.name)
                    .ok_or_else(|| InvestigateFailure::FittedChannelMissing {
                        run: fr.name.clone(),
                        channel: c.name.to_string(),
                    })?;
            c.predicted = interpolate_at(&fr.time_s, &c.predicted, &full.time_s);
            c.measured = measured.to_vec();
        }
        fr.time_s = full.time_s.clone();
    }
    Ok(plain)
}

/// Linear interpolation of `(t, y)` (t ascending) at `at`, held constant
/// beyond the ends.
pub(super) fn interpolate_at(t: &[f64], y: &[f64], at: &[f64]) -> Vec<f64> {
    at.iter()
        .map(|&x| {
            let i = t.partition_point(|&ti| ti < x);
            if i == 0 {
                y[0]
            } else if i >= t.len() {
                y[t.len() - 1]
            } else if t[i] == x {
                y[i]
            } else {
                let w = (x - t[i - 1]) / (t[i] - t[i - 1]);
                y[i - 1] + w * (y[i] - y[i - 1])
            }
        })
        .collect()
}
