//! The library's front door: fit a model to a dataset in one call.
//!
//! [`identify`] takes a [`Dataset`] (loaded with
//! [`load_dataset`](crate::data::load_dataset) or assembled in memory with
//! [`dataset_from_arrays`](crate::entry::dataset_from_arrays)) and a
//! [`Request`] built from a model with a builder whose options are checked when
//! it is built. It runs what `springid fit` runs (the pre-fit identifiability
//! check, the fit with horizon continuation, the summary, profile intervals, an
//! optional bootstrap) through [`crate::entry`], so a library fit and a
//! command-line fit with the same options give the same document.
//!
//! Simulate a rig in memory, then identify its spring constant and pre-tension:
//!
//! ```
//! use springid::data::{Limits, Nominal, RigConstants};
//! use springid::entry::{dataset_from_arrays, RunArrays};
//! use springid::model::params::parameter_vector;
//! use springid::model::SpringPendulum;
//! use springid::sim::{simulate, Tolerances};
//! use springid::{identify, Parameter, Request};
//!
//! // The documents' rig: m = 1.815 kg, l = 0.333 m, k = 172.8 N/m, Ft = 5.71 N.
//! let rig = RigConstants {
//!     mass_kg: Some(1.815),
//!     spring_mass_kg: None,
//!     unstretched_length_m: Some(0.333),
//!     gravity_m_s2: Some(9.81),
//! };
//! let model = SpringPendulum::design();
//! let truth = [("k".to_string(), 172.8), ("Ft".to_string(), 5.71)];
//! let p = parameter_vector(&model, &rig, &Nominal::default(), &truth)?;
//! // 8 s at 100 Hz from r = 0.10 m, theta = 0.15 rad, at rest.
//! let t: Vec<f64> = (0..800).map(|i| i as f64 / 100.0).collect();
//! let x = simulate(&model, &p, &[0.10, 0.15, 0.0, 0.0], 0.0, &t, &Tolerances::default(), None)?;
//! // Gaussian sensor noise, 0.3 mm and 2 mrad (seeded: the example is reproducible).
//! use rand::SeedableRng;
//! use rand_distr::{Distribution, Normal};
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
//! let mut noisy = |clean: Vec<f64>, sd: f64| -> Vec<f64> {
//!     let normal = Normal::new(0.0, sd).unwrap();
//!     clean.into_iter().map(|v| v + normal.sample(&mut rng)).collect()
//! };
//! let run = RunArrays {
//!     name: "free-1".into(),
//!     stretch_m: Some(noisy(x.series(0), 3e-4)),
//!     angle_rad: Some(noisy(x.series(1), 2e-3)),
//!     time_s: t,
//!     meta: Default::default(),
//! };
//! let ds = dataset_from_arrays("demo", rig, Nominal::default(), Limits::default(), vec![run])?;
//!
//! let request = Request::new(&model)
//!     .runs(["free-1"])
//!     .param("k", Parameter::free(150.0).bounded(100.0, 250.0))
//!     .profiles(false)
//!     .build()?;
//! let fit = identify(&ds, &request)?;
//! let k = fit.parameter("k").expect("the design model has k");
//! assert!(fit.summary.converged);
//! let [lo, hi] = k.ci95.expect("a converged, identifiable k has an interval");
//! assert!(lo < 172.8 && 172.8 < hi, "k = {} N/m, 95 % interval [{lo}, {hi}]", k.value);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! A dataset folder, as in the README (compiled here so the README's text stays right):
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let ds = springid::data::load_dataset("datasets/craig-2017".as_ref())?;
//! let model = springid::model::SpringPendulum::from_name("truth")?;
//! let request = springid::Request::new(&model).runs(["free-1"]).robust("huber:3".parse()?)
//!     .param("k", springid::Parameter::free(170.0).bounded(150.0, 200.0)).build()?;
//! let fit = springid::identify(&ds, &request)?;  // what `springid fit` writes, as a FitSummary
//! println!("k = {:?}, trustworthy: {}", fit.parameter("k"), fit.is_trustworthy());
//! # Ok(())
//! # }
//! ```
//!
//! Options are checked when the request is built, and the error names the
//! option and what it allows:
//!
//! ```
//! use springid::{ApiError, Request};
//! use springid::model::SpringPendulum;
//!
//! let err = Request::new(&SpringPendulum::design()).free(["k", "c_r"]).build().unwrap_err();
//! let ApiError::InvalidOption { field, message } = &err else { panic!("{err}") };
//! assert_eq!(field, "free");
//! assert!(message.contains("allowed: k, Ft, m, l, g"), "{message}");
//! ```

mod request;

pub use request::{
    Parameter, Request, RequestBuilder, CHANNELS, DEFAULT_ROBUST_SCALE, MAX_BOOTSTRAP,
};

use crate::data::{Dataset, DatasetErrors};
use crate::entry::{CallError, FitExtras, FitOutcome};
use crate::estimate::Estimate;

/// Why [`identify`] (or building its [`Request`]) did not give a fit. A fit
/// that ran but did not converge is not an error: it comes back with
/// `converged = false`, no intervals, and the reason in its warnings.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ApiError {
    /// An option of the request is not valid for its model; `message` says
    /// why and lists the allowed values where there is a list.
    #[error("invalid option {field}: {message}")]
    InvalidOption {
        /// The option (`runs`, `free`, `param k`, `prior k`, `noise`,
        /// `latency`, `robust`, `bootstrap`, `rtol`).
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// The data were refused (file, line or index, column, problem).
    #[error(transparent)]
    Data(#[from] DatasetErrors),
    /// The data look like the wrong units (what `--accept-units` overrides on
    /// the command line); nothing was fitted.
    #[error("{0}")]
    UnitSlip(String),
    /// The fit could not start, or the data carry no information.
    #[error(transparent)]
    Fit(#[from] CallError),
}

/// Fit `request` to `dataset`: everything `springid fit` does with the same
/// options, as one call. Refused before any fitting (as the command line
/// refuses): runs the dataset does not have, data that look like the wrong
/// units, and runs that show no motion above their noise.
pub fn identify(dataset: &Dataset, request: &Request) -> Result<FitOutcome, ApiError> {
    if let Some(message) = crate::entry::unit_slip_refusal(dataset) {
        return Err(ApiError::UnitSlip(message));
    }
    let runs = if request.identify.runs.is_empty() {
        crate::fit::identify::estimation_runs(dataset)
    } else {
        request.identify.runs.clone()
    };
    if let Some(message) = crate::entry::no_motion_refusal(dataset, &runs) {
        return Err(ApiError::Fit(CallError::NotIdentifiable(message)));
    }
    let extras = FitExtras {
        limits: request.limits.clone(),
        profiles: request.profiles,
        refuse_unidentifiable: true,
        predictions: true,
    };
    Ok(crate::entry::fit_with(
        dataset,
        &request.identify,
        request.bootstrap.as_ref(),
        &extras,
    )?)
}

impl FitOutcome {
    /// The estimate (or held value) of a model parameter by its MODEL.md name.
    pub fn parameter(&self, name: &str) -> Option<&Estimate> {
        self.summary.parameters.get(name)
    }

    /// Whether the result can be used as it stands: converged, and no free
    /// parameter on a bound or without an interval. The reasons otherwise are
    /// in `summary.warnings`.
    pub fn is_trustworthy(&self) -> bool {
        self.summary.converged
            && self
                .summary
                .parameters
                .values()
                .filter(|p| p.is_free())
                .all(|p| p.ci95.is_some())
    }
}
