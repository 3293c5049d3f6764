//! Where a profile interval ends, on models whose profiles are known in
//! closed form: a drift `x' = a` (the record `x0 + a t` is linear in the
//! decision variables, so the profile of `a` is exactly quadratic and its
//! interval is the Wald one), and a drift `x' = a^3` (the record is linear in
//! `b = a^3`, so the profile of `a` is the quadratic of `b` mapped through the
//! cube: `delta(a) = (a^3 - b_hat)^2 / SE_b^2`, far from quadratic in `a` when
//! SE_b is a sizeable part of b_hat).

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use springid::data::Channel;
use springid::fit::dynamic::{
    fit_dynamic, ChannelData, DynamicFit, DynamicOptions, FitSetup, Observation, RunData,
};
use springid::fit::profile::{bounded_threshold, profile_all, Profiles, SideEnd, CHI2_1_95};
use springid::model::{Model, ParamSpec};

/// `x' = a` (`cube: false`) or `x' = a^3` (`cube: true`), one state observed directly.
struct Drift {
    cube: bool,
    lower: f64,
}

impl Model for Drift {
    fn name(&self) -> String {
        if self.cube { "drift-cubed" } else { "drift" }.into()
    }
    fn state_names(&self) -> &'static [&'static str] {
        &["x"]
    }
    fn parameters(&self) -> Vec<ParamSpec> {
        vec![ParamSpec {
            name: "a",
            unit: "m/s",
            lower: self.lower,
            upper: f64::INFINITY,
            rig_constant: false,
        }]
    }
    fn rhs(&self, _x: &[f64], p: &[f64], dx: &mut [f64]) {
        dx[0] = if self.cube { p[0].powi(3) } else { p[0] };
    }
    fn observed_state(&self, channel: Channel) -> Option<usize> {
        (channel == Channel::X).then_some(0)
    }
    fn jacobians(&self, _x: &[f64], p: &[f64], dfdx: &mut [f64], dfdp: &mut [f64]) {
        dfdx[0] = 0.0;
        dfdp[0] = if self.cube { 3.0 * p[0] * p[0] } else { 1.0 };
    }
}

/// 101 samples over 10 s of `x0 + slope t` plus Gaussian noise `sigma`.
fn record(x0: f64, slope: f64, sigma: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, sigma).unwrap();
    let t: Vec<f64> = (0..=100).map(|i| i as f64 * 0.1).collect();
    let y = t
        .iter()
        .map(|t| x0 + slope * t + noise.sample(&mut rng))
        .collect();
    (t, y)
}

/// The fit's options: tight enough that the estimate is the minimum (the
/// default stops within 0.003 of the confidence radius, a bias of the
/// intervals' ends far above 1e-6).
fn options() -> DynamicOptions {
    let mut o = DynamicOptions {
        first_window_s: None,
        ..DynamicOptions::default()
    };
    o.lm.relative_offset_tol = None;
    o
}

/// The setup fitting `a` (start `a0`) and the initial state to the record.
fn setup(t: &[f64], y: &[f64], sigma: f64, a0: f64) -> FitSetup {
    FitSetup {
        params: vec![a0],
        free: vec![0],
        runs: vec![RunData {
            name: "drift".into(),
            time_s: t.to_vec(),
            channels: vec![ChannelData {
                name: Channel::X,
                observes: Observation::State(0),
                values: y.to_vec(),
                sigma,
            }],
            initial: vec![y[0]],
            initial_free: vec![true],
            offsets: vec![0.0],
            bob: None,
            scale: None,
        }],
        offsets: false,
        priors: vec![],
        latency: vec![],
        marker: None,
        limits: vec![],
        bobs: None,
    }
}

fn fit_and_profile(model: &Drift, setup: &FitSetup) -> (DynamicFit, Profiles) {
    let fit = fit_dynamic(model, setup, &options()).unwrap();
    assert!(fit.result.converged, "{:?}", fit.result.termination);
    let profiles = profile_all(model, &fit, &options()).unwrap();
    (fit, profiles)
}

/// Ordinary least squares of `y = c0 + b t`, solved by QR, independent of
/// the crate's solver: `(b_hat, SE_b)` with the residual variance on n - 2
/// degrees of freedom, in units of the weighted residual (divided by sigma).
fn slope_ols(t: &[f64], y: &[f64], sigma: f64) -> (f64, f64) {
    let n = t.len();
    let x = DMatrix::from_fn(n, 2, |i, j| if j == 0 { 1.0 } else { t[i] } / sigma);
    let w = DVector::from_iterator(n, y.iter().map(|v| v / sigma));
    let qr = x.clone().qr();
    let beta = qr
        .r()
        .solve_upper_triangular(&(qr.q().transpose() * &w))
        .unwrap();
    let resid = &w - &x * &beta;
    let s2 = resid.norm_squared() / (n - 2) as f64;
    // (X^T X)^-1 = R^-1 R^-T: its (1,1) entry by solving R z = e1-ish.
    let r = qr.r();
    let rinv = r.solve_upper_triangular(&DMatrix::identity(2, 2)).unwrap();
    let cov = &rinv * rinv.transpose() * s2;
    (beta[1], cov[(1, 1)].sqrt())
}

/// For `x0 + a t` the profile of `a` is exactly quadratic, so both ends are
/// the Wald interval `a_hat -+ sqrt(3.84) SE` (the threshold is the square
/// of the normal quantile) to 1e-6 of the half-width.
#[test]
fn a_linear_models_profile_ends_are_the_wald_interval() {
    let model = Drift {
        cube: false,
        lower: f64::NEG_INFINITY,
    };
    let sigma = 0.5;
    let (t, y) = record(0.5, 1.0, sigma, 3);
    let (fit, profiles) = fit_and_profile(&model, &setup(&t, &y, sigma, 0.8));
    let a_hat = fit.result.parameters[0];
    let se = fit.result.uncertainty.as_ref().unwrap().standard_errors[0].unwrap();
    let p = &profiles.profiles[0];
    eprintln!(
        "a = {a_hat} +- {se}: profile {:?}, {} refits",
        p.ci95, profiles.refits
    );
    let half = CHI2_1_95.sqrt() * se;
    let [lo, hi] = p.ci95;
    let (lo, hi) = (lo.unwrap(), hi.unwrap());
    assert!(
        ((a_hat - half) - lo).abs() < 1e-6 * half,
        "lower {lo}, Wald {}",
        a_hat - half
    );
    assert!(
        ((a_hat + half) - hi).abs() < 1e-6 * half,
        "upper {hi}, Wald {}",
        a_hat + half
    );
}

/// For `x0 + a^3 t` the profile of `a` is known in closed form from the
/// linear regression on `b = a^3`; on eight records every crossed end
/// satisfies delta = its threshold (3.84 far from the bound 0, lower within
/// 1.96 standard errors of it) to the stated 0.1, by that closed form and by
/// an independent refit with `a` held at the end. The steps (in Wald
/// standard errors of `a`) bracket the upper ends widely (seeds 2 to 4:
/// deltas about 2 and 11 to 17) or with curvature (deltas 1.3 and 6), where
/// interpolating between the steps leaves ends up to 0.38 off.
#[test]
fn a_cubed_drifts_profile_ends_sit_on_the_threshold() {
    let model = Drift {
        cube: true,
        lower: 0.0,
    };
    let sigma = 17.0;
    let mut checked = 0;
    for seed in 1..=8 {
        let (t, y) = record(0.5, 1.0, sigma, seed);
        let setup = setup(&t, &y, sigma, 0.9);
        let (fit, profiles) = fit_and_profile(&model, &setup);
        let a_hat = fit.result.parameters[0];
        let se_a = fit.result.uncertainty.as_ref().unwrap().standard_errors[0].unwrap();
        let (b_hat, se_b) = slope_ols(&t, &y, sigma);
        // The same minimum, by the crate's fit and by the regression.
        assert!(
            (a_hat.powi(3) - b_hat).abs() < 1e-6 * se_b,
            "seed {seed}: {a_hat}^3 vs {b_hat}"
        );
        let p = &profiles.profiles[0];
        eprintln!(
            "seed {seed}: a = {a_hat}, b = {b_hat} +- {se_b}: profile {:?} {:?}, {} refits, points {:?}",
            p.ci95,
            p.ends,
            profiles.refits,
            p.points
                .iter()
                .map(|q| (q.value, q.delta))
                .collect::<Vec<_>>()
        );
        let obj_hat = 2.0 * fit.result.robust_cost;
        for (end, how) in p.ci95.iter().zip(p.ends) {
            if how != SideEnd::Crossed {
                continue;
            }
            let end = end.expect("a crossed side is closed");
            let threshold = bounded_threshold(end / se_a);
            let closed_form = ((end.powi(3) - b_hat) / se_b).powi(2);
            let mut held = setup.clone();
            held.params = vec![end];
            held.free = vec![];
            let refit = fit_dynamic(&model, &held, &options()).unwrap();
            let refitted = (2.0 * refit.result.robust_cost - obj_hat) / profiles.residual_variance;
            eprintln!(
                "  end {end}: delta {closed_form} (closed form), {refitted} (refit), threshold {threshold}"
            );
            for delta in [closed_form, refitted] {
                assert!(
                    (delta - threshold).abs() < 0.1,
                    "seed {seed}, end {end}: delta {delta}, threshold {threshold}"
                );
            }
            checked += 1;
        }
    }
    // Both ends of five records, the upper of three (their lower sides reach 0).
    assert_eq!(checked, 13);
}

/// A fit that stopped short of its minimum (the plain hinged fit of
/// datasets/hook-rig: a profile refit finds an objective 7.4 lower) must not
/// have its intervals shrunk around the estimate: measured from the lower
/// point, the estimate itself sat part of the way to the threshold and the
/// profile intervals collapsed to zero width. Each interval must hold the
/// estimate and every profile point below the threshold.
#[test]
fn profiles_of_a_fit_short_of_its_minimum_are_not_shrunk_around_it() {
    use crate::common::{root, springid};
    let tmp = tempfile::tempdir().unwrap();
    let fits = tmp.path().join("fits");
    let ds = root().join("datasets/hook-rig");
    let out = springid(
        tmp.path(),
        &[
            "fit",
            ds.to_str().unwrap(),
            "--model",
            "design+spring-mass+radial-damping+pivot-viscous+hinged-bob",
            "--fits-dir",
            fits.to_str().unwrap(),
            "--quiet",
        ],
    );
    let path = std::fs::read_dir(fits.join("hook-rig"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "json"))
        .unwrap_or_else(|| panic!("no fit written: {}", String::from_utf8_lossy(&out.stderr)));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut checked = 0;
    for p in doc["profiles"]["profiles"].as_array().unwrap() {
        let name = p["name"].as_str().unwrap();
        let (est, lo, hi) = (
            p["estimate"].as_f64().unwrap(),
            p["ci95"][0].as_f64().unwrap(),
            p["ci95"][1].as_f64().unwrap(),
        );
        assert!(
            lo < est && est < hi,
            "{name}: estimate {est} outside [{lo}, {hi}]"
        );
        for q in p["points"].as_array().unwrap() {
            let (v, d, t) = (
                q["value"].as_f64().unwrap(),
                q["delta"].as_f64().unwrap(),
                q["threshold"].as_f64().unwrap(),
            );
            if d < t {
                assert!(
                    lo <= v && v <= hi,
                    "{name}: point {v} (delta {d}) outside [{lo}, {hi}]"
                );
            }
        }
        checked += 1;
    }
    assert!(checked >= 7, "{checked} profiles");
}
