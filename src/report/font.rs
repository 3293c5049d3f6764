//! The bundled font: DejaVu Sans (Bitstream Vera licence, see
//! `assets/fonts/LICENSE-DejaVu.txt`), compiled into the library so that PNG
//! figures render text on a machine with no system fonts at all.
//!
//! plotters is built with its `ab_glyph` feature and without `ttf`, so it has
//! no code path that looks up system fonts (no font-kit, no fontconfig): the
//! only fonts it can use are the ones registered here.

use super::ReportError;
use plotters::style::FontStyle;
use std::sync::OnceLock;

/// The font family name figures ask for; it is mapped to the bundled font.
pub const FONT_FAMILY: &str = "sans-serif";

/// The bytes of DejaVuSans.ttf (version 2.37, unmodified).
pub static DEJAVU_SANS_TTF: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/fonts/DejaVuSans.ttf"
));

/// Licence text of the bundled font, for reports that ship it.
pub static DEJAVU_LICENSE: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/fonts/LICENSE-DejaVu.txt"
));

static REGISTERED: OnceLock<bool> = OnceLock::new();

/// Register the bundled font with plotters under [`FONT_FAMILY`] (once per
/// process; later calls are free). Every render function calls this itself.
pub fn ensure_font() -> Result<(), ReportError> {
    let ok = *REGISTERED.get_or_init(|| {
        // Bold/italic requests fall back to the Normal face (plotters' rule).
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, DEJAVU_SANS_TTF).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(ReportError::Font)
    }
}
