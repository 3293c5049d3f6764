//! Profile-likelihood intervals (Raue et al. 2009, Bioinformatics 25(15)):
//! for each free parameter `p_j`, `PL(p_j) = min over the others of the
//! objective`, and the 95 % interval is where `(PL - min) / s^2` stays under
//! the threshold: 3.84 (chi-square, one degree of freedom; `s^2` the residual
//! variance the Wald interval is scaled by, so the two agree for a linear
//! model) for a value far from the parameter's physical bounds.
//!
//! Near a bound the threshold is lower. The interval is the set of values a
//! 5 % likelihood-ratio test does not reject, and the test of a value ON the
//! bound has the null distribution 1/2 chi2_0 + 1/2 chi2_1 (Chernoff 1954,
//! Ann. Math. Stat. 25:573; Self & Liang 1987, JASA 82:605), whose 95 %
//! quantile is 2.71. For a value `d` standard errors inside the bound the
//! exact Gaussian-limit quantile moves from 2.71 (d = 0) to 3.84 (d >= 1.96)
//! ([`bounded_threshold`]); inverting the tests with it is the likelihood-
//! ratio-ordered Neyman construction of Feldman & Cousins (1998, Phys. Rev.
//! D 57:3873, section IV), which covers at 95 % for every true value. Using
//! 2.71 only when the estimate happens to sit on the bound (and 3.84
//! otherwise) would choose the interval's kind from the data ("flip-
//! flopping", ibid. section II) and covers only 92.6 % of the time at a true
//! value 1.5 standard errors from the bound.
//!
//! Unlike the Wald interval `p +- t SE`, a profile follows the model's
//! nonlinearity and respects the parameters' physical bounds: a profile that
//! reaches a bound below the threshold ends there (a one-sided interval at
//! `tau_c = 0`, never a negative friction). Each side ends in one of three
//! ways: the profile crosses the threshold (closed), reaches a bound below it
//! (closed by physics), or stays below it as far as the search goes (open:
//! `null` in the JSON). The parameter is then
//! - identifiable: both sides closed and at least one crossed;
//! - practically non-identifiable: a side open, or both sides end on bounds
//!   without crossing (the data do not narrow the physical range);
//! - structurally non-identifiable: flat — the objective changes by less
//!   than a tenth of the threshold over the whole search, on both sides.
//!
//! A side steps out 1, 2, 3, 5, ... standard errors until it crosses; the end
//! is interpolated between the bracketing points in the signed root
//! `sqrt(delta) - sqrt(threshold)`, which is linear in the value for a
//! quadratic profile (a linear model's ends are then its Wald interval).
//! Where the bracket is wide (its deltas differ by more than twice the
//! threshold) or bends (the parabola through it and its neighbour moves the
//! end by 0.05 in delta), the side refits at the interpolated end and
//! brackets again, until a refit lands within [`END_TOLERANCE`] (0.1) of its
//! threshold or after [`END_REFITS`] (3) extra refits.
//!
//! Every profile point is a refit of all other decision variables (initial
//! states and offsets included), warm-started from its neighbour and moved
//! along the local covariance's regression of the others on `p_j`
//! (`Sigma_oj / Sigma_jj` times the step), so a refit takes a few iterations.
//! Which other parameter moves most along the profile, in its own standard
//! errors per standard error of `p_j`, names the compensating pair.

use super::dynamic::{fit_dynamic, DynamicFit, DynamicOptions, DynamicProblem, FitSetup};
use super::LeastSquaresProblem;
use crate::model::Model;
use nalgebra::DVector;
use rayon::prelude::*;
use serde::Serialize;

/// chi-square quantile, 1 degree of freedom, 95 %.
pub const CHI2_1_95: f64 = 3.841_458_820_694_124;

/// 95 % quantile of the mixture 1/2 chi2_0 + 1/2 chi2_1 (the chi-square
/// quantile of 1 degree of freedom at 90 %): the threshold for a value on a bound.
pub const CHI2_MIX_95: f64 = 2.705_543_454_095_404;

/// The 95 % quantile of the likelihood-ratio statistic of a value `d`
/// standard errors from a bound (Gaussian limit; `d >= 0`, dimensionless).
///
/// With `x ~ N(d, 1)` the unconstrained estimate and `max(x, 0)` the
/// constrained one, the statistic is `(x - d)^2` for `x >= 0` and
/// `d^2 - 2 x d` for `x < 0`, so `P(stat > c)` is `Q(sqrt c) + Phi(-(c + d^2)
/// / (2 d))` while `d^2 <= c`, and `2 Q(sqrt c)` beyond. Solved for
/// `P = 0.05` by bisection on `[2.71, 3.84]` to 1e-12.
pub fn bounded_threshold(d: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, Normal};
    let d = d.abs();
    if d.is_nan() || d * d >= CHI2_1_95 {
        return CHI2_1_95;
    }
    let n = Normal::standard();
    let tail = |c: f64| -> f64 {
        let upper = 1.0 - n.cdf(c.sqrt());
        if d == 0.0 {
            upper
        } else if d * d <= c {
            upper + n.cdf(-(c + d * d) / (2.0 * d))
        } else {
            2.0 * upper
        }
    };
    let (mut lo, mut hi) = (CHI2_MIX_95, CHI2_1_95);
    while hi - lo > 1e-12 {
        let mid = 0.5 * (lo + hi);
        if tail(mid) > 0.05 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Step multiples (of the parameter's scale) tried on each side, growing so
/// that a flat profile is followed far (89 standard errors) in ten refits.
const STEPS: [f64; 10] = [1.0, 2.0, 3.0, 5.0, 8.0, 13.0, 21.0, 34.0, 55.0, 89.0];

/// Where the classification lives: with the estimate shape that carries it.
pub use crate::estimate::Identifiability;

/// How one side of a profile ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum SideEnd {
    /// The profile crosses the threshold: the interval ends at the crossing.
    Crossed,
    /// The profile reaches the parameter's bound below the threshold: the interval ends at the bound.
    Bound,
    /// The profile stays below the threshold as far as searched: the side is open.
    Open,
    /// A refit failed (the model could not be simulated there): the side is open.
    Failed,
}

/// One point of a profile.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct ProfilePoint {
    /// The profiled parameter's value (its unit).
    pub value: f64,
    /// `(objective - minimum) / s^2` (dimensionless; compare with `threshold`).
    pub delta: f64,
    /// The 95 % threshold on `delta` at this value: 3.84 far from a bound,
    /// down to 2.71 on it ([`bounded_threshold`]).
    pub threshold: f64,
    /// Values of the other free parameters at this point, in `others` order.
    pub others: Vec<f64>,
}

/// The profile of one parameter.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct ParameterProfile {
    /// Parameter name (a model parameter, or `latency of <channel>`).
    pub name: String,
    /// Its estimate.
    pub estimate: f64,
    /// Threshold on `delta` far from the bounds (3.84); each point carries
    /// its own, lower near a bound.
    pub threshold: f64,
    /// 95 % interval: `[lo, hi]`, `None` for an open side.
    pub ci95: [Option<f64>; 2],
    /// How each side ended (lower, upper).
    pub ends: [SideEnd; 2],
    /// Classification.
    pub identifiability: Identifiability,
    /// Points, ascending in value (the estimate included, delta 0).
    pub points: Vec<ProfilePoint>,
    /// Names of the other free parameters, the order of `ProfilePoint::others`.
    pub others: Vec<String>,
    /// The other parameter that moves most along the profile, and by how
    /// many of its standard errors per standard error of this one.
    pub compensating: Option<(String, f64)>,
}

/// Profiles of every free physical parameter and latency of a fit.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct Profiles {
    /// One per profiled parameter.
    pub profiles: Vec<ParameterProfile>,
    /// Residual variance the deltas are scaled by.
    pub residual_variance: f64,
    /// Refits (solver runs) spent.
    pub refits: usize,
    /// Residual evaluations (simulations) spent over all refits.
    pub evaluations: usize,
    /// Best objective found on a profile below the fit's own, when one was
    /// (the fit had not reached its minimum; deltas are against the best).
    pub better_minimum: Option<f64>,
}

/// What a profile pins.
#[derive(Debug, Clone, Copy)]
enum Target {
    /// A model parameter (index in the model's vector), at decision column `col`.
    Param { index: usize, col: usize },
    /// A latency (index into `FitSetup::latency`), at decision column `col`.
    Latency { index: usize, col: usize },
}

impl Target {
    fn col(self) -> usize {
        match self {
            Target::Param { col, .. } | Target::Latency { col, .. } => col,
        }
    }
}

/// Result of a refit at one pinned value: objective, full decision vector, evaluations.
type Refit = Option<(f64, DVector<f64>, usize)>;

/// Profile every free physical parameter and estimated latency of `fit`
/// (solved from `fit.solved` with `options`). `None` when the fit has no
/// uncertainty analysis (no degrees of freedom), which scales the deltas.
pub fn profile_all(
    model: &dyn Model,
    fit: &DynamicFit,
    options: &DynamicOptions,
) -> Option<Profiles> {
    let u = fit.result.uncertainty.as_ref()?;
    let s2 = u.residual_variance;
    if !(s2.is_finite() && s2 > 0.0) {
        return None;
    }
    let specs = model.parameters();
    let full = DynamicProblem::new(model, &fit.solved, f64::INFINITY, options.tol);
    let bounds = full.bounds();
    let v_hat = DVector::from_column_slice(&fit.result.parameters);
    let obj_hat = 2.0 * fit.result.robust_cost;
    let mut targets: Vec<(String, Target)> = fit
        .layout
        .free
        .iter()
        .enumerate()
        .map(|(col, &index)| (specs[index].name.to_string(), Target::Param { index, col }))
        .collect();
    for &(index, col) in &fit.layout.latency {
        targets.push((
            format!("latency of {}", fit.solved.latency[index].channel),
            Target::Latency { index, col },
        ));
    }
    let target_cols: Vec<usize> = targets.iter().map(|(_, t)| t.col()).collect();
    // Where the Wald error is missing (the parameter sits on a bound, which
    // the covariance holds fixed), the scale is the same standard error
    // without the bound: sqrt(s2 [(J^T J)^-1]_jj), by a Cholesky solve; in a
    // singular direction the marginal sqrt(s2) / |W J_j|.
    let jac = fit.result.jacobian.as_ref()?.to_dense();
    let gram_cholesky = (jac.transpose() * &jac).cholesky();
    let unbounded_se = |c: usize| -> Option<f64> {
        let chol = gram_cholesky.as_ref()?;
        let mut e = DVector::zeros(jac.ncols());
        e[c] = 1.0;
        let v = s2 * chol.solve(&e)[c];
        (v.is_finite() && v > 0.0).then(|| v.sqrt())
    };
    let scale_of = |c: usize| -> f64 {
        let wald = u.standard_errors[c].filter(|s| *s > 0.0 && s.is_finite());
        let norm = jac.column(c).norm();
        let marginal = if norm > 0.0 {
            s2.sqrt() / norm
        } else {
            f64::NAN
        };
        let v = wald.or_else(|| unbounded_se(c)).unwrap_or(marginal);
        if v.is_finite() && v > 0.0 {
            v
        } else {
            0.1 * v_hat[c].abs().max(1e-6)
        }
    };
    // The threshold at a value of column c: by its distance, in standard
    // errors, from the nearer bound.
    let threshold_at = |c: usize, value: f64| -> f64 {
        let h = scale_of(c);
        let d = [bounds.lower[c], bounds.upper[c]]
            .iter()
            .filter(|b| b.is_finite())
            .map(|b| (value - b).abs() / h)
            .fold(f64::INFINITY, f64::min);
        bounded_threshold(d)
    };
    let refit_options = DynamicOptions {
        first_window_s: None,
        lm: super::LmOptions {
            analyze: false,
            max_iterations: 100,
            ..options.lm.clone()
        },
        ..options.clone()
    };
    let refit = |target: Target, v_start: &DVector<f64>| -> Refit {
        let (p, x0s, offs) = full.unpack(v_start);
        let delays = full.latencies(v_start);
        let mut setup: FitSetup = fit.solved.clone();
        setup.params = p;
        for ((run, x0), off) in setup.runs.iter_mut().zip(x0s).zip(offs) {
            run.initial = x0;
            run.offsets = off;
        }
        for (l, d) in setup.latency.iter_mut().zip(&delays) {
            l.seconds = *d;
        }
        match target {
            Target::Param { index, .. } => setup.free.retain(|&f| f != index),
            Target::Latency { index, .. } => setup.latency[index].free = false,
        }
        let solved = fit_dynamic(model, &setup, &refit_options).ok()?;
        if !solved.result.parameters.iter().all(|v| v.is_finite()) {
            return None;
        }
        let mut restored = solved.solved.clone();
        restored.free = fit.solved.free.clone();
        for (l, orig) in restored.latency.iter_mut().zip(&fit.solved.latency) {
            l.free = orig.free;
        }
        let v = DynamicProblem::new(model, &restored, f64::INFINITY, options.tol).start();
        Some((2.0 * solved.result.robust_cost, v, solved.total_evaluations))
    };
    // One side of one profile: raw objectives, not yet scaled.
    struct Side {
        points: Vec<(f64, f64, DVector<f64>)>,
        end: SideEnd,
        refits: usize,
        evaluations: usize,
    }
    // The warm start at `value` from a refitted point (`v_from` at
    // `from_value`): the others follow their regression on p_j.
    let predict = |c: usize, v_from: &DVector<f64>, from_value: f64, value: f64| {
        let cjj = u.covariance[c][c];
        let mut v0 = v_from.clone();
        if cjj > 0.0 {
            for i in 0..v0.len() {
                v0[i] += u.covariance[i][c] / cjj * (value - from_value);
            }
        }
        v0[c] = value;
        for i in 0..v0.len() {
            v0[i] = v0[i].clamp(bounds.lower[i], bounds.upper[i]);
        }
        v0
    };
    // The signed root of a point against its own threshold (negative inside
    // the interval), with the deltas against `reference`.
    let root_gap = |c: usize, reference: f64, value: f64, obj: f64| -> f64 {
        ((obj - reference) / s2).max(0.0).sqrt() - threshold_at(c, value).sqrt()
    };
    let side = |target: Target, direction: f64| -> Side {
        let c = target.col();
        let h = scale_of(c);
        let bound = if direction < 0.0 {
            bounds.lower[c]
        } else {
            bounds.upper[c]
        };
        let mut out = Side {
            points: vec![],
            end: SideEnd::Open,
            refits: 0,
            evaluations: 0,
        };
        if (v_hat[c] - bound).abs() <= 0.0 {
            out.end = SideEnd::Bound;
            return out;
        }
        let mut v_prev = v_hat.clone();
        let mut prev_value = v_hat[c];
        for &m in &STEPS {
            let mut value = v_hat[c] + direction * m * h;
            let at_bound =
                (direction < 0.0 && value <= bound) || (direction > 0.0 && value >= bound);
            if at_bound {
                value = bound;
            }
            let v0 = predict(c, &v_prev, prev_value, value);
            out.refits += 1;
            let Some((obj, v, evals)) = refit(target, &v0) else {
                out.end = SideEnd::Failed;
                return out;
            };
            out.evaluations += evals;
            out.points.push((value, obj, v.clone()));
            if (obj - obj_hat) / s2 > threshold_at(c, value) {
                out.end = SideEnd::Crossed;
                break;
            }
            if at_bound {
                out.end = SideEnd::Bound;
                return out;
            }
            v_prev = v;
            prev_value = value;
        }
        if out.end != SideEnd::Crossed {
            return out;
        }
        // Pin the crossing: refit at the predicted end while the bracket is
        // too wide or too curved for the interpolation to be trusted, each
        // refit narrowing the bracket, at most END_REFITS times.
        for _ in 0..END_REFITS {
            let chain = chain_of(v_hat[c], obj_hat, &out.points, |x, o| {
                root_gap(c, obj_hat, x, o)
            });
            let Some((root, k)) = sqrt_crossing(&chain) else {
                break;
            };
            let thr = threshold_at(c, root);
            let delta = |i: usize| {
                if i == 0 {
                    0.0
                } else {
                    (out.points[i - 1].1 - obj_hat) / s2
                }
            };
            let wide = delta(k) - delta(k - 1) > 2.0 * thr;
            let misfit = curvature_error(&chain, k, root).is_some_and(|e| {
                // g = sqrt(delta) - sqrt(thr), so delta - thr ~ 2 sqrt(thr) g;
                // the parabola's error is only the leading order, so it must
                // stay under half the tolerance (measured: accepting up to the
                // whole tolerance left ends 0.1004 off on a cubed drift).
                2.0 * thr.sqrt() * e >= 0.5 * END_TOLERANCE
            });
            if !(wide || misfit) {
                break;
            }
            // Warm start from the nearer bracketing point.
            let near = if (root - chain[k - 1].0).abs() <= (chain[k].0 - root).abs() {
                k - 1
            } else {
                k
            };
            let (x_near, v_near) = if near == 0 {
                (v_hat[c], &v_hat)
            } else {
                (out.points[near - 1].0, &out.points[near - 1].2)
            };
            let v0 = predict(c, v_near, x_near, root);
            out.refits += 1;
            let Some((obj, v, evals)) = refit(target, &v0) else {
                // The bracket stands: the end is interpolated in it.
                break;
            };
            out.evaluations += evals;
            // Points stay ordered outward: the root lies inside bracket k.
            out.points.insert(k - 1, (root, obj, v));
            if ((obj - obj_hat) / s2 - thr).abs() < END_TOLERANCE {
                break;
            }
        }
        out
    };
    let sides: Vec<(Side, Side)> = targets
        .par_iter()
        .map(|(_, t)| {
            let (lo, hi) = rayon::join(|| side(*t, -1.0), || side(*t, 1.0));
            (lo, hi)
        })
        .collect();
    // Deltas against the best objective seen (the fit's, unless a profile found lower).
    let best = sides
        .iter()
        .flat_map(|(a, b)| a.points.iter().chain(&b.points).map(|p| p.1))
        .fold(obj_hat, f64::min);
    let better_minimum = (best < obj_hat - 0.1 * s2).then_some(best);
    let names: Vec<String> = targets.iter().map(|(n, _)| n.clone()).collect();
    let mut refits = 0;
    let mut evaluations = 0;
    let profiles = targets
        .iter()
        .zip(sides)
        .map(|((name, target), (lo, hi))| {
            refits += lo.refits + hi.refits;
            evaluations += lo.evaluations + hi.evaluations;
            let c = target.col();
            let other_cols: Vec<usize> = target_cols.iter().copied().filter(|&o| o != c).collect();
            let mk = |value: f64, obj: f64, v: &DVector<f64>| ProfilePoint {
                value,
                delta: (obj - best) / s2,
                threshold: threshold_at(c, value),
                others: other_cols.iter().map(|&o| v[o]).collect(),
            };
            let mut points: Vec<ProfilePoint> = lo
                .points
                .iter()
                .rev()
                .map(|(x, o, v)| mk(*x, *o, v))
                .collect();
            points.push(mk(v_hat[c], obj_hat, &v_hat));
            points.extend(hi.points.iter().map(|(x, o, v)| mk(*x, *o, v)));
            let end_value = |s: &Side, dir: f64| -> Option<f64> {
                match s.end {
                    SideEnd::Open | SideEnd::Failed => None,
                    SideEnd::Bound => Some(if dir < 0.0 {
                        bounds.lower[c]
                    } else {
                        bounds.upper[c]
                    }),
                    SideEnd::Crossed => {
                        let chain =
                            chain_of(v_hat[c], obj_hat, &s.points, |x, o| root_gap(c, best, x, o));
                        Some(sqrt_crossing(&chain).map_or(chain[chain.len() - 1].0, |r| r.0))
                    }
                }
            };
            let ci95 = [end_value(&lo, -1.0), end_value(&hi, 1.0)];
            let ends = [lo.end, hi.end];
            let max_delta = points.iter().map(|p| p.delta).fold(0.0, f64::max);
            let crossed = ends.contains(&SideEnd::Crossed);
            let open = ends
                .iter()
                .any(|e| matches!(e, SideEnd::Open | SideEnd::Failed));
            let identifiability = if max_delta < 0.1 * CHI2_1_95 && !crossed {
                Identifiability::StructurallyNonIdentifiable
            } else if crossed && !open {
                Identifiability::Identifiable
            } else {
                Identifiability::PracticallyNonIdentifiable
            };
            // Compensation: largest |d p_i / SE_i| per |d p_j / SE_j| between
            // the profile's extreme points.
            let compensating = (points.len() >= 2)
                .then(|| {
                    let (a, b) = (&points[0], &points[points.len() - 1]);
                    let dj = (b.value - a.value) / scale_of(c);
                    other_cols
                        .iter()
                        .enumerate()
                        .map(|(k, &o)| {
                            let di = (b.others[k] - a.others[k]) / scale_of(o);
                            (
                                names[target_cols.iter().position(|&t| t == o).expect("listed")]
                                    .clone(),
                                di / dj,
                            )
                        })
                        .filter(|(_, r)| r.is_finite())
                        .max_by(|x, y| x.1.abs().total_cmp(&y.1.abs()))
                })
                .flatten()
                .filter(|(_, r)| r.abs() >= 0.5);
            ParameterProfile {
                name: name.clone(),
                estimate: v_hat[c],
                threshold: CHI2_1_95,
                ci95,
                ends,
                identifiability,
                points,
                others: names.iter().filter(|n| *n != name).cloned().collect(),
                compensating,
            }
        })
        .collect();
    let _ = full.n_params();
    Some(Profiles {
        profiles,
        residual_variance: s2,
        refits,
        evaluations,
        better_minimum,
    })
}

/// Most extra refits spent pinning one interval end.
const END_REFITS: usize = 3;

/// How far from its threshold `delta` may be at an interval end (dimensionless,
/// the units of `delta`): the end is refined until it is known this well.
const END_TOLERANCE: f64 = 0.1;

/// A side's points as `(value, g)`, the estimate first and outward from it,
/// `g` the signed root gap of [`sqrt_crossing`].
fn chain_of(
    estimate: f64,
    obj_hat: f64,
    points: &[(f64, f64, DVector<f64>)],
    gap: impl Fn(f64, f64) -> f64,
) -> Vec<(f64, f64)> {
    std::iter::once((estimate, gap(estimate, obj_hat)))
        .chain(points.iter().map(|(x, o, _)| (*x, gap(*x, *o))))
        .collect()
}

/// The interval end on a chain of `(value, g)` with `g = sqrt(delta) -
/// sqrt(threshold)`: the first point with `g > 0` (index `k`, returned) and
/// its predecessor bracket it, and `g` is interpolated linearly between them.
/// The signed root is linear in the value for a quadratic profile, so the
/// end is then exact, where interpolating `delta` itself would not be.
fn sqrt_crossing(chain: &[(f64, f64)]) -> Option<(f64, usize)> {
    let k = (1..chain.len()).find(|&i| chain[i].1 > 0.0)?;
    let ((x0, g0), (x1, g1)) = (chain[k - 1], chain[k]);
    let f = if g1 > g0 {
        (-g0 / (g1 - g0)).clamp(0.0, 1.0)
    } else {
        1.0
    };
    Some((x0 + f * (x1 - x0), k))
}

/// How far `g` at the interpolated `root` of bracket `k` is from zero by the
/// parabola through the bracket and the chain's nearest other point (`|g|`,
/// `None` when the chain has no third point): the straight line's error
/// where the profile bends.
fn curvature_error(chain: &[(f64, f64)], k: usize, root: f64) -> Option<f64> {
    let (xa, ga) = chain[k - 1];
    let (xb, gb) = chain[k];
    let before = (k >= 2).then(|| chain[k - 2]);
    let after = chain.get(k + 1).copied();
    let (xc, gc) = match (before, after) {
        (Some(p), Some(q)) => {
            if (xa - p.0).abs() <= (q.0 - xb).abs() {
                p
            } else {
                q
            }
        }
        (Some(p), None) | (None, Some(p)) => p,
        (None, None) => return None,
    };
    // Newton's divided difference g[a, b, c]: the parabola is the line
    // through a and b plus g[a, b, c] (x - xa)(x - xb), and the line is
    // zero at the root.
    let ab = (gb - ga) / (xb - xa);
    let bc = (gc - gb) / (xc - xb);
    let abc = (bc - ab) / (xc - xa);
    let e = (abc * (root - xa) * (root - xb)).abs();
    e.is_finite().then_some(e)
}

/// Width of an interval, `None` when a side is open.
fn width(ci: [Option<f64>; 2]) -> Option<f64> {
    Some(ci[1]? - ci[0]?)
}

/// Sentences where the Wald, profile and bootstrap widths of a parameter
/// disagree by more than 30 % (of the larger), saying which to believe.
pub fn width_warnings(
    name: &str,
    wald: Option<[f64; 2]>,
    profile: Option<&ParameterProfile>,
    bootstrap: Option<[f64; 2]>,
) -> Vec<String> {
    let mut out = vec![];
    let wald_w = wald.map(|w| w[1] - w[0]);
    let prof_w = profile.and_then(|p| width(p.ci95));
    let boot_w = bootstrap.map(|b| b[1] - b[0]);
    let differs = |a: f64, b: f64| (a - b).abs() > 0.3 * a.max(b);
    let at_bound = profile.is_some_and(|p| p.ends.contains(&SideEnd::Bound));
    if let (Some(w), Some(p)) = (wald_w, prof_w) {
        if differs(w, p) {
            let why = if at_bound {
                "the profile respects the parameter's physical bound, which the symmetric Wald interval ignores"
            } else {
                "the profile follows the model's nonlinearity, which the Wald interval replaces by a straight line at the estimate"
            };
            out.push(format!(
                "{name}: the Wald interval is {:.0} % the width of the profile interval; believe the profile: {why}.",
                100.0 * w / p
            ));
        }
    }
    if let (Some(b), Some(reference)) = (boot_w, prof_w.or(wald_w)) {
        if differs(b, reference) {
            let which = if prof_w.is_some() { "profile" } else { "Wald" };
            let belief = if b > reference {
                "believe the bootstrap: it resamples the residuals as they are (correlated or heavy-tailed), \
                 which both likelihood intervals assume away"
            } else {
                "believe the wider likelihood interval: a bootstrap from one record understates the spread when its \
                 replicates share the record's structure"
            };
            out.push(format!(
                "{name}: the bootstrap interval is {:.0} % the width of the {which} interval; {belief}.",
                100.0 * b / reference
            ));
        }
    }
    if profile.is_some_and(|p| p.identifiability != Identifiability::Identifiable) {
        let p = profile.expect("checked");
        out.push(format!(
            "{name} is {} from these data: its profile {}; no two-sided interval is valid.",
            p.identifiability.as_str().replace('-', " "),
            match p.identifiability {
                Identifiability::StructurallyNonIdentifiable =>
                    "is flat: the other parameters compensate any change".to_string(),
                _ => "stays under the threshold on an open side".to_string(),
            }
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    use statrs::distribution::{ChiSquared, ContinuousCDF};

    /// On the bound the threshold is the 95 % quantile of 1/2 chi2_0 + 1/2
    /// chi2_1, i.e. the 90 % quantile of chi2_1; far from it, chi2_1's 95 %.
    #[test]
    fn the_threshold_goes_from_the_mixture_quantile_to_chi2_1() {
        let chi2 = ChiSquared::new(1.0).unwrap();
        assert!((bounded_threshold(0.0) - chi2.inverse_cdf(0.90)).abs() < 1e-9);
        assert!((CHI2_MIX_95 - chi2.inverse_cdf(0.90)).abs() < 1e-12);
        assert!((CHI2_1_95 - chi2.inverse_cdf(0.95)).abs() < 1e-12);
        assert_eq!(bounded_threshold(1.96), CHI2_1_95);
        assert_eq!(bounded_threshold(10.0), CHI2_1_95);
        let mut prev = 0.0;
        for i in 0..=200 {
            let t = bounded_threshold(i as f64 * 0.01);
            assert!(t >= prev - 1e-12, "not monotone at d = {}", i as f64 * 0.01);
            prev = t;
        }
        // Continuous where the formula changes branch (d^2 = c).
        assert!((bounded_threshold(1.9599) - CHI2_1_95).abs() < 1e-3);
    }

    /// Monte Carlo of the Gaussian mean with a bound at 0, independent of
    /// the closed form: the statistic of the true value, from the
    /// constrained estimate, has its 95 % quantile at the threshold.
    #[test]
    fn the_threshold_is_the_quantile_of_the_bounded_statistic() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let n = 400_000;
        for d in [0.0, 0.3, 0.8, 1.3, 1.8, 3.0] {
            let mut stats: Vec<f64> = (0..n)
                .map(|_| {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    let x = d + z;
                    let est = x.max(0.0);
                    // -2 log likelihood ratio of the true mean d against est.
                    (x - d).powi(2) - (x - est).powi(2)
                })
                .collect();
            stats.sort_by(f64::total_cmp);
            let q = stats[(0.95 * n as f64) as usize];
            // The sample quantile's standard error is about 0.01 here.
            assert!(
                (q - bounded_threshold(d)).abs() < 0.05,
                "d = {d}: Monte Carlo {q}, threshold {}",
                bounded_threshold(d)
            );
        }
    }

    /// Inverting the tests covers every true value at 95 % (Gaussian
    /// limit), while "2.71 only when the estimate is on the bound" does not.
    #[test]
    fn the_bounded_intervals_cover_at_every_distance() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 100_000;
        for d in [0.0, 0.5, 1.0, 1.5, 2.0, 4.0] {
            let mut covered = 0;
            let mut flip_flop = 0;
            for _ in 0..n {
                let z: f64 = StandardNormal.sample(&mut rng);
                let x = d + z;
                let est = x.max(0.0);
                let stat = (x - d).powi(2) - (x - est).powi(2);
                if stat <= bounded_threshold(d) {
                    covered += 1;
                }
                let t = if x <= 0.0 { CHI2_MIX_95 } else { CHI2_1_95 };
                if stat <= t {
                    flip_flop += 1;
                }
            }
            let rate = covered as f64 / n as f64;
            // Binomial standard error 0.0007: 0.004 is more than 5 of them.
            assert!((rate - 0.95).abs() < 0.004, "d = {d}: coverage {rate}");
            if d == 1.5 {
                let ff = flip_flop as f64 / n as f64;
                assert!(ff < 0.935, "flip-flop coverage {ff} at d = 1.5");
            }
        }
    }
}
