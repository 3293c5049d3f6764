//! The hinged-bob fit benchmark of `springid bench` (issue 27): a 25 s camera
//! track at 30 frames/s of a slotted mass on a hook (the rig of
//! `datasets/hook-rig`, its marker on the bob's lower edge, see [`MARKER_M`]),
//! fitted with the model that made it.

use super::{median_time, FitBench, RealisationFit};
use crate::data::Channel;
use crate::fit::dynamic::{
    fit_dynamic, ChannelData, DynamicFit, DynamicOptions, FitSetup, MarkerOffset, Observation,
    RunData,
};
use crate::fit::identify::{camera_polar, start_value_and_rate};
use crate::model::{Model, SpringPendulum};
use crate::sim::{simulate, IntegrationError, Tolerances};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// The benchmark's model.
pub const HINGE_MODEL: &str = "truth+hinged-bob+air-drag";

/// Its true parameters (datasets/hook-rig's truth) in the model's order:
/// `k, Ft, c_r, c_theta, tau_c, c_d, c_h, d_h, I_h, m, m_s, l, g`.
pub const HINGE_TRUTH: [f64; 13] = [
    25.6, 0.8, 0.004, 2e-4, 0.0, 0.001, 1e-4, 0.04, 2.1e-4, 0.4, 0.03, 0.35, 9.81,
];

/// The marker on the bob, from the hook [m]: on the bob's lower edge, twice
/// as far from the hook as the bob's centre (d_h = 0.04 m). A marker on the
/// centre itself (hook-rig's 0.04 m) hardly sees the bob's swing about the
/// hook, whose fast mode turns the bob about a point near its centre: there
/// the fitted phi0 came out with standard errors of 0.2 to 9 rad over five
/// noise realisations (seeds 2017-2021), and the fits crawled through that
/// flat valley for 0.5 to 11 s (`springid bench` at 5286fd5; `cargo run
/// --release --example hinge_marker` prints the standard errors). A benchmark
/// times a well-posed fit: from the lower edge phi0's standard error is 0.004
/// to 0.013 rad.
const MARKER_M: f64 = 0.08;
/// The tracking noise per axis [m].
const NOISE_M: f64 = 1e-3;

/// What the benchmark fits, for its row.
fn case() -> String {
    format!(
        "{HINGE_MODEL}, 1 camera run 25 s @ 30 frames/s (hook-rig truth, the marker on the bob's lower edge 8 cm from the hook), 9 parameters + 6 initial states free (phi0, phi'0 among them), marker held"
    )
}

/// The physical parameters fitted (indices into [`HINGE_TRUTH`]): all but the rig constants.
const FREE: [usize; 9] = [0, 1, 2, 3, 4, 5, 6, 7, 8];

/// The camera run: released from rest at 0.4 rad with r0 = 0.17 m, 25 s at
/// 30 frames/s, seeded white noise; its initial state starts from the first
/// frames (the bob along the spring), as `fit` starts it.
pub fn hinged_camera_run(seed: u64) -> Result<RunData, IntegrationError> {
    hinged_camera_run_at(seed, MARKER_M)
}

/// [`hinged_camera_run`] with the marker `marker_m` from the hook.
pub fn hinged_camera_run_at(seed: u64, marker_m: f64) -> Result<RunData, IntegrationError> {
    let model = SpringPendulum::from_name(HINGE_MODEL).expect("a known model");
    let times: Vec<f64> = (0..=750).map(|i| i as f64 / 30.0).collect();
    let tol = Tolerances {
        rtol: 1e-11,
        atol: 1e-13,
        ..Tolerances::default()
    };
    let x0 = [0.17, 0.4, 0.0, 0.0, 0.4, 0.0];
    let traj = simulate(&model, &HINGE_TRUTH, &x0, 0.0, &times, &tol, None)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, NOISE_M).expect("positive noise level");
    let (mut ds, mut dp) = (vec![0.0; 12], vec![0.0; 2 * HINGE_TRUTH.len()]);
    let (mut xs, mut ys) = (vec![], vec![]);
    for k in 0..times.len() {
        let x: Vec<f64> = (0..6).map(|i| traj.state(k, i)).collect();
        let pos = model
            .marker_position(&x, &HINGE_TRUTH, marker_m, &mut ds, &mut dp)
            .expect("a marker on the bob");
        xs.push(pos.x_m + normal.sample(&mut rng));
        ys.push(pos.y_m + normal.sample(&mut rng));
    }
    let l = HINGE_TRUTH[11];
    let (r, theta) = camera_polar(&xs, &ys, (0.0, 0.0), l + marker_m);
    let (r0, r_dot0) = start_value_and_rate(&times, &r);
    let (theta0, theta_dot0) = start_value_and_rate(&times, &theta);
    let channel = |name, observes, values| ChannelData {
        name,
        observes,
        values,
        sigma: NOISE_M,
    };
    Ok(RunData {
        name: "hook-1".into(),
        time_s: times,
        channels: vec![
            channel(Channel::X, Observation::MarkerX, xs),
            channel(Channel::Y, Observation::MarkerY, ys),
        ],
        initial: vec![r0, theta0, r_dot0, theta_dot0, theta0, theta_dot0],
        initial_free: vec![true; 6],
        offsets: vec![0.0, 0.0],
        bob: None,
        scale: None,
    })
}

/// The setup: the nine physical parameters free from `identify::prepare`'s
/// kind of start (k 5 % off, as a label gives it, Ft from the static stretch,
/// 60 s damping time constants, the bob's centre and radius of gyration a
/// quarter of its 6 cm size), the marker held as rig.toml gives it.
pub fn hinged_setup(run: RunData) -> FitSetup {
    hinged_setup_at(run, MARKER_M)
}

/// [`hinged_setup`] for a run filmed with the marker `marker_m` from the hook.
pub fn hinged_setup_at(run: RunData, marker_m: f64) -> FitSetup {
    let mut start = HINGE_TRUTH.to_vec();
    let (m, ms, l, g) = (start[9], start[10], start[11], start[12]);
    let big_m = m + ms / 3.0;
    let mu = m + ms / 2.0;
    let k = 1.05 * HINGE_TRUTH[0];
    let r_med = crate::signal::median(
        &camera_polar(
            &run.channels[0].values,
            &run.channels[1].values,
            (0.0, 0.0),
            l + marker_m,
        )
        .0,
    );
    let (d, inertia) = (0.015, m * 0.015f64.powi(2));
    start[..9].copy_from_slice(&[
        k,
        (mu * g - k * r_med).max(0.0),
        2.0 * big_m / 60.0,
        2.0 * big_m * (l + 0.07).powi(2) / 60.0,
        1e-4 * mu * g * (l + 0.07),
        big_m / 150.0,
        2.0 * (m * d * d + inertia) / 60.0,
        d,
        inertia,
    ]);
    FitSetup {
        params: start,
        free: FREE.to_vec(),
        runs: vec![run],
        offsets: false,
        priors: vec![],
        latency: vec![],
        marker: Some(MarkerOffset {
            value: marker_m,
            free: false,
            lower: -1.5 * marker_m,
            upper: 1.5 * marker_m,
        }),
        limits: vec![],
        bobs: None,
    }
}

/// Time the fit on one thread (`repeats` times, the median), bar 1 s.
pub fn hinged_fit_bench(
    repeats: usize,
    seed: u64,
    options: &DynamicOptions,
) -> Result<(FitBench, DynamicFit), IntegrationError> {
    let model = SpringPendulum::from_name(HINGE_MODEL).expect("a known model");
    let setup = hinged_setup(hinged_camera_run(seed)?);
    let one = super::pool(1);
    let (seconds, fit) = one.install(|| {
        median_time(repeats.max(1), || {
            fit_dynamic(&model, &setup, options).expect("the fit starts")
        })
    });
    let row = super::fit_row(
        (case(), 1, repeats.max(1)),
        ((seconds, 1.0, seconds), "the bar of issue 27: 1 s".into()),
        (1.0, super::BarOn::Seconds),
        &fit,
    );
    Ok((row, fit))
}

/// Time one fit per noise realisation (seeds `seed`, `seed + 1`, ...) on one
/// thread; the row's median is over the realisations. The fit's path depends
/// on the noise (the bob's own mode and the pivot's damping terms form curved,
/// nearly flat valleys), so repeats of one realisation time one path only.
pub fn hinged_realisations_bench(
    realisations: usize,
    seed: u64,
    options: &DynamicOptions,
) -> Result<FitBench, IntegrationError> {
    let mut timed = vec![];
    for s in seed..seed + realisations.max(1) as u64 {
        let (row, fit) = hinged_fit_bench(1, s, options)?;
        timed.push((s, row.median_ms / 1e3, fit));
    }
    timed.sort_by(|a, b| a.1.total_cmp(&b.1));
    let n = timed.len();
    let seconds = crate::signal::median(&timed.iter().map(|t| t.1).collect::<Vec<_>>());
    let seeds = match n {
        1 => format!("seed {seed}"),
        _ => format!("seeds {seed}-{}", seed + n as u64 - 1),
    };
    let mut row = super::fit_row(
        (
            format!(
                "{}; one fit per noise realisation ({seeds}), the median over them",
                case()
            ),
            1,
            n,
        ),
        ((seconds, 1.0, seconds), "the bar of issue 27: 1 s".into()),
        (1.0, super::BarOn::Seconds),
        &timed[n / 2].2,
    );
    row.converged = timed.iter().all(|t| t.2.result.converged);
    timed.sort_by_key(|t| t.0);
    row.realisations = Some(
        timed
            .iter()
            .map(|(s, secs, fit)| RealisationFit {
                seed: *s,
                ms: secs * 1e3,
                iterations: fit.total_iterations,
                converged: fit.result.converged,
                termination: fit.result.termination.text().to_string(),
            })
            .collect(),
    );
    Ok(row)
}
