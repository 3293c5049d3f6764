//! Plain-text fit report in lmfit's vocabulary (chi-square, AIC, BIC, stderr,
//! correlations).

use super::format::{fmt_ci, fmt_sig, fmt_value_unc};
use crate::data::Channel;
use crate::fit::identify::FitSummary;

/// The readable table `springid fit` prints.
pub fn fit_table(s: &FitSummary) -> String {
    let mut out = format!(
        "[[Fit]] dataset {}  model {}  runs {}\n",
        s.dataset,
        s.model,
        s.runs.join(", ")
    );
    out.push_str(&format!(
        "    samples {}  estimated {}  chi-square {:.1}  reduced chi-square {:.3} (over {} samples)\n    AIC {:.1}  BIC {:.1}  iterations {}  simulations {}  {}\n",
        s.n_samples,
        s.n_estimated,
        s.chi_square,
        s.reduced_chi_square,
        s.n_inliers,
        s.aic,
        s.bic,
        s.iterations,
        s.evaluations,
        if s.converged { format!("converged ({})", s.termination) } else { format!("NOT converged ({})", s.termination) }
    ));
    if s.downweighted_samples > 0 {
        out.push_str(&format!(
            "    robust loss down-weighted {} samples\n",
            s.downweighted_samples
        ));
    }
    out.push_str("[[Parameters]]\n");
    for name in &s.parameter_order {
        let p = &s.parameters[name];
        let line = match (p.std_err, p.ci95) {
            (Some(se), Some([lo, hi])) => format!(
                "    {name:<8} = {:<28} 95% {}",
                fmt_value_unc(p.value, se, &p.unit),
                fmt_ci(lo, hi, &p.unit)
            ),
            _ if p.is_free() => {
                format!(
                    "    {name:<8} = {} {} (no interval)",
                    fmt_sig(p.value, 6),
                    p.unit
                )
            }
            _ => format!("    {name:<8} = {} {} (held)", fmt_sig(p.value, 6), p.unit),
        };
        out.push_str(&line);
        out.push('\n');
    }
    for (ch, p) in &s.latency {
        match p.std_err {
            Some(se) => out.push_str(&format!(
                "    latency of {ch} = {}\n",
                fmt_value_unc(p.value * 1e3, se * 1e3, "ms")
            )),
            None => out.push_str(&format!(
                "    latency of {ch} = {:.3} ms (no interval)\n",
                p.value * 1e3
            )),
        }
    }
    if let Some(p) = &s.marker_m {
        out.push_str(&match (p.std_err, p.ci95) {
            (Some(se), Some([lo, hi])) => format!(
                "    marker_m = {} 95% {} (camera marker beyond the spring's end)\n",
                fmt_value_unc(p.value, se, "m"),
                fmt_ci(lo, hi, "m")
            ),
            _ if p.is_free() => format!("    marker_m = {:<12.6} (no interval) m\n", p.value),
            _ => format!("    marker_m = {:<12.6} (held) m\n", p.value),
        });
    }
    if let Some(check) = &s.per_bob_k {
        out.push_str(&per_bob_k_lines(check));
    }
    for (run, offs) in &s.offsets {
        for (ch, v) in offs {
            if ch.is_camera() {
                out.push_str(&format!(
                    "    pivot {} of run {run} = {v:.6} m (tracker frame)\n",
                    if *ch == Channel::X { "x" } else { "y" }
                ));
            }
        }
    }
    if let Some(ps) = &s.profiles {
        out.push_str(&format!(
            "[[Profiles]] 95% profile-likelihood intervals (rise in objective 3.84 sigma^2, sigma^2 the residual variance, down to 2.71 sigma^2 on a bound; open side: none; a bound closes a side), {} refits\n",
            ps.refits
        ));
        let end = |v: Option<f64>| v.map_or("open".to_string(), |x| format!("{x:.6e}"));
        for p in &ps.profiles {
            out.push_str(&format!(
                "    {:<8} 95% [{}, {}]  {}{}\n",
                p.name,
                end(p.ci95[0]),
                end(p.ci95[1]),
                p.identifiability.as_str(),
                p.compensating
                    .as_ref()
                    .map(|(n, r)| format!("; compensated by {n} ({r:+.2} SE per SE)"))
                    .unwrap_or_default()
            ));
        }
    }
    if let Some(b) = &s.bootstrap {
        out.push_str(&format!(
            "[[Bootstrap]] {} replicates ({} converged), seed {}, blocks of {} samples\n",
            b.replicates, b.converged, b.seed, b.block
        ));
        for (name, i) in &b.intervals {
            out.push_str(&format!(
                "    {name:<8} 95% [{:.6}, {:.6}]  sd {:.3e}\n",
                i.lo, i.hi, i.sd
            ));
        }
    }
    out.push_str("[[Noise]] (weights)\n");
    for (ch, v) in &s.noise {
        out.push_str(&format!("    {ch:<10} {v:.3e}\n"));
    }
    out.push_str(&format!(
        "[[Correlations]] (|r| > 0.5)  condition number {:.3e}\n",
        s.condition_number
    ));
    let n = s.correlation_order.len();
    for i in 0..n {
        for j in i + 1..n {
            let c = s
                .correlation
                .get(i)
                .and_then(|r| r.get(j))
                .copied()
                .unwrap_or(0.0);
            if c.abs() > 0.5 {
                out.push_str(&format!(
                    "    C({}, {}) = {c:+.3}\n",
                    s.correlation_order[i], s.correlation_order[j]
                ));
            }
        }
    }
    for w in &s.warnings {
        out.push_str(&format!("warning: {w}\n"));
    }
    out
}

/// One spring, several bobs: each bob's k beside the joint one, the spread
/// and the test's verdict per bob.
pub fn per_bob_k_lines(check: &crate::fit::identify::PerBobK) -> String {
    let se = |p: &crate::estimate::Estimate| {
        p.std_err
            .map_or("no interval".into(), |s| format!("{s:.3}"))
    };
    let mut out = format!(
        "[[k per bob]] joint k = {:.4} +- {} N/m; spread of the per-bob k {} % of it\n",
        check.joint.value,
        se(&check.joint),
        check
            .spread_percent
            .map_or("-".into(), |s| format!("{s:.2}"))
    );
    for b in &check.bobs {
        out.push_str(&match &b.k {
            Some(k) => format!(
                "    {:<10} k = {:.4} +- {} N/m ({:+.2} %, z = {:+.2}, p = {:.3}){} runs {}\n",
                b.bob,
                k.value,
                se(k),
                b.difference_percent.unwrap_or(f64::NAN),
                b.z.unwrap_or(f64::NAN),
                b.p_value.unwrap_or(f64::NAN),
                if b.disagrees { " DISAGREES" } else { "" },
                b.runs.join(",")
            ),
            None => format!(
                "    {:<10} no k: {}\n",
                b.bob,
                b.note.as_deref().unwrap_or("")
            ),
        });
    }
    out.push_str(&format!("    test: {}\n", check.test));
    out
}
