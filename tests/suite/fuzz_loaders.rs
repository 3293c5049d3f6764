//! A seeded mutation fuzzer over the CSV and TOML loaders and the option
//! parsers: random damage (bytes deleted, inserted, lines duplicated, swapped,
//! truncated; tokens such as `nan`, `1e308`, `"`, `[`, a decimal comma) to a
//! valid dataset. Properties: no panic, no hang, and every error names a file of
//! the dataset. Seeded, so a failure reproduces; a few thousand cases in about a
//! second.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::sync::mpsc;
use std::time::Duration;

const RIG: &str = "name = \"fuzz\"\ndescription = \"d\"\n[rig]\nmass_kg = 1.815\nspring_mass_kg = 0.1445\nunstretched_length_m = 0.333\ngravity_m_s2 = 9.81\n[nominal]\nk_N_per_m = 172.8\npretension_N = 5.71\n[sensors.angle]\ngain = 75.388\noffset = -196.51\nunit = \"deg\"\n";

const META: &str =
    "kind = \"free\"\nrole = \"estimate\"\n[initial]\nr_dot = 0.0\ntheta_dot = 0.0\n";

fn run_csv() -> String {
    let mut s = String::from("# a comment\ntime_s,stretch_m,angle_rad\n");
    for i in 0..60 {
        let t = i as f64 * 0.01;
        s.push_str(&format!(
            "{t:.2},{:.6},{:.6}\n",
            0.07 + 0.01 * (9.76 * t).cos(),
            0.02 * (4.93 * t).cos()
        ));
    }
    s
}

fn pull_csv() -> String {
    let mut s = String::from("force_N,extension_m,direction\n");
    for i in 0..8 {
        let e = i as f64 * 0.01;
        s.push_str(&format!("{:.3},{e:.3},load\n", 5.71 + 172.8 * e));
    }
    s
}

const TOKENS: [&str; 22] = [
    ",",
    "\n",
    "#",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "1e-320",
    "-",
    ".",
    "\"",
    "[",
    "]",
    "=",
    "\u{0}",
    "é",
    "9999999999",
    "0,5",
    ";",
    "\r\n",
    "[initial]",
    "time_s",
];

fn mutate(rng: &mut ChaCha8Rng, text: &str) -> Vec<u8> {
    let mut b = text.as_bytes().to_vec();
    for _ in 0..rng.gen_range(1..4) {
        let n = b.len().max(1);
        match rng.gen_range(0..6) {
            0 => {
                let i = rng.gen_range(0..n).min(b.len());
                let j = (i + rng.gen_range(0..20)).min(b.len());
                b.drain(i..j);
            }
            1 => {
                let i = rng.gen_range(0..=b.len());
                let t = TOKENS[rng.gen_range(0..TOKENS.len())];
                b.splice(i..i, t.bytes());
            }
            2 => {
                let i = rng.gen_range(0..=b.len());
                b.insert(i, rng.gen());
            }
            3 => {
                let cut = rng.gen_range(0..=b.len());
                b.truncate(cut);
            }
            _ => {
                let s = String::from_utf8_lossy(&b).into_owned();
                let mut lines: Vec<&str> = s.lines().collect();
                if lines.len() > 1 {
                    let i = rng.gen_range(0..lines.len());
                    let j = rng.gen_range(0..lines.len());
                    if rng.gen_bool(0.5) {
                        lines.swap(i, j);
                    } else {
                        let l = lines[i];
                        lines.insert(j, l);
                    }
                }
                b = (lines.join("\n") + "\n").into_bytes();
            }
        }
    }
    b
}

/// Load in a thread: a panic fails the test, and so does a load that has not
/// ended after a long wait (a hang; a load takes about a millisecond here).
fn load_bounded(root: &Path) -> Result<(), springid::data::DatasetErrors> {
    let (tx, rx) = mpsc::channel();
    let owned = root.to_path_buf();
    std::thread::spawn(move || {
        let r = springid::data::load_dataset(&owned).map(|_| ());
        let _ = tx.send(r);
    });
    match rx.recv_timeout(Duration::from_secs(30)) {
        Ok(r) => r,
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("the load of {} hangs", root.display()),
        Err(mpsc::RecvTimeoutError::Disconnected) => panic!("the loader panicked"),
    }
}

#[test]
fn damaged_datasets_never_panic_hang_or_lose_their_file_names() {
    let mut rng = ChaCha8Rng::seed_from_u64(18);
    let originals: [(&str, String); 4] = [
        ("rig.toml", RIG.to_string()),
        ("runs/free-1.csv", run_csv()),
        ("runs/free-1.toml", META.to_string()),
        ("pull-test.csv", pull_csv()),
    ];
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    std::fs::create_dir(root.join("runs")).unwrap();
    for (name, text) in &originals {
        std::fs::write(root.join(name), text).unwrap();
    }
    load_bounded(root).expect("the undamaged dataset loads");
    let mut errors = 0;
    for case in 0..1500 {
        let (name, text) = &originals[rng.gen_range(0..originals.len())];
        let damaged = mutate(&mut rng, text);
        std::fs::write(root.join(name), &damaged).unwrap();
        if let Err(es) = load_bounded(root) {
            errors += 1;
            assert!(
                !es.0.is_empty(),
                "case {case}: an error with no problem in it"
            );
            for e in &es.0 {
                assert!(
                    e.file.starts_with(root),
                    "case {case} ({name}): error names no dataset file: {e}"
                );
                assert!(
                    !e.message.is_empty(),
                    "case {case}: empty message: {e:?} in {:?}",
                    String::from_utf8_lossy(&damaged)
                );
                if let Some(line) = e.line {
                    let n_lines = std::fs::read(&e.file)
                        .map_or(usize::MAX, |b| b.split(|c| *c == b'\n').count());
                    assert!(
                        line >= 1 && line <= n_lines.max(1),
                        "case {case}: line {line} outside {}: {e}",
                        e.file.display()
                    );
                }
            }
        }
        std::fs::write(root.join(name), text).unwrap();
    }
    // The damage is real: most cases are refused.
    assert!(
        errors > 500,
        "only {errors} of 1500 damaged datasets were refused"
    );
}

#[test]
fn option_value_lists_never_panic() {
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let base = "k=172.8,Ft=5.71,c_r=0.1";
    for _ in 0..3000 {
        let text = String::from_utf8_lossy(&mutate(&mut rng, base)).into_owned();
        match springid::model::params::parse_assignments(&text) {
            Ok(pairs) => {
                for (_, v) in pairs {
                    assert!(v.is_finite(), "{text:?} gave a non-finite value");
                }
            }
            Err(e) => assert!(e.to_string().contains("cannot read"), "{e}"),
        }
    }
}

/// The binary's option parsers: random damage to option values gives exit 0
/// or 2 with a message, never a crash (exit 101) or an abort.
#[test]
fn damaged_options_get_a_message_from_the_binary() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let dir = tempfile::tempdir().unwrap();
    let rig = dir.path().join("rig.toml");
    std::fs::write(&rig, RIG).unwrap();
    let options = [
        ("--noise", "stretch_m=3e-4,angle_rad=2e-3"),
        ("--fix", "tau_c=0.003"),
        ("--start", "k=150,Ft=4"),
        ("--latency", "stretch_m"),
        ("--robust", "huber:3"),
        ("--prior", "k=172.8+-0.3"),
    ];
    for _ in 0..30 {
        let (opt, value) = options[rng.gen_range(0..options.len())];
        let damaged = String::from_utf8_lossy(&mutate(&mut rng, value)).replace('\0', "");
        // A dataset folder that does not exist: the options are checked first,
        // and if they pass the missing folder is the error.
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_springid"))
            .args(["fit", &dir.path().join("none").display().to_string(), opt])
            .arg(&damaged)
            .output()
            .unwrap();
        let code = out.status.code();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            code == Some(2) && stderr.starts_with("error: "),
            "{opt} {damaged:?}: exit {code:?}: {stderr}"
        );
    }
    for _ in 0..30 {
        let damaged =
            String::from_utf8_lossy(&mutate(&mut rng, "k=172.8,Ft=5.71")).replace('\0', "");
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_springid"))
            .args(["linearize", "--rig", &rig.display().to_string(), "--set"])
            .arg(&damaged)
            .output()
            .unwrap();
        let code = out.status.code();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            code == Some(0) || code == Some(2),
            "--set {damaged:?}: exit {code:?}"
        );
        if code == Some(0) {
            assert!(
                !text.contains("NaN") && !text.contains("inf "),
                "--set {damaged:?}: {text}"
            );
        }
    }
}
