//! The plots' one font, compiled in (`src/fonts/`): plotters' `ab_glyph` backend draws
//! and measures text with it, so neither the build nor the binaries need the system's
//! font libraries (fontconfig and FreeType were 7 of the binary's 10 shared libraries,
//! each loaded at every start).

use std::sync::Once;

static FONT: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");

/// Registers the font as "sans-serif" (once per process); every plot calls it first.
pub fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a font file compiled in: it parses (a test draws with it).
        let _ =
            plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, FONT);
    });
}
