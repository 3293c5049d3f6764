//! Loading and validating a dataset folder. Every command loads through here.

mod calibration;
mod reader;
mod rig;
mod run;
mod tables;

pub use calibration::*;
use reader::*;
pub use rig::*;
pub use run::*;
use tables::*;

use super::error::{DataError, DatasetErrors};
use super::toml_lines::{key_line, TomlTexts};
use super::types::*;
use super::Channel;
use crate::io::sha256_hex;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Fewest samples a run may have (a shorter record cannot hold one cycle).
pub const MIN_RUN_SAMPLES: usize = 20;

/// Largest dataset file read (a 10 kHz two-channel run of an hour is ~1.5 GB;
/// bench records are a few MB): checked before anything is allocated.
pub const MAX_INPUT_BYTES: u64 = 1 << 30;

/// Errors of one kind reported per file and column before the rest are counted.
pub const MAX_ERRORS_OF_A_KIND: usize = 20;

/// Load and validate a dataset folder: every problem found is reported together.
pub fn load_dataset(root: &Path) -> Result<Dataset, DatasetErrors> {
    let mut ld = Loader {
        root: root.to_path_buf(),
        errors: vec![],
        warnings: vec![],
        hashes: BTreeMap::new(),
        texts: TomlTexts::default(),
    };
    if !root.is_dir() {
        return Err(DatasetErrors(vec![DataError::file(
            root,
            "not a dataset folder (expected a folder with rig.toml and runs/)",
        )]));
    }
    let rig_path = root.join("rig.toml");
    let info = ld
        .parse_toml::<RigFile>(&rig_path)
        .map(|(f, text)| rig_info(&rig_path, f, &text, &mut ld.errors));
    // A rig.toml that failed says so once: the runs are not blamed for the
    // calibrations it would have held.
    let rig_ok = info.is_some() && ld.errors.is_empty();
    let RigInfo {
        name,
        description,
        rig,
        nominal,
        sensors,
        limits,
        camera,
        bob,
    } = info.unwrap_or(RigInfo {
        name: String::new(),
        description: String::new(),
        rig: RigConstants::default(),
        nominal: Nominal::default(),
        sensors: Sensors::default(),
        limits: Limits::default(),
        camera: Camera::default(),
        bob: BobGeometry::default(),
    });

    check_root_names(root, &mut ld);
    let pull_path = root.join("pull-test.csv");
    let pull_test = if pull_path.exists() {
        load_pull_test_into(&mut ld, &pull_path)
    } else {
        None
    };

    let mut sensor_tables = vec![];
    for quantity in ["angle", "stretch"] {
        let path = root.join(format!("sensor-{quantity}.csv"));
        if path.exists() {
            if let Some(t) = load_calibration_table_into(&mut ld, &path) {
                sensor_tables.push(t);
            }
        }
    }

    let reach = marker_reach(&rig, &camera, &bob);
    let runs_dir = root.join("runs");
    let mut runs = vec![];
    match std::fs::read_dir(&runs_dir) {
        Ok(entries) => {
            let mut paths: Vec<PathBuf> =
                entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
            paths.sort();
            for path in &paths {
                let ext = path
                    .extension()
                    .and_then(|e| e.to_str())
                    .map(str::to_ascii_lowercase);
                match ext.as_deref() {
                    Some("csv") => {
                        if let Some(run) = load_run_into(&mut ld, path, &sensors, rig_ok, reach) {
                            runs.push(run);
                        }
                    }
                    Some("toml") => {
                        if sibling_with_extension(path, "csv").is_none() {
                            ld.errors.push(DataError::file(
                                path,
                                "run metadata without a run: no matching .csv",
                            ));
                        }
                    }
                    _ => ld.warnings.push(format!(
                        "{}: ignored (runs/ holds <run>.csv and <run>.toml)",
                        path.display()
                    )),
                }
            }
        }
        Err(_) if pull_test.is_some() || !sensor_tables.is_empty() => {}
        Err(e) => ld.errors.push(DataError::file(
            &runs_dir,
            format!("cannot read runs folder: {e}"),
        )),
    }
    check_bobs_agree(&runs, &mut ld.errors);
    if runs.is_empty() && pull_test.is_none() && sensor_tables.is_empty() && ld.errors.is_empty() {
        ld.errors.push(DataError::file(
            root,
            "dataset holds no runs, pull test or sensor tables",
        ));
    }

    if !ld.errors.is_empty() {
        return Err(DatasetErrors(ld.errors));
    }
    let mut ds = Dataset {
        root: root.to_path_buf(),
        name,
        description,
        rig,
        nominal,
        sensors,
        limits,
        camera,
        bob,
        pull_test,
        sensor_tables,
        runs,
        warnings: ld.warnings,
        input_sha256: ld.hashes,
        hand_starts: vec![],
    };
    // Files that load may still describe an impossible rig or experiment.
    let found = super::plausibility::check_dataset(&ds, &ld.texts);
    if !found.errors.is_empty() {
        return Err(DatasetErrors(found.errors));
    }
    ds.warnings.extend(found.warnings);
    Ok(ds)
}

/// Runs that name the same bob must declare the same bob: one mass, size
/// and marker offset per label.
fn check_bobs_agree(runs: &[Run], errors: &mut Vec<DataError>) {
    let mut first: BTreeMap<&str, &Run> = BTreeMap::new();
    for run in runs {
        let Some(bob) = &run.meta.bob else { continue };
        let Some(earlier) = first.get(bob.name.as_str()) else {
            first.insert(&bob.name, run);
            continue;
        };
        let other = earlier.meta.bob.as_ref().expect("inserted with a bob");
        if other != bob {
            errors.push(DataError::file(
                run.path.with_extension("toml"),
                format!(
                    "bob '{}' is declared differently here (mass {} kg, size {:?} m, marker {:?} m) than in run {} \
                     (mass {} kg, size {:?} m, marker {:?} m): one label, one bob",
                    bob.name, bob.mass_kg, bob.size_m, bob.marker_m, earlier.name,
                    other.mass_kg, other.size_m, other.marker_m
                ),
            ));
        }
    }
}

/// The file beside `path` with the same stem and extension `ext` in any case
/// (`free-1.CSV` pairs with `free-1.toml` or `free-1.TOML`).
fn sibling_with_extension(path: &Path, ext: &str) -> Option<PathBuf> {
    let stem = path.file_stem()?;
    let dir = path.parent()?;
    let exact = dir.join(stem).with_extension(ext);
    if exact.exists() {
        return Some(exact);
    }
    std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| {
            p.file_stem() == Some(stem)
                && p.extension()
                    .and_then(|e| e.to_str())
                    .is_some_and(|e| e.eq_ignore_ascii_case(ext))
        })
}

/// The names a dataset folder gives meaning to.
const KNOWN_ROOT_NAMES: [&str; 5] = [
    "rig.toml",
    "pull-test.csv",
    "sensor-angle.csv",
    "sensor-stretch.csv",
    "runs",
];

/// Edit distance (insertions, deletions, substitutions) of two short names.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// A file whose name is a near miss of a known one would be ignored without a
/// word: say which name was meant (an error when the meant file is absent).
fn check_root_names(root: &Path, ld: &mut Loader) {
    let Ok(entries) = std::fs::read_dir(root) else {
        return;
    };
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    for name in &names {
        if KNOWN_ROOT_NAMES.contains(&name.as_str()) {
            continue;
        }
        let lower = name.to_ascii_lowercase();
        let Some(meant) = KNOWN_ROOT_NAMES
            .iter()
            .find(|k| lower == **k || edit_distance(&lower, k) <= if k.len() < 6 { 1 } else { 2 })
        else {
            continue;
        };
        let message = format!("ignored: did you mean {meant}?");
        if names.iter().any(|n| n == meant) {
            ld.warnings
                .push(format!("{}: {message}", root.join(name).display()));
        } else {
            ld.errors.push(DataError::file(root.join(name), message));
        }
    }
}
