//! All integration tests in one binary: the suite links once instead of 25 times.

mod adequacy_signals;
mod adequacy_stats;
mod adequacy_verdict;
mod calib_craig;
mod calib_linear;
mod calib_pull;
mod calib_sensor;
mod data_bad_input;
mod decay_cli;
mod decay_craig;
mod decay_real;
mod decay_synthetic;
mod fit_coverage;
mod fit_jacobian;
mod fit_multistart;
mod fit_recovery;
mod fit_wild_start;
mod investigate_craig;
mod nist_linear;
mod nist_nonlinear;
mod plan_craig;
mod report_demo;
mod report_html;
mod sim_physics;
mod synth_craig;
mod synth_recipe;
