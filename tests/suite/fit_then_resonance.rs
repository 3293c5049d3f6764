//! The user's loop, through the binary from a fresh folder: `resonance
//! --model M` before any fit names the exact command that makes one; that
//! command, run as printed, writes the fit; `resonance --model M` then reads
//! exactly that file.

use crate::common::{root, springid};
use serde_json::Value;

fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let dest = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &dest);
        } else {
            std::fs::copy(&p, &dest).unwrap();
        }
    }
}

#[test]
fn fit_then_resonance_with_the_same_model_works_from_a_fresh_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let cwd = tmp.path();
    copy_dir(&root().join("datasets/craig-2017"), &cwd.join("ds"));

    // Before any fit: bad input naming the command that makes one.
    let first = springid(cwd, &["resonance", "ds", "--model", "truth", "--quiet"]);
    assert_eq!(first.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&first.stderr);
    let command = stderr
        .split("run `")
        .nth(1)
        .and_then(|s| s.split('`').next())
        .unwrap_or_else(|| panic!("no command named: {stderr}"));
    assert_eq!(command, "springid fit ds --model truth", "{stderr}");

    // The command as printed writes the fit (exit 1: the fit's own verdict
    // may be that the model does not explain the runs; the file is written).
    let args: Vec<&str> = command.split_whitespace().skip(1).collect();
    let fit = springid(cwd, &[&args[..], &["--quiet"]].concat());
    assert!(
        matches!(fit.status.code(), Some(0 | 1)),
        "{}",
        String::from_utf8_lossy(&fit.stderr)
    );
    let fits: Vec<_> = std::fs::read_dir(cwd.join("fits/ds"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("fit-truth-") && n.ends_with(".json"))
        .collect();
    assert_eq!(fits.len(), 1, "{fits:?}");
    let fit_bytes = std::fs::read(cwd.join("fits/ds").join(&fits[0])).unwrap();

    // resonance with the same --model reads that file.
    let second = springid(cwd, &["resonance", "ds", "--model", "truth", "--quiet"]);
    assert_eq!(
        second.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&second.stderr)
    );
    let doc: Value =
        serde_json::from_str(&std::fs::read_to_string(cwd.join("fits/ds/resonance.json")).unwrap())
            .unwrap();
    assert_eq!(doc["model"], "truth");
    let hash = &doc["provenance"]["input_sha256"][format!("fit {}", fits[0])];
    assert_eq!(
        hash.as_str(),
        Some(springid::io::sha256_hex(&fit_bytes).as_str()),
        "resonance.json names the fit it read: {}",
        doc["provenance"]
    );
}
