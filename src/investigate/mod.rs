//! The investigation layer above calibration, decay, fitting and adequacy:
//! what makes the loop behave like a careful engineer on real data.
//!
//! - [`evidence`]: the pull test carried into every dynamic fit as a prior and
//!   compared with every estimate;
//! - [`guards`]: objections to estimates on bounds, non-physical or far from
//!   an independent measurement, and to a robust loss that hides a wrong model;
//! - [`symptoms`]: typed misfit symptoms and the physical effects they point to;
//! - [`split`]: one recording split in time into estimation and validation.
//!
//! The loop itself is still [`crate::adequacy::investigate`] (to move here).

pub mod evidence;
pub mod guards;
pub mod split;
pub mod symptoms;
