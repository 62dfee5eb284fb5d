//! The latency figure of a run: every stage's latency by percentile, one line each,
//! both axes logarithmic (the usual way to read tails: 90%, 99%, 99.9% ...).

use plotters::prelude::*;
use std::path::Path;
use toast_shared::latency::Summary;

/// `-log10(1 - p)`: 1 at 90%, 2 at 99%, 3 at 99.9%.
fn nines(percent: f64) -> f64 {
    -(1.0 - percent / 100.0).max(1e-6).log10()
}

/// Draws the percentile curves of every stage of `summaries` into a PNG at `path`.
pub fn latency_figure(summaries: &[Summary], title: &str, path: &Path) -> Result<(), String> {
    let e = toast_figures::err(path);
    let root = toast_figures::canvas(path, (1100, 700))?;
    let values = summaries.iter().flat_map(|s| s.stages.iter().flat_map(|st| st.curve.iter().map(|c| c.1)));
    let (lo, hi) = values.filter(|v| *v > 0.0).fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo.is_finite() { (lo / 2.0, hi * 2.0) } else { (1.0, 10.0) };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0f64..4.2, (lo..hi).log_scale())
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc("percentile")
        .y_desc("latency (us)")
        .x_label_formatter(&|x| {
            let p = format!("{:.4}", 100.0 * (1.0 - 10f64.powf(-x)));
            format!("{}%", p.trim_end_matches('0').trim_end_matches('.'))
        })
        .x_labels(6)
        .draw()
        .map_err(|x| e(&x))?;
    let mut k = 0;
    for s in summaries {
        for st in &s.stages {
            if st.count == 0 {
                continue;
            }
            let colour = Palette99::pick(k).to_rgba();
            k += 1;
            let points: Vec<(f64, f64)> =
                st.curve.iter().filter(|c| c.0 < 100.0 && c.1 > 0.0).map(|&(p, v)| (nines(p), v)).collect();
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .map_err(|x| e(&x))?
                .label(format!("{}: {}", s.process, st.stage))
                .legend(toast_figures::line_key(colour.stroke_width(2)));
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))
}
