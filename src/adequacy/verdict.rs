//! The adequacy verdict: an explicit, configurable rule set applied per
//! run-channel, with reasons in plain words and the rule itself in words.

use super::stats::{
    chi_square_test, fit_percent, residuals, rms, whiteness_test, ChiSquareTest, WhitenessOptions,
    WhitenessTest,
};
use super::{
    check_probability, check_same_len, check_times, fmt_num, fmt_p, fmt_set, AdequacyError,
};
use serde::{Deserialize, Serialize};

/// The rule set that decides whether a model is adequate for one channel of
/// one run. Every rule that is set must pass. Deserialize from TOML with
/// [`AdequacyThresholds::from_toml_str`]; missing keys take the defaults.
///
/// A rule is switched off with the word `"off"` in place of its number
/// (e.g. `min_ljung_box_p = "off"`); serializing writes `"off"` back.
///
/// Defaults and why:
/// - `max_reduced_chi_square = 1.5`: residuals at most `sqrt(1.5) = 1.22`
///   times the noise floor. A ratio rather than a p-value because with
///   N = 6000 samples the chi-square p-value rejects a 5 % excess
///   (chi2_red = 1.05 gives p ~ 1e-4), far below anything a physical model of
///   a real rig can reach;
/// - `min_chi_square_p = None`: the strict p-value form, off by default;
/// - whiteness over lags 1..=25 with 99 % bounds (MATLAB `resid`), at most
///   `max_lags_outside = 2` of 25 outside (white residuals exceed 2 with
///   probability 0.2 %);
/// - `min_ljung_box_p = 0.01`;
/// - `min_fit_percent = None`: fit % is always reported, and when a minimum
///   is set it can only reject; it never makes a model adequate by itself
///   (a noise-free 99 % fit can still leave structured residuals).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct AdequacyThresholds {
    /// Largest allowed reduced chi-square `sum((r/sigma)^2)/(N - p)`.
    #[serde(with = "off_or")]
    #[schemars(schema_with = "off_or::schema")]
    pub max_reduced_chi_square: Option<f64>,
    /// Smallest allowed upper-tail chi-square p-value `P(X >= chi2)`.
    #[serde(with = "off_or")]
    #[schemars(schema_with = "off_or::schema")]
    pub min_chi_square_p: Option<f64>,
    /// Confidence of the reported reduced chi-square interval. Default 0.99.
    pub chi_square_confidence: f64,
    /// Largest allowed number of autocorrelation lags outside the bounds;
    /// `None` disables the rule.
    #[serde(with = "off_or")]
    #[schemars(schema_with = "off_or::schema")]
    pub max_lags_outside: Option<usize>,
    /// Smallest allowed Ljung–Box p-value; `None` disables the rule.
    #[serde(with = "off_or")]
    #[schemars(schema_with = "off_or::schema")]
    pub min_ljung_box_p: Option<f64>,
    /// Smallest allowed fit % (reject-only); `None`: reported, not judged.
    #[serde(with = "off_or")]
    #[schemars(schema_with = "off_or::schema")]
    pub min_fit_percent: Option<f64>,
    /// Lags, bound confidence and Ljung–Box dof of the whiteness test
    /// (a `[whiteness]` table in TOML).
    pub whiteness: WhitenessOptions,
}

impl Default for AdequacyThresholds {
    fn default() -> Self {
        Self {
            max_reduced_chi_square: Some(1.5),
            min_chi_square_p: None,
            chi_square_confidence: 0.99,
            max_lags_outside: Some(2),
            min_ljung_box_p: Some(0.01),
            min_fit_percent: None,
            whiteness: WhitenessOptions::default(),
        }
    }
}

impl AdequacyThresholds {
    /// Parse a TOML rule set (e.g. `max_reduced_chi_square = 2.0` and a
    /// `[whiteness]` table) and [`validate`](Self::validate) it.
    pub fn from_toml_str(text: &str) -> Result<Self, AdequacyError> {
        let t: Self = toml::from_str(text).map_err(|e| AdequacyError::Config(e.to_string()))?;
        t.validate()?;
        Ok(t)
    }

    /// The rule set as TOML (the form [`from_toml_str`](Self::from_toml_str) reads).
    pub fn to_toml_string(&self) -> Result<String, AdequacyError> {
        toml::to_string(self).map_err(|e| AdequacyError::Config(e.to_string()))
    }

    /// Check the ranges, and that at least one noise-floor or whiteness rule
    /// is active (fit % alone must never make a model adequate).
    pub fn validate(&self) -> Result<(), AdequacyError> {
        if let Some(v) = self.max_reduced_chi_square {
            if !(v.is_finite() && v > 0.0) {
                return Err(AdequacyError::Config(format!(
                    "max_reduced_chi_square must be > 0, got {v}"
                )));
            }
        }
        for (name, p) in [
            ("min_chi_square_p", self.min_chi_square_p),
            ("min_ljung_box_p", self.min_ljung_box_p),
        ] {
            if let Some(p) = p {
                check_probability(name, p).map_err(|e| AdequacyError::Config(e.to_string()))?;
            }
        }
        check_probability("chi_square_confidence", self.chi_square_confidence)
            .and_then(|_| check_probability("whiteness.confidence", self.whiteness.confidence))
            .map_err(|e| AdequacyError::Config(e.to_string()))?;
        if self.whiteness.max_lag == 0 || self.whiteness.dof_reduction >= self.whiteness.max_lag {
            return Err(AdequacyError::Config(
                "whiteness.max_lag must be >= 1 and exceed whiteness.dof_reduction".to_string(),
            ));
        }
        if self.max_reduced_chi_square.is_none()
            && self.min_chi_square_p.is_none()
            && self.max_lags_outside.is_none()
            && self.min_ljung_box_p.is_none()
        {
            return Err(AdequacyError::Config(
                "no noise-floor or whiteness rule is set; fit % alone cannot decide adequacy"
                    .to_string(),
            ));
        }
        Ok(())
    }

    /// Probability that a correct model fails one channel (white Gaussian
    /// residuals at the stated sigma), a union bound over the rules: the
    /// Ljung-Box level, plus the chance that more than `max_lags_outside` of
    /// the `max_lag` (nearly independent) autocorrelations leave their bounds
    /// (binomial), plus the chi-square tails (the reduced chi-square's tail
    /// above its maximum is below 1e-6 for N >= 400 at 1.5 and is left out;
    /// the p-value rule's tail is its level).
    pub fn nominal_false_rejection(&self) -> f64 {
        let mut alpha = 0.0;
        if let Some(p) = self.min_ljung_box_p {
            alpha += p;
        }
        if let Some(p) = self.min_chi_square_p {
            alpha += p;
        }
        if let Some(k) = self.max_lags_outside {
            let n = self.whiteness.max_lag as i32;
            let q = 1.0 - self.whiteness.confidence;
            let mut at_most = 0.0;
            let mut binom = 1.0;
            for j in 0..=(k as i32).min(n) {
                if j > 0 {
                    binom *= (n - j + 1) as f64 / j as f64;
                }
                at_most += binom * q.powi(j) * (1.0 - q).powi(n - j);
            }
            alpha += (1.0 - at_most).max(0.0);
        }
        alpha.min(1.0)
    }

    /// The rule in words, for the report.
    pub fn describe(&self) -> String {
        let mut rules = Vec::new();
        if let Some(v) = self.max_reduced_chi_square {
            rules.push(format!(
                "the reduced chi-square against the channel's noise floor, \
                 sum(((y - y_hat)/sigma)^2)/(N - p), is at most {} (residual RMS at most {} \
                 times sigma)",
                fmt_set(v),
                fmt_num(v.sqrt())
            ));
        }
        if let Some(p) = self.min_chi_square_p {
            rules.push(format!(
                "the chi-square with N - p degrees of freedom has upper-tail p >= {}",
                fmt_set(p)
            ));
        }
        let w = &self.whiteness;
        let pct = fmt_set(100.0 * w.confidence);
        if let Some(k) = self.max_lags_outside {
            rules.push(format!(
                "at most {k} of the residual autocorrelations at lags 1..{} (samples) lie outside \
                 the {pct} % bounds ±z/sqrt(N)",
                w.max_lag
            ));
        }
        if let Some(p) = self.min_ljung_box_p {
            rules.push(format!(
                "the Ljung–Box test over {} lags ({} degrees of freedom) gives p >= {}",
                w.max_lag,
                w.max_lag - w.dof_reduction,
                fmt_set(p)
            ));
        }
        if let Some(f) = self.min_fit_percent {
            rules.push(format!("the fit is at least {} %", fmt_set(f)));
        }
        let list: Vec<String> = rules
            .iter()
            .enumerate()
            .map(|(i, r)| format!("({}) {r}", i + 1))
            .collect();
        let fit_note = if self.min_fit_percent.is_some() {
            "The fit percentage 100 (1 - ||y - y_hat|| / ||y - mean(y)||) can only reject; it \
             never makes a model adequate by itself."
        } else {
            "The fit percentage 100 (1 - ||y - y_hat|| / ||y - mean(y)||) is reported but does \
             not decide adequacy."
        };
        let alpha = self.nominal_false_rejection();
        format!(
            "A model is adequate for a channel of a run when all of these hold: {}. {fit_note} A held-out run is \
             re-simulated with the parameters estimated from the other runs; their uncertainty (covariance Sigma) is \
             carried into its prediction through the run's exact sensitivities J (covariance I + J Sigma J^T of the \
             weighted residuals), and the rules are applied to the residual whitened by it. So a correct model fails \
             a channel with probability at most {} % (nominal false-rejection rate: {}), and a run of c channels with \
             at most c times that.",
            list.join("; "),
            fmt_set(100.0 * alpha),
            self.rates_text()
        )
    }
}

impl AdequacyThresholds {
    /// The parts of [`Self::nominal_false_rejection`] in words.
    fn rates_text(&self) -> String {
        let mut parts = vec![];
        if let Some(p) = self.min_ljung_box_p {
            parts.push(format!("Ljung-Box {} %", fmt_set(100.0 * p)));
        }
        if self.max_lags_outside.is_some() {
            let lags = AdequacyThresholds {
                min_ljung_box_p: None,
                min_chi_square_p: None,
                ..self.clone()
            };
            parts.push(format!(
                "lags outside {} %",
                fmt_num(100.0 * lags.nominal_false_rejection())
            ));
        }
        if let Some(p) = self.min_chi_square_p {
            parts.push(format!("chi-square p-value {} %", fmt_set(100.0 * p)));
        }
        parts.join(", ")
    }
}

/// Serde helpers: an optional limit is a number, or the word "off".
mod off_or {
    use serde::de::Error;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum OffOr<T> {
        Value(T),
        Word(String),
    }

    /// JSON Schema of the field: a number, or the word "off".
    pub fn schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({ "anyOf": [{ "type": "number" }, { "const": "off" }] })
    }

    pub fn serialize<S: Serializer, T: Serialize>(v: &Option<T>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(x) => x.serialize(s),
            None => s.serialize_str("off"),
        }
    }

    pub fn deserialize<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
    where
        D: Deserializer<'de>,
        T: Deserialize<'de>,
    {
        match OffOr::<T>::deserialize(d)? {
            OffOr::Value(v) => Ok(Some(v)),
            OffOr::Word(w) if w == "off" => Ok(None),
            OffOr::Word(w) => Err(D::Error::custom(format!(
                "expected a number or \"off\", got \"{w}\""
            ))),
        }
    }
}

/// The statistics a verdict is based on, for one run-channel.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ChannelStatistics {
    /// Number of samples N.
    pub n: usize,
    /// NRMSE fit [%].
    pub fit_percent: f64,
    /// Residual RMS, channel unit.
    pub residual_rms: f64,
    /// Noise floor sigma used, channel unit.
    pub sigma: f64,
    /// Chi-square test against sigma.
    pub chi_square: ChiSquareTest,
    /// Whiteness test.
    pub whiteness: WhitenessTest,
}

/// Which rule a check applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Rule {
    /// Reduced chi-square at most a maximum.
    ReducedChiSquare,
    /// Chi-square upper-tail p-value at least a minimum.
    ChiSquareP,
    /// Number of ACF lags outside the bounds at most a maximum.
    LagsOutside,
    /// Ljung–Box p-value at least a minimum.
    LjungBox,
    /// Fit % at least a minimum.
    FitPercent,
}

/// One rule applied to one run-channel.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct RuleCheck {
    /// The rule.
    pub rule: Rule,
    /// Whether it passed.
    pub passed: bool,
    /// The finding in words.
    pub sentence: String,
}

/// The verdict for one run-channel.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ChannelVerdict {
    /// All set rules passed.
    pub adequate: bool,
    /// Why the model is inadequate, in plain words (empty when adequate).
    pub reasons: Vec<String>,
    /// Every rule applied, passed or not.
    pub checks: Vec<RuleCheck>,
}

/// Statistics and verdict for one run-channel.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ChannelAssessment {
    /// The statistics.
    pub statistics: ChannelStatistics,
    /// The verdict.
    pub verdict: ChannelVerdict,
}

/// Compute the verdict statistics of one run-channel: fit %, residual RMS,
/// chi-square against `sigma` (channel unit) with `n_params` fitted
/// parameters, and the whiteness test configured in `thresholds`.
pub fn channel_statistics(
    t: &[f64],
    y: &[f64],
    y_hat: &[f64],
    sigma: f64,
    n_params: usize,
    thresholds: &AdequacyThresholds,
) -> Result<ChannelStatistics, AdequacyError> {
    check_times(t)?;
    check_same_len("time vs measured", t, y)?;
    let r = residuals(y, y_hat)?;
    Ok(ChannelStatistics {
        n: r.len(),
        fit_percent: fit_percent(y, y_hat)?,
        residual_rms: rms(&r)?,
        sigma,
        chi_square: chi_square_test(&r, sigma, n_params, thresholds.chi_square_confidence)?,
        whiteness: whiteness_test(&r, &thresholds.whiteness)?,
    })
}

/// Apply the rule set to computed statistics.
pub fn judge(stats: &ChannelStatistics, thresholds: &AdequacyThresholds) -> ChannelVerdict {
    let mut checks = Vec::new();
    let c = &stats.chi_square;
    let ratio = fmt_num(c.rms_over_sigma);
    if let Some(max) = thresholds.max_reduced_chi_square {
        let passed = c.reduced <= max;
        let mut sentence = if passed {
            format!(
                "residuals are at the noise floor: {ratio} times sigma (reduced chi-square {} <= {})",
                fmt_num(c.reduced),
                fmt_set(max)
            )
        } else {
            format!(
                "residuals are {ratio} times the noise floor (reduced chi-square {} > {})",
                fmt_num(c.reduced),
                fmt_set(max)
            )
        };
        if c.reduced < c.reduced_interval.0 {
            sentence.push_str(
                "; they are smaller than the noise floor allows: sigma is overstated or the \
                 model over-fits",
            );
        }
        checks.push(RuleCheck {
            rule: Rule::ReducedChiSquare,
            passed,
            sentence,
        });
    }
    if let Some(min) = thresholds.min_chi_square_p {
        let passed = c.p_upper >= min;
        checks.push(RuleCheck {
            rule: Rule::ChiSquareP,
            passed,
            sentence: format!(
                "chi-square {} with {} degrees of freedom: upper-tail {} ({} {})",
                fmt_num(c.chi_square),
                c.dof,
                fmt_p(c.p_upper),
                if passed { ">=" } else { "<" },
                fmt_set(min)
            ),
        });
    }
    let w = &stats.whiteness;
    let pct = fmt_set(100.0 * w.confidence);
    let lags = w.acf.len();
    if let Some(max) = thresholds.max_lags_outside {
        let k = w.n_outside();
        checks.push(RuleCheck {
            rule: Rule::LagsOutside,
            passed: k <= max,
            sentence: format!(
                "{k} of {lags} lags outside the {pct} % bounds (at most {max} allowed)"
            ),
        });
    }
    if let Some(min) = thresholds.min_ljung_box_p {
        let passed = w.ljung_box_p >= min;
        checks.push(RuleCheck {
            rule: Rule::LjungBox,
            passed,
            sentence: format!(
                "Ljung-Box Q = {} on {} degrees of freedom, {} ({} {})",
                fmt_num(w.ljung_box_q),
                w.dof,
                fmt_p(w.ljung_box_p),
                if passed { ">=" } else { "<" },
                fmt_set(min)
            ),
        });
    }
    if let Some(min) = thresholds.min_fit_percent {
        let passed = stats.fit_percent >= min;
        checks.push(RuleCheck {
            rule: Rule::FitPercent,
            passed,
            sentence: format!(
                "fit {} % ({} {} %)",
                fmt_num(stats.fit_percent),
                if passed { ">=" } else { "<" },
                fmt_set(min)
            ),
        });
    }
    let adequate = checks.iter().all(|c| c.passed);
    let mut reasons = Vec::new();
    for ch in checks.iter().filter(|c| !c.passed) {
        match ch.rule {
            Rule::ReducedChiSquare | Rule::ChiSquareP | Rule::FitPercent => {
                reasons.push(ch.sentence.clone())
            }
            // Both whiteness failures are reported as one reason below.
            Rule::LagsOutside | Rule::LjungBox => {}
        }
    }
    let white_failed = checks
        .iter()
        .any(|c| !c.passed && matches!(c.rule, Rule::LagsOutside | Rule::LjungBox));
    if white_failed {
        reasons.push(format!(
            "residuals are correlated: {} of {lags} lags outside the {pct} % bounds, Ljung-Box {}",
            w.n_outside(),
            fmt_p(w.ljung_box_p)
        ));
    }
    ChannelVerdict {
        adequate,
        reasons,
        checks,
    }
}

/// Statistics and verdict of one run-channel in one call
/// ([`channel_statistics`] then [`judge`]).
pub fn assess_channel(
    t: &[f64],
    y: &[f64],
    y_hat: &[f64],
    sigma: f64,
    n_params: usize,
    thresholds: &AdequacyThresholds,
) -> Result<ChannelAssessment, AdequacyError> {
    thresholds.validate()?;
    let statistics = channel_statistics(t, y, y_hat, sigma, n_params, thresholds)?;
    let verdict = judge(&statistics, thresholds);
    Ok(ChannelAssessment {
        statistics,
        verdict,
    })
}

impl ChannelAssessment {
    /// A readable block for the text report, headed by `label`
    /// (e.g. "run 2, stretch [m]").
    pub fn render_text(&self, label: &str) -> String {
        let s = &self.statistics;
        let mut out = format!(
            "{label}: {}\n  fit {} %, residual RMS {} (sigma {}), reduced chi-square {} \
             (white-noise {} % interval {}..{})\n  {} of {} lags outside ±{}, Ljung-Box Q {} \
             ({})\n",
            if self.verdict.adequate {
                "ADEQUATE"
            } else {
                "NOT ADEQUATE"
            },
            fmt_num(s.fit_percent),
            fmt_num(s.residual_rms),
            fmt_num(s.sigma),
            fmt_num(s.chi_square.reduced),
            fmt_set(100.0 * s.chi_square.confidence),
            fmt_num(s.chi_square.reduced_interval.0),
            fmt_num(s.chi_square.reduced_interval.1),
            s.whiteness.n_outside(),
            s.whiteness.acf.len(),
            fmt_num(s.whiteness.bound),
            fmt_num(s.whiteness.ljung_box_q),
            fmt_p(s.whiteness.ljung_box_p),
        );
        for r in &self.verdict.reasons {
            out.push_str(&format!("  - {r}\n"));
        }
        out
    }
}
