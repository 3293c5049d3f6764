//! Report building blocks: figures (SVG + PNG), a self-contained HTML page
//! builder, Markdown tables, and the number formatting every report shares.
//!
//! The report layer only presents numbers computed elsewhere; it never fits
//! or recomputes anything (data flows one way into it).
//!
//! - [`plot`]: declarative figures ([`plot::FigureSet`] of [`plot::Panel`]s),
//!   rendered to an SVG string or a PNG file with a bundled font ([`font`]).
//! - [`figures`]: ready-made panels for the plot kinds the reports use.
//! - [`html`]: [`html::HtmlDoc`], escaping all text by default.
//! - [`markdown`]: [`markdown::markdown_table`] and [`markdown::MdDoc`].
//! - [`format`]: value ± uncertainty, intervals, significant digits.
//! - [`table`]: the [`table::Table`] shared by the HTML and Markdown builders.

pub mod decay_views;
pub mod figures;
pub mod fit_text;
pub mod font;
/// The number style, kept where every layer can use it.
pub use crate::numfmt as format;
pub mod html;
pub mod investigation;
pub mod markdown;
pub mod plot;
pub mod profiles;
pub mod resonance;
pub mod table;
pub mod views;

pub use figures::*;
pub use format::{fmt_ci, fmt_p_value, fmt_sci, fmt_sig, fmt_value_unc};
pub use html::{escape_html, Callout, HtmlDoc};
pub use markdown::{escape_markdown, markdown_table, MdDoc};
pub use plot::{
    render_png, render_png_bytes, render_rgb, render_svg, save_both, FigureSet, Legend, Panel,
    RefLine, Rgb, SavedFigure, Series, SeriesKind, OKABE_ITO,
};
pub use table::{Align, Table};

use std::path::PathBuf;

/// Why a report artefact could not be produced.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A series has different numbers of x and y values.
    #[error("series '{series}' has {xs} x values but {ys} y values")]
    LengthMismatch {
        /// Series name.
        series: String,
        /// Number of x values.
        xs: usize,
        /// Number of y values.
        ys: usize,
    },
    /// The figure has no panels, or a row without panels.
    #[error("figure has no panels to draw (or an empty row)")]
    EmptyFigure,
    /// The requested image size is too small to lay out a panel.
    #[error(
        "figure size {width}x{height} px is too small (need at least {min_w}x{min_h} px per panel)"
    )]
    TooSmall {
        /// Image width, pixels.
        width: u32,
        /// Image height, pixels.
        height: u32,
        /// Minimum panel width, pixels.
        min_w: u32,
        /// Minimum panel height, pixels.
        min_h: u32,
    },
    /// An axis range is not finite or has lo >= hi (or lo <= 0 on a log axis).
    #[error("panel '{panel}': invalid {axis} range [{lo}, {hi}]")]
    InvalidRange {
        /// Panel title.
        panel: String,
        /// "x" or "y".
        axis: &'static str,
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// The bundled font could not be parsed (should never happen).
    #[error("the bundled font could not be registered with the plotting library")]
    Font,
    /// The plotting backend failed.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    PngEncode(String),
    /// A file stem for [`plot::save_both`] contains a path separator or is empty.
    #[error("'{0}' is not a plain file name stem (no '/', '\\\\', '..' or empty)")]
    BadStem(String),
    /// SVG handed to [`html::HtmlDoc::figure_trusted_svg`] does not look like our own output.
    #[error("refusing to embed SVG that does not start with <svg or contains <script")]
    UntrustedSvg,
    /// Writing an output file failed.
    #[error(transparent)]
    Output(#[from] crate::io::OutputError),
    /// Reading a file failed.
    #[error("cannot read {path}: {source}")]
    Read {
        /// File being read.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
}
