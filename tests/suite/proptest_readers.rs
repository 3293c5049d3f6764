//! Property tests of the readers (issue 25, "Fuzzing"): the run CSV and
//! rig.toml through the dataset loader, the synth recipe, and every import
//! format. Arbitrary bytes and structured mutations of valid files (tokens
//! inserted, bytes deleted, lines duplicated or cut) must never panic: every
//! input gets `Ok` or an `Err` whose message is not empty. A fixed number of
//! cases per property (CI runs them in seconds); failures are recorded in
//! tests/data/fuzz-corpus/proptest-regressions.txt and the corpus beside it
//! is replayed on every run.

use crate::common::root;
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence};
use springid::import::{Format, MapEntry, Options};
use std::path::Path;

/// Cases per property: a few hundred loads, about a second each property.
const CASES: u32 = 96;

fn config() -> Config {
    Config {
        cases: CASES,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "tests/data/fuzz-corpus/proptest-regressions.txt",
        ))),
        ..Config::default()
    }
}

const RIG: &str = "name = \"fuzz\"\n[rig]\nmass_kg = 1.815\nspring_mass_kg = 0.1445\nunstretched_length_m = 0.333\ngravity_m_s2 = 9.81\n[nominal]\nk_N_per_m = 172.8\npretension_N = 5.71\n";
const META: &str =
    "kind = \"free\"\nrole = \"estimate\"\n[initial]\nr_dot = 0.0\ntheta_dot = 0.0\n";
const TRACKER: &str = "mass A\nt\tx\ty\n0.000\t28.30\t-58.73\n0.033\t27.83\t-58.80\n0.067\t27.24\t-58.57\n0.100\t26.50\t-58.20\n0.133\t25.62\t-57.80\n";
const PHYPHOX: &str = "\"Time (s)\",\"Gyroscope x (rad/s)\",\"Gyroscope y (rad/s)\",\"Gyroscope z (rad/s)\"\n0.0,0.01,0.2,0.0\n0.01,0.02,0.19,0.0\n0.02,0.03,0.17,0.0\n0.03,0.04,0.14,0.0\n";
const VERNIER: &str = "Run 1: Time (s),Run 1: Angle (°)\n0,1.2\n0.02,1.1\n0.04,0.9\n0.06,0.6\n";
const PASCO: &str =
    "Time (s) Run #1,Angle (rad) Run #1\n0,0.02\n0.02,0.019\n0.04,0.017\n0.06,0.014\n";
const ARDUINO: &str = "garbage line\nmillis,a0,a1\n0,512,300\n10,515,301\n20,520,303\n30,524,305\n";
const CSV: &str = "time,stretch,angle\n0,0.07,0.02\n0.01,0.0701,0.0199\n0.02,0.0703,0.0197\n";

fn run_csv() -> String {
    let mut s = String::from("time_s,stretch_m,angle_rad\n");
    for i in 0..40 {
        let t = i as f64 * 0.01;
        s.push_str(&format!(
            "{t:.2},{:.6},{:.6}\n",
            0.07 + 0.01 * (9.76 * t).cos(),
            0.02 * (4.93 * t).cos()
        ));
    }
    s
}

fn recipe() -> String {
    std::fs::read_to_string(root().join("datasets/craig-2017/recipe.toml")).unwrap()
}

const TOKENS: [&str; 16] = [
    ",",
    "\n",
    "\"",
    "[",
    "]",
    "=",
    "nan",
    "-inf",
    "1e309",
    "1e-320",
    "\u{0}",
    "é",
    "0,5",
    ";",
    "\t",
    "99999999999999999999",
];

/// One structured edit of a text: at a position, insert a token, delete a
/// few bytes, duplicate the line there or cut the text there.
#[derive(Debug, Clone)]
enum Edit {
    Insert(prop::sample::Index, &'static str),
    Delete(prop::sample::Index, usize),
    DuplicateLine(prop::sample::Index),
    Truncate(prop::sample::Index),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (
            any::<prop::sample::Index>(),
            prop::sample::select(&TOKENS[..])
        )
            .prop_map(|(i, t)| Edit::Insert(i, t)),
        (any::<prop::sample::Index>(), 1usize..8).prop_map(|(i, n)| Edit::Delete(i, n)),
        any::<prop::sample::Index>().prop_map(Edit::DuplicateLine),
        any::<prop::sample::Index>().prop_map(Edit::Truncate),
    ]
}

fn apply(text: &str, edits: &[Edit]) -> Vec<u8> {
    let mut b = text.as_bytes().to_vec();
    for e in edits {
        let len = b.len().max(1);
        match e {
            Edit::Insert(i, t) => {
                let at = i.index(len).min(b.len());
                b.splice(at..at, t.bytes());
            }
            Edit::Delete(i, n) => {
                let at = i.index(len).min(b.len());
                let to = (at + n).min(b.len());
                b.drain(at..to);
            }
            Edit::DuplicateLine(i) => {
                let at = i.index(len).min(b.len());
                let start = b[..at]
                    .iter()
                    .rposition(|&c| c == b'\n')
                    .map_or(0, |p| p + 1);
                let end = b[at..]
                    .iter()
                    .position(|&c| c == b'\n')
                    .map_or(b.len(), |p| at + p + 1);
                let line = b[start..end].to_vec();
                b.splice(end..end, line);
            }
            Edit::Truncate(i) => b.truncate(i.index(len)),
        }
    }
    b
}

/// Bytes: a structured mutation of `valid`, or arbitrary bytes.
fn damaged(valid: String) -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        3 => prop::collection::vec(edit(), 1..6).prop_map(move |e| apply(&valid, &e)),
        1 => prop::collection::vec(any::<u8>(), 0..400),
    ]
}

/// A dataset folder with `rig` and one run `run`, loaded.
fn load_with(rig: &[u8], run: &[u8]) -> Result<(), String> {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("runs")).unwrap();
    std::fs::write(dir.path().join("rig.toml"), rig).unwrap();
    std::fs::write(dir.path().join("runs/free-1.csv"), run).unwrap();
    std::fs::write(dir.path().join("runs/free-1.toml"), META).unwrap();
    springid::data::load_dataset(dir.path())
        .map(|_| ())
        .map_err(|e| e.to_string())
}

fn import(format: Format, bytes: &[u8], name: &str) -> Result<(), String> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    let mut opts = Options::default();
    if format == Format::Csv {
        opts.map = ["t=time", "stretch=stretch", "angle=angle"]
            .iter()
            .map(|m| MapEntry::parse(m).unwrap())
            .collect();
    }
    springid::import::read(format, &path, &opts)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

/// An error must say something.
fn answered(r: Result<(), String>) -> Result<(), TestCaseError> {
    if let Err(message) = r {
        prop_assert!(!message.trim().is_empty(), "an error without a message");
    }
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn a_damaged_run_csv_never_panics(run in damaged(run_csv())) {
        answered(load_with(RIG.as_bytes(), &run))?;
    }

    #[test]
    fn a_damaged_rig_toml_never_panics(rig in damaged(RIG.to_string())) {
        answered(load_with(&rig, run_csv().as_bytes()))?;
    }

    #[test]
    fn a_damaged_recipe_never_panics(text in damaged(recipe())) {
        let text = String::from_utf8_lossy(&text);
        let r = springid::synth::parse_recipe(&text, Path::new("recipe.toml"));
        answered(r.map(|_| ()).map_err(|e| e.to_string()))?;
    }

    #[test]
    fn a_damaged_lab_export_never_panics(
        tracker in damaged(TRACKER.to_string()),
        phyphox in damaged(PHYPHOX.to_string()),
        vernier in damaged(VERNIER.to_string()),
        pasco in damaged(PASCO.to_string()),
        arduino in damaged(ARDUINO.to_string()),
        csv in damaged(CSV.to_string()),
    ) {
        answered(import(Format::Tracker, &tracker, "t.txt"))?;
        answered(import(Format::Phyphox, &phyphox, "p.csv"))?;
        answered(import(Format::Vernier, &vernier, "v.csv"))?;
        answered(import(Format::Pasco, &pasco, "p.csv"))?;
        answered(import(Format::Arduino, &arduino, "a.log"))?;
        answered(import(Format::Csv, &csv, "c.csv"))?;
    }
}

/// The kept corpus, replayed through the reader each file names.
#[test]
fn corpus_inputs_get_an_answer() {
    let dir = root().join("tests/data/fuzz-corpus");
    let mut seen = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let path = e.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let bytes = std::fs::read(&path).unwrap();
        let kind = name.split('-').next().unwrap_or("");
        let r = match kind {
            "rig" => load_with(&bytes, run_csv().as_bytes()),
            "run" => load_with(RIG.as_bytes(), &bytes),
            "recipe" => springid::synth::parse_recipe(&String::from_utf8_lossy(&bytes), &path)
                .map(|_| ())
                .map_err(|e| e.to_string()),
            other => match Format::ALL.iter().find(|f| f.as_str() == other) {
                Some(&f) => import(f, &bytes, &name),
                None => continue,
            },
        };
        if let Err(m) = r {
            assert!(!m.trim().is_empty(), "{name}: an error without a message");
        }
        seen += 1;
    }
    assert!(seen >= 8, "only {seen} corpus files");
}
