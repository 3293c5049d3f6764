//! In-memory form of a dataset (see README "Dataset format").

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Rig constants measured directly. Each is optional on disk: an analysis that
/// needs a missing one reports which and stops.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RigConstants {
    /// Bob mass m [kg].
    pub mass_kg: Option<f64>,
    /// Spring mass m_s [kg].
    pub spring_mass_kg: Option<f64>,
    /// Unstretched spring length l [m].
    pub unstretched_length_m: Option<f64>,
    /// Gravity g [m/s^2].
    pub gravity_m_s2: Option<f64>,
}

/// Prior guesses from `[nominal]` (all optional).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Nominal {
    /// Spring constant k [N/m].
    pub k_n_per_m: Option<f64>,
    /// Pre-tension Ft [N].
    pub pretension_n: Option<f64>,
    /// Radial viscous damping c_r [N s/m].
    pub c_r_n_s_per_m: Option<f64>,
    /// Pivot viscous damping c_theta [N m s/rad].
    pub c_theta_n_m_s_per_rad: Option<f64>,
    /// Pivot Coulomb torque tau_c [N m].
    pub tau_c_n_m: Option<f64>,
}

/// `[camera]` of rig.toml: how a video tracker's marker track relates to the
/// model (MODEL.md "Camera tracking"). Every key optional.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Camera {
    /// Marker distance beyond the spring's end along its axis [m] (negative:
    /// above it); fitted when absent.
    pub marker_m: Option<f64>,
    /// Horizontal position of the pivot in the tracker's frame [m] (0 when absent).
    pub pivot_x_m: Option<f64>,
    /// Vertical position of the pivot in the tracker's frame [m] (0 when absent).
    pub pivot_y_m: Option<f64>,
    /// Standard deviation of each video's length calibration, relative (e.g.
    /// 0.02: a 1 m stick read to 2 cm). When given, every camera run's scale
    /// factor `s` (the tracker's lengths are `s` times the true ones) is
    /// estimated with the prior `s ~ N(1, scale_sd)`; absent, s is held at 1.
    pub scale_sd: Option<f64>,
}

/// `[bob]` of rig.toml: the bob's measured geometry, which bounds the
/// parameters the motion alone cannot pin down (d_cm, I_cm, marker_m).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BobGeometry {
    /// Largest dimension of the bob [m] (e.g. a ball's diameter).
    pub size_m: Option<f64>,
    /// How the bob is attached to the spring's end (`[bob] mount`); `None`
    /// when rig.toml does not say.
    pub mount: Option<BobMount>,
}

impl BobGeometry {
    /// Whether the bob is declared to swing about its attachment (`[bob]
    /// mount = "hook"`): only then is the hinged bob (`hinged-bob`) a
    /// relaxation the climb tries and its line looked for in the residuals.
    /// A rigid mount, or none declared, keeps the bob fixed to the spring.
    pub fn may_swing(&self) -> bool {
        self.mount == Some(BobMount::Hook)
    }
}

/// `[bob] mount` of rig.toml: how the bob hangs from the spring's end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BobMount {
    /// Fixed to the spring's end (screwed, clamped, glued): it cannot swing
    /// on its own, so the hinged bob is never fitted to the rig.
    Rigid,
    /// Hung on a hook or eye: it may swing about it (the hinged bob).
    Hook,
}

impl BobMount {
    /// As rig.toml writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            BobMount::Rigid => "rigid",
            BobMount::Hook => "hook",
        }
    }
}

/// Unit a linear sensor calibration produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorUnit {
    /// degrees (angle channel)
    Deg,
    /// radians (angle channel)
    Rad,
    /// millimetres (stretch channel)
    Mm,
    /// metres (stretch channel)
    M,
}

impl SensorUnit {
    /// Every unit, as `[sensors]` and the sensor tables write them.
    pub const ALL: [SensorUnit; 4] = [
        SensorUnit::Deg,
        SensorUnit::Rad,
        SensorUnit::Mm,
        SensorUnit::M,
    ];

    /// Factor that turns a value in this unit into SI (rad or m).
    pub fn to_si(self) -> f64 {
        match self {
            SensorUnit::Deg => std::f64::consts::PI / 180.0,
            SensorUnit::Rad | SensorUnit::M => 1.0,
            SensorUnit::Mm => 1e-3,
        }
    }
    /// Name as written in files.
    pub fn as_str(self) -> &'static str {
        match self {
            SensorUnit::Deg => "deg",
            SensorUnit::Rad => "rad",
            SensorUnit::Mm => "mm",
            SensorUnit::M => "m",
        }
    }
}

// Serialised as its word (the schema a plain string, as when it was one).
crate::words::word_enum!(SensorUnit, "sensor unit");

/// value = gain * volts + offset, in `unit`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearSensor {
    /// Gain [unit / V].
    pub gain: f64,
    /// Offset [unit].
    pub offset: f64,
    /// Unit of the calibrated value.
    pub unit: SensorUnit,
}

impl LinearSensor {
    /// Convert a reading in volts to SI (rad or m).
    pub fn volts_to_si(&self, volts: f64) -> f64 {
        (self.gain * volts + self.offset) * self.unit.to_si()
    }
}

/// `[sensors]` of rig.toml.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sensors {
    /// Potentiometer (angle) calibration.
    pub angle: Option<LinearSensor>,
    /// Ultrasonic (stretch) calibration.
    pub stretch: Option<LinearSensor>,
}

/// A sensor's measuring range from `[limits]` of rig.toml, in SI (rad or m):
/// a reading outside it is clipped or lost, so a planned run must stay inside.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
pub struct SensorRange {
    /// Smallest value the sensor reads (SI).
    pub min: f64,
    /// Largest value the sensor reads (SI).
    pub max: f64,
}

impl SensorRange {
    /// Whether `v` (SI) is inside the range, ends included.
    pub fn contains(&self, v: f64) -> bool {
        self.min <= v && v <= self.max
    }
}

/// `[limits]` of rig.toml: the sensors' measuring ranges (each optional).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Limits {
    /// Potentiometer range for theta [rad].
    pub angle: Option<SensorRange>,
    /// Ultrasonic range for the stretch r [m].
    pub stretch: Option<SensorRange>,
}

/// Loading direction of a pull-test point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// force increasing
    Load,
    /// force decreasing
    Unload,
}

/// One pull-test reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PullPoint {
    /// Spring force [N].
    pub force_n: f64,
    /// Spring length minus unstretched length [m].
    pub extension_m: f64,
    /// Branch, when the file has a `direction` column.
    pub direction: Option<Direction>,
    /// 1-based line number in the file (for messages).
    pub line: usize,
}

/// A sensor calibration table: volts against a value in `unit`.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationTable {
    /// File the table came from.
    pub path: PathBuf,
    /// Which coordinate the value column calibrates ("angle" or "stretch").
    pub quantity: Coordinate,
    /// Unit of the value column.
    pub unit: SensorUnit,
    /// Readings [V].
    pub volts: Vec<f64>,
    /// Reference values [unit].
    pub values: Vec<f64>,
    /// 1-based line numbers.
    pub lines: Vec<usize>,
}

/// What a run is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunKind {
    /// released and left to swing and bounce
    Free,
    /// nearly vertical bounce dying out
    BounceDecay,
    /// swing with the spring near equilibrium
    SwingDecay,
}

impl RunKind {
    /// Every kind.
    pub const ALL: [RunKind; 3] = [RunKind::Free, RunKind::BounceDecay, RunKind::SwingDecay];

    /// The kind a run TOML's word names, if it names one.
    pub fn parse(word: &str) -> Option<RunKind> {
        RunKind::ALL.into_iter().find(|k| k.as_str() == word)
    }

    /// Name as written in files.
    pub fn as_str(self) -> &'static str {
        match self {
            RunKind::Free => "free",
            RunKind::BounceDecay => "bounce-decay",
            RunKind::SwingDecay => "swing-decay",
        }
    }
}

// Serialised as its word (the schema a plain string, as when it was one).
crate::words::word_enum!(@serde RunKind);

impl std::str::FromStr for RunKind {
    type Err = crate::words::UnknownWord;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        RunKind::parse(s).ok_or_else(|| crate::words::UnknownWord {
            what: "run kind",
            word: s.to_string(),
            known: RunKind::ALL.iter().map(|k| k.as_str()).collect(),
        })
    }
}

/// Known initial state of a run (any subset), SI units.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct InitialState {
    /// r(0) [m]
    pub r: Option<f64>,
    /// theta(0) [rad]
    pub theta: Option<f64>,
    /// r'(0) [m/s]
    pub r_dot: Option<f64>,
    /// theta'(0) [rad/s]
    pub theta_dot: Option<f64>,
    /// phi(0) [rad]: a hinged bob's angle (used by models with `hinged-bob`).
    pub phi: Option<f64>,
    /// phi'(0) [rad/s] (used by models with `hinged-bob`).
    pub phi_dot: Option<f64>,
}

/// The bob a run carried, from its TOML (`[bob]` or a top-level `mass_kg`):
/// runs with different bobs on one spring share k, Ft and m_s and each bob
/// has its own mass, geometry (d_cm, I_cm, ...) and marker offset.
#[derive(Debug, Clone, PartialEq)]
pub struct RunBob {
    /// The bob's label (`[bob] name`, else its mass in grams, e.g. `700g`):
    /// its own parameters are named `d_cm@700g`, `marker_m@700g`, ...
    pub name: String,
    /// Its weighed mass [kg].
    pub mass_kg: f64,
    /// Its largest dimension [m] (bounds its d_cm, I_cm and marker offset).
    pub size_m: Option<f64>,
    /// The camera marker's offset beyond the spring's end [m], when measured.
    pub marker_m: Option<f64>,
}

impl RunBob {
    /// The label of a bob declared by its mass alone: its mass in grams.
    pub fn default_name(mass_kg: f64) -> String {
        format!("{}g", (mass_kg * 1000.0 * 10.0).round() / 10.0)
    }
}

/// Run metadata from `runs/<run>.toml`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunMeta {
    /// Kind of run, when declared.
    pub kind: Option<RunKind>,
    /// Free text.
    pub description: Option<String>,
    /// Role in an investigation (`role = "estimate"` or `"validate"`), when declared.
    pub role: Option<Role>,
    /// Known initial state.
    pub initial: InitialState,
    /// The bob this run carried, when declared (several bobs on one spring).
    pub bob: Option<RunBob>,
}

/// What a run is for in an investigation: estimating the parameters or
/// validating a model fitted to the others. Serialised as `estimate` /
/// `validate`, the words of the run TOML.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// The run's samples enter the estimation fit.
    Estimate,
    /// The run is held out: only its initial state is fitted, the model judged on it.
    Validate,
}

impl Role {
    /// The word of the run TOML and the JSON documents.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Estimate => "estimate",
            Role::Validate => "validate",
        }
    }

    /// The role a run TOML's word names, if it names one.
    pub fn parse(word: &str) -> Option<Role> {
        match word {
            "estimate" => Some(Role::Estimate),
            "validate" => Some(Role::Validate),
            _ => None,
        }
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One of the two coordinates a run records. The decay analysis and the
/// adequacy diagnoses both take it, so it lives with the run it indexes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
// Its schema keeps the name it had before the recorded columns took `Channel`,
// so the committed schemas stay as they are.
#[schemars(rename = "Channel")]
pub enum Coordinate {
    /// Spring stretch r [m] (the bounce mode).
    Stretch,
    /// Angle theta [rad] (the swing mode).
    Angle,
}

impl Coordinate {
    /// SI unit of the channel ("m" or "rad").
    pub fn unit(self) -> &'static str {
        match self {
            Coordinate::Stretch => "m",
            Coordinate::Angle => "rad",
        }
    }

    /// Both coordinates, stretch first.
    pub const ALL: [Coordinate; 2] = [Coordinate::Stretch, Coordinate::Angle];

    /// The coordinate a word of the files names ("stretch" or "angle").
    pub fn parse(word: &str) -> Option<Coordinate> {
        Coordinate::ALL.into_iter().find(|c| c.as_str() == word)
    }

    /// Name as written in reports ("stretch" or "angle").
    pub fn as_str(self) -> &'static str {
        match self {
            Coordinate::Stretch => "stretch",
            Coordinate::Angle => "angle",
        }
    }

    /// Name of the channel's mode ("bounce" or "swing").
    pub fn mode(self) -> &'static str {
        match self {
            Coordinate::Stretch => "bounce",
            Coordinate::Angle => "swing",
        }
    }
}

impl std::fmt::Display for Coordinate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.as_str())
    }
}

/// A recorded run in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// File stem, e.g. "free-1".
    pub name: String,
    /// CSV it was read from.
    pub path: PathBuf,
    /// 1-based line of each sample in the CSV (for messages).
    pub lines: Vec<usize>,
    /// Sample times [s], strictly increasing.
    pub time_s: Vec<f64>,
    /// Spring stretch r [m], when recorded.
    pub stretch_m: Option<Vec<f64>>,
    /// Angle theta from the downward vertical [rad], when recorded.
    pub angle_rad: Option<Vec<f64>>,
    /// Angular rate theta' [rad/s] (a gyroscope or rotary sensor), when recorded.
    pub theta_dot_rad_s: Option<Vec<f64>>,
    /// Camera-tracked marker, horizontal [m] (pivot origin, x right), when recorded.
    pub x_m: Option<Vec<f64>>,
    /// Camera-tracked marker, vertical [m] (pivot origin, y up), when recorded.
    pub y_m: Option<Vec<f64>>,
    /// True when the file carried volts converted through `[sensors]`.
    pub from_volts: bool,
    /// Metadata (defaults when there is no TOML).
    pub meta: RunMeta,
}

/// A whole dataset folder.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Folder it was loaded from.
    pub root: PathBuf,
    /// `name` from rig.toml.
    pub name: String,
    /// `description` from rig.toml.
    pub description: String,
    /// `[rig]`.
    pub rig: RigConstants,
    /// `[nominal]`.
    pub nominal: Nominal,
    /// `[sensors]`.
    pub sensors: Sensors,
    /// `[limits]`: the sensors' measuring ranges.
    pub limits: Limits,
    /// `[camera]`.
    pub camera: Camera,
    /// `[bob]`.
    pub bob: BobGeometry,
    /// pull-test.csv, when present.
    pub pull_test: Option<Vec<PullPoint>>,
    /// sensor-*.csv calibration tables, when present.
    pub sensor_tables: Vec<CalibrationTable>,
    /// runs/*.csv, sorted by name.
    pub runs: Vec<Run>,
    /// Non-fatal findings (e.g. an angle column that looks like degrees).
    pub warnings: Vec<String>,
    /// SHA-256 of every file read, keyed by path relative to `root`.
    pub input_sha256: std::collections::BTreeMap<String, String>,
    /// Runs found to start in the experimenter's hand, and whether those
    /// frames were left out ([`Dataset::exclude_hand_starts`]; empty when
    /// that was not asked for).
    pub hand_starts: Vec<super::hand::HandStart>,
}

impl Dataset {
    /// The name of the folder it was loaded from (what a user typed and where
    /// fits/ and reports/ put its outputs); rig.toml's `name` when the folder
    /// has none (a root path).
    pub fn folder_name(&self) -> String {
        let root = self
            .root
            .canonicalize()
            .unwrap_or_else(|_| self.root.clone());
        root.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| self.name.clone())
    }
}
