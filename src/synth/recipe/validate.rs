//! The checks of a parsed recipe: every problem with the key it is at, in
//! the order they are reported (the first one is the error).

use super::*;

/// Longest run a recipe may ask for [s].
pub const MAX_RUN_DURATION_S: f64 = 86_400.0;
/// Fastest sampling a recipe may ask for [Hz].
pub const MAX_RUN_RATE_HZ: f64 = 1e5;
/// Most samples of one run (`duration_s * rate_hz`), checked before any is made.
pub const MAX_RUN_SAMPLES: f64 = 1e6;

/// Each run's size, bounded before any sample is made.
fn run_sizes(r: &Recipe, out: &mut Vec<(String, String)>) {
    for (i, run) in r.runs.iter().enumerate() {
        let key = |k: &str| format!("runs[{i}].{k}");
        if run.duration_s > MAX_RUN_DURATION_S {
            out.push((key("duration_s"), "at most 86400 s (a day)".into()));
        }
        if run.rate_hz > MAX_RUN_RATE_HZ {
            out.push((key("rate_hz"), "at most 100000 Hz".into()));
        }
        if run.duration_s * run.rate_hz > MAX_RUN_SAMPLES {
            out.push((
                key("duration_s"),
                "duration_s x rate_hz must be at most 1e6 samples per run (split a longer record into runs)".into(),
            ));
        }
    }
}

/// The problems found so far, as (key, message).
struct Problems(Vec<(String, String)>);

impl Problems {
    /// Record `msg` at `key` unless `ok`.
    fn need(&mut self, ok: bool, key: &str, msg: &str) {
        if !ok {
            self.0.push((key.to_string(), msg.to_string()));
        }
    }
}

fn pos(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

fn nonneg(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}

/// Every problem of recipe `r`, as (key, message), in the order reported.
pub(super) fn validate(r: &Recipe) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = vec![];
    run_sizes(r, &mut out);
    let mut problems = Problems(out);
    check_rig(r, &mut problems);
    check_instruments(r, &mut problems);
    check_bob_body(r, &mut problems);
    check_sensors(r, &mut problems);
    check_truth(r, &mut problems);
    check_tables(r, &mut problems);
    check_runs(r, &mut problems);
    problems.0
}

/// Check the name, the rig and the nominal values.
fn check_rig(r: &Recipe, problems: &mut Problems) {
    problems.need(!r.name.trim().is_empty(), "name", "must not be empty");
    problems.need(pos(r.rig.mass_kg), "rig.mass_kg", "must be positive");
    problems.need(
        nonneg(r.rig.spring_mass_kg),
        "rig.spring_mass_kg",
        "must be zero or positive",
    );
    problems.need(
        pos(r.rig.unstretched_length_m),
        "rig.unstretched_length_m",
        "must be positive",
    );
    problems.need(
        pos(r.rig.gravity_m_s2),
        "rig.gravity_m_s2",
        "must be positive",
    );
    for (key, v) in [
        ("nominal.k_N_per_m", r.nominal.k_N_per_m),
        ("nominal.pretension_N", r.nominal.pretension_N),
    ] {
        problems.need(v.is_none_or(nonneg), key, "must be zero or positive");
    }
}

/// Check the instruments the runs need (sensors, a camera) and the camera and bob tables.
fn check_instruments(r: &Recipe, problems: &mut Problems) {
    let camera_runs = r.runs.iter().any(|run| run.format == RunFormat::Camera);
    let sensor_runs = r.runs.iter().any(|run| run.format != RunFormat::Camera);
    problems.need(
        r.sensors.is_some() || !(sensor_runs || r.sensor_tables.is_some()),
        "sensors",
        "si and volts runs and sensor tables need [sensors.angle] and [sensors.stretch]",
    );
    problems.need(
        r.camera.is_some() || !camera_runs,
        "camera",
        "camera runs need a [camera] table",
    );
    if let Some(c) = &r.camera {
        for (key, v) in [
            ("camera.marker_m", c.marker_m),
            ("camera.pivot_x_m", c.pivot_x_m),
            ("camera.pivot_y_m", c.pivot_y_m),
        ] {
            problems.need(v.is_finite(), key, "must be finite [m]");
        }
        problems.need(
            nonneg(c.noise_sd_m),
            "camera.noise_sd_m",
            "must be zero or positive",
        );
        problems.need(
            nonneg(c.jump_m),
            "camera.jump_m",
            "must be zero or positive",
        );
    }
    if let Some(b) = &r.bob {
        problems.need(pos(b.size_m), "bob.size_m", "must be positive");
        problems.need(
            r.camera
                .as_ref()
                .is_none_or(|c| c.marker_m.abs() <= b.size_m),
            "camera.marker_m",
            "the marker is on the bob: |marker_m| <= bob.size_m",
        );
        problems.need(
            r.truth.d_cm_m <= b.size_m && r.truth.I_cm_kg_m2 <= r.rig.mass_kg * b.size_m * b.size_m,
            "truth.d_cm_m",
            "the bob's centre of mass and radius of gyration lie within its size",
        );
    }
}

/// Check the bob's own body: its drag, centre and inertia, the hinged bob and its runs' angles.
fn check_bob_body(r: &Recipe, problems: &mut Problems) {
    for (key, v) in [
        ("truth.c_d_N_s2_per_m2", r.truth.c_d_N_s2_per_m2),
        ("truth.d_cm_m", r.truth.d_cm_m),
        ("truth.I_cm_kg_m2", r.truth.I_cm_kg_m2),
    ] {
        problems.need(nonneg(v), key, "must be zero or positive");
    }
    if let Some(h) = &r.hinged_bob {
        problems.need(
            r.camera.is_some(),
            "hinged_bob",
            "the hinged bob is made for camera recipes (a [camera] table)",
        );
        problems.need(
            r.truth.d_cm_m == 0.0 && r.truth.I_cm_kg_m2 == 0.0,
            "truth.d_cm_m",
            "the hinged bob replaces the fixed one: give its centre and inertia in [hinged_bob] (d_h_m, I_h_kg_m2), not truth.d_cm_m, truth.I_cm_kg_m2",
        );
        for (key, v) in [
            ("hinged_bob.d_h_m", h.d_h_m),
            ("hinged_bob.I_h_kg_m2", h.I_h_kg_m2),
            ("hinged_bob.c_h_N_m_s_per_rad", h.c_h_N_m_s_per_rad),
        ] {
            problems.need(nonneg(v), key, "must be zero or positive");
        }
        problems.need(
            h.d_h_m > 0.0 || h.I_h_kg_m2 > 0.0,
            "hinged_bob.d_h_m",
            "a bob without size or inertia does not swing on its hook",
        );
        if let Some(b) = &r.bob {
            problems.need(
                h.d_h_m <= b.size_m && h.I_h_kg_m2 <= r.rig.mass_kg * b.size_m * b.size_m,
                "hinged_bob.d_h_m",
                "the bob's centre and radius of gyration lie within its size",
            );
        }
    }
    for run in &r.runs {
        for (key, v) in [
            ("phi0_rad", run.phi0_rad),
            ("phi_dot0_rad_s", run.phi_dot0_rad_s),
        ] {
            problems.need(
                v.is_none() || r.hinged_bob.is_some(),
                &format!("runs.{}.{key}", run.name),
                "the bob's own angle needs a [hinged_bob] table",
            );
            problems.need(
                v.is_none_or(f64::is_finite),
                &format!("runs.{}.{key}", run.name),
                "must be finite",
            );
        }
    }
}

/// Check the plausibility limits and the sensors.
fn check_sensors(r: &Recipe, problems: &mut Problems) {
    if let Some(limits) = &r.limits {
        for (name, range, units) in [
            ("angle", &limits.angle, ["deg", "rad"]),
            ("stretch", &limits.stretch, ["mm", "m"]),
        ] {
            let Some(range) = range else { continue };
            problems.need(
                units.contains(&range.unit.as_str()),
                &format!("limits.{name}.unit"),
                &format!("must be one of {}", units.join(", ")),
            );
            problems.need(
                range.min.is_finite() && range.max.is_finite() && range.min < range.max,
                &format!("limits.{name}"),
                "min and max must be finite with min < max",
            );
        }
    }
    let sensors: Vec<(&str, &SensorRecipe, [&str; 2])> = r
        .sensors
        .iter()
        .flat_map(|s| {
            [
                ("angle", &s.angle, ["deg", "rad"]),
                ("stretch", &s.stretch, ["mm", "m"]),
            ]
        })
        .collect();
    for (name, s, units) in sensors {
        let key = |k: &str| format!("sensors.{name}.{k}");
        problems.need(
            units.contains(&s.unit.as_str()),
            &key("unit"),
            &format!("must be one of {}", units.join(", ")),
        );
        problems.need(
            s.gain.is_finite() && s.gain != 0.0,
            &key("gain"),
            "must be finite and non-zero",
        );
        problems.need(s.offset.is_finite(), &key("offset"), "must be finite");
        problems.need(
            s.adc_range_V.iter().all(|v| v.is_finite()) && s.adc_range_V[1] > s.adc_range_V[0],
            &key("adc_range_V"),
            "must be [low, high] with low < high [V]",
        );
        problems.need(
            nonneg(s.noise_sd_si),
            &key("noise_sd_si"),
            "must be zero or positive",
        );
        problems.need(
            nonneg(s.latency_s) && s.latency_s < 1.0,
            &key("latency_s"),
            "must be in [0, 1) s",
        );
    }
}

/// Check the true spring and friction values, the integration tolerances and the effects.
fn check_truth(r: &Recipe, problems: &mut Problems) {
    let t = &r.truth;
    problems.need(pos(t.k_N_per_m), "truth.k_N_per_m", "must be positive");
    for (key, v) in [
        ("truth.pretension_N", t.pretension_N),
        ("truth.k3_N_per_m3", t.k3_N_per_m3),
        ("truth.c_r_N_s_per_m", t.c_r_N_s_per_m),
        ("truth.c_theta_N_m_s_per_rad", t.c_theta_N_m_s_per_rad),
        ("truth.tau_c_N_m", t.tau_c_N_m),
    ] {
        problems.need(nonneg(v), key, "must be zero or positive");
    }
    problems.need(
        pos(t.rtol) && t.rtol < 1e-3,
        "truth.rtol",
        "must be in (0, 1e-3)",
    );
    problems.need(pos(t.atol), "truth.atol", "must be positive");
    problems.need(
        (4..=24).contains(&r.effects.adc_bits),
        "effects.adc_bits",
        "must be between 4 and 24",
    );
    problems.need(
        nonneg(r.effects.jitter_sd_s),
        "effects.jitter_sd_s",
        "must be zero or positive",
    );
}

/// Check the pull test and the sensor tables.
fn check_tables(r: &Recipe, problems: &mut Problems) {
    if let Some(p) = &r.pull_test {
        problems.need(
            p.forces_N.len() >= 2 && p.forces_N.iter().all(|f| nonneg(*f)),
            "pull_test.forces_N",
            "needs at least 2 forces, each zero or positive [N]",
        );
        problems.need(
            p.forces_N.windows(2).all(|w| w[1] > w[0]),
            "pull_test.forces_N",
            "must increase (the load branch; unload runs back down)",
        );
        problems.need(
            nonneg(p.force_noise_sd_N),
            "pull_test.force_noise_sd_N",
            "must be zero or positive",
        );
        problems.need(
            nonneg(p.hysteresis_N),
            "pull_test.hysteresis_N",
            "must be zero or positive",
        );
        problems.need(
            pos(p.extension_resolution_m),
            "pull_test.extension_resolution_m",
            "must be positive",
        );
    }
    if let Some(tables) = &r.sensor_tables {
        for (name, tab) in [("angle", &tables.angle), ("stretch", &tables.stretch)] {
            let Some(tab) = tab else { continue };
            let key = |k: &str| format!("sensor_tables.{name}.{k}");
            problems.need(
                tab.values.len() >= 2 && tab.values.iter().all(|v| v.is_finite()),
                &key("values"),
                "needs at least 2 finite values",
            );
            problems.need(
                nonneg(tab.value_noise_sd),
                &key("value_noise_sd"),
                "must be zero or positive",
            );
            problems.need(
                nonneg(tab.volts_noise_sd_V),
                &key("volts_noise_sd_V"),
                "must be zero or positive",
            );
        }
    }
}

/// Check the runs.
fn check_runs(r: &Recipe, problems: &mut Problems) {
    problems.need(
        !r.runs.is_empty() || r.pull_test.is_some(),
        "runs",
        "a dataset needs runs or a pull test",
    );
    for (i, run) in r.runs.iter().enumerate() {
        let key = |k: &str| format!("runs[{i}].{k}");
        problems.need(
            !run.name.is_empty()
                && run
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_'),
            &key("name"),
            "must be a plain file stem (letters, digits, '-', '_')",
        );
        problems.need(
            !r.runs[..i].iter().any(|o| o.name == run.name),
            &key("name"),
            &format!("run '{}' appears twice", run.name),
        );
        problems.need(
            run.r0_m.is_finite() && run.r0_m > -r.rig.unstretched_length_m,
            &key("r0_m"),
            "must be finite and longer than -l",
        );
        for (k, v) in [
            ("theta0_rad", run.theta0_rad),
            ("r_dot0_m_s", run.r_dot0_m_s),
            ("theta_dot0_rad_s", run.theta_dot0_rad_s),
        ] {
            problems.need(v.is_finite(), &key(k), "must be finite");
        }
        problems.need(pos(run.duration_s), &key("duration_s"), "must be positive");
        problems.need(pos(run.rate_hz), &key("rate_hz"), "must be positive");
        problems.need(
            r.effects.jitter_sd_s * run.rate_hz < 0.05,
            &key("rate_hz"),
            "sampling jitter must stay below 5% of the interval",
        );
        problems.need(
            pos(run.duration_s * run.rate_hz) && run.duration_s * run.rate_hz >= 20.0,
            &key("duration_s"),
            "a run needs at least 20 samples",
        );
        if run.format == RunFormat::Camera {
            problems.need(
                run.channels == [RecipeChannel::X, RecipeChannel::Y],
                &key("channels"),
                "a camera records the marker's x and y: channels = [\"x\", \"y\"]",
            );
            problems.need(
                (run.jumps as f64) < 0.01 * run.duration_s * run.rate_hz,
                &key("jumps"),
                "must be fewer than 1% of the frames",
            );
        } else {
            problems.need(
                !run.channels.is_empty()
                    && run
                        .channels
                        .iter()
                        .all(|c| matches!(c, RecipeChannel::Stretch | RecipeChannel::Angle))
                    && !(run.channels.len() == 2 && run.channels[0] == run.channels[1])
                    && run.channels.len() <= 2,
                &key("channels"),
                "must list 'stretch' and/or 'angle', each once",
            );
            problems.need(
                run.jumps == 0,
                &key("jumps"),
                "tracker jumps are camera events: use format = \"camera\"",
            );
        }
        problems.need(
            run.dropouts == 0 || run.records(RecipeChannel::Stretch),
            &key("dropouts"),
            "drop-outs are ultrasonic (stretch) events: record the stretch channel",
        );
        problems.need(
            (run.dropouts as f64) < 0.01 * run.duration_s * run.rate_hz,
            &key("dropouts"),
            "must be fewer than 1% of the samples",
        );
    }
}
