//! The verdict rule set: defaults, TOML, and verdicts on known residuals.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use springid::adequacy::*;
use std::f64::consts::PI;

const N: usize = 6000;
const SIGMA: f64 = 0.002;

fn white(n: usize, sigma: f64, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = Normal::new(0.0, sigma).unwrap();
    (0..n).map(|_| d.sample(&mut rng)).collect()
}

/// Measured = predicted + residual, predicted a 1.5 Hz swing.
fn channel(residual: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let t: Vec<f64> = (0..residual.len()).map(|k| k as f64 * 0.01).collect();
    let y_hat: Vec<f64> = t.iter().map(|t| 0.1 * (2.0 * PI * 1.5 * t).sin()).collect();
    let y = y_hat.iter().zip(residual).map(|(a, b)| a + b).collect();
    (t, y, y_hat)
}

#[test]
fn white_noise_at_the_floor_is_adequate() {
    let (t, y, y_hat) = channel(&white(N, SIGMA, 1));
    let a = assess_channel(&t, &y, &y_hat, SIGMA, 5, &AdequacyThresholds::default()).unwrap();
    assert!(a.verdict.adequate, "{:?}", a.verdict);
    assert!(a.verdict.reasons.is_empty());
    assert_eq!(a.verdict.checks.len(), 3);
    assert!(a.statistics.fit_percent > 95.0);
    assert!(a.render_text("run 1, angle [rad]").contains("ADEQUATE"));
}

#[test]
fn correlated_residuals_are_inadequate() {
    // AR(1), phi = 0.8, scaled to the noise floor's variance: the amplitude
    // test alone would pass, whiteness must fail.
    let e = white(N, 1.0, 2);
    let phi: f64 = 0.8;
    let mut r = vec![0.0; N];
    for k in 1..N {
        r[k] = phi * r[k - 1] + e[k];
    }
    let scale = SIGMA * (1.0 - phi * phi).sqrt();
    let r: Vec<f64> = r.iter().map(|v| v * scale).collect();
    let (t, y, y_hat) = channel(&r);
    let a = assess_channel(&t, &y, &y_hat, SIGMA, 5, &AdequacyThresholds::default()).unwrap();
    assert!(!a.verdict.adequate);
    assert_eq!(a.verdict.reasons.len(), 1, "{:?}", a.verdict);
    let reason = &a.verdict.reasons[0];
    assert!(reason.starts_with("residuals are correlated: "), "{reason}");
    assert!(
        reason.contains("of 25 lags outside the 99 % bounds"),
        "{reason}"
    );
    assert!(reason.contains("Ljung-Box p < 1e-10"), "{reason}");
}

#[test]
fn residuals_above_the_floor_are_inadequate() {
    // White noise rescaled so its RMS is exactly 3.2 sigma.
    let w = white(N, 1.0, 3);
    let rms = (w.iter().map(|v| v * v).sum::<f64>() / N as f64).sqrt();
    let r: Vec<f64> = w.iter().map(|v| 3.2 * SIGMA * v / rms).collect();
    let (t, y, y_hat) = channel(&r);
    let a = assess_channel(&t, &y, &y_hat, SIGMA, 5, &AdequacyThresholds::default()).unwrap();
    assert!(!a.verdict.adequate);
    assert_eq!(a.verdict.reasons.len(), 1, "{:?}", a.verdict);
    assert!(
        a.verdict.reasons[0].starts_with("residuals are 3.20 times the noise floor"),
        "{:?}",
        a.verdict.reasons
    );
}

#[test]
fn fit_percent_alone_cannot_make_a_model_adequate() {
    let off = r#"
        max_reduced_chi_square = "off"
        max_lags_outside = "off"
        min_ljung_box_p = "off"
        min_fit_percent = 90.0
    "#;
    assert!(matches!(
        AdequacyThresholds::from_toml_str(off),
        Err(AdequacyError::Config(_))
    ));
    // A high fit does not rescue correlated residuals.
    let e = white(N, SIGMA, 4);
    let mut r = vec![0.0; N];
    for k in 1..N {
        r[k] = 0.9 * r[k - 1] + e[k];
    }
    let (t, y, y_hat) = channel(&r);
    let th = AdequacyThresholds {
        min_fit_percent: Some(50.0),
        ..AdequacyThresholds::default()
    };
    let a = assess_channel(&t, &y, &y_hat, SIGMA, 5, &th).unwrap();
    assert!(a.statistics.fit_percent > 50.0);
    assert!(!a.verdict.adequate);
}

#[test]
fn thresholds_from_toml_and_back() {
    let text = r#"
        max_reduced_chi_square = 2.0
        min_ljung_box_p = "off"

        [whiteness]
        max_lag = 30
    "#;
    let th = AdequacyThresholds::from_toml_str(text).unwrap();
    assert_eq!(th.max_reduced_chi_square, Some(2.0));
    assert_eq!(th.min_ljung_box_p, None);
    assert_eq!(th.max_lags_outside, Some(2));
    assert_eq!(th.whiteness.max_lag, 30);
    assert_eq!(th.whiteness.confidence, 0.99);
    let back = AdequacyThresholds::from_toml_str(&th.to_toml_string().unwrap()).unwrap();
    assert_eq!(back, th);
    assert_eq!(
        AdequacyThresholds::from_toml_str("").unwrap(),
        AdequacyThresholds::default()
    );
    assert!(AdequacyThresholds::from_toml_str("max_reduced_chi = 2.0").is_err());
    assert!(AdequacyThresholds::from_toml_str("min_ljung_box_p = \"of\"").is_err());
    assert!(AdequacyThresholds::from_toml_str("min_ljung_box_p = 1.5").is_err());
}

#[test]
fn the_rule_in_words() {
    let text = AdequacyThresholds::default().describe();
    assert!(text.contains("is at most 1.5"), "{text}");
    assert!(text.contains("at most 2 of the residual autocorrelations at lags 1..25"));
    assert!(text.contains("99 % bounds"), "{text}");
    assert!(text.contains("p >= 0.01"), "{text}");
    assert!(text.contains("reported but does not decide adequacy"));
}
