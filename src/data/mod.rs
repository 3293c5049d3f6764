//! The dataset format: load, validate, convert raw volts, summarise.

mod channel;
mod error;
mod hand;
mod load;
pub mod plausibility;
pub mod release;
mod summary;
mod toml_lines;
mod types;
mod units;
mod write;
pub use crate::words::UnknownWord;
pub use channel::{Channel, UnknownChannel};
pub use error::{DataError, DatasetErrors};
pub use load::{
    load_calibration_table, load_dataset, load_rig, load_run, RigInfo, MAX_ERRORS_OF_A_KIND,
    MAX_INPUT_BYTES, MIN_RUN_SAMPLES,
};
pub use summary::{summarise, tracker_jumps, DatasetSummary, RunSummary, JUMP_THRESHOLD};
pub use toml_lines::TomlTexts;
pub use types::*;
pub use units::{unit_slip_message, unit_slips, UnitSlip, UnitSlipKind};
pub use write::{camera_csv, run_csv};
