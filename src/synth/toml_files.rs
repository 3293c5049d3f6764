//! The TOML files of a synthetic dataset, for both kinds of recipe, each
//! written in one place: rig.toml, runs/<name>.toml and TRUTH.toml.

use super::files::{
    decimals_for, toml_f64, toml_f64_array, toml_str, RunTruth, JITTER_CLIP_FRACTION,
    POSITION_DECIMALS, SYNTHETIC_NOTE, TIME_DECIMALS,
};
use super::recipe::{CameraRecipe, Recipe, RunRecipe};
use super::truth::{
    camera_truth_model, camera_truth_parameters, sensors, truth_model, truth_parameters, Channel,
};
use crate::model::{Model, COULOMB_SMOOTHING_RAD_S};

/// rig.toml: what an experimenter would write about the rig (with the
/// sensors' calibrations, or the camera's placement and the bob).
pub(super) fn rig_toml(r: &Recipe) -> String {
    let mut s = match &r.camera {
        Some(_) => format!("{SYNTHETIC_NOTE}\n"),
        None => concat!(
            "# SYNTHETIC dataset: made by `springid synth recipe.toml`, not a recording.\n",
            "# The true values behind it are in TRUTH.toml (the toolkit never reads that file).\n"
        )
        .to_string(),
    };
    s.push_str(&format!("name = {}\n", toml_str(&r.name)));
    s.push_str(&format!(
        "description = {}\n\n[rig]\n",
        toml_str(&r.description)
    ));
    rig_keys(&mut s, r);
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
    match &r.camera {
        Some(c) => {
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
        }
        None => {
            for (name, sensor) in [
                ("angle", &sensors(r).angle),
                ("stretch", &sensors(r).stretch),
            ] {
                s.push_str(&format!("\n[sensors.{name}]\n"));
                s.push_str(&format!("gain = {}\n", toml_f64(sensor.gain)));
                s.push_str(&format!("offset = {}\n", toml_f64(sensor.offset)));
                s.push_str(&format!("unit = {}\n", toml_str(&sensor.unit)));
            }
            if let Some(limits) = &r.limits {
                for (name, range) in [("angle", &limits.angle), ("stretch", &limits.stretch)] {
                    let Some(range) = range else { continue };
                    s.push_str(&format!("\n[limits.{name}]\n"));
                    s.push_str(&format!("min = {}\n", toml_f64(range.min)));
                    s.push_str(&format!("max = {}\n", toml_f64(range.max)));
                    s.push_str(&format!("unit = {}\n", toml_str(&range.unit)));
                }
            }
        }
    }
    s
}

/// runs/<name>.toml: with a hinged bob, its release rate is known too.
pub(super) fn run_toml(r: &Recipe, run: &RunRecipe) -> String {
    let mut s = plain_run_toml(run);
    if r.camera.is_some() && r.hinged_bob.is_some() {
        let rate = run.phi_dot0_rad_s.unwrap_or(run.theta_dot0_rad_s);
        s.push_str(&format!("phi_dot = {}\n", toml_f64(rate)));
    }
    s
}

fn plain_run_toml(run: &RunRecipe) -> String {
    let mut s = String::from("# SYNTHETIC run: made by `springid synth`, not a recording.\n");
    s.push_str(&format!("kind = {}\n", toml_str(run.kind.as_str())));
    s.push_str(&format!("description = {}\n", toml_str(&run.description)));
    if let Some(role) = run.role {
        s.push_str(&format!("role = {}\n", toml_str(role.as_str())));
    }
    // What an experimenter knows: the bob was let go from rest. Where exactly
    // (r, theta at release) is for the fitter to read off the record.
    s.push_str("\n[initial]\n");
    s.push_str(&format!("r_dot = {}\n", toml_f64(run.r_dot0_m_s)));
    s.push_str(&format!("theta_dot = {}\n", toml_f64(run.theta_dot0_rad_s)));
    s
}

/// TRUTH.toml: every value the dataset was made from (`jumps`: the tracker
/// jumps of each camera run, empty for sensor runs).
pub(super) fn truth_toml(r: &Recipe, runs: &[RunTruth], jumps: &[Vec<usize>]) -> String {
    match &r.camera {
        Some(c) => camera_truth_toml(r, c, runs, jumps),
        None => sensor_truth_toml(r, runs),
    }
}

fn camera_truth_toml(
    r: &Recipe,
    c: &CameraRecipe,
    runs: &[RunTruth],
    jumps: &[Vec<usize>],
) -> String {
    let model = camera_truth_model(r);
    let p = camera_truth_parameters(r);
    let t = &r.truth;
    let rs = model.static_stretch(&p);
    let (omega_r, omega_theta) = model.linear_frequencies(&p);
    let mut s = String::new();
    truth_header(&mut s, r);
    s.push_str("[model]\n");
    s.push_str(&format!("name = {}\n", toml_str(&model.name())));
    if r.hinged_bob.is_some() {
        s.push_str("equations = \"MODEL.md 'Real rigs': hinged bob (phi, d_h, I_h, hook friction c_h) with spring mass, quadratic air drag c_d |v| v on the bob's centre, spring force Ft + k r + k3 r^3, viscous and Coulomb pivot friction; see docs/MODEL.md\"\n");
    } else {
        s.push_str("equations = \"MODEL.md 'Real rigs': extended bob (d_cm, I_cm) with spring mass, quadratic air drag c_d |v| v, spring force Ft + k r + k3 r^3, viscous and Coulomb friction; see docs/MODEL.md\"\n");
    }
    integration_keys(&mut s, t);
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
    rig_keys(&mut s, r);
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

fn sensor_truth_toml(r: &Recipe, runs: &[RunTruth]) -> String {
    let p = truth_parameters(r);
    let t = &r.truth;
    let big_m = r.rig.mass_kg + r.rig.spring_mass_kg / 3.0;
    let mu = r.rig.mass_kg + r.rig.spring_mass_kg / 2.0;
    let rs = truth_model().static_stretch(&p);
    let k_tangent = t.k_N_per_m + 3.0 * t.k3_N_per_m3 * rs * rs;
    let omega_r = (k_tangent / big_m).sqrt();
    let omega_theta =
        (mu * r.rig.gravity_m_s2 / (big_m * (r.rig.unstretched_length_m + rs))).sqrt();
    let mut s = String::new();
    truth_header(&mut s, r);

    s.push_str("[model]\n");
    s.push_str("name = \"truth+stiffening\"\n");
    s.push_str("equations = \"MODEL.md truth model (spring mass, c_r, c_theta, tau_c) with spring force Ft + k r + k3 r^3\"\n");
    integration_keys(&mut s, t);

    s.push_str("[parameters]\n");
    for (key, v) in [
        ("k_N_per_m", t.k_N_per_m),
        ("pretension_N", t.pretension_N),
        ("c_r_N_s_per_m", t.c_r_N_s_per_m),
        ("c_theta_N_m_s_per_rad", t.c_theta_N_m_s_per_rad),
        ("tau_c_N_m", t.tau_c_N_m),
        ("k3_N_per_m3", t.k3_N_per_m3),
    ] {
        s.push_str(&format!("{key} = {}\n", toml_f64(v)));
    }
    s.push_str("\n[rig]\n");
    rig_keys(&mut s, r);
    s.push_str("\n[derived]\n");
    s.push_str(
        "# M = m + m_s/3, mu = m + m_s/2; linearised with the tangent stiffness k + 3 k3 rs^2.\n",
    );
    s.push_str(&format!("effective_mass_M_kg = {}\n", toml_f64(big_m)));
    s.push_str(&format!("gravity_mass_mu_kg = {}\n", toml_f64(mu)));
    s.push_str(&format!("static_stretch_m = {}\n", toml_f64(rs)));
    s.push_str(&format!(
        "tangent_stiffness_N_per_m = {}\n",
        toml_f64(k_tangent)
    ));
    s.push_str(&format!("omega_r_rad_s = {}\n", toml_f64(omega_r)));
    s.push_str(&format!("omega_theta_rad_s = {}\n", toml_f64(omega_theta)));
    s.push_str(&format!(
        "bounce_amplitude_time_constant_s = {}\n",
        toml_f64(2.0 * big_m / t.c_r_N_s_per_m)
    ));
    let extension: f64 = 0.12;
    s.push_str(&format!(
        "stiffening_extra_force_at_0_12_m_percent = {}\n",
        toml_f64(
            100.0 * t.k3_N_per_m3 * extension.powi(3) / (t.pretension_N + t.k_N_per_m * extension)
        )
    ));

    let bits = r.effects.adc_bits;
    for (name, sensor) in [
        ("angle", &sensors(r).angle),
        ("stretch", &sensors(r).stretch),
    ] {
        let ch = Channel::new(sensor, bits);
        s.push_str(&format!("\n[sensors.{name}]\n"));
        s.push_str(&format!("gain = {}\n", toml_f64(sensor.gain)));
        s.push_str(&format!("offset = {}\n", toml_f64(sensor.offset)));
        s.push_str(&format!("unit = {}\n", toml_str(&sensor.unit)));
        s.push_str(&format!("adc_bits = {bits}\n"));
        s.push_str(&format!(
            "adc_range_V = {}\n",
            toml_f64_array(&sensor.adc_range_V)
        ));
        s.push_str(&format!("adc_step_V = {}\n", toml_f64(ch.lsb)));
        s.push_str(&format!("noise_sd_si = {}\n", toml_f64(sensor.noise_sd_si)));
        s.push_str(&format!(
            "noise_sd_V = {}\n",
            toml_f64(ch.noise_v.std_dev())
        ));
        s.push_str(&format!("latency_s = {}\n", toml_f64(sensor.latency_s)));
    }
    s.push_str("\n[sampling]\n");
    s.push_str(&format!(
        "jitter_sd_s = {}\n",
        toml_f64(r.effects.jitter_sd_s)
    ));
    s.push_str(&format!(
        "jitter_clip_fraction_of_interval = {}\n",
        toml_f64(JITTER_CLIP_FRACTION)
    ));
    s.push_str("first_sample = \"t = 0 s exactly, at the release\"\n");
    s.push_str(&format!("time_decimals = {TIME_DECIMALS}\n"));

    if let Some(pt) = &r.pull_test {
        s.push_str("\n[pull_test]\n");
        s.push_str(&format!(
            "applied_forces_N = {}\n",
            toml_f64_array(&pt.forces_N)
        ));
        s.push_str(&format!(
            "force_noise_sd_N = {}\n",
            toml_f64(pt.force_noise_sd_N)
        ));
        s.push_str(&format!("hysteresis_N = {}\n", toml_f64(pt.hysteresis_N)));
        s.push_str(&format!(
            "extension_resolution_m = {}\n",
            toml_f64(pt.extension_resolution_m)
        ));
        s.push_str("law = \"load: Ft + k x + k3 x^3 = F - hysteresis; unload: = F + hysteresis; x = 0 while that force <= Ft\"\n");
    }
    if let Some(tables) = &r.sensor_tables {
        for (name, tab) in [("angle", &tables.angle), ("stretch", &tables.stretch)] {
            let Some(tab) = tab else { continue };
            s.push_str(&format!("\n[sensor_tables.{name}]\n"));
            s.push_str(&format!(
                "value_noise_sd = {}\n",
                toml_f64(tab.value_noise_sd)
            ));
            s.push_str(&format!(
                "volts_noise_sd_V = {}\n",
                toml_f64(tab.volts_noise_sd_V)
            ));
        }
    }
    for (run, rt) in r.runs.iter().zip(runs) {
        s.push_str(&format!("\n[runs.{}]\n", run.name));
        s.push_str(&format!("format = {}\n", toml_str(run.format.as_str())));
        let channels: Vec<String> = run.channels.iter().map(|c| toml_str(c.as_str())).collect();
        s.push_str(&format!("channels = [{}]\n", channels.join(", ")));
        s.push_str(&format!("r0_m = {}\n", toml_f64(run.r0_m)));
        s.push_str(&format!("theta0_rad = {}\n", toml_f64(run.theta0_rad)));
        s.push_str(&format!("r_dot0_m_s = {}\n", toml_f64(run.r_dot0_m_s)));
        s.push_str(&format!(
            "theta_dot0_rad_s = {}\n",
            toml_f64(run.theta_dot0_rad_s)
        ));
        s.push_str(&format!("duration_s = {}\n", toml_f64(run.duration_s)));
        s.push_str(&format!("rate_hz = {}\n", toml_f64(run.rate_hz)));
        s.push_str(&format!("samples = {}\n", rt.samples));
        let idx: Vec<String> = rt.dropout_indices.iter().map(|i| i.to_string()).collect();
        s.push_str(&format!("dropout_indices = [{}]\n", idx.join(", ")));
        s.push_str(&format!(
            "dropout_volts = {}\n",
            toml_f64_array(&rt.dropout_volts)
        ));
    }
    s
}

/// The opening lines of every TRUTH.toml: what it is, the dataset, the seed.
fn truth_header(s: &mut String, r: &Recipe) {
    s.push_str(&format!(
        "# The true values behind the SYNTHETIC dataset {}.\n",
        toml_str(&r.name)
    ));
    s.push_str("# Written by `springid synth`; the toolkit never reads this file (tests do).\n");
    s.push_str(&format!("dataset = {}\n", toml_str(&r.name)));
    s.push_str(&format!("seed = {}\n\n", r.seed));
}

/// The integration's settings, closing the `[model]` table.
fn integration_keys(s: &mut String, t: &super::recipe::TruthRecipe) {
    s.push_str(&format!(
        "coulomb_smoothing_rad_s = {}\n",
        toml_f64(COULOMB_SMOOTHING_RAD_S)
    ));
    s.push_str(&format!("rtol = {}\n", toml_f64(t.rtol)));
    s.push_str(&format!("atol = {}\n\n", toml_f64(t.atol)));
}

/// `key = value` lines, one per pair, in the order given.
fn key_values(s: &mut String, pairs: &[(&str, f64)]) {
    for (key, v) in pairs {
        s.push_str(&format!("{key} = {}\n", toml_f64(*v)));
    }
}

/// The `[rig]` table's keys (the header is the caller's).
fn rig_keys(s: &mut String, r: &Recipe) {
    key_values(
        s,
        &[
            ("mass_kg", r.rig.mass_kg),
            ("spring_mass_kg", r.rig.spring_mass_kg),
            ("unstretched_length_m", r.rig.unstretched_length_m),
            ("gravity_m_s2", r.rig.gravity_m_s2),
        ],
    );
}
