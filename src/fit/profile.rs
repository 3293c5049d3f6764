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

mod search;

use super::dynamic::{fit_dynamic, DynamicFit, DynamicOptions, DynamicProblem, FitSetup};
use crate::model::Model;
use nalgebra::DVector;
use rayon::prelude::*;
use search::{Profiler, Side};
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
    /// (the fit had not reached its minimum; deltas stay against the fit's
    /// own objective, so the intervals hold both points).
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
    let profiler = Profiler::new(model, fit, options)?;
    let (obj_hat, s2) = (profiler.obj_hat, profiler.s2);
    let targets = profiler.targets();
    let target_cols: Vec<usize> = targets.iter().map(|(_, t)| t.col()).collect();
    let sides: Vec<(Side, Side)> = targets
        .par_iter()
        .map(|(_, t)| {
            let (lo, hi) = rayon::join(|| profiler.side(*t, -1.0), || profiler.side(*t, 1.0));
            (lo, hi)
        })
        .collect();
    // Deltas against the fit's own objective, as the search stepped out by.
    // A profile point below it means the fit stopped short of its minimum;
    // measured from that lower point, the estimate itself would sit part of
    // the way to the threshold and every interval would shrink around a
    // value that is not the minimum (half the Wald width on a hook rig).
    // Measured from the fit's objective the interval holds the estimate and
    // the lower point, wider than the minimum's: conservative, and said.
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
            profiler.assemble(name, *target, (lo, hi), obj_hat, &names, &target_cols)
        })
        .collect();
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
