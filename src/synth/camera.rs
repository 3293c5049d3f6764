//! Camera-tracked synthetic datasets: a video tracker's marker track of a rig
//! with an extended bob, air drag and spring mass (MODEL.md "Real rigs").
//!
//! The truth is the general form of the model hierarchy (every switch, the
//! extended bob and air drag on); the marker sits `marker_m` beyond the
//! spring's end on its axis and the tracker adds Gaussian noise per axis and
//! a few jumps (single frames read a fixed distance off in a random direction).
//! Frames are evenly spaced at the frame rate, as a camera takes them.

use super::files::{normal, RunTruth, POSITION_DECIMALS, SYNTHETIC_NOTE, TIME_DECIMALS};
use super::recipe::{CameraRecipe, Recipe, RunRecipe};
use super::truth::{camera_truth_model, camera_truth_parameters};
use super::SynthError;
use crate::model::Model;
use crate::sim::{simulate, Tolerances};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::Distribution;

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

/// One camera run: the marker track as a tracker writes it, what was done
/// to it, and the frames of its tracker jumps.
pub(super) fn camera_run(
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
