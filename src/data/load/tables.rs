//! The TOML tables of `rig.toml` and of a run's metadata file, as written
//! (unknown keys are errors).

use super::*;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RigFile {
    pub(super) name: String,
    pub(super) description: Option<String>,
    pub(super) rig: Option<RigTable>,
    pub(super) nominal: Option<NominalTable>,
    pub(super) sensors: Option<SensorsTable>,
    pub(super) limits: Option<LimitsTable>,
    pub(super) camera: Option<CameraTable>,
    pub(super) bob: Option<BobTable>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct LimitsTable {
    pub(super) angle: Option<RangeTable>,
    pub(super) stretch: Option<RangeTable>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CameraTable {
    pub(super) marker_m: Option<f64>,
    pub(super) pivot_x_m: Option<f64>,
    pub(super) pivot_y_m: Option<f64>,
    pub(super) scale_sd: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RangeTable {
    pub(super) min: f64,
    pub(super) max: f64,
    pub(super) unit: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BobTable {
    pub(super) size_m: Option<f64>,
    pub(super) mount: Option<crate::data::BobMount>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RigTable {
    pub(super) mass_kg: Option<f64>,
    pub(super) spring_mass_kg: Option<f64>,
    pub(super) unstretched_length_m: Option<f64>,
    pub(super) gravity_m_s2: Option<f64>,
}

#[allow(non_snake_case)]
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct NominalTable {
    pub(super) k_N_per_m: Option<f64>,
    pub(super) pretension_N: Option<f64>,
    pub(super) c_r_N_s_per_m: Option<f64>,
    pub(super) c_theta_N_m_s_per_rad: Option<f64>,
    pub(super) tau_c_N_m: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SensorsTable {
    pub(super) angle: Option<SensorTable>,
    pub(super) stretch: Option<SensorTable>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SensorTable {
    pub(super) gain: f64,
    pub(super) offset: f64,
    pub(super) unit: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RunFile {
    pub(super) kind: Option<String>,
    pub(super) description: Option<String>,
    pub(super) role: Option<String>,
    pub(super) initial: Option<InitialTable>,
    pub(super) mass_kg: Option<f64>,
    pub(super) bob: Option<RunBobTable>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RunBobTable {
    pub(super) name: Option<String>,
    pub(super) mass_kg: f64,
    pub(super) size_m: Option<f64>,
    pub(super) marker_m: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct InitialTable {
    pub(super) r: Option<f64>,
    pub(super) theta: Option<f64>,
    pub(super) r_dot: Option<f64>,
    pub(super) theta_dot: Option<f64>,
    pub(super) phi: Option<f64>,
    pub(super) phi_dot: Option<f64>,
}
