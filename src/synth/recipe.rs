//! The recipe: everything a synthetic dataset is made from, read from TOML.
//!
//! Units are in the key names (as in rig.toml). Unknown keys are rejected and
//! every problem names the recipe file, the line (for syntax and type errors)
//! and the key.

mod validate;

use super::SynthError;
use crate::data::{Role, RunKind};
use serde::Deserialize;
use std::path::Path;
use validate::validate;

/// A whole recipe.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recipe {
    /// Dataset name (rig.toml `name`).
    pub name: String,
    /// Dataset description (rig.toml `description`).
    pub description: String,
    /// Master random seed; each file draws from its own stream derived from it.
    pub seed: u64,
    /// Rig constants, written to rig.toml `[rig]` and used by the truth.
    pub rig: RigRecipe,
    /// Prior guesses written to rig.toml `[nominal]` (not used by the truth).
    pub nominal: NominalRecipe,
    /// Linear sensor calibrations (rig.toml `[sensors]`); the synthetic sensors
    /// follow them exactly. Needed by `si` and `volts` runs and sensor tables.
    pub sensors: Option<SensorsRecipe>,
    /// A video tracker's marker (runs of format `camera`).
    pub camera: Option<CameraRecipe>,
    /// The bob's geometry, written to rig.toml `[bob]`.
    pub bob: Option<BobRecipe>,
    /// A bob hung on a hook that swings about it (MODEL.md "Real rigs",
    /// `hinged-bob`; camera recipes): the truth model carries the hinge
    /// instead of the fixed extended bob.
    pub hinged_bob: Option<HingedBobRecipe>,
    /// The sensors' measuring ranges, written to rig.toml `[limits]` (a
    /// planner keeps proposed runs inside them; the synthetic sensors do not clip).
    pub limits: Option<LimitsRecipe>,
    /// The true physical parameters.
    pub truth: TruthRecipe,
    /// Sensor and sampling effects of the recorded runs.
    pub effects: EffectsRecipe,
    /// The static pull test, if one is to be written.
    pub pull_test: Option<PullTestRecipe>,
    /// Sensor calibration tables, if any are to be written.
    pub sensor_tables: Option<SensorTablesRecipe>,
    /// The recorded runs.
    #[serde(default)]
    pub runs: Vec<RunRecipe>,
}

/// Rig constants (all required: the truth needs them).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigRecipe {
    /// Bob mass m [kg].
    pub mass_kg: f64,
    /// Spring mass m_s [kg].
    pub spring_mass_kg: f64,
    /// Unstretched spring length l [m].
    pub unstretched_length_m: f64,
    /// Gravity g [m/s^2].
    pub gravity_m_s2: f64,
}

/// Prior guesses for rig.toml `[nominal]`.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NominalRecipe {
    /// Spring constant guess [N/m].
    pub k_N_per_m: Option<f64>,
    /// Pre-tension guess [N].
    pub pretension_N: Option<f64>,
}

/// `[limits]`: measuring ranges, as in rig.toml.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsRecipe {
    /// Potentiometer range.
    pub angle: Option<RangeRecipe>,
    /// Ultrasonic range.
    pub stretch: Option<RangeRecipe>,
}

/// One measuring range.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeRecipe {
    /// Smallest reading [unit].
    pub min: f64,
    /// Largest reading [unit].
    pub max: f64,
    /// `deg`/`rad` (angle) or `mm`/`m` (stretch).
    pub unit: String,
}

/// `[sensors]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorsRecipe {
    /// Potentiometer: angle[unit] = gain * volts + offset.
    pub angle: SensorRecipe,
    /// Ultrasonic: stretch[unit] = gain * volts + offset.
    pub stretch: SensorRecipe,
}

#[allow(non_snake_case)]
/// One linear sensor and its converter.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorRecipe {
    /// Gain [unit/V].
    pub gain: f64,
    /// Offset [unit].
    pub offset: f64,
    /// `deg`/`rad` (angle) or `mm`/`m` (stretch).
    pub unit: String,
    /// ADC input range [V] as `[low, high]`; readings clip to it.
    pub adc_range_V: [f64; 2],
    /// Sensor reading noise, standard deviation in SI units (rad or m), added before the ADC.
    pub noise_sd_si: f64,
    /// Delay between the physical value and its sample [s].
    pub latency_s: f64,
}

/// The true physical parameters behind the data.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthRecipe {
    /// Linear spring constant k [N/m].
    pub k_N_per_m: f64,
    /// Pre-tension Ft [N].
    pub pretension_N: f64,
    /// Cubic stiffening k3 [N/m^3]: spring force Ft + k r + k3 r^3.
    pub k3_N_per_m3: f64,
    /// Radial viscous damping c_r [N s/m].
    pub c_r_N_s_per_m: f64,
    /// Pivot viscous damping c_theta [N m s/rad].
    pub c_theta_N_m_s_per_rad: f64,
    /// Pivot Coulomb torque tau_c [N m].
    pub tau_c_N_m: f64,
    /// Quadratic air drag c_d [N s^2/m^2] on the bob (camera recipes).
    #[serde(default)]
    pub c_d_N_s2_per_m2: f64,
    /// Centre of mass of the bob beyond the spring's end d_cm [m] (camera recipes).
    #[serde(default)]
    pub d_cm_m: f64,
    /// Moment of inertia of the bob about its centre I_cm [kg m^2] (camera recipes).
    #[serde(default)]
    pub I_cm_kg_m2: f64,
    /// Integrator relative tolerance of the truth simulation.
    pub rtol: f64,
    /// Integrator absolute tolerance (m, rad, m/s, rad/s).
    pub atol: f64,
}

/// `[hinged_bob]`: the bob's hook and its swing about it.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HingedBobRecipe {
    /// The bob's centre below the hook d_h [m].
    pub d_h_m: f64,
    /// The bob's moment of inertia about its centre I_h [kg m^2].
    pub I_h_kg_m2: f64,
    /// The hook's viscous friction on the bob's swing relative to the spring c_h [N m s/rad].
    pub c_h_N_m_s_per_rad: f64,
}

/// A video tracker following a marker on the bob (MODEL.md "Camera tracking").
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraRecipe {
    /// True marker offset beyond the spring's end along its axis [m].
    pub marker_m: f64,
    /// True pivot position in the tracker's frame [m].
    pub pivot_x_m: f64,
    /// True pivot position in the tracker's frame [m].
    pub pivot_y_m: f64,
    /// Tracking noise, standard deviation per axis [m].
    pub noise_sd_m: f64,
    /// Size of a tracker jump [m]: the marker reads this far off, in a random direction.
    pub jump_m: f64,
    /// Whether rig.toml `[camera]` gives marker_m and the pivot (as measured),
    /// or leaves them for the fitter.
    pub in_rig_toml: bool,
}

/// The bob's geometry.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BobRecipe {
    /// Largest dimension [m], written to rig.toml `[bob] size_m`.
    pub size_m: f64,
    /// How the bob hangs, written to rig.toml `[bob] mount` when given.
    #[serde(default)]
    pub mount: Option<crate::data::BobMount>,
}

/// Effects common to every run.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EffectsRecipe {
    /// ADC resolution [bits] of both converters.
    pub adc_bits: u32,
    /// Standard deviation of the sample-time jitter [s] (sample 0 is at t = 0).
    pub jitter_sd_s: f64,
}

/// The pull test: forces applied on the load branch, the same in reverse on unload.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PullTestRecipe {
    /// Applied forces on the load branch [N] (increasing).
    pub forces_N: Vec<f64>,
    /// Force-gauge noise, standard deviation [N].
    pub force_noise_sd_N: f64,
    /// Friction-like hysteresis [N]: loading needs the spring law + this, unloading the law - this.
    pub hysteresis_N: f64,
    /// Resolution of the extension reading [m] (values are rounded to it).
    pub extension_resolution_m: f64,
}

/// Calibration tables.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorTablesRecipe {
    /// sensor-angle.csv (`volts,angle_deg`).
    pub angle: Option<TableRecipe>,
    /// sensor-stretch.csv (`volts,stretch_mm`).
    pub stretch: Option<TableRecipe>,
}

/// One calibration table: reference values set, volts read.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableRecipe {
    /// Reference values set on the rig, in the sensor's unit (deg or mm).
    pub values: Vec<f64>,
    /// Noise of the reference value (protractor, ruler), standard deviation in the sensor's unit.
    pub value_noise_sd: f64,
    /// Voltmeter noise, standard deviation [V].
    pub volts_noise_sd_V: f64,
}

/// One recorded run.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunRecipe {
    /// File stem (`runs/<name>.csv`).
    pub name: String,
    /// `free`, `bounce-decay` or `swing-decay`.
    pub kind: RunKind,
    /// `estimate` or `validate`, if declared.
    pub role: Option<Role>,
    /// Free text for runs/<name>.toml.
    pub description: String,
    /// Initial stretch r(0) [m].
    pub r0_m: f64,
    /// Initial angle theta(0) [rad].
    pub theta0_rad: f64,
    /// Initial r'(0) [m/s].
    #[serde(default)]
    pub r_dot0_m_s: f64,
    /// Initial theta'(0) [rad/s].
    #[serde(default)]
    pub theta_dot0_rad_s: f64,
    /// A hinged bob's initial angle phi(0) [rad]; default: along the spring (theta0).
    #[serde(default)]
    pub phi0_rad: Option<f64>,
    /// A hinged bob's initial phi'(0) [rad/s]; default: the spring's theta'(0).
    #[serde(default)]
    pub phi_dot0_rad_s: Option<f64>,
    /// Length of the record [s].
    pub duration_s: f64,
    /// Nominal sample rate [Hz].
    pub rate_hz: f64,
    /// `si` (time_s,stretch_m,angle_rad), `volts` (time_s,stretch_V,angle_V)
    /// or `camera` (time_s,x_m,y_m).
    pub format: RunFormat,
    /// Channels recorded: any of `stretch`, `angle`; `x` and `y` for a camera.
    pub channels: Vec<RecipeChannel>,
    /// Number of ultrasonic drop-outs (samples reading 0 V or full scale).
    #[serde(default)]
    pub dropouts: usize,
    /// Number of tracker jumps (camera runs): frames where the marker reads off.
    #[serde(default)]
    pub jumps: usize,
}

/// The columns a synthetic run CSV carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunFormat {
    /// `si`: time_s, stretch_m, angle_rad.
    Si,
    /// `volts`: time_s, stretch_V, angle_V (through the recipe's sensors).
    Volts,
    /// `camera`: time_s, x_m, y_m (a tracked marker).
    Camera,
}

impl RunFormat {
    /// Every format.
    pub const ALL: [RunFormat; 3] = [RunFormat::Si, RunFormat::Volts, RunFormat::Camera];

    /// The recipe's word.
    pub fn as_str(self) -> &'static str {
        match self {
            RunFormat::Si => "si",
            RunFormat::Volts => "volts",
            RunFormat::Camera => "camera",
        }
    }
}

// Read from the recipe as its word: an unknown one is refused with the words
// allowed, at its line.
crate::words::word_enum!(RunFormat, "run format");

/// A channel a recipe's run records, by the recipe's short word.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RecipeChannel {
    /// `stretch`: the ultrasonic stretch sensor.
    Stretch,
    /// `angle`: the potentiometer.
    Angle,
    /// `x`: a camera's horizontal marker coordinate.
    X,
    /// `y`: a camera's vertical marker coordinate.
    Y,
}

impl RecipeChannel {
    /// Every channel.
    pub const ALL: [RecipeChannel; 4] = [
        RecipeChannel::Stretch,
        RecipeChannel::Angle,
        RecipeChannel::X,
        RecipeChannel::Y,
    ];

    /// The recipe's word.
    pub fn as_str(self) -> &'static str {
        match self {
            RecipeChannel::Stretch => "stretch",
            RecipeChannel::Angle => "angle",
            RecipeChannel::X => "x",
            RecipeChannel::Y => "y",
        }
    }
}

crate::words::word_enum!(RecipeChannel, "recipe channel");

impl RunRecipe {
    /// Whether a channel is recorded.
    pub fn records(&self, channel: RecipeChannel) -> bool {
        self.channels.contains(&channel)
    }
}

/// Read and validate a recipe file.
pub fn load_recipe(path: &Path) -> Result<Recipe, SynthError> {
    let text = crate::io::read_regular_text(path).map_err(|e| SynthError::Recipe {
        file: path.to_path_buf(),
        line: None,
        key: None,
        message: format!("cannot read: {e}"),
    })?;
    parse_recipe(&text, path)
}

/// Parse and validate recipe text; `path` is only used in messages.
pub fn parse_recipe(text: &str, path: &Path) -> Result<Recipe, SynthError> {
    let recipe: Recipe = toml::from_str(text).map_err(|e| SynthError::Recipe {
        file: path.to_path_buf(),
        line: e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1),
        key: None,
        message: e.message().trim().to_string(),
    })?;
    let problems = validate(&recipe);
    if let Some((key, message)) = problems.into_iter().next() {
        return Err(SynthError::Recipe {
            file: path.to_path_buf(),
            line: line_of_key(text, &key),
            key: Some(key),
            message,
        });
    }
    Ok(recipe)
}

/// Line of the last path component of `key` (e.g. `runs[2].rate_hz`), best effort:
/// the first `name =` line after the n-th `[[runs]]` header.
fn line_of_key(text: &str, key: &str) -> Option<usize> {
    let (table, leaf) = key.rsplit_once('.').unwrap_or(("", key));
    let leaf = leaf.split('[').next().unwrap_or(leaf);
    let mut start = 0;
    if let Some((arr, idx)) = table.split_once('[') {
        let idx: usize = idx.trim_end_matches(']').parse().ok()?;
        let header = format!("[[{arr}]]");
        let pos = text
            .lines()
            .enumerate()
            .filter(|(_, l)| l.trim() == header)
            .nth(idx)?
            .0;
        start = pos;
    } else if !table.is_empty() {
        start = text
            .lines()
            .position(|l| l.trim() == format!("[{table}]"))?;
    }
    text.lines()
        .enumerate()
        .skip(start)
        .find(|(_, l)| {
            let t = l.trim_start();
            t.strip_prefix(leaf)
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        })
        .map(|(i, _)| i + 1)
}
