//! The search behind [`profile_all`](super::profile_all): one side of a
//! profile stepped out from the estimate and its crossing pinned by refits,
//! and the profile assembled from its two sides.

use super::*;
use crate::fit::{Bounds, Uncertainty};
use nalgebra::{linalg::Cholesky, DMatrix, Dyn};

/// One side of one profile: raw objectives, not yet scaled.
pub(super) struct Side {
    /// `(value, objective, decision vector)`, outward from the estimate.
    pub(super) points: Vec<(f64, f64, DVector<f64>)>,
    pub(super) end: SideEnd,
    pub(super) refits: usize,
    pub(super) evaluations: usize,
}

/// What every profile of one fit is searched from: the fit, its problem
/// over the whole recording, and the scales of its columns.
pub(super) struct Profiler<'a> {
    model: &'a dyn Model,
    fit: &'a DynamicFit,
    options: &'a DynamicOptions,
    full: DynamicProblem<'a>,
    bounds: Bounds,
    pub(super) v_hat: DVector<f64>,
    pub(super) obj_hat: f64,
    /// The residual variance the deltas are scaled by.
    pub(super) s2: f64,
    u: &'a Uncertainty,
    jac: DMatrix<f64>,
    gram_cholesky: Option<Cholesky<f64, Dyn>>,
    /// The refits' options: no uncertainty analysis, a bounded iteration count.
    refit_options: DynamicOptions,
}

impl<'a> Profiler<'a> {
    /// `None` when the fit has no uncertainty analysis (no degrees of
    /// freedom, or no Jacobian), which scales the deltas.
    pub(super) fn new(
        model: &'a dyn Model,
        fit: &'a DynamicFit,
        options: &'a DynamicOptions,
    ) -> Option<Self> {
        let u = fit.result.uncertainty.as_ref()?;
        let s2 = u.residual_variance;
        if !(s2.is_finite() && s2 > 0.0) {
            return None;
        }
        let full = DynamicProblem::new(model, &fit.solved, f64::INFINITY, options.tol);
        let bounds = full.bounds();
        let jac = fit.result.jacobian.as_ref()?.to_dense();
        let gram_cholesky = (jac.transpose() * &jac).cholesky();
        let refit_options = DynamicOptions {
            first_window_s: None,
            lm: crate::fit::LmOptions {
                analyze: false,
                max_iterations: 100,
                ..options.lm.clone()
            },
            ..options.clone()
        };
        Some(Self {
            model,
            fit,
            options,
            full,
            bounds,
            v_hat: DVector::from_column_slice(&fit.result.parameters),
            obj_hat: 2.0 * fit.result.robust_cost,
            s2,
            u,
            jac,
            gram_cholesky,
            refit_options,
        })
    }

    /// What is profiled: every free physical parameter, then every
    /// estimated latency, each with its name.
    pub(super) fn targets(&self) -> Vec<(String, Target)> {
        let specs = self.model.parameters();
        let fit = self.fit;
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
        targets
    }

    /// Where the Wald error is missing (the parameter sits on a bound, which
    /// the covariance holds fixed), the scale is the same standard error
    /// without the bound: sqrt(s2 [(J^T J)^-1]_jj), by a Cholesky solve.
    fn unbounded_se(&self, c: usize) -> Option<f64> {
        let chol = self.gram_cholesky.as_ref()?;
        let mut e = DVector::zeros(self.jac.ncols());
        e[c] = 1.0;
        let v = self.s2 * chol.solve(&e)[c];
        (v.is_finite() && v > 0.0).then(|| v.sqrt())
    }

    /// The scale of column `c`: its Wald error, else its error without the
    /// bound, else (a singular direction) the marginal sqrt(s2) / |W J_j|.
    pub(super) fn scale_of(&self, c: usize) -> f64 {
        let wald = self.u.standard_errors[c].filter(|s| *s > 0.0 && s.is_finite());
        let norm = self.jac.column(c).norm();
        let marginal = if norm > 0.0 {
            self.s2.sqrt() / norm
        } else {
            f64::NAN
        };
        let v = wald.or_else(|| self.unbounded_se(c)).unwrap_or(marginal);
        if v.is_finite() && v > 0.0 {
            v
        } else {
            0.1 * self.v_hat[c].abs().max(1e-6)
        }
    }

    /// The threshold at a value of column c: by its distance, in standard
    /// errors, from the nearer bound.
    pub(super) fn threshold_at(&self, c: usize, value: f64) -> f64 {
        let h = self.scale_of(c);
        let d = [self.bounds.lower[c], self.bounds.upper[c]]
            .iter()
            .filter(|b| b.is_finite())
            .map(|b| (value - b).abs() / h)
            .fold(f64::INFINITY, f64::min);
        bounded_threshold(d)
    }

    /// Column `c`'s bound on the side of `direction` (negative: the lower).
    pub(super) fn bound(&self, c: usize, direction: f64) -> f64 {
        if direction < 0.0 {
            self.bounds.lower[c]
        } else {
            self.bounds.upper[c]
        }
    }

    /// Refit with `target` pinned at its value in `v_start`, warm-started
    /// from the rest of `v_start`.
    fn refit(&self, target: Target, v_start: &DVector<f64>) -> Refit {
        let fit = self.fit;
        let (p, x0s, offs) = self.full.unpack(v_start);
        let delays = self.full.latencies(v_start);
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
        let solved = fit_dynamic(self.model, &setup, &self.refit_options).ok()?;
        if !solved.result.parameters.iter().all(|v| v.is_finite()) {
            return None;
        }
        let mut restored = solved.solved.clone();
        restored.free = fit.solved.free.clone();
        for (l, orig) in restored.latency.iter_mut().zip(&fit.solved.latency) {
            l.free = orig.free;
        }
        let v = DynamicProblem::new(self.model, &restored, f64::INFINITY, self.options.tol).start();
        Some((2.0 * solved.result.robust_cost, v, solved.total_evaluations))
    }

    /// The warm start at `value` from a refitted point (`v_from` at
    /// `from_value`): the others follow their regression on p_j.
    fn predict(
        &self,
        c: usize,
        v_from: &DVector<f64>,
        from_value: f64,
        value: f64,
    ) -> DVector<f64> {
        let covariance = &self.u.covariance;
        let cjj = covariance[c][c];
        let mut v0 = v_from.clone();
        if cjj > 0.0 {
            for i in 0..v0.len() {
                v0[i] += covariance[i][c] / cjj * (value - from_value);
            }
        }
        v0[c] = value;
        for i in 0..v0.len() {
            v0[i] = v0[i].clamp(self.bounds.lower[i], self.bounds.upper[i]);
        }
        v0
    }

    /// The signed root of a point against its own threshold (negative inside
    /// the interval), with the deltas against `reference`.
    pub(super) fn root_gap(&self, c: usize, reference: f64, value: f64, obj: f64) -> f64 {
        ((obj - reference) / self.s2).max(0.0).sqrt() - self.threshold_at(c, value).sqrt()
    }

    /// The side of `target`'s profile in `direction` (-1 or 1).
    pub(super) fn side(&self, target: Target, direction: f64) -> Side {
        let mut out = self.step_out(target, direction);
        if out.end == SideEnd::Crossed {
            self.pin_crossing(target, &mut out);
        }
        out
    }

    /// Step out 1, 2, 3, 5, ... standard errors until the profile crosses
    /// its threshold, reaches the bound, or a refit fails.
    fn step_out(&self, target: Target, direction: f64) -> Side {
        let (v_hat, obj_hat, s2) = (&self.v_hat, self.obj_hat, self.s2);
        let c = target.col();
        let h = self.scale_of(c);
        let bound = self.bound(c, direction);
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
            let v0 = self.predict(c, &v_prev, prev_value, value);
            out.refits += 1;
            let Some((obj, v, evals)) = self.refit(target, &v0) else {
                out.end = SideEnd::Failed;
                return out;
            };
            out.evaluations += evals;
            out.points.push((value, obj, v.clone()));
            if (obj - obj_hat) / s2 > self.threshold_at(c, value) {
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
        out
    }

    /// Pin the crossing of a side that crossed: refit at the predicted end
    /// while the bracket is too wide or too curved for the interpolation to
    /// be trusted, each refit narrowing the bracket, at most END_REFITS times.
    fn pin_crossing(&self, target: Target, out: &mut Side) {
        let (v_hat, obj_hat, s2) = (&self.v_hat, self.obj_hat, self.s2);
        let c = target.col();
        for _ in 0..END_REFITS {
            let chain = chain_of(v_hat[c], obj_hat, &out.points, |x, o| {
                self.root_gap(c, obj_hat, x, o)
            });
            let Some((root, k)) = sqrt_crossing(&chain) else {
                break;
            };
            let thr = self.threshold_at(c, root);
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
                (v_hat[c], v_hat)
            } else {
                (out.points[near - 1].0, &out.points[near - 1].2)
            };
            let v0 = self.predict(c, v_near, x_near, root);
            out.refits += 1;
            let Some((obj, v, evals)) = self.refit(target, &v0) else {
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
    }
}

impl Profiler<'_> {
    /// The profile of `target` named `name` from its two sides, its deltas
    /// against `best`; `names` and `target_cols` list every profiled
    /// parameter (the others are the rest of them).
    pub(super) fn assemble(
        &self,
        name: &str,
        target: Target,
        (lo, hi): (Side, Side),
        best: f64,
        names: &[String],
        target_cols: &[usize],
    ) -> ParameterProfile {
        let (v_hat, obj_hat, s2) = (&self.v_hat, self.obj_hat, self.s2);
        let c = target.col();
        let other_cols: Vec<usize> = target_cols.iter().copied().filter(|&o| o != c).collect();
        let mk = |value: f64, obj: f64, v: &DVector<f64>| ProfilePoint {
            value,
            delta: (obj - best) / s2,
            threshold: self.threshold_at(c, value),
            others: other_cols.iter().map(|&o| v[o]).collect(),
        };
        let mut points: Vec<ProfilePoint> = lo
            .points
            .iter()
            .rev()
            .map(|(x, o, v)| mk(*x, *o, v))
            .collect();
        points.push(mk(v_hat[c], obj_hat, v_hat));
        points.extend(hi.points.iter().map(|(x, o, v)| mk(*x, *o, v)));
        let ci95 = [
            self.end_value(&lo, c, -1.0, best),
            self.end_value(&hi, c, 1.0, best),
        ];
        let ends = [lo.end, hi.end];
        let identifiability = classify(&points, ends);
        // Compensation: largest |d p_i / SE_i| per |d p_j / SE_j| between
        // the profile's extreme points.
        let compensating = (points.len() >= 2)
            .then(|| {
                let (a, b) = (&points[0], &points[points.len() - 1]);
                let dj = (b.value - a.value) / self.scale_of(c);
                other_cols
                    .iter()
                    .enumerate()
                    .map(|(k, &o)| {
                        let di = (b.others[k] - a.others[k]) / self.scale_of(o);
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
            name: name.to_string(),
            estimate: v_hat[c],
            threshold: CHI2_1_95,
            ci95,
            ends,
            identifiability,
            points,
            others: names.iter().filter(|n| *n != name).cloned().collect(),
            compensating,
        }
    }

    /// Where side `s` of column `c`'s profile (in `direction`) ends, with
    /// the deltas against `best`: `None` for an open side.
    fn end_value(&self, s: &Side, c: usize, direction: f64, best: f64) -> Option<f64> {
        match s.end {
            SideEnd::Open | SideEnd::Failed => None,
            SideEnd::Bound => Some(self.bound(c, direction)),
            SideEnd::Crossed => {
                let chain = chain_of(self.v_hat[c], self.obj_hat, &s.points, |x, o| {
                    self.root_gap(c, best, x, o)
                });
                Some(sqrt_crossing(&chain).map_or(chain[chain.len() - 1].0, |r| r.0))
            }
        }
    }
}

/// The classification of a profile through `points` whose sides ended so.
fn classify(points: &[ProfilePoint], ends: [SideEnd; 2]) -> Identifiability {
    let max_delta = points.iter().map(|p| p.delta).fold(0.0, f64::max);
    let crossed = ends.contains(&SideEnd::Crossed);
    let open = ends
        .iter()
        .any(|e| matches!(e, SideEnd::Open | SideEnd::Failed));
    if max_delta < 0.1 * CHI2_1_95 && !crossed {
        Identifiability::StructurallyNonIdentifiable
    } else if crossed && !open {
        Identifiability::Identifiable
    } else {
        Identifiability::PracticallyNonIdentifiable
    }
}
