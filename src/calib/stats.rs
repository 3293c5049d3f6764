//! Small statistics helpers shared by the calibration fits.

use serde::Serialize;

/// An estimate with its standard error and a two-sided confidence interval.
/// In JSON it takes the one shape of every estimate,
/// [`crate::estimate::Estimate`] (`{value, std_err, ci95, unit}`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(into = "crate::estimate::Estimate")]
pub struct Estimate {
    /// Point estimate [unit of the quantity].
    pub value: f64,
    /// Standard error [same unit] (NaN when there are no residual degrees of freedom).
    pub std_error: f64,
    /// Lower confidence limit [same unit] (for a pull-test Ft, cut at its lower bound).
    pub ci_low: f64,
    /// Upper confidence limit [same unit].
    pub ci_high: f64,
    /// Unit of the quantity, e.g. "N/m".
    pub unit: &'static str,
}

impl From<Estimate> for crate::estimate::Estimate {
    fn from(e: Estimate) -> Self {
        let finite = |x: f64| x.is_finite().then_some(x);
        crate::estimate::Estimate {
            value: e.value,
            std_err: finite(e.std_error),
            ci95: (e.ci_low.is_finite() || e.ci_high.is_finite()).then_some([e.ci_low, e.ci_high]),
            unit: e.unit.to_string(),
            ci95_profile: None,
            identifiability: None,
            free: None,
            meaning: None,
        }
    }
}

impl schemars::JsonSchema for Estimate {
    fn inline_schema() -> bool {
        true
    }
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "Estimate".into()
    }
    fn json_schema(generator: &mut schemars::SchemaGenerator) -> schemars::Schema {
        generator.subschema_for::<crate::estimate::Estimate>()
    }
}

impl Estimate {
    /// value +- t_{(1+confidence)/2, dof} * se (NaN limits when dof = 0).
    pub fn with_t(
        value: f64,
        std_error: f64,
        dof: usize,
        confidence: f64,
        unit: &'static str,
    ) -> Estimate {
        let t = t_quantile((1.0 + confidence) / 2.0, dof);
        Estimate {
            value,
            std_error,
            ci_low: value - t * std_error,
            ci_high: value + t * std_error,
            unit,
        }
    }

    /// True when `x` lies inside the confidence interval.
    pub fn covers(&self, x: f64) -> bool {
        self.ci_low <= x && x <= self.ci_high
    }
}

pub use crate::dist::{f_upper_p, t_quantile, t_two_sided_p};
