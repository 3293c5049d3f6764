//! Readable text report of a [`DecayResult`].

use super::{sig, DecayResult, Interval, NamedEstimate};
use std::fmt::Write;

fn iv(i: &Interval) -> String {
    let hw = i.half_width();
    format!(
        "{:>12}  [{}, {}]",
        sig(i.value, hw),
        sig(i.lo, hw),
        sig(i.hi, hw)
    )
}

fn opt(i: &Option<Interval>) -> String {
    i.as_ref().map(iv).unwrap_or_else(|| "-".into())
}

fn table(out: &mut String, rows: &[NamedEstimate]) {
    for r in rows {
        let _ = writeln!(out, "  {:<28} {:<12} {}", r.name, r.unit, iv(&r.estimate));
    }
}

/// The readable table of one run's decay analysis (plain text, one screen).
pub fn render_text(r: &DecayResult) -> String {
    let mut s = String::new();
    let u = &r.unit;
    let _ = writeln!(
        s,
        "decay analysis: run {} ({} channel, {} map), {} samples over {:.3} s",
        r.run,
        r.channel.as_str(),
        match r.map {
            super::AmplitudeMap::Linear => "linear-oscillator",
            super::AmplitudeMap::Pendulum => "pendulum energy",
        },
        r.samples,
        r.duration_s
    );
    let _ = writeln!(
        s,
        "  noise sigma {:.3e} {u}, hysteresis +-{:.3e} {u}, {} turning points, amplitude {:.4} -> {:.4} {u}",
        r.noise_sigma,
        r.hysteresis,
        r.peaks.len(),
        r.amplitudes.first().copied().unwrap_or(f64::NAN),
        r.amplitudes.last().copied().unwrap_or(f64::NAN)
    );
    let _ = writeln!(s, "  offset (equilibrium)  {} {u}", iv(&r.offset));
    let f = &r.frequency;
    let _ = writeln!(
        s,
        "  frequency{}: omega_d {} rad/s, f_d {} Hz, period {} s, omega_n {} rad/s",
        if f.amplitude_corrected {
            " (small-amplitude, corrected for swing amplitude)"
        } else {
            ""
        },
        iv(&f.omega_d_rad_s).trim(),
        iv(&f.f_d_hz).trim(),
        iv(&f.period_s).trim(),
        iv(&f.omega_n_rad_s).trim()
    );
    let _ = writeln!(s, "\nmethods (estimate [95% interval]):");
    let _ = writeln!(
        s,
        "  {:<16} {:>40} {:>40}",
        "method",
        "zeta",
        format!("Coulomb drop per half-cycle [{u}]")
    );
    for m in &r.methods {
        let _ = writeln!(
            s,
            "  {:<16} {:>40} {:>40}",
            m.method.as_str(),
            opt(&m.zeta),
            opt(&m.coulomb_drop_per_half_cycle)
        );
    }
    let _ = writeln!(
        s,
        "\nmodel choice (each turning value predicted from the one two half-cycles earlier):"
    );
    let _ = writeln!(
        s,
        "  {:<36} {:>3} {:>12} {:>12} {:>12}",
        "model", "p", "rms", "AIC", "BIC"
    );
    for m in &r.choice.fits {
        let _ = writeln!(
            s,
            "  {:<36} {:>3} {:>12.4e} {:>12.2} {:>12.2}{}",
            m.model.as_str(),
            m.n_params,
            m.rms,
            m.aic,
            m.bic,
            if m.model == r.choice.chosen {
                "  <- chosen"
            } else {
                ""
            }
        );
    }
    for m in &r.choice.fits {
        let ps: Vec<String> = m
            .params
            .iter()
            .map(|p| format!("{} {}", p.name, iv(&p.estimate).trim()))
            .collect();
        let _ = writeln!(s, "    {}: {}", m.model.as_str(), ps.join("; "));
    }
    for t in &r.choice.f_tests {
        let _ = writeln!(
            s,
            "  F-test {} ({} -> {}): F = {:.4}, p = {:.3e}",
            t.term,
            t.restricted.as_str(),
            t.full.as_str(),
            t.f,
            t.p
        );
    }
    let _ = writeln!(s, "\nverdict: {}", r.choice.verdict);
    let _ = writeln!(s, "\nnormalised values ({}):", r.choice.chosen.as_str());
    table(&mut s, &r.normalised);
    if let Some(si) = &r.si {
        let _ = writeln!(s, "\nSI values: {}", si.basis);
        table(&mut s, &si.values);
        if !si.missing.is_empty() {
            let _ = writeln!(s, "  missing rig constants: {}", si.missing.join(", "));
        }
    }
    let _ = writeln!(
        s,
        "\nenergy exchange: {}",
        match (&r.exchange.flagged, &r.exchange.reason) {
            (true, Some(why)) => format!("FLAGGED: {why}"),
            _ => match r.exchange.other_channel_turning_points {
                Some(n) => format!("none seen (other channel: {n} turning points)"),
                None => "none seen (other channel not recorded)".into(),
            },
        }
    );
    if let Some(rf) = &r.refinement {
        let _ = writeln!(s, "\nrefinement: {}", rf.source);
        let ours: Vec<&NamedEstimate> = r
            .normalised
            .iter()
            .chain(r.si.iter().flat_map(|x| x.values.iter()))
            .collect();
        let _ = writeln!(
            s,
            "  {:<28} {:<12} {:>40} {:>40}",
            "name", "unit", "decay", "refined"
        );
        for v in &rf.values {
            let mine = ours
                .iter()
                .find(|o| o.name == v.name)
                .map(|o| iv(&o.estimate))
                .unwrap_or_else(|| "-".into());
            let _ = writeln!(
                s,
                "  {:<28} {:<12} {:>40} {:>40}",
                v.name,
                v.unit,
                mine,
                iv(&v.estimate)
            );
        }
        let _ = writeln!(
            s,
            "  {} samples, {} down-weighted by the robust loss, reduced chi-square {:.3} (inliers)",
            rf.n_samples, rf.downweighted_samples, rf.reduced_chi_square
        );
        if let Some(n) = &rf.note {
            for line in n.lines() {
                let _ = writeln!(s, "  {line}");
            }
        }
    }
    for w in &r.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    s
}
