//! Pull-test fit: constraints, recovery, linearity, robustness, Deming, errors.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use springid::calib::pull::{
    fit_pull_test, render_text, PointRole, PullError, PullFit, PullOptions,
};
use springid::data::{Direction, PullPoint};

fn pts(xf: &[(f64, f64)]) -> Vec<PullPoint> {
    xf.iter()
        .enumerate()
        .map(|(i, &(x, f))| PullPoint {
            force_n: f,
            extension_m: x,
            direction: None,
            line: i + 2,
        })
        .collect()
}

/// Points of F = ft + k x + k2 x^2 + N(0, sd) at n extensions in [0.01, 0.12] m.
fn synthetic(seed: u64, n: usize, k: f64, ft: f64, k2: f64, sd: f64) -> Vec<PullPoint> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, sd).unwrap();
    let xf: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let x = 0.01 + 0.11 * i as f64 / (n - 1) as f64;
            (x, ft + k * x + k2 * x * x + noise.sample(&mut rng))
        })
        .collect();
    pts(&xf)
}

fn load_real() -> Vec<PullPoint> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/datasets/spring-load-test/pull-test.csv"
    );
    let mut rdr = csv::Reader::from_path(path).unwrap();
    assert_eq!(rdr.headers().unwrap(), vec!["force_N", "extension_m"]);
    rdr.records()
        .enumerate()
        .map(|(i, r)| {
            let r = r.unwrap();
            PullPoint {
                force_n: r[0].parse().unwrap(),
                extension_m: r[1].parse().unwrap(),
                direction: None,
                line: i + 2,
            }
        })
        .collect()
}

#[test]
fn recovers_known_spring_within_ci() {
    // The rig of MODEL.md: k = 172.8 N/m, Ft = 5.71 N; 0.05 N force noise.
    // A 95 % CI misses the truth 5 % of the time; over 40 seeds the miss count
    // is Binomial(40, 0.05): P(> 8 misses) < 1e-3.
    let (k, ft) = (172.8, 5.71);
    let mut miss_k = 0;
    let mut miss_ft = 0;
    for seed in 0..40 {
        let fit = fit_pull_test(
            &synthetic(seed, 15, k, ft, 0.0, 0.05),
            &PullOptions::default(),
        )
        .unwrap();
        assert!(!fit.ft_at_bound);
        miss_k += usize::from(!fit.k.covers(k));
        miss_ft += usize::from(!fit.ft.covers(ft));
    }
    assert!(
        miss_k <= 8 && miss_ft <= 8,
        "misses: k {miss_k}, Ft {miss_ft}"
    );
    let fit = fit_pull_test(
        &synthetic(7, 15, k, ft, 0.0, 0.05),
        &PullOptions {
            rig_mass_kg: Some(1.815),
            ..PullOptions::default()
        },
    )
    .unwrap();
    println!("{}", render_text(&fit));
    // rs = (1.815*9.81 - 5.71)/172.8 = 0.0700 m
    let rs = fit.static_stretch_m.unwrap();
    assert!(rs.covers((1.815 * 9.81 - 5.71) / 172.8), "{rs:?}");
}

#[test]
fn zero_extension_points_bound_pretension() {
    // Line points whose LS intercept is 1.0 N, plus a zero-extension point read
    // at 2.0 N: the spring held 2 N without extending, so Ft >= 2 N and plain
    // least squares (Ft = 1 N) violates the physics.
    let mut xf: Vec<(f64, f64)> = (1..=6)
        .map(|i| {
            let x = 0.01 * i as f64;
            (x, 1.0 + 100.0 * x + if i % 2 == 0 { 0.05 } else { -0.05 })
        })
        .collect();
    xf.push((0.0, 2.0));
    let fit = fit_pull_test(&pts(&xf), &PullOptions::default()).unwrap();
    println!("{}", render_text(&fit));
    assert!(fit.ft_at_bound);
    assert_eq!(fit.n_bounds, 1);
    assert!(fit.ft.value >= 2.0 - 1e-12, "Ft = {}", fit.ft.value);
    assert!(fit.k.value > 0.0);
    // With Ft fixed at 2 N, k is the through-the-point LS slope of F - 2 on x.
    let (sxy, sxx) = xf[..6]
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, f)| (a + x * (f - 2.0), b + x * x));
    assert!((fit.k.value - sxy / sxx).abs() <= 1e-12 * fit.k.value);
    for p in &fit.points {
        if p.role == PointRole::Bound {
            assert!(p.force_n <= fit.ft.value + 1e-12);
        }
    }
    // Ft >= 0 even when no bound point says so: line with a negative intercept.
    let xf: Vec<(f64, f64)> = (1..=5)
        .map(|i| (0.01 * i as f64, (-0.5 + 80.0 * 0.01 * i as f64)))
        .collect();
    let fit = fit_pull_test(&pts(&xf), &PullOptions::default()).unwrap();
    assert!(fit.ft_at_bound && fit.ft.value == 0.0 && fit.k.value > 0.0);
}

#[test]
fn quadratic_term_detected_only_when_present() {
    let opts = PullOptions::default();
    // Stiffening 2000 N/m^2: at x = 0.12 m that is 29 N on top of 21 N, far above 0.02 N noise.
    let fit = fit_pull_test(&synthetic(11, 20, 172.8, 5.71, 2000.0, 0.02), &opts).unwrap();
    let lin = fit.linearity.unwrap();
    println!("{}", lin.verdict);
    assert!(lin.significant && lin.k2.covers(2000.0) && lin.verdict.starts_with("stiffening"));
    // Linear data: the test at 5 % rejects about 5 % of seeds; over 40 seeds
    // more than 8 rejections has probability < 1e-3.
    let rejections = (100..140)
        .filter(|&s| {
            fit_pull_test(&synthetic(s, 20, 172.8, 5.71, 0.0, 0.02), &opts)
                .unwrap()
                .linearity
                .unwrap()
                .significant
        })
        .count();
    assert!(rejections <= 8, "{rejections} false curvature detections");
}

#[test]
fn huber_downweights_injected_outlier() {
    let mut p = synthetic(3, 15, 172.8, 5.71, 0.0, 0.02);
    p[6].force_n += 1.0; // 50 sigma
    let plain = fit_pull_test(&p, &PullOptions::default()).unwrap();
    assert!(
        plain.outlier_lines.contains(&p[6].line),
        "{:?}",
        plain.outlier_lines
    );
    let robust = fit_pull_test(
        &p,
        &PullOptions {
            robust: true,
            ..PullOptions::default()
        },
    )
    .unwrap();
    println!("{}", render_text(&robust));
    let r = robust.robust.as_ref().unwrap();
    let w = r
        .downweighted
        .iter()
        .find(|(l, _)| *l == p[6].line)
        .expect("outlier down-weighted")
        .1;
    assert!(w < 0.1, "weight {w}");
    // The robust slope is closer to the truth than the contaminated LS slope.
    assert!((robust.k.value - 172.8).abs() < (plain.k.value - 172.8).abs());
    assert!(robust.k.covers(172.8));
}

/// `n` pull-test points of the line `F = ft + k x` over 1 to 6 cm of extension,
/// with Gaussian errors of sd `sd_x` [m] on the extension and `sd_f` [N] on the
/// force, and the pull-test fit with a Deming line for lambda = (sd_f / sd_x)^2.
fn errors_in_both(
    (k, ft): (f64, f64),
    (sd_x, sd_f): (f64, f64),
    n: usize,
    seed: u64,
) -> (Vec<(f64, f64)>, f64, PullFit) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let ex = Normal::new(0.0, sd_x).unwrap();
    let ef = Normal::new(0.0, sd_f).unwrap();
    let xf: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let x = 0.01 + 0.05 * (i as f64 / (n - 1) as f64);
            (x + ex.sample(&mut rng), ft + k * x + ef.sample(&mut rng))
        })
        .collect();
    let lambda = (sd_f / sd_x).powi(2);
    let fit = fit_pull_test(
        &pts(&xf),
        &PullOptions {
            deming_lambda: Some(lambda),
            ..PullOptions::default()
        },
    )
    .unwrap();
    (xf, lambda, fit)
}

#[test]
fn deming_respects_the_pre_tension_bound() {
    // A line whose intercept is below zero (no physical pre-tension): Ft >= 0
    // must hold, and with Ft on the bound k must minimise the Deming cost
    // sum (F - Ft - k x)^2 / (lambda + k^2) over the lines through (0, 0).
    let (xf, lambda, fit) = errors_in_both((150.0, -0.4), (0.002, 0.05), 60, 7);
    let d = fit.deming.unwrap();
    assert!(d.ft_at_bound, "{d:?}");
    assert_eq!(d.ft.value, fit.ft_lower_bound_n);
    let cost = |b: f64| -> f64 {
        xf.iter()
            .map(|(x, f)| (f - d.ft.value - b * x).powi(2))
            .sum::<f64>()
            / (lambda + b * b)
    };
    for step in [1e-3, 1e-2, 1.0] {
        assert!(cost(d.k.value) <= cost(d.k.value + step));
        assert!(cost(d.k.value) <= cost(d.k.value - step));
    }
}

#[test]
fn deming_recovers_slope_with_errors_in_x() {
    // Extension errors sd 5 mm, force errors sd 0.05 N: lambda = (0.05/0.005)^2.
    // OLS slope is attenuated by var(x)/(var(x)+var(u)) = 2.08e-4/2.33e-4 = 0.89
    // (about 18 N/m, many SEs); Deming is not.
    let k = 172.8;
    let (_, _, fit) = errors_in_both((k, 5.71), (0.005, 0.05), 200, 42);
    let d = fit.deming.unwrap();
    println!(
        "OLS k = {:.3} +- {:.3}; Deming k = {:.3} +- {:.3}",
        fit.k.value, fit.k.std_error, d.k.value, d.k.std_error
    );
    assert!(d.k.covers(k), "{:?}", d.k);
    assert!(
        !fit.k.covers(k),
        "attenuated OLS slope should miss: {:?}",
        fit.k
    );
}

#[test]
fn load_unload_branches_and_loop_area() {
    // Friction f = 0.3 N: loading needs F = Ft + k x + f, unloading Ft + k x - f.
    // Loop area over [0.02, 0.10] m = 2 f * 0.08 m = 0.048 J.
    let mut p = Vec::new();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let e = Normal::new(0.0, 0.01).unwrap();
    for (dir, sign) in [(Direction::Load, 1.0), (Direction::Unload, -1.0)] {
        for i in 0..9 {
            let x = 0.02 + 0.01 * i as f64;
            p.push(PullPoint {
                force_n: 5.71 + 172.8 * x + sign * 0.3 + e.sample(&mut rng),
                extension_m: x,
                direction: Some(dir),
                line: p.len() + 2,
            });
        }
    }
    let fit = fit_pull_test(&p, &PullOptions::default()).unwrap();
    let b = fit.branches.as_ref().unwrap();
    println!("{}", render_text(&fit));
    assert!(b.branches_differ);
    assert!(
        (b.loop_area_j - 0.048).abs() < 0.002,
        "area {}",
        b.loop_area_j
    );
    // Same data without friction: the branches do not differ.
    for q in p.iter_mut() {
        q.force_n = 5.71 + 172.8 * q.extension_m;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for q in p.iter_mut() {
        q.force_n += e.sample(&mut rng);
    }
    let b = fit_pull_test(&p, &PullOptions::default())
        .unwrap()
        .branches
        .unwrap();
    assert!(!b.branches_differ, "p = {}", b.p_value);
    assert!(b.loop_area_j.abs() < 0.002);
}

#[test]
fn bad_input_is_refused() {
    let o = PullOptions::default();
    let e = fit_pull_test(&pts(&[(0.0, 1.0), (0.0, 2.0)]), &o).unwrap_err();
    assert!(
        matches!(e, PullError::AllBelowPretension { n: 2, .. }),
        "{e}"
    );
    let e = fit_pull_test(&pts(&[(0.0, 1.0), (0.02, 2.0)]), &o).unwrap_err();
    assert!(
        matches!(e, PullError::TooFewPoints { n_on_line: 1, ref lines, .. } if lines == &[3]),
        "{e}"
    );
    let e = fit_pull_test(&pts(&[(0.01, 1.0), (0.02, -2.0)]), &o).unwrap_err();
    assert!(matches!(e, PullError::NegativeForce { line: 3, .. }), "{e}");
    let e = fit_pull_test(&pts(&[(0.01, 1.0), (f64::NAN, 2.0)]), &o).unwrap_err();
    assert!(
        matches!(
            e,
            PullError::NonFinite {
                line: 3,
                field: "extension_m",
                ..
            }
        ),
        "{e}"
    );
    let e = fit_pull_test(&pts(&[(0.01, f64::INFINITY), (0.02, 2.0)]), &o).unwrap_err();
    assert!(
        matches!(
            e,
            PullError::NonFinite {
                line: 2,
                field: "force_N",
                ..
            }
        ),
        "{e}"
    );
    let e = fit_pull_test(&pts(&[(0.01, 3.0), (0.02, 2.0), (0.03, 1.0)]), &o).unwrap_err();
    assert!(matches!(e, PullError::NonPositiveStiffness { .. }), "{e}");
    assert!(e.to_string().contains("k must be > 0"));
    let e = fit_pull_test(&pts(&[(0.01, 1.0), (-0.02, 2.0)]), &o).unwrap_err();
    assert!(
        matches!(e, PullError::NegativeExtension { line: 3, .. }),
        "{e}"
    );
    assert!(matches!(
        fit_pull_test(&[], &o).unwrap_err(),
        PullError::Empty
    ));
}

#[test]
fn real_spring_load_test() {
    let p = load_real();
    assert_eq!(p.len(), 10);
    let plain = fit_pull_test(&p, &PullOptions::default()).unwrap();
    let robust = fit_pull_test(
        &p,
        &PullOptions {
            robust: true,
            ..PullOptions::default()
        },
    )
    .unwrap();
    println!("{}\n{}", render_text(&plain), render_text(&robust));
    // The off-line reading (28.9 cm, 61.23 g) is data line 6.
    let odd = p
        .iter()
        .find(|q| (q.extension_m - 0.031).abs() < 1e-12)
        .unwrap()
        .line;
    assert_eq!(odd, 6);
    let r = robust.robust.as_ref().unwrap();
    let w = r.downweighted.iter().find(|(l, _)| *l == odd).map(|x| x.1);
    assert!(
        w.is_some_and(|w| w < 0.5),
        "robust weights {:?}",
        r.downweighted
    );
    // Every other point keeps a larger weight than the off-line one.
    for q in &robust.points {
        if q.line != odd {
            assert!(q.weight > w.unwrap());
        }
    }
    assert!(plain.k.value > 0.0 && plain.ft.value >= 0.0);
    // Serialises for fits/<dataset>/calibration.json.
    let json = serde_json::to_value(&robust).unwrap();
    assert_eq!(json["points"].as_array().unwrap().len(), 10);
    assert_eq!(json["points"][0]["role"], "bound");
}
