//! Model adequacy: residual statistics, spectra, envelopes, verdicts and
//! diagnoses in physical terms.
//!
//! Every function takes plain slices: sample times `t` [s] (strictly
//! increasing, near-uniform), a measured channel `y` and its prediction
//! `y_hat` in the channel unit (m for the stretch, rad for the angle), the
//! channel's noise standard deviation `sigma` in the same unit, and the number
//! of fitted parameters `p`. The formulas and their sources are those of
//! `shared/research/anchors-features.md`, section 3 (validation criteria) and
//! section 4 (decay tests).
//!
//! Layout:
//! - [`stats`]: fit %, residual RMS, reduced chi-square, noise floor from the
//!   data, whiteness (autocorrelation, Ljung–Box), information criteria,
//!   cross-run parameter consistency;
//! - [`spectrum`]: residual amplitude spectrum, dominant peaks, peaks near
//!   model frequencies;
//! - [`envelope`]: amplitude envelopes, decay fits, energy-exchange period;
//! - [`verdict`]: the configurable rule set and the per run-channel verdict;
//! - [`diagnose`]: findings in physical words (missing damping, Coulomb
//!   friction, frequency offsets);
//! - [`heldout`]: a validation residual whitened by its covariance under the
//!   estimation's parameter uncertainty (matrices in, residuals out; the
//!   sensitivities come from `investigate::heldout`).

pub mod diagnose;
pub mod envelope;
pub mod heldout;
pub mod spectrum;
pub mod stats;
pub mod verdict;

pub use diagnose::*;
pub use envelope::*;
pub use spectrum::*;
pub use stats::*;
pub use verdict::*;

/// Why an adequacy statistic could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AdequacyError {
    /// A matrix with a non-finite entry, or one whose SVD did not converge.
    #[error("{what}: a non-finite entry, or its decomposition did not converge")]
    NotDecomposable {
        /// Which matrix.
        what: &'static str,
    },
    /// Two slices that must pair up sample by sample differ in length.
    #[error("{what}: lengths differ ({left} vs {right})")]
    LengthMismatch {
        /// Which inputs.
        what: &'static str,
        /// Length of the first slice.
        left: usize,
        /// Length of the second slice.
        right: usize,
    },
    /// Too few samples (or too few degrees of freedom) for the statistic.
    #[error("{what}: needs at least {needed} samples, got {got}")]
    TooFewSamples {
        /// Which statistic.
        what: &'static str,
        /// Minimum number required.
        needed: usize,
        /// Number given.
        got: usize,
    },
    /// A NaN or infinite value in the inputs.
    #[error("{what}: non-finite value at index {index}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// First offending index.
        index: usize,
    },
    /// Sample times are not strictly increasing.
    #[error("sample times are not strictly increasing at index {index}")]
    TimeNotIncreasing {
        /// Index `i` with `t[i] <= t[i-1]`.
        index: usize,
    },
    /// A parameter is outside its valid range.
    #[error("invalid {what}: {value} ({why})")]
    InvalidParameter {
        /// Parameter name.
        what: &'static str,
        /// Value given.
        value: f64,
        /// Valid range in words.
        why: &'static str,
    },
    /// The signal has no variation where variation is needed (e.g. an all-zero
    /// residual for an autocorrelation, a constant measurement for fit %).
    #[error("{0}: signal has zero variance")]
    ZeroVariance(&'static str),
    /// A rule set could not be parsed.
    #[error("cannot parse adequacy thresholds: {0}")]
    Config(String),
}

/// Check that every value is finite.
pub(crate) fn check_finite(what: &'static str, x: &[f64]) -> Result<(), AdequacyError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(AdequacyError::NonFinite { what, index }),
        None => Ok(()),
    }
}

/// Check that two slices have the same length.
pub(crate) fn check_same_len(
    what: &'static str,
    a: &[f64],
    b: &[f64],
) -> Result<(), AdequacyError> {
    if a.len() != b.len() {
        return Err(AdequacyError::LengthMismatch {
            what,
            left: a.len(),
            right: b.len(),
        });
    }
    Ok(())
}

/// Check a minimum length.
pub(crate) fn check_min_len(
    what: &'static str,
    x: &[f64],
    needed: usize,
) -> Result<(), AdequacyError> {
    if x.len() < needed {
        return Err(AdequacyError::TooFewSamples {
            what,
            needed,
            got: x.len(),
        });
    }
    Ok(())
}

/// Check that sample times are finite and strictly increasing.
pub(crate) fn check_times(t: &[f64]) -> Result<(), AdequacyError> {
    check_finite("time", t)?;
    match t.windows(2).position(|w| w[1] <= w[0]) {
        Some(i) => Err(AdequacyError::TimeNotIncreasing { index: i + 1 }),
        None => Ok(()),
    }
}

/// Check a strictly positive, finite parameter.
pub(crate) fn check_positive(what: &'static str, value: f64) -> Result<(), AdequacyError> {
    if !(value.is_finite() && value > 0.0) {
        return Err(AdequacyError::InvalidParameter {
            what,
            value,
            why: "must be finite and > 0",
        });
    }
    Ok(())
}

/// Check a probability strictly between 0 and 1.
pub(crate) fn check_probability(what: &'static str, value: f64) -> Result<(), AdequacyError> {
    if !(value > 0.0 && value < 1.0) {
        return Err(AdequacyError::InvalidParameter {
            what,
            value,
            why: "must lie strictly between 0 and 1",
        });
    }
    Ok(())
}

/// Arithmetic mean (callers guarantee a non-empty slice).
pub(crate) fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Format a number for a sentence: 3 significant digits, scientific notation
/// outside [1e-3, 1e4).
pub(crate) fn fmt_num(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 {
        "0".to_string()
    } else if !(1e-3..1e4).contains(&a) {
        format!("{x:.2e}")
    } else {
        let digits = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.digits$}")
    }
}

/// Format a set value (a threshold, a confidence): like [`fmt_num`] but with
/// trailing zeros dropped ("1.5", "99", "0.01").
pub(crate) fn fmt_set(x: f64) -> String {
    let s = fmt_num(x);
    if s.contains('e') || !s.contains('.') {
        return s;
    }
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// Format a p-value for a sentence ("p < 1e-10" style below 1e-10).
pub(crate) fn fmt_p(p: f64) -> String {
    if p < 1e-10 {
        "p < 1e-10".to_string()
    } else {
        format!("p = {}", fmt_num(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_formatting() {
        assert_eq!(fmt_num(3.2149), "3.21");
        assert_eq!(fmt_num(14.04), "14.0");
        assert_eq!(fmt_num(153.2), "153");
        assert_eq!(fmt_num(0.0123), "0.0123");
        assert_eq!(fmt_num(2.5e-5), "2.50e-5");
        assert_eq!(fmt_p(1e-12), "p < 1e-10");
        assert_eq!(fmt_set(99.0), "99");
        assert_eq!(fmt_set(1.5), "1.5");
        assert_eq!(fmt_set(0.01), "0.01");
        assert_eq!(fmt_set(120.0), "120");
    }
}
