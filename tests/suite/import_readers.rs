//! `springid import`: every reader on files laid out as the lab software
//! writes them, made from the shipped (synthetic) runs so the truth of each
//! column is known. What a reader must guarantee: the values it writes are
//! the exported ones converted to SI (within the export's printed
//! precision), every locale variant of one export gives the same bytes, the
//! dataset passes `check`, a fit of the imported run agrees with a fit of
//! the run it came from, every dropped line is listed, and bad input is an
//! error naming file and line (exit 2), decided before anything is written.

use crate::common::{
    fit_stdout_json, root, springid, stderr_bad_input, stdout_ok, validate_document,
};
use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A springid run CSV: (times, columns by name).
fn read_run(path: &Path) -> (Vec<f64>, BTreeMap<String, Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let mut cols: Vec<Vec<f64>> = vec![vec![]; header.len()];
    for l in lines {
        for (i, c) in l.split(',').enumerate() {
            cols[i].push(c.parse().unwrap());
        }
    }
    let t = cols.remove(0);
    (t, header[1..].iter().cloned().zip(cols).collect())
}

fn import(cwd: &Path, args: &[&str]) -> std::process::Output {
    let mut all = vec!["import"];
    all.extend_from_slice(args);
    springid(cwd, &all)
}

/// A dataset folder with the rig.toml of a shipped dataset.
fn dataset_with_rig(dir: &Path, from: &str) -> PathBuf {
    let ds = dir.join("ds");
    std::fs::create_dir_all(&ds).unwrap();
    std::fs::copy(
        root().join("datasets").join(from).join("rig.toml"),
        ds.join("rig.toml"),
    )
    .unwrap();
    ds
}

fn fit(cwd: &Path, ds: &Path, model: &str, extra: &[&str]) -> Value {
    let fits = cwd.join(format!(
        "fits-{}",
        ds.file_name().unwrap().to_string_lossy()
    ));
    let mut args = vec![
        "fit",
        ds.to_str().unwrap(),
        "--model",
        model,
        "--json",
        "--no-profile",
        "--fits-dir",
        fits.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    // A model that does not explain the run exits 1 with its document.
    fit_stdout_json(&springid(cwd, &args))
}

fn param(fit: &Value, name: &str) -> (f64, f64) {
    let p = &fit["parameters"][name];
    (p["value"].as_f64().unwrap(), p["std_err"].as_f64().unwrap())
}

// ---------------------------------------------------------------- Tracker

/// The video rig's camera track as Tracker exports it: a track-name line,
/// tab separated, times rounded to the millisecond (the intervals step
/// between 0.033 and 0.034 s), positions in cm in a frame whose origin is
/// 30 cm left of and 120 cm below the pivot, one frame with no point marked.
fn tracker_export(decimal: char, sep: char) -> String {
    let (t, cols) = read_run(&root().join("datasets/video-rig/runs/free-1.csv"));
    let (x, y) = (&cols["x_m"], &cols["y_m"]);
    let mut s = format!("mass A\nt{sep}x{sep}y\n");
    for k in 0..t.len() {
        let row = if k == 40 {
            format!("{:.3}{sep}{sep}", t[k])
        } else {
            format!(
                "{:.3}{sep}{:.2}{sep}{:.2}",
                t[k],
                x[k] * 100.0 + 30.0,
                y[k] * 100.0 + 120.0
            )
        };
        s.push_str(&if decimal == ',' {
            row.replace('.', ",")
        } else {
            row
        });
        s.push('\n');
    }
    s
}

#[test]
fn a_tracker_export_becomes_the_camera_track_it_was_made_from_and_fits_as_the_original() {
    let dir = tempfile::tempdir().unwrap();
    let ds = dataset_with_rig(dir.path(), "video-rig");
    let file = dir.path().join("tracker.txt");
    std::fs::write(&file, tracker_export('.', '\t')).unwrap();
    let out = import(
        dir.path(),
        &[
            "tracker",
            file.to_str().unwrap(),
            "--into",
            ds.to_str().unwrap(),
            "--run",
            "free-1",
            "--units",
            "cm",
            "--pivot",
            "30,120",
        ],
    );
    let text = stdout_ok(&out);
    assert!(text.contains("line 43: empty 'x', 'y'"), "{text}");
    assert!(
        text.contains("times rebuilt on the video's frame grid"),
        "{text}"
    );
    let (t0, c0) = read_run(&root().join("datasets/video-rig/runs/free-1.csv"));
    let (t1, c1) = read_run(&ds.join("runs/free-1.csv"));
    assert_eq!(t1.len(), t0.len() - 1);
    let keep: Vec<usize> = (0..t0.len()).filter(|&k| k != 40).collect();
    // Times: exported to 1 ms, rebuilt to the frame grid (the original's
    // times carry 1 us of print rounding).
    let worst_t = keep
        .iter()
        .zip(&t1)
        .map(|(&k, t)| (t - t0[k]).abs())
        .fold(0.0, f64::max);
    assert!(worst_t < 5e-6, "rebuilt times off by {worst_t} s");
    // Positions: printed to 0.01 cm = 1e-4 m, so within half of that.
    for (name, orig) in [("x_m", &c0["x_m"]), ("y_m", &c0["y_m"])] {
        let worst = keep
            .iter()
            .zip(&c1[name])
            .map(|(&k, v)| (v - orig[k]).abs())
            .fold(0.0, f64::max);
        assert!(worst <= 0.5e-4 + 1e-9, "{name} off by {worst} m");
    }
    stdout_ok(&springid(dir.path(), &["check", ds.to_str().unwrap()]));
    // The imported run fits as the original does (same model, same options).
    let model = "design+spring-mass+extended-bob+air-drag";
    let original = fit(
        dir.path(),
        &root().join("datasets/video-rig"),
        model,
        &["--robust", "huber"],
    );
    let imported = fit(dir.path(), &ds, model, &["--robust", "huber"]);
    assert_eq!(imported["converged"], true);
    for name in ["k", "Ft", "c_d"] {
        let (a, se) = param(&original, name);
        let (b, _) = param(&imported, name);
        assert!(
            (a - b).abs() < 2.0 * se,
            "{name}: imported {b} vs original {a} +- {se}"
        );
    }
}

#[test]
fn every_locale_variant_of_a_tracker_export_gives_the_same_run() {
    let dir = tempfile::tempdir().unwrap();
    let mut outputs = vec![];
    for (i, (decimal, sep)) in [('.', '\t'), (',', '\t'), ('.', ','), (',', ';')]
        .into_iter()
        .enumerate()
    {
        let ds = dir.path().join(format!("ds{i}"));
        let file = dir.path().join(format!("t{i}.txt"));
        std::fs::write(&file, tracker_export(decimal, sep)).unwrap();
        stdout_ok(&import(
            dir.path(),
            &[
                "tracker",
                file.to_str().unwrap(),
                "--into",
                ds.to_str().unwrap(),
                "--run",
                "r",
                "--units",
                "cm",
                "--pivot",
                "30,120",
            ],
        ));
        let text = std::fs::read_to_string(ds.join("runs/r.csv")).unwrap();
        // The source notes name the file and its hash: compare the data.
        outputs.push(
            text.lines()
                .filter(|l| !l.starts_with("# imported") && !l.starts_with("# made_from"))
                .collect::<Vec<_>>()
                .join("\n"),
        );
    }
    for o in &outputs[1..] {
        assert_eq!(o, &outputs[0]);
    }
}

#[test]
fn a_tracker_export_with_the_origin_not_at_the_pivot_is_refused_with_the_fix() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("tracker.txt");
    std::fs::write(&file, tracker_export('.', '\t')).unwrap();
    let e = stderr_bad_input(&import(
        dir.path(),
        &[
            "tracker",
            file.to_str().unwrap(),
            "--into",
            "ds",
            "--run",
            "r",
            "--units",
            "cm",
        ],
    ));
    assert!(
        e.contains("above the pivot") && e.contains("--pivot"),
        "{e}"
    );
    assert!(!dir.path().join("ds/runs/r.csv").exists());
}

// ---------------------------------------------------------------- phyphox

/// A gyroscope export of a swinging phone: the swing about z, small x and y.
fn gyro_rows() -> Vec<[f64; 5]> {
    (0..2000)
        .map(|k| {
            let t = 0.0021 + k as f64 * 0.01;
            let z = -1.84 * (-0.036 * t).exp() * (std::f64::consts::TAU * 0.617 * t).sin();
            let x = 0.01 * (7.0 * t).sin();
            let y = -0.02 * (3.0 * t).cos();
            [t, x, y, z, (x * x + y * y + z * z).sqrt()]
        })
        .collect()
}

fn phyphox_csv(sep: char, decimal: char, pad: usize) -> String {
    let h = [
        "Time (s)",
        "Gyroscope x (rad/s)",
        "Gyroscope y (rad/s)",
        "Gyroscope z (rad/s)",
        "Absolute (rad/s)",
    ];
    let mut s = h
        .iter()
        .map(|c| format!("\"{c}\""))
        .collect::<Vec<_>>()
        .join(&sep.to_string());
    s.push('\n');
    let rows = gyro_rows();
    for r in &rows {
        let cells: Vec<String> = r
            .iter()
            .map(|v| {
                let c = format!("{v:.9E}");
                if decimal == ',' {
                    c.replace('.', ",")
                } else {
                    c
                }
            })
            .collect();
        s.push_str(&cells.join(&sep.to_string()));
        s.push('\n');
    }
    for _ in 0..pad {
        s.push_str(&["NaN"; 5].join(&sep.to_string()));
        s.push('\n');
    }
    s
}

#[test]
fn the_six_phyphox_layouts_give_one_run_of_the_swing_axis_rate() {
    let dir = tempfile::tempdir().unwrap();
    let mut outputs = vec![];
    for (i, (sep, decimal)) in [(',', '.'), ('\t', '.'), (';', '.'), ('\t', ','), (';', ',')]
        .into_iter()
        .enumerate()
    {
        let file = dir.path().join(format!("Raw Data {i}.csv"));
        std::fs::write(&file, phyphox_csv(sep, decimal, 3)).unwrap();
        let ds = dir.path().join(format!("ds{i}"));
        let text = stdout_ok(&import(
            dir.path(),
            &[
                "phyphox",
                file.to_str().unwrap(),
                "--into",
                ds.to_str().unwrap(),
                "--run",
                "swing",
            ],
        ));
        assert!(text.contains("swing axis: z"), "{text}");
        assert!(text.contains("lines 2002-2004 (3 lines): NaN in"), "{text}");
        let (t, c) = read_run(&ds.join("runs/swing.csv"));
        let rows = gyro_rows();
        assert_eq!(t.len(), rows.len());
        for (k, r) in rows.iter().enumerate() {
            assert!((t[k] - r[0]).abs() <= 1e-9 * r[0].abs().max(1.0));
            assert!((c["theta_dot_rad_s"][k] - r[3]).abs() <= 1e-9);
        }
        outputs.push(
            std::fs::read_to_string(ds.join("runs/swing.csv"))
                .unwrap()
                .lines()
                .filter(|l| !l.starts_with("# imported") && !l.starts_with("# made_from"))
                .collect::<Vec<_>>()
                .join("\n"),
        );
    }
    for o in &outputs[1..] {
        assert_eq!(o, &outputs[0]);
    }
}

fn phyphox_zip(path: &Path) {
    use std::io::Write;
    let f = std::fs::File::create(path).unwrap();
    let mut z = zip::ZipWriter::new(f);
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    z.start_file("Gyroscope.csv", opts).unwrap();
    z.write_all(phyphox_csv(',', '.', 0).as_bytes()).unwrap();
    z.start_file("Accelerometer.csv", opts).unwrap();
    z.write_all(b"\"Time (s)\",\"Acceleration x (m/s^2)\"\n0.0,0.1\n0.01,0.2\n")
        .unwrap();
    z.start_file("meta/device.csv", opts).unwrap();
    z.write_all(
        b"\"property\",\"value\"\n\"deviceModel\",\"Pixel 7\"\n\"deviceBrand\",\"google\"\n",
    )
    .unwrap();
    z.start_file("meta/time.csv", opts).unwrap();
    z.write_all(
        b"\"event\",\"experiment time\",\"system time\",\"system time text\"\n\"START\",0.000000000E0,1.7E9,\"2025-03-01 10:00:00.000 UTC+01:00\"\n\"PAUSE\",2.0E1,1.7E9,\"2025-03-01 10:00:20.000 UTC+01:00\"\n",
    )
    .unwrap();
    z.finish().unwrap();
}

#[test]
fn a_phyphox_zip_is_read_from_its_gyroscope_set_with_the_meta_data_noted() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("Pendulum 2025-03-01 10-00-00.zip");
    phyphox_zip(&file);
    let out = import(
        dir.path(),
        &[
            "phyphox",
            file.to_str().unwrap(),
            "--into",
            "ds",
            "--run",
            "swing",
            "--json",
        ],
    );
    let doc: Value = serde_json::from_str(&stdout_ok(&out)).unwrap();
    assert_eq!(validate_document(&doc), Vec::<String>::new());
    let notes = doc["notes"].to_string();
    assert!(notes.contains("export set 'Gyroscope.csv'"), "{notes}");
    assert!(notes.contains("google Pixel 7"), "{notes}");
    assert!(notes.contains("started 2025-03-01 10:00:00.000"), "{notes}");
    assert_eq!(doc["samples"], 2000);
    let (_, c) = read_run(&dir.path().join("ds/runs/swing.csv"));
    assert!(c.contains_key("theta_dot_rad_s"));
}

// ---------------------------------------------------------------- Vernier, PASCO

/// Craig's swing-decay run as a rotary motion sensor exports it: angle in
/// degrees, a second, shorter run beside it (its cells empty after its end).
fn rotary_export(vendor: &str, sep: char, decimal: char, bom: bool) -> String {
    let (t, c) = read_run(&root().join("datasets/craig-2017/runs/swing-decay.csv"));
    let a = &c["angle_rad"];
    let label = |run: u32, q: &str| match vendor {
        "vernier" => format!("\"Run {run}: {q}\""),
        _ => format!("\"{q} Run #{run}\""),
    };
    let mut s = String::new();
    if bom {
        s.push('\u{feff}');
    }
    let heads = [
        label(1, "Time (s)"),
        label(1, "Angle (°)"),
        label(2, "Time (s)"),
        label(2, "Angle (°)"),
    ];
    s.push_str(&heads.join(&sep.to_string()));
    s.push('\n');
    for k in 0..t.len() {
        let mut cells = vec![format!("{:.3}", t[k]), format!("{:.5}", a[k].to_degrees())];
        if k < 100 {
            cells.push(format!("{:.3}", t[k]));
            cells.push(format!("{:.5}", -a[k].to_degrees()));
        } else {
            cells.push(String::new());
            cells.push(String::new());
        }
        let row = cells.join(&sep.to_string());
        s.push_str(&if decimal == ',' {
            row.replace('.', ",")
        } else {
            row
        });
        s.push('\n');
    }
    s
}

#[test]
fn vernier_and_pasco_rotary_exports_give_the_angle_in_every_locale() {
    let dir = tempfile::tempdir().unwrap();
    let (t0, c0) = read_run(&root().join("datasets/craig-2017/runs/swing-decay.csv"));
    for vendor in ["vernier", "pasco"] {
        let mut outputs = vec![];
        for (i, (sep, decimal, bom)) in [
            (',', '.', false),
            (';', ',', true),
            ('\t', ',', true),
            ('\t', '.', false),
        ]
        .into_iter()
        .enumerate()
        {
            let file = dir.path().join(format!("{vendor}{i}.csv"));
            std::fs::write(&file, rotary_export(vendor, sep, decimal, bom)).unwrap();
            let ds = dataset_with_rig(&dir.path().join(format!("{vendor}{i}")), "craig-2017");
            // Two runs in the file: which one is a choice, not a guess.
            let e = stderr_bad_input(&import(
                dir.path(),
                &[
                    vendor,
                    file.to_str().unwrap(),
                    "--into",
                    ds.to_str().unwrap(),
                    "--run",
                    "swing",
                ],
            ));
            assert!(e.contains("--source-run"), "{e}");
            stdout_ok(&import(
                dir.path(),
                &[
                    vendor,
                    file.to_str().unwrap(),
                    "--into",
                    ds.to_str().unwrap(),
                    "--run",
                    "swing",
                    "--source-run",
                    "1",
                ],
            ));
            let (t, c) = read_run(&ds.join("runs/swing.csv"));
            assert_eq!(t.len(), t0.len());
            for k in 0..t.len() {
                assert!((t[k] - t0[k]).abs() <= 0.5e-3 + 1e-9);
                // 1e-5 degree printed: 8.7e-8 rad
                assert!(
                    (c["angle_rad"][k] - c0["angle_rad"][k]).abs()
                        <= 0.5e-5f64.to_radians() + 2e-10
                );
            }
            stdout_ok(&springid(dir.path(), &["check", ds.to_str().unwrap()]));
            outputs.push(
                std::fs::read_to_string(ds.join("runs/swing.csv"))
                    .unwrap()
                    .lines()
                    .filter(|l| !l.starts_with("# imported") && !l.starts_with("# made_from"))
                    .collect::<Vec<_>>()
                    .join("\n"),
            );
        }
        for o in &outputs[1..] {
            assert_eq!(o, &outputs[0], "{vendor}");
        }
        // Run 2 is the short one: its empty cells after the end are listed, not silently lost.
        let file = dir.path().join(format!("{vendor}0.csv"));
        let text = stdout_ok(&import(
            dir.path(),
            &[
                vendor,
                file.to_str().unwrap(),
                "--into",
                "short",
                "--run",
                "r2",
                "--source-run",
                "Run 2",
                "--force",
            ],
        ));
        assert!(
            text.contains(&format!("lines 102-{} ", t0.len() + 1)),
            "{text}"
        );
    }
}

// ---------------------------------------------------------------- Arduino

/// Craig's free-2 run (raw volts, 0-10 V in steps of 1.22 mV) as a board
/// with a 13-bit ADC on a 10 V reference logs it: millis and two counts,
/// garbage while the link settles, one line cut in the middle of the log.
fn arduino_log() -> (String, Vec<f64>, Vec<f64>) {
    let (t, c) = read_run(&root().join("datasets/craig-2017/runs/free-2.csv"));
    let counts = |v: f64| (v / 10.0 * 8191.0).round();
    let mut s = String::from("\u{fffd}\u{fffd}x\n12,5\nTime_ms,Angle_ADC,Stretch_ADC\n");
    let mut angle = vec![];
    let mut stretch = vec![];
    for k in 0..t.len() {
        if k == 1000 {
            s.push_str("10010,49\n");
            continue;
        }
        let (a, r) = (counts(c["angle_V"][k]), counts(c["stretch_V"][k]));
        writeln!(s, "{},{a},{r}", (t[k] * 1000.0).round() as i64).unwrap();
        angle.push(a * 10.0 / 8191.0);
        stretch.push(r * 10.0 / 8191.0);
    }
    (s, angle, stretch)
}

#[test]
fn an_arduino_log_of_counts_becomes_volts_through_the_adc_and_fits_as_the_original() {
    let dir = tempfile::tempdir().unwrap();
    let ds = dataset_with_rig(dir.path(), "craig-2017");
    let file = dir.path().join("serial.txt");
    let (log, angle, stretch) = arduino_log();
    std::fs::write(&file, log).unwrap();
    // Counts need a conversion: its absence is an error saying which.
    let e = stderr_bad_input(&import(
        dir.path(),
        &[
            "arduino",
            file.to_str().unwrap(),
            "--into",
            ds.to_str().unwrap(),
            "--run",
            "free-2",
            "--map",
            "angle_V=2,stretch_V=3",
        ],
    ));
    assert!(e.contains("raw counts") && e.contains("--adc"), "{e}");
    let text = stdout_ok(&import(
        dir.path(),
        &[
            "arduino",
            file.to_str().unwrap(),
            "--into",
            ds.to_str().unwrap(),
            "--run",
            "free-2",
            "--map",
            "angle_V=Angle_ADC,stretch_V=3",
            "--adc",
            "13,10",
        ],
    ));
    assert!(
        text.contains("lines 1-2 (2 lines): corrupt line before the data"),
        "{text}"
    );
    assert!(
        text.contains("line 1004: corrupt line (2 fields where the log has 3)"),
        "{text}"
    );
    let (_, c) = read_run(&ds.join("runs/free-2.csv"));
    for (k, (a, r)) in angle.iter().zip(&stretch).enumerate() {
        assert!((c["angle_V"][k] - a).abs() < 1e-9 && (c["stretch_V"][k] - r).abs() < 1e-9);
    }
    stdout_ok(&springid(dir.path(), &["check", ds.to_str().unwrap()]));
    let original = fit(
        dir.path(),
        &root().join("datasets/craig-2017"),
        "truth",
        &["--runs", "free-2"],
    );
    let imported = fit(dir.path(), &ds, "truth", &["--runs", "free-2"]);
    assert_eq!(imported["converged"], true);
    // The same volts (to a count) less one sample, but times cut to
    // millis()' 1 ms (the original's carry microsecond jitter): the same
    // estimates within a few standard errors (k differs by 1.5 of them).
    for name in ["k", "Ft", "c_theta"] {
        let (a, se) = param(&original, name);
        let (b, se_b) = param(&imported, name);
        assert!(
            (a - b).abs() < 3.0 * se.max(se_b),
            "{name}: imported {b} +- {se_b} vs original {a} +- {se}"
        );
    }
}

// ---------------------------------------------------------------- csv

#[test]
fn a_csv_with_a_column_map_takes_units_from_its_headers_and_names_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let (t, c) = read_run(&root().join("datasets/craig-2017/runs/free-1.csv"));
    let mut s = String::from("t (ms),Position (mm),Angle (deg),note\n");
    for k in 0..t.len() {
        writeln!(
            s,
            "{:.0},{:.4},{:.4},ok",
            t[k] * 1000.0,
            c["stretch_m"][k] * 1000.0,
            c["angle_rad"][k].to_degrees()
        )
        .unwrap();
    }
    let file = dir.path().join("log.csv");
    std::fs::write(&file, &s).unwrap();
    let ds = dataset_with_rig(dir.path(), "craig-2017");
    stdout_ok(&import(
        dir.path(),
        &[
            "csv",
            file.to_str().unwrap(),
            "--into",
            ds.to_str().unwrap(),
            "--run",
            "free-1",
            "--map",
            "t=t,stretch=Position,angle=3",
        ],
    ));
    let (t1, c1) = read_run(&ds.join("runs/free-1.csv"));
    for k in 0..t.len() {
        // printed to the millisecond
        assert!((t1[k] - t[k]).abs() <= 0.5e-3 + 1e-12);
        assert!((c1["stretch_m"][k] - c["stretch_m"][k]).abs() <= 0.5e-7 + 1e-12);
        assert!((c1["angle_rad"][k] - c["angle_rad"][k]).abs() <= 0.5e-4f64.to_radians() + 1e-12);
    }
    stdout_ok(&springid(dir.path(), &["check", ds.to_str().unwrap()]));
    // A header without a unit, a column that is not there, a unit of the wrong kind.
    std::fs::write(&file, s.replacen("t (ms)", "t", 1)).unwrap();
    let e = stderr_bad_input(&import(
        dir.path(),
        &[
            "csv",
            file.to_str().unwrap(),
            "--into",
            "x",
            "--run",
            "r",
            "--map",
            "t=t,angle=3",
        ],
    ));
    assert!(
        e.contains("column 't' has no unit") && e.contains("t=1:s"),
        "{e}"
    );
    let e = stderr_bad_input(&import(
        dir.path(),
        &[
            "csv",
            file.to_str().unwrap(),
            "--into",
            "x",
            "--run",
            "r",
            "--map",
            "t=1:ms,angle=Theta",
        ],
    ));
    assert!(
        e.contains("no column 'Theta'") && e.contains("3: 'Angle (deg)'"),
        "{e}"
    );
    let e = stderr_bad_input(&import(
        dir.path(),
        &[
            "csv",
            file.to_str().unwrap(),
            "--into",
            "x",
            "--run",
            "r",
            "--map",
            "t=1:ms,angle=Position",
        ],
    ));
    assert!(e.contains("is in mm (a length)"), "{e}");
}

// ---------------------------------------------------------------- refusals and errors

#[test]
fn a_different_import_into_an_existing_run_is_refused_before_the_file_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a.csv");
    std::fs::write(&file, phyphox_csv(',', '.', 0)).unwrap();
    let args = [
        "phyphox",
        file.to_str().unwrap(),
        "--into",
        "ds",
        "--run",
        "r",
    ];
    stdout_ok(&import(dir.path(), &args));
    let before = std::fs::read(dir.path().join("ds/runs/r.csv")).unwrap();
    // The same import again: unchanged.
    let again = import(dir.path(), &args);
    stdout_ok(&again);
    assert!(String::from_utf8_lossy(&again.stderr).contains("unchanged"));
    // Another file, even one that cannot be read: refused first, nothing touched.
    let other = dir.path().join("garbage.csv");
    std::fs::write(&other, "not, a, phyphox, file\n").unwrap();
    let e = stderr_bad_input(&import(
        dir.path(),
        &[
            "phyphox",
            other.to_str().unwrap(),
            "--into",
            "ds",
            "--run",
            "r",
        ],
    ));
    assert!(
        e.contains("exists") && e.contains("nothing was read or written") && e.contains("--force"),
        "{e}"
    );
    assert_eq!(
        std::fs::read(dir.path().join("ds/runs/r.csv")).unwrap(),
        before
    );
}

#[test]
fn a_cell_that_is_not_a_number_is_an_error_naming_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let text = phyphox_csv(';', ',', 0);
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut cells: Vec<&str> = lines[10].split(';').collect();
    cells[3] = "oops";
    lines[10] = cells.join(";");
    let file = dir.path().join("bad.csv");
    std::fs::write(&file, lines.join("\n")).unwrap();
    let e = stderr_bad_input(&import(
        dir.path(),
        &[
            "phyphox",
            file.to_str().unwrap(),
            "--into",
            "ds",
            "--run",
            "r",
        ],
    ));
    assert!(
        e.contains("bad.csv:11") && e.contains("not a number"),
        "{e}"
    );
    assert!(!dir.path().join("ds/runs/r.csv").exists());
}

/// A phone swinging on Craig's rig, simulated by the truth model at 1 kHz
/// (c_theta = 0.012 N m s/rad, tau_c = 0.002 N m) and recorded by its
/// gyroscope at 100 Hz: the rate by central differences of the angle
/// (error below 1e-5 rad/s), a 0.004 rad/s bias and +-0.003 rad/s of
/// uniform pseudo-random noise, in phyphox's semicolon / decimal-comma layout.
fn simulated_gyroscope(dir: &Path) -> PathBuf {
    let sim = dir.join("sim.csv");
    stdout_ok(&springid(
        dir,
        &[
            "simulate",
            "--rig",
            root()
                .join("datasets/craig-2017/rig.toml")
                .to_str()
                .unwrap(),
            "--model",
            "truth",
            "--set",
            "c_r=0.15,c_theta=0.012,tau_c=0.002",
            "--initial",
            "theta=0.35",
            "--duration",
            "30",
            "--rate",
            "1000",
            "--out",
            sim.to_str().unwrap(),
        ],
    ));
    let (t, c) = read_run(&sim);
    let a = &c["angle_rad"];
    let mut s = String::from(
        "\"Time (s)\";\"Gyroscope x (rad/s)\";\"Gyroscope y (rad/s)\";\"Gyroscope z (rad/s)\";\"Absolute (rad/s)\"\n",
    );
    for k in (10..t.len() - 1).step_by(10) {
        let w = (a[k + 1] - a[k - 1]) / (t[k + 1] - t[k - 1]);
        // splitmix64 of the sample index: white, uniform in +-0.003
        let mut h = (k as u64).wrapping_add(0x9E37_79B9_7F4A_7C15);
        h = (h ^ (h >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h = (h ^ (h >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        h ^= h >> 31;
        let noise = 0.003 * ((h >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0);
        let z = w + 0.004 + noise;
        let row = format!(
            "{:.9E};{:.9E};{:.9E};{:.9E};{:.9E}",
            t[k],
            0.002 * noise,
            -0.001,
            z,
            z.abs()
        );
        s.push_str(&row.replace('.', ","));
        s.push('\n');
    }
    let file = dir.join("Raw Data.csv");
    std::fs::write(&file, s).unwrap();
    file
}

/// The rate alone does not show the bounce, yet on this rig (near the 2:1
/// resonance) the bounce trades energy with the swing, so the swing's decay
/// depends on the bounce's state at the first sample. The record starts
/// 10 ms after the release, when the bounce is already moving (r 3e-5 m
/// below the static stretch, r' = -0.006 m/s): holding that state at rest at
/// the static stretch biased c_theta 5 % low and tau_c 17 % high (0.01144 +-
/// 0.00005 and 0.00234 +- 0.00003, the same without noise or bias, and exact
/// when the true state is given). The fitter now estimates the bounce's
/// initial state of a rate record, and this test checks it recovers both the
/// damping and that state.
#[test]
fn a_phone_gyroscope_record_is_fitted_through_its_angular_rate() {
    let dir = tempfile::tempdir().unwrap();
    let file = simulated_gyroscope(dir.path());
    let ds = dataset_with_rig(dir.path(), "craig-2017");
    stdout_ok(&import(
        dir.path(),
        &[
            "phyphox",
            file.to_str().unwrap(),
            "--into",
            ds.to_str().unwrap(),
            "--run",
            "phone",
        ],
    ));
    let summary = stdout_ok(&springid(
        dir.path(),
        &["check", ds.to_str().unwrap(), "--json"],
    ));
    assert!(summary.contains("theta_dot_rad_s"), "{summary}");
    // Only the swing is seen: fit its damping with the rest held, the
    // gyroscope's bias as a sensor offset.
    let f = fit(
        dir.path(),
        &ds,
        "truth",
        &["--free", "c_theta,tau_c", "--fix", "c_r=0.15", "--offsets"],
    );
    assert_eq!(f["converged"], true);
    assert!(
        f["warnings"]
            .to_string()
            .contains("initial r and rate are estimated"),
        "{}",
        f["warnings"]
    );
    // The bounce's state at the first sample (t = 0.01 s) against the
    // simulation's: its amplitude is about 6.5 mm and its peak speed 0.06 m/s,
    // so 2 % of those scales.
    let (ts, sim) = read_run(&dir.path().join("sim.csv"));
    let k = ts.iter().position(|&t| (t - 0.01).abs() < 1e-9).unwrap();
    let r_true = sim["stretch_m"][k];
    let r_dot_true = (sim["stretch_m"][k + 1] - sim["stretch_m"][k - 1]) / (ts[k + 1] - ts[k - 1]);
    let init = &f["initial_states"]["phone"];
    let (r0, r_dot0) = (init["r"].as_f64().unwrap(), init["r_dot"].as_f64().unwrap());
    assert!((r0 - r_true).abs() < 1.3e-4, "r0 {r0}, simulated {r_true}");
    assert!(
        (r_dot0 - r_dot_true).abs() < 1.2e-3,
        "r_dot0 {r_dot0}, simulated {r_dot_true}"
    );
    let (c_theta, se) = param(&f, "c_theta");
    assert!(
        (c_theta - 0.012).abs() < 3.0 * se + 2e-4,
        "c_theta {c_theta} +- {se}"
    );
    let (tau_c, se) = param(&f, "tau_c");
    assert!(
        (tau_c - 0.002).abs() < 3.0 * se + 2e-4,
        "tau_c {tau_c} +- {se}"
    );
}
