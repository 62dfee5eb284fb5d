//! The one font every figure of the project draws with (plotters' `ab_glyph` backend
//! needs a TrueType file; Debian's fonts-dejavu-core is what `scripts/setup.sh`
//! installs).

use plotters::style::FontStyle;
use std::path::Path;
use std::sync::OnceLock;

/// Font files tried in order (Debian's fonts-dejavu-core first).
const FONTS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// Registers the font as plotters' "sans-serif", once per process.
pub fn load_font() -> Result<(), String> {
    static LOADED: OnceLock<Result<(), String>> = OnceLock::new();
    LOADED
        .get_or_init(|| {
            let path = FONTS.iter().find(|p| Path::new(p).exists()).ok_or_else(|| {
                format!("no font for the figure (install fonts-dejavu-core; looked for {})", FONTS.join(", "))
            })?;
            let bytes = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
            plotters::style::register_font("sans-serif", FontStyle::Normal, Box::leak(bytes.into_boxed_slice()))
                .map_err(|_| format!("{path}: not a usable font"))
        })
        .clone()
}
