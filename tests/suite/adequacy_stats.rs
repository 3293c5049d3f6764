//! Residual statistics: fit %, chi-square, noise floor, whiteness,
//! information criteria, cross-run consistency.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use springid::adequacy::*;
use statrs::function::erf::erfc;
use std::f64::consts::PI;

fn white(n: usize, sigma: f64, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = Normal::new(0.0, sigma).unwrap();
    (0..n).map(|_| d.sample(&mut rng)).collect()
}

fn ar1(n: usize, phi: f64, sigma: f64, seed: u64) -> Vec<f64> {
    let e = white(n, sigma, seed);
    let mut x = vec![0.0; n];
    for k in 1..n {
        x[k] = phi * x[k - 1] + e[k];
    }
    x
}

fn times(n: usize, dt: f64) -> Vec<f64> {
    (0..n).map(|k| k as f64 * dt).collect()
}

#[test]
fn fit_percent_perfect_mean_and_hand_value() {
    let t = times(500, 0.01);
    let y: Vec<f64> = t.iter().map(|t| (2.0 * PI * 1.5 * t).sin() + 0.3).collect();
    assert!((fit_percent(&y, &y).unwrap() - 100.0).abs() < 1e-12);
    let m = y.iter().sum::<f64>() / y.len() as f64;
    let mean_pred = vec![m; y.len()];
    assert!(fit_percent(&y, &mean_pred).unwrap().abs() < 1e-9);
    // ||r|| = 1, ||y - mean|| = sqrt(5): 100 (1 - 1/sqrt 5).
    let f = fit_percent(&[1.0, 2.0, 3.0, 4.0], &[1.0, 2.0, 3.0, 5.0]).unwrap();
    assert!((f - 100.0 * (1.0 - 1.0 / 5f64.sqrt())).abs() < 1e-12);
    assert!(matches!(
        fit_percent(&[1.0, 1.0], &[1.0, 2.0]),
        Err(AdequacyError::ZeroVariance(_))
    ));
    assert!(matches!(
        fit_percent(&[1.0, 2.0], &[1.0]),
        Err(AdequacyError::LengthMismatch { .. })
    ));
}

#[test]
fn chi_square_closed_form_dof_4() {
    // chi2 = 4 on 4 dof: CDF = 1 - e^{-2}(1 + 2) (even-dof closed form).
    let c = chi_square_test(&[1.0, -1.0, 1.0, -1.0], 1.0, 0, 0.99).unwrap();
    assert_eq!(c.dof, 4);
    assert!((c.chi_square - 4.0).abs() < 1e-15);
    assert!((c.reduced - 1.0).abs() < 1e-15);
    let cdf = 1.0 - 3.0 * (-2.0f64).exp();
    assert!((c.p_lower - cdf).abs() < 1e-12);
    assert!((c.p_upper - (1.0 - cdf)).abs() < 1e-12);
    // Tabulated chi2(4) quantiles: 0.5 % -> 0.20699, 99.5 % -> 14.8603.
    assert!((c.reduced_interval.0 * 4.0 - 0.20699).abs() < 1e-4);
    assert!((c.reduced_interval.1 * 4.0 - 14.8603).abs() < 1e-3);
    assert!(c.at_noise_floor);
}

#[test]
fn chi_square_white_noise_at_floor_and_excess_rejected() {
    let sigma = 0.002;
    let r = white(6000, sigma, 1);
    let c = chi_square_test(&r, sigma, 5, 0.99).unwrap();
    assert!(c.at_noise_floor, "{c:?}");
    assert!((c.rms_over_sigma - 1.0).abs() < 0.05);
    let big: Vec<f64> = r.iter().map(|v| 3.2 * v).collect();
    let c = chi_square_test(&big, sigma, 5, 0.99).unwrap();
    assert!(!c.at_noise_floor);
    assert!((c.rms_over_sigma - 3.2).abs() < 0.1);
    assert!(c.p_upper < 1e-12);
}

#[test]
fn noise_floor_recovers_white_noise_on_a_sinusoid() {
    // 1.5 Hz sinusoid, amplitude 0.1, sampled at 100 Hz for 60 s, sigma 0.002.
    let sigma = 0.002;
    let t = times(6000, 0.01);
    let e = white(t.len(), sigma, 7);
    let y: Vec<f64> = t
        .iter()
        .zip(&e)
        .map(|(t, e)| 0.1 * (2.0 * PI * 1.5 * t).sin() + e)
        .collect();
    for robust in [true, false] {
        for order in [2, 3] {
            let est = estimate_noise_floor(&t, &y, &NoiseFloorOptions { order, robust }).unwrap();
            let rel = (est.sigma - sigma).abs() / sigma;
            assert!(rel < 0.05, "order {order} robust {robust}: {est:?}");
        }
    }
    let est = estimate_noise_floor(&t, &y, &NoiseFloorOptions::default()).unwrap();
    assert_eq!(est.variance_factor, 20.0);
    assert!(est.max_interval_deviation < 1e-9);
    // First differences see the sinusoid's slope (0.94 % of amplitude per
    // sample, 4.7 sigma): the estimate is biased high, as documented.
    let d1 = estimate_noise_floor(
        &t,
        &y,
        &NoiseFloorOptions {
            order: 1,
            robust: false,
        },
    )
    .unwrap();
    assert!(d1.sigma > 1.5 * sigma);
}

#[test]
fn noise_floor_variance_factors_for_pure_noise() {
    let sigma = 0.5;
    let t = times(20000, 0.01);
    let y = white(t.len(), sigma, 11);
    for order in 1..=4 {
        let est = estimate_noise_floor(
            &t,
            &y,
            &NoiseFloorOptions {
                order,
                robust: false,
            },
        )
        .unwrap();
        assert!((est.sigma - sigma).abs() / sigma < 0.03, "{est:?}");
    }
}

#[test]
fn noise_floor_standard_error_matches_simulation() {
    // 300 independent records of N = 2000 unit-variance samples.
    let t = times(2000, 0.01);
    for robust in [false, true] {
        let options = NoiseFloorOptions { order: 3, robust };
        let mut est = Vec::new();
        let mut predicted = 0.0;
        for seed in 100..400 {
            let e = estimate_noise_floor(&t, &white(t.len(), 1.0, seed), &options).unwrap();
            predicted = e.relative_std_error;
            est.push(e.sigma);
        }
        let m = est.iter().sum::<f64>() / est.len() as f64;
        let sd = (est.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (est.len() - 1) as f64).sqrt();
        // The sd of an sd estimate from 300 records is ±4 %: allow 15 %.
        assert!(
            (sd / predicted - 1.0).abs() < 0.15,
            "robust {robust}: {sd} vs {predicted}"
        );
        // Unbiased to within 3 standard errors of the ensemble mean.
        assert!(
            (m - 1.0).abs() < 3.0 * sd / (est.len() as f64).sqrt(),
            "robust {robust}: {m}"
        );
    }
}

#[test]
fn white_residuals_pass_whiteness() {
    let r = white(3000, 1.0, 3);
    let w = whiteness_test(&r, &WhitenessOptions::default()).unwrap();
    assert_eq!(w.acf.len(), 25);
    assert!((w.bound - 2.5758 / 3000f64.sqrt()).abs() < 1e-5);
    assert!((w.expected_outside - 0.25).abs() < 1e-12);
    assert!(w.ljung_box_p > 0.01, "{w:?}");
    // Lags outside ~ Binomial(25, 0.01): more than 2 has probability 0.2 %.
    assert!(w.n_outside() <= 2, "{w:?}");
}

#[test]
fn ar1_residuals_fail_whiteness() {
    let r = ar1(3000, 0.8, 1.0, 5);
    let w = whiteness_test(&r, &WhitenessOptions::default()).unwrap();
    assert!((w.acf[0] - 0.8).abs() < 0.05);
    // 0.8^tau exceeds 2.58/sqrt(3000) = 0.047 up to tau = 13.
    assert!(w.n_outside() >= 10, "{w:?}");
    assert!(w.ljung_box_p < 1e-10);
}

#[test]
fn ljung_box_hand_value() {
    // Alternating series, N = 6, L = 1: r(1) = -5/6, Q = 6*8*(25/36)/5 = 20/3,
    // p = P(chi2_1 >= Q) = erfc(sqrt(Q/2)).
    let r = [1.0, -1.0, 1.0, -1.0, 1.0, -1.0];
    let w = whiteness_test(
        &r,
        &WhitenessOptions {
            max_lag: 1,
            confidence: 0.99,
            dof_reduction: 0,
        },
    )
    .unwrap();
    assert!((w.acf[0] + 5.0 / 6.0).abs() < 1e-15);
    assert!((w.ljung_box_q - 20.0 / 3.0).abs() < 1e-12);
    assert!((w.ljung_box_p - erfc((10.0f64 / 3.0).sqrt())).abs() < 1e-10);
}

#[test]
fn information_criteria_hand_values() {
    let k = InformationCriteria::from_chi_square(100.0, 50, 3).unwrap();
    assert_eq!(k.form, CriterionForm::KnownSigma);
    assert!((k.aic - 106.0).abs() < 1e-12);
    assert!((k.aicc - (106.0 + 24.0 / 46.0)).abs() < 1e-12);
    assert!((k.bic - (100.0 + 3.0 * 50f64.ln())).abs() < 1e-12);
    let u = InformationCriteria::from_rss(2.0, 50, 3).unwrap();
    let base = 50.0 * (0.04f64).ln();
    assert!((u.aic - (base + 6.0)).abs() < 1e-12);
    assert!((u.aicc - (base + 6.0 + 24.0 / 46.0)).abs() < 1e-12);
    assert!((u.bic - (base + 3.0 * 50f64.ln())).abs() < 1e-12);
    assert!(InformationCriteria::from_chi_square(1.0, 4, 3).is_err());
}

fn run_estimates(values: &[f64], se: f64) -> Vec<RunEstimate> {
    values
        .iter()
        .enumerate()
        .map(|(i, &value)| RunEstimate {
            run: format!("run{i}"),
            value,
            std_error: se,
        })
        .collect()
}

#[test]
fn consistency_hand_value() {
    // 1 ± 1 and 3 ± 1: mean 2 ± 1/sqrt 2, chi2 = 2 on 1 dof, p = erfc(1).
    let c = consistency_test("k", &run_estimates(&[1.0, 3.0], 1.0), 0.01, 3.0).unwrap();
    assert!((c.weighted_mean - 2.0).abs() < 1e-15);
    assert!((c.std_error - 0.5f64.sqrt()).abs() < 1e-15);
    assert!((c.chi_square - 2.0).abs() < 1e-12);
    assert!((c.birge_ratio - 2f64.sqrt()).abs() < 1e-12);
    assert!((c.p_value - erfc(1.0)).abs() < 1e-10);
    assert!(c.consistent);
}

#[test]
fn consistency_flags_a_five_sigma_run() {
    let se = 0.1;
    let scatter = white(6, se, 21);
    let mut values: Vec<f64> = scatter.iter().map(|e| 172.8 + e).collect();
    let good = consistency_test("k", &run_estimates(&values, se), 0.01, 3.0).unwrap();
    assert!(good.consistent, "{good:?}");
    assert!(good.outliers.is_empty());
    values.push(172.8 + 5.0 * se);
    let bad = consistency_test("k", &run_estimates(&values, se), 0.01, 3.0).unwrap();
    assert!(!bad.consistent, "{bad:?}");
    assert_eq!(bad.outliers.len(), 1);
    assert_eq!(bad.outliers[0].run, "run6");
    assert!(bad.outliers[0].pull > 4.0);
    assert!(bad.birge_ratio > 1.5);
    assert!(bad.sentence.contains("run6"));
}
