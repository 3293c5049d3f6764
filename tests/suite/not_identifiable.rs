//! Records with nothing to identify (pure noise; a bob that never moves)
//! end with "not identifiable from these data" and exit code 1, and no
//! interval is printed.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::process::Command;

const RIG: &str = r#"name = "still-rig"
description = "a test"
[rig]
mass_kg = 1.815
spring_mass_kg = 0.1445
unstretched_length_m = 0.333
gravity_m_s2 = 9.81
[nominal]
k_N_per_m = 172.8
pretension_N = 5.71
"#;

/// Two 60 s runs at 100 Hz: the static stretch and zero angle plus Gaussian
/// noise of the given sd (0: exactly constant).
fn dataset(stretch_sd: f64, angle_sd: f64) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("runs")).unwrap();
    std::fs::write(dir.path().join("rig.toml"), RIG).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let unit = Normal::new(0.0, 1.0).unwrap();
    for name in ["free-1", "free-2"] {
        let mut s = String::from("time_s,stretch_m,angle_rad\n");
        for k in 0..6001 {
            s.push_str(&format!(
                "{:.2},{:.7},{:.7}\n",
                k as f64 * 0.01,
                0.0735 + stretch_sd * unit.sample(&mut rng),
                angle_sd * unit.sample(&mut rng)
            ));
        }
        std::fs::write(dir.path().join(format!("runs/{name}.csv")), s).unwrap();
    }
    dir
}

fn springid(args: &[&str], dir: &std::path::Path) -> (Option<i32>, String, String) {
    let out_dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_springid"))
        .args(args)
        .arg(dir)
        .arg("--fits-dir")
        .arg(out_dir.path())
        .args(if args[0] == "investigate" {
            vec![
                "--reports-dir".to_string(),
                out_dir.path().display().to_string(),
            ]
        } else {
            vec![]
        })
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn pure_noise_and_motionless_records_are_not_identifiable() {
    let noise = dataset(3e-4, 2e-3);
    let still = dataset(0.0, 0.0);
    let cases: Vec<(&tempfile::TempDir, Vec<&str>)> = vec![
        (&noise, vec!["fit"]),
        (&noise, vec!["investigate"]),
        (
            &still,
            vec!["fit", "--noise", "stretch_m=3e-4,angle_rad=2e-3"],
        ),
    ];
    for (dir, args) in cases {
        let (code, stdout, stderr) = springid(&args, dir.path());
        assert_eq!(code, Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains("not identifiable from these data"),
            "{args:?}: {stderr}"
        );
        assert!(!stdout.contains("95%"), "{args:?}: {stdout}");
    }
}
