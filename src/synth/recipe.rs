//! The recipe: everything a synthetic dataset is made from, read from TOML.
//!
//! Units are in the key names (as in rig.toml). Unknown keys are rejected and
//! every problem names the recipe file, the line (for syntax and type errors)
//! and the key.

use super::SynthError;
use crate::data::{Role, RunKind};
use serde::Deserialize;
use std::path::Path;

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

/// Longest run a recipe may ask for [s].
pub const MAX_RUN_DURATION_S: f64 = 86_400.0;
/// Fastest sampling a recipe may ask for [Hz].
pub const MAX_RUN_RATE_HZ: f64 = 1e5;
/// Most samples of one run (`duration_s * rate_hz`), checked before any is made.
pub const MAX_RUN_SAMPLES: f64 = 1e6;

/// Each run's size, bounded before any sample is made.
fn run_sizes(r: &Recipe, out: &mut Vec<(String, String)>) {
    for (i, run) in r.runs.iter().enumerate() {
        let key = |k: &str| format!("runs[{i}].{k}");
        if run.duration_s > MAX_RUN_DURATION_S {
            out.push((key("duration_s"), "at most 86400 s (a day)".into()));
        }
        if run.rate_hz > MAX_RUN_RATE_HZ {
            out.push((key("rate_hz"), "at most 100000 Hz".into()));
        }
        if run.duration_s * run.rate_hz > MAX_RUN_SAMPLES {
            out.push((
                key("duration_s"),
                "duration_s x rate_hz must be at most 1e6 samples per run (split a longer record into runs)".into(),
            ));
        }
    }
}

fn validate(r: &Recipe) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = vec![];
    run_sizes(r, &mut out);
    let mut need = |ok: bool, key: &str, msg: &str| {
        if !ok {
            out.push((key.to_string(), msg.to_string()));
        }
    };
    let pos = |v: f64| v.is_finite() && v > 0.0;
    let nonneg = |v: f64| v.is_finite() && v >= 0.0;
    need(!r.name.trim().is_empty(), "name", "must not be empty");
    need(pos(r.rig.mass_kg), "rig.mass_kg", "must be positive");
    need(
        nonneg(r.rig.spring_mass_kg),
        "rig.spring_mass_kg",
        "must be zero or positive",
    );
    need(
        pos(r.rig.unstretched_length_m),
        "rig.unstretched_length_m",
        "must be positive",
    );
    need(
        pos(r.rig.gravity_m_s2),
        "rig.gravity_m_s2",
        "must be positive",
    );
    for (key, v) in [
        ("nominal.k_N_per_m", r.nominal.k_N_per_m),
        ("nominal.pretension_N", r.nominal.pretension_N),
    ] {
        need(v.is_none_or(nonneg), key, "must be zero or positive");
    }
    let camera_runs = r.runs.iter().any(|run| run.format == RunFormat::Camera);
    let sensor_runs = r.runs.iter().any(|run| run.format != RunFormat::Camera);
    need(
        r.sensors.is_some() || !(sensor_runs || r.sensor_tables.is_some()),
        "sensors",
        "si and volts runs and sensor tables need [sensors.angle] and [sensors.stretch]",
    );
    need(
        r.camera.is_some() || !camera_runs,
        "camera",
        "camera runs need a [camera] table",
    );
    if let Some(c) = &r.camera {
        for (key, v) in [
            ("camera.marker_m", c.marker_m),
            ("camera.pivot_x_m", c.pivot_x_m),
            ("camera.pivot_y_m", c.pivot_y_m),
        ] {
            need(v.is_finite(), key, "must be finite [m]");
        }
        need(
            nonneg(c.noise_sd_m),
            "camera.noise_sd_m",
            "must be zero or positive",
        );
        need(
            nonneg(c.jump_m),
            "camera.jump_m",
            "must be zero or positive",
        );
    }
    if let Some(b) = &r.bob {
        need(pos(b.size_m), "bob.size_m", "must be positive");
        need(
            r.camera
                .as_ref()
                .is_none_or(|c| c.marker_m.abs() <= b.size_m),
            "camera.marker_m",
            "the marker is on the bob: |marker_m| <= bob.size_m",
        );
        need(
            r.truth.d_cm_m <= b.size_m && r.truth.I_cm_kg_m2 <= r.rig.mass_kg * b.size_m * b.size_m,
            "truth.d_cm_m",
            "the bob's centre of mass and radius of gyration lie within its size",
        );
    }
    for (key, v) in [
        ("truth.c_d_N_s2_per_m2", r.truth.c_d_N_s2_per_m2),
        ("truth.d_cm_m", r.truth.d_cm_m),
        ("truth.I_cm_kg_m2", r.truth.I_cm_kg_m2),
    ] {
        need(nonneg(v), key, "must be zero or positive");
    }
    if let Some(h) = &r.hinged_bob {
        need(
            r.camera.is_some(),
            "hinged_bob",
            "the hinged bob is made for camera recipes (a [camera] table)",
        );
        need(
            r.truth.d_cm_m == 0.0 && r.truth.I_cm_kg_m2 == 0.0,
            "truth.d_cm_m",
            "the hinged bob replaces the fixed one: give its centre and inertia in [hinged_bob] (d_h_m, I_h_kg_m2), not truth.d_cm_m, truth.I_cm_kg_m2",
        );
        for (key, v) in [
            ("hinged_bob.d_h_m", h.d_h_m),
            ("hinged_bob.I_h_kg_m2", h.I_h_kg_m2),
            ("hinged_bob.c_h_N_m_s_per_rad", h.c_h_N_m_s_per_rad),
        ] {
            need(nonneg(v), key, "must be zero or positive");
        }
        need(
            h.d_h_m > 0.0 || h.I_h_kg_m2 > 0.0,
            "hinged_bob.d_h_m",
            "a bob without size or inertia does not swing on its hook",
        );
        if let Some(b) = &r.bob {
            need(
                h.d_h_m <= b.size_m && h.I_h_kg_m2 <= r.rig.mass_kg * b.size_m * b.size_m,
                "hinged_bob.d_h_m",
                "the bob's centre and radius of gyration lie within its size",
            );
        }
    }
    for run in &r.runs {
        for (key, v) in [
            ("phi0_rad", run.phi0_rad),
            ("phi_dot0_rad_s", run.phi_dot0_rad_s),
        ] {
            need(
                v.is_none() || r.hinged_bob.is_some(),
                &format!("runs.{}.{key}", run.name),
                "the bob's own angle needs a [hinged_bob] table",
            );
            need(
                v.is_none_or(f64::is_finite),
                &format!("runs.{}.{key}", run.name),
                "must be finite",
            );
        }
    }
    if let Some(limits) = &r.limits {
        for (name, range, units) in [
            ("angle", &limits.angle, ["deg", "rad"]),
            ("stretch", &limits.stretch, ["mm", "m"]),
        ] {
            let Some(range) = range else { continue };
            need(
                units.contains(&range.unit.as_str()),
                &format!("limits.{name}.unit"),
                &format!("must be one of {}", units.join(", ")),
            );
            need(
                range.min.is_finite() && range.max.is_finite() && range.min < range.max,
                &format!("limits.{name}"),
                "min and max must be finite with min < max",
            );
        }
    }
    let sensors: Vec<(&str, &SensorRecipe, [&str; 2])> = r
        .sensors
        .iter()
        .flat_map(|s| {
            [
                ("angle", &s.angle, ["deg", "rad"]),
                ("stretch", &s.stretch, ["mm", "m"]),
            ]
        })
        .collect();
    for (name, s, units) in sensors {
        let key = |k: &str| format!("sensors.{name}.{k}");
        need(
            units.contains(&s.unit.as_str()),
            &key("unit"),
            &format!("must be one of {}", units.join(", ")),
        );
        need(
            s.gain.is_finite() && s.gain != 0.0,
            &key("gain"),
            "must be finite and non-zero",
        );
        need(s.offset.is_finite(), &key("offset"), "must be finite");
        need(
            s.adc_range_V.iter().all(|v| v.is_finite()) && s.adc_range_V[1] > s.adc_range_V[0],
            &key("adc_range_V"),
            "must be [low, high] with low < high [V]",
        );
        need(
            nonneg(s.noise_sd_si),
            &key("noise_sd_si"),
            "must be zero or positive",
        );
        need(
            nonneg(s.latency_s) && s.latency_s < 1.0,
            &key("latency_s"),
            "must be in [0, 1) s",
        );
    }
    let t = &r.truth;
    need(pos(t.k_N_per_m), "truth.k_N_per_m", "must be positive");
    for (key, v) in [
        ("truth.pretension_N", t.pretension_N),
        ("truth.k3_N_per_m3", t.k3_N_per_m3),
        ("truth.c_r_N_s_per_m", t.c_r_N_s_per_m),
        ("truth.c_theta_N_m_s_per_rad", t.c_theta_N_m_s_per_rad),
        ("truth.tau_c_N_m", t.tau_c_N_m),
    ] {
        need(nonneg(v), key, "must be zero or positive");
    }
    need(
        pos(t.rtol) && t.rtol < 1e-3,
        "truth.rtol",
        "must be in (0, 1e-3)",
    );
    need(pos(t.atol), "truth.atol", "must be positive");
    need(
        (4..=24).contains(&r.effects.adc_bits),
        "effects.adc_bits",
        "must be between 4 and 24",
    );
    need(
        nonneg(r.effects.jitter_sd_s),
        "effects.jitter_sd_s",
        "must be zero or positive",
    );
    if let Some(p) = &r.pull_test {
        need(
            p.forces_N.len() >= 2 && p.forces_N.iter().all(|f| nonneg(*f)),
            "pull_test.forces_N",
            "needs at least 2 forces, each zero or positive [N]",
        );
        need(
            p.forces_N.windows(2).all(|w| w[1] > w[0]),
            "pull_test.forces_N",
            "must increase (the load branch; unload runs back down)",
        );
        need(
            nonneg(p.force_noise_sd_N),
            "pull_test.force_noise_sd_N",
            "must be zero or positive",
        );
        need(
            nonneg(p.hysteresis_N),
            "pull_test.hysteresis_N",
            "must be zero or positive",
        );
        need(
            pos(p.extension_resolution_m),
            "pull_test.extension_resolution_m",
            "must be positive",
        );
    }
    if let Some(tables) = &r.sensor_tables {
        for (name, tab) in [("angle", &tables.angle), ("stretch", &tables.stretch)] {
            let Some(tab) = tab else { continue };
            let key = |k: &str| format!("sensor_tables.{name}.{k}");
            need(
                tab.values.len() >= 2 && tab.values.iter().all(|v| v.is_finite()),
                &key("values"),
                "needs at least 2 finite values",
            );
            need(
                nonneg(tab.value_noise_sd),
                &key("value_noise_sd"),
                "must be zero or positive",
            );
            need(
                nonneg(tab.volts_noise_sd_V),
                &key("volts_noise_sd_V"),
                "must be zero or positive",
            );
        }
    }
    need(
        !r.runs.is_empty() || r.pull_test.is_some(),
        "runs",
        "a dataset needs runs or a pull test",
    );
    for (i, run) in r.runs.iter().enumerate() {
        let key = |k: &str| format!("runs[{i}].{k}");
        need(
            !run.name.is_empty()
                && run
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_'),
            &key("name"),
            "must be a plain file stem (letters, digits, '-', '_')",
        );
        need(
            !r.runs[..i].iter().any(|o| o.name == run.name),
            &key("name"),
            &format!("run '{}' appears twice", run.name),
        );
        need(
            run.r0_m.is_finite() && run.r0_m > -r.rig.unstretched_length_m,
            &key("r0_m"),
            "must be finite and longer than -l",
        );
        for (k, v) in [
            ("theta0_rad", run.theta0_rad),
            ("r_dot0_m_s", run.r_dot0_m_s),
            ("theta_dot0_rad_s", run.theta_dot0_rad_s),
        ] {
            need(v.is_finite(), &key(k), "must be finite");
        }
        need(pos(run.duration_s), &key("duration_s"), "must be positive");
        need(pos(run.rate_hz), &key("rate_hz"), "must be positive");
        need(
            r.effects.jitter_sd_s * run.rate_hz < 0.05,
            &key("rate_hz"),
            "sampling jitter must stay below 5% of the interval",
        );
        need(
            pos(run.duration_s * run.rate_hz) && run.duration_s * run.rate_hz >= 20.0,
            &key("duration_s"),
            "a run needs at least 20 samples",
        );
        if run.format == RunFormat::Camera {
            need(
                run.channels == [RecipeChannel::X, RecipeChannel::Y],
                &key("channels"),
                "a camera records the marker's x and y: channels = [\"x\", \"y\"]",
            );
            need(
                (run.jumps as f64) < 0.01 * run.duration_s * run.rate_hz,
                &key("jumps"),
                "must be fewer than 1% of the frames",
            );
        } else {
            need(
                !run.channels.is_empty()
                    && run
                        .channels
                        .iter()
                        .all(|c| matches!(c, RecipeChannel::Stretch | RecipeChannel::Angle))
                    && !(run.channels.len() == 2 && run.channels[0] == run.channels[1])
                    && run.channels.len() <= 2,
                &key("channels"),
                "must list 'stretch' and/or 'angle', each once",
            );
            need(
                run.jumps == 0,
                &key("jumps"),
                "tracker jumps are camera events: use format = \"camera\"",
            );
        }
        need(
            run.dropouts == 0 || run.records(RecipeChannel::Stretch),
            &key("dropouts"),
            "drop-outs are ultrasonic (stretch) events: record the stretch channel",
        );
        need(
            (run.dropouts as f64) < 0.01 * run.duration_s * run.rate_hz,
            &key("dropouts"),
            "must be fewer than 1% of the samples",
        );
    }
    out
}
