//! Checks of the line: the cubic law and the linearity test, loading and
//! unloading branches (hysteresis), and the Deming fit with errors in both
//! variables.

use super::*;

/// The cubic law (unconstrained, same weights as the line).
pub(super) fn cubic_law(
    x: &[f64],
    f: &[f64],
    w: &[f64],
    opts: &PullOptions,
) -> Result<Option<CubicLaw>, PullError> {
    if x.len() < 4 {
        return Ok(None);
    }
    let fit = fit_linear(
        &design(x, &[0, 1, 3]),
        f,
        &LinearOptions {
            weights: Some(w.to_vec()),
            ..LinearOptions::default()
        },
    )?;
    let est = |i: usize, unit: &'static str| {
        Estimate::with_t(
            fit.estimates[i],
            fit.std_errors[i],
            fit.dof,
            opts.confidence,
            unit,
        )
    };
    let p = t_two_sided_p(fit.estimates[2] / fit.std_errors[2], fit.dof);
    Ok(Some(CubicLaw {
        ft: est(0, "N"),
        k: est(1, "N/m"),
        k3: est(2, "N/m^3"),
        residual_sd_n: fit.residual_sd,
        significant: p < opts.significance,
        covariance: std::array::from_fn(|i| std::array::from_fn(|j| fit.covariance[i][j])),
    }))
}

/// Quadratic term k2 of F = Ft + k x + k2 x^2 (unconstrained, same weights).
pub(super) fn linearity_test(
    x: &[f64],
    f: &[f64],
    w: &[f64],
    opts: &PullOptions,
) -> Result<Option<LinearityTest>, PullError> {
    if x.len() < 4 {
        return Ok(None);
    }
    let fit = fit_linear(
        &design(x, &[0, 1, 2]),
        f,
        &LinearOptions {
            weights: Some(w.to_vec()),
            ..LinearOptions::default()
        },
    )?;
    let (k2, se) = (fit.estimates[2], fit.std_errors[2]);
    let t = k2 / se;
    let p = t_two_sided_p(t, fit.dof);
    let significant = p < opts.significance;
    let verdict = if significant {
        format!(
            "{} detected: k2 = {}, p = {}; the linear-spring assumption does not hold at this data's precision",
            if k2 > 0.0 { "stiffening" } else { "softening" },
            crate::numfmt::fmt_value_unc(k2, se, "N/m^2"),
            crate::numfmt::fmt_p_value(p)
        )
    } else {
        format!(
            "no significant curvature: k2 = {}, p = {}; the linear-spring assumption holds at this data's precision",
            crate::numfmt::fmt_value_unc(k2, se, "N/m^2"),
            crate::numfmt::fmt_p_value(p)
        )
    };
    Ok(Some(LinearityTest {
        k2: Estimate::with_t(k2, se, fit.dof, opts.confidence, "N/m^2"),
        t,
        dof: fit.dof,
        p_value: p,
        significant,
        verdict,
    }))
}

pub(super) fn branch_line(x: &[f64], f: &[f64], conf: f64) -> Result<(BranchLine, f64), PullError> {
    let fit = unweighted(x, f, &[0, 1])?;
    Ok((
        BranchLine {
            n: x.len(),
            k: Estimate::with_t(fit.estimates[1], fit.std_errors[1], fit.dof, conf, "N/m"),
            ft: Estimate::with_t(fit.estimates[0], fit.std_errors[0], fit.dof, conf, "N"),
            residual_sd_n: fit.residual_sd,
        },
        fit.rss,
    ))
}

/// Piecewise-linear F(x) through a branch's points (equal x averaged).
pub(super) fn branch_curve(pts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut s = pts.to_vec();
    s.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64, usize)> = Vec::new();
    for (x, f) in s {
        match out.last_mut() {
            Some(last) if last.0 == x => {
                last.1 += f;
                last.2 += 1;
            }
            _ => out.push((x, f, 1)),
        }
    }
    out.into_iter().map(|(x, f, n)| (x, f / n as f64)).collect()
}

pub(super) fn interp(c: &[(f64, f64)], x: f64) -> f64 {
    let j = c.partition_point(|p| p.0 < x).clamp(1, c.len() - 1);
    let (x0, f0) = c[j - 1];
    let (x1, f1) = c[j];
    f0 + (f1 - f0) * (x - x0) / (x1 - x0)
}

pub(super) fn branch_analysis(
    on: &[&PullPoint],
    opts: &PullOptions,
) -> Result<Option<BranchAnalysis>, PullError> {
    let pick = |d: Direction| -> Vec<(f64, f64)> {
        on.iter()
            .filter(|p| p.direction == Some(d))
            .map(|p| (p.extension_m, p.force_n))
            .collect()
    };
    let (lp, up) = (pick(Direction::Load), pick(Direction::Unload));
    if lp.len() < 2 || up.len() < 2 {
        return Ok(None);
    }
    let split = |v: &[(f64, f64)]| -> (Vec<f64>, Vec<f64>) { v.iter().copied().unzip() };
    let (lx, lf) = split(&lp);
    let (ux, uf) = split(&up);
    let (load, rss_l) = branch_line(&lx, &lf, opts.confidence)?;
    let (unload, rss_u) = branch_line(&ux, &uf, opts.confidence)?;
    let ax: Vec<f64> = lx.iter().chain(&ux).copied().collect();
    let af: Vec<f64> = lf.iter().chain(&uf).copied().collect();
    let common = unweighted(&ax, &af, &[0, 1])?;
    let n = ax.len();
    let rss_sep = rss_l + rss_u;
    let d2 = n.saturating_sub(4);
    let fstat = if d2 > 0 {
        ((common.rss - rss_sep) / 2.0) / (rss_sep / d2 as f64)
    } else {
        f64::NAN
    };
    let p = f_upper_p(fstat, 2, d2);
    let (cl, cu) = (branch_curve(&lp), branch_curve(&up));
    let lo = cl[0].0.max(cu[0].0);
    let hi = cl[cl.len() - 1].0.min(cu[cu.len() - 1].0);
    let mut area = 0.0;
    if hi > lo && cl.len() >= 2 && cu.len() >= 2 {
        // Grid: both branches' knots inside the common range, so the trapezoid
        // rule is exact for the two piecewise-linear curves.
        let mut grid: Vec<f64> = cl
            .iter()
            .chain(&cu)
            .map(|p| p.0)
            .filter(|&v| v > lo && v < hi)
            .chain([lo, hi])
            .collect();
        grid.sort_by(|a, b| a.total_cmp(b));
        grid.dedup();
        for s in grid.windows(2) {
            let d0 = interp(&cl, s[0]) - interp(&cu, s[0]);
            let d1 = interp(&cl, s[1]) - interp(&cu, s[1]);
            area += 0.5 * (d0 + d1) * (s[1] - s[0]);
        }
    }
    Ok(Some(BranchAnalysis {
        load,
        unload,
        loop_area_j: area,
        common_range_m: (lo, hi),
        f_statistic: fstat,
        f_dof: (2, d2),
        p_value: p,
        branches_differ: p < opts.significance,
    }))
}

/// Deming slope of `f - a` against `x` about the centre `(xc, fc)`: the root
/// with the sign of the cross sum of `sxf b^2 - (sff - lambda sxx) b - lambda sxf
/// = 0`, which minimises `sum (f - a - b x)^2 / (lambda + b^2)`. Centred at the
/// means it is the classic Deming line; with `xc = 0, fc = a` it is the line
/// through the fixed intercept `a`.
pub(super) fn deming_slope(x: &[f64], f: &[f64], lambda: f64, xc: f64, fc: f64) -> f64 {
    let (mut sxx, mut sff, mut sxf) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(f) {
        sxx += (a - xc) * (a - xc);
        sff += (b - fc) * (b - fc);
        sxf += (a - xc) * (b - fc);
    }
    let d = sff - lambda * sxx;
    (d + (d * d + 4.0 * lambda * sxf * sxf).sqrt()) / (2.0 * sxf)
}

/// Deming line through (x, F) with Ft >= `ft_min`: the closed-form line, or,
/// when its intercept falls below the bound, the best Deming line through
/// `(0, ft_min)`: Ft held on its bound, as the least-squares fit holds it.
/// Returns (Ft, k, at the bound).
pub(super) fn deming_line(x: &[f64], f: &[f64], lambda: f64, ft_min: f64) -> (f64, f64, bool) {
    let n = x.len() as f64;
    let xb = x.iter().sum::<f64>() / n;
    let fb = f.iter().sum::<f64>() / n;
    let slope = deming_slope(x, f, lambda, xb, fb);
    let ft = fb - slope * xb;
    if ft >= ft_min {
        (ft, slope, false)
    } else {
        (ft_min, deming_slope(x, f, lambda, 0.0, ft_min), true)
    }
}

/// Deming regression with Ft >= `ft_min` and jackknife standard errors
/// (unweighted; each leave-one-out fit honours the bound too).
pub(super) fn deming_fit(x: &[f64], f: &[f64], lambda: f64, ft_min: f64, conf: f64) -> DemingFit {
    let (ft, k, ft_at_bound) = deming_line(x, f, lambda, ft_min);
    let n = x.len();
    let mut loo = Vec::with_capacity(n);
    for i in 0..n {
        let xs: Vec<f64> = x
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, v)| *v)
            .collect();
        let fs: Vec<f64> = f
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, v)| *v)
            .collect();
        let (a, b, _) = deming_line(&xs, &fs, lambda, ft_min);
        loo.push((a, b));
    }
    let jk = |g: &dyn Fn(&(f64, f64)) -> f64| -> f64 {
        let m = loo.iter().map(g).sum::<f64>() / n as f64;
        ((n as f64 - 1.0) / n as f64 * loo.iter().map(|v| (g(v) - m).powi(2)).sum::<f64>()).sqrt()
    };
    let se_ft = jk(&|v| v.0);
    let se_k = jk(&|v| v.1);
    DemingFit {
        lambda,
        k: Estimate::with_t(k, se_k, n - 2, conf, "N/m"),
        ft: Estimate::with_t(ft, se_ft, n - 2, conf, "N"),
        ft_at_bound,
    }
}
