//! A fit's own verdict on the runs it fitted: every fitted run-channel judged
//! by the adequacy rules the investigation applies (reduced chi-square
//! against the channel's noise, whiteness of the residuals:
//! [`crate::adequacy::verdict::assess_channel`]), so `springid fit` and
//! Python's `fit` say whether the model explains the data, not only whether
//! the solver converged.
//!
//! Which samples are judged follows the loss the fit minimised. Under plain
//! least squares every sample is weighted fully, so every sample is judged: a
//! sensor drop-out the fit had to absorb fails the chi-square, and the reason
//! says so. Under a robust loss the drop-outs (spikes beyond
//! [`DROPOUT_SIGMAS`] sigma of their neighbours, the investigation's rule)
//! are left out, as the investigation leaves them out.

use super::RunPrediction;
use crate::adequacy::verdict::{assess_channel, AdequacyThresholds, ChannelAssessment};
use crate::adequacy::{fmt_num, fmt_p};
use crate::data::Channel;
use crate::fit::identify::FitSummary;
use crate::fit::RobustLoss;
use serde::Serialize;

/// A sample more than this many noise sigmas off the local quadratic through
/// its neighbours is a drop-out (the investigation's default).
pub const DROPOUT_SIGMAS: f64 = 8.0;

/// The advice of a failed verdict.
pub const NOT_ADEQUATE: &str = "this model does not explain the data; see `springid investigate`";

/// The verdict in one word.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Adequacy {
    /// Every fitted run-channel passes every rule.
    Adequate,
    /// At least one run-channel fails a rule.
    NotAdequate,
    /// Not judged (the fit did not converge, or no channel could be judged).
    NotJudged,
}

/// The verdict on one fitted channel of one run.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct ChannelJudgement {
    /// Run name.
    pub run: String,
    /// Channel.
    pub channel: Channel,
    /// Drop-outs found in the record (spikes beyond [`DROPOUT_SIGMAS`] sigma).
    pub dropouts: usize,
    /// Whether they were left out of the judgement (a robust loss) or judged
    /// with the rest (plain least squares).
    pub dropouts_left_out: bool,
    /// Statistics and rule checks of the judged samples.
    pub assessment: ChannelAssessment,
}

/// The fit's own verdict on the runs it fitted (`adequacy` in the fit JSON).
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct FitAdequacy {
    /// The verdict.
    pub verdict: Adequacy,
    /// The rules, in a sentence.
    pub rule: String,
    /// The chance that a correct model fails the verdict (white Gaussian
    /// residuals at the stated noise): the per-channel rate of the rules
    /// (union bound) times the number of channels.
    pub nominal_false_rejection: f64,
    /// Every judged run-channel.
    pub channels: Vec<ChannelJudgement>,
    /// Why the model is not adequate (or why it was not judged), one line
    /// each, prefixed by run and channel.
    pub reasons: Vec<String>,
    /// The verdict in a sentence.
    pub sentence: String,
    /// The fit's intervals hold only if the model is right: set when a model
    /// that is not adequate carries intervals.
    pub intervals_conditional_on_model: bool,
}

impl FitAdequacy {
    /// Whether the verdict is adequate.
    pub fn adequate(&self) -> bool {
        self.verdict == Adequacy::Adequate
    }
}

/// The rules in a short sentence.
fn rule_text(t: &AdequacyThresholds, channels: usize) -> String {
    let w = &t.whiteness;
    let mut parts = vec![];
    if let Some(v) = t.max_reduced_chi_square {
        parts.push(format!("reduced chi-square against the noise at most {v}"));
    }
    if let Some(p) = t.min_chi_square_p {
        parts.push(format!("chi-square upper-tail p at least {p}"));
    }
    if let Some(k) = t.max_lags_outside {
        parts.push(format!(
            "at most {k} of {} residual autocorrelations outside their {} % bounds",
            w.max_lag,
            100.0 * w.confidence
        ));
    }
    if let Some(p) = t.min_ljung_box_p {
        parts.push(format!(
            "Ljung-Box p at least {} (0.01 over {channels} channels)",
            fmt_num(p)
        ));
    }
    if let Some(f) = t.min_fit_percent {
        parts.push(format!("fit at least {f} %"));
    }
    format!(
        "adequate when on every fitted run and channel: {}",
        parts.join("; ")
    )
}

/// The rule set for a verdict over `channels` run-channels: the
/// investigation's per-channel rules, with the Ljung-Box level (and a
/// chi-square p-value level, when set) divided by the number of channels
/// (Bonferroni), so the verdict as a whole rejects a correct model about as
/// rarely as the investigation's verdict on one channel.
pub fn fit_thresholds(channels: usize) -> AdequacyThresholds {
    let m = channels.max(1) as f64;
    let base = AdequacyThresholds::default();
    AdequacyThresholds {
        min_ljung_box_p: base.min_ljung_box_p.map(|p| p / m),
        min_chi_square_p: base.min_chi_square_p.map(|p| p / m),
        ..base
    }
}

/// Every run-channel of `predictions` judged against its noise `sigma_of(run,
/// channel)` with `n_params` fitted values, the samples chosen by `loss` (see
/// the module): the judgements, and the reasons of those that fail or could
/// not be judged.
pub fn judge_channels(
    predictions: &[RunPrediction],
    sigma_of: &dyn Fn(&str, Channel) -> f64,
    n_params: usize,
    loss: RobustLoss,
    thresholds: &AdequacyThresholds,
) -> (Vec<ChannelJudgement>, Vec<String>) {
    let robust = loss != RobustLoss::Squared;
    let mut channels = vec![];
    let mut reasons = vec![];
    for run in predictions {
        for ch in &run.channels {
            let label = format!("{} {}", run.run, ch.channel);
            let sigma = sigma_of(&run.run, ch.channel);
            let spikes = crate::signal::spikes(&run.time_s, &ch.measured, sigma, DROPOUT_SIGMAS);
            let keep: Vec<usize> = (0..ch.measured.len())
                .filter(|k| !robust || spikes.binary_search(k).is_err())
                .collect();
            let pick = |v: &[f64]| keep.iter().map(|&k| v[k]).collect::<Vec<f64>>();
            let assessed = assess_channel(
                &pick(&run.time_s),
                &pick(&ch.measured),
                &pick(&ch.predicted),
                sigma,
                n_params,
                thresholds,
            );
            let assessment = match assessed {
                Ok(a) => a,
                Err(e) => {
                    reasons.push(format!("{label}: not judged ({e})"));
                    continue;
                }
            };
            for r in &assessment.verdict.reasons {
                reasons.push(format!("{label}: {r}"));
            }
            if !assessment.verdict.adequate && !robust && !spikes.is_empty() {
                reasons.push(format!(
                    "{label}: {} samples are drop-outs (more than {DROPOUT_SIGMAS} sigma off their \
                     neighbours) and plain least squares weights them fully; refit with \
                     --robust huber",
                    spikes.len()
                ));
            }
            channels.push(ChannelJudgement {
                run: run.run.clone(),
                channel: ch.channel,
                dropouts: spikes.len(),
                dropouts_left_out: robust,
                assessment,
            });
        }
    }
    (channels, reasons)
}

/// Judge a fit on the runs it fitted: `predictions` at its solution, the noise
/// it weighted with (`summary.noise_per_run`), `loss` the loss it minimised.
pub fn judge_fit(
    summary: &FitSummary,
    predictions: &[RunPrediction],
    loss: RobustLoss,
) -> FitAdequacy {
    let n_channels = predictions.iter().map(|r| r.channels.len()).sum();
    let thresholds = fit_thresholds(n_channels);
    let sigma_of = |run: &str, channel: Channel| {
        summary
            .noise_per_run
            .get(run)
            .and_then(|m| m.get(&channel))
            .or_else(|| summary.noise.get(&channel))
            .copied()
            .unwrap_or(f64::NAN)
    };
    let (channels, mut reasons) = judge_channels(
        predictions,
        &sigma_of,
        summary.n_estimated,
        loss,
        &thresholds,
    );
    let verdict = if !summary.converged {
        reasons.insert(0, "not judged: the fit did not converge".into());
        Adequacy::NotJudged
    } else if channels.iter().any(|c| !c.assessment.verdict.adequate) {
        Adequacy::NotAdequate
    } else if channels.is_empty() {
        Adequacy::NotJudged
    } else {
        Adequacy::Adequate
    };
    let has_intervals = summary
        .parameters
        .values()
        .chain(summary.latency.values())
        .any(|p| p.ci95.is_some());
    let intervals_conditional_on_model = verdict == Adequacy::NotAdequate && has_intervals;
    let sentence = match verdict {
        Adequacy::Adequate => "adequate: on every fitted run and channel the residuals are at the \
                               noise floor and white (judged on the runs fitted; `springid \
                               investigate` also tests a held-out run)"
            .to_string(),
        Adequacy::NotAdequate if intervals_conditional_on_model => format!(
            "{NOT_ADEQUATE}. The intervals are conditional on the model: they say how closely \
             these data pin its parameters if it were right, not how far the values are from the \
             rig's"
        ),
        Adequacy::NotAdequate => NOT_ADEQUATE.to_string(),
        Adequacy::NotJudged => "adequacy not judged".to_string(),
    };
    FitAdequacy {
        verdict,
        rule: rule_text(&thresholds, n_channels),
        nominal_false_rejection: (n_channels as f64 * thresholds.nominal_false_rejection())
            .min(1.0),
        channels,
        reasons,
        sentence,
        intervals_conditional_on_model,
    }
}

/// The verdict block that ends `springid fit`'s text.
pub fn adequacy_text(a: &FitAdequacy) -> String {
    let word = match a.verdict {
        Adequacy::Adequate => "ADEQUATE",
        Adequacy::NotAdequate => "NOT ADEQUATE",
        Adequacy::NotJudged => "NOT JUDGED",
    };
    let mut out = format!(
        "[[Adequacy]] {word}\n    {} (a correct model fails with probability at most {} %)\n",
        a.rule,
        fmt_num(100.0 * a.nominal_false_rejection)
    );
    for c in &a.channels {
        let s = &c.assessment.statistics;
        let dropouts = match (c.dropouts, c.dropouts_left_out) {
            (0, _) => String::new(),
            (n, true) => format!(", {n} drop-outs left out"),
            (n, false) => format!(", {n} drop-outs judged"),
        };
        out.push_str(&format!(
            "    {} {}: reduced chi-square {}, {} of {} lags outside, Ljung-Box {}{dropouts}: {}\n",
            c.run,
            c.channel,
            fmt_num(s.chi_square.reduced),
            s.whiteness.n_outside(),
            s.whiteness.acf.len(),
            fmt_p(s.whiteness.ljung_box_p),
            if c.assessment.verdict.adequate {
                "adequate"
            } else {
                "not adequate"
            }
        ));
    }
    for r in &a.reasons {
        out.push_str(&format!("    - {r}\n"));
    }
    out.push_str(&a.sentence);
    out.push('\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::entry::ChannelPrediction;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    const SIGMA: f64 = 1e-3;

    /// One run of `channels` channels, 3000 samples at 100 Hz: a slow swing
    /// as the model's prediction, the prediction plus white Gaussian noise of
    /// [`SIGMA`] plus `extra(k)` as the record.
    fn run(seed: u64, channels: usize, extra: &dyn Fn(usize) -> f64) -> RunPrediction {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let noise = Normal::new(0.0, SIGMA).unwrap();
        let time_s: Vec<f64> = (0..3000).map(|k| k as f64 * 0.01).collect();
        let names = [Channel::Stretch, Channel::Angle];
        RunPrediction {
            run: format!("run-{seed}"),
            channels: names[..channels]
                .iter()
                .map(|&channel| {
                    let predicted: Vec<f64> =
                        time_s.iter().map(|t| 0.05 * (1.3 * t).sin()).collect();
                    let measured = predicted
                        .iter()
                        .enumerate()
                        .map(|(k, p)| p + noise.sample(&mut rng) + extra(k))
                        .collect();
                    ChannelPrediction {
                        channel,
                        measured,
                        predicted,
                    }
                })
                .collect(),
            time_s,
        }
    }

    fn judge(runs: &[RunPrediction], loss: RobustLoss) -> (Vec<ChannelJudgement>, Vec<String>) {
        let m = runs.iter().map(|r| r.channels.len()).sum();
        judge_channels(runs, &|_, _| SIGMA, 10, loss, &fit_thresholds(m))
    }

    #[test]
    fn white_noise_at_the_stated_level_is_adequate() {
        let runs = [run(1, 2, &|_| 0.0), run(2, 2, &|_| 0.0)];
        let (channels, reasons) = judge(&runs, RobustLoss::Squared);
        assert_eq!(channels.len(), 4);
        assert!(reasons.is_empty(), "{reasons:?}");
        for c in &channels {
            let r = c.assessment.statistics.chi_square.reduced;
            assert!((0.9..1.1).contains(&r), "{r}");
        }
    }

    #[test]
    fn a_structured_misfit_is_not_adequate() {
        // A slow wave of one sigma the model does not have: the residuals
        // are correlated though their size is near the noise.
        let wave = |k: usize| SIGMA * (k as f64 * 0.01 * 0.7).sin();
        let (channels, reasons) = judge(&[run(3, 1, &wave)], RobustLoss::Squared);
        assert!(!channels[0].assessment.verdict.adequate);
        assert!(reasons[0].contains("correlated"), "{reasons:?}");
    }

    #[test]
    fn drop_outs_fail_least_squares_and_are_left_out_under_a_robust_loss() {
        let spikes = |k: usize| if k % 600 == 300 { -60.0 * SIGMA } else { 0.0 };
        let runs = [run(4, 1, &spikes)];
        let (plain, reasons) = judge(&runs, RobustLoss::Squared);
        assert_eq!(plain[0].dropouts, 5);
        assert!(!plain[0].dropouts_left_out);
        assert!(!plain[0].assessment.verdict.adequate);
        assert!(
            reasons.iter().any(|r| r.contains("--robust huber")),
            "{reasons:?}"
        );
        let (robust, reasons) = judge(&runs, RobustLoss::Huber { scale: 3.0 });
        assert_eq!(robust[0].dropouts, 5);
        assert!(robust[0].dropouts_left_out);
        assert_eq!(robust[0].assessment.statistics.n, 3000 - 5);
        assert!(robust[0].assessment.verdict.adequate, "{reasons:?}");
    }

    #[test]
    fn the_ljung_box_level_is_shared_by_the_channels() {
        let one = fit_thresholds(1);
        assert_eq!(one, AdequacyThresholds::default());
        let four = fit_thresholds(4);
        assert_eq!(four.min_ljung_box_p, Some(0.01 / 4.0));
        // Four channels at the shared level: the Ljung-Box part of the
        // verdict's false-rejection rate is the one-channel level.
        let lags_only = AdequacyThresholds {
            min_ljung_box_p: None,
            ..four.clone()
        };
        let ljung_box = four.nominal_false_rejection() - lags_only.nominal_false_rejection();
        assert!((4.0 * ljung_box - 0.01).abs() < 1e-12);
    }
}
