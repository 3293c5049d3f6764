//! Every command's `--json` output validates against its published schema
//! (`schema/<kind>.json`), and every estimate in it has the one shape
//! `{value, std_err, ci95, unit}`. One table holds a `--json` case for every
//! subcommand; a test fails when `springid --help` lists a command the table
//! lacks, so a new command cannot ship without its schema being checked.

use crate::common::{odd_estimates, root, springid, validate_document};
use serde_json::Value;
use std::path::Path;

fn assert_valid(doc: &Value, what: &str) {
    assert_eq!(doc["schema_version"], 1, "{what}: schema_version");
    let problems = validate_document(doc);
    assert!(problems.is_empty(), "{what}: {problems:#?}");
    let mut odd = vec![];
    odd_estimates(doc, "$", &mut odd);
    assert!(odd.is_empty(), "{what}: {odd:#?}");
}

fn ds(name: &str) -> String {
    root().join("datasets").join(name).display().to_string()
}

/// One `--json` invocation: the command, its arguments (`{tmp}` is a fresh
/// temporary folder, `{ds}` the craig-2017 dataset), the document kind it
/// prints, and the exit codes it may end with (1: written but not to be
/// trusted; the document must still validate).
struct Case {
    command: &'static str,
    args: &'static [&'static str],
    kind: &'static str,
    exits: &'static [i32],
}

const CASES: &[Case] = &[
    Case {
        command: "check",
        args: &["{ds}"],
        kind: "check",
        exits: &[0],
    },
    Case {
        command: "calibrate",
        args: &["{ds}", "--fits-dir", "{tmp}/f", "--reports-dir", "{tmp}/r"],
        kind: "calibration",
        exits: &[0],
    },
    Case {
        command: "calibrate-sensor",
        args: &["{ds}/sensor-angle.csv"],
        kind: "sensor-calibration",
        exits: &[0],
    },
    Case {
        command: "fit",
        args: &[
            "{ds}",
            "--model",
            "design",
            "--runs",
            "free-1",
            "--fits-dir",
            "{tmp}/f",
        ],
        kind: "fit",
        // The design model does not explain craig-2017 (a stiffening
        // spring, damping, friction): written, verdict in it, exit 1.
        exits: &[1],
    },
    Case {
        command: "decay",
        args: &["{ds}/runs/swing-decay", "--out", "{tmp}/d"],
        kind: "decay",
        exits: &[0],
    },
    Case {
        command: "linearize",
        args: &["--rig", "{ds}/rig.toml"],
        kind: "linearization",
        exits: &[0],
    },
    Case {
        command: "simulate",
        args: &[
            "--rig",
            "{ds}/rig.toml",
            "--model",
            "design",
            "--duration",
            "1",
        ],
        kind: "simulation",
        exits: &[0],
    },
    Case {
        command: "nist-linear",
        args: &[],
        kind: "nist-linear",
        exits: &[0],
    },
    Case {
        command: "nist-nonlinear",
        args: &[],
        kind: "nist-nonlinear",
        exits: &[0],
    },
    Case {
        command: "bench",
        args: &["--repeats", "1", "--fit-repeats", "1", "--bootstrap", "0"],
        kind: "bench",
        exits: &[0],
    },
    Case {
        command: "synth",
        args: &["{ds}/recipe.toml", "--out", "{tmp}/s"],
        kind: "synthesis",
        exits: &[0],
    },
    Case {
        command: "resonance",
        args: &[
            "--rig",
            "{ds}/rig.toml",
            "--amplitudes",
            "0.01,0.02",
            "--duration",
            "10",
            "--out",
            "{tmp}/res",
        ],
        kind: "resonance",
        exits: &[0],
    },
    Case {
        command: "plan",
        args: &[
            "{ds}",
            "--grid",
            "2",
            "--refine",
            "0",
            "--top",
            "1",
            "--out",
            "{tmp}/plans",
        ],
        kind: "plan",
        exits: &[0],
    },
    Case {
        command: "verdict-check",
        // A realisation takes about half a minute a core: past the default budget.
        args: &["{ds}/recipe.toml", "--n", "1", "--time-budget", "600"],
        kind: "verdict-check",
        exits: &[0],
    },
    Case {
        command: "verdict-check",
        args: &["{ds}/recipe.toml", "--n", "1", "--profiles"],
        kind: "profile-coverage",
        exits: &[0],
    },
    Case {
        command: "import",
        args: &[
            "csv",
            "{ds}/runs/free-1.csv",
            "--into",
            "{tmp}/imported",
            "--run",
            "r1",
            "--map",
            "t=time_s,stretch=stretch_m,angle=angle_rad",
        ],
        kind: "import",
        exits: &[0],
    },
    Case {
        command: "investigate",
        args: &["{ds}", "--fits-dir", "{tmp}/f", "--reports-dir", "{tmp}/r"],
        kind: "investigation",
        exits: &[0, 1],
    },
];

/// Run a case (with `--json` and `--quiet` added) and return its document.
fn run_case(case: &Case) -> Value {
    let tmp = tempfile::tempdir().unwrap();
    let d = ds("craig-2017");
    let t = tmp.path().display().to_string();
    let mut args: Vec<String> = vec![case.command.to_string()];
    args.extend(
        case.args
            .iter()
            .map(|a| a.replace("{ds}", &d).replace("{tmp}", &t)),
    );
    args.push("--json".into());
    args.push("--quiet".into());
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = springid(tmp.path(), &refs);
    let code = out.status.code().expect("exited");
    assert!(
        case.exits.contains(&code),
        "{args:?}: exit {code}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{args:?}: stdout is not one JSON document: {e}"));
    assert_eq!(doc["kind"], case.kind, "{args:?}");
    assert_valid(&doc, case.command);
    doc
}

fn case(command: &str) -> &'static Case {
    CASES
        .iter()
        .find(|c| c.command == command)
        .unwrap_or_else(|| panic!("no --json case for {command}"))
}

/// The subcommands `springid --help` lists.
fn listed_commands() -> Vec<String> {
    let out = springid(&root(), &["--help"]);
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let commands = text
        .split("Commands:")
        .nth(1)
        .expect("a Commands: section")
        .split("Options:")
        .next()
        .unwrap();
    commands
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_string)
        .collect()
}

#[test]
fn every_listed_command_has_a_json_case() {
    let listed = listed_commands();
    assert!(listed.len() >= 15, "{listed:?}");
    let missing: Vec<&String> = listed
        .iter()
        .filter(|c| !CASES.iter().any(|k| k.command == c.as_str()))
        .collect();
    assert!(
        missing.is_empty(),
        "commands without a --json case in tests/suite/cli_json.rs: {missing:?}"
    );
    // And every published kind is printed by some case (no orphan schema).
    for entry in std::fs::read_dir(root().join("schema")).unwrap() {
        let stem = entry
            .unwrap()
            .path()
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let printed = CASES.iter().any(|c| c.kind == stem);
        assert!(printed, "schema/{stem}.json: no case");
    }
}

#[test]
fn data_commands_json_validate() {
    let doc = run_case(case("check"));
    assert!(doc["rig"]["mass_kg"].is_number(), "rig is an object");
    let doc = run_case(case("calibrate"));
    assert_eq!(doc["estimates"]["k"]["unit"], "N/m");
    assert_eq!(doc["estimates"]["Ft"]["unit"], "N");
    let doc = run_case(case("calibrate-sensor"));
    assert_eq!(doc["coefficients"]["gain"]["unit"], "deg/V");
    let doc = run_case(case("fit"));
    assert_eq!(doc["parameters"]["k"]["unit"], "N/m");
    assert!(doc["parameters"]["Ft"]["ci95"].is_array());
    run_case(case("decay"));
}

#[test]
fn model_and_tool_commands_json_validate() {
    run_case(case("linearize"));
    let doc = run_case(case("simulate"));
    assert_eq!(doc["series"]["time_s"].as_array().unwrap().len(), 101);
    run_case(case("nist-linear"));
    run_case(case("nist-nonlinear"));
    let doc = run_case(case("bench"));
    assert!(doc["fit"][0]["median_ms"].as_f64().unwrap() > 0.0);
    run_case(case("synth"));
}

#[test]
fn import_json_validates() {
    let doc = run_case(case("import"));
    assert_eq!(doc["run"], "r1");
}

#[test]
fn design_and_resonance_commands_json_validate() {
    let doc = run_case(case("resonance"));
    assert_eq!(doc["runs"].as_array().unwrap().len(), 2);
    assert_eq!(doc["mu_star_kg"]["unit"], "kg");
    let doc = run_case(case("plan"));
    assert_eq!(doc["proposals"].as_array().unwrap().len(), 1);
}

#[test]
fn resonance_of_a_fitted_dataset_validates() {
    // Dataset mode reads the committed fit of the chosen model.
    let tmp = tempfile::tempdir().unwrap();
    let fits = tmp.path().join("fits/craig-2017");
    std::fs::create_dir_all(&fits).unwrap();
    let inv: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("fits/craig-2017/investigation.json")).unwrap(),
    )
    .unwrap();
    let chosen = inv["chosen"].as_str().expect("a chosen model");
    for f in ["investigation.json".to_string(), format!("{chosen}.json")] {
        std::fs::copy(root().join("fits/craig-2017").join(&f), fits.join(&f)).unwrap();
    }
    let fits_dir = tmp.path().join("fits").display().to_string();
    let reports = tmp.path().join("reports").display().to_string();
    let d = ds("craig-2017");
    let out = springid(
        tmp.path(),
        &[
            "resonance",
            &d,
            "--fits-dir",
            &fits_dir,
            "--reports-dir",
            &reports,
            "--no-figures",
            "--json",
            "--quiet",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_valid(&doc, "resonance <dataset>");
    // What it wrote is the document it printed.
    let written: Value =
        serde_json::from_str(&std::fs::read_to_string(fits.join("resonance.json")).unwrap())
            .unwrap();
    assert_eq!(written, doc);
}

#[test]
fn verdict_check_json_validates() {
    let doc = run_case(case("verdict-check"));
    assert_eq!(doc["n"], 1);
}

#[test]
fn verdict_check_profiles_json_validates() {
    let case = CASES.iter().find(|c| c.kind == "profile-coverage").unwrap();
    let doc = run_case(case);
    assert_eq!(doc["n"], 1);
}

#[test]
fn investigate_json_validates() {
    let doc = run_case(case("investigate"));
    assert!(doc["steps"].as_array().is_some_and(|s| !s.is_empty()));
}

#[test]
fn committed_outputs_validate() {
    // tests/suite/investigate_craig.rs checks these are what `investigate`
    // writes; every document kind has a published schema, none is skipped.
    let mut seen = 0;
    for dir in ["fits/craig-2017", "fits/video-rig", "fits/hook-rig"] {
        let dir = root().join(dir);
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            // Dot files are the all-or-none writer's manifests, not documents.
            let hidden = path
                .file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with('.'));
            if path.extension().is_some_and(|e| e == "json") && !hidden {
                let doc: Value =
                    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
                assert_valid(&doc, &path.display().to_string());
                seen += 1;
            }
        }
    }
    assert!(seen >= 6, "only {seen} committed documents");
}

#[test]
fn schemas_are_plain_files_a_reader_can_use() {
    // Each published schema names its kind and is self-contained ($refs local).
    for entry in std::fs::read_dir(root().join("schema")).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        let v: Value = serde_json::from_str(&text).unwrap();
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        assert_eq!(v["properties"]["kind"]["const"], stem.as_str());
        assert!(
            !text.contains("\"$ref\": \"http"),
            "{}: remote $ref",
            Path::new(&path).display()
        );
    }
}
