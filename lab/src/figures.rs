//! The paper's figures as PNG (plotters), for any problem: trajectories in the problem's
//! plane (Figs. 5 and 8), cost difference against constraint satisfaction (Figs. 6, 9,
//! 12), solve-time distributions (Figs. 7, 10, 13) and loss sensitivity (Fig. 3).

use crate::eval::report::Example;
use plotters::prelude::*;
use std::path::Path;
use toast_figures::{GREY, PALETTE, canvas, err, legend_box, line_key, span};
use toast_planner::{Layout, PlanView};

/// The most examples [`trajectories`] draws (the first ones).
pub const MAX_PANELS: usize = 12;

/// Paper Figs. 5 and 8, for any problem with a [`PlanView`]: one panel per example, in
/// the problem's plane, with the instance's keep-out regions (red), the cold start (grey
/// dashed), each model's prediction (dashed) and what IPOPT converged to from it (solid,
/// or the dataset's optimum without a solve). `series[m][k]` is model `m`'s example `k`,
/// `views[k]` the plane of example `k`.
pub fn trajectories(
    series: &[(String, Vec<Example>)],
    views: &[PlanView],
    layout: &Layout,
    title: &str,
    path: &Path,
) -> Result<(), String> {
    let e = err(path);
    // The examples come from evaluation files: at most MAX_PANELS of them, so that the
    // canvas's width (520 px a panel, a u32) stays a picture's.
    let n = series.iter().map(|s| s.1.len()).min().unwrap_or(0).min(views.len()).clamp(1, MAX_PANELS);
    let root = canvas(path, (520 * n as u32, 540))?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(|x| e(&x))?;
    for (k, panel) in root.split_evenly((1, n)).iter().enumerate() {
        let (Some(first), Some(view)) = (series.first().and_then(|s| s.1.get(k)), views.get(k)) else { break };
        let line = |w: &[f64]| -> Vec<(f64, f64)> {
            (0..layout.nodes)
                .filter_map(|t| w.get(layout.states(t)))
                .map(|z| {
                    let [x, y] = (view.point)(z);
                    (x, y)
                })
                .collect()
        };
        let cold = line(&first.cold);
        let mut lines = vec![cold.clone()];
        for (_, exs) in series {
            lines.push(line(&exs[k].predicted));
            lines.push(line(exs[k].converged.as_ref().unwrap_or(&exs[k].optimum)));
        }
        let extent = view.regions.iter().flat_map(|r| {
            [
                (r.center[0] - r.semi_axes[0], r.center[1] - r.semi_axes[1]),
                (r.center[0] + r.semi_axes[0], r.center[1] + r.semi_axes[1]),
            ]
        });
        let all: Vec<(f64, f64)> = lines.iter().flatten().copied().chain(extent).collect();
        let (mut x0, mut x1) = span(all.iter().map(|p| p.0));
        let (mut y0, mut y1) = span(all.iter().map(|p| p.1));
        if view.equal_axes {
            // Equal scales on both axes: a circle stays a circle.
            let half = 0.5 * (x1 - x0).max(y1 - y0);
            let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
            (x0, x1, y0, y1) = (cx - half, cx + half, cy - half, cy + half);
        }
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("test sample {}", first.index), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|x| e(&x))?;
        chart.configure_mesh().x_desc(view.x_label).y_desc(view.y_label).draw().map_err(|x| e(&x))?;
        for r in &view.regions {
            let ring = (0..=48).map(|j| {
                let a = j as f64 / 48.0 * std::f64::consts::TAU;
                (r.center[0] + r.semi_axes[0] * a.cos(), r.center[1] + r.semi_axes[1] * a.sin())
            });
            chart
                .draw_series(std::iter::once(Polygon::new(ring.collect::<Vec<_>>(), RED.mix(0.5).filled())))
                .map_err(|x| e(&x))?;
        }
        chart
            .draw_series(DashedLineSeries::new(cold, 8, 5, GREY.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label("cold start")
            .legend(line_key(GREY.stroke_width(2)));
        for (m, (name, exs)) in series.iter().enumerate() {
            let c = PALETTE[m % PALETTE.len()];
            chart
                .draw_series(DashedLineSeries::new(line(&exs[k].predicted), 6, 4, c.stroke_width(2)))
                .map_err(|x| e(&x))?
                .label(format!("{name} prediction"))
                .legend(line_key(c.stroke_width(2)));
            let converged = exs[k].converged.is_some();
            chart
                .draw_series(LineSeries::new(
                    line(exs[k].converged.as_ref().unwrap_or(&exs[k].optimum)),
                    c.stroke_width(3),
                ))
                .map_err(|x| e(&x))?
                .label(if converged { format!("{name} converged") } else { "dataset optimum".to_string() })
                .legend(line_key(c.stroke_width(3)));
        }
        legend_box(&mut chart, SeriesLabelPosition::UpperRight, path)?;
    }
    root.present().map_err(|x| e(&x))
}

/// Paper Figs. 6, 9, 12: cost difference `f(w_hat) - f(w*)` against the share of
/// violated constraints, one colour per model. Below zero (shaded) a prediction is
/// cheaper than the optimum: it can only be so by violating constraints.
pub fn cost_vs_violation(series: &[(String, Vec<(f64, f64)>)], title: &str, path: &Path) -> Result<(), String> {
    let e = err(path);
    let root = canvas(path, (900, 650))?;
    let (x0, x1) = span(series.iter().flat_map(|s| s.1.iter().map(|p| p.0)).chain([0.0]));
    let (y0, y1) = span(series.iter().flat_map(|s| s.1.iter().map(|p| p.1)).chain([0.0]));
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc("constraints violated by the prediction (CV, %)")
        .y_desc("cost difference f(w_hat) - f(w*)")
        .draw()
        .map_err(|x| e(&x))?;
    if y0 < 0.0 {
        chart
            .draw_series(std::iter::once(Rectangle::new([(x0, y0), (x1, 0.0)], RED.mix(0.08).filled())))
            .map_err(|x| e(&x))?
            .label("cheaper than the optimum: infeasible")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], RED.mix(0.2).filled()));
    }
    for (m, (name, points)) in series.iter().enumerate() {
        let c = PALETTE[m % PALETTE.len()];
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 3, c.mix(0.6).filled())))
            .map_err(|x| e(&x))?
            .label(name.as_str())
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
    }
    legend_box(&mut chart, SeriesLabelPosition::UpperRight, path)?;
    root.present().map_err(|x| e(&x))
}

/// Paper Figs. 7, 10, 13: the distribution of IPOPT wall times, cold and from each
/// model's warm start, as empirical CDFs over a logarithmic time axis.
pub fn solve_time_distributions(series: &[(String, Vec<f64>)], title: &str, path: &Path) -> Result<(), String> {
    let e = err(path);
    let root = canvas(path, (900, 600))?;
    let positive = series.iter().flat_map(|s| s.1.iter().copied()).filter(|v| *v > 0.0);
    let (lo, hi) = positive.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo.is_finite() { (lo / 1.5, hi * 1.5) } else { (0.1, 10.0) };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d((lo..hi).log_scale(), 0.0..1.0)
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc("IPOPT wall time (ms)")
        .y_desc("share of test instances solved")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .draw()
        .map_err(|x| e(&x))?;
    for (m, (name, times)) in series.iter().enumerate() {
        let c = if m == 0 { BLACK } else { PALETTE[(m - 1) % PALETTE.len()] };
        let mut sorted: Vec<f64> = times.iter().copied().filter(|v| *v > 0.0).collect();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len().max(1) as f64;
        let steps = sorted.iter().enumerate().flat_map(|(k, &t)| [(t, k as f64 / n), (t, (k + 1) as f64 / n)]);
        let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
        chart
            .draw_series(LineSeries::new(steps, c.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label(format!("{name} (mean {mean:.1} ms)"))
            .legend(line_key(c.stroke_width(2)));
    }
    legend_box(&mut chart, SeriesLabelPosition::LowerRight, path)?;
    root.present().map_err(|x| e(&x))
}

/// Paper Fig. 3: one panel per perturbed group, loss / scale against the perturbation
/// scale, one line per loss, both axes logarithmic. `panels[k] = (group, [(loss,
/// [(scale, value)])])`.
#[allow(clippy::type_complexity)] // the figure's data, as it is drawn
pub fn sensitivity(
    panels: &[(String, Vec<(String, Vec<(f64, f64)>)>)],
    title: &str,
    path: &Path,
) -> Result<(), String> {
    let e = err(path);
    let n = panels.len().max(1);
    let root = canvas(path, (480 * n as u32, 480))?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(|x| e(&x))?;
    for (area, (group, lines)) in root.split_evenly((1, n)).iter().zip(panels) {
        let values = lines.iter().flat_map(|l| l.1.iter().map(|p| p.1)).filter(|v| *v > 0.0);
        let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
        // Exact zeros and round-off (1e-29) would stretch the axis over 30 decades.
        let (lo, hi) = if lo.is_finite() { ((lo / 3.0).max(hi * 1e-14), hi * 3.0) } else { (1e-12, 1.0) };
        let mut chart = ChartBuilder::on(area)
            .caption(format!("perturbed: {group}"), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d((1e-6..1e-2).log_scale(), (lo..hi).log_scale())
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc("perturbation scale")
            .y_desc("loss / scale")
            .x_label_formatter(&|v| format!("{v:.0e}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(|x| e(&x))?;
        for (m, (loss, points)) in lines.iter().enumerate() {
            let c = PALETTE[m % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(points.iter().copied().filter(|p| p.1 > 0.0), c.stroke_width(2)))
                .map_err(|x| e(&x))?
                .label(loss.as_str())
                .legend(line_key(c.stroke_width(2)));
        }
        legend_box(&mut chart, SeriesLabelPosition::UpperRight, path)?;
    }
    root.present().map_err(|x| e(&x))
}
