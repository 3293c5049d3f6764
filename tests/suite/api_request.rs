//! The library's front door (`springid::identify` and its `Request`): options
//! are refused when the request is built, with the option named and the allowed
//! values listed; a request's bounds hold in the fit and say where they come
//! from; and a library fit is the fit `springid::entry::fit` (what the command
//! line and the Python package run) gives for the same options.

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use springid::data::{Dataset, Limits, Nominal, RigConstants};
use springid::entry::{dataset_from_arrays, RunArrays};
use springid::fit::RobustLoss;
use springid::model::params::parameter_vector;
use springid::model::SpringPendulum;
use springid::sim::{simulate, Tolerances};
use springid::{identify, ApiError, Parameter, Request};

const K: f64 = 172.8;
const FT: f64 = 5.71;

fn rig() -> RigConstants {
    RigConstants {
        mass_kg: Some(1.815),
        spring_mass_kg: None,
        unstretched_length_m: Some(0.333),
        gravity_m_s2: Some(9.81),
    }
}

/// 8 s of the design model at 100 Hz with Gaussian noise (0.3 mm, 2 mrad).
pub(crate) fn dataset(seed: u64) -> Dataset {
    let model = SpringPendulum::design();
    let truth = [("k".to_string(), K), ("Ft".to_string(), FT)];
    let p = parameter_vector(&model, &rig(), &Nominal::default(), &truth).unwrap();
    let t: Vec<f64> = (0..800).map(|i| i as f64 / 100.0).collect();
    let x = simulate(
        &model,
        &p,
        &[0.10, 0.15, 0.0, 0.0],
        0.0,
        &t,
        &Tolerances::default(),
        None,
    )
    .unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut noisy = |clean: Vec<f64>, sd: f64| -> Vec<f64> {
        let normal = Normal::new(0.0, sd).unwrap();
        clean
            .into_iter()
            .map(|v| v + normal.sample(&mut rng))
            .collect()
    };
    let run = RunArrays {
        name: "free-1".into(),
        stretch_m: Some(noisy(x.series(0), 3e-4)),
        angle_rad: Some(noisy(x.series(1), 2e-3)),
        time_s: t,
        meta: Default::default(),
    };
    dataset_from_arrays(
        "api",
        rig(),
        Nominal::default(),
        Limits::default(),
        vec![run],
    )
    .unwrap()
}

fn refused(builder: springid::RequestBuilder) -> (String, String) {
    match builder.build() {
        Err(ApiError::InvalidOption { field, message }) => (field, message),
        Err(e) => panic!("expected InvalidOption, got {e}"),
        Ok(_) => panic!("expected the request to be refused"),
    }
}

#[test]
fn every_option_is_checked_when_the_request_is_built() {
    let model = SpringPendulum::design();
    let new = || Request::new(&model);
    let cases: Vec<(springid::RequestBuilder, &str, &str)> = vec![
        (
            new().free(["k", "tau_c"]),
            "free",
            "allowed: k, Ft, m, l, g",
        ),
        (
            new().fix("c_r", 0.1),
            "param c_r",
            "allowed: k, Ft, m, l, g",
        ),
        (new().start("k", -3.0), "param k", "k"),
        (
            new().param("k", Parameter::free(170.0).bounded(180.0, 200.0)),
            "param k",
            "outside its bounds",
        ),
        (
            new().param("k", Parameter::free(170.0).bounded(200.0, 100.0)),
            "param k",
            "min <= max",
        ),
        (
            new().param("Ft", Parameter::free_from_default().bounded(-5.0, -1.0)),
            "param Ft",
            "model's range",
        ),
        (
            new().prior("k", 172.0, 0.0),
            "prior k",
            "positive finite sd",
        ),
        (
            new().prior("c_theta", 0.01, 0.001),
            "prior c_theta",
            "allowed: k, Ft",
        ),
        (
            new().noise("x_m", 1e-3),
            "noise",
            "allowed: stretch_m, angle_rad",
        ),
        (
            new().noise("stretch_m", -1e-3),
            "noise",
            "positive and finite",
        ),
        (
            new().latency("angle_rad").latency("angle_rad"),
            "latency",
            "twice",
        ),
        (
            new().latency("angle_deg"),
            "latency",
            "allowed: stretch_m, angle_rad",
        ),
        (
            new().robust(RobustLoss::Huber { scale: 0.0 }),
            "robust",
            "positive and finite",
        ),
        (new().bootstrap(1001, 1), "bootstrap", "at most 1000 "),
        (new().runs(["a", "a"]), "runs", "twice"),
        (new().rtol(1.0), "rtol", "between 1e-14 and 1e-3"),
    ];
    for (builder, field, words) in cases {
        let (f, message) = refused(builder);
        assert_eq!(f, field, "{message}");
        assert!(
            message.contains(words),
            "{field}: '{message}' lacks '{words}'"
        );
    }
    assert!(new()
        .fix("k", 170.0)
        .start("Ft", 5.0)
        .noise("angle_rad", 2e-3)
        .build()
        .is_ok());
}

#[test]
fn robust_losses_parse_as_the_command_line_spells_them() {
    let parse = |s: &str| s.parse::<RobustLoss>();
    assert_eq!(parse("huber").unwrap(), RobustLoss::Huber { scale: 3.0 });
    assert_eq!(
        parse("cauchy:2.5").unwrap(),
        RobustLoss::Cauchy { scale: 2.5 }
    );
    assert_eq!(parse("none").unwrap(), RobustLoss::Squared);
    for bad in ["tukey", "huber:x", "huber:-1", "cauchy:inf"] {
        match parse(bad) {
            Err(ApiError::InvalidOption { field, message }) => {
                assert_eq!(field, "robust");
                assert!(!message.is_empty());
            }
            other => panic!("{bad}: expected a refusal, got {other:?}"),
        }
    }
    let (_, message) = match parse("tukey") {
        Err(ApiError::InvalidOption { field, message }) => (field, message),
        _ => unreachable!(),
    };
    assert!(
        message.contains("allowed: none, huber, cauchy"),
        "{message}"
    );
}

#[test]
fn a_request_fit_is_the_entry_fit_with_the_same_options() {
    let ds = dataset(3);
    let model = SpringPendulum::design();
    let request = Request::new(&model)
        .runs(["free-1"])
        .start("k", 160.0)
        .robust(RobustLoss::Huber { scale: 3.0 })
        .build()
        .unwrap();
    let api = identify(&ds, &request).unwrap();
    let entry = springid::entry::fit(&ds, request.as_identify_request(), None).unwrap();
    let a = serde_json::to_value(&api.summary).unwrap();
    let e = serde_json::to_value(&entry.summary).unwrap();
    assert_eq!(a, e);
    assert!(api.summary.converged && api.is_trustworthy());
    let k = api.parameter("k").unwrap();
    let [lo, hi] = k.ci95.unwrap();
    assert!(lo < K && K < hi, "k {} [{lo}, {hi}]", k.value);
}

#[test]
fn a_bound_from_the_request_holds_and_is_reported_as_the_requests() {
    // The truth (172.8 N/m) lies above the bound: the fit must stop on it,
    // say so, give no Wald interval there, and not call itself trustworthy.
    let ds = dataset(4);
    let model = SpringPendulum::design();
    let request = Request::new(&model)
        .param("k", Parameter::free(165.0).bounded(150.0, 170.0))
        .profiles(false)
        .build()
        .unwrap();
    let fit = identify(&ds, &request).unwrap();
    let k = fit.parameter("k").unwrap();
    assert_eq!(k.value, 170.0, "k should sit on the request's upper bound");
    assert!(k.ci95.is_none());
    assert!(!fit.is_trustworthy());
    assert!(
        fit.summary
            .warnings
            .iter()
            .any(|w| w.contains("k sits on its upper bound")
                && w.contains("the request's bounds on k")),
        "{:?}",
        fit.summary.warnings
    );
}

#[test]
fn runs_without_motion_are_refused_before_fitting() {
    let t: Vec<f64> = (0..500).map(|i| i as f64 / 100.0).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let normal = Normal::new(0.0, 3e-4).unwrap();
    let run = RunArrays {
        name: "still".into(),
        stretch_m: Some(t.iter().map(|_| 0.0705 + normal.sample(&mut rng)).collect()),
        angle_rad: Some(
            t.iter()
                .map(|_| 2e-3 * normal.sample(&mut rng) / 3e-4)
                .collect(),
        ),
        time_s: t,
        meta: Default::default(),
    };
    let ds = dataset_from_arrays(
        "still",
        rig(),
        Nominal::default(),
        Limits::default(),
        vec![run],
    )
    .unwrap();
    let request = Request::new(&SpringPendulum::design()).build().unwrap();
    match identify(&ds, &request) {
        Err(ApiError::Fit(springid::entry::CallError::NotIdentifiable(why))) => {
            assert!(why.contains("no motion"), "{why}")
        }
        Err(e) => panic!("expected NotIdentifiable, got {e}"),
        Ok(f) => panic!(
            "a still run gave a fit with k = {}",
            f.parameter("k").unwrap().value
        ),
    }
}
