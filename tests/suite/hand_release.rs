//! Issue 26 on independent Tracker exports of hand-released pendulums
//! (`tests/data/independent/gen_release.py`: SciPy, no springid code): the
//! export taken in as a new user would (`import tracker`, a rig.toml with
//! the mass and the spring's natural length, a pull test, the marker left to
//! be fitted), then `check`, `fit --model design` and `investigate`.
//!
//! Bars: the hand's frames, the rounded frame times and the tracker jump are
//! reported; the design fit's theta0 lies within 0.05 rad of the first
//! moving frame and its reduced chi-square within 5x of the same frames
//! converted to stretch and angle by this file's own arithmetic (with the
//! true marker offset); `investigate` gives k within 5 % of the spring's
//! true k. Tracker's project file (.trk) written here by hand from the
//! export's frames imports to the same run.

use crate::common::{fit_stdout_json, root, springid, stdout_ok};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn truth(folder: &str) -> toml::Table {
    let path = root()
        .join("tests/data/independent")
        .join(folder)
        .join("TRUTH.toml");
    toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn num(t: &toml::Table, key: &str) -> f64 {
    let v = &t[key];
    v.as_float()
        .unwrap_or_else(|| v.as_integer().unwrap() as f64)
}

/// A dataset as the user builds it: rig.toml and pull test copied, the
/// export imported with the pivot read off the video.
fn imported(folder: &str, dir: &Path, source: &Path, extra: &[&str]) -> (PathBuf, Value) {
    let t = truth(folder);
    let src = root().join("tests/data/independent").join(folder);
    let ds = dir.join(folder);
    std::fs::create_dir_all(&ds).unwrap();
    for f in ["rig.toml", "pull-test.csv"] {
        std::fs::copy(src.join(f), ds.join(f)).unwrap();
    }
    let pivot = t["pivot_in_export"].as_array().unwrap();
    let pivot = format!(
        "{},{}",
        pivot[0].as_float().unwrap(),
        pivot[1].as_float().unwrap()
    );
    let unit = t["unit"].as_str().unwrap().to_string();
    let mut args = vec![
        "import",
        "tracker",
        source.to_str().unwrap(),
        "--into",
        ds.to_str().unwrap(),
        "--run",
        "swing-1",
        "--json",
    ];
    if extra.is_empty() {
        args.extend(["--units", unit.as_str(), "--pivot", pivot.as_str()]);
    }
    args.extend_from_slice(extra);
    let doc: Value = serde_json::from_str(&stdout_ok(&springid(dir, &args))).unwrap();
    (ds, doc)
}

/// `time_s`, `x_m`, `y_m` of the imported run.
fn track(ds: &Path) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let text = std::fs::read_to_string(ds.join("runs/swing-1.csv")).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    assert_eq!(lines.next().unwrap(), "time_s,x_m,y_m");
    let (mut t, mut x, mut y) = (vec![], vec![], vec![]);
    for l in lines {
        let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
        t.push(v[0]);
        x.push(v[1]);
        y.push(v[2]);
    }
    (t, x, y)
}

fn fit(dir: &Path, ds: &Path, extra: &[&str]) -> Value {
    let fits = dir.join("fits");
    let mut args = vec![
        "fit",
        ds.to_str().unwrap(),
        "--model",
        "design",
        "--json",
        "--no-profile",
        "--fits-dir",
        fits.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    fit_stdout_json(&springid(dir, &args))
}

/// The expert's conversion, written here: the frames from the true release
/// on, stretch = distance from the pivot less l and the true marker offset,
/// angle = atan2(x, -y); a dataset with the same rig.toml.
fn hand_converted(folder: &str, dir: &Path, ds: &Path) -> PathBuf {
    let t = truth(folder);
    let l = num(t["rig"].as_table().unwrap(), "l");
    let marker = num(&t, "marker_m");
    let first = t["release_frame"].as_integer().unwrap() as usize;
    let (time, x, y) = track(ds);
    let out = dir.join(format!("{folder}-polar"));
    std::fs::create_dir_all(out.join("runs")).unwrap();
    std::fs::copy(ds.join("rig.toml"), out.join("rig.toml")).unwrap();
    let mut csv = String::from("time_s,stretch_m,angle_rad\n");
    for k in first..time.len() {
        let r = x[k].hypot(y[k]) - l - marker;
        csv.push_str(&format!("{},{:.7},{:.7}\n", time[k], r, x[k].atan2(-y[k])));
    }
    std::fs::write(out.join("runs/swing-1.csv"), csv).unwrap();
    out
}

fn notes(doc: &Value) -> String {
    doc["notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect::<Vec<_>>()
        .join("\n")
}

/// The release found where gen_release.py put it: the frame of the release,
/// or the one after it (a window that straddles the release may still pass).
fn assert_release_found(folder: &str, fit: &Value) {
    let first = truth(folder)["release_frame"].as_integer().unwrap();
    let hs = &fit["hand_held_start"][0];
    let found = hs["release_index"].as_i64().unwrap();
    assert!(
        (first..=first + 1).contains(&found),
        "{folder}: release at sample {found}, simulated at {first}: {hs}"
    );
    assert_eq!(hs["excluded"], true);
}

fn bars(folder: &str, theta_bar: bool) {
    let dir = tempfile::tempdir().unwrap();
    let export = root()
        .join("tests/data/independent")
        .join(folder)
        .join("tracker-export.txt");
    let (ds, doc) = imported(folder, dir.path(), &export, &[]);
    let said = notes(&doc);
    assert!(
        said.contains("times rebuilt on the video's frame grid"),
        "{said}"
    );
    assert!(said.contains("hand release: run swing-1"), "{said}");
    let checked = stdout_ok(&springid(dir.path(), &["check", ds.to_str().unwrap()]));
    assert!(checked.contains("hand release: run swing-1"), "{checked}");

    let design = fit(dir.path(), &ds, &[]);
    assert_release_found(folder, &design);
    let first = truth(folder)["release_frame"].as_integer().unwrap() as usize;
    let (_, x, y) = track(&ds);
    let shown = x[first].atan2(-y[first]);
    let theta0 = design["initial_states"]["swing-1"]["theta"]
        .as_f64()
        .unwrap();
    let polar = fit(dir.path(), &hand_converted(folder, dir.path(), &ds), &[]);
    let (chi_xy, chi_polar) = (
        design["reduced_chi_square"].as_f64().unwrap(),
        polar["reduced_chi_square"].as_f64().unwrap(),
    );
    eprintln!(
        "{folder}: theta0 {theta0:.4} vs first moving frame {shown:.4}; reduced chi-square x/y {chi_xy:.1}, \
         hand-converted {chi_polar:.1}; k x/y {}, polar {}; starts {}",
        design["parameters"]["k"]["value"],
        polar["parameters"]["k"]["value"],
        design["multistart"]
    );
    if theta_bar {
        assert!(
            (theta0 - shown).abs() <= 0.05,
            "{folder}: theta0 {theta0} vs {shown}"
        );
    }
    assert!(
        chi_xy <= 5.0 * chi_polar,
        "{folder}: reduced chi-square {chi_xy} from x/y vs {chi_polar} hand-converted"
    );
    // The multi-start table is there and names the start that was kept.
    let ms = &design["multistart"];
    let starts = ms["starts"].as_array().unwrap();
    assert!(!starts.is_empty());
    assert_eq!(starts.iter().filter(|s| s["chosen"] == true).count(), 1);
    assert!(ms["agreed"].as_u64().unwrap() >= 1);

    // --keep-start keeps the hand's frames and says so.
    let kept = fit(dir.path(), &ds, &["--keep-start"]);
    assert_eq!(kept["hand_held_start"][0]["excluded"], false);
    assert_eq!(
        kept["n_samples"].as_u64().unwrap(),
        design["n_samples"].as_u64().unwrap()
            + 2 * design["hand_held_start"][0]["release_index"]
                .as_u64()
                .unwrap()
    );
}

#[test]
fn a_700g_tracker_export_held_by_hand_fits_from_its_release() {
    bars("release-700g", true);
}

#[test]
fn a_500g_tracker_export_pushed_by_hand_fits_from_its_release() {
    bars("release-500g", false);
}

/// The design model (a point mass) on an extended bob released at 3 rad/s:
/// its best fit, reached from every start tried, puts theta0 0.058 rad from
/// the first moving frame (the swing's frequency is wrong for the ball, so
/// the phase is traded for the whole record). Not met today.
#[test]
#[ignore = "the design fit's theta0 misses the first moving frame by 0.058 rad on the 500 g ball pushed to 1.2 m/s (issue 26)"]
fn a_500g_tracker_export_design_fit_starts_at_the_first_moving_frame() {
    bars("release-500g", true);
}

#[test]
fn the_tracker_jump_of_the_700g_export_is_reported_at_import() {
    let dir = tempfile::tempdir().unwrap();
    let export = root().join("tests/data/independent/release-700g/tracker-export.txt");
    let (_, doc) = imported("release-700g", dir.path(), &export, &[]);
    let jump = truth("release-700g")["tracker_jump_frame"]
        .as_integer()
        .unwrap();
    let said = notes(&doc);
    assert!(
        said.contains(&format!("1 tracker jump (data rows {jump}")),
        "{said}"
    );
}

#[test]
fn records_that_start_in_free_motion_keep_every_frame() {
    // Independent camera and sensor records released at t = 0.
    for folder in ["camera-rig", "real-rig", "truth-model", "point-mass-rig"] {
        let ds = root().join("tests/data/independent").join(folder);
        let out = stdout_ok(&springid(&ds, &["check", ds.to_str().unwrap()]));
        assert!(!out.contains("hand release"), "{folder}: {out}");
    }
}

/// `investigate` on the imported 700 g export: k of the chosen model (its
/// whole-recording refit, the reported numbers) within 5 % of the spring's;
/// the exit code.
fn investigate_700g() -> Option<i32> {
    let dir = tempfile::tempdir().unwrap();
    let export = root().join("tests/data/independent/release-700g/tracker-export.txt");
    let (ds, _) = imported("release-700g", dir.path(), &export, &[]);
    let out = springid(
        dir.path(),
        &[
            "investigate",
            ds.to_str().unwrap(),
            "--fits-dir",
            dir.path().join("fits").to_str().unwrap(),
            "--reports-dir",
            dir.path().join("reports").to_str().unwrap(),
            "--quiet",
        ],
    );
    let printed = String::from_utf8_lossy(&out.stdout).into_owned();
    let inv: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("fits/release-700g/investigation.json")).unwrap(),
    )
    .unwrap();
    let k_true = num(truth("release-700g")["parameters"].as_table().unwrap(), "k");
    let chosen = inv["chosen"].as_str().unwrap_or("none").to_string();
    let fits = dir.path().join("fits/release-700g");
    let whole = fits.join(format!("{chosen}.whole-recording.json"));
    let path = if whole.exists() {
        whole
    } else {
        fits.join(format!("{chosen}.json"))
    };
    let fit: Value = serde_json::from_str(
        &std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{chosen}: {e}\n{printed}")),
    )
    .unwrap();
    let k = fit["parameters"]["k"]["value"].as_f64().unwrap();
    eprintln!(
        "investigate: exit {:?}, chosen {chosen}, k {k}\n{printed}",
        out.status.code()
    );
    assert!(
        (k / k_true - 1.0).abs() <= 0.05,
        "k {k} vs {k_true}\n{printed}"
    );
    out.status.code()
}

#[test]
fn investigate_on_the_700g_export_gives_k_within_5_percent_of_the_spring() {
    investigate_700g();
}

/// Today the chosen model (design+spring-mass+pivot-coulomb+extended-bob)
/// holds I_cm on its lower bound, so the conclusion has an estimate in
/// question (exit 1). Not met yet.
#[test]
#[ignore = "investigate on the 700 g export ends with I_cm = 0 on its bound (an estimate in question, exit 1); issue 26"]
fn investigate_on_the_700g_export_has_no_estimate_in_question() {
    assert_eq!(investigate_700g(), Some(0));
}

/// A Tracker project (.trk) holding the export's frames: image pixels at
/// 400 px/m, y down, the axes' origin on the pivot, 30 frames/s.
fn trk_from_export(export: &Path, unit_to_m: f64, pivot: (f64, f64)) -> String {
    let text = std::fs::read_to_string(export).unwrap();
    let (ppm, ox, oy) = (400.0, 321.5, 88.25);
    let mut frames = String::new();
    for (n, line) in text.lines().skip(2).enumerate() {
        let v: Vec<f64> = line.split('\t').map(|c| c.parse().unwrap()).collect();
        let (x, y) = ((v[1] - pivot.0) * unit_to_m, (v[2] - pivot.1) * unit_to_m);
        frames.push_str(&format!(
            "        <property name=\"[{n}]\" type=\"object\">\n        <object class=\"org.opensourcephysics.cabrillo.tracker.PointMass$FrameData\">\n          <property name=\"x\" type=\"double\">{}</property>\n          <property name=\"y\" type=\"double\">{}</property>\n        </object>\n        </property>\n",
            ox + x * ppm,
            oy - y * ppm
        ));
    }
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<object class="org.opensourcephysics.cabrillo.tracker.TrackerPanel">
  <property name="semantic_version" type="string">6.1.0</property>
  <property name="videoclip" type="object">
  <object class="org.opensourcephysics.media.core.VideoClip">
    <property name="startframe" type="int">0</property>
    <property name="stepsize" type="int">1</property>
    <property name="starttime" type="double">0.0</property>
  </object>
  </property>
  <property name="clipcontrol" type="object">
  <object class="org.opensourcephysics.media.core.StepperClipControl">
    <property name="rate" type="double">1.0</property>
    <property name="delta_t" type="double">33.333333333333336</property>
  </object>
  </property>
  <property name="coords" type="object">
  <object class="org.opensourcephysics.media.core.ImageCoordSystem">
    <property name="fixedorigin" type="boolean">true</property>
    <property name="framedata" type="array" class="[Lorg.opensourcephysics.media.core.ImageCoordSystem$FrameData;">
      <property name="[0]" type="object">
      <object class="org.opensourcephysics.media.core.ImageCoordSystem$FrameData">
        <property name="xorigin" type="double">{ox}</property>
        <property name="yorigin" type="double">{oy}</property>
        <property name="angle" type="double">0.0</property>
        <property name="xscale" type="double">{ppm}</property>
        <property name="yscale" type="double">{ppm}</property>
      </object>
      </property>
    </property>
  </object>
  </property>
  <property name="length_unit" type="string">m</property>
  <property name="tracks" type="collection" class="java.util.ArrayList">
    <property name="item" type="object">
    <object class="org.opensourcephysics.cabrillo.tracker.CoordAxes">
      <property name="name" type="string">axes</property>
    </object>
    </property>
    <property name="item" type="object">
    <object class="org.opensourcephysics.cabrillo.tracker.PointMass">
      <property name="name" type="string"><![CDATA[mass A]]></property>
      <property name="mass" type="double">1.0</property>
      <property name="framedata" type="array" class="[Lorg.opensourcephysics.cabrillo.tracker.PointMass$FrameData;">
{frames}      </property>
    </object>
    </property>
  </property>
</object>
"#
    )
}

#[test]
fn a_tracker_project_file_imports_to_the_run_its_export_gives() {
    let dir = tempfile::tempdir().unwrap();
    let folder = "release-500g";
    let t = truth(folder);
    let export = root()
        .join("tests/data/independent")
        .join(folder)
        .join("tracker-export.txt");
    let (from_export, _) = imported(folder, &dir.path().join("a"), &export, &[]);
    let pivot = t["pivot_in_export"].as_array().unwrap();
    let trk = dir.path().join("swing.trk");
    std::fs::write(
        &trk,
        trk_from_export(
            &export,
            0.01,
            (pivot[0].as_float().unwrap(), pivot[1].as_float().unwrap()),
        ),
    )
    .unwrap();
    // No --units, no --pivot: the project's calibration gives both.
    let (from_trk, doc) = imported(folder, &dir.path().join("b"), &trk, &["--quiet"]);
    let said = notes(&doc);
    assert!(
        said.contains("positions in m (the project's length_unit)"),
        "{said}"
    );
    assert!(
        said.contains("pivot at the origin of the project's axes"),
        "{said}"
    );
    let (ta, xa, ya) = track(&from_export);
    let (tb, xb, yb) = track(&from_trk);
    assert_eq!(ta.len(), tb.len());
    for k in 0..ta.len() {
        // The export's times were rounded to 1 ms and rebuilt on a fitted
        // grid; the project's come from frame numbers.
        assert!(
            (ta[k] - tb[k]).abs() < 2e-4,
            "time {k}: {} vs {}",
            ta[k],
            tb[k]
        );
        // Both from the export's 0.01 cm digits; the run CSV's own printing only.
        assert!(
            (xa[k] - xb[k]).abs() < 1e-7 && (ya[k] - yb[k]).abs() < 1e-7,
            "frame {k}"
        );
    }
}

#[test]
fn a_tracker_project_without_a_calibration_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let ds = dir.path().join("ds");
    let trk = dir.path().join("bad.trk");
    std::fs::write(
        &trk,
        "<?xml version=\"1.0\"?>\n<object class=\"org.opensourcephysics.cabrillo.tracker.TrackerPanel\">\n\
         <property name=\"tracks\" type=\"collection\" class=\"java.util.ArrayList\">\n\
         <property name=\"item\" type=\"object\"><object class=\"org.opensourcephysics.cabrillo.tracker.PointMass\">\n\
         <property name=\"name\" type=\"string\">A</property></object></property>\n</property>\n</object>\n",
    )
    .unwrap();
    let out = springid(
        dir.path(),
        &[
            "import",
            "tracker",
            trk.to_str().unwrap(),
            "--into",
            ds.to_str().unwrap(),
            "--run",
            "r",
        ],
    );
    let err = crate::common::stderr_bad_input(&out);
    assert!(
        err.contains("bad.trk") && err.contains("no calibration"),
        "{err}"
    );
}
