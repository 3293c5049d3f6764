//! Several bobs on one spring (runs declaring their `[bob]`): the spring's
//! parameters are shared, each bob has its own mass, geometry and marker
//! offset, named `<parameter>@<bob>` (`d_cm@700g`, `marker_m@700g`); each
//! camera run may have its own length scale `scale@<run>`.

use super::*;
use crate::fit::dynamic::{bob_param_name, BobSet, BobTerms, CameraScale};

/// The model parameters that belong to the bob, not the spring: each bob
/// declared by a run has its own value of those the model has.
pub const BOB_PARAMS: [&str; 6] = ["m", "d_cm", "I_cm", "c_h", "d_h", "I_h"];

/// The model parameter a name stands for: `d_cm` for `d_cm@700g`.
pub fn base_param_name(name: &str) -> &str {
    name.split_once('@').map_or(name, |(base, _)| base)
}

/// Whether a name is one of a bob's or a run's own (`name@label`).
pub fn is_labelled(name: &str) -> bool {
    name.contains('@')
}

/// The bobs the fitted runs carried, in order of first appearance, and each
/// run's bob index.
pub(super) fn bobs_of<'a>(runs: &[&'a Run]) -> (Vec<&'a RunBob>, Vec<Option<usize>>) {
    let mut bobs: Vec<&RunBob> = vec![];
    let index = runs
        .iter()
        .map(|run| {
            let bob = run.meta.bob.as_ref()?;
            Some(match bobs.iter().position(|b| b.name == bob.name) {
                Some(i) => i,
                None => {
                    bobs.push(bob);
                    bobs.len() - 1
                }
            })
        })
        .collect();
    (bobs, index)
}

/// What a request says about a labelled name: its value and whether it is
/// estimated, with `plain` the unlabelled name that frees it for every bob.
pub(super) struct Asked<'a> {
    pub(super) values: &'a [(String, f64)],
    pub(super) free: Option<&'a [String]>,
}

impl Asked<'_> {
    pub(super) fn value(&self, name: &str) -> Option<f64> {
        self.values
            .iter()
            .rev()
            .find(|(n, _)| n == name)
            .map(|(_, v)| *v)
    }

    /// Estimated: listed by its own or its plain name under `--free`;
    /// without a list, unless given a value or `held` (a rig constant, a
    /// measured quantity).
    pub(super) fn is_free(&self, name: &str, plain: &str, held: bool) -> bool {
        match self.free {
            Some(list) => list.iter().any(|n| n == name || (!held && n == plain)),
            None => !held && self.value(name).is_none(),
        }
    }
}

/// The bobs' own terms: values (a request's, the bob's weighed mass, a
/// start from its size), free flags, bounds from its size, marker offsets.
pub(super) fn bob_set(
    model: &SpringPendulum,
    ds: &Dataset,
    bobs: &[&RunBob],
    camera: &[bool],
    asked: &Asked,
) -> Option<BobSet> {
    if bobs.is_empty() {
        return None;
    }
    let specs = model.parameters();
    let params: Vec<usize> = BOB_PARAMS
        .iter()
        .filter_map(|n| model.param_index(n))
        .collect();
    let l = ds.rig.unstretched_length_m.unwrap_or(0.0);
    let g = ds.rig.gravity_m_s2.unwrap_or(9.81);
    let terms = bobs
        .iter()
        .zip(camera)
        .map(|(bob, &filmed)| {
            let m = bob.mass_kg;
            let size = bob.size_m.or(ds.bob.size_m);
            // As for the rig's bob: a compact body, centre and radius of
            // gyration a quarter of its size (2 cm without one).
            let quarter = size.map_or(0.02, |s| s / 4.0);
            let (mut values, mut free, mut lower, mut upper) = (vec![], vec![], vec![], vec![]);
            for &j in &params {
                let spec = &specs[j];
                let name = bob_param_name(spec.name, &bob.name);
                let start = match spec.name {
                    "m" => m,
                    "d_cm" | "d_h" => quarter,
                    "I_cm" | "I_h" => m * quarter * quarter,
                    _ => 2.0 * (m * quarter * quarter * 2.0) / 60.0,
                };
                values.push(asked.value(&name).unwrap_or(start));
                free.push(asked.is_free(&name, spec.name, spec.rig_constant));
                let cap = match (spec.name, size) {
                    ("d_cm" | "d_h", Some(s)) => s,
                    ("I_cm" | "I_h", Some(s)) => m * s * s,
                    ("c_h", Some(s)) => super::hinge_damping_cap(m, s, g),
                    _ => spec.upper,
                };
                lower.push(spec.lower);
                upper.push(cap.min(spec.upper));
            }
            let marker = filmed.then(|| {
                let name = bob_param_name(MARKER, &bob.name);
                let held = asked.value(&name).or(bob.marker_m);
                MarkerOffset {
                    value: held.unwrap_or(0.0),
                    free: asked.is_free(&name, MARKER, bob.marker_m.is_some())
                        && (asked.free.is_some() || held.is_none()),
                    lower: size.map_or(-l, |s| -s),
                    upper: size.unwrap_or(f64::INFINITY),
                }
            });
            BobTerms {
                name: bob.name.clone(),
                values,
                free,
                lower,
                upper,
                marker,
            }
        })
        .collect();
    Some(BobSet {
        params,
        bobs: terms,
    })
}

/// A camera run's length scale when rig.toml gives `[camera] scale_sd`:
/// estimated like the run's initial state (its own nuisance); a
/// `scale@<run>` value is its start.
pub(super) fn camera_scale(ds: &Dataset, run: &Run, asked: &Asked) -> Option<CameraScale> {
    let sd = ds.camera.scale_sd?;
    if !run.is_camera() {
        return None;
    }
    // A value given is a start: the scale is the run's own nuisance, as its
    // initial state is, and always estimated under its prior.
    let start = asked.value(&crate::fit::dynamic::scale_name(&run.name));
    Some(CameraScale {
        value: start.unwrap_or(1.0),
        free: true,
        sd,
    })
}

/// The parameter vector of run `ri` at the setup's start: its bob's values
/// put into the shared ones.
pub(super) fn run_params(
    setup_params: &[f64],
    set: Option<&BobSet>,
    bob: Option<usize>,
) -> Vec<f64> {
    match (set, bob) {
        (Some(set), Some(b)) => set.params_of(b, setup_params),
        _ => setup_params.to_vec(),
    }
}

/// Estimate of one column of a fit, in the one estimate shape.
fn estimate(value: f64, std_err: Option<f64>, t: f64, unit: &str, free: bool) -> ParamOut {
    ParamOut {
        value,
        std_err,
        ci95: std_err.map(|s| [value - t * s, value + t * s]),
        unit: unit.to_string(),
        ci95_profile: None,
        free: Some(free),
        meaning: None,
        identifiability: None,
    }
}

/// The bobs' own terms and the runs' camera scales of a solved fit, named
/// `<parameter>@<bob>` and `scale@<run>`, in the order they are listed.
pub(super) fn labelled_estimates(
    model: &SpringPendulum,
    setup: &FitSetup,
    fit: &DynamicFit,
    se: &dyn Fn(usize) -> Option<f64>,
    t: f64,
) -> Vec<(String, ParamOut)> {
    let specs = model.parameters();
    let mut out = vec![];
    if let (Some(set), Some(solved)) = (&setup.bobs, &fit.solved.bobs) {
        for (b, bob) in solved.bobs.iter().enumerate() {
            let cols = &fit.layout.bobs[b];
            for (j, &slot) in set.params.iter().enumerate() {
                let col = cols.params.iter().find(|(jj, _)| *jj == j).map(|&(_, c)| c);
                out.push((
                    bob_param_name(specs[slot].name, &bob.name),
                    estimate(
                        bob.values[j],
                        col.and_then(se),
                        t,
                        specs[slot].unit,
                        col.is_some(),
                    ),
                ));
            }
            if let Some(m) = &bob.marker {
                out.push((
                    bob_param_name(MARKER, &bob.name),
                    estimate(m.value, cols.marker.and_then(se), t, "m", m.free),
                ));
            }
        }
    }
    for (run, block) in fit.solved.runs.iter().zip(&fit.layout.runs) {
        if let Some(s) = &run.scale {
            out.push((
                crate::fit::dynamic::scale_name(&run.name),
                estimate(s.value, block.scale.and_then(se), t, "1", s.free),
            ));
        }
    }
    out
}

/// The name of a bob's or run's own column of the decision vector, if `c` is one.
pub(super) fn labelled_column_name(
    fit: &DynamicFit,
    model: &SpringPendulum,
    c: usize,
) -> Option<String> {
    let specs = model.parameters();
    if let Some(set) = &fit.solved.bobs {
        for (b, cols) in fit.layout.bobs.iter().enumerate() {
            let bob = &set.bobs[b].name;
            if let Some(&(j, _)) = cols.params.iter().find(|(_, cc)| *cc == c) {
                return Some(bob_param_name(specs[set.params[j]].name, bob));
            }
            if cols.marker == Some(c) {
                return Some(bob_param_name(MARKER, bob));
            }
        }
    }
    fit.layout
        .runs
        .iter()
        .zip(&fit.solved.runs)
        .find(|(block, _)| block.scale == Some(c))
        .map(|(_, run)| crate::fit::dynamic::scale_name(&run.name))
}

/// Whether column `c` is a bob's own parameter on a bound set by its size.
pub(super) fn bob_bound_source(fit: &DynamicFit, c: usize) -> Option<String> {
    let set = fit.solved.bobs.as_ref()?;
    fit.layout.bobs.iter().enumerate().find_map(|(b, cols)| {
        let own = cols.params.iter().any(|(_, cc)| *cc == c) || cols.marker == Some(c);
        own.then(|| format!(" (set by the size of bob {})", set.bobs[b].name))
    })
}

/// Level of the per-bob test of k, over all bobs (Bonferroni: each bob is
/// tested at this level divided by the number of bobs).
pub const PER_BOB_LEVEL: f64 = 0.05;

/// k of one bob's runs fitted alone.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct BobK {
    /// The bob's label.
    pub bob: String,
    /// The runs it carried (of those fitted).
    pub runs: Vec<String>,
    /// k from these runs alone [N/m] (`None`: that fit failed; see `note`).
    pub k: Option<ParamOut>,
    /// (k_bob - k_joint) / sqrt(se_bob^2 - se_joint^2): the difference in
    /// standard errors of a difference between a subset's estimate and the
    /// efficient joint one (Hausman 1978); over sqrt(se_bob^2 + se_joint^2)
    /// when that difference of variances is not positive.
    pub z: Option<f64>,
    /// Its two-sided normal p-value.
    pub p_value: Option<f64>,
    /// (k_bob - k_joint) / k_joint [%].
    pub difference_percent: Option<f64>,
    /// Whether the bob's k disagrees with the joint one at the test's level.
    pub disagrees: bool,
    /// Why there is no k, or what to doubt.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// One spring has one k: each bob's runs fitted alone (k and the bob's own
/// terms free, the spring's other parameters held at the joint values, no
/// prior on k) beside the joint value, with a test per bob.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct PerBobK {
    /// The joint fit's k [N/m].
    pub joint: ParamOut,
    /// Per bob, in order of appearance.
    pub bobs: Vec<BobK>,
    /// (largest - smallest per-bob k) / joint k [%].
    pub spread_percent: Option<f64>,
    /// The per-bob test's level (Bonferroni over the bobs).
    pub level_per_bob: f64,
    /// Bobs whose k disagrees with the joint one.
    pub disagreeing: Vec<String>,
    /// The test in words.
    pub test: String,
}

/// [`PerBobK`] for a joint fit over runs with at least two bobs; `None`
/// otherwise. `req` is the joint fit's request (its runs, model, options).
pub fn per_bob_k(ds: &Dataset, req: &IdentifyRequest, joint: &FitSummary) -> Option<PerBobK> {
    let joint_k = joint.parameters.get("k")?.clone();
    let runs: Vec<&Run> = joint
        .runs
        .iter()
        .filter_map(|n| ds.runs.iter().find(|r| &r.name == n))
        .collect();
    let (bobs, index) = bobs_of(&runs);
    if bobs.len() < 2 {
        return None;
    }
    let level = PER_BOB_LEVEL / bobs.len() as f64;
    let z_crit = crate::dist::normal_quantile(1.0 - level / 2.0);
    let mut out = vec![];
    for (b, bob) in bobs.iter().enumerate() {
        let own: Vec<String> = runs
            .iter()
            .zip(&index)
            .filter(|(_, i)| **i == Some(b))
            .map(|(r, _)| r.name.clone())
            .collect();
        let suffix = format!("@{}", bob.name);
        // Everything held at the joint values but k and this bob's own free
        // terms; the runs' scales are theirs to estimate again.
        let held: Vec<(String, f64)> = joint
            .parameter_order
            .iter()
            .filter(|n| !n.starts_with("scale@"))
            .map(|n| (n.clone(), joint.parameters[n].value))
            .collect();
        // k with every spring term that moves with it in one bob's runs
        // (damping, k3, drag: holding a term correlated with k would give k
        // a conditional, too small error), and this bob's own; m_s and Ft,
        // which one bob cannot separate from k, stay at the joint values.
        let mut free = vec!["k".to_string()];
        free.extend(
            joint
                .parameter_order
                .iter()
                .filter(|n| joint.parameters[*n].is_free())
                .filter(|n| {
                    n.ends_with(&suffix)
                        || (!is_labelled(n) && !["k", "m_s", "Ft"].contains(&n.as_str()))
                })
                .cloned(),
        );
        let sub = IdentifyRequest {
            runs: own.clone(),
            free: Some(free),
            values: held,
            priors: req
                .priors
                .iter()
                .filter(|(n, _, _)| n != "k")
                .cloned()
                .collect(),
            ..req.clone()
        };
        let fitted = prepare(ds, &sub).and_then(|p| {
            let f = solve(&sub.model, &p, &sub)?;
            Ok(summarise(ds, &sub, &p, &f))
        });
        let (k, note) = match fitted {
            Ok(s) if s.converged => (s.parameters.get("k").cloned(), None),
            Ok(s) => (
                s.parameters.get("k").cloned(),
                Some(format!(
                    "the fit of these runs alone did not converge ({})",
                    s.termination.text()
                )),
            ),
            Err(e) => (
                None,
                Some(format!("the fit of these runs alone failed: {e}")),
            ),
        };
        let z = k.as_ref().and_then(|k| {
            let se_b = k.std_err?;
            let se_j = joint_k.std_err.unwrap_or(0.0);
            let var = se_b * se_b - se_j * se_j;
            // Not positive (the subset's estimate no less precise than the
            // joint one): the conservative sum of the variances.
            let sd = if var > 0.0 {
                var.sqrt()
            } else {
                (se_b * se_b + se_j * se_j).sqrt()
            };
            Some((k.value - joint_k.value) / sd)
        });
        let p_value = z.map(|z| 2.0 * crate::dist::normal_sf(z.abs()));
        out.push(BobK {
            bob: bob.name.clone(),
            runs: own,
            difference_percent: k
                .as_ref()
                .map(|k| 100.0 * (k.value - joint_k.value) / joint_k.value),
            disagrees: z.is_some_and(|z| z.abs() > z_crit),
            k,
            z,
            p_value,
            note,
        });
    }
    let ks: Vec<f64> = out
        .iter()
        .filter_map(|b| b.k.as_ref().map(|k| k.value))
        .collect();
    let spread_percent = (ks.len() >= 2).then(|| {
        let (lo, hi) = ks
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &k| {
                (a.min(k), b.max(k))
            });
        100.0 * (hi - lo) / joint_k.value
    });
    Some(PerBobK {
        disagreeing: out
            .iter()
            .filter(|b| b.disagrees)
            .map(|b| b.bob.clone())
            .collect(),
        test: format!(
            "each bob's runs fitted alone (k, the spring's damping, cubic and drag terms and the \
             bob's own terms free, m_s and Ft held at the joint values, no prior on k); a bob \
             disagrees when |k_bob - k_joint| / sqrt(se_bob^2 - se_joint^2) (se_bob^2 + se_joint^2 \
             when that difference is not positive) exceeds {z_crit:.3} (two-sided normal test at \
             {PER_BOB_LEVEL} over {} bobs, Bonferroni)",
            bobs.len()
        ),
        level_per_bob: level,
        joint: joint_k,
        bobs: out,
        spread_percent,
    })
}

/// Whether a run's camera scale matters, in a sentence: its estimate more
/// than 2 standard errors from 1 (the lengths of that video are off by
/// more than the fit can ignore), or consistent with 1.
pub(super) fn scale_sentence(name: &str, out: &ParamOut) -> Option<String> {
    let run = name.strip_prefix("scale@")?;
    let se = out.std_err?;
    let error = 100.0 * (out.value - 1.0);
    ((out.value - 1.0).abs() > 2.0 * se).then(|| {
        format!(
            "camera scale of run {run}: {:.4} +- {se:.4}, the video's lengths are {error:+.2} % off: it matters \
             (held at 1 it would bias the lengths and through them k, m_s and the bob's terms)",
            out.value
        )
    })
}
