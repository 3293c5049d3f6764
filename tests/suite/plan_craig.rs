//! `springid plan` on the shipped rig: the information algebra, the rig's
//! limits, the bars (prediction against Monte-Carlo refits; a planned
//! second run at least twice as informative on c_theta as the documents' second
//! run) and the command's outputs.

use springid::data::load_dataset;
use springid::data::Channel;
use springid::fit::dynamic::{DynamicOptions, FitSetup, Latency};
use springid::fit::identify::{prepare, solve, IdentifyRequest};
use springid::fit::RobustLoss;
use springid::model::SpringPendulum;
use springid::plan::info::{information, marginal};
use springid::plan::verify::verify;
use springid::plan::{search, Criterion, Design, Infeasible, PlanContext, SearchOptions};
use springid::sim::simulate;
use statrs::distribution::{ContinuousCDF, FisherSnedecor};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

const DATASET: &str = "datasets/craig-2017";

/// The model the investigation accepts for this dataset, fitted to `runs`.
fn context(runs: &[&str], model: &str, latency: bool) -> PlanContext<'static> {
    let ds = load_dataset(Path::new(DATASET)).unwrap();
    let model: &'static SpringPendulum =
        Box::leak(Box::new(SpringPendulum::from_name(model).unwrap()));
    let req = IdentifyRequest {
        model: model.clone(),
        runs: runs.iter().map(|s| s.to_string()).collect(),
        free: None,
        values: vec![],
        offsets: false,
        priors: vec![],
        noise: BTreeMap::new(),
        loss: RobustLoss::Huber { scale: 3.0 },
        latency: if latency {
            vec![Latency {
                channel: Channel::Stretch,
                seconds: 0.0,
                free: true,
            }]
        } else {
            vec![]
        },
        options: DynamicOptions::default(),
    };
    let prepared = prepare(&ds, &req).unwrap();
    let fit = solve(model, &prepared, &req).unwrap();
    assert!(
        fit.result.converged,
        "{:?} after {} iterations",
        fit.result.termination, fit.result.iterations
    );
    PlanContext::new(
        model,
        fit.solved.clone(),
        &prepared.setup.params,
        &BTreeMap::new(),
        ds.limits,
        DynamicOptions::default().tol,
    )
    .unwrap()
}

fn both() -> Vec<Channel> {
    vec![Channel::Stretch, Channel::Angle]
}

fn release(r0: f64, theta0: f64) -> Design {
    Design {
        r0,
        theta0,
        r_dot0: 0.0,
        theta_dot0: 0.0,
        duration_s: 60.0,
        rate_hz: 100.0,
        channels: both(),
    }
}

fn options(criterion: Criterion, refine: usize) -> SearchOptions {
    SearchOptions {
        criterion,
        grid: 5,
        velocity: false,
        durations: vec![60.0],
        rates: vec![100.0],
        channel_sets: vec![both()],
        refine_starts: refine,
        refine_budget: 40,
        top: 3,
        candidates: vec![],
    }
}

fn rel_diff(a: &nalgebra::DMatrix<f64>, b: &nalgebra::DMatrix<f64>) -> f64 {
    // Entries compared on the scale of their row and column diagonals.
    let mut worst: f64 = 0.0;
    for i in 0..a.nrows() {
        for j in 0..a.ncols() {
            let scale = (a[(i, i)] * a[(j, j)]).sqrt().max(1e-300);
            worst = worst.max((a[(i, j)] - b[(i, j)]).abs() / scale);
        }
    }
    worst
}

/// Runs inform the shared parameters additively once each run's own initial
/// state is eliminated: the joint problem's marginal information equals the
/// runs so far plus the design alone (the block structure guarantees it).
/// And the swing model is symmetric under theta -> -theta, so mirror releases
/// carry the same information (forward finite differences break this).
#[test]
fn information_adds_over_runs_and_mirror_releases_agree() {
    let ctx = context(&["free-1"], "truth+spring-cubic", true);
    let d = release(0.10, 0.35);
    let alone = ctx.design_information(&d).unwrap();
    let mut joint: FitSetup = ctx.base.clone();
    joint.runs.push(ctx.design_run(&d, "planned").unwrap());
    let full = information(ctx.model, &joint, &ctx.tol).unwrap();
    let summed = &ctx.prior_info + &alone;
    let got = marginal(&full, ctx.n_shared);
    assert!(
        rel_diff(&got, &summed) < 1e-9,
        "joint {got} vs summed {summed}"
    );
    let mirror = ctx.design_information(&release(0.10, -0.35)).unwrap();
    // Integration to rtol 1e-9 on both sides.
    assert!(
        rel_diff(&alone, &mirror) < 1e-6,
        "+theta0 {alone} vs -theta0 {mirror}"
    );
}

/// A release the rig cannot record is rejected with the reason, and every
/// proposal stays inside the limits when simulated independently, finely.
#[test]
fn designs_respect_the_rigs_limits() {
    let ctx = context(&["free-1"], "truth", false);
    let limits = ctx.limits;
    let angle = limits.angle.unwrap();
    let stretch = limits.stretch.unwrap();
    assert!((angle.max - 25f64.to_radians()).abs() < 1e-12);
    assert!((stretch.max - 0.160).abs() < 1e-12 && stretch.min == 0.0);
    match ctx.design_information(&release(0.08, 0.5)) {
        Err(Infeasible::OutOfRange {
            channel, time_s, ..
        }) => {
            assert_eq!(channel, Channel::Angle);
            assert_eq!(time_s, 0.0);
        }
        other => panic!("0.5 rad > 25 deg accepted: {:?}", other.map(|_| ())),
    }
    // Recording the angle only, the ultrasonic's range does not bind, but a
    // release far below equilibrium throws the bob up until the spring goes slack.
    let rs = ctx.static_stretch();
    let mut high = release(2.3 * rs, 0.1);
    high.channels = vec![Channel::Angle];
    assert!(matches!(
        ctx.design_information(&high),
        Err(Infeasible::SpringSlack { .. })
    ));
    let outcome = search(&ctx, &options(Criterion::D, 2));
    assert!(!outcome.proposals.is_empty());
    for p in &outcome.proposals {
        let d = &p.design;
        let times: Vec<f64> = (0..=(d.duration_s * 2000.0) as usize)
            .map(|k| k as f64 / 2000.0)
            .collect();
        let traj = simulate(
            ctx.model,
            &ctx.base.params,
            &d.state(),
            0.0,
            &times,
            &ctx.tol,
            None,
        )
        .unwrap();
        for k in 0..times.len() {
            let (r, th) = (traj.state(k, 0), traj.state(k, 1));
            assert!(r > 0.0 && stretch.contains(r), "r = {r} at {}", times[k]);
            assert!(angle.contains(th), "theta = {th} at {}", times[k]);
        }
    }
    // Best first.
    for w in outcome.proposals.windows(2) {
        assert!(w[0].value() <= w[1].value());
    }
}

/// A parameter the runs so far cannot resolve gets the experiment that resolves it.
#[test]
fn an_unidentifiable_parameter_gets_its_remedy() {
    // The nearly vertical bounce barely swings: the pivot's viscous damping is
    // not identifiable from it.
    let ctx = context(&["bounce-decay"], "truth", false);
    let o = options(Criterion::D, 1);
    let outcome = search(&ctx, &o);
    let j = ctx.free_index("c_theta").unwrap();
    assert!(!ctx.identifiable(&outcome.before, j));
    let remedies = springid::plan::remedies(&ctx, &o, &outcome);
    let r = remedies
        .iter()
        .find(|r| r.param == j)
        .expect("c_theta listed");
    let (best, ok) = r.best.as_ref().expect("a feasible run exists");
    assert!(*ok);
    let s = best.outcome.as_ref().unwrap();
    assert!(s.predicted.sd[j] < ctx.scales[j]);
    assert!(
        best.design.theta0.abs() > 0.2,
        "a swing is needed: {:?}",
        best.design
    );
}

/// 99% interval of a ratio of standard deviations sd_a / sd_b from n_a and n_b
/// normal samples with sample ratio `ratio` (F distribution).
fn sd_ratio_interval(ratio: f64, n_a: usize, n_b: usize) -> (f64, f64) {
    let f = FisherSnedecor::new((n_a - 1) as f64, (n_b - 1) as f64).unwrap();
    (
        ratio / f.inverse_cdf(0.995).sqrt(),
        ratio / f.inverse_cdf(0.005).sqrt(),
    )
}

/// Bar: the predicted half-widths agree with Monte-Carlo refits within +-20 %
/// for every free parameter. With 16 refits a ratio's 99 % sampling interval
/// is about +-40 %, so the test asks that the interval meets [0.8, 1.2]
/// (the note quotes 100 refits).
#[test]
fn predicted_half_widths_agree_with_monte_carlo_refits() {
    let ctx = context(&["free-1", "free-2"], "truth+spring-cubic", true);
    let target = Criterion::Target(vec![
        ctx.free_index("c_theta").unwrap(),
        ctx.free_index("tau_c").unwrap(),
    ]);
    let outcome = search(&ctx, &options(target, 1));
    let best = &outcome.proposals[0].design;
    let v = verify(&ctx, Some(best), 16, 7, &DynamicOptions::default(), None).unwrap();
    assert_eq!(v.converged, 16);
    assert_eq!(v.parameters.len(), ctx.names.len());
    for (name, a) in &v.parameters {
        assert!(
            a.ratio_99[0] <= 1.2 && a.ratio_99[1] >= 0.8,
            "{name}: predicted/realised {:.3}, 99% range {:?}",
            a.ratio,
            a.ratio_99
        );
    }
}

/// Bar: with free-1 as the only run, the best target design for c_theta and
/// tau_c narrows c_theta at least twice as much as the documents' second run
/// (released from rest at theta0 = -0.274 rad, r0 = 0.046 m; 60 s at 100 Hz),
/// by the Fisher prediction, and the refits confirm the planned run is the
/// narrower with a ratio consistent with the prediction.
#[test]
fn planned_run_beats_the_documents_second_run_on_c_theta() {
    let ctx = context(&["free-1"], "truth+spring-cubic", true);
    let jc = ctx.free_index("c_theta").unwrap();
    let target = Criterion::Target(vec![jc, ctx.free_index("tau_c").unwrap()]);
    let outcome = search(&ctx, &options(target.clone(), 2));
    let best = &outcome.proposals[0];
    let second = springid::plan::score(&ctx, &release(0.046, -0.274), &target).unwrap();
    let s = best.outcome.as_ref().unwrap();
    let predicted_ratio = second.predicted.sd[jc] / s.predicted.sd[jc];
    assert!(
        predicted_ratio >= 2.0,
        "c_theta: documents' run {:.3e} vs planned {:.3e} ({predicted_ratio:.2}x)",
        second.predicted.sd[jc],
        s.predicted.sd[jc]
    );
    let n = 16;
    let opts = DynamicOptions::default();
    let planned = verify(&ctx, Some(&best.design), n, 11, &opts, None).unwrap();
    let documents = verify(&ctx, Some(&release(0.046, -0.274)), n, 12, &opts, None).unwrap();
    let realised =
        documents.parameters["c_theta"].realised / planned.parameters["c_theta"].realised;
    let (lo, hi) = sd_ratio_interval(realised, documents.converged, planned.converged);
    assert!(
        lo > 1.0 && hi >= 2.0 && lo <= predicted_ratio && predicted_ratio <= hi,
        "realised ratio {realised:.2} (99% [{lo:.2}, {hi:.2}]) vs predicted {predicted_ratio:.2}"
    );
}

/// The command writes the JSON the issue names, a run TOML that loads as run
/// metadata, and refuses to overwrite without --force.
#[test]
fn plan_command_writes_json_and_a_loadable_run_toml() {
    let out = tempfile::tempdir().unwrap();
    let args = |grid: &str| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_springid"));
        c.args([
            "plan",
            DATASET,
            "--runs",
            "free-1",
            "--grid",
            grid,
            "--refine",
            "0",
            "--top",
            "2",
            "--sensors",
            "stretch_m+angle_rad,angle_rad",
            "--json",
            "--out",
        ])
        .arg(out.path());
        c
    };
    let run = args("3").output().unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(v["schema_version"], 1);
    assert_eq!(v["kind"], "plan");
    let proposals = v["proposals"].as_array().unwrap();
    assert_eq!(proposals.len(), 2);
    let mut last = 0.0;
    for p in proposals {
        for key in [
            "r0",
            "theta0",
            "r_dot0",
            "theta_dot0",
            "duration_s",
            "rate_hz",
            "criterion_value",
        ] {
            assert!(p[key].is_number(), "{key} missing in {p}");
        }
        let hw = p["predicted_half_width"].as_object().unwrap();
        assert!(hw.contains_key("c_theta") && hw.contains_key("k"));
        let c = p["criterion_value"].as_f64().unwrap();
        assert!(c >= last);
        last = c;
    }
    assert_eq!(v["search"]["grid_designs"], 18);
    // The run file, with a recording beside it, is a valid run of a dataset.
    let toml_path = out.path().join("craig-2017/runs/planned-1.toml");
    let ds_dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(ds_dir.path().join("runs")).unwrap();
    std::fs::copy(
        format!("{DATASET}/rig.toml"),
        ds_dir.path().join("rig.toml"),
    )
    .unwrap();
    std::fs::copy(&toml_path, ds_dir.path().join("runs/planned-1.toml")).unwrap();
    std::fs::copy(
        format!("{DATASET}/runs/free-1.csv"),
        ds_dir.path().join("runs/planned-1.csv"),
    )
    .unwrap();
    let ds = load_dataset(ds_dir.path()).unwrap();
    let meta = &ds.runs[0].meta;
    assert_eq!(meta.kind, Some(springid::data::RunKind::Free));
    assert_eq!(meta.role, Some(springid::data::Role::Estimate));
    assert_eq!(meta.initial.r_dot, Some(0.0));
    assert_eq!(meta.initial.theta_dot, Some(0.0));
    assert_eq!(meta.initial.r, None);
    // Same inputs: same bytes, no --force needed; other inputs: refused.
    assert!(args("3").output().unwrap().status.success());
    let again = args("4").output().unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("force"));
}

/// Issue 25: a release at rest at the static stretch (nothing moves) informs
/// the parameters only through the static stretch `r_s = (mu g - Ft) / k`:
/// every parameter's sensitivity is `dr_s/dp` times one response, so its
/// information on the physical parameters has rank one. With its
/// sensitivities blown up to 1e305 it had full rank and `plan` on free-1
/// ranked it first; now the command does not propose it.
#[test]
fn a_release_at_rest_informs_only_the_static_stretch_and_is_not_proposed() {
    let ctx = context(&["free-1"], "truth", false);
    let rs = ctx.static_stretch();
    // Nothing moves: the plan does not score it (its record would be refused
    // by `fit` as carrying no information about the dynamics) ...
    assert!(matches!(
        ctx.design_information(&release(rs, 0.0)),
        Err(Infeasible::NoMotion { spread_over_noise }) if spread_over_noise < 1.0
    ));
    // ... and what it would tell is the static stretch alone.
    let f = ctx.information_of(&release(rs, 0.0)).unwrap();
    let n = ctx.names.len();
    let mut rel = f.view((0, 0), (n, n)).into_owned();
    for i in 0..n {
        for j in 0..n {
            rel[(i, j)] *= ctx.scales[i] * ctx.scales[j];
        }
    }
    assert!(rel.iter().all(|v| v.is_finite()), "{rel}");
    let mut eig: Vec<f64> = rel.symmetric_eigenvalues().iter().copied().collect();
    eig.sort_by(|a, b| b.total_cmp(a));
    assert!(eig[0] > 0.0, "the static stretch is measured: {eig:?}");
    assert!(
        eig[1].abs() <= 1e-9 * eig[0],
        "rank one expected, relative eigenvalues {eig:?}"
    );

    let out = tempfile::tempdir().unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_springid"))
        .args(["plan", DATASET, "--runs", "free-1", "--json", "--out"])
        .arg(out.path())
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    for p in v["proposals"].as_array().unwrap() {
        let at_rest = p["theta0"].as_f64().unwrap().abs() < 1e-3
            && p["theta_dot0"].as_f64().unwrap() == 0.0
            && p["r_dot0"].as_f64().unwrap() == 0.0
            && (p["r0"].as_f64().unwrap() - rs).abs() < 1e-3;
        assert!(!at_rest, "a release at rest proposed: {p}");
    }

    // A candidate of the user's own at rest is said to have no motion, in
    // the JSON and in words; one that swings is scored.
    let run = Command::new(env!("CARGO_BIN_EXE_springid"))
        .args(["plan", DATASET, "--runs", "free-1", "--grid", "2", "--out"])
        .arg(out.path())
        .args(["--force", "--candidate"])
        .arg(format!("r={rs},theta=0"))
        .args(["--candidate", "r=0.09,theta=0.1"])
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        said.contains("m: no motion: the simulated record spreads"),
        "{said}"
    );
    assert!(said.contains("r0 = 0.0900 m: criterion"), "{said}");
}
