//! The committed JSON Schemas (`schema/<kind>.json`) are the ones the Rust
//! types generate. Regenerate with `SPRINGID_WRITE_SCHEMA=1 cargo test --release --test schema_files`.

use std::path::Path;

#[test]
fn committed_schemas_match_the_rust_types() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("schema");
    let write = std::env::var_os("SPRINGID_WRITE_SCHEMA").is_some();
    let mut stale = vec![];
    for (kind, schema) in springid::schema::schemas() {
        let text = springid::schema::schema_text(kind, &schema);
        let path = dir.join(format!("{}.json", kind.as_str()));
        if write {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(&path, &text).unwrap();
        } else if std::fs::read_to_string(&path).ok().as_deref() != Some(text.as_str()) {
            stale.push(path.display().to_string());
        }
    }
    assert!(
        stale.is_empty(),
        "stale or missing schemas (regenerate with SPRINGID_WRITE_SCHEMA=1): {stale:?}"
    );
}

#[test]
fn every_estimate_schema_is_the_one_shape() {
    // The estimate definition every document refers to has the four fields.
    for (kind, schema) in springid::schema::schemas() {
        let v = schema.to_value();
        if let Some(est) = v.pointer("/$defs/Estimate") {
            let req: Vec<&str> = est["required"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_str().unwrap())
                .collect();
            for f in ["value", "std_err", "ci95", "unit"] {
                assert!(req.contains(&f), "{}: Estimate lacks {f}", kind.as_str());
            }
        }
        for f in ["schema_version", "kind"] {
            assert!(
                v["required"].as_array().unwrap().iter().any(|x| x == f),
                "{}: {f} not required",
                kind.as_str()
            );
        }
    }
}
