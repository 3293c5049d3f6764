use super::*;
use crate::fit::observe::CostHistory;
use crate::fit::RobustLoss;
use std::sync::Mutex;

/// Rosenbrock as least squares; records every evaluated point.
struct Rosen {
    seen: Mutex<Vec<DVector<f64>>>,
    fail_above: f64,
}

impl LeastSquaresProblem for Rosen {
    fn n_params(&self) -> usize {
        2
    }
    fn n_residuals(&self) -> usize {
        2
    }
    fn evaluate(&self, p: &DVector<f64>, want: bool) -> Result<Evaluation, EvalFailure> {
        self.seen.lock().unwrap().push(p.clone());
        if p.amax() > self.fail_above {
            return Err(EvalFailure::new(format!("blow-up at |p| = {}", p.amax())));
        }
        let r = DVector::from_vec(vec![10.0 * (p[1] - p[0] * p[0]), 1.0 - p[0]]);
        let j = DMatrix::from_row_slice(2, 2, &[-20.0 * p[0], 10.0, -1.0, 0.0]);
        Ok(Evaluation {
            residuals: r,
            jacobian: want.then(|| j.into()),
        })
    }
}

fn rosen(fail_above: f64) -> Rosen {
    Rosen {
        seen: Mutex::new(Vec::new()),
        fail_above,
    }
}

#[test]
fn unbounded_rosenbrock_reaches_minimum() {
    let p = rosen(f64::INFINITY);
    let x0 = DVector::from_vec(vec![-1.2, 1.0]);
    let r = fit(&p, &x0, &Bounds::unbounded(2), &LmOptions::default()).unwrap();
    assert!(r.converged, "{:?}", r.termination);
    assert!((r.parameters[0] - 1.0).abs() < 1e-9 && (r.parameters[1] - 1.0).abs() < 1e-9);
    assert!(r.chi_square < 1e-20);
    assert_eq!(r.evaluations, p.seen.lock().unwrap().len());
}

#[test]
fn bounds_hold_at_every_iterate_and_active_bound_is_reported() {
    let p = rosen(f64::INFINITY);
    let b = Bounds::new(vec![-2.0, -2.0], vec![0.5, 2.0]).unwrap();
    let x0 = DVector::from_vec(vec![-1.2, 1.0]);
    let r = fit(&p, &x0, &b, &LmOptions::default()).unwrap();
    for q in p.seen.lock().unwrap().iter() {
        assert!(q[0] >= -2.0 && q[0] <= 0.5 && q[1] >= -2.0 && q[1] <= 2.0);
    }
    // Constrained minimum: x1 = 0.5 on the bound, x2 = x1^2.
    assert!(r.converged, "{:?}", r.termination);
    assert_eq!(r.parameters[0], 0.5);
    assert!((r.parameters[1] - 0.25).abs() < 1e-9);
    assert_eq!(r.at_bound[0], Some(BoundSide::Upper));
    assert_eq!(r.at_bound[1], None);
    let u = r.uncertainty.unwrap();
    assert!(u.standard_errors[0].is_none());
}

#[test]
fn failed_evaluations_are_rejected_steps_with_reasons() {
    // A huge initial trust region makes the first trials leave the region
    // where the problem can be evaluated.
    let p = rosen(3.0);
    let x0 = DVector::from_vec(vec![-1.2, 1.0]);
    let opts = LmOptions {
        initial_step_factor: 1e4,
        ..LmOptions::default()
    };
    let r = fit(&p, &x0, &Bounds::unbounded(2), &opts).unwrap();
    assert!(!r.failed_evaluations.is_empty());
    assert!(r.failed_evaluations[0].reason.contains("blow-up"));
    assert!(r.converged, "{:?}", r.termination);
    assert!((r.parameters[0] - 1.0).abs() < 1e-9);
    assert!(r.parameters.iter().all(|v| v.is_finite()));
}

#[test]
fn always_failing_trials_stop_with_a_failure_termination() {
    // Anything other than the start fails.
    struct OnlyStart;
    impl LeastSquaresProblem for OnlyStart {
        fn n_params(&self) -> usize {
            1
        }
        fn n_residuals(&self) -> usize {
            2
        }
        fn evaluate(&self, p: &DVector<f64>, want: bool) -> Result<Evaluation, EvalFailure> {
            if p[0] != 2.0 {
                return Err(EvalFailure::new("integrator step size underflow"));
            }
            Ok(Evaluation {
                residuals: DVector::from_vec(vec![p[0], p[0] - 1.0]),
                jacobian: want.then(|| DMatrix::from_element(2, 1, 1.0).into()),
            })
        }
    }
    let r = fit(
        &OnlyStart,
        &DVector::from_vec(vec![2.0]),
        &Bounds::unbounded(1),
        &LmOptions::default(),
    )
    .unwrap();
    assert!(!r.converged);
    assert!(matches!(
        r.termination,
        Termination::TooManyFailures | Termination::StuckAtFailure
    ));
    assert_eq!(r.parameters, vec![2.0]);
    assert_eq!(r.failed_evaluations.len(), r.evaluations - 1);
}

/// Straight line y = a + b t with sigma = 1 and three gross outliers.
struct Line {
    t: Vec<f64>,
    y: Vec<f64>,
}
impl LeastSquaresProblem for Line {
    fn n_params(&self) -> usize {
        2
    }
    fn n_residuals(&self) -> usize {
        self.t.len()
    }
    fn evaluate(&self, p: &DVector<f64>, want: bool) -> Result<Evaluation, EvalFailure> {
        let m = self.t.len();
        let r = DVector::from_fn(m, |i, _| p[0] + p[1] * self.t[i] - self.y[i]);
        let j = DMatrix::from_fn(m, 2, |i, c| if c == 0 { 1.0 } else { self.t[i] });
        Ok(Evaluation {
            residuals: r,
            jacobian: want.then(|| j.into()),
        })
    }
}

/// An exponential decay `y = A exp(-k t)` whose residuals carry a step
/// function of the parameters, as an adaptive integrator's do: each moves by
/// `eps u_i g(k)`, `g` a sawtooth of period 1e-9 in the rate and `u` the data's
/// noise, so chi-square jumps by up to 2 eps sum u_i^2 = 2e-3 for a step of
/// any length. The Jacobian is the smooth model's, as the sensitivities are
/// the smooth problem's.
struct JitteryDecay {
    t: Vec<f64>,
    y: Vec<f64>,
    u: Vec<f64>,
    /// Size of the jitter (1e-6; 0 for the smooth problem).
    eps: f64,
}
impl LeastSquaresProblem for JitteryDecay {
    fn n_params(&self) -> usize {
        2
    }
    fn n_residuals(&self) -> usize {
        self.t.len()
    }
    fn evaluate(&self, p: &DVector<f64>, want: bool) -> Result<Evaluation, EvalFailure> {
        let m = self.t.len();
        let g = (p[1] * 1e9).rem_euclid(1.0);
        let r = DVector::from_fn(m, |i, _| {
            p[0] * (-p[1] * self.t[i]).exp() - self.y[i] + self.eps * self.u[i] * g
        });
        let j = DMatrix::from_fn(m, 2, |i, c| {
            let e = (-p[1] * self.t[i]).exp();
            if c == 0 {
                e
            } else {
                -p[0] * self.t[i] * e
            }
        });
        Ok(Evaluation {
            residuals: r,
            jacobian: want.then(|| j.into()),
        })
    }
}

#[test]
fn a_cost_with_integration_noise_ends_at_the_relative_offset_not_at_xtol() {
    let m = 1000;
    let t: Vec<f64> = (0..m).map(|i| 3.0 * i as f64 / m as f64).collect();
    let mut seed = 21u64;
    let u: Vec<f64> = (0..m)
        .map(|_| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            // Uniform on [-sqrt 3, sqrt 3]: unit variance.
            (((seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5) * 12f64.sqrt()
        })
        .collect();
    let y: Vec<f64> = t
        .iter()
        .zip(&u)
        .map(|(t, u)| 50.0 * (-1.3 * t).exp() + u)
        .collect();
    let smooth = JitteryDecay { t, y, u, eps: 0.0 };
    let tight = LmOptions {
        relative_offset_tol: Some(1e-6),
        ..LmOptions::default()
    };
    let start = |i: usize| DVector::from_vec(vec![20.0 + 2.0 * i as f64, 0.5 + 0.1 * i as f64]);
    let optimum = fit(&smooth, &start(0), &Bounds::unbounded(2), &tight).unwrap();
    let se: Vec<f64> = optimum
        .uncertainty
        .as_ref()
        .unwrap()
        .standard_errors
        .iter()
        .map(|s| s.unwrap())
        .collect();
    let jittery = JitteryDecay {
        eps: 1e-6,
        ..smooth
    };
    let opts = LmOptions {
        ftol: 1e-10,
        xtol: 1e-10,
        gtol: 1e-10,
        relative_offset_tol: Some(0.003),
        ..LmOptions::default()
    };
    // Without the noise rule 6 of these 40 starts grind down to xtol (11 to 16
    // evaluations instead of 3 to 6).
    for i in 0..40 {
        let r = fit(&jittery, &start(i), &Bounds::unbounded(2), &opts).unwrap();
        assert!(
            matches!(
                r.termination,
                Termination::RelativeOffset | Termination::RelativeOffsetAtNoise
            ) && r.evaluations <= 8,
            "start {i}: {:?} after {} evaluations",
            r.termination,
            r.evaluations
        );
        // Within sqrt(2) x 0.003 standard errors of the smooth optimum, plus
        // what the jitter itself moves it.
        for j in 0..2 {
            let off = (r.parameters[j] - optimum.parameters[j]) / se[j];
            assert!(
                off.abs() < 0.005,
                "start {i}: parameter {j} {off} standard errors off"
            );
        }
    }
}

#[test]
fn huber_and_cauchy_resist_outliers_and_count_them() {
    let t: Vec<f64> = (0..40).map(|i| i as f64 * 0.25).collect();
    // Deterministic +-0.5 "noise" plus three outliers of +30.
    let mut y: Vec<f64> = t
        .iter()
        .enumerate()
        .map(|(i, t)| 1.0 + 2.0 * t + if i % 2 == 0 { 0.5 } else { -0.5 })
        .collect();
    for i in [5, 17, 33] {
        y[i] += 30.0;
    }
    let line = Line { t, y };
    let x0 = DVector::from_vec(vec![0.0, 0.0]);
    let plain = fit(&line, &x0, &Bounds::unbounded(2), &LmOptions::default()).unwrap();
    assert_eq!(plain.downweighted, 0);
    for loss in [
        RobustLoss::Huber { scale: 2.0 },
        RobustLoss::Cauchy { scale: 2.0 },
    ] {
        let opts = LmOptions {
            loss,
            ..LmOptions::default()
        };
        let r = fit(&line, &x0, &Bounds::unbounded(2), &opts).unwrap();
        assert!(r.converged, "{loss:?}: {:?}", r.termination);
        assert_eq!(r.downweighted, 3, "{loss:?}");
        let err_robust = (r.parameters[0] - 1.0).abs() + (r.parameters[1] - 2.0).abs();
        let err_plain = (plain.parameters[0] - 1.0).abs() + (plain.parameters[1] - 2.0).abs();
        assert!(
            err_robust < 0.3 * err_plain,
            "{loss:?}: {err_robust} vs {err_plain}"
        );
    }
}

#[test]
fn cost_history_is_recorded_and_non_increasing() {
    let p = rosen(f64::INFINITY);
    let history = CostHistory::new();
    let mut obs = Observers::new();
    obs.push(history.clone(), ObserverMode::Always);
    let x0 = DVector::from_vec(vec![-1.2, 1.0]);
    let r = fit_with_observers(&p, &x0, &Bounds::unbounded(2), &LmOptions::default(), obs).unwrap();
    let h = history.entries();
    assert_eq!(h.len() as u64, r.iterations + 1);
    assert!((h[0].cost - 0.5 * (4.4f64.powi(2) + 2.2f64.powi(2))).abs() < 1e-13);
    for w in h.windows(2) {
        assert!(w[1].cost <= w[0].cost);
    }
    assert_eq!(h.last().unwrap().cost, r.robust_cost);
}

#[test]
fn covariance_of_linear_fit_matches_closed_form() {
    let t: Vec<f64> = (0..10).map(|i| i as f64).collect();
    let y: Vec<f64> = t
        .iter()
        .map(|t| 3.0 - 0.5 * t + 0.1 * (t * 7.0).sin())
        .collect();
    let line = Line { t: t.clone(), y };
    let r = fit(
        &line,
        &DVector::zeros(2),
        &Bounds::unbounded(2),
        &LmOptions::default(),
    )
    .unwrap();
    let u = r.uncertainty.unwrap();
    // OLS: var(b) = s^2 / Sxx, var(a) = s^2 (1/n + tbar^2 / Sxx).
    let n = t.len() as f64;
    let tbar = t.iter().sum::<f64>() / n;
    let sxx: f64 = t.iter().map(|v| (v - tbar).powi(2)).sum();
    let s2 = r.chi_square / (n - 2.0);
    let sb = (s2 / sxx).sqrt();
    let sa = (s2 * (1.0 / n + tbar * tbar / sxx)).sqrt();
    assert!((u.standard_errors[1].unwrap() - sb).abs() < 1e-10 * sb);
    assert!((u.standard_errors[0].unwrap() - sa).abs() < 1e-10 * sa);
    let corr = -tbar / (1.0 / n * sxx + tbar * tbar).sqrt();
    assert!((u.correlation[0][1] - corr).abs() < 1e-10);
    assert!(u.not_identifiable.is_empty());
}

/// y = a exp(-b t) with a deterministic wiggle as noise; `fail_jacobian_at`
/// makes the n-th Jacobian request (1-based) fail as an integrator would.
struct Decay {
    t: Vec<f64>,
    y: Vec<f64>,
    jacobian_calls: Mutex<usize>,
    fail_jacobian_at: Option<usize>,
}

impl Decay {
    fn new(fail_jacobian_at: Option<usize>) -> Decay {
        let t: Vec<f64> = (0..30).map(|i| 0.2 * i as f64).collect();
        let y = t
            .iter()
            .enumerate()
            .map(|(i, t)| 2.0 * (-0.7 * t).exp() + 0.01 * ((i * 7 % 11) as f64 - 5.0) / 5.0)
            .collect();
        Decay {
            t,
            y,
            jacobian_calls: Mutex::new(0),
            fail_jacobian_at,
        }
    }
}

impl LeastSquaresProblem for Decay {
    fn n_params(&self) -> usize {
        2
    }
    fn n_residuals(&self) -> usize {
        self.t.len()
    }
    fn evaluate(&self, p: &DVector<f64>, want: bool) -> Result<Evaluation, EvalFailure> {
        if want {
            let mut calls = self.jacobian_calls.lock().unwrap();
            *calls += 1;
            if Some(*calls) == self.fail_jacobian_at {
                return Err(EvalFailure::new("sensitivity integration failed"));
            }
        }
        let m = self.t.len();
        let r = DVector::from_fn(m, |i, _| p[0] * (-p[1] * self.t[i]).exp() - self.y[i]);
        let j = DMatrix::from_fn(m, 2, |i, k| {
            let e = (-p[1] * self.t[i]).exp();
            if k == 0 {
                e
            } else {
                -p[0] * self.t[i] * e
            }
        });
        Ok(Evaluation {
            residuals: r,
            jacobian: want.then(|| j.into()),
        })
    }
}

#[test]
fn a_failing_final_jacobian_gives_the_estimate_without_uncertainty() {
    // Without speculative Jacobians the solution's Jacobian is evaluated
    // after the solver stops; make exactly that evaluation fail. The fit
    // up to it is the same, so the estimate must be identical, converged,
    // and carry no uncertainty (rather than the whole fit being an error).
    let options = LmOptions {
        speculative_jacobian: false,
        ..LmOptions::default()
    };
    let x0 = DVector::from_vec(vec![1.0, 0.3]);
    let b = Bounds::unbounded(2);
    let good = Decay::new(None);
    let r = fit(&good, &x0, &b, &options).unwrap();
    assert!(r.converged, "{:?}", r.termination);
    assert!(r.uncertainty.is_some() && r.jacobian.is_some() && r.jacobian_failure.is_none());
    let last = *good.jacobian_calls.lock().unwrap();

    let failing = Decay::new(Some(last));
    let f = fit(&failing, &x0, &b, &options).unwrap();
    assert_eq!(f.parameters, r.parameters);
    assert_eq!(f.termination, r.termination);
    assert!(f.converged);
    assert!(f.uncertainty.is_none() && f.jacobian.is_none());
    let why = f.jacobian_failure.as_deref().unwrap();
    assert!(why.contains("sensitivity integration failed"), "{why}");
    assert_eq!(
        f.failed_evaluations.last().map(|e| e.evaluation),
        Some(f.evaluations)
    );
}

/// m equal residuals `scale * p - 1`: one parameter, a Jacobian column of
/// `scale` in every row (tall enough to be compressed).
struct Tall {
    scale: f64,
    m: usize,
}

impl LeastSquaresProblem for Tall {
    fn n_params(&self) -> usize {
        1
    }
    fn n_residuals(&self) -> usize {
        self.m
    }
    fn evaluate(&self, p: &DVector<f64>, want: bool) -> Result<Evaluation, EvalFailure> {
        let r = DVector::from_element(self.m, self.scale * p[0] - 1.0);
        Ok(Evaluation {
            residuals: r,
            jacobian: want.then(|| DMatrix::from_element(self.m, 1, self.scale).into()),
        })
    }
}

/// The fit of [`Tall`] at `scale` over 5000 rows, from p = 0.
fn fit_tall(scale: f64) -> FitResult {
    let p = Tall { scale, m: 5000 };
    let start = DVector::from_vec(vec![0.0]);
    fit(&p, &start, &Bounds::unbounded(1), &LmOptions::default()).unwrap()
}

#[test]
fn a_jacobian_too_large_to_square_is_a_failure_not_a_zero_gradient() {
    // Every entry is finite, but the column's norm over 5000 rows overflows:
    // the reduced system holds infinities. Read as a zero gradient, this fit
    // was once called converged at its start.
    let r = fit_tall(1e160);
    assert_eq!(r.termination, Termination::NonFiniteSystem);
    assert!(!r.converged);
    // The same problem at a representable scale converges to p = 1 / scale.
    let r = fit_tall(1e3);
    assert!(
        r.converged && (r.parameters[0] - 1e-3).abs() < 1e-15,
        "{r:?}"
    );
}

#[test]
fn a_fit_past_its_deadline_stops_unconverged() {
    let p = rosen(f64::INFINITY);
    let x0 = DVector::from_vec(vec![-1.2, 1.0]);
    let options = LmOptions {
        deadline: Some(std::time::Instant::now()),
        ..LmOptions::default()
    };
    let r = fit(&p, &x0, &Bounds::unbounded(2), &options).unwrap();
    assert_eq!(r.termination, Termination::Deadline);
    assert!(!r.converged && r.iterations <= 1, "{r:?}");
}
