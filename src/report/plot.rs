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

use super::font::ensure_font;
use super::ReportError;
use crate::io::{write_output, WriteOutcome};
use plotters::prelude::*;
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

mod draw;
mod pixels;
use draw::{draw_err, draw_set, extent, validate};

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
