//! The investigation layer above calibration, decay, fitting and adequacy:
//! the loop of the source documents (physical model -> math model -> predicted
//! vs actual -> adequate? -> if not, relax an assumption and go round again),
//! and what makes it behave like a careful engineer on real data.
//!
//! Static calibrations and decay runs come first (their numbers explain and
//! seed the dynamic fits). Then, from the design model upward, every remaining
//! relaxation is tried on the estimation runs and the one that lowers the AIC
//! most is kept (forward selection: each step relaxes exactly one assumption,
//! and the data choose which; every relaxation is screened by a short fit from
//! the current solution and the most promising are fitted in full, see
//! `candidates`). Each model re-simulates every run — held-out
//! validation runs get only their initial state estimated, with the physical
//! parameters held — and its residuals are judged against the noise floor and
//! for whiteness. The simplest model adequate on the validation runs ends the
//! climb. Nothing here formats a report: the result is data for `report`.
//!
//! Layout:
//! - [`relaxation`]: the relaxations and the model specification they build;
//! - [`results`]: the options and the typed results of an investigation;
//! - `plan`: the model of a specification, start values, the fit request;
//! - `stages`: fit and predict, channel analysis, diagnosis, the plain refit;
//! - `candidates`: screening every relaxation of a step and fitting the
//!   most promising in full;
//! - `climb`: the loop itself ([`investigate`]);
//! - `audit`: the conclusion, the audit against design values, and
//!   [`held_out_verdict`];
//! - [`evidence`]: the pull test carried into every dynamic fit as a prior and
//!   compared with every estimate;
//! - [`guards`]: objections to estimates on bounds, non-physical or far from
//!   an independent measurement, and to a robust loss that hides a wrong model;
//! - [`symptoms`]: typed misfit symptoms and the physical effects they point to;
//! - [`split`]: one recording split in time into estimation and validation;
//! - [`heldout`]: the validation run's sensitivities to the shared parameters,
//!   handed to [`crate::adequacy::heldout`] to whiten its residual;
//! - [`refine`]: a decay analysis refined by a dynamic fit of the run (it
//!   combines `decay`'s estimates with `fit`, so it lives above both).
//! - [`final_fit`]: after a split, the chosen model refitted on the whole
//!   recording (the reported numbers; the verdict stays the held-out one).

mod audit;
pub mod backward;
mod candidates;
mod climb;
pub mod dependence;
pub mod evidence;
pub mod final_fit;
mod groundwork;
pub mod guards;
pub mod heldout;
pub mod judge;
mod plan;
pub mod refine;
pub mod relaxation;
pub mod results;
pub mod search;
pub mod select;
pub mod split;
mod stages;
pub mod symptoms;

use audit::*;
pub use candidates::{ClimbWork, RANKING_OFFSET_TOL, RANKING_RTOL};
pub use climb::*;
use groundwork::*;
pub use judge::{check_validation_runs, held_out_verdict, HeldOutVerdict, StepVerdict};
use plan::*;
pub use relaxation::*;
pub use results::*;
pub use select::{CandidateOutcome, RatioTest, SELECTION_LEVEL};
use stages::*;

use crate::adequacy::diagnose::{
    diagnose_constant_step, diagnose_energy_trend, diagnose_frequency_offset, ConstantStepOptions,
    EnergyTrendOptions, FrequencyOffsetOptions,
};
use crate::adequacy::spectrum::{
    residual_spectrum, spring_pendulum_frequencies, FrequencyTolerance, PeakOptions,
    SpectrumOptions,
};
use crate::adequacy::verdict::{assess_channel, AdequacyThresholds, ChannelAssessment};
use crate::calib::pull::{fit_pull_test, PullFit, PullOptions};
use crate::calib::sensor::{fit_sensor, SensorOptions};
use crate::data::{Coordinate, Dataset, Role, RunKind};
use crate::decay::{analyse_run, DecayOptions, DecayResult, DecayRig};
use crate::fit::dynamic::{predictions, DynamicOptions, Latency};
use crate::fit::identify::{prepare, solve, summarise, FitSummary, IdentifyRequest, MARKER};
use crate::fit::RobustLoss;
use crate::model::{Feature, Model, SpringPendulum};
use evidence::{beside, Calibration, StaticBesideDynamic};
use guards::{fit_objections, step_objections, Judged, Objection, Overreach};
use serde::Serialize;
use split::{without_samples, TimeSplit};
use std::collections::BTreeMap;
use symptoms::{effects, PhysicalEffect, Symptom};
