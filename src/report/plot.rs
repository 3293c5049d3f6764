//! Declarative figures rendered with plotters to SVG (for inline HTML and
//! `.svg` files) and PNG.
//!
//! A [`FigureSet`] is one image: an optional title and rows of [`Panel`]s
//! (rows may hold different numbers of panels, e.g. one full-width time
//! series above two zooms). A panel has labelled axes (put the unit in the
//! label, e.g. `"time t [s]"`), [`Series`] (line, dashed, points, stems),
//! horizontal/vertical reference lines, optional fixed ranges and a log y axis.
//!
//! Legends are drawn in a strip between the panel title and the plot, so they
//! never cover data. Colours default to the Okabe–Ito palette (colour-blind safe).
//! Text uses the bundled font ([`super::font`]), so PNGs render identically on
//! machines without system fonts.

use super::font::{ensure_font, FONT_FAMILY};
use super::ReportError;
use crate::io::{write_output, WriteOutcome};
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor;
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// An sRGB colour (0–255 per channel).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// Okabe–Ito black.
    pub const BLACK: Rgb = Rgb(0x00, 0x00, 0x00);
    /// Okabe–Ito orange.
    pub const ORANGE: Rgb = Rgb(0xE6, 0x9F, 0x00);
    /// Okabe–Ito sky blue.
    pub const SKY_BLUE: Rgb = Rgb(0x56, 0xB4, 0xE9);
    /// Okabe–Ito bluish green.
    pub const BLUISH_GREEN: Rgb = Rgb(0x00, 0x9E, 0x73);
    /// Okabe–Ito yellow (poor contrast on white: avoid for thin lines).
    pub const YELLOW: Rgb = Rgb(0xF0, 0xE4, 0x42);
    /// Okabe–Ito blue.
    pub const BLUE: Rgb = Rgb(0x00, 0x72, 0xB2);
    /// Okabe–Ito vermillion.
    pub const VERMILLION: Rgb = Rgb(0xD5, 0x5E, 0x00);
    /// Okabe–Ito reddish purple.
    pub const REDDISH_PURPLE: Rgb = Rgb(0xCC, 0x79, 0xA7);
    /// Neutral grey for reference lines and bounds.
    pub const GREY: Rgb = Rgb(0x77, 0x77, 0x77);
    /// Convention: measured data.
    pub const MEASURED: Rgb = Rgb::BLACK;
    /// Convention: model prediction.
    pub const PREDICTED: Rgb = Rgb::VERMILLION;
    /// Convention: fitted lines and residuals.
    pub const FIT: Rgb = Rgb::BLUE;

    /// `#rrggbb`, for CSS.
    pub fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }

    fn rgb(self) -> RGBColor {
        RGBColor(self.0, self.1, self.2)
    }
}

/// The Okabe–Ito palette in the order [`palette`] hands it out (yellow last:
/// weakest on white).
pub const OKABE_ITO: [Rgb; 8] = [
    Rgb::BLUE,
    Rgb::VERMILLION,
    Rgb::BLUISH_GREEN,
    Rgb::ORANGE,
    Rgb::REDDISH_PURPLE,
    Rgb::SKY_BLUE,
    Rgb::BLACK,
    Rgb::YELLOW,
];

/// The `i`-th palette colour (cycling).
pub fn palette(i: usize) -> Rgb {
    OKABE_ITO[i % OKABE_ITO.len()]
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub enum SeriesKind {
    /// Connected line; non-finite values break it into pieces.
    Line,
    /// Dashed connected line.
    Dashed,
    /// Filled circular markers.
    Points,
    /// Vertical stems from y = 0 (autocorrelation, spectra of lags).
    Stem,
}

/// One data series of a panel.
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct Series {
    /// Legend text; empty hides it from the legend.
    pub name: String,
    /// Drawing style.
    pub kind: SeriesKind,
    /// x values, in the x axis unit.
    pub xs: Vec<f64>,
    /// y values, in the y axis unit (same length as `xs`).
    pub ys: Vec<f64>,
    /// Colour.
    pub color: Rgb,
    /// Line/stem width or marker radius, pixels.
    pub width: u32,
}

impl Series {
    fn new(
        name: &str,
        kind: SeriesKind,
        xs: impl Into<Vec<f64>>,
        ys: impl Into<Vec<f64>>,
        color: Rgb,
        width: u32,
    ) -> Self {
        Self {
            name: name.to_string(),
            kind,
            xs: xs.into(),
            ys: ys.into(),
            color,
            width,
        }
    }
    /// A 2 px line.
    pub fn line(name: &str, xs: impl Into<Vec<f64>>, ys: impl Into<Vec<f64>>, color: Rgb) -> Self {
        Self::new(name, SeriesKind::Line, xs, ys, color, 2)
    }
    /// A 2 px dashed line.
    pub fn dashed(
        name: &str,
        xs: impl Into<Vec<f64>>,
        ys: impl Into<Vec<f64>>,
        color: Rgb,
    ) -> Self {
        Self::new(name, SeriesKind::Dashed, xs, ys, color, 2)
    }
    /// Markers of radius 2 px.
    pub fn points(
        name: &str,
        xs: impl Into<Vec<f64>>,
        ys: impl Into<Vec<f64>>,
        color: Rgb,
    ) -> Self {
        Self::new(name, SeriesKind::Points, xs, ys, color, 2)
    }
    /// 2 px stems from zero with a dot on top.
    pub fn stem(name: &str, xs: impl Into<Vec<f64>>, ys: impl Into<Vec<f64>>, color: Rgb) -> Self {
        Self::new(name, SeriesKind::Stem, xs, ys, color, 2)
    }
    /// Builder: set the width (line px or marker radius px, at least 1).
    pub fn with_width(mut self, width: u32) -> Self {
        self.width = width.max(1);
        self
    }
}

/// A horizontal (in [`Panel::hlines`]) or vertical (in [`Panel::vlines`])
/// reference line across the whole plot.
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct RefLine {
    /// Position, in the axis unit.
    pub value: f64,
    /// Legend text; empty hides it (use it once for a ± pair).
    pub label: String,
    /// Colour.
    pub color: Rgb,
    /// Dashed (bounds) or solid (zero line).
    pub dashed: bool,
}

impl RefLine {
    /// A dashed grey line with a legend label (bounds, expected values).
    pub fn bound(value: f64, label: &str) -> Self {
        Self {
            value,
            label: label.to_string(),
            color: Rgb::GREY,
            dashed: true,
        }
    }
    /// A thin solid grey line without legend entry (e.g. y = 0).
    pub fn zero() -> Self {
        Self {
            value: 0.0,
            label: String::new(),
            color: Rgb::GREY,
            dashed: false,
        }
    }
}

/// Where a panel's legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub enum Legend {
    /// A strip between the panel title and the plot (never covers data).
    Above,
    /// No legend.
    Hidden,
}

/// One plot: axes, series, reference lines.
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct Panel {
    /// Title above the plot (may be empty).
    pub title: String,
    /// x axis label with unit, e.g. `"time t [s]"`.
    pub x_label: String,
    /// y axis label with unit, e.g. `"stretch r [m]"`.
    pub y_label: String,
    /// Series, drawn in order (later on top).
    pub series: Vec<Series>,
    /// Horizontal reference lines (drawn below the series).
    pub hlines: Vec<RefLine>,
    /// Vertical reference lines (drawn below the series).
    pub vlines: Vec<RefLine>,
    /// Fixed x range `(lo, hi)`; `None` fits the data. Data outside is clipped.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range `(lo, hi)`; `None` fits the data visible in the x range
    /// plus the horizontal reference lines. Data outside is clipped.
    pub y_range: Option<(f64, f64)>,
    /// Logarithmic y axis (non-positive values are not drawn).
    pub log_y: bool,
    /// Legend placement.
    pub legend: Legend,
    /// Maximum number of labelled x ticks; `None` picks by width (~1 per 70 px).
    pub x_ticks: Option<usize>,
    /// Maximum number of labelled y ticks; `None` picks by height (~1 per 30 px).
    pub y_ticks: Option<usize>,
}

impl Panel {
    /// An empty panel with a title and axis labels (units in the labels).
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Self {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            series: Vec::new(),
            hlines: Vec::new(),
            vlines: Vec::new(),
            x_range: None,
            y_range: None,
            log_y: false,
            legend: Legend::Above,
            x_ticks: None,
            y_ticks: None,
        }
    }
    /// Builder: add a series.
    pub fn with(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }
    /// Builder: add a horizontal reference line.
    pub fn with_hline(mut self, line: RefLine) -> Self {
        self.hlines.push(line);
        self
    }
    /// Builder: add a vertical reference line.
    pub fn with_vline(mut self, line: RefLine) -> Self {
        self.vlines.push(line);
        self
    }
    /// Builder: fix the x range.
    pub fn with_x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }
    /// Builder: fix the y range.
    pub fn with_y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }
    /// Builder: logarithmic y axis.
    pub fn with_log_y(mut self) -> Self {
        self.log_y = true;
        self
    }
    /// Builder: legend placement.
    pub fn with_legend(mut self, legend: Legend) -> Self {
        self.legend = legend;
        self
    }
    /// A copy restricted to x in `[lo, hi]` with `suffix` appended to the
    /// title (e.g. `" (first 5 s)"`); the y range refits to the visible data.
    pub fn zoomed(&self, lo: f64, hi: f64, suffix: &str) -> Self {
        let mut p = self.clone();
        p.title.push_str(suffix);
        p.x_range = Some((lo, hi));
        p.y_range = None;
        p
    }
    /// Smallest and largest finite x over all series, if any.
    pub fn data_x_extent(&self) -> Option<(f64, f64)> {
        extent(self.series.iter().flat_map(|s| s.xs.iter().copied()))
    }
}

/// One image made of rows of panels.
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct FigureSet {
    /// Title across the top (may be absent).
    pub title: Option<String>,
    /// Rows of panels, top to bottom; each row is split evenly across its panels.
    pub rows: Vec<Vec<Panel>>,
    /// Image width, pixels.
    pub width: u32,
    /// Height of every row, pixels.
    pub row_height: u32,
}

/// Default image width, pixels.
pub const DEFAULT_WIDTH: u32 = 1000;
/// Default row height, pixels.
pub const DEFAULT_ROW_HEIGHT: u32 = 340;
/// Smallest panel that still lays out (axis labels, ticks, legend), pixels.
pub const MIN_PANEL_W: u32 = 260;
/// See [`MIN_PANEL_W`].
pub const MIN_PANEL_H: u32 = 200;

const FIG_TITLE_H: u32 = 36;
const PANEL_TITLE_H: u32 = 24;
const LEGEND_LINE_H: u32 = 19;
const X_LABEL_AREA: u32 = 46;
const Y_LABEL_AREA: u32 = 84;
const MARGIN: u32 = 10;
const MARGIN_RIGHT: u32 = 22;
const TICK_FONT: u32 = 13;
const DESC_FONT: u32 = 14;
const TITLE_FONT: u32 = 16;
const LEGEND_FONT: u32 = 13;

impl FigureSet {
    /// An empty figure of default size.
    pub fn new(title: Option<&str>) -> Self {
        Self {
            title: title.map(str::to_string),
            rows: Vec::new(),
            width: DEFAULT_WIDTH,
            row_height: DEFAULT_ROW_HEIGHT,
        }
    }
    /// One panel.
    pub fn single(panel: Panel) -> Self {
        Self::new(None).with_row(vec![panel])
    }
    /// Panels stacked vertically, one per row.
    pub fn stacked(title: Option<&str>, panels: Vec<Panel>) -> Self {
        let mut f = Self::new(title);
        f.rows = panels.into_iter().map(|p| vec![p]).collect();
        f
    }
    /// Builder: append a row of panels.
    pub fn with_row(mut self, panels: Vec<Panel>) -> Self {
        self.rows.push(panels);
        self
    }
    /// Builder: set the width and row height, pixels.
    pub fn with_size(mut self, width: u32, row_height: u32) -> Self {
        self.width = width;
        self.row_height = row_height;
        self
    }
    /// Image size `(width, height)` in pixels.
    pub fn size(&self) -> (u32, u32) {
        let title = if self.title.is_some() { FIG_TITLE_H } else { 0 };
        (self.width, title + self.row_height * self.rows.len() as u32)
    }
}

fn extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

fn draw_err<E: std::fmt::Debug>(e: E) -> ReportError {
    ReportError::Draw(format!("{e:?}"))
}

fn validate(set: &FigureSet) -> Result<(), ReportError> {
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
    let x_ticks = p.x_ticks.unwrap_or((plot_w / 70).clamp(4, 12) as usize);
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
                    let piece = back(decimate_columns(piece, x0, x1, dim.0));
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

fn draw_set<DB: DrawingBackend>(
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

/// Render to an SVG document (a string starting with `<svg`, with a
/// `viewBox`, so it scales when embedded inline in HTML).
pub fn render_svg(set: &FigureSet) -> Result<String, ReportError> {
    ensure_font()?;
    validate(set)?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, set.size()).into_drawing_area();
        draw_set(&root, set)?;
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}

/// Render to raw 8-bit RGB pixels, row-major: `(width, height, pixels)` with
/// `pixels.len() == 3 * width * height`.
pub fn render_rgb(set: &FigureSet) -> Result<(u32, u32, Vec<u8>), ReportError> {
    ensure_font()?;
    validate(set)?;
    let (w, h) = set.size();
    let mut buf = vec![255u8; 3 * w as usize * h as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw_set(&root, set)?;
        root.present().map_err(draw_err)?;
    }
    Ok((w, h, buf))
}

/// Render to PNG file bytes (8-bit RGB).
pub fn render_png_bytes(set: &FigureSet) -> Result<Vec<u8>, ReportError> {
    let (w, h, pixels) = render_rgb(set)?;
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc
            .write_header()
            .map_err(|e| ReportError::PngEncode(e.to_string()))?;
        writer
            .write_image_data(&pixels)
            .map_err(|e| ReportError::PngEncode(e.to_string()))?;
    }
    Ok(out)
}

/// Render a PNG and write it with [`crate::io::write_output`] (atomic; an
/// existing different file is only replaced when `force`).
pub fn render_png(set: &FigureSet, path: &Path, force: bool) -> Result<WriteOutcome, ReportError> {
    let bytes = render_png_bytes(set)?;
    Ok(write_output(path, &bytes, force)?)
}

/// What [`save_both`] wrote.
#[derive(Debug, Clone)]
pub struct SavedFigure {
    /// The SVG text (also in the file), for inline embedding.
    pub svg: String,
    /// Path of `<stem>.svg`.
    pub svg_path: PathBuf,
    /// Path of `<stem>.png`.
    pub png_path: PathBuf,
    /// What happened to the SVG file.
    pub svg_outcome: WriteOutcome,
    /// What happened to the PNG file.
    pub png_outcome: WriteOutcome,
}

/// Render `set` as `dir/<stem>.svg` and `dir/<stem>.png` (both via
/// [`crate::io::write_output`]; nothing is overwritten with different content
/// unless `force`). `stem` must be a plain file name without separators.
pub fn save_both(
    set: &FigureSet,
    dir: &Path,
    stem: &str,
    force: bool,
) -> Result<SavedFigure, ReportError> {
    if stem.is_empty() || stem.contains(['/', '\\']) || stem.contains("..") {
        return Err(ReportError::BadStem(stem.to_string()));
    }
    let svg = render_svg(set)?;
    let png = render_png_bytes(set)?;
    let svg_path = dir.join(format!("{stem}.svg"));
    let png_path = dir.join(format!("{stem}.png"));
    let svg_outcome = write_output(&svg_path, svg.as_bytes(), force)?;
    let png_outcome = write_output(&png_path, &png, force)?;
    Ok(SavedFigure {
        svg,
        svg_path,
        png_path,
        svg_outcome,
        png_outcome,
    })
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
