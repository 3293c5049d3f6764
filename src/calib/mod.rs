//! Static calibration: linear least squares (NIST-grade), the spring pull test
//! and sensor (volts to units) calibration.

pub mod linear;
pub mod nist;
pub mod pull;
pub mod sensor;
pub mod stats;

pub use linear::{
    fit_linear, fit_polynomial, polynomial_design, LinearError, LinearFit, LinearOptions,
};
pub use pull::{fit_pull_test, PullError, PullFit, PullOptions};
pub use sensor::{fit_sensor, SensorError, SensorFit, SensorOptions};
pub use stats::Estimate;
