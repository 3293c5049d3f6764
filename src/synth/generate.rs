//! Turning a recipe into the files of a dataset, in memory.
//!
//! Every file draws its randomness from its own ChaCha8 stream, seeded from the
//! recipe's seed and the file's path, so adding or changing one run leaves the
//! others byte for byte as they were. Numbers are written with fixed decimals.

use super::camera::camera_run;
use super::files::{
    decimals_for, file_stream, normal, Generated, GeneratedFile, RunTruth, JITTER_CLIP_FRACTION,
    SYNTHETIC_NOTE, TIME_DECIMALS, VOLTS_DECIMALS,
};
use super::recipe::{Recipe, RecipeChannel, RunFormat, RunRecipe, SensorRecipe, TableRecipe};
use super::toml_files::{rig_toml, run_toml, truth_toml};
use super::truth::{sensors, truth_model, truth_parameters, Channel};
use super::SynthError;
use crate::data::run_csv;
use crate::sim::{simulate, Tolerances};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::Distribution;

/// Build every file of the dataset (rig.toml, pull test, sensor tables, runs,
/// TRUTH.toml, recipe), for sensor and camera recipes alike. `recipe_text`
/// is copied verbatim as recipe.toml.
pub fn generate(recipe: &Recipe, recipe_text: &str) -> Result<Generated, SynthError> {
    let mut files = vec![GeneratedFile {
        path: "rig.toml".into(),
        contents: rig_toml(recipe),
    }];
    if let Some(p) = &recipe.pull_test {
        let path = "pull-test.csv";
        files.push(GeneratedFile {
            path: path.into(),
            contents: pull_test_csv(recipe, p, &mut file_stream(recipe.seed, path)),
        });
    }
    // A camera records no sensor, so its datasets carry no sensor tables.
    let tables = recipe
        .sensor_tables
        .as_ref()
        .filter(|_| recipe.camera.is_none());
    if let Some(tables) = tables {
        for (quantity, table, sensor) in [
            ("angle", &tables.angle, &sensors(recipe).angle),
            ("stretch", &tables.stretch, &sensors(recipe).stretch),
        ] {
            let Some(table) = table else { continue };
            let path = format!("sensor-{quantity}.csv");
            let contents = table_csv(
                quantity,
                table,
                sensor,
                &mut file_stream(recipe.seed, &path),
            );
            files.push(GeneratedFile { path, contents });
        }
    }
    let mut runs = vec![];
    let mut jumps = vec![];
    for run in &recipe.runs {
        let csv_path = format!("runs/{}.csv", run.name);
        let mut rng = file_stream(recipe.seed, &csv_path);
        let (contents, truth, jump) = match &recipe.camera {
            Some(camera) => camera_run(recipe, camera, run, &mut rng)?,
            None => {
                let (contents, truth) = run_file(recipe, run, &mut rng)?;
                (contents, truth, vec![])
            }
        };
        files.push(GeneratedFile {
            path: csv_path,
            contents,
        });
        files.push(GeneratedFile {
            path: format!("runs/{}.toml", run.name),
            contents: run_toml(recipe, run),
        });
        runs.push(truth);
        jumps.push(jump);
    }
    files.push(GeneratedFile {
        path: "TRUTH.toml".into(),
        contents: truth_toml(recipe, &runs, &jumps),
    });
    files.push(GeneratedFile {
        path: "recipe.toml".into(),
        contents: recipe_text.to_string(),
    });
    Ok(Generated { files, runs })
}

/// Extension [m] at which the spring force `Ft + k x + k3 x^3` reaches `force`
/// (0 when the force does not exceed the pre-tension: the coils stay closed).
fn extension_at(p: &[f64], force: f64) -> f64 {
    if force <= p[1] {
        return 0.0;
    }
    let mut x = (force - p[1]) / p[0];
    for _ in 0..50 {
        let step = (truth_model().spring_force(p, x) - force) / (p[0] + 3.0 * p[5] * x * x);
        x -= step;
        if step.abs() < 1e-15 {
            break;
        }
    }
    x
}

fn pull_test_csv(r: &Recipe, pt: &super::recipe::PullTestRecipe, rng: &mut ChaCha8Rng) -> String {
    let p = truth_parameters(r);
    let noise = normal(pt.force_noise_sd_N);
    let dec = decimals_for(pt.extension_resolution_m);
    let mut s = format!("{SYNTHETIC_NOTE}\nforce_N,extension_m,direction\n");
    let load = pt.forces_N.iter().map(|f| (*f, "load"));
    let unload = pt.forces_N.iter().rev().map(|f| (*f, "unload"));
    for (applied, direction) in load.chain(unload) {
        // Friction in the coils resists the motion: loading needs more force
        // than the spring law, unloading less.
        let spring = if direction == "load" {
            applied - pt.hysteresis_N
        } else {
            applied + pt.hysteresis_N
        };
        let x = extension_at(&p, spring);
        let x = (x / pt.extension_resolution_m).round() * pt.extension_resolution_m;
        // A gauge cannot read a negative pull on a hanging spring.
        let reading = (applied + noise.sample(rng)).abs();
        s.push_str(&format!("{reading:.3},{x:.dec$},{direction}\n"));
    }
    s
}

fn table_csv(
    quantity: &str,
    t: &TableRecipe,
    sensor: &SensorRecipe,
    rng: &mut ChaCha8Rng,
) -> String {
    let value_noise = normal(t.value_noise_sd);
    let volts_noise = normal(t.volts_noise_sd_V);
    let mut s = format!("{SYNTHETIC_NOTE}\nvolts,{quantity}_{}\n", sensor.unit);
    for &set in &t.values {
        // The reference (protractor, ruler) is read as `set`; the true value differs by its error.
        let actual = set + value_noise.sample(rng);
        let volts = (actual - sensor.offset) / sensor.gain + volts_noise.sample(rng);
        s.push_str(&format!("{volts:.4},{set:.2}\n"));
    }
    s
}

fn round_to(v: f64, decimals: usize) -> f64 {
    let scale = 10f64.powi(decimals as i32);
    (v * scale).round() / scale
}

fn run_file(
    r: &Recipe,
    run: &RunRecipe,
    rng: &mut ChaCha8Rng,
) -> Result<(String, RunTruth), SynthError> {
    let model = truth_model();
    let p = truth_parameters(r);
    let bits = r.effects.adc_bits;
    let angle = Channel::new(&sensors(r).angle, bits);
    let stretch = Channel::new(&sensors(r).stretch, bits);
    let n = (run.duration_s * run.rate_hz).round() as usize + 1;
    let dt = 1.0 / run.rate_hz;

    // Sample instants: sample 0 at the release (t = 0), the rest jittered.
    let jitter = normal(r.effects.jitter_sd_s);
    let clip = JITTER_CLIP_FRACTION * dt;
    let times: Vec<f64> = (0..n)
        .map(|k| {
            if k == 0 {
                0.0
            } else {
                let j = jitter.sample(rng).clamp(-clip, clip);
                round_to(k as f64 * dt + j, TIME_DECIMALS)
            }
        })
        .collect();

    // Each sample shows the state one latency earlier; before the release the
    // bob was held at rest in its initial state.
    let x0 = [
        run.r0_m,
        run.theta0_rad,
        run.r_dot0_m_s,
        run.theta_dot0_rad_s,
    ];
    let mut queries: Vec<(f64, usize, usize)> = vec![];
    for (ch, (name, sensor)) in [
        (RecipeChannel::Stretch, &stretch),
        (RecipeChannel::Angle, &angle),
    ]
    .iter()
    .enumerate()
    {
        if run.records(*name) {
            for (k, t) in times.iter().enumerate() {
                queries.push((t - sensor.latency, ch, k));
            }
        }
    }
    queries.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let sim_times: Vec<f64> = queries.iter().map(|q| q.0.max(0.0)).collect();
    let tol = Tolerances {
        rtol: r.truth.rtol,
        atol: r.truth.atol,
        ..Tolerances::default()
    };
    let traj = simulate(&model, &p, &x0, 0.0, &sim_times, &tol, None).map_err(|source| {
        SynthError::Simulation {
            run: run.name.clone(),
            source,
        }
    })?;
    let mut true_si = [vec![0.0; n], vec![0.0; n]];
    for (q, (_, ch, k)) in queries.iter().enumerate() {
        // State index: r is 0, theta is 1 — the same order as the channels here.
        true_si[*ch][*k] = traj.state(q, *ch);
    }

    // Sensor noise in volts, then the ADC.
    let mut volts: [Option<Vec<f64>>; 2] = [None, None];
    for (ch, (name, sensor)) in [
        (RecipeChannel::Stretch, &stretch),
        (RecipeChannel::Angle, &angle),
    ]
    .iter()
    .enumerate()
    {
        if run.records(*name) {
            volts[ch] = Some(
                true_si[ch]
                    .iter()
                    .map(|&si| sensor.quantise(sensor.volts(si) + sensor.noise_v.sample(rng)))
                    .collect(),
            );
        }
    }
    // Ultrasonic drop-outs: a lost echo reads the converter's low or high end.
    let mut dropout_indices = rand::seq::index::sample(rng, n, run.dropouts).into_vec();
    dropout_indices.sort_unstable();
    let mut dropout_volts = vec![];
    if let Some(v) = &mut volts[0] {
        for &k in &dropout_indices {
            let level = if rng.gen_bool(0.5) {
                stretch.lo
            } else {
                stretch.hi
            };
            v[k] = level;
            dropout_volts.push(level);
        }
    }

    let contents = if run.format == RunFormat::Volts {
        volts_csv(&times, volts[0].as_deref(), volts[1].as_deref())
    } else {
        let si = |ch: usize, sensor: &Channel| -> Option<Vec<f64>> {
            volts[ch]
                .as_ref()
                .map(|v| v.iter().map(|&x| sensor.lin.volts_to_si(x)).collect())
        };
        let s = si(0, &stretch);
        let a = si(1, &angle);
        format!(
            "{SYNTHETIC_NOTE}\n{}",
            run_csv(&times, s.as_deref(), a.as_deref())
        )
    };
    Ok((
        contents,
        RunTruth {
            name: run.name.clone(),
            samples: n,
            dropout_indices,
            dropout_volts,
            steps: traj.stats.steps,
        },
    ))
}

fn volts_csv(times: &[f64], stretch: Option<&[f64]>, angle: Option<&[f64]>) -> String {
    let mut s = format!("{SYNTHETIC_NOTE}\ntime_s");
    if stretch.is_some() {
        s.push_str(",stretch_V");
    }
    if angle.is_some() {
        s.push_str(",angle_V");
    }
    s.push('\n');
    for (k, t) in times.iter().enumerate() {
        s.push_str(&format!("{t:.TIME_DECIMALS$}"));
        for v in [stretch, angle].into_iter().flatten() {
            s.push_str(&format!(",{:.VOLTS_DECIMALS$}", v[k]));
        }
        s.push('\n');
    }
    s
}
