//! The registry of top-level documents: the JSON Schema of every document
//! kind (`schema/<kind>.json`, generated from the types; a test fails when
//! the committed files are stale). It names every layer's output type, so it
//! sits above them all; the bodies it names that no library type already is
//! are in [`crate::documents`].

use crate::documents::{
    CalibrationBody, LinearizationBody, NistLinearBody, ResonanceDocument, SimulationBody,
};
use crate::estimate::{Document, DocumentKind};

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
