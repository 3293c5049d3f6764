//! Helpers shared by the tests.
#![allow(dead_code)]

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Run the springid binary with `args` in `cwd`.
pub fn springid(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_springid"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("springid runs")
}

/// The stdout of a run that must succeed; the run's exit and both streams
/// when it did not.
pub fn stdout_ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The JSON a `springid fit --json` printed: a fit that converged, exit 0
/// when it is adequate, exit 1 when its own verdict says the model does not
/// explain the data or an estimated value ended on a bound (`on_bound`; the
/// document is printed and written either way).
pub fn fit_stdout_json(out: &Output) -> Value {
    let text = String::from_utf8_lossy(&out.stdout);
    let doc: Value = serde_json::from_str(&text).unwrap_or_else(|e| {
        panic!(
            "exit {:?}, no fit JSON ({e})\nstderr: {}",
            out.status.code(),
            String::from_utf8_lossy(&out.stderr)
        )
    });
    let verdict = doc["adequacy"]["verdict"].as_str().unwrap_or("absent");
    let on_bound = doc["on_bound"].as_object().is_some_and(|m| !m.is_empty());
    let expected = if verdict == "not-adequate" || on_bound {
        1
    } else {
        0
    };
    assert_eq!(
        out.status.code(),
        Some(expected),
        "verdict {verdict}\nstderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    doc
}

/// The stderr of a run that must be refused as bad input (exit 2).
pub fn stderr_bad_input(out: &Output) -> String {
    assert_eq!(
        out.status.code(),
        Some(2),
        "stdout: {}\nstderr: {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Validate `doc` against the committed schema of its `kind`; returns the problems.
pub fn validate_document(doc: &Value) -> Vec<String> {
    let kind = doc["kind"].as_str().unwrap_or("<no kind>");
    let path = root().join("schema").join(format!("{kind}.json"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let schema: Value = serde_json::from_str(&text).unwrap();
    let mut problems = vec![];
    check(&schema, &schema, doc, "$", &mut problems);
    problems
}

fn resolve<'a>(root: &'a Value, reference: &str) -> &'a Value {
    let pointer = reference.strip_prefix('#').expect("local $ref");
    root.pointer(pointer)
        .unwrap_or_else(|| panic!("unresolved $ref {reference}"))
}

fn type_ok(t: &str, v: &Value) -> bool {
    match t {
        "null" => v.is_null(),
        "boolean" => v.is_boolean(),
        "object" => v.is_object(),
        "array" => v.is_array(),
        "string" => v.is_string(),
        "number" => v.is_number(),
        "integer" => v.is_i64() || v.is_u64(),
        other => panic!("schema type {other} not handled"),
    }
}

/// A small JSON Schema (2020-12) validator: the keywords schemars writes.
fn check(root: &Value, s: &Value, v: &Value, at: &str, out: &mut Vec<String>) {
    match s {
        Value::Bool(true) => return,
        Value::Bool(false) => {
            out.push(format!("{at}: no value allowed"));
            return;
        }
        _ => {}
    }
    if let Some(r) = s.get("$ref").and_then(Value::as_str) {
        check(root, resolve(root, r), v, at, out);
    }
    if let Some(t) = s.get("type") {
        let ok = match t {
            Value::String(t) => type_ok(t, v),
            Value::Array(ts) => ts.iter().any(|t| type_ok(t.as_str().unwrap(), v)),
            _ => panic!("bad type keyword"),
        };
        if !ok {
            out.push(format!("{at}: expected type {t}, got {v}"));
            return;
        }
    }
    if let Some(c) = s.get("const") {
        if c != v {
            out.push(format!("{at}: expected {c}, got {v}"));
        }
    }
    if let Some(e) = s.get("enum").and_then(Value::as_array) {
        if !e.contains(v) {
            out.push(format!("{at}: {v} not one of {e:?}"));
        }
    }
    for key in ["anyOf", "oneOf"] {
        if let Some(alts) = s.get(key).and_then(Value::as_array) {
            let passing = alts
                .iter()
                .filter(|alt| {
                    let mut p = vec![];
                    check(root, alt, v, at, &mut p);
                    p.is_empty()
                })
                .count();
            let ok = if key == "anyOf" {
                passing >= 1
            } else {
                passing == 1
            };
            if !ok {
                out.push(format!(
                    "{at}: {passing} of the {key} alternatives match {v}"
                ));
            }
        }
    }
    if let Some(all) = s.get("allOf").and_then(Value::as_array) {
        for alt in all {
            check(root, alt, v, at, out);
        }
    }
    if let (Some(min), Some(x)) = (s.get("minimum").and_then(Value::as_f64), v.as_f64()) {
        if x < min {
            out.push(format!("{at}: {x} below minimum {min}"));
        }
    }
    if let Value::Object(obj) = v {
        let props = s.get("properties").and_then(Value::as_object);
        if let Some(req) = s.get("required").and_then(Value::as_array) {
            for r in req {
                let r = r.as_str().unwrap();
                if !obj.contains_key(r) {
                    out.push(format!("{at}: missing required field {r}"));
                }
            }
        }
        for (k, x) in obj {
            let here = format!("{at}.{k}");
            if let Some(ps) = props.and_then(|p| p.get(k)) {
                check(root, ps, x, &here, out);
            } else if let Some(extra) = s.get("additionalProperties") {
                check(root, extra, x, &here, out);
            }
        }
    }
    if let Value::Array(items) = v {
        let prefix = s.get("prefixItems").and_then(Value::as_array);
        let n_prefix = prefix.map_or(0, Vec::len);
        if let Some(p) = prefix {
            for (i, (ps, x)) in p.iter().zip(items).enumerate() {
                check(root, ps, x, &format!("{at}[{i}]"), out);
            }
        }
        if let Some(is) = s.get("items") {
            for (i, x) in items.iter().enumerate().skip(n_prefix) {
                check(root, is, x, &format!("{at}[{i}]"), out);
            }
        }
        if let Some(n) = s.get("minItems").and_then(Value::as_u64) {
            if (items.len() as u64) < n {
                out.push(format!("{at}: fewer than {n} items"));
            }
        }
        if let Some(n) = s.get("maxItems").and_then(Value::as_u64) {
            if (items.len() as u64) > n {
                out.push(format!("{at}: more than {n} items"));
            }
        }
    }
}

/// Every object in `doc` that looks like an estimate (has `value` and `unit`)
/// has the one shape: value, std_err, ci95, unit. Returns the paths that do not.
pub fn odd_estimates(doc: &Value, at: &str, out: &mut Vec<String>) {
    match doc {
        Value::Object(o) => {
            let looks = o.contains_key("std_error")
                || o.contains_key("ci_low")
                || (o.contains_key("value") && o.contains_key("unit"));
            if looks {
                for f in ["value", "std_err", "ci95", "unit"] {
                    if !o.contains_key(f) {
                        out.push(format!("{at}: estimate lacks {f}"));
                    }
                }
            }
            for (k, v) in o {
                odd_estimates(v, &format!("{at}.{k}"), out);
            }
        }
        Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                odd_estimates(v, &format!("{at}[{i}]"), out);
            }
        }
        _ => {}
    }
}

/// Sample times `0, 1/rate, ..., duration` [s].
pub fn grid(duration: f64, rate: f64) -> Vec<f64> {
    (0..=(duration * rate).round() as usize)
        .map(|i| i as f64 / rate)
        .collect()
}

/// Copy `tests/data/independent/<folder>` to `tmp` without its TRUTH.toml
/// (springid must not need it) and run `investigate` there, every output in
/// `tmp`; returns the exit code, investigation.json and both printed streams.
pub fn investigate_independent(folder: &str, tmp: &Path) -> (Option<i32>, Value, String) {
    let src = root().join("tests/data/independent").join(folder);
    let ds = tmp.join(folder);
    std::fs::create_dir_all(ds.join("runs")).unwrap();
    for sub in ["", "runs"] {
        for entry in std::fs::read_dir(src.join(sub)).unwrap() {
            let entry = entry.unwrap();
            if entry.file_type().unwrap().is_file() && entry.file_name() != "TRUTH.toml" {
                std::fs::copy(entry.path(), ds.join(sub).join(entry.file_name())).unwrap();
            }
        }
    }
    let run = Command::new(env!("CARGO_BIN_EXE_springid"))
        .arg("investigate")
        .arg(&ds)
        .arg("--fits-dir")
        .arg(tmp.join("fits"))
        .arg("--reports-dir")
        .arg(tmp.join("reports"))
        .arg("--quiet")
        .current_dir(tmp)
        .output()
        .expect("springid runs");
    let printed = format!(
        "{}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    let path = tmp.join("fits").join(folder).join("investigation.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{folder}: no {}: {e}\n{printed}", path.display()));
    (
        run.status.code(),
        serde_json::from_str(&text).unwrap(),
        printed,
    )
}
