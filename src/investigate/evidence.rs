//! The static calibration as evidence for the dynamic fits.
//!
//! The pull test measures the spring law independently of any motion. Each
//! dynamic fit of the climb carries it as a jointly Gaussian prior (means and
//! covariance from the pull-test fit), and every estimate is compared with it.
//! Which law is the right comparison depends on the model's spring:
//! - a `spring-cubic` model has the force `Ft + k r + k3 r^3`: it is compared
//!   with the pull test's cubic law (Ft, k, k3);
//! - a linear model has `Ft + k r`. When the pull test's linear law holds it is
//!   that law's (Ft, k). When the pull test shows the spring stiffens or softens
//!   (k3 significant), a linear model of the motion measures the spring's
//!   tangent at the static stretch rs, where the bob oscillates:
//!   `k_t = k + 3 k3 rs^2` and the intercept of the tangent
//!   `Ft_t = Ft - 2 k3 rs^3`, with rs solving `Ft + k rs + k3 rs^3 = mu g`.
//!   Their covariance follows by the delta method, with rs's own dependence on
//!   the law included.

use crate::calib::pull::PullFit;
use crate::fit::dynamic::{joint_gaussian_priors, Prior, PriorError};
use crate::model::{Feature, Model, SpringPendulum};
use serde::Serialize;

/// Which reading of the pull test a model is compared with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
#[serde(tag = "law", rename_all = "snake_case")]
pub enum CalibrationLaw {
    /// The linear law `F = Ft + k x`.
    Linear,
    /// The cubic law `F = Ft + k x + k3 x^3`.
    Cubic,
    /// The cubic law's tangent at the static stretch (a linear model of a
    /// spring whose pull test shows it is not linear).
    TangentAtStaticStretch {
        /// The static stretch rs [m] the tangent is taken at.
        static_stretch_m: f64,
    },
}

impl CalibrationLaw {
    /// The law in words: which reading of the pull test.
    pub fn words(&self) -> String {
        match self {
            CalibrationLaw::Linear => "the pull test's linear law".to_string(),
            CalibrationLaw::Cubic => "the pull test's cubic law".to_string(),
            CalibrationLaw::TangentAtStaticStretch { static_stretch_m } => format!(
                "the tangent of the pull test's cubic law at the static stretch {:.4} m",
                static_stretch_m
            ),
        }
    }
}

/// The pull test read as an independent measurement of a model's spring parameters.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Calibration {
    /// The law read.
    pub law: CalibrationLaw,
    /// Parameter names (model names: `Ft`, `k`, `k3`).
    pub parameters: Vec<String>,
    /// Measured values, in the order of `parameters`.
    pub values: Vec<f64>,
    /// Their covariance (products of the parameters' units).
    pub covariance: Vec<Vec<f64>>,
    /// Degrees of freedom of the pull test's residual scale: its standard
    /// errors are estimated from that many residuals, not known.
    pub dof: usize,
}

impl Calibration {
    /// The measurement a model's spring parameters are compared with, or `None`
    /// when the pull test gives no usable one (no finite standard errors).
    /// `gravity_force_n` is `mu g` of the rig (the bob's weight plus half the
    /// spring's), needed only for the tangent.
    pub fn for_model(
        pull: &PullFit,
        model: &SpringPendulum,
        gravity_force_n: Option<f64>,
    ) -> Option<Calibration> {
        let linear = || Calibration {
            law: CalibrationLaw::Linear,
            parameters: vec!["Ft".into(), "k".into()],
            values: vec![pull.ft.value, pull.k.value],
            covariance: pull.covariance.iter().map(|r| r.to_vec()).collect(),
            dof: pull.dof,
        };
        let cal = match (&pull.cubic, model.has(Feature::SpringCubic)) {
            (Some(c), true) => Calibration {
                law: CalibrationLaw::Cubic,
                parameters: vec!["Ft".into(), "k".into(), "k3".into()],
                values: vec![c.ft.value, c.k.value, c.k3.value],
                covariance: c.covariance.iter().map(|r| r.to_vec()).collect(),
                dof: pull.dof.saturating_sub(1),
            },
            (Some(c), false) if c.significant => match gravity_force_n {
                Some(w) => tangent([c.ft.value, c.k.value, c.k3.value], &c.covariance, w)
                    .map(|t| Calibration {
                        dof: pull.dof.saturating_sub(1),
                        ..t
                    })
                    .unwrap_or_else(linear),
                None => linear(),
            },
            _ => linear(),
        };
        let usable = cal.values.iter().all(|v| v.is_finite())
            && (0..cal.values.len())
                .all(|i| cal.covariance[i][i].is_finite() && cal.covariance[i][i] > 0.0);
        usable.then_some(cal)
    }

    /// Standard error of a parameter's measurement.
    pub fn std_err(&self, name: &str) -> Option<f64> {
        let i = self.parameters.iter().position(|p| p == name)?;
        Some(self.covariance[i][i].sqrt())
    }

    /// Measured value of a parameter.
    pub fn value(&self, name: &str) -> Option<f64> {
        let i = self.parameters.iter().position(|p| p == name)?;
        Some(self.values[i])
    }

    /// The measurement as priors of a fit of `model` (the chain of conditionals
    /// of one jointly Gaussian measurement). Parameters the model lacks are
    /// left out (their marginal is what remains).
    pub fn priors(&self, model: &SpringPendulum) -> Result<Vec<Prior>, PriorError> {
        let kept: Vec<(usize, usize)> = self
            .parameters
            .iter()
            .enumerate()
            .filter_map(|(i, n)| model.param_index(n).map(|j| (i, j)))
            .collect();
        let params: Vec<usize> = kept.iter().map(|&(_, j)| j).collect();
        let means: Vec<f64> = kept.iter().map(|&(i, _)| self.values[i]).collect();
        let covariance: Vec<Vec<f64>> = kept
            .iter()
            .map(|&(a, _)| kept.iter().map(|&(b, _)| self.covariance[a][b]).collect())
            .collect();
        joint_gaussian_priors(&params, &means, &covariance)
    }

    /// What was carried, in words (`Ft = ... +- ..., k = ...`).
    pub fn describe(&self) -> String {
        let law = self.law.words();
        let values: Vec<String> = self
            .parameters
            .iter()
            .zip(&self.values)
            .enumerate()
            .map(|(i, (n, v))| {
                // The report's one number style (value rounded to its standard error).
                let se = self.covariance[i][i].sqrt();
                format!("{n} = {}", crate::numfmt::fmt_value_unc(*v, se, ""))
            })
            .collect();
        format!("{law} ({})", values.join(", "))
    }
}

/// The tangent of the cubic law (Ft, k, k3) at the static stretch under the
/// weight `w` [N], with its delta-method covariance; `None` when the law has
/// no positive stiffness there.
fn tangent(law: [f64; 3], covariance: &[[f64; 3]; 3], w: f64) -> Option<Calibration> {
    let [ft, k, k3] = law;
    // Static stretch: Newton on F(r) = Ft + k r + k3 r^3 = w from the linear guess.
    let mut rs = ((w - ft) / k).max(0.0);
    for _ in 0..50 {
        let f = ft + k * rs + k3 * rs.powi(3) - w;
        let df = k + 3.0 * k3 * rs * rs;
        if df.is_nan() || df <= 0.0 {
            return None;
        }
        let step = f / df;
        rs -= step;
        if step.abs() <= 1e-15 * (1.0 + rs.abs()) {
            break;
        }
    }
    let stiffness = k + 3.0 * k3 * rs * rs;
    if !rs.is_finite() || rs < 0.0 || stiffness.is_nan() || stiffness <= 0.0 {
        return None;
    }
    // d rs / d (Ft, k, k3) from F(rs; law) = w.
    let drs = [-1.0 / stiffness, -rs / stiffness, -rs.powi(3) / stiffness];
    let dk_t: [f64; 3] =
        std::array::from_fn(|i| [0.0, 1.0, 3.0 * rs * rs][i] + 6.0 * k3 * rs * drs[i]);
    let dft_t: [f64; 3] =
        std::array::from_fn(|i| [1.0, 0.0, -2.0 * rs.powi(3)][i] - 6.0 * k3 * rs * rs * drs[i]);
    let jac = [dft_t, dk_t];
    let cov: Vec<Vec<f64>> = (0..2)
        .map(|a| {
            (0..2)
                .map(|b| {
                    (0..3)
                        .flat_map(|i| (0..3).map(move |j| (i, j)))
                        .map(|(i, j)| jac[a][i] * covariance[i][j] * jac[b][j])
                        .sum()
                })
                .collect()
        })
        .collect();
    Some(Calibration {
        law: CalibrationLaw::TangentAtStaticStretch {
            static_stretch_m: rs,
        },
        parameters: vec!["Ft".into(), "k".into()],
        values: vec![ft - 2.0 * k3 * rs.powi(3), stiffness],
        covariance: cov,
        // The caller knows the pull test's degrees of freedom.
        dof: 0,
    })
}

/// A dynamic estimate beside its static measurement.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct StaticBesideDynamic {
    /// Parameter name.
    pub parameter: String,
    /// Static (pull-test) value and standard error.
    pub static_value: (f64, f64),
    /// Dynamic estimate and its standard error (none when held or on a bound).
    pub dynamic_value: (f64, Option<f64>),
    /// `(dynamic - static) / sqrt(se_static^2 + se_dynamic^2)`.
    pub z: f64,
    /// `z` as the normal quantile of the same two-sided p-value once the
    /// pull test's standard error is read as estimated, not known: `z` is
    /// then Student-t with the Welch-Satterthwaite degrees of freedom
    /// `(se_s^2 + se_d^2)^2 / (se_s^4 / dof)` (the dynamic fit's thousands of
    /// residuals count as infinitely many). The guards compare this one with
    /// their thresholds: a pull test of 18 points whose residual scale came
    /// out small by chance must not make a true model contradict it.
    pub z_normal: f64,
    /// `(dynamic - static) / static` (dimensionless).
    pub relative_difference: f64,
}

/// Every parameter of the calibration beside the fit's estimate.
pub fn beside(
    cal: &Calibration,
    fit: &crate::fit::identify::FitSummary,
) -> Vec<StaticBesideDynamic> {
    cal.parameters
        .iter()
        .enumerate()
        .filter_map(|(i, name)| {
            let p = fit.parameters.get(name)?;
            if !p.is_free() {
                return None;
            }
            let se_static = cal.covariance[i][i].sqrt();
            let se_dynamic = p.std_err.unwrap_or(0.0);
            let combined = (se_static.powi(2) + se_dynamic.powi(2)).sqrt();
            let z = (p.value - cal.values[i]) / combined;
            Some(StaticBesideDynamic {
                parameter: name.clone(),
                static_value: (cal.values[i], se_static),
                dynamic_value: (p.value, p.std_err),
                z,
                z_normal: normal_equivalent(z, se_static, se_dynamic, cal.dof),
                relative_difference: (p.value - cal.values[i]) / cal.values[i],
            })
        })
        .collect()
}

/// A Student-t statistic as the normal quantile of the same two-sided
/// p-value; `se_static` is estimated with `dof` degrees of freedom,
/// `se_dynamic` taken as known (see [`StaticBesideDynamic::z_normal`]).
fn normal_equivalent(z: f64, se_static: f64, se_dynamic: f64, dof: usize) -> f64 {
    if !z.is_finite() || dof == 0 || se_static <= 0.0 {
        return z;
    }
    let total = se_static.powi(2) + se_dynamic.powi(2);
    let welch = total.powi(2) / (se_static.powi(4) / dof as f64);
    // Beyond a few hundred degrees of freedom t is normal to the digits used.
    if welch > 1e4 {
        return z;
    }
    let p = crate::dist::t_two_sided_p(z, welch.floor().max(1.0) as usize);
    if p <= 0.0 {
        return z;
    }
    z.signum() * crate::dist::normal_quantile(1.0 - p / 2.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tension_against_an_estimated_scale_is_read_as_student_t() {
        // SciPy 1.17: 2 t.sf(t, dof) and norm.isf(p / 2), the dynamic error
        // negligible so the Welch-Satterthwaite dof is the pull test's own.
        for (t, dof, z) in [
            (3.0, 16, 2.6323558631883603),
            (-4.3, 16, -3.454819780468411),
            (3.0, 5, 2.1687818754192185),
        ] {
            let got = normal_equivalent(t, 1.0, 1e-9, dof);
            assert!(
                (got - z).abs() < 1e-6,
                "t {t} dof {dof}: {got} vs SciPy {z}"
            );
        }
        // A dynamic error as large as the static one doubles the dof (Welch).
        let even = normal_equivalent(3.0, 1.0, 1.0, 8);
        assert!((even - normal_equivalent(3.0, 1.0, 1e-9, 32)).abs() < 1e-9);
        // A well-determined scale leaves z as it is.
        assert_eq!(normal_equivalent(3.0, 1.0, 0.0, 1_000_000), 3.0);
    }

    #[test]
    fn tangent_of_a_cubic_law_matches_finite_differences_of_the_force() {
        // F = 5 + 170 x + 230 x^3 under 18.5 N.
        let law = [5.0, 170.0, 230.0];
        let cov = [[1e-3, 0.0, 0.0], [0.0, 0.5, -20.0], [0.0, -20.0, 3000.0]];
        let cal = tangent(law, &cov, 18.5).expect("positive stiffness");
        let CalibrationLaw::TangentAtStaticStretch {
            static_stretch_m: rs,
        } = cal.law
        else {
            panic!("not a tangent: {:?}", cal.law)
        };
        let force = |x: f64| law[0] + law[1] * x + law[2] * x.powi(3);
        assert!(
            (force(rs) - 18.5).abs() < 1e-12,
            "rs does not balance the weight"
        );
        let h = 1e-6;
        let slope = (force(rs + h) - force(rs - h)) / (2.0 * h);
        assert!(
            (cal.values[1] - slope).abs() < 1e-6,
            "{} vs {slope}",
            cal.values[1]
        );
        // The tangent line passes through (rs, F(rs)).
        assert!((cal.values[0] + cal.values[1] * rs - 18.5).abs() < 1e-10);
        // Its covariance against a finite-difference propagation of the law.
        let eval = |l: [f64; 3]| {
            let c = tangent(
                l,
                &[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                18.5,
            )
            .unwrap();
            [c.values[0], c.values[1]]
        };
        let mut jac = [[0.0; 3]; 2];
        for i in 0..3 {
            let step = 1e-6 * law[i].abs().max(1.0);
            let (mut up, mut dn) = (law, law);
            up[i] += step;
            dn[i] -= step;
            let (a, b) = (eval(up), eval(dn));
            for r in 0..2 {
                jac[r][i] = (a[r] - b[r]) / (2.0 * step);
            }
        }
        for a in 0..2 {
            for b in 0..2 {
                let mut v = 0.0;
                for i in 0..3 {
                    for j in 0..3 {
                        v += jac[a][i] * cov[i][j] * jac[b][j];
                    }
                }
                assert!(
                    (cal.covariance[a][b] - v).abs() <= 1e-6 * v.abs().max(1e-9),
                    "cov[{a}][{b}] {} vs {v}",
                    cal.covariance[a][b]
                );
            }
        }
    }

    #[test]
    fn joint_priors_sum_to_the_mahalanobis_distance() {
        // Chain of conditionals against an explicit 2x2 inverse.
        let cov = vec![
            vec![4e-3, -0.9 * (4e-3f64 * 0.25).sqrt()],
            vec![-0.9 * (4e-3f64 * 0.25).sqrt(), 0.25],
        ];
        let priors = joint_gaussian_priors(&[1, 0], &[5.8, 171.0], &cov).unwrap();
        let p = [171.7, 5.74];
        let chain: f64 = priors.iter().map(|q| q.residual(&p).powi(2)).sum();
        let d = [p[1] - 5.8, p[0] - 171.0];
        let det = cov[0][0] * cov[1][1] - cov[0][1] * cov[1][0];
        let direct = (cov[1][1] * d[0] * d[0] - 2.0 * cov[0][1] * d[0] * d[1]
            + cov[0][0] * d[1] * d[1])
            / det;
        assert!(
            (chain - direct).abs() < 1e-9 * direct,
            "{chain} vs {direct}"
        );
    }
}
