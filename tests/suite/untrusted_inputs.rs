//! Issue 25, through the binary: a prior the data contradict is reported with
//! its tension in standard errors (and the fit is not trusted, exit 1); a
//! channel read off a grid gets the grid's rounding as its noise floor;
//! `simulate` refuses a run where the spring would go slack or the bob rise
//! above the pivot unless asked.

use crate::common::{root, springid, stderr_bad_input};
use serde_json::Value;
use std::path::Path;

/// datasets/craig-2017 with only free-1 in `dir`.
fn craig_free1(dir: &Path) {
    let craig = root().join("datasets/craig-2017");
    std::fs::create_dir_all(dir.join("runs")).unwrap();
    for f in [
        "rig.toml",
        "pull-test.csv",
        "sensor-angle.csv",
        "sensor-stretch.csv",
        "runs/free-1.csv",
        "runs/free-1.toml",
    ] {
        std::fs::copy(craig.join(f), dir.join(f)).unwrap();
    }
}

/// `fit ds --runs free-1 --no-profile --robust huber --json` (free-1 has
/// drop-outs) with `extra`, its exit code and document.
fn fit_json(dir: &Path, out: &str, extra: &[&str]) -> (i32, Value, String) {
    let mut args = vec![
        "fit",
        "ds",
        "--runs",
        "free-1",
        "--no-profile",
        "--robust",
        "huber",
        "--json",
        "--fits-dir",
        out,
    ];
    args.extend_from_slice(extra);
    let o = springid(dir, &args);
    let text = String::from_utf8_lossy(&o.stdout);
    let doc: Value = serde_json::from_str(&text).unwrap_or_else(|e| {
        panic!(
            "{args:?}: no JSON ({e}); stderr: {}",
            String::from_utf8_lossy(&o.stderr)
        )
    });
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    (o.status.code().unwrap_or(-1), doc, stderr)
}

fn k_of(doc: &Value) -> (f64, f64) {
    let k = &doc["parameters"]["k"];
    (k["value"].as_f64().unwrap(), k["std_err"].as_f64().unwrap())
}

/// The tension's closed form against an independent route: the fit without
/// the prior gives k_data +- se_data; a prior of k_data + 2 se_data +- se_data
/// must then be seen, from the fit with it alone, 2/sqrt(2) standard errors
/// off, with the data alone at k_data. A prior of 100 +- 0.01 N/m against data
/// that say about 175 conflicts: exit 1 for that reason, said in the JSON,
/// the warnings and the printed table. (The truth model does not explain
/// free-1 to the adequacy rules, so the plain fit exits 1 already; the prior
/// adds no distrust of its own unless it conflicts.)
#[test]
fn a_prior_is_weighed_against_the_data_in_standard_errors() {
    let tmp = tempfile::tempdir().unwrap();
    craig_free1(&tmp.path().join("ds"));
    let (plain_code, plain, _) = fit_json(tmp.path(), "f0", &[]);
    assert!(plain.get("prior_tension").is_none());
    let (k_data, se_data) = k_of(&plain);

    let prior = format!("k={}+-{}", k_data + 2.0 * se_data, se_data);
    let (code, doc, err) = fit_json(tmp.path(), "f1", &["--prior", &prior]);
    assert_eq!(code, plain_code, "a prior 1.4 SE off is no conflict: {err}");
    assert!(!err.contains("conflicts"), "{err}");
    let t = &doc["prior_tension"][0];
    assert_eq!(t["parameter"], "k");
    let tension = t["tension"].as_f64().unwrap();
    assert!(
        (tension - 2f64.sqrt()).abs() < 0.05 * 2f64.sqrt(),
        "tension {tension}, expected sqrt(2)"
    );
    let alone = t["data_alone"].as_f64().unwrap();
    assert!(
        (alone - k_data).abs() < 0.05 * se_data,
        "data alone {alone} against the fit without the prior {k_data} +- {se_data}"
    );
    let alone_se = t["data_alone_std_err"].as_f64().unwrap();
    assert!(
        (alone_se / se_data - 1.0).abs() < 0.05,
        "{alone_se} vs {se_data}"
    );
    assert_eq!(t["conflicts"], false);

    let (code, doc, err) = fit_json(tmp.path(), "f2", &["--prior", "k=100+-0.01"]);
    assert_eq!(code, 1, "a conflicting prior is not trusted");
    assert!(
        err.contains("the prior on k conflicts with the data"),
        "{err}"
    );
    let t = &doc["prior_tension"][0];
    assert_eq!(t["conflicts"], true, "{t}");
    assert!(t["tension"].as_f64().unwrap() > 3.0, "{t}");
    let warned = doc["warnings"].as_array().unwrap().iter().any(|w| {
        w.as_str()
            .unwrap()
            .contains("conflicts with the data: tension")
    });
    assert!(warned, "{}", doc["warnings"]);
    // The printed table says it too.
    let o = springid(
        tmp.path(),
        &[
            "fit",
            "ds",
            "--runs",
            "free-1",
            "--no-profile",
            "--robust",
            "huber",
            "--fits-dir",
            "f3",
            "--prior",
            "k=100+-0.01",
        ],
    );
    assert_eq!(o.status.code(), Some(1));
    let said = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(said.contains("standard errors"), "{said}");
}

/// Stretch read to the centimetre: check says the grid, and the fit weights
/// the channel by the rounding, step/sqrt(12), not by the near-zero scatter of
/// its third differences.
#[test]
fn a_channel_on_a_grid_gets_the_grid_rounding_as_its_noise_floor() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("ds");
    craig_free1(&ds);
    let path = ds.join("runs/free-1.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let rounded: String = text
        .lines()
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            match cells[1].parse::<f64>() {
                Ok(s) if l.starts_with(|c: char| c.is_ascii_digit()) => {
                    format!("{},{:.2},{}\n", cells[0], s, cells[2])
                }
                _ => format!("{l}\n"),
            }
        })
        .collect();
    std::fs::write(&path, rounded).unwrap();
    let o = springid(tmp.path(), &["check", "ds"]);
    let said = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(said.contains("sits on a grid of 0.0100 m"), "{said}");
    let (_, doc, _) = fit_json(tmp.path(), "f", &[]);
    let q = &doc["quantised"][0];
    assert_eq!(q["channel"], "stretch_m", "{doc}");
    assert!((q["step"].as_f64().unwrap() - 0.01).abs() < 1e-9, "{q}");
    let floor = 0.01 / 12f64.sqrt();
    let used = doc["noise_per_run"]["free-1"]["stretch_m"]
        .as_f64()
        .unwrap();
    assert!((used / floor - 1.0).abs() < 1e-9, "{used} vs {floor}");
    // The unrounded angle keeps its own floor (no grid at its printed digits
    // reaches its noise).
    assert_eq!(doc["quantised"].as_array().unwrap().len(), 1);
}

/// `simulate` stops where the rig cannot follow: from theta = pi the bob
/// starts above the pivot, from r = 1000 m the spring goes slack on its way
/// back; nothing is written unless --allow-unphysical is given.
#[test]
fn simulate_refuses_a_slack_spring_or_a_bob_above_the_pivot() {
    let tmp = tempfile::tempdir().unwrap();
    craig_free1(&tmp.path().join("ds"));
    let sim = |initial: &str, out: &str, extra: &[&str]| {
        let mut args = vec![
            "simulate",
            "--rig",
            "ds/rig.toml",
            "--model",
            "design",
            "--duration",
            "5",
            "--initial",
            initial,
            "--out",
            out,
        ];
        args.extend_from_slice(extra);
        springid(tmp.path(), &args)
    };
    let err = stderr_bad_input(&sim("theta=3.14159", "a.csv", &[]));
    assert!(
        err.contains("above the pivot") && err.contains("--allow-unphysical"),
        "{err}"
    );
    assert!(!tmp.path().join("a.csv").exists());
    let err = stderr_bad_input(&sim("r=1000", "b.csv", &[]));
    assert!(err.contains("slack") && err.contains("at t = "), "{err}");
    assert!(!tmp.path().join("b.csv").exists());
    let o = sim("r=1000", "c.csv", &["--allow-unphysical"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(tmp.path().join("c.csv").exists());
    // A release on the rig is written as before.
    let o = sim("r=0.1,theta=0.3", "d.csv", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Long loops keep a wall-clock budget (`--time-budget`, 30 s by default):
/// a bootstrap or Monte-Carlo check projected past it is refused after its
/// first batch, a verdict check and a fit too large for it before they start;
/// each exits 2 naming the option, and nothing is written.
#[test]
fn work_past_the_time_budget_is_refused_naming_the_option() {
    let tmp = tempfile::tempdir().unwrap();
    craig_free1(&tmp.path().join("ds"));
    let craig = root().join("datasets/craig-2017");
    std::fs::copy(craig.join("recipe.toml"), tmp.path().join("recipe.toml")).unwrap();
    let cases: [(&[&str], &str, &str); 4] = [
        (
            &[
                "fit",
                "ds",
                "--runs",
                "free-1",
                "--no-profile",
                "--bootstrap",
                "1000",
                "--fits-dir",
                "f1",
            ],
            "1000 bootstrap refits",
            "f1",
        ),
        (
            &["plan", "ds", "--verify", "1000", "--out", "p1"],
            "Monte-Carlo check (1000 refits)",
            "p1",
        ),
        (
            &["verdict-check", "recipe.toml", "--n", "1000"],
            "refused before it started",
            "",
        ),
        (
            &[
                "fit",
                "ds",
                "--runs",
                "free-1",
                "--time-budget",
                "1",
                "--fits-dir",
                "f2",
            ],
            "the fit of 12002 samples",
            "f2",
        ),
    ];
    for (args, words, out) in cases {
        let started = std::time::Instant::now();
        let err = stderr_bad_input(&springid(tmp.path(), args));
        let took = started.elapsed().as_secs_f64();
        assert!(
            err.contains(words) && err.contains("--time-budget"),
            "{args:?}: {err}"
        );
        assert!(took < 30.0, "{args:?} took {took:.1} s before its refusal");
        if !out.is_empty() {
            assert!(!tmp.path().join(out).exists(), "{args:?} wrote {out}");
        }
    }
    // A --time-budget out of its range is refused like any other number.
    let err = stderr_bad_input(&springid(
        tmp.path(),
        &["fit", "ds", "--time-budget", "0", "--fits-dir", "f3"],
    ));
    assert!(err.contains("--time-budget 0: out of range"), "{err}");
    let err = stderr_bad_input(&springid(
        tmp.path(),
        &[
            "fit",
            "ds",
            "--noise",
            "stretch_m=1e-300",
            "--fits-dir",
            "f4",
        ],
    ));
    assert!(
        err.contains("--noise stretch_m 1e-300: out of range; allowed 1e-9 to 10 m"),
        "{err}"
    );
}

/// `plan` on a record without motion above its noise refuses as `fit` does
/// (exit 1, not identifiable) instead of ranking designs with confident
/// percentages.
#[test]
fn plan_on_a_motionless_bob_is_not_identifiable() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = tmp.path().join("ds");
    craig_free1(&ds);
    // A bob at rest: the static stretch and a vertical angle, plus a
    // deterministic pseudo-random scatter of the sensors' size.
    let mut state: u64 = 25;
    let mut noise = |sd: f64| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        sd * ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 12f64.sqrt()
    };
    let mut csv = String::from("time_s,stretch_m,angle_rad\n");
    for i in 0..6001 {
        let (s, a) = (0.0696 + noise(3e-4), noise(2e-3));
        csv.push_str(&format!("{:.4},{s:.6},{a:.6}\n", i as f64 * 0.01));
    }
    std::fs::write(ds.join("runs/free-1.csv"), csv).unwrap();
    let o = springid(tmp.path(), &["plan", "ds", "--out", "p"]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no motion above its noise"), "{err}");
    assert!(!tmp.path().join("p").exists());
}
