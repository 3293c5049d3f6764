//! Camera-tracked synthetic datasets: a video tracker's marker track of a rig
//! with an extended bob, air drag and spring mass (MODEL.md "Real rigs").
//!
//! The truth is the general form of the model hierarchy (every switch, the
//! extended bob and air drag on); the marker sits `marker_m` beyond the
//! spring's end on its axis and the tracker adds Gaussian noise per axis and
//! a few jumps (single frames read a fixed distance off in a random direction).
//! Frames are evenly spaced at the frame rate, as a camera takes them.

use super::generate::{
    decimals_for, file_stream, normal, pull_test_csv, run_toml, toml_f64, toml_str, Generated,
    GeneratedFile, RunTruth, SYNTHETIC_NOTE, TIME_DECIMALS,
};
use super::recipe::{CameraRecipe, Recipe, RunRecipe};
use super::SynthError;
use crate::model::{Model, SpringPendulum, COULOMB_SMOOTHING_RAD_S};
use crate::sim::{simulate, Tolerances};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::Distribution;

/// Decimals of the written marker positions (10 um, far below the tracking noise).
pub const POSITION_DECIMALS: usize = 5;

/// The model behind camera datasets: every switch of the hierarchy on (the
/// bob fixed to the spring, or on its hook with the recipe's `[hinged_bob]`).
pub fn camera_truth_model(r: &Recipe) -> SpringPendulum {
    let name = if r.hinged_bob.is_some() {
        "truth+spring-cubic+hinged-bob+air-drag"
    } else {
        "truth+spring-cubic+extended-bob+air-drag"
    };
    SpringPendulum::from_name(name).expect("a known model")
}

/// The truth parameter vector in [`camera_truth_model`]'s order:
/// `k, Ft, c_r, c_theta, tau_c, k3, c_d, d_cm, I_cm, m, m_s, l, g`, or with
/// the hinge `c_h, d_h, I_h` in place of `d_cm, I_cm`.
pub fn camera_truth_parameters(r: &Recipe) -> Vec<f64> {
    let t = &r.truth;
    let mut p = vec![
        t.k_N_per_m,
        t.pretension_N,
        t.c_r_N_s_per_m,
        t.c_theta_N_m_s_per_rad,
        t.tau_c_N_m,
        t.k3_N_per_m3,
        t.c_d_N_s2_per_m2,
    ];
    match &r.hinged_bob {
        Some(h) => p.extend([h.c_h_N_m_s_per_rad, h.d_h_m, h.I_h_kg_m2]),
        None => p.extend([t.d_cm_m, t.I_cm_kg_m2]),
    }
    p.extend([
        r.rig.mass_kg,
        r.rig.spring_mass_kg,
        r.rig.unstretched_length_m,
        r.rig.gravity_m_s2,
    ]);
    p
}

/// runs/<name>.toml: with a hinged bob, its release rate is known too.
fn camera_run_toml(r: &Recipe, run: &RunRecipe) -> String {
    let mut s = run_toml(run);
    if r.hinged_bob.is_some() {
        let rate = run.phi_dot0_rad_s.unwrap_or(run.theta_dot0_rad_s);
        s.push_str(&format!("phi_dot = {}\n", toml_f64(rate)));
    }
    s
}

/// Build every file of a camera dataset (rig.toml, pull test, runs, TRUTH.toml, recipe).
pub fn generate(recipe: &Recipe, recipe_text: &str) -> Result<Generated, SynthError> {
    let camera = recipe.camera.as_ref().expect("called for camera recipes");
    let mut files = vec![GeneratedFile {
        path: "rig.toml".into(),
        contents: rig_toml(recipe, camera),
    }];
    if let Some(p) = &recipe.pull_test {
        let path = "pull-test.csv";
        files.push(GeneratedFile {
            path: path.into(),
            contents: pull_test_csv(recipe, p, &mut file_stream(recipe.seed, path)),
        });
    }
    let mut runs = vec![];
    let mut jumps = vec![];
    for run in &recipe.runs {
        let csv_path = format!("runs/{}.csv", run.name);
        let (contents, truth, jump) = camera_run(
            recipe,
            camera,
            run,
            &mut file_stream(recipe.seed, &csv_path),
        )?;
        files.push(GeneratedFile {
            path: csv_path,
            contents,
        });
        files.push(GeneratedFile {
            path: format!("runs/{}.toml", run.name),
            contents: camera_run_toml(recipe, run),
        });
        runs.push(truth);
        jumps.push(jump);
    }
    files.push(GeneratedFile {
        path: "TRUTH.toml".into(),
        contents: truth_toml(recipe, camera, &runs, &jumps),
    });
    files.push(GeneratedFile {
        path: "recipe.toml".into(),
        contents: recipe_text.to_string(),
    });
    Ok(Generated { files, runs })
}

fn rig_toml(r: &Recipe, c: &CameraRecipe) -> String {
    let mut s = format!("{SYNTHETIC_NOTE}\n");
    s.push_str(&format!("name = {}\n", toml_str(&r.name)));
    s.push_str(&format!(
        "description = {}\n\n[rig]\n",
        toml_str(&r.description)
    ));
    for (key, v) in [
        ("mass_kg", r.rig.mass_kg),
        ("spring_mass_kg", r.rig.spring_mass_kg),
        ("unstretched_length_m", r.rig.unstretched_length_m),
        ("gravity_m_s2", r.rig.gravity_m_s2),
    ] {
        s.push_str(&format!("{key} = {}\n", toml_f64(v)));
    }
    let nominal: Vec<String> = [
        ("k_N_per_m", r.nominal.k_N_per_m),
        ("pretension_N", r.nominal.pretension_N),
    ]
    .iter()
    .filter_map(|(k, v)| v.map(|v| format!("{k} = {}\n", toml_f64(v))))
    .collect();
    if !nominal.is_empty() {
        s.push_str("\n[nominal]\n");
        s.push_str(&nominal.concat());
    }
    if c.in_rig_toml {
        s.push_str("\n[camera]\n");
        s.push_str(&format!("marker_m = {}\n", toml_f64(c.marker_m)));
        s.push_str(&format!("pivot_x_m = {}\n", toml_f64(c.pivot_x_m)));
        s.push_str(&format!("pivot_y_m = {}\n", toml_f64(c.pivot_y_m)));
    }
    if let Some(b) = &r.bob {
        s.push_str(&format!("\n[bob]\nsize_m = {}\n", toml_f64(b.size_m)));
        if let Some(mount) = b.mount {
            s.push_str(&format!("mount = \"{}\"\n", mount.as_str()));
        }
    }
    s
}

/// Frame indices (0-based data rows) of the tracker jumps: distinct, away from
/// the first and last 5 frames, at least 10 frames apart.
fn jump_frames(n: usize, count: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let mut out: Vec<usize> = vec![];
    while out.len() < count {
        let k = rng.gen_range(5..n - 5);
        if out.iter().all(|&j| j.abs_diff(k) >= 10) {
            out.push(k);
        }
    }
    out.sort_unstable();
    out
}

fn camera_run(
    r: &Recipe,
    c: &CameraRecipe,
    run: &RunRecipe,
    rng: &mut ChaCha8Rng,
) -> Result<(String, RunTruth, Vec<usize>), SynthError> {
    let model = camera_truth_model(r);
    let p = camera_truth_parameters(r);
    let n = (run.duration_s * run.rate_hz).round() as usize + 1;
    let times: Vec<f64> = (0..n)
        .map(|k| {
            let t = k as f64 / run.rate_hz;
            let scale = 10f64.powi(TIME_DECIMALS as i32);
            (t * scale).round() / scale
        })
        .collect();
    let tol = Tolerances {
        rtol: r.truth.rtol,
        atol: r.truth.atol,
        ..Tolerances::default()
    };
    let mut x0 = vec![
        run.r0_m,
        run.theta0_rad,
        run.r_dot0_m_s,
        run.theta_dot0_rad_s,
    ];
    if r.hinged_bob.is_some() {
        x0.push(run.phi0_rad.unwrap_or(run.theta0_rad));
        x0.push(run.phi_dot0_rad_s.unwrap_or(run.theta_dot0_rad_s));
    }
    let n_states = x0.len();
    let traj = simulate(&model, &p, &x0, 0.0, &times, &tol, None).map_err(|source| {
        SynthError::Simulation {
            run: run.name.clone(),
            source,
        }
    })?;
    let noise = normal(c.noise_sd_m);
    let jumps = jump_frames(n, run.jumps, rng);
    let mut s = format!("{SYNTHETIC_NOTE}\ntime_s,x_m,y_m\n");
    let (mut dx, mut dp) = (vec![0.0; 2 * n_states], vec![0.0; 2 * p.len()]);
    for (k, t) in times.iter().enumerate() {
        let x: Vec<f64> = (0..n_states).map(|i| traj.state(k, i)).collect();
        let pos = model
            .marker_position(&x, &p, c.marker_m, &mut dx, &mut dp)
            .expect("the spring pendulum has a marker");
        let mut xm = pos.x_m + c.pivot_x_m + noise.sample(rng);
        let mut ym = pos.y_m + c.pivot_y_m + noise.sample(rng);
        if jumps.contains(&k) {
            let angle = rng.gen_range(0.0..std::f64::consts::TAU);
            xm += c.jump_m * angle.cos();
            ym += c.jump_m * angle.sin();
        }
        s.push_str(&format!(
            "{t:.TIME_DECIMALS$},{xm:.POSITION_DECIMALS$},{ym:.POSITION_DECIMALS$}\n"
        ));
    }
    let truth = RunTruth {
        name: run.name.clone(),
        samples: n,
        dropout_indices: vec![],
        dropout_volts: vec![],
        steps: traj.stats.steps,
    };
    Ok((s, truth, jumps))
}

fn truth_toml(r: &Recipe, c: &CameraRecipe, runs: &[RunTruth], jumps: &[Vec<usize>]) -> String {
    let model = camera_truth_model(r);
    let p = camera_truth_parameters(r);
    let t = &r.truth;
    let rs = model.static_stretch(&p);
    let (omega_r, omega_theta) = model.linear_frequencies(&p);
    let mut s = String::new();
    s.push_str(&format!(
        "# The true values behind the SYNTHETIC dataset {}.\n",
        toml_str(&r.name)
    ));
    s.push_str("# Written by `springid synth`; the toolkit never reads this file (tests do).\n");
    s.push_str(&format!("dataset = {}\n", toml_str(&r.name)));
    s.push_str(&format!("seed = {}\n\n", r.seed));
    s.push_str("[model]\n");
    s.push_str(&format!("name = {}\n", toml_str(&model.name())));
    if r.hinged_bob.is_some() {
        s.push_str("equations = \"MODEL.md 'Real rigs': hinged bob (phi, d_h, I_h, hook friction c_h) with spring mass, quadratic air drag c_d |v| v on the bob's centre, spring force Ft + k r + k3 r^3, viscous and Coulomb pivot friction; see docs/MODEL.md\"\n");
    } else {
        s.push_str("equations = \"MODEL.md 'Real rigs': extended bob (d_cm, I_cm) with spring mass, quadratic air drag c_d |v| v, spring force Ft + k r + k3 r^3, viscous and Coulomb friction; see docs/MODEL.md\"\n");
    }
    s.push_str(&format!(
        "coulomb_smoothing_rad_s = {}\n",
        toml_f64(COULOMB_SMOOTHING_RAD_S)
    ));
    s.push_str(&format!("rtol = {}\n", toml_f64(t.rtol)));
    s.push_str(&format!("atol = {}\n\n", toml_f64(t.atol)));
    s.push_str("[parameters]\n");
    for (key, v) in [
        ("k_N_per_m", t.k_N_per_m),
        ("pretension_N", t.pretension_N),
        ("c_r_N_s_per_m", t.c_r_N_s_per_m),
        ("c_theta_N_m_s_per_rad", t.c_theta_N_m_s_per_rad),
        ("tau_c_N_m", t.tau_c_N_m),
        ("k3_N_per_m3", t.k3_N_per_m3),
        ("c_d_N_s2_per_m2", t.c_d_N_s2_per_m2),
        ("d_cm_m", t.d_cm_m),
        ("I_cm_kg_m2", t.I_cm_kg_m2),
    ] {
        s.push_str(&format!("{key} = {}\n", toml_f64(v)));
    }
    if let Some(h) = &r.hinged_bob {
        for (key, v) in [
            ("c_h_N_m_s_per_rad", h.c_h_N_m_s_per_rad),
            ("d_h_m", h.d_h_m),
            ("I_h_kg_m2", h.I_h_kg_m2),
        ] {
            s.push_str(&format!("{key} = {}\n", toml_f64(v)));
        }
    }
    s.push_str("\n[rig]\n");
    for (key, v) in [
        ("mass_kg", r.rig.mass_kg),
        ("spring_mass_kg", r.rig.spring_mass_kg),
        ("unstretched_length_m", r.rig.unstretched_length_m),
        ("gravity_m_s2", r.rig.gravity_m_s2),
    ] {
        s.push_str(&format!("{key} = {}\n", toml_f64(v)));
    }
    s.push_str("\n[camera]\n");
    s.push_str(&format!("marker_m = {}\n", toml_f64(c.marker_m)));
    s.push_str(&format!("pivot_x_m = {}\n", toml_f64(c.pivot_x_m)));
    s.push_str(&format!("pivot_y_m = {}\n", toml_f64(c.pivot_y_m)));
    s.push_str(&format!("noise_sd_m = {}\n", toml_f64(c.noise_sd_m)));
    s.push_str(&format!("jump_m = {}\n", toml_f64(c.jump_m)));
    s.push_str(&format!("position_decimals = {POSITION_DECIMALS}\n"));
    s.push_str(&format!(
        "in_rig_toml = {}\n",
        if c.in_rig_toml { "true" } else { "false" }
    ));
    if let Some(b) = &r.bob {
        s.push_str(&format!("\n[bob]\nsize_m = {}\n", toml_f64(b.size_m)));
    }
    s.push_str("\n[derived]\n");
    s.push_str(
        "# Linearised about the static stretch; the swing is that of a compound pendulum.\n",
    );
    s.push_str(&format!("static_stretch_m = {}\n", toml_f64(rs)));
    s.push_str(&format!("omega_r_rad_s = {}\n", toml_f64(omega_r)));
    s.push_str(&format!("omega_theta_rad_s = {}\n", toml_f64(omega_theta)));
    s.push_str(&format!(
        "frequency_ratio = {}\n",
        toml_f64(omega_r / omega_theta)
    ));
    if let Some((swing, bob)) = model.hinge_modes(&p) {
        s.push_str("# With the hinge: omega_theta is the bob locked to the spring; the two\n");
        s.push_str("# pendulum modes of spring and bob on its hook, lower first:\n");
        s.push_str(&format!("omega_swing_mode_rad_s = {}\n", toml_f64(swing)));
        s.push_str(&format!("omega_bob_mode_rad_s = {}\n", toml_f64(bob)));
    }
    if let Some(pt) = &r.pull_test {
        s.push_str("\n[pull_test]\n");
        s.push_str(&format!(
            "force_noise_sd_N = {}\n",
            toml_f64(pt.force_noise_sd_N)
        ));
        s.push_str(&format!("hysteresis_N = {}\n", toml_f64(pt.hysteresis_N)));
        s.push_str(&format!(
            "extension_decimals = {}\n",
            decimals_for(pt.extension_resolution_m)
        ));
    }
    for ((run, rt), jump) in r.runs.iter().zip(runs).zip(jumps) {
        s.push_str(&format!("\n[runs.{}]\n", run.name));
        s.push_str(&format!("r0_m = {}\n", toml_f64(run.r0_m)));
        s.push_str(&format!("theta0_rad = {}\n", toml_f64(run.theta0_rad)));
        s.push_str(&format!("r_dot0_m_s = {}\n", toml_f64(run.r_dot0_m_s)));
        s.push_str(&format!(
            "theta_dot0_rad_s = {}\n",
            toml_f64(run.theta_dot0_rad_s)
        ));
        if r.hinged_bob.is_some() {
            s.push_str(&format!(
                "phi0_rad = {}\n",
                toml_f64(run.phi0_rad.unwrap_or(run.theta0_rad))
            ));
            s.push_str(&format!(
                "phi_dot0_rad_s = {}\n",
                toml_f64(run.phi_dot0_rad_s.unwrap_or(run.theta_dot0_rad_s))
            ));
        }
        s.push_str(&format!("duration_s = {}\n", toml_f64(run.duration_s)));
        s.push_str(&format!("frame_rate_hz = {}\n", toml_f64(run.rate_hz)));
        s.push_str(&format!("frames = {}\n", rt.samples));
        let idx: Vec<String> = jump.iter().map(|i| i.to_string()).collect();
        s.push_str(&format!("jump_frames = [{}]\n", idx.join(", ")));
    }
    s
}
