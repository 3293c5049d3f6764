//! springid: identify a spring pendulum's parameters from recorded experiments
//! and judge whether the fitted model is adequate.
//!
//! Data flows one way: [`data`] -> [`model`]/[`sim`] -> [`fit`] -> [`adequacy`]
//! -> [`report`]. The binary (`src/main.rs` and `src/cli/`) is a thin shell over these.
//!
//! From a program, [`identify`] fits a model to a dataset in one call with a
//! [`Request`] built from the model (options checked when it is built); the
//! [`api`] module shows it on a rig simulated in memory, and `examples/` holds
//! runnable programs (`cargo run --release --example identify_spring`).
#![warn(missing_docs)]

pub mod adequacy;
pub mod api;
pub mod bench;
pub mod budget;
pub mod calib;
pub mod data;
pub(crate) mod dd;
pub mod decay;
pub mod dist;
pub mod documents;
pub mod entry;
pub mod estimate;
pub mod fit;
pub mod import;
pub mod investigate;
pub mod io;
pub mod model;
pub mod numfmt;
pub mod plan;
pub mod report;
pub mod resonance;
pub mod schema;
pub mod signal;
pub mod sim;
pub mod staged;
mod strd;
pub mod study;
pub mod svd;
pub mod synth;
pub mod words;

pub use api::{identify, ApiError, Parameter, Request, RequestBuilder};
