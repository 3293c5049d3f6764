//! The resonance analysis against independent checks: band edges against
//! brute-force simulation of the full nonlinear model, predicted and measured
//! exchange periods against the noise-free truth of datasets/craig-2017
//! (TRUTH.toml, which only tests read), a rig far from 2:1, the JSON layout
//! and the refusal to overwrite.

use serde_json::Value;
use springid::data::load_dataset;
use springid::model::SpringPendulum;
use springid::resonance::exchange::{self, ExchangeOptions};
use springid::resonance::fitfile::read_fit;
use springid::resonance::floquet::{self, Damping};
use springid::resonance::{analyse, input_from_dataset, simulate_states};
use springid::sim::{simulate, Tolerances};
use std::process::Command;

/// Largest |theta| of the full nonlinear model released at rest from rs + a
/// with a tiny swing seed, over `duration` seconds.
fn brute_force_swing(model: &SpringPendulum, p: &[f64], a: f64, seed: f64, duration: f64) -> f64 {
    let rs = model.static_stretch(p);
    let n = (duration * 50.0) as usize;
    let times: Vec<f64> = (0..=n).map(|i| i as f64 / 50.0).collect();
    let tol = Tolerances {
        rtol: 1e-11,
        atol: 1e-16,
        max_steps: 50_000_000,
        ..Tolerances::default()
    };
    let traj = simulate(model, p, &[rs + a, seed, 0.0, 0.0], 0.0, &times, &tol, None).unwrap();
    traj.series(1).iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

fn check_edges_by_brute_force(model: &SpringPendulum, p: &[f64], amplitudes: &[f64]) {
    let seed = 1e-7;
    let undamped = floquet::band_parameters(model, p, Damping::Undamped);
    for &a in amplitudes {
        let band = floquet::mass_band(model, p, a, Damping::Undamped)
            .unwrap()
            .expect("an undamped band exists at every amplitude");
        let mut edges = vec![(band.hi, -1.0)];
        if !band.slack_limited {
            edges.push((band.lo, 1.0));
        }
        for (edge, inward) in edges {
            let inside = edge * (1.0 + inward * 0.02);
            let outside = edge * (1.0 - inward * 0.02);
            // Long enough for the inside growth rate to multiply the seed by e^8.
            let rate =
                floquet::swing_monodromy(model, &floquet::with_mass(model, &undamped, inside), a)
                    .unwrap()
                    .growth_rate();
            assert!(
                rate > 0.0,
                "a = {a}: {inside} kg is not unstable by Floquet"
            );
            let duration = (8.0 / rate).min(900.0);
            let grown = brute_force_swing(
                model,
                &floquet::with_mass(model, &undamped, inside),
                a,
                seed,
                duration,
            );
            let stayed = brute_force_swing(
                model,
                &floquet::with_mass(model, &undamped, outside),
                a,
                seed,
                duration,
            );
            assert!(
                grown > 100.0 * seed,
                "a = {a} m, edge {edge} kg: 2% inside ({inside} kg) the swing only reached {grown} in {duration} s"
            );
            assert!(
                stayed < 10.0 * seed,
                "a = {a} m, edge {edge} kg: 2% outside ({outside} kg) the swing reached {stayed} in {duration} s"
            );
        }
    }
}

#[test]
fn band_edges_agree_with_brute_force_simulation_on_the_craig_rig() {
    // Spring mass, pre-tension and a stiffening spring (TRUTH.toml's k3).
    let model = SpringPendulum::from_name("truth+spring-cubic").unwrap();
    let p = [
        171.4, 5.83, 0.0, 0.0, 0.0, 230.0, 1.815, 0.1445, 0.333, 9.81,
    ];
    check_edges_by_brute_force(&model, &p, &[0.01, 0.02, 0.045]);
}

#[test]
fn band_edges_agree_with_brute_force_simulation_on_another_rig() {
    // A longer, softer spring with a lighter bob: m* = (k l - Ft)/(3 g) - m_s/2 = 0.927 kg.
    let model = SpringPendulum::from_name("design+spring-mass").unwrap();
    let p = [60.0, 2.0, 1.0, 0.05, 0.5, 9.81];
    let m_star = floquet::resonant_mass(&model, &p).unwrap();
    assert!((m_star - ((60.0 * 0.5 - 2.0) / (3.0 * 9.81) - 0.025)).abs() < 1e-9);
    check_edges_by_brute_force(&model, &p, &[0.015, 0.04]);
}

fn truth() -> toml::Value {
    std::fs::read_to_string("datasets/craig-2017/TRUTH.toml")
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn predicted_and_measured_exchange_periods_match_the_noise_free_truth_on_craig_2017() {
    let truth = truth();
    let tp = &truth["parameters"];
    let f = |t: &toml::Value, k: &str| t[k].as_float().unwrap();
    let truth_model = SpringPendulum::from_name("truth+spring-cubic").unwrap();
    let truth_p = [
        f(tp, "k_N_per_m"),
        f(tp, "pretension_N"),
        f(tp, "c_r_N_s_per_m"),
        f(tp, "c_theta_N_m_s_per_rad"),
        f(tp, "tau_c_N_m"),
        f(tp, "k3_N_per_m3"),
        1.815,
        0.1445,
        0.333,
        9.81,
    ];

    let ds = load_dataset(std::path::Path::new("datasets/craig-2017")).unwrap();
    let fitted = read_fit(std::path::Path::new(
        "fits/craig-2017/truth+spring-cubic+stretch-latency.json",
    ))
    .unwrap();
    let (input, _) = input_from_dataset(&ds, &fitted, &[0.02], 0);
    let result = analyse(&input).unwrap();

    let mut compared = 0;
    for run in &ds.runs {
        let tr = &truth["runs"][&run.name];
        let x0 = [
            f(tr, "r0_m"),
            f(tr, "theta0_rad"),
            f(tr, "r_dot0_m_s"),
            f(tr, "theta_dot0_rad_s"),
        ];
        let states = simulate_states(&truth_model, &truth_p, &x0, &run.time_s).unwrap();
        let big_m = 1.815 + 0.1445 / 3.0;
        let opts = ExchangeOptions {
            omega_theta: truth_model.linear_frequencies(&truth_p).1,
            c_r: truth_p[2],
            big_m,
            release: x0,
            noise_energy_j: 0.0,
        };
        let true_trace = exchange::analyse(&truth_model, &truth_p, &states, &opts);
        let Some(out) = result.report.runs.iter().find(|r| r.run == run.name) else {
            continue;
        };
        let Some((true_period, _, _)) = true_trace.period else {
            assert!(
                out.exchange_period_s.predicted.is_none()
                    || out.exchange_period_s.measured.is_none(),
                "{}: the truth shows no exchange maxima but the tool reports both periods",
                run.name
            );
            continue;
        };
        let predicted = out.exchange_period_s.predicted.as_ref().unwrap().value;
        let measured = out.exchange_period_s.measured.as_ref().unwrap().value;
        let dp = (predicted - true_period).abs() / true_period;
        let dm = (measured - true_period).abs() / true_period;
        eprintln!(
            "{}: truth {true_period:.3} s, predicted {predicted:.3} s ({:+.2}%), measured {measured:.3} s ({:+.2}%)",
            run.name,
            100.0 * (predicted - true_period) / true_period,
            100.0 * (measured - true_period) / true_period
        );
        assert!(
            dp < 0.03,
            "{}: predicted {predicted} s vs truth {true_period} s",
            run.name
        );
        assert!(
            dm < 0.05,
            "{}: measured {measured} s vs truth {true_period} s",
            run.name
        );
        assert_eq!(
            out.exchange, true_trace.evidence.exchange,
            "{}: exchange verdict differs from the truth's",
            run.name
        );
        compared += 1;
    }
    assert!(
        compared >= 3,
        "only {compared} runs had exchange maxima in the truth"
    );
}

fn springid(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_springid"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn a_rig_far_from_two_to_one_shows_no_exchange() {
    for mass in ["m=1.2", "m=3.0"] {
        let out = springid(&[
            "resonance",
            "--rig",
            "datasets/craig-2017/rig.toml",
            "--set",
            mass,
            "--amplitudes",
            "0.01,0.02",
            "--json",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        let runs = v["runs"].as_array().unwrap();
        assert_eq!(runs.len(), 2);
        for run in runs {
            assert_eq!(run["exchange"], false, "{mass}: {run}");
        }
        for band in v["mass_band_kg"].as_array().unwrap() {
            assert_eq!(band["rig_mass_inside"], false, "{mass}: {band}");
        }
    }
    // At the resonant mass the same releases do exchange.
    let out = springid(&[
        "resonance",
        "--rig",
        "datasets/craig-2017/rig.toml",
        "--set",
        "m=1.689",
        "--amplitudes",
        "0.02",
        "--json",
    ]);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["runs"][0]["exchange"], true, "{}", v["runs"][0]);
}

#[test]
fn json_follows_the_schema_and_results_are_not_overwritten_unasked() {
    let dir = tempfile::tempdir().unwrap();
    let fits = dir.path().join("fits");
    std::fs::create_dir_all(fits.join("craig-2017")).unwrap();
    for f in [
        "investigation.json",
        "truth+spring-cubic+stretch-latency.json",
    ] {
        std::fs::copy(
            format!("fits/craig-2017/{f}"),
            fits.join("craig-2017").join(f),
        )
        .unwrap();
    }
    let fits_arg = fits.to_str().unwrap();
    let reports = dir.path().join("reports");
    let reports_arg = reports.to_str().unwrap();
    let args = [
        "resonance",
        "datasets/craig-2017",
        "--fits-dir",
        fits_arg,
        "--reports-dir",
        reports_arg,
        "--amplitudes",
        "0.01,0.02,0.04",
    ];
    let out = springid(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_str(
        &std::fs::read_to_string(fits.join("craig-2017/resonance.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(v["schema_version"], 1);
    assert_eq!(v["kind"], "resonance");
    let mu = &v["mu_star_kg"];
    let (value, se) = (
        mu["value"].as_f64().unwrap(),
        mu["std_err"].as_f64().unwrap(),
    );
    let ci = mu["ci95"].as_array().unwrap();
    assert!(ci[0].as_f64().unwrap() < value && value < ci[1].as_f64().unwrap() && se > 0.0);
    assert_eq!(mu["unit"], "kg");
    let bands = v["mass_band_kg"].as_array().unwrap();
    assert_eq!(bands.len(), 3);
    for b in bands {
        assert!(b["amplitude_m"].is_number() && b["slack_limited"].is_boolean());
        assert!(b["lo"]["value"].as_f64().unwrap() < b["hi"]["value"].as_f64().unwrap());
    }
    for run in v["runs"].as_array().unwrap() {
        assert!(run["run"].is_string() && run["exchange"].is_boolean());
        assert!(run["exchange_period_s"].get("predicted").is_some());
        assert!(run["exchange_period_s"].get("measured").is_some());
        assert!(run["max_swing_rad"].get("predicted").is_some());
        assert!(run["max_swing_rad"].get("measured").is_some());
    }
    // The committed result regenerates (same numbers, same inputs).
    let committed: Value =
        serde_json::from_str(&std::fs::read_to_string("fits/craig-2017/resonance.json").unwrap())
            .unwrap();
    assert_eq!(v["provenance"], committed["provenance"]);
    assert_eq!(v["mu_star_kg"], committed["mu_star_kg"]);
    assert_eq!(v["mass_band_kg"], committed["mass_band_kg"]);
    assert_eq!(v["runs"], committed["runs"]);
    assert!(reports.join("craig-2017/resonance-tongue.png").exists());
    assert!(reports
        .join("craig-2017/resonance-energy-free-1.png")
        .exists());
    // Same inputs: nothing changes. Other inputs: refused without --force (exit 2).
    let again = springid(&args);
    assert!(again.status.success());
    let mut other = args.to_vec();
    other[7] = "0.015";
    let refused = springid(&other);
    assert_eq!(
        refused.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&refused.stderr)
    );
    other.push("--force");
    assert!(springid(&other).status.success());
}
