//! Exit codes through the binary, for every command, in one table: 0 done,
//! 1 no trustworthy result (did not converge, not identifiable, a fit whose
//! model does not explain the data), 2 bad input
//! or usage; a refusal to replace results is decided before any work; and a
//! closed stdout (`springid check ... | head`) ends a command quietly.
//!
//! The table's `{ds}` is datasets/craig-2017, `{tmp}` a fresh folder for the
//! outputs, `{silent}` a dataset whose one run shows no motion above the noise,
//! `{huge}` the shipped recipe with a first run of 1e9 s.
//! `{nomass}` one whose rig.toml lacks `[rig] mass_kg`.
//! `investigate` and `verdict-check` exiting 0 on the shipped dataset are in
//! tests/suite/cli_json.rs (they take tens of seconds); here they are refused.

use crate::common::{root, springid};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

/// (command line, expected exit code, a word the message must contain).
#[rustfmt::skip]
const TABLE: &[(&[&str], i32, &str)] = &[
    // 0: done.
    (&["check", "{ds}"], 0, ""),
    (&["calibrate", "{ds}", "--fits-dir", "{tmp}/f", "--reports-dir", "{tmp}/r"], 0, ""),
    (&["calibrate-sensor", "{ds}/sensor-stretch.csv"], 0, ""),
    (&["decay", "{ds}/runs/bounce-decay", "--out", "{tmp}/d", "--no-refine"], 0, ""),
    (&["fit", "{ds}", "--model", "truth+spring-cubic", "--latency", "stretch_m", "--robust", "huber", "--runs", "free-1", "--no-profile", "--fits-dir", "{tmp}/f"], 0, "ADEQUATE"),
    // A missing rig constant is a note in `check`: calibrate and decay do without it.
    (&["check", "{nomass}"], 0, "[rig] mass_kg"),
    (&["linearize", "--rig", "{ds}/rig.toml"], 0, ""),
    (&["simulate", "--rig", "{ds}/rig.toml", "--model", "design", "--duration", "2", "--out", "{tmp}/sim.csv"], 0, ""),
    (&["synth", "{ds}/recipe.toml", "--out", "{tmp}/s"], 0, ""),
    (&["nist-linear"], 0, ""),
    (&["nist-nonlinear"], 0, ""),
    (&["bench", "--repeats", "1", "--fit-repeats", "1", "--bootstrap", "0"], 0, ""),
    (&["resonance", "--rig", "{ds}/rig.toml", "--amplitudes", "0.02", "--duration", "5"], 0, ""),
    (&["plan", "{ds}", "--grid", "2", "--refine", "0", "--top", "1", "--out", "{tmp}/p"], 0, ""),
    (&["import", "csv", "{ds}/runs/free-1.csv", "--into", "{tmp}/imported", "--run", "r1", "--map", "t=time_s,stretch=stretch_m,angle=angle_rad"], 0, ""),
    // 1: finished, but without a result to trust.
    (&["fit", "{ds}", "--model", "design", "--runs", "free-1", "--max-iter", "1", "--no-profile", "--fits-dir", "{tmp}/f"], 1, "converge"),
    (&["fit", "{silent}", "--model", "design", "--fits-dir", "{tmp}/f"], 1, "not identifiable"),
    (&["fit", "{ds}", "--runs", "free-1", "--max-iter", "1", "--bootstrap", "50", "--fits-dir", "{tmp}/f"], 1, "no bootstrap: the fit did not converge"),
    (&["fit", "{ds}", "--model", "design", "--runs", "free-1", "--no-profile", "--fits-dir", "{tmp}/f"], 1, "does not explain the data"),
    // 2: bad input.
    (&["check", "/no/such/dataset"], 2, "/no/such"),
    (&["calibrate", "/no/such/dataset"], 2, "/no/such"),
    (&["calibrate-sensor", "/no/such/table.csv"], 2, "/no/such"),
    (&["decay", "/no/such/run.csv"], 2, "/no/such"),
    (&["fit", "/no/such/dataset"], 2, "/no/such"),
    (&["fit", "{ds}", "--model", "design+wings"], 2, "wings"),
    (&["fit", "{ds}", "--max-iter", "0"], 2, "--max-iter"),
    (&["fit", "{ds}", "--runs", "free1", "--fits-dir", "{tmp}/f"], 2, "it has bounce-decay, free-1, free-2, free-3, swing-decay"),
    (&["fit", "{nomass}", "--fits-dir", "{tmp}/f"], 2, "nomass/rig.toml: [rig] mass_kg"),
    (&["investigate", "{nomass}", "--fits-dir", "{tmp}/f", "--reports-dir", "{tmp}/r"], 2, "nomass/rig.toml: [rig] mass_kg"),
    (&["plan", "{nomass}", "--out", "{tmp}/p"], 2, "nomass/rig.toml: [rig] mass_kg"),
    (&["plan", "{ds}", "--runs", "free3", "--out", "{tmp}/p"], 2, "it has bounce-decay, free-1, free-2, free-3, swing-decay"),
    (&["resonance", "{ds}", "--model", "truth", "--fits-dir", "{tmp}/f"], 2, "run `springid fit"),
    (&["investigate", "/no/such/dataset"], 2, "/no/such"),
    // craig-2017's data project the investigation to tens of seconds.
    (&["investigate", "{ds}", "--time-budget", "1", "--fits-dir", "{tmp}/f", "--reports-dir", "{tmp}/r"], 2, "give --time-budget"),
    (&["investigate", "{ds}", "--thresholds", "/no/such/t.toml"], 2, "/no/such"),
    // An unknown validation run: told before any work, with the runs there are.
    (&["investigate", "{ds}", "--validate", "free9", "--fits-dir", "{tmp}/f", "--reports-dir", "{tmp}/r"], 2, "no run 'free9' to validate on (the dataset has bounce-decay, free-1, free-2, free-3, swing-decay)"),
    (&["linearize", "--rig", "/no/such/rig.toml"], 2, "/no/such"),
    (&["linearize", "--rig", "{ds}/rig.toml", "--set", "zeta=1"], 2, "zeta"),
    (&["simulate", "--rig", "/no/such/rig.toml"], 2, "/no/such"),
    (&["simulate", "--rig", "{ds}/rig.toml", "--model", "design", "--duration=-1"], 2, "--duration"),
    (&["synth", "/no/such/recipe.toml", "--out", "{tmp}/s"], 2, "/no/such"),
    (&["nist-linear", "--dir", "/no/such/folder"], 2, "/no/such"),
    (&["nist-nonlinear", "--dir", "/no/such/folder"], 2, "/no/such"),
    (&["bench", "--repeats", "0"], 2, "--repeats"),
    (&["bench", "--fit-repeats", "0"], 2, "--fit-repeats"),
    (&["resonance"], 2, "--rig"),
    (&["resonance", "--rig", "/no/such/rig.toml"], 2, "/no/such"),
    (&["resonance", "--rig", "{ds}/rig.toml", "--amplitudes=-0.01"], 2, "amplitude"),
    (&["plan", "/no/such/dataset"], 2, "/no/such"),
    (&["plan", "{ds}", "--criterion", "z"], 2, "--criterion"),
    (&["verdict-check", "/no/such/recipe.toml"], 2, "/no/such"),
    (&["import", "csv", "/no/such/export.csv", "--into", "{tmp}/imported", "--run", "r1"], 2, "/no/such"),
    (&["import", "spreadsheet", "{ds}/runs/free-1.csv", "--into", "{tmp}/imported", "--run", "r1"], 2, "spreadsheet"),
    (&["import", "csv", "{ds}/runs/free-1.csv", "--into", "{tmp}/imported", "--run", "r0", "--map", "t=time_s,stretch=stretch_m,angle=angle_rad", "--scale", "stretch=0"], 2, "factor of zero"),
    (&["verdict-check", "{ds}/recipe.toml", "--n", "0"], 2, "--n"),
    // 2: every size bounded before work starts (issue 25): the message names
    // the option and its range.
    (&["plan", "{ds}", "--durations", "1e9"], 2, "--durations 1000000000: out of range; allowed 0.1 to 3600 s"),
    (&["plan", "{ds}", "--grid", "1000000"], 2, "--grid 1000000: out of range; allowed 1 to 50"),
    (&["plan", "{ds}", "--verify", "1000000000"], 2, "--verify 1000000000: out of range; allowed 0 to 1000"),
    (&["plan", "{ds}", "--rates=-100"], 2, "--rates -100: out of range"),
    (&["plan", "{ds}", "--grid", "50", "--velocity", "--out", "{tmp}/p"], 2, "use fewer --grid levels"),
    (&["verdict-check", "{ds}/recipe.toml", "--n", "1000000000000"], 2, "--n 1000000000000: out of range; allowed 1 to 1000"),
    (&["fit", "{ds}", "--bootstrap", "10000"], 2, "--bootstrap 10000: out of range; allowed 0 to 1000"),
    (&["synth", "{huge}", "--out", "{tmp}/s"], 2, "duration_s"),
    (&["resonance", "--rig", "{ds}/rig.toml", "--amplitudes", "1e6"], 2, "--amplitudes 1000000: out of range"),
    (&["simulate", "--rig", "{ds}/rig.toml", "--rate", "-100"], 2, "--rate -100"),
    (&["fit", "{ds}", "--runs", "free-1,free-1"], 2, "run 'free-1' given twice"),
    (&["fit", "{ds}", "--free", "k", "--fix", "k=170"], 2, "either fitted or held"),
    (&["plan", "{ds}", "--free", "k,Ft", "--fix", "k=170"], 2, "either fitted or held"),
    // 2: usage.
    (&[], 2, "Usage"),
    (&["nosuch"], 2, "nosuch"),
    (&["fit"], 2, "Usage"),
    (&["check"], 2, "Usage"),
    (&["decay", "--channel", "sideways", "x.csv"], 2, "sideways"),
];

/// A dataset whose rig.toml lacks `[rig] mass_kg`, with one free run.
fn no_mass_dataset(dir: &Path) {
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    let craig = root().join("datasets/craig-2017");
    let rig = std::fs::read_to_string(craig.join("rig.toml")).unwrap();
    let rig: String = rig
        .lines()
        .filter(|l| !l.starts_with("mass_kg"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(dir.join("rig.toml"), rig).unwrap();
    for f in ["runs/free-1.csv", "runs/free-1.toml"] {
        std::fs::copy(craig.join(f), dir.join(f)).unwrap();
    }
}

/// A dataset whose one run is noise about the equilibrium: no parameter can
/// be identified from it.
fn silent_dataset(dir: &Path) {
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    std::fs::copy(
        root().join("datasets/craig-2017/rig.toml"),
        dir.join("rig.toml"),
    )
    .unwrap();
    let mut csv = String::from("time_s,stretch_m,angle_rad\n");
    // A deterministic +-1 noise pattern (no rand needed) at the sensors' levels.
    for i in 0..3001u64 {
        let h = i.wrapping_mul(2654435761) % 1000;
        let e = h as f64 / 500.0 - 1.0;
        csv.push_str(&format!(
            "{:.4},{:.6},{:.6}\n",
            i as f64 * 0.01,
            0.0696 + 3e-4 * e,
            2e-3 * -e
        ));
    }
    std::fs::write(dir.join("runs/quiet.csv"), csv).unwrap();
}

fn expand(args: &[&str], tmp: &Path) -> Vec<String> {
    let ds = root().join("datasets/craig-2017").display().to_string();
    let t = tmp.display().to_string();
    let silent = tmp.join("silent").display().to_string();
    let huge = tmp.join("huge.toml").display().to_string();
    let nomass = tmp.join("nomass").display().to_string();
    args.iter()
        .map(|a| {
            a.replace("{ds}", &ds)
                .replace("{tmp}", &t)
                .replace("{silent}", &silent)
                .replace("{huge}", &huge)
                .replace("{nomass}", &nomass)
        })
        .collect()
}

fn run_row(args: &[&str]) -> (i32, String) {
    let tmp = tempfile::tempdir().unwrap();
    if args.iter().any(|a| a.contains("{silent}")) {
        silent_dataset(&tmp.path().join("silent"));
    }
    if args.iter().any(|a| a.contains("{huge}")) {
        let recipe =
            std::fs::read_to_string(root().join("datasets/craig-2017/recipe.toml")).unwrap();
        let huge = recipe.replacen("duration_s = 60.0", "duration_s = 1e9", 1);
        assert_ne!(huge, recipe);
        std::fs::write(tmp.path().join("huge.toml"), huge).unwrap();
    }
    if args.iter().any(|a| a.contains("{nomass}")) {
        no_mass_dataset(&tmp.path().join("nomass"));
    }
    let argv = expand(args, tmp.path());
    let refs: Vec<&str> = argv.iter().map(String::as_str).collect();
    let out = springid(tmp.path(), &refs);
    let text =
        String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout);
    (out.status.code().expect("exited, not killed"), text)
}

fn check_rows(rows: &[(&[&str], i32, &str)]) {
    let mut wrong = vec![];
    for (args, want, word) in rows {
        let (got, text) = run_row(args);
        if got != *want || !text.contains(word) {
            wrong.push(format!(
                "{args:?}: exit {got} (want {want}, message with '{word}'):\n{text}"
            ));
        }
        assert!(!text.contains("panicked"), "{args:?} panicked:\n{text}");
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n---\n"));
}

#[test]
fn exit_codes_done() {
    check_rows(
        &TABLE
            .iter()
            .filter(|r| r.1 == 0)
            .copied()
            .collect::<Vec<_>>(),
    );
}

#[test]
fn exit_codes_untrustworthy() {
    check_rows(
        &TABLE
            .iter()
            .filter(|r| r.1 == 1)
            .copied()
            .collect::<Vec<_>>(),
    );
}

#[test]
fn exit_codes_bad_input_and_usage() {
    check_rows(
        &TABLE
            .iter()
            .filter(|r| r.1 == 2)
            .copied()
            .collect::<Vec<_>>(),
    );
}

#[test]
fn every_command_is_in_the_table_with_exit_0_and_2() {
    let out = springid(&root(), &["--help"]);
    let help = String::from_utf8_lossy(&out.stdout).into_owned();
    let listed: Vec<&str> = help
        .split("Commands:")
        .nth(1)
        .unwrap()
        .split("Options:")
        .next()
        .unwrap()
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .collect();
    assert!(listed.len() >= 15, "{listed:?}");
    // Exit 0 of these two is asserted in cli_json (a case there allows only 0, or 0 and 1).
    let slow = ["investigate", "verdict-check"];
    for cmd in listed {
        for code in [0, 2] {
            let present = TABLE
                .iter()
                .any(|(a, c, _)| a.first() == Some(&cmd) && *c == code);
            assert!(
                present || (code == 0 && slow.contains(&cmd)),
                "{cmd}: no exit-{code} row in the table"
            );
        }
    }
}

#[test]
fn bench_refuses_zero_repeats_before_any_work() {
    let tmp = tempfile::tempdir().unwrap();
    let out = springid(tmp.path(), &["bench", "--repeats", "0"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    // No benchmark started: its first progress step never printed.
    assert!(!err.contains("simulation:"), "{err}");
}

/// Run with stdout a pipe whose reading end is already closed: every write
/// fails with EPIPE (as under `| head` once head has exited).
fn with_closed_stdout(args: &[String], cwd: &Path) -> (Option<i32>, String) {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = Command::new(env!("CARGO_BIN_EXE_springid"))
        .args(args)
        .current_dir(cwd)
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_closed_stdout_ends_every_command_quietly() {
    let rows: &[&[&str]] = &[
        &["--help"],
        &["check", "{ds}"],
        &["check", "{ds}", "--json"],
        &["calibrate-sensor", "{ds}/sensor-angle.csv"],
        &[
            "calibrate",
            "{ds}",
            "--fits-dir",
            "{tmp}/f",
            "--reports-dir",
            "{tmp}/r",
        ],
        &[
            "decay",
            "{ds}/runs/swing-decay",
            "--out",
            "{tmp}/d",
            "--no-refine",
        ],
        &["linearize", "--rig", "{ds}/rig.toml"],
        &["simulate", "--rig", "{ds}/rig.toml", "--model", "design"],
        &["nist-linear"],
        &["nist-nonlinear", "--json"],
        &[
            "resonance",
            "--rig",
            "{ds}/rig.toml",
            "--amplitudes",
            "0.02",
            "--duration",
            "5",
        ],
        &["synth", "{ds}/recipe.toml", "--out", "{tmp}/s"],
    ];
    for args in rows {
        let tmp = tempfile::tempdir().unwrap();
        let argv = expand(args, tmp.path());
        let (code, err) = with_closed_stdout(&argv, tmp.path());
        assert_eq!(code, Some(0), "{argv:?}: {err}");
        assert!(
            !err.contains("panicked") && !err.contains("Broken pipe"),
            "{argv:?}: {err}"
        );
    }
}

#[test]
fn nist_commands_run_from_any_folder() {
    // The StRD data are inside the binary: a temporary working directory works.
    for cmd in ["nist-linear", "nist-nonlinear"] {
        let (c, err) = run_row(&[cmd]);
        assert_eq!(c, 0, "{cmd}: {err}");
    }
}

#[test]
fn progress_is_timestamped_on_a_pipe_and_silenced_by_quiet() {
    let tmp = tempfile::tempdir().unwrap();
    let argv = expand(
        &[
            "decay",
            "{ds}/runs/swing-decay",
            "--out",
            "{tmp}/d",
            "--no-refine",
        ],
        tmp.path(),
    );
    let refs: Vec<&str> = argv.iter().map(String::as_str).collect();
    let out = springid(tmp.path(), &refs);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let step = err
        .lines()
        .find(|l| l.contains("decay analysis of swing-decay"))
        .unwrap_or_else(|| panic!("no progress step line: {err}"));
    // "[    0.1 s] ...": the elapsed time in seconds, then the step.
    let stamp = step
        .strip_prefix('[')
        .and_then(|s| s.split_once(" s]"))
        .map(|(t, _)| t.trim().parse::<f64>());
    assert!(matches!(stamp, Some(Ok(t)) if t >= 0.0), "{step}");

    let mut quiet = refs.clone();
    quiet.push("--quiet");
    quiet.push("--force");
    let out = springid(tmp.path(), &quiet);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains(" s] "), "--quiet still shows progress: {err}");
}

/// Mark an earlier result as made from something else.
fn tamper(path: &std::path::Path) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["made_from"] = "another input".into();
    std::fs::write(path, serde_json::to_string_pretty(&v).unwrap()).unwrap();
}

#[test]
fn refusal_to_replace_is_decided_before_any_work() {
    let ds = root().join("datasets/craig-2017").display().to_string();
    let tmp = tempfile::tempdir().unwrap();
    let fits = tmp.path().join("fits");
    let f = fits.display().to_string();
    let args = [
        "fit",
        &ds,
        "--model",
        "design",
        "--runs",
        "free-1",
        "--fits-dir",
        &f,
    ];
    // The design model does not explain craig-2017: written, exit 1.
    let out = springid(tmp.path(), &args);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let written: Vec<_> = std::fs::read_dir(fits.join("craig-2017"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(written.len(), 1);
    let path = &written[0];
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    assert!(name.starts_with("fit-design-"), "{name}");

    // Same inputs and options: runs and leaves the same bytes (the same exit 1).
    let before = std::fs::read(path).unwrap();
    let out = springid(tmp.path(), &args);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(std::fs::read(path).unwrap(), before);

    // Made from something else: refused at once, nothing computed, file kept.
    tamper(path);
    let tampered = std::fs::read(path).unwrap();
    let start = Instant::now();
    let out = springid(tmp.path(), &args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("nothing was computed"), "{err}");
    assert_eq!(std::fs::read(path).unwrap(), tampered);
    eprintln!("refusal after {:?}", start.elapsed());

    // investigate: same rule on its investigation.json.
    let inv = fits.join("craig-2017/investigation.json");
    std::fs::write(&inv, "{\"made_from\": \"another input\"}").unwrap();
    let reports = tmp.path().join("reports").display().to_string();
    let out = springid(
        tmp.path(),
        &[
            "investigate",
            &ds,
            "--fits-dir",
            &f,
            "--reports-dir",
            &reports,
        ],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("nothing was computed"), "{err}");
    // Nothing was computed: no fit step was reported.
    assert!(!err.contains("] fit "), "{err}");
    // A fit made by `fit` with other options does not block investigate:
    // its name (fit-<model>-<options>) is not one investigate writes.
    assert!(!err.contains(&name), "{err}");
}
