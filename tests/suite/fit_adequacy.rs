//! `springid fit` ends with its own verdict on the runs it fitted (reduced
//! chi-square against the noise and whiteness per run and channel, the
//! investigation's rules), in its text and its JSON; a fit whose model does
//! not explain the data exits 1. And `resonance --model M` reads what `fit
//! --model M` wrote. Through the binary, on the shipped stiffening spring.

use crate::common::{fit_stdout_json, root, springid};
use serde_json::Value;
use std::path::Path;

fn craig() -> String {
    root().join("datasets/craig-2017").display().to_string()
}

/// `springid fit craig-2017 <args> --no-profile` in `cwd` (fits/ under it):
/// the JSON (exit checked against its verdict) and the text of the same fit.
fn fit(cwd: &Path, args: &[&str]) -> (Value, String) {
    let ds = craig();
    let mut argv = vec!["fit", ds.as_str(), "--no-profile", "--quiet"];
    argv.extend_from_slice(args);
    let text = springid(cwd, &argv);
    argv.push("--json");
    let doc = fit_stdout_json(&springid(cwd, &argv));
    let text =
        String::from_utf8_lossy(&text.stdout).into_owned() + &String::from_utf8_lossy(&text.stderr);
    (doc, text)
}

/// The verdict follows from the statistics it reports: each channel passes
/// exactly when its reduced chi-square, lags outside and Ljung-Box p meet the
/// rules (Ljung-Box level 0.01 shared by the channels), and the fit is
/// adequate exactly when every channel is.
fn assert_verdict_follows_its_statistics(doc: &Value) {
    let a = &doc["adequacy"];
    let channels = a["channels"].as_array().expect("channels judged");
    let m = channels.len() as f64;
    let mut all = true;
    for c in channels {
        let s = &c["assessment"]["statistics"];
        let reduced = s["chi_square"]["reduced"].as_f64().unwrap();
        let outside = s["whiteness"]["lags_outside"].as_array().unwrap().len();
        let p = s["whiteness"]["ljung_box_p"].as_f64().unwrap();
        let pass = reduced <= 1.5 && outside <= 2 && p >= 0.01 / m;
        assert_eq!(c["assessment"]["verdict"]["adequate"], pass, "{c}");
        all &= pass;
    }
    let expected = if all { "adequate" } else { "not-adequate" };
    assert_eq!(a["verdict"], expected);
}

#[test]
fn a_linear_spring_on_a_stiffening_spring_is_not_adequate() {
    let tmp = tempfile::tempdir().unwrap();
    let (doc, text) = fit(tmp.path(), &["--model", "truth"]);
    assert_eq!(doc["converged"], true);
    assert_verdict_follows_its_statistics(&doc);
    let a = &doc["adequacy"];
    assert_eq!(a["verdict"], "not-adequate");
    // Tight intervals on a wrong model are said to be conditional on it.
    assert!(doc["parameters"]["k"]["ci95"].is_array());
    assert_eq!(a["intervals_conditional_on_model"], true);
    let line = "this model does not explain the data; see `springid investigate`";
    assert!(a["sentence"].as_str().unwrap().starts_with(line), "{a}");
    // The text ends with the verdict; the exit says it too.
    assert!(text.contains("[[Adequacy]] NOT ADEQUATE"), "{text}");
    assert!(text.contains(line), "{text}");
    assert!(text.contains("conditional on the model"), "{text}");
    // What was written carries the verdict.
    let dir = tmp.path().join("fits/craig-2017");
    let written: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
    assert_eq!(written.len(), 1);
    let file: Value =
        serde_json::from_str(&std::fs::read_to_string(written[0].path()).unwrap()).unwrap();
    assert_eq!(file["adequacy"], doc["adequacy"]);
}

#[test]
fn the_investigations_choice_with_its_options_is_adequate() {
    let tmp = tempfile::tempdir().unwrap();
    let args = [
        "--model",
        "truth+spring-cubic",
        "--latency",
        "stretch_m",
        "--robust",
        "huber",
    ];
    let (doc, text) = fit(tmp.path(), &args);
    assert_verdict_follows_its_statistics(&doc);
    assert_eq!(
        doc["adequacy"]["verdict"], "adequate",
        "{}",
        doc["adequacy"]
    );
    assert_eq!(doc["adequacy"]["intervals_conditional_on_model"], false);
    assert!(text.contains("[[Adequacy]] ADEQUATE"), "{text}");
    // The ultrasonic drop-outs are left out of the judgement under the
    // robust loss (and found on the stretch channel only).
    for c in doc["adequacy"]["channels"].as_array().unwrap() {
        assert_eq!(c["dropouts_left_out"], true);
        let stretch = c["channel"] == "stretch_m";
        assert_eq!(c["dropouts"].as_u64().unwrap() > 0, stretch, "{c}");
    }
}

#[test]
fn without_the_robust_loss_the_drop_outs_are_the_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let (doc, text) = fit(
        tmp.path(),
        &["--model", "truth+spring-cubic", "--latency", "stretch_m"],
    );
    assert_verdict_follows_its_statistics(&doc);
    let a = &doc["adequacy"];
    assert_eq!(a["verdict"], "not-adequate");
    let reasons: Vec<&str> = a["reasons"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_str().unwrap())
        .collect();
    for run in ["free-1", "free-2"] {
        assert!(
            reasons
                .iter()
                .any(|r| r.starts_with(&format!("{run} stretch_m"))
                    && r.contains("drop-outs")
                    && r.contains("--robust huber")),
            "{reasons:#?}"
        );
    }
    assert!(text.contains("--robust huber"), "{text}");
}

#[test]
fn resonance_reads_the_fit_that_fit_wrote_from_a_fresh_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let ds = craig();
    let resonance = |model: &str| {
        springid(
            tmp.path(),
            &[
                "resonance",
                &ds,
                "--model",
                model,
                "--amplitudes",
                "0.02",
                "--no-figures",
                "--json",
                "--quiet",
            ],
        )
    };
    // Before any fit: the message is the exact command that makes one.
    let out = resonance("truth");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let command = format!("springid fit {ds} --model truth");
    assert!(err.contains(&command), "{err}");
    // Run that command (its fit is not adequate: exit 1, written anyway) ...
    let out = springid(
        tmp.path(),
        &["fit", &ds, "--model", "truth", "--no-profile"],
    );
    assert_eq!(out.status.code(), Some(1));
    // ... and resonance reads it.
    let out = resonance("truth");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let doc: Value = serde_json::from_slice(&out.stdout).unwrap();
    let written: Vec<String> = std::fs::read_dir(tmp.path().join("fits/craig-2017"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    let fit_file = written
        .iter()
        .find(|n| n.starts_with("fit-truth-"))
        .expect("fit's file");
    let read = doc["provenance"]["input_sha256"]
        .as_object()
        .unwrap()
        .keys()
        .find(|k| k.starts_with("fit "))
        .cloned()
        .unwrap();
    assert_eq!(read, format!("fit {fit_file}"));
    assert!(written.iter().any(|n| n == "resonance.json"), "{written:?}");
}
