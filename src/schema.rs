//! The bodies of the JSON documents that no library type already is, and
//! the JSON Schema of every document kind (`schema/<kind>.json`, generated
//! from these types; a test fails when the committed files are stale).

use crate::estimate::{Document, DocumentKind, Estimates};
use serde::Serialize;
use std::collections::BTreeMap;

/// Where an input came from and what made an output.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct Provenance {
    /// `springid <version>`.
    pub toolkit_version: String,
    /// SHA-256 of each input file, by file name.
    pub input_sha256: BTreeMap<String, String>,
    /// Options that shaped the result, as given.
    pub options: BTreeMap<String, String>,
}

/// `springid calibrate`: the pull test's k and Ft (and the full fit).
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct CalibrationBody {
    /// Dataset name.
    pub dataset: String,
    /// The headline estimates by MODEL.md name (`k`, `Ft`, and `rs` when the mass is known).
    pub estimates: Estimates,
    /// The whole pull-test analysis (linearity, hysteresis, outliers).
    pub pull_test: crate::calib::pull::PullFit,
    /// Inputs and options.
    pub provenance: Provenance,
}

/// `springid linearize`: linearised frequencies about the static equilibrium.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct LinearizationBody {
    /// Model name.
    pub model: String,
    /// Static stretch rs = (mu g - Ft)/k [m].
    pub static_stretch_m: f64,
    /// Bounce angular frequency sqrt(k/M) [rad/s].
    pub omega_r_rad_s: f64,
    /// Swing angular frequency sqrt(mu g / (M (l + rs))) [rad/s].
    pub omega_theta_rad_s: f64,
    /// Bounce frequency [Hz].
    pub f_r_hz: f64,
    /// Swing frequency [Hz].
    pub f_theta_hz: f64,
    /// omega_r / omega_theta (2 is exact internal resonance) [-].
    pub ratio: f64,
    /// omega_r - 2 omega_theta [rad/s].
    pub detuning_rad_s: f64,
    /// Parameter values used, by MODEL.md name.
    pub parameters: BTreeMap<String, f64>,
}

/// `springid simulate --json`: what was simulated and where it went.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct SimulationBody {
    /// Model name.
    pub model: String,
    /// Parameter values used, by MODEL.md name.
    pub parameters: BTreeMap<String, f64>,
    /// Initial state in the model's order: (r, theta, r_dot, theta_dot)
    /// [m, rad, m/s, rad/s], then (phi, phi_dot) [rad, rad/s] with the hinged bob.
    pub initial_state: Vec<f64>,
    /// Samples written.
    pub samples: usize,
    /// Integrator steps taken.
    pub steps: usize,
    /// Right-hand-side evaluations.
    pub rhs_evals: usize,
    /// The CSV written (null: it went to stdout, or the series are below).
    pub written: Option<String>,
    /// The series when no file was written: time_s, stretch_m, angle_rad.
    pub series: Option<BTreeMap<String, Vec<f64>>>,
}

/// `springid nist-linear`: the LRE table.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct NistLinearBody {
    /// One row per certified value.
    pub rows: Vec<crate::calib::nist::LreRow>,
}

/// One file a command wrote (or found identical and left).
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct WrittenFile {
    /// Path as written.
    pub path: String,
    /// "created", "unchanged" or "replaced".
    pub outcome: crate::io::WriteOutcome,
}

/// `springid resonance`'s document: the analysis, the rig's name and what it
/// was made from (serialised through a JSON map, so its keys are sorted).
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct ResonanceDocument {
    /// The analysis (carries `schema_version` and `kind`).
    #[serde(flatten)]
    pub report: crate::resonance::ResonanceReport,
    /// Dataset or rig name.
    pub name: String,
    /// Inputs and options.
    pub provenance: Provenance,
}

/// The schema of every document kind, as (kind, schema).
pub fn schemas() -> Vec<(DocumentKind, schemars::Schema)> {
    use DocumentKind as K;
    // The schema of what springid writes (serialisation contract): a field
    // always written is required, even when its value may be null.
    macro_rules! schema_for {
        ($t:ty) => {
            schemars::generate::SchemaSettings::draft2020_12()
                .for_serialize()
                .into_generator()
                .into_root_schema_for::<$t>()
        };
    }
    vec![
        (K::Check, schema_for!(Document<crate::data::DatasetSummary>)),
        (K::Fit, schema_for!(Document<crate::entry::FitDocument>)),
        (K::Calibration, schema_for!(Document<CalibrationBody>)),
        (
            K::SensorCalibration,
            schema_for!(Document<crate::calib::sensor::SensorFit>),
        ),
        (
            K::Decay,
            schema_for!(Document<crate::investigate::refine::DecayReport>),
        ),
        (
            K::Investigation,
            schema_for!(Document<crate::investigate::Investigation>),
        ),
        (K::Linearization, schema_for!(Document<LinearizationBody>)),
        (K::Simulation, schema_for!(Document<SimulationBody>)),
        (
            K::Synthesis,
            schema_for!(Document<crate::synth::SynthReport>),
        ),
        (K::Bench, schema_for!(Document<crate::bench::BenchReport>)),
        (K::NistLinear, schema_for!(Document<NistLinearBody>)),
        (
            K::NistNonlinear,
            schema_for!(Document<crate::fit::nist::NistReport>),
        ),
        (
            K::Import,
            schema_for!(Document<crate::import::ImportReport>),
        ),
        // These two carry schema_version and kind in their own types.
        (K::Resonance, schema_for!(ResonanceDocument)),
        (K::Plan, schema_for!(crate::plan::report::PlanReport)),
        (
            K::VerdictCheck,
            schema_for!(Document<crate::study::verdict_check::VerdictCheck>),
        ),
        (
            K::ProfileCoverage,
            schema_for!(Document<crate::study::profile_coverage::ProfileCoverage>),
        ),
    ]
}

/// The schema text as committed in `schema/<kind>.json` (pretty, final newline),
/// with `kind` pinned to the document's own kind.
pub fn schema_text(kind: DocumentKind, schema: &schemars::Schema) -> String {
    let mut value = schema.clone().to_value();
    allow_null_for_non_finite(&mut value);
    if let Some(props) = value.get_mut("properties").and_then(|p| p.as_object_mut()) {
        props.insert("kind".into(), serde_json::json!({ "const": kind.as_str() }));
    }
    if let Some(obj) = value.as_object_mut() {
        obj.insert(
            "$id".into(),
            serde_json::json!(format!("springid/schema/{}.json", kind.as_str())),
        );
        obj.insert(
            "title".into(),
            serde_json::json!(format!("springid {} document", kind.as_str())),
        );
    }
    serde_json::to_string_pretty(&value).expect("a schema serialises") + "\n"
}

/// serde_json writes a non-finite f64 (NaN: not defined; inf: unbounded) as
/// null, so every floating-point field of the schema admits null.
fn allow_null_for_non_finite(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(o) => {
            if o.get("format").and_then(|f| f.as_str()) == Some("double")
                && o.get("type").and_then(|t| t.as_str()) == Some("number")
            {
                o.insert("type".into(), serde_json::json!(["number", "null"]));
            }
            for x in o.values_mut() {
                allow_null_for_non_finite(x);
            }
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(allow_null_for_non_finite),
        _ => {}
    }
}
