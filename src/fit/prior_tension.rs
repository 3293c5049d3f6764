//! Does a prior agree with the data? Each prior's tension in standard errors:
//! the data's own estimate of the prior's quantity against the prior, over the
//! spread both allow.
//!
//! No refit without the prior is needed. In the linearised problem the prior
//! is one row `a'theta = b` of weight `1/s` among the data's rows; leaving it
//! out (a rank-one downdate of the posterior covariance `C`) moves the
//! estimate of `a'theta` from the posterior's `d = a'theta - b` away from the
//! prior to `d s^2 / (s^2 - q)`, `q = a'C a`, with the data's variance
//! `q s^2 / (s^2 - q)`. The tension is
//!
//! ```text
//! T = |a'theta_data - b| / sqrt(var_data + s^2) = |d| / sqrt(s^2 - q)
//! ```
//!
//! (the leave-one-out standardised residual of the prior row). The data's
//! variance is scaled by the reduced chi-square when that is above 1, so an
//! underestimated noise never makes a conflict.

use super::dynamic::{DynamicFit, FitSetup};
use serde::Serialize;

/// Above this many standard errors a prior conflicts with the data.
pub const MAX_PRIOR_TENSION: f64 = 3.0;

/// When the data carry less than this share of the information the prior
/// has on its quantity (`1 - q/s^2`), they cannot test it.
const MIN_DATA_SHARE: f64 = 1e-9;

/// One prior against the data.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct PriorTension {
    /// The parameter the prior is on.
    pub parameter: String,
    /// The prior's mean (at the fitted values of the parameters it is
    /// conditioned on, for a conditional prior) and standard deviation.
    pub prior_mean: f64,
    /// The prior's standard deviation.
    pub prior_sd: f64,
    /// The fitted value (with the prior).
    pub posterior: f64,
    /// What the data alone say (linearised: the fit with the prior's row
    /// taken out), when they carry information on it.
    pub data_alone: Option<f64>,
    /// The data alone's standard error.
    pub data_alone_std_err: Option<f64>,
    /// `|data_alone - prior_mean| / sqrt(data_alone_std_err^2 + prior_sd^2)`;
    /// `None` when the data cannot test the prior.
    pub tension: Option<f64>,
    /// The tension is above [`MAX_PRIOR_TENSION`].
    pub conflicts: bool,
}

impl PriorTension {
    /// A sentence for the warnings when the prior conflicts.
    pub fn sentence(&self) -> Option<String> {
        let t = self.tension.filter(|_| self.conflicts)?;
        Some(format!(
            "the prior {} = {} +- {} conflicts with the data: tension {t:.1} standard errors \
             (the data alone say {} +- {}, the fit with the prior {}); the prior or the model is \
             wrong, and the estimates are in question",
            self.parameter,
            crate::numfmt::fmt_sig(self.prior_mean, 6),
            crate::numfmt::fmt_sig(self.prior_sd, 3),
            crate::numfmt::fmt_sig(self.data_alone.unwrap_or(f64::NAN), 6),
            crate::numfmt::fmt_sig(self.data_alone_std_err.unwrap_or(f64::NAN), 3),
            crate::numfmt::fmt_sig(self.posterior, 6),
        ))
    }
}

/// The tension of every prior of `setup` at the solution `fit`; priors on a
/// held parameter (no column) are left out. Empty without an uncertainty
/// analysis.
pub fn prior_tensions(
    setup: &FitSetup,
    fit: &DynamicFit,
    names: &dyn Fn(usize) -> String,
) -> Vec<PriorTension> {
    let Some(u) = fit.result.uncertainty.as_ref() else {
        return vec![];
    };
    // The posterior covariance without the reduced chi-square's scaling (the
    // prior rows carry their own sd), the data's part scaled back below.
    let rv = u.residual_variance;
    if !(rv.is_finite() && rv > 0.0) {
        return vec![];
    }
    let column = |param: usize| fit.layout.free.iter().position(|&f| f == param);
    let mut out = vec![];
    for prior in &setup.priors {
        let Some(c0) = column(prior.param) else {
            continue;
        };
        // The row a'theta: 1 on the parameter, -slope on each it is given.
        let mut a: Vec<(usize, f64)> = vec![(c0, 1.0)];
        a.extend(
            prior
                .given
                .iter()
                .filter_map(|g| column(g.param).map(|c| (c, -g.slope))),
        );
        let q: f64 = a
            .iter()
            .map(|&(i, ai)| {
                a.iter()
                    .map(|&(j, aj)| ai * aj * u.covariance[i][j])
                    .sum::<f64>()
            })
            .sum::<f64>()
            / rv;
        let s2 = prior.sd * prior.sd;
        let d = prior.residual(&fit.params) * prior.sd;
        let mean = fit.params[prior.param] - d;
        let share = 1.0 - q / s2;
        let (data_alone, data_se, tension) = if q.is_finite() && q >= 0.0 && share > MIN_DATA_SHARE
        {
            let shift = d / share;
            let var_data = q / share * rv.max(1.0);
            let t = shift.abs() / (var_data + s2).sqrt();
            (Some(mean + shift), Some(var_data.sqrt()), Some(t))
        } else {
            (None, None, None)
        };
        out.push(PriorTension {
            parameter: names(prior.param),
            prior_mean: mean,
            prior_sd: prior.sd,
            posterior: fit.params[prior.param],
            data_alone,
            data_alone_std_err: data_se,
            tension,
            conflicts: tension.is_some_and(|t| t > MAX_PRIOR_TENSION),
        });
    }
    out
}
