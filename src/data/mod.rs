//! The dataset format: load, validate, convert raw volts.

mod types;
pub use types::*;
