//! # toast-figures: how every figure of toast-rt is drawn
//!
//! The offline lab's figures of the paper and the simulator's latency figure share one
//! font, one canvas and one legend style. Kept out of the real-time crates: a process in
//! the loop never links plotters for them.
#![forbid(unsafe_code)]

mod font;

pub use font::load_font;

use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;
use std::path::Path;

/// A PNG drawing area.
pub type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// One colour per series, in order (loss order of the paper's legends).
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(214, 39, 40),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
];

/// Neutral colour for context (obstacles' outlines, reference lines).
pub const GREY: RGBColor = RGBColor(128, 128, 128);

/// An error of drawing into `path`, as one line naming the file.
pub fn err(path: &Path) -> impl Fn(&dyn std::fmt::Display) -> String + '_ {
    move |e| format!("{}: {e}", path.display())
}

/// A white PNG canvas of `size` pixels at `path`, with the font loaded.
pub fn canvas(path: &Path, size: (u32, u32)) -> Result<Area<'_>, String> {
    load_font()?;
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path)(&e))?;
    Ok(root)
}

/// A legend key: a short line drawn in `style`.
pub fn line_key(style: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style)
}

/// Every figure's legend: framed, on a translucent white box, at `position`.
pub fn legend_box<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
    path: &Path,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|x| err(path)(&x))
}

/// `[lo, hi]` of `values` with 5% margin (a unit span if empty or flat).
pub fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 };
    (lo - pad, hi + pad)
}

#[cfg(test)]
mod tests {
    use super::span;

    #[test]
    fn spans_pad_and_survive_empty_input() {
        assert_eq!(span([1.0, 3.0].into_iter()), (0.9, 3.1));
        assert_eq!(span(std::iter::empty()), (0.0, 1.0));
        assert_eq!(span([2.0, f64::NAN].into_iter()), (1.5, 2.5));
    }
}
