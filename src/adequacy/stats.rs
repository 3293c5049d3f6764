//! Residual statistics: fit %, RMS, reduced chi-square against the noise
//! floor, a data-only noise-floor estimate, residual whiteness, information
//! criteria and cross-run parameter consistency.

use super::{
    check_finite, check_min_len, check_positive, check_probability, check_same_len, check_times,
    fmt_num, fmt_p, mean, AdequacyError,
};
use crate::signal::median;
use serde::{Deserialize, Serialize};
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Residuals `r_i = y_i - y_hat_i` in the channel unit.
pub fn residuals(y: &[f64], y_hat: &[f64]) -> Result<Vec<f64>, AdequacyError> {
    check_same_len("measured vs predicted", y, y_hat)?;
    check_finite("measured", y)?;
    check_finite("predicted", y_hat)?;
    Ok(y.iter().zip(y_hat).map(|(a, b)| a - b).collect())
}

/// NRMSE fit percentage, as MATLAB `compare` defines it:
/// `FIT = 100 (1 - ||y - y_hat||_2 / ||y - mean(y)||_2)` [%].
///
/// 100 % is a perfect prediction, 0 % is no better than the measured mean,
/// negative is worse than the mean. Reference: MathWorks `compare` and
/// `goodnessOfFit` ('NRMSE'), anchors-features.md §3.1.
pub fn fit_percent(y: &[f64], y_hat: &[f64]) -> Result<f64, AdequacyError> {
    let r = residuals(y, y_hat)?;
    check_min_len("fit percent", y, 2)?;
    let ybar = mean(y);
    let denom = y.iter().map(|v| (v - ybar).powi(2)).sum::<f64>().sqrt();
    if denom == 0.0 {
        return Err(AdequacyError::ZeroVariance("fit percent (measured)"));
    }
    let num = r.iter().map(|v| v * v).sum::<f64>().sqrt();
    Ok(100.0 * (1.0 - num / denom))
}

/// Root-mean-square of a residual, `sqrt(sum r_i^2 / N)`, in the channel unit.
pub fn rms(r: &[f64]) -> Result<f64, AdequacyError> {
    check_min_len("rms", r, 1)?;
    check_finite("residual", r)?;
    Ok((r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt())
}

/// Residual RMS `sqrt(sum (y - y_hat)^2 / N)` in the channel unit.
pub fn residual_rms(y: &[f64], y_hat: &[f64]) -> Result<f64, AdequacyError> {
    rms(&residuals(y, y_hat)?)
}

/// Chi-square of a residual against a known noise floor.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ChiSquareTest {
    /// Number of samples N.
    pub n: usize,
    /// Number of fitted parameters p.
    pub n_params: usize,
    /// Degrees of freedom `nu = N - p`.
    pub dof: usize,
    /// `chi2 = sum (r_i / sigma)^2` (dimensionless).
    pub chi_square: f64,
    /// `chi2 / nu` (1 for a correct model with a correct sigma).
    pub reduced: f64,
    /// Residual RMS divided by sigma: "residuals are x times the noise floor".
    pub rms_over_sigma: f64,
    /// `P(X <= chi2)` for `X ~ chi2(nu)`: small means residuals are smaller
    /// than the stated noise (sigma too large, or over-fitting).
    pub p_lower: f64,
    /// `P(X >= chi2)`: small means residuals exceed the noise floor.
    pub p_upper: f64,
    /// Two-sided p-value `min(1, 2 min(p_lower, p_upper))`.
    pub p_two_sided: f64,
    /// Confidence level of the interval below (e.g. 0.99).
    pub confidence: f64,
    /// Central interval `[q((1-c)/2), q((1+c)/2)] / nu` of the reduced
    /// chi-square expected when the residual is white noise of std sigma.
    pub reduced_interval: (f64, f64),
    /// Whether `reduced` lies inside `reduced_interval`.
    pub at_noise_floor: bool,
}

/// Chi-square test of the residual `r` against the noise floor `sigma`
/// (channel unit) with `n_params` fitted parameters:
/// `chi2 = sum (r_i/sigma)^2`, `chi2_red = chi2 / (N - p)`, p-values and the
/// two-sided interval from the chi-square distribution with `N - p` degrees
/// of freedom (anchors-features.md §3.2; lmfit "reduced chi-square").
///
/// The chi-square distribution assumes independent Gaussian residuals; for
/// correlated residuals the interval is too narrow, which is why the verdict
/// also tests whiteness.
pub fn chi_square_test(
    r: &[f64],
    sigma: f64,
    n_params: usize,
    confidence: f64,
) -> Result<ChiSquareTest, AdequacyError> {
    check_finite("residual", r)?;
    check_positive("sigma", sigma)?;
    check_probability("confidence", confidence)?;
    let n = r.len();
    if n <= n_params {
        return Err(AdequacyError::TooFewSamples {
            what: "chi-square (N must exceed the number of parameters)",
            needed: n_params + 1,
            got: n,
        });
    }
    let dof = n - n_params;
    let chi_square: f64 = r.iter().map(|v| (v / sigma).powi(2)).sum();
    let reduced = chi_square / dof as f64;
    let dist = ChiSquared::new(dof as f64).map_err(|_| AdequacyError::InvalidParameter {
        what: "degrees of freedom",
        value: dof as f64,
        why: "must be > 0",
    })?;
    let p_lower = dist.cdf(chi_square);
    let p_upper = dist.sf(chi_square);
    let alpha = 1.0 - confidence;
    let lo = dist.inverse_cdf(alpha / 2.0) / dof as f64;
    let hi = dist.inverse_cdf(1.0 - alpha / 2.0) / dof as f64;
    Ok(ChiSquareTest {
        n,
        n_params,
        dof,
        chi_square,
        reduced,
        rms_over_sigma: (chi_square / n as f64).sqrt(),
        p_lower,
        p_upper,
        p_two_sided: (2.0 * p_lower.min(p_upper)).min(1.0),
        confidence,
        reduced_interval: (lo, hi),
        at_noise_floor: reduced >= lo && reduced <= hi,
    })
}

/// How to estimate the noise floor from differences of the measured signal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseFloorOptions {
    /// Difference order d (1..=4). Default 3: the third difference of a
    /// 1.5 Hz sinusoid sampled at 100 Hz is 0.08 % of its amplitude, so the
    /// signal leaks far less than with d = 2 (0.9 %).
    pub order: usize,
    /// Use the median absolute deviation (robust against outliers and
    /// occasional jumps) instead of the root-mean-square. Default true.
    pub robust: bool,
}

impl Default for NoiseFloorOptions {
    fn default() -> Self {
        Self {
            order: 3,
            robust: true,
        }
    }
}

/// A noise-floor estimate from the data alone.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct NoiseFloorEstimate {
    /// Estimated noise standard deviation, channel unit.
    pub sigma: f64,
    /// Difference order used.
    pub order: usize,
    /// Whether the MAD (robust) form was used.
    pub robust: bool,
    /// Variance factor `C(2d, d)` (2, 6, 20, 70 for d = 1..4).
    pub variance_factor: f64,
    /// Number of differences the estimate is based on (N - d).
    pub n_differences: usize,
    /// Approximate relative standard error of `sigma` for white Gaussian
    /// noise (dimensionless): `sqrt(sum_k rho_k^2 / (2 (N - d)))`, with
    /// `rho_k = (-1)^k C(2d, d+k) / C(2d, d)` the autocorrelation of the
    /// differences (k = -d..d), times 1.4 for the MAD form (a factor
    /// measured by simulation for d = 1..4; for independent samples it would
    /// be 1.65, the MAD's 37 % Gaussian efficiency, but the differences are
    /// correlated). About 1.4 % (RMS) and 2.0 % (MAD) for d = 3, N = 6000.
    pub relative_std_error: f64,
    /// Largest relative deviation of a sampling interval from the mean
    /// interval, `max |dt_i - mean dt| / mean dt` (dimensionless). The
    /// estimator treats samples as equally spaced; jitter `delta t` adds
    /// about `|y'| delta t` of signal to the differences.
    pub max_interval_deviation: f64,
}

/// Estimate the white measurement noise sigma of `y` (channel unit) from its
/// d-th differences, without a model.
///
/// For `y_i = s(t_i) + e_i` with white `e` of std sigma, the d-th difference
/// `D_i = sum_j (-1)^j C(d,j) y_{i+j}` has noise variance
/// `sigma^2 sum_j C(d,j)^2 = sigma^2 C(2d,d)` (2, 6, 20 for d = 1, 2, 3), so
/// `sigma = std(D) / sqrt(C(2d,d))`; the robust form uses
/// `std(D) = 1.4826 MAD(D)` (Gaussian consistency constant). The signal's own
/// contribution to `D` scales as `(2 sin(pi f dt))^d` times its amplitude,
/// so the estimate is valid when sampling is fast relative to the signal
/// (`f dt << 1`, e.g. a 1.5 Hz swing sampled at 100 Hz) and the noise is white.
/// Coloured (low-pass filtered) noise is underestimated. Reference: the
/// difference-based variance estimators of Rice (1984) and Gasser, Sroka &
/// Jennen-Steinmetz (1986); the MAD form is the one of Donoho & Johnstone's
/// wavelet noise estimate.
///
/// The fitter weights its residuals by [`crate::signal::noise_floor`]
/// instead, a different statistic: the median of |D| about zero (third
/// differences, no options), where this one centres on the median of `D`.
/// Both are kept: the adequacy verdicts need the order, the RMS form and the
/// standard error here, and the fits are weighted by the other's exact values.
pub fn estimate_noise_floor(
    t: &[f64],
    y: &[f64],
    options: &NoiseFloorOptions,
) -> Result<NoiseFloorEstimate, AdequacyError> {
    check_times(t)?;
    check_same_len("time vs measured", t, y)?;
    check_finite("measured", y)?;
    let d = options.order;
    if !(1..=4).contains(&d) {
        return Err(AdequacyError::InvalidParameter {
            what: "difference order",
            value: d as f64,
            why: "must be 1, 2, 3 or 4",
        });
    }
    check_min_len("noise floor", y, d + 8)?;
    let mut diff = y.to_vec();
    for _ in 0..d {
        diff = diff.windows(2).map(|w| w[1] - w[0]).collect();
    }
    let variance_factor = binomial(2 * d, d);
    let spread = if options.robust {
        let med = median(&diff);
        let abs_dev: Vec<f64> = diff.iter().map(|v| (v - med).abs()).collect();
        // 1.4826 = 1 / Phi^{-1}(3/4): MAD of a Gaussian times this is its std.
        1.482_602_218_505_602 * median(&abs_dev)
    } else {
        let m = mean(&diff);
        (diff.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (diff.len() - 1) as f64).sqrt()
    };
    // Differences of white noise are an MA(d) process; the variance of their
    // sample variance is (2/M) sum_k rho_k^2 and sigma's relative error half
    // the variance's.
    let sum_rho2: f64 = (-(d as i64)..=d as i64)
        .map(|k| (binomial(2 * d, (d as i64 + k) as usize) / variance_factor).powi(2))
        .sum();
    let efficiency_factor = if options.robust { 1.4 } else { 1.0 };
    Ok(NoiseFloorEstimate {
        sigma: spread / variance_factor.sqrt(),
        order: d,
        robust: options.robust,
        variance_factor,
        n_differences: diff.len(),
        relative_std_error: efficiency_factor * (sum_rho2 / (2.0 * diff.len() as f64)).sqrt(),
        max_interval_deviation: max_interval_deviation(t),
    })
}

/// `max |dt_i - mean dt| / mean dt` for strictly increasing `t` (len >= 2).
pub(crate) fn max_interval_deviation(t: &[f64]) -> f64 {
    let n = t.len();
    if n < 2 {
        return 0.0;
    }
    let mean_dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    t.windows(2)
        .map(|w| ((w[1] - w[0]) - mean_dt).abs() / mean_dt)
        .fold(0.0, f64::max)
}

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Options of the residual whiteness test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct WhitenessOptions {
    /// Largest lag L (samples). Default 25 (MATLAB `resid`).
    pub max_lag: usize,
    /// Confidence of the per-lag bound. Default 0.99 (z = 2.576).
    pub confidence: f64,
    /// Subtract this many degrees of freedom from the Ljung–Box dof
    /// (`dof = L - dof_reduction`); 0 for output-error residuals, p when the
    /// residual comes from a fitted ARMA-type noise model. Default 0.
    pub dof_reduction: usize,
}

impl Default for WhitenessOptions {
    fn default() -> Self {
        Self {
            max_lag: 25,
            confidence: 0.99,
            dof_reduction: 0,
        }
    }
}

/// Residual whiteness: autocorrelation with bounds and the Ljung–Box test.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct WhitenessTest {
    /// Number of samples N.
    pub n: usize,
    /// Autocorrelation `r(tau)` for tau = 1..=L (index 0 is lag 1).
    pub acf: Vec<f64>,
    /// Per-lag bound `z / sqrt(N)` (z = 2.576 at 99 %).
    pub bound: f64,
    /// Confidence of the bound.
    pub confidence: f64,
    /// Lags (in samples) with `|r(tau)| > bound`.
    pub lags_outside: Vec<usize>,
    /// Expected number of lags outside for white residuals, `L (1 - c)`.
    pub expected_outside: f64,
    /// Ljung–Box `Q = N (N+2) sum_{tau=1}^{L} r(tau)^2 / (N - tau)`.
    pub ljung_box_q: f64,
    /// Degrees of freedom of Q.
    pub dof: usize,
    /// `P(X >= Q)` for `X ~ chi2(dof)`.
    pub ljung_box_p: f64,
}

impl WhitenessTest {
    /// Number of lags outside the bound.
    pub fn n_outside(&self) -> usize {
        self.lags_outside.len()
    }
}

/// Autocorrelation of `r` (mean removed) for lags 1..=max_lag:
/// `r(tau) = R(tau)/R(0)`, `R(tau) = (1/N) sum_{k=tau}^{N-1} e_k e_{k-tau}`.
pub fn autocorrelation(r: &[f64], max_lag: usize) -> Result<Vec<f64>, AdequacyError> {
    check_finite("residual", r)?;
    check_min_len("autocorrelation", r, max_lag + 2)?;
    let m = mean(r);
    let e: Vec<f64> = r.iter().map(|v| v - m).collect();
    let r0: f64 = e.iter().map(|v| v * v).sum();
    if r0 == 0.0 {
        return Err(AdequacyError::ZeroVariance("autocorrelation"));
    }
    Ok((1..=max_lag)
        .map(|tau| e[tau..].iter().zip(&e).map(|(a, b)| a * b).sum::<f64>() / r0)
        .collect())
}

/// Whiteness test of a residual: autocorrelation for lags 1..=L with the
/// bound `±z/sqrt(N)` (for white residuals `r(tau) ~ N(0, 1/N)`), the count
/// of lags outside, and the Ljung–Box portmanteau statistic
/// `Q = N (N+2) sum r(tau)^2/(N - tau) ~ chi2(L - dof_reduction)`
/// (Ljung & Box 1978; MATLAB `resid` uses lags up to 25 and a 99 % region;
/// anchors-features.md §3.3). Lags are in samples, so sampling must be
/// near-uniform.
pub fn whiteness_test(
    r: &[f64],
    options: &WhitenessOptions,
) -> Result<WhitenessTest, AdequacyError> {
    let l = options.max_lag;
    if l == 0 {
        return Err(AdequacyError::InvalidParameter {
            what: "max lag",
            value: 0.0,
            why: "must be >= 1",
        });
    }
    check_probability("confidence", options.confidence)?;
    if options.dof_reduction >= l {
        return Err(AdequacyError::InvalidParameter {
            what: "Ljung-Box dof reduction",
            value: options.dof_reduction as f64,
            why: "must be smaller than the maximum lag",
        });
    }
    let acf = autocorrelation(r, l)?;
    let n = r.len();
    let nf = n as f64;
    let z = normal_quantile(0.5 + options.confidence / 2.0);
    let bound = z / nf.sqrt();
    let lags_outside = acf
        .iter()
        .enumerate()
        .filter(|(_, v)| v.abs() > bound)
        .map(|(i, _)| i + 1)
        .collect();
    let q = nf
        * (nf + 2.0)
        * acf
            .iter()
            .enumerate()
            .map(|(i, v)| v * v / (nf - (i + 1) as f64))
            .sum::<f64>();
    let dof = l - options.dof_reduction;
    let p = chi_square_sf(q, dof as f64);
    Ok(WhitenessTest {
        n,
        acf,
        bound,
        confidence: options.confidence,
        lags_outside,
        expected_outside: l as f64 * (1.0 - options.confidence),
        ljung_box_q: q,
        dof,
        ljung_box_p: p,
    })
}

pub(crate) use crate::dist::{chi_square_upper_p as chi_square_sf, normal_quantile};

/// Which likelihood the information criteria use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CriterionForm {
    /// Noise sigma known (per channel): `-2 ln L = chi2 + const`, so
    /// `AIC = chi2 + 2p`, `BIC = chi2 + p ln N`.
    KnownSigma,
    /// Variance unknown and estimated by `RSS/N`:
    /// `AIC = N ln(RSS/N) + 2p`, `BIC = N ln(RSS/N) + p ln N` (lmfit's form).
    UnknownVariance,
}

/// AIC, AICc and BIC of a Gaussian least-squares fit. Lower is better; only
/// differences between models fitted to the same data mean anything.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct InformationCriteria {
    /// Likelihood form used.
    pub form: CriterionForm,
    /// Number of samples N.
    pub n: usize,
    /// Number of fitted parameters p.
    pub n_params: usize,
    /// Akaike: `-2 ln L + 2p` (up to a model-independent constant).
    pub aic: f64,
    /// Small-sample Akaike: `AIC + 2p(p+1)/(N - p - 1)`.
    pub aicc: f64,
    /// Schwarz/Bayesian: `-2 ln L + p ln N`.
    pub bic: f64,
}

impl InformationCriteria {
    /// Criteria from a chi-square `sum (r/sigma)^2` with known per-sample
    /// sigma: `AIC = chi2 + 2p`, `BIC = chi2 + p ln N`,
    /// `AICc = AIC + 2p(p+1)/(N-p-1)`.
    ///
    /// This is the form to compare models of this toolkit: the residuals of
    /// both channels (m and rad) are weighted by their measured noise floors,
    /// so chi2 is unit-free, adds over channels and runs, and is the same
    /// likelihood for every candidate model. The unknown-variance form would
    /// re-estimate the noise per model and mix units when channels are
    /// combined.
    pub fn from_chi_square(
        chi_square: f64,
        n: usize,
        n_params: usize,
    ) -> Result<Self, AdequacyError> {
        Self::build(CriterionForm::KnownSigma, chi_square, n, n_params)
    }

    /// Criteria from a residual sum of squares with unknown variance (lmfit,
    /// dsmc): `AIC = N ln(RSS/N) + 2p`, `BIC = N ln(RSS/N) + p ln N`,
    /// `AICc = AIC + 2p(p+1)/(N-p-1)`.
    pub fn from_rss(rss: f64, n: usize, n_params: usize) -> Result<Self, AdequacyError> {
        check_positive("residual sum of squares", rss)?;
        Self::build(CriterionForm::UnknownVariance, rss, n, n_params)
    }

    fn build(form: CriterionForm, value: f64, n: usize, p: usize) -> Result<Self, AdequacyError> {
        if !(value.is_finite() && value >= 0.0) {
            return Err(AdequacyError::InvalidParameter {
                what: "chi-square / RSS",
                value,
                why: "must be finite and >= 0",
            });
        }
        if n < p + 2 {
            return Err(AdequacyError::TooFewSamples {
                what: "AICc (N must exceed p + 1)",
                needed: p + 2,
                got: n,
            });
        }
        let nf = n as f64;
        let pf = p as f64;
        let m2lnl = match form {
            CriterionForm::KnownSigma => value,
            CriterionForm::UnknownVariance => nf * (value / nf).ln(),
        };
        let aic = m2lnl + 2.0 * pf;
        Ok(Self {
            form,
            n,
            n_params: p,
            aic,
            aicc: aic + 2.0 * pf * (pf + 1.0) / (nf - pf - 1.0),
            bic: m2lnl + pf * nf.ln(),
        })
    }
}

/// One run's estimate of a parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct RunEstimate {
    /// Run identifier.
    pub run: String,
    /// Estimate, parameter unit.
    pub value: f64,
    /// One-sigma standard error, parameter unit (> 0).
    pub std_error: f64,
}

/// A run whose estimate disagrees with the others.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct RunPull {
    /// Run identifier.
    pub run: String,
    /// Estimate, parameter unit.
    pub value: f64,
    /// Leave-one-out pull `(x_i - mean_{-i}) / sqrt(se_i^2 + se_{mean,-i}^2)`
    /// (standard deviations).
    pub pull: f64,
}

/// Cross-run consistency of one parameter.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ConsistencyTest {
    /// Parameter name.
    pub parameter: String,
    /// Number of runs.
    pub n_runs: usize,
    /// Inverse-variance weighted mean `sum w x / sum w`, `w = 1/se^2`.
    pub weighted_mean: f64,
    /// Its standard error `1/sqrt(sum w)` (parameter unit).
    pub std_error: f64,
    /// `chi2 = sum w (x - mean)^2`, dof = n - 1.
    pub chi_square: f64,
    /// Degrees of freedom n - 1.
    pub dof: usize,
    /// Birge ratio `sqrt(chi2 / dof)` (1 for consistent runs).
    pub birge_ratio: f64,
    /// Standard error scaled by `max(1, Birge ratio)` (the usual inflation
    /// when the runs scatter more than their errors allow).
    pub scaled_std_error: f64,
    /// `P(X >= chi2)` for `X ~ chi2(dof)`.
    pub p_value: f64,
    /// `p_value >= alpha`.
    pub consistent: bool,
    /// Runs with `|leave-one-out pull| > max_pull`.
    pub outliers: Vec<RunPull>,
    /// Plain-words summary.
    pub sentence: String,
}

/// Test whether per-run estimates of one parameter agree within their
/// standard errors: inverse-variance weighted mean, `chi2 = sum w (x - mean)^2`
/// with n - 1 degrees of freedom, Birge ratio `sqrt(chi2/(n-1))` (Birge 1932;
/// the Particle Data Group's scale factor), consistent when the chi-square
/// p-value is at least `alpha` (e.g. 0.01). Runs whose leave-one-out pull
/// exceeds `max_pull` (e.g. 3) standard deviations are listed as outliers;
/// leaving the run out stops an outlier from pulling the mean towards itself.
pub fn consistency_test(
    parameter: &str,
    estimates: &[RunEstimate],
    alpha: f64,
    max_pull: f64,
) -> Result<ConsistencyTest, AdequacyError> {
    check_probability("alpha", alpha)?;
    check_positive("max pull", max_pull)?;
    let n = estimates.len();
    if n < 2 {
        return Err(AdequacyError::TooFewSamples {
            what: "consistency test (runs)",
            needed: 2,
            got: n,
        });
    }
    for e in estimates {
        if !e.value.is_finite() {
            return Err(AdequacyError::InvalidParameter {
                what: "run estimate",
                value: e.value,
                why: "must be finite",
            });
        }
        check_positive("standard error", e.std_error)?;
    }
    let weighted = |skip: Option<usize>| {
        let (mut sw, mut swx) = (0.0, 0.0);
        for (i, e) in estimates.iter().enumerate() {
            if Some(i) != skip {
                let w = e.std_error.powi(-2);
                sw += w;
                swx += w * e.value;
            }
        }
        (swx / sw, sw.recip().sqrt())
    };
    let (mu, se) = weighted(None);
    let chi_square: f64 = estimates
        .iter()
        .map(|e| ((e.value - mu) / e.std_error).powi(2))
        .sum();
    let dof = n - 1;
    let birge = (chi_square / dof as f64).sqrt();
    let p_value = chi_square_sf(chi_square, dof as f64);
    let consistent = p_value >= alpha;
    let outliers: Vec<RunPull> = estimates
        .iter()
        .enumerate()
        .filter_map(|(i, e)| {
            let (mu_i, se_i) = weighted(Some(i));
            let pull = (e.value - mu_i) / (e.std_error.powi(2) + se_i.powi(2)).sqrt();
            (pull.abs() > max_pull).then(|| RunPull {
                run: e.run.clone(),
                value: e.value,
                pull,
            })
        })
        .collect();
    let mut sentence = if consistent {
        format!(
            "{parameter} is consistent across {n} runs: {} ± {}, Birge ratio {} ({})",
            fmt_num(mu),
            fmt_num(se),
            fmt_num(birge),
            fmt_p(p_value)
        )
    } else {
        format!(
            "{parameter} differs between runs more than its errors allow: Birge ratio {} ({}), \
             weighted mean {} ± {} (scaled)",
            fmt_num(birge),
            fmt_p(p_value),
            fmt_num(mu),
            fmt_num(se * birge.max(1.0))
        )
    };
    for o in &outliers {
        sentence.push_str(&format!(
            "; run {} ({}) is {} standard deviations from the others",
            o.run,
            fmt_num(o.value),
            fmt_num(o.pull.abs())
        ));
    }
    Ok(ConsistencyTest {
        parameter: parameter.to_string(),
        n_runs: n,
        weighted_mean: mu,
        std_error: se,
        chi_square,
        dof,
        birge_ratio: birge,
        scaled_std_error: se * birge.max(1.0),
        p_value,
        consistent,
        outliers,
        sentence,
    })
}
