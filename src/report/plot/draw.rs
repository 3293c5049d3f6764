//! Drawing a [`FigureSet`] with plotters: axis ranges, clipping, ticks,
//! legends and the panels themselves. The types and the public entry points
//! ([`super::render_svg`], [`super::render_png`]) are in the parent module.

use super::*;
use crate::report::font::FONT_FAMILY;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::style::text_anchor;
use std::collections::HashSet;

pub(super) fn extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

pub(super) fn draw_err<E: std::fmt::Debug>(e: E) -> ReportError {
    ReportError::Draw(format!("{e:?}"))
}

pub(super) fn validate(set: &FigureSet) -> Result<(), ReportError> {
    if set.rows.is_empty() || set.rows.iter().any(Vec::is_empty) {
        return Err(ReportError::EmptyFigure);
    }
    let max_cols = set.rows.iter().map(Vec::len).max().unwrap_or(1) as u32;
    if set.width / max_cols < MIN_PANEL_W || set.row_height < MIN_PANEL_H {
        let (width, height) = set.size();
        return Err(ReportError::TooSmall {
            width,
            height,
            min_w: MIN_PANEL_W,
            min_h: MIN_PANEL_H,
        });
    }
    for p in set.rows.iter().flatten() {
        for s in &p.series {
            if s.xs.len() != s.ys.len() {
                return Err(ReportError::LengthMismatch {
                    series: s.name.clone(),
                    xs: s.xs.len(),
                    ys: s.ys.len(),
                });
            }
        }
        let bad = |axis, (lo, hi): (f64, f64), log: bool| {
            let ok = lo.is_finite() && hi.is_finite() && lo < hi && (!log || lo > 0.0);
            if ok {
                Ok(())
            } else {
                Err(ReportError::InvalidRange {
                    panel: p.title.clone(),
                    axis,
                    lo,
                    hi,
                })
            }
        };
        if let Some(r) = p.x_range {
            bad("x", r, false)?;
        }
        if let Some(r) = p.y_range {
            bad("y", r, p.log_y)?;
        }
    }
    Ok(())
}

/// Axis transform: clipping and decimation happen in the space the axis is
/// linear in (log10 for a log axis), where plotted segments are straight.
#[derive(Clone, Copy)]
enum Scale {
    Lin,
    Log,
}

impl Scale {
    fn fwd(self, v: f64) -> f64 {
        match self {
            Scale::Lin => v,
            // Non-positive values become NaN and are skipped like gaps.
            Scale::Log if v > 0.0 => v.log10(),
            Scale::Log => f64::NAN,
        }
    }
    fn inv(self, v: f64) -> f64 {
        match self {
            Scale::Lin => v,
            Scale::Log => 10f64.powf(v),
        }
    }
}

fn widen_degenerate(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        (lo, hi)
    } else if lo == 0.0 {
        (-1.0, 1.0)
    } else {
        let d = 0.05 * lo.abs();
        (lo - d, hi + d)
    }
}

/// The x range of a panel (data units).
fn resolve_x(p: &Panel) -> (f64, f64) {
    if let Some(r) = p.x_range {
        return r;
    }
    let ext = extent(
        p.series
            .iter()
            .flat_map(|s| s.xs.iter().copied())
            .chain(p.vlines.iter().map(|l| l.value)),
    );
    let Some((lo, hi)) = ext else {
        return (0.0, 1.0);
    };
    let (lo, hi) = widen_degenerate(lo, hi);
    // Lines span the axis edge to edge; markers get room so none sit on an axis.
    let markers = p
        .series
        .iter()
        .any(|s| matches!(s.kind, SeriesKind::Points | SeriesKind::Stem));
    let pad = if markers { 0.03 * (hi - lo) } else { 0.0 };
    (lo - pad, hi + pad)
}

/// The y range of a panel in transformed (axis-linear) units.
fn resolve_y(p: &Panel, scale: Scale, (xlo, xhi): (f64, f64)) -> (f64, f64) {
    if let Some((lo, hi)) = p.y_range {
        return (scale.fwd(lo), scale.fwd(hi));
    }
    let visible = p.series.iter().flat_map(|s| {
        s.xs.iter()
            .zip(&s.ys)
            .filter(move |(x, _)| **x >= xlo && **x <= xhi)
            .map(move |(_, y)| scale.fwd(*y))
    });
    let stems_from_zero =
        matches!(scale, Scale::Lin) && p.series.iter().any(|s| s.kind == SeriesKind::Stem);
    let extra = p
        .hlines
        .iter()
        .map(|l| scale.fwd(l.value))
        .chain(stems_from_zero.then_some(0.0));
    let Some((lo, hi)) = extent(visible.chain(extra)) else {
        return match scale {
            Scale::Lin => (0.0, 1.0),
            Scale::Log => (0.0, 1.0), // 1 .. 10
        };
    };
    let (lo, hi) = match scale {
        Scale::Lin => widen_degenerate(lo, hi),
        Scale::Log if hi > lo => (lo, hi),
        Scale::Log => (lo - 0.5, hi + 0.5),
    };
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Liang–Barsky: the part of segment a-b inside the box, endpoints returned
/// bit-exact when they are inside (so consecutive pieces join).
fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    (x0, x1, y0, y1): (f64, f64, f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let mut t0 = 0.0f64;
    let mut t1 = 1.0f64;
    for (p, q) in [
        (-dx, a.0 - x0),
        (dx, x1 - a.0),
        (-dy, a.1 - y0),
        (dy, y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| {
        if t == 0.0 {
            a
        } else if t == 1.0 {
            b
        } else {
            (a.0 + t * dx, a.1 + t * dy)
        }
    };
    Some((at(t0), at(t1)))
}

/// Pieces of a polyline inside the box (transformed coordinates).
fn clip_polyline(pts: &[(f64, f64)], bx: (f64, f64, f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let finite = a.0.is_finite() && a.1.is_finite() && b.0.is_finite() && b.1.is_finite();
        match finite.then(|| clip_segment(a, b, bx)).flatten() {
            Some((c0, c1)) => {
                if cur.last() != Some(&c0) {
                    if cur.len() > 1 {
                        out.push(std::mem::take(&mut cur));
                    }
                    cur.clear();
                    cur.push(c0);
                }
                cur.push(c1);
            }
            None => {
                if cur.len() > 1 {
                    out.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    out
}

/// Drawing-only decimation (never used for computation): when a polyline has
/// far more points than the plot has pixel columns, keep per column the first,
/// lowest, highest and last point, in their original order. The drawn
/// envelope is then identical at pixel resolution, and 6000+ point series
/// render quickly and give compact SVG. Only applied to x-monotone lines.
fn decimate_columns(pts: Vec<(f64, f64)>, x0: f64, x1: f64, columns: u32) -> Vec<(f64, f64)> {
    let columns = columns.max(1) as f64;
    let monotone = pts.windows(2).all(|w| w[1].0 >= w[0].0);
    if pts.len() <= 4 * columns as usize || !monotone {
        return pts;
    }
    let col = |x: f64| ((x - x0) / (x1 - x0) * columns).floor() as i64;
    let mut keep = Vec::with_capacity(4 * columns as usize + 4);
    let mut start = 0;
    while start < pts.len() {
        let c = col(pts[start].0);
        let mut end = start;
        let (mut imin, mut imax) = (start, start);
        while end < pts.len() && col(pts[end].0) == c {
            if pts[end].1 < pts[imin].1 {
                imin = end;
            }
            if pts[end].1 > pts[imax].1 {
                imax = end;
            }
            end += 1;
        }
        let mut idx = [start, imin, imax, end - 1];
        idx.sort_unstable();
        let mut last = usize::MAX;
        for i in idx {
            if i != last {
                keep.push(pts[i]);
                last = i;
            }
        }
        start = end;
    }
    keep
}

/// Markers closer than `cell` pixels to an already kept one are not drawn
/// again (drawing only: they would paint the same pixels).
fn dedup_markers(
    pts: impl Iterator<Item = (f64, f64)>,
    bx: (f64, f64, f64, f64),
    (w, h): (u32, u32),
    cell: f64,
) -> Vec<(f64, f64)> {
    let (x0, x1, y0, y1) = bx;
    let mut seen = HashSet::new();
    pts.filter(|(x, y)| *x >= x0 && *x <= x1 && *y >= y0 && *y <= y1)
        .filter(|(x, y)| {
            let px = ((x - x0) / (x1 - x0) * w as f64 / cell).round() as i64;
            let py = ((y - y0) / (y1 - y0) * h as f64 / cell).round() as i64;
            seen.insert((px, py))
        })
        .collect()
}

/// Choose tick label decimals so every key point prints exactly.
fn tick_formatter(keys: &[f64]) -> impl Fn(&f64) -> String {
    let step = keys
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(f64::INFINITY, f64::min);
    let magnitude = keys.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let step = if step.is_finite() && step > 0.0 {
        step
    } else {
        magnitude.max(1.0)
    };
    let mut decimals = (-step.log10().floor()).max(0.0) as i32;
    while decimals < 12 {
        let scaled = step * 10f64.powi(decimals);
        if (scaled - scaled.round()).abs() < 1e-6 * scaled.max(1.0) {
            break;
        }
        decimals += 1;
    }
    let sci = magnitude != 0.0 && !(1e-3..1e5).contains(&magnitude);
    let exp = if sci {
        magnitude.log10().floor() as i32
    } else {
        0
    };
    move |v: &f64| {
        // Snap rounding noise (e.g. -1e-17) to zero so no "-0.00" appears.
        let v = if v.abs() < 1e-9 * step { 0.0 } else { *v };
        if sci {
            let d = (decimals + exp).max(0) as usize;
            format!("{v:.d$e}")
        } else {
            let d = decimals.max(0) as usize;
            format!("{v:.d$}")
        }
    }
}

/// Log-axis tick labels: at most 2 significant digits, plain between 0.01
/// and 1e4, else `2e-5`.
fn log_tick_label(v: &f64) -> String {
    let s = format!("{:.1e}", v);
    let (mant, exp) = s.split_once('e').unwrap_or((&s, "0"));
    let mant = mant.trim_end_matches('0').trim_end_matches('.');
    let exp: i32 = exp.parse().unwrap_or(0);
    if (-2..=4).contains(&exp) {
        let value: f64 = format!("{mant}e{exp}").parse().unwrap_or(*v);
        format!("{value}")
    } else {
        format!("{mant}e{exp}")
    }
}

struct LegendEntry {
    label: String,
    color: Rgb,
    kind: SeriesKind,
    width: u32,
}

fn legend_entries(p: &Panel) -> Vec<LegendEntry> {
    if p.legend == Legend::Hidden {
        return Vec::new();
    }
    let series = p
        .series
        .iter()
        .filter(|s| !s.name.is_empty())
        .map(|s| LegendEntry {
            label: s.name.clone(),
            color: s.color,
            kind: s.kind,
            width: s.width,
        });
    let lines = p
        .hlines
        .iter()
        .chain(&p.vlines)
        .filter(|l| !l.label.is_empty())
        .map(|l| LegendEntry {
            label: l.label.clone(),
            color: l.color,
            kind: if l.dashed {
                SeriesKind::Dashed
            } else {
                SeriesKind::Line
            },
            width: 1,
        });
    series.chain(lines).collect()
}

/// Lay legend entries out left to right, wrapping; returns (x, line) per entry.
fn layout_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[LegendEntry],
) -> Result<(Vec<(u32, u32)>, u32), ReportError> {
    let font = (FONT_FAMILY, LEGEND_FONT).into_font().color(&BLACK);
    let (w, _) = area.dim_in_pixel();
    let left = MARGIN + Y_LABEL_AREA;
    let right = w.saturating_sub(MARGIN_RIGHT);
    let mut pos = Vec::with_capacity(entries.len());
    let (mut x, mut line) = (left, 0u32);
    for e in entries {
        let (tw, _) = area.estimate_text_size(&e.label, &font).map_err(draw_err)?;
        let ew = 26 + tw + 18;
        if x + ew > right && x > left {
            x = left;
            line += 1;
        }
        pos.push((x, line));
        x += ew;
    }
    let lines = if entries.is_empty() { 0 } else { line + 1 };
    Ok((pos, lines))
}

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[LegendEntry],
    pos: &[(u32, u32)],
) -> Result<(), ReportError> {
    let font = (FONT_FAMILY, LEGEND_FONT).into_font().color(&BLACK);
    for (e, &(x, line)) in entries.iter().zip(pos) {
        let (x, yc) = (x as i32, (line * LEGEND_LINE_H + LEGEND_LINE_H / 2) as i32);
        let c = e.color.rgb();
        let stroke = c.stroke_width(e.width.clamp(1, 3));
        match e.kind {
            SeriesKind::Line => {
                area.draw(&PathElement::new(vec![(x, yc), (x + 22, yc)], stroke))
                    .map_err(draw_err)?;
            }
            SeriesKind::Dashed => {
                for k in 0..3 {
                    let x0 = x + k * 8;
                    area.draw(&PathElement::new(vec![(x0, yc), (x0 + 5, yc)], stroke))
                        .map_err(draw_err)?;
                }
            }
            SeriesKind::Points => {
                area.draw(&Circle::new((x + 11, yc), e.width.max(3), c.filled()))
                    .map_err(draw_err)?;
            }
            SeriesKind::Stem => {
                area.draw(&PathElement::new(
                    vec![(x + 11, yc + 6), (x + 11, yc - 3)],
                    stroke,
                ))
                .map_err(draw_err)?;
                area.draw(&Circle::new((x + 11, yc - 3), 3, c.filled()))
                    .map_err(draw_err)?;
            }
        }
        area.draw(&Text::new(
            e.label.as_str(),
            (x + 28, yc - (LEGEND_FONT as i32) / 2 - 1),
            font.clone(),
        ))
        .map_err(draw_err)?;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
) -> Result<(), ReportError> {
    let scale = if p.log_y { Scale::Log } else { Scale::Lin };
    let (xlo, xhi) = resolve_x(p);
    let (ylo, yhi) = resolve_y(p, scale, (xlo, xhi));

    let mut rest = area.clone();
    if !p.title.is_empty() {
        let (title_area, below) = rest.split_vertically(PANEL_TITLE_H);
        let font = (FONT_FAMILY, TITLE_FONT).into_font().color(&BLACK);
        title_area
            .draw(&Text::new(
                p.title.as_str(),
                ((MARGIN + Y_LABEL_AREA) as i32, 5),
                font,
            ))
            .map_err(draw_err)?;
        rest = below;
    }
    let entries = legend_entries(p);
    let (pos, lines) = layout_legend(&rest, &entries)?;
    if lines > 0 {
        let (legend_area, below) = rest.split_vertically(lines * LEGEND_LINE_H + 4);
        draw_legend(&legend_area, &entries, &pos)?;
        rest = below;
    }

    let (w, _) = rest.dim_in_pixel();
    let mut builder = ChartBuilder::on(&rest);
    builder
        .margin_left(MARGIN)
        .margin_right(MARGIN_RIGHT)
        .margin_top(6)
        .margin_bottom(6)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA);
    let plot_w = w.saturating_sub(MARGIN + MARGIN_RIGHT + Y_LABEL_AREA);
    let labels = |n: usize| {
        let keys = RangedCoordf64::from(xlo..xhi).key_points(n);
        let f = tick_formatter(&keys);
        keys.iter().map(|k| (*k, f(k))).collect::<Vec<_>>()
    };
    let wanted = p.x_ticks.unwrap_or((plot_w / 70).clamp(4, 12) as usize);
    let x_ticks = super::pixels::fitting_ticks(wanted, plot_w, (xlo, xhi), &labels);
    let x_keys = RangedCoordf64::from(xlo..xhi).key_points(x_ticks);
    let x_fmt = tick_formatter(&x_keys);
    let bx = (xlo, xhi, ylo, yhi);

    match scale {
        Scale::Lin => {
            let mut chart = builder
                .build_cartesian_2d(xlo..xhi, ylo..yhi)
                .map_err(draw_err)?;
            let (_, ph) = chart.plotting_area().dim_in_pixel();
            let y_ticks = p.y_ticks.unwrap_or((ph / 30).clamp(4, 10) as usize);
            let y_keys = RangedCoordf64::from(ylo..yhi).key_points(y_ticks);
            let y_fmt = tick_formatter(&y_keys);
            configure_mesh(&mut chart, p, x_ticks, y_ticks, &x_fmt, &y_fmt)?;
            draw_content(&mut chart, p, scale, bx)
        }
        Scale::Log => {
            let mut chart = builder
                .build_cartesian_2d(xlo..xhi, (10f64.powf(ylo)..10f64.powf(yhi)).log_scale())
                .map_err(draw_err)?;
            let (_, ph) = chart.plotting_area().dim_in_pixel();
            let y_ticks = p.y_ticks.unwrap_or((ph / 30).clamp(4, 10) as usize);
            configure_mesh(&mut chart, p, x_ticks, y_ticks, &x_fmt, &log_tick_label)?;
            draw_content(&mut chart, p, scale, bx)
        }
    }
}

fn configure_mesh<DB, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, Y>>,
    p: &Panel,
    x_ticks: usize,
    y_ticks: usize,
    x_fmt: &dyn Fn(&f64) -> String,
    y_fmt: &dyn Fn(&f64) -> String,
) -> Result<(), ReportError>
where
    DB: DrawingBackend,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_labels(x_ticks)
        .y_labels(y_ticks)
        .x_label_formatter(x_fmt)
        .y_label_formatter(y_fmt)
        .label_style((FONT_FAMILY, TICK_FONT))
        .axis_desc_style((FONT_FAMILY, DESC_FONT))
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(242, 242, 242))
        .max_light_lines(4)
        .axis_style(RGBColor(80, 80, 80))
        .draw()
        .map_err(draw_err)
}

fn draw_content<DB, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, Y>>,
    p: &Panel,
    scale: Scale,
    bx: (f64, f64, f64, f64),
) -> Result<(), ReportError>
where
    DB: DrawingBackend,
    Y: Ranged<ValueType = f64>,
{
    let (x0, x1, y0, y1) = bx;
    let dim = chart.plotting_area().dim_in_pixel();
    let back = |pts: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
        pts.into_iter().map(|(x, y)| (x, scale.inv(y))).collect()
    };
    let dashed = |pts: Vec<(f64, f64)>, style: ShapeStyle| DashedLineSeries::new(pts, 7, 5, style);

    for l in &p.hlines {
        let v = scale.fwd(l.value);
        if v.is_finite() && v >= y0 && v <= y1 {
            let pts = back(vec![(x0, v), (x1, v)]);
            let style = l.color.rgb().stroke_width(1);
            if l.dashed {
                chart.draw_series(dashed(pts, style)).map_err(draw_err)?;
            } else {
                chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(draw_err)?;
            }
        }
    }
    for l in &p.vlines {
        if l.value.is_finite() && l.value >= x0 && l.value <= x1 {
            let pts = back(vec![(l.value, y0), (l.value, y1)]);
            let style = l.color.rgb().stroke_width(1);
            if l.dashed {
                chart.draw_series(dashed(pts, style)).map_err(draw_err)?;
            } else {
                chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(draw_err)?;
            }
        }
    }

    for s in &p.series {
        let color = s.color.rgb();
        let pts: Vec<(f64, f64)> =
            s.xs.iter()
                .zip(&s.ys)
                .map(|(x, y)| (*x, scale.fwd(*y)))
                .collect();
        match s.kind {
            SeriesKind::Line | SeriesKind::Dashed => {
                let style = color.stroke_width(s.width);
                for piece in clip_polyline(&pts, bx) {
                    let piece = decimate_columns(piece, x0, x1, dim.0);
                    let piece = back(super::pixels::simplify(piece, bx, dim, 0.25));
                    if s.kind == SeriesKind::Line {
                        chart
                            .draw_series(LineSeries::new(piece, style))
                            .map_err(draw_err)?;
                    } else {
                        chart.draw_series(dashed(piece, style)).map_err(draw_err)?;
                    }
                }
            }
            SeriesKind::Points => {
                let cell = s.width.max(1) as f64;
                let kept = back(dedup_markers(pts.into_iter(), bx, dim, cell));
                let r = s.width;
                chart
                    .draw_series(kept.into_iter().map(|c| Circle::new(c, r, color.filled())))
                    .map_err(draw_err)?;
            }
            SeriesKind::Stem => {
                let base = match scale {
                    Scale::Lin => 0.0f64.clamp(y0, y1),
                    Scale::Log => y0,
                };
                let style = color.stroke_width(s.width);
                for (x, y) in pts {
                    if !(x.is_finite() && y.is_finite() && x >= x0 && x <= x1) {
                        continue;
                    }
                    let tip = y.clamp(y0, y1);
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            back(vec![(x, base), (x, tip)]),
                            style,
                        )))
                        .map_err(draw_err)?;
                    if tip == y {
                        chart
                            .draw_series(std::iter::once(Circle::new(
                                (x, scale.inv(y)),
                                s.width + 1,
                                color.filled(),
                            )))
                            .map_err(draw_err)?;
                    }
                }
            }
        }
    }
    Ok(())
}

pub(super) fn draw_set<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    set: &FigureSet,
) -> Result<(), ReportError> {
    root.fill(&WHITE).map_err(draw_err)?;
    let mut area = root.clone();
    if let Some(title) = &set.title {
        let (top, below) = root.split_vertically(FIG_TITLE_H);
        let style = (FONT_FAMILY, 19)
            .into_font()
            .color(&BLACK)
            .pos(text_anchor::Pos::new(
                text_anchor::HPos::Center,
                text_anchor::VPos::Center,
            ));
        top.draw(&Text::new(
            title.as_str(),
            ((set.width / 2) as i32, (FIG_TITLE_H / 2) as i32),
            style,
        ))
        .map_err(draw_err)?;
        area = below;
    }
    let rows = area.split_evenly((set.rows.len(), 1));
    for (row_area, row) in rows.iter().zip(&set.rows) {
        let cells = row_area.split_evenly((1, row.len()));
        for (cell, panel) in cells.iter().zip(row) {
            draw_panel(cell, panel)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_keeps_inside_segments_and_cuts_at_the_box() {
        let bx = (0.0, 1.0, 0.0, 1.0);
        // Entirely inside: returned unchanged.
        assert_eq!(
            clip_segment((0.2, 0.2), (0.8, 0.5), bx),
            Some(((0.2, 0.2), (0.8, 0.5)))
        );
        // Crosses the right edge at y = 0.5.
        let (a, b) = clip_segment((0.5, 0.5), (1.5, 0.5), bx).unwrap();
        assert_eq!(a, (0.5, 0.5));
        assert!((b.0 - 1.0).abs() < 1e-15 && (b.1 - 0.5).abs() < 1e-15);
        // Entirely outside.
        assert_eq!(clip_segment((2.0, 0.0), (3.0, 1.0), bx), None);
        // A NaN splits a polyline into two pieces.
        let pts = [
            (0.1, 0.1),
            (0.2, 0.2),
            (0.3, f64::NAN),
            (0.4, 0.4),
            (0.5, 0.5),
        ];
        assert_eq!(clip_polyline(&pts, bx).len(), 2);
    }

    #[test]
    fn decimation_keeps_each_columns_extremes() {
        // 10 000 points of a fast oscillation over 100 columns.
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|i| {
                let x = i as f64 / 10_000.0;
                (x, (x * 2000.0).sin())
            })
            .collect();
        let kept = decimate_columns(pts.clone(), 0.0, 1.0, 100);
        assert!(kept.len() <= 4 * 101);
        for c in 0..100 {
            let in_col = |p: &&(f64, f64)| ((p.0 * 100.0).floor() as i64) == c;
            let max_all = pts
                .iter()
                .filter(in_col)
                .map(|p| p.1)
                .fold(f64::MIN, f64::max);
            let max_kept = kept
                .iter()
                .filter(in_col)
                .map(|p| p.1)
                .fold(f64::MIN, f64::max);
            let min_all = pts
                .iter()
                .filter(in_col)
                .map(|p| p.1)
                .fold(f64::MAX, f64::min);
            let min_kept = kept
                .iter()
                .filter(in_col)
                .map(|p| p.1)
                .fold(f64::MAX, f64::min);
            assert_eq!(max_all, max_kept);
            assert_eq!(min_all, min_kept);
        }
        assert_eq!(kept.first(), pts.first());
        assert_eq!(kept.last(), pts.last());
    }

    #[test]
    fn tick_labels_print_each_key_point_exactly() {
        let f = tick_formatter(&[0.0, 0.25, 0.5, 0.75]);
        assert_eq!(f(&0.25), "0.25");
        assert_eq!(f(&0.5), "0.50");
        let f = tick_formatter(&[-0.2, 0.0, 0.2]);
        assert_eq!(f(&-1e-18), "0.0");
        let f = tick_formatter(&[0.0, 2e-5, 4e-5]);
        assert_eq!(f(&2e-5), "2e-5");
        assert_eq!(log_tick_label(&0.001), "1e-3");
        assert_eq!(log_tick_label(&20.0), "20");
        assert_eq!(log_tick_label(&0.05), "0.05");
    }
}
