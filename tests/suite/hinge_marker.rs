//! A filmed bob on a hook whose start angle on the hook the film does not fix
//! is said to be so, with the marker's place named (docs/MODEL.md, the hinged
//! bob). On `datasets/hook-rig` the marker sits on the bob's centre, 4 cm from
//! the hook; released at rest (its `[initial]` gives the rates), the fit fixes
//! the start angle to about 0.02 rad. With the bob's rate on the hook left to
//! the fit as well, the same frames no longer fix it (0.15 rad).

use crate::common::{fit_stdout_json, springid};
use std::path::Path;

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("make the copy's folder");
    for entry in std::fs::read_dir(from).expect("read the dataset") {
        let entry = entry.expect("a directory entry");
        let target = to.join(entry.file_name());
        if entry.path().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).expect("copy a file");
        }
    }
}

fn hook_warnings(dir: &Path) -> Vec<String> {
    let out = springid(
        dir,
        &[
            "fit",
            "hook-rig",
            "--model",
            "design+hinged-bob",
            "--json",
            "--force",
        ],
    );
    let doc = fit_stdout_json(&out);
    doc["warnings"]
        .as_array()
        .expect("a warnings list")
        .iter()
        .filter_map(|w| w.as_str())
        .filter(|w| w.contains("start angle on its hook"))
        .map(String::from)
        .collect()
}

#[test]
fn an_unfixed_start_on_the_hook_is_named_with_the_marker_and_a_fixed_one_is_not() {
    let tmp = tempfile::tempdir().expect("a temporary folder");
    let dataset = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/hook-rig");
    copy_dir(&dataset, &tmp.path().join("hook-rig"));
    assert!(
        hook_warnings(tmp.path()).is_empty(),
        "released at rest, the start angle is fixed"
    );
    let run = tmp.path().join("hook-rig/runs/free-1.toml");
    let text = std::fs::read_to_string(&run).expect("the run's TOML");
    assert!(
        text.contains("phi_dot = 0.0\n"),
        "the shipped run holds the bob's rate"
    );
    std::fs::write(&run, text.replace("phi_dot = 0.0\n", "")).expect("free the bob's rate");
    let warned = hook_warnings(tmp.path());
    assert_eq!(warned.len(), 1, "one warning for free-1: {warned:?}");
    assert!(
        warned[0].starts_with("free-1:") && warned[0].contains("0.040 m from the hook"),
        "the warning names the run and the marker's place: {}",
        warned[0]
    );
}
