//! rig.toml `[limits]`: the sensors' measuring ranges, read into SI units and
//! validated with errors that name the file and the key.

use springid::data::{load_dataset, load_rig, DatasetErrors};

const RIG: &str = r#"name = "test-rig"
[rig]
mass_kg = 1.815
unstretched_length_m = 0.333
gravity_m_s2 = 9.81
"#;

fn rig_with(limits: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rig.toml");
    std::fs::write(&path, format!("{RIG}{limits}")).unwrap();
    (dir, path)
}

fn errors(limits: &str) -> Vec<String> {
    let (_dir, path) = rig_with(limits);
    match load_rig(&path) {
        Ok(_) => panic!("expected errors for {limits}"),
        Err(DatasetErrors(es)) => es.iter().map(|e| e.to_string()).collect(),
    }
}

#[test]
fn limits_are_read_in_si_units() {
    let (_dir, path) = rig_with(
        "[limits.angle]\nmin = -25.0\nmax = 25.0\nunit = \"deg\"\n\
         [limits.stretch]\nmin = 0\nmax = 160\nunit = \"mm\"\n",
    );
    let rig = load_rig(&path).unwrap();
    let a = rig.limits.angle.unwrap();
    let s = rig.limits.stretch.unwrap();
    assert!(
        (a.min + 25f64.to_radians()).abs() < 1e-15 && (a.max - 25f64.to_radians()).abs() < 1e-15
    );
    assert_eq!((s.min, s.max), (0.0, 0.16));
    assert!(s.contains(0.16) && !s.contains(0.1600001));
    // Optional: a rig without the table has no limits.
    let (_d2, plain) = rig_with("");
    let rig = load_rig(&plain).unwrap();
    assert!(rig.limits.angle.is_none() && rig.limits.stretch.is_none());
}

#[test]
fn the_shipped_rig_declares_the_potentiometer_and_ultrasonic_ranges() {
    let ds = load_dataset(std::path::Path::new("datasets/craig-2017")).unwrap();
    let a = ds.limits.angle.unwrap();
    assert!((a.max - 25f64.to_radians()).abs() < 1e-15);
    assert_eq!(ds.limits.stretch.unwrap().max, 0.16);
}

#[test]
fn bad_limits_name_the_file_and_key() {
    let es = errors("[limits.angle]\nmin = -25\nmax = 25\nunit = \"mm\"\n");
    assert!(
        es.iter()
            .any(|e| e.contains("rig.toml") && e.contains("limits.angle.unit")),
        "{es:?}"
    );
    let es = errors("[limits.stretch]\nmin = 160\nmax = 0\nunit = \"mm\"\n");
    assert!(
        es.iter()
            .any(|e| e.contains("limits.stretch") && e.contains("min < max")),
        "{es:?}"
    );
    let es = errors("[limits.stretch]\nmin = -10\nmax = -1\nunit = \"mm\"\n");
    assert!(
        es.iter().any(|e| e.contains("limits.stretch.max")),
        "{es:?}"
    );
    let es = errors("[limits.angle]\nmin = -25\nmax = 25\nunit = \"deg\"\nspan = 3\n");
    assert!(es.iter().any(|e| e.contains("span")), "{es:?}");
    let es = errors("[limits.angle]\nmax = 25\nunit = \"deg\"\n");
    assert!(es.iter().any(|e| e.contains("min")), "{es:?}");
}
