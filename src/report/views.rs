//! Figures of the toolkit's own results (pull test, decay, fits), built from
//! the generic panels in [`super::figures`]. Views only draw: they never fit.

use super::plot::{FigureSet, Panel, RefLine, Rgb, Series};
use crate::calib::pull::PullFit;

/// Pull test: force against extension with the fitted line (load and unload
/// points marked apart, bound points hollow-grey) and the residuals below.
pub fn pull_test_figure(fit: &PullFit, dataset: &str) -> FigureSet {
    let mut top = Panel::new(
        &format!("{dataset}: pull test, F = Ft + k x"),
        "extension x [m]",
        "spring force F [N]",
    );
    let x_max = fit.points.iter().map(|p| p.extension_m).fold(0.0, f64::max);
    // A straight line is its two ends: one segment, drawn straight (points
    // along it would each be rounded to a pixel and drawn wavy).
    let xs = vec![0.0, x_max];
    let ys: Vec<f64> = xs.iter().map(|x| fit.ft.value + fit.k.value * x).collect();
    top = top.with(Series::line("fitted line", xs, ys, Rgb::FIT));
    let mut bottom = Panel::new(
        "residuals (points on the line)",
        "extension x [m]",
        "residual [N]",
    )
    .with_hline(RefLine::zero());
    let groups: [(&str, Option<&str>, Rgb); 3] = [
        ("load", Some("load"), Rgb::MEASURED),
        ("unload", Some("unload"), Rgb::ORANGE),
        ("points", None, Rgb::MEASURED),
    ];
    for (name, dir, color) in groups {
        let pts: Vec<_> = fit.points.iter().filter(|p| p.direction == dir).collect();
        if pts.is_empty() {
            continue;
        }
        let on_line: Vec<_> = pts
            .iter()
            .filter(|p| p.extension_m > fit.zero_extension_m)
            .collect();
        let bound: Vec<_> = pts
            .iter()
            .filter(|p| p.extension_m <= fit.zero_extension_m)
            .collect();
        top = top.with(
            Series::points(
                &format!("{name} (measured)"),
                on_line.iter().map(|p| p.extension_m).collect::<Vec<_>>(),
                on_line.iter().map(|p| p.force_n).collect::<Vec<_>>(),
                color,
            )
            .with_width(3),
        );
        if !bound.is_empty() {
            top = top.with(
                Series::points(
                    &format!("{name}: spring closed (bounds Ft)"),
                    bound.iter().map(|p| p.extension_m).collect::<Vec<_>>(),
                    bound.iter().map(|p| p.force_n).collect::<Vec<_>>(),
                    Rgb::GREY,
                )
                .with_width(3),
            );
        }
        bottom = bottom.with(
            Series::points(
                name,
                on_line.iter().map(|p| p.extension_m).collect::<Vec<_>>(),
                on_line.iter().map(|p| p.residual_n).collect::<Vec<_>>(),
                color,
            )
            .with_width(3),
        );
    }
    FigureSet::stacked(None, vec![top, bottom])
}
