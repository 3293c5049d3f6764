//! Tests of the guards.
use super::*;

fn channel(y: &[f64], y_hat: &[f64], sigma: f64) -> crate::adequacy::verdict::ChannelStatistics {
    let t: Vec<f64> = (0..y.len()).map(|i| i as f64 / 30.0).collect();
    crate::adequacy::verdict::channel_statistics(
        &t,
        y,
        y_hat,
        sigma,
        3,
        &crate::adequacy::verdict::AdequacyThresholds::default(),
    )
    .unwrap()
}

/// Gaussian noise of sd `sigma` from a fixed seed.
fn noise(n: usize, sigma: f64, seed: u64) -> Vec<f64> {
    use rand::SeedableRng;
    use rand_distr::Distribution;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let d = rand_distr::Normal::new(0.0, sigma).unwrap();
    (0..n).map(|_| d.sample(&mut rng)).collect()
}

#[test]
fn a_model_must_beat_the_mean_of_a_channel_that_moves() {
    let n = 600;
    let sigma = 1e-3;
    let e = noise(n, sigma, 7);
    let motion: Vec<f64> = (0..n).map(|i| 0.05 * (i as f64 * 0.4).sin()).collect();
    let y: Vec<f64> = motion.iter().zip(&e).map(|(m, e)| m + e).collect();
    // The motion predicted: explained.
    assert_eq!(
        explains_signal(&channel(&y, &motion, sigma)),
        SignalCheck::Explained
    );
    // A flat prediction of a moving channel: does not beat a constant.
    let flat = vec![0.0; n];
    match explains_signal(&channel(&y, &flat, sigma)) {
        SignalCheck::NotBeatingConstant {
            fit_percent,
            needed_percent,
        } => {
            assert!(fit_percent < needed_percent);
            // F(599, 599) at 99 %: ratio 1.21, fit % 9.
            assert!((needed_percent - 9.0).abs() < 1.0, "{needed_percent}");
        }
        other => panic!("{other:?}"),
    }
    // A motion of the right size in the wrong phase explains nothing.
    let wrong: Vec<f64> = (0..n)
        .map(|i| 0.05 * (i as f64 * 0.4 + 1.4).sin())
        .collect();
    assert!(matches!(
        explains_signal(&channel(&y, &wrong, sigma)),
        SignalCheck::NotBeatingConstant { .. }
    ));
}

#[test]
fn a_channel_that_does_not_move_is_left_to_the_residual_tests() {
    let sigma = 1e-3;
    let y = noise(600, sigma, 11);
    let flat = vec![0.0; 600];
    assert_eq!(
        explains_signal(&channel(&y, &flat, sigma)),
        SignalCheck::NoSignal
    );
}
use crate::fit::identify::{ParamOut, Provenance};
use std::collections::BTreeMap;

/// A fit summary with the given free parameters (value, standard error)
/// and stretch latency; everything else empty.
fn summary(
    model: &SpringPendulum,
    free: &[(&str, f64, Option<f64>)],
    latency: Option<(f64, f64)>,
) -> FitSummary {
    let mut parameters = BTreeMap::new();
    for spec in model.parameters() {
        let (value, std_err, is_free) = free
            .iter()
            .find(|(n, _, _)| *n == spec.name)
            .map_or((1.0, None, false), |(_, v, e)| (*v, *e, true));
        parameters.insert(
            spec.name.to_string(),
            ParamOut {
                value,
                std_err,
                ci95: None,
                unit: spec.unit.to_string(),
                free: Some(is_free),
                ci95_profile: None,
                identifiability: None,
                meaning: None,
            },
        );
    }
    let mut lat = BTreeMap::new();
    if let Some((v, e)) = latency {
        lat.insert(
            Channel::Stretch,
            ParamOut {
                value: v,
                std_err: Some(e),
                ci95: None,
                unit: "s".into(),
                free: Some(true),
                ci95_profile: None,
                identifiability: None,
                meaning: None,
            },
        );
    }
    FitSummary {
        dataset: "constructed".into(),
        model: model.name(),
        runs: vec![],
        parameter_order: model
            .parameters()
            .iter()
            .map(|s| s.name.to_string())
            .collect(),
        parameters,
        initial_states: BTreeMap::new(),
        offsets: BTreeMap::new(),
        latency: lat,
        marker_m: None,
        fitted_rig_constants: vec![],
        limits: vec![],
        prefit: None,
        profiles: None,
        robust_std_err: BTreeMap::new(),
        hand_held_start: vec![],
        multistart: None,
        per_bob_k: None,
        prior_tension: vec![],
        quantised: vec![],
        noise: BTreeMap::new(),
        noise_per_run: BTreeMap::new(),
        cost: 0.0,
        chi_square: 0.0,
        reduced_chi_square: 1.0,
        objective: 0.0,
        n_inliers: 0,
        n_samples: 0,
        n_estimated: 0,
        aic: 0.0,
        bic: 0.0,
        correlation_order: vec![],
        correlation: vec![],
        condition_number: 1.0,
        warnings: vec![],
        on_bound: Default::default(),
        iterations: 0,
        evaluations: 0,
        failed_evaluations: vec![],
        converged: true,
        termination: crate::fit::Termination::Gtol,
        downweighted_samples: 0,
        stages: vec![],
        bootstrap: None,
        provenance: Provenance {
            toolkit_version: String::new(),
            input_sha256: BTreeMap::new(),
            options: BTreeMap::new(),
        },
    }
}

/// A pull test of k = 100 +- 1 N/m, Ft = 5 +- 0.1 N (uncorrelated), from so
/// many points that its scale is as good as known (z is normal).
fn pull_test() -> Calibration {
    Calibration {
        law: super::super::evidence::CalibrationLaw::Linear,
        parameters: vec!["Ft".into(), "k".into()],
        values: vec![5.0, 100.0],
        covariance: vec![vec![0.01, 0.0], vec![0.0, 1.0]],
        dof: 1_000_000,
    }
}

fn judged<'a>(m: &'a SpringPendulum, f: &'a FitSummary, c: &'a Calibration) -> Judged<'a> {
    Judged {
        model: m,
        fit: f,
        calibration: Some(c),
    }
}

#[test]
fn a_relaxation_that_pulls_k_five_standard_errors_from_the_pull_test_is_refused() {
    let cal = pull_test();
    let design = SpringPendulum::from_name("design").unwrap();
    let damped = SpringPendulum::from_name("design+radial-damping").unwrap();
    let from = summary(
        &design,
        &[("k", 100.2, Some(0.3)), ("Ft", 5.0, Some(0.02))],
        None,
    );
    // k = 105.2 +- 0.3 against 100 +- 1: 5.0 combined standard errors.
    let pulled = summary(
        &damped,
        &[
            ("k", 105.22, Some(0.3)),
            ("Ft", 5.0, Some(0.02)),
            ("c_r", 0.1, Some(0.01)),
        ],
        None,
    );
    let refused = step_objections(judged(&design, &from, &cal), judged(&damped, &pulled, &cal));
    assert_eq!(refused.len(), 1, "{refused:?}");
    match &refused[0] {
        Objection::ContradictsCalibration { parameter, z, .. } => {
            assert_eq!(parameter, "k");
            assert!((z - 5.0).abs() < 0.01, "z = {z}");
        }
        other => panic!("wrong objection {other:?}"),
    }
    assert!(refused[0]
        .sentence()
        .contains("5.0 combined standard errors"));
    // Within 3 combined standard errors: accepted.
    let near = summary(
        &damped,
        &[
            ("k", 102.5, Some(0.3)),
            ("Ft", 5.0, Some(0.02)),
            ("c_r", 0.1, Some(0.01)),
        ],
        None,
    );
    assert!(step_objections(judged(&design, &from, &cal), judged(&damped, &near, &cal)).is_empty());
}

#[test]
fn a_model_already_far_from_the_pull_test_may_move_closer_but_not_further() {
    let cal = pull_test();
    let design = SpringPendulum::from_name("design").unwrap();
    let damped = SpringPendulum::from_name("design+radial-damping").unwrap();
    // Design: k 10.0 combined SE low.
    let from = summary(
        &design,
        &[("k", 90.0, Some(0.0)), ("Ft", 5.0, Some(0.02))],
        None,
    );
    let closer = summary(
        &damped,
        &[
            ("k", 94.0, Some(0.0)),
            ("Ft", 5.0, Some(0.02)),
            ("c_r", 0.1, None),
        ],
        None,
    );
    let same = summary(
        &damped,
        &[
            ("k", 89.5, Some(0.0)),
            ("Ft", 5.0, Some(0.02)),
            ("c_r", 0.1, None),
        ],
        None,
    );
    let further = summary(
        &damped,
        &[
            ("k", 88.0, Some(0.0)),
            ("Ft", 5.0, Some(0.02)),
            ("c_r", 0.1, None),
        ],
        None,
    );
    let check =
        |to: &FitSummary| step_objections(judged(&design, &from, &cal), judged(&damped, to, &cal));
    assert!(check(&closer).is_empty());
    assert!(
        check(&same).is_empty(),
        "0.5 SE further is within the comparison's scatter"
    );
    let refused = check(&further);
    assert!(
        matches!(&refused[..], [Objection::ContradictsCalibration { previous_z: Some(p), .. }] if (p + 10.0).abs() < 1e-9),
        "{refused:?}"
    );
    // The fit on its own is still named as contradicting the pull test.
    assert!(fit_objections(&damped, &closer, Some(&cal)).iter().any(
        |o| matches!(o, Objection::ContradictsCalibration { parameter, .. } if parameter == "k")
    ));
}

#[test]
fn a_parameter_newly_on_its_bound_or_a_negative_latency_refuses_the_step() {
    let cal = pull_test();
    let design = SpringPendulum::from_name("design").unwrap();
    let damped = SpringPendulum::from_name("design+radial-damping").unwrap();
    let from = summary(
        &design,
        &[("k", 100.0, Some(0.3)), ("Ft", 5.0, Some(0.02))],
        None,
    );
    let on_bound = summary(
        &damped,
        &[
            ("k", 100.0, Some(0.3)),
            ("Ft", 5.0, Some(0.02)),
            ("c_r", 0.0, None),
        ],
        None,
    );
    let refused = step_objections(
        judged(&design, &from, &cal),
        judged(&damped, &on_bound, &cal),
    );
    assert!(
        matches!(&refused[..], [Objection::OnBound { parameter, side: BoundSide::Lower, .. }] if parameter == "c_r"),
        "{refused:?}"
    );
    // Already on its bound before: the relaxation did not put it there.
    let both = summary(
        &damped,
        &[
            ("k", 100.0, Some(0.3)),
            ("Ft", 0.0, None),
            ("c_r", 0.1, Some(0.01)),
        ],
        None,
    );
    let from_bound = summary(&design, &[("k", 100.0, Some(0.3)), ("Ft", 0.0, None)], None);
    assert!(step_objections(
        judged(&design, &from_bound, &cal),
        judged(&damped, &both, &cal)
    )
    .iter()
    .all(|o| !matches!(o, Objection::OnBound { .. })));
    // A latency of -3.8 +- 0.5 ms is non-physical; -0.5 +- 0.5 ms is no delay.
    let late = summary(
        &design,
        &[("k", 100.0, Some(0.3)), ("Ft", 5.0, Some(0.02))],
        Some((-3.8e-3, 0.5e-3)),
    );
    let refused = step_objections(judged(&design, &from, &cal), judged(&design, &late, &cal));
    assert!(
        matches!(
            &refused[..],
            [Objection::NonPhysical {
                why: NonPhysicalKind::NegativeLatency,
                ..
            }]
        ),
        "{refused:?}"
    );
    assert!(refused[0].sentence().contains("-3.8 ± 0.5 ms"));
    let zero = summary(
        &design,
        &[("k", 100.0, Some(0.3)), ("Ft", 5.0, Some(0.02))],
        Some((-0.5e-3, 0.5e-3)),
    );
    assert!(non_physical(&zero).is_empty());
}

#[test]
fn overreach_counts_samples_beyond_the_loss_scale() {
    let loss = RobustLoss::Huber { scale: 3.0 };
    let predicted = vec![0.0; 1000];
    let mut measured = vec![0.5; 1000];
    // 30 samples (3 %) at 10 sigma: beyond what drop-outs explain.
    for v in measured.iter_mut().take(30) {
        *v = 10.0;
    }
    let o =
        overreach("run", Channel::Stretch, &measured, &predicted, 1.0, loss).expect("3 % flagged");
    assert_eq!((o.downweighted, o.samples), (30, 1000));
    assert!(o.sentence().contains("the model, not the sensor"));
    // 15 samples (1.5 %): drop-outs.
    for v in measured.iter_mut().skip(15).take(15) {
        *v = 0.5;
    }
    assert!(overreach("run", Channel::Stretch, &measured, &predicted, 1.0, loss).is_none());
    // Plain least squares down-weights nothing.
    assert!(overreach(
        "run",
        Channel::Stretch,
        &vec![10.0; 1000],
        &predicted,
        1.0,
        RobustLoss::Squared
    )
    .is_none());
}
