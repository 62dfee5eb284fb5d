//! The paper's figures as PNG (plotters): rover trajectories (Fig. 5), cost difference
//! against constraint satisfaction (Figs. 6, 9, 12), solve-time distributions (Figs. 7,
//! 10, 13), powered-descent trajectories (Fig. 8) and loss sensitivity (Fig. 3).

use crate::eval::report::Example;
use plotters::prelude::*;
use std::path::Path;
use toast_figures::{GREY, PALETTE, canvas, err, legend_box, line_key, span};
use toast_planner::Layout;

fn node_xy(layout: &Layout, w: &[f64], i: usize, j: usize) -> Vec<(f64, f64)> {
    (0..layout.nodes).map(|t| (w[layout.state(t) + i], w[layout.state(t) + j])).collect()
}

/// Paper Fig. 5: for each example, the predicted warm start (dashed grey), the optimum
/// IPOPT converged to from it (blue), the obstacles (red circles of radius `r_dist`)
/// and the heading (green arrows).
pub fn rover_trajectories(
    examples: &[Example],
    layout: &Layout,
    r_dist: f64,
    title: &str,
    path: &Path,
) -> Result<(), String> {
    let e = err(path);
    let n = examples.len().max(1);
    let root = canvas(path, (520 * n as u32, 560))?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(|x| e(&x))?;
    for (panel, ex) in root.split_evenly((1, n)).iter().zip(examples) {
        let converged = ex.converged.as_ref().unwrap_or(&ex.optimum);
        let pred = node_xy(layout, &ex.predicted, 0, 1);
        let conv = node_xy(layout, converged, 0, 1);
        let obstacles: Vec<(f64, f64)> =
            (0..(ex.theta.len() - 9) / 2).map(|i| (ex.theta[9 + 2 * i], ex.theta[10 + 2 * i])).collect();
        let all = pred.iter().chain(&conv).chain(&obstacles);
        let (x0, x1) = span(all.clone().map(|p| p.0));
        let (y0, y1) = span(all.map(|p| p.1));
        // Equal scales on both axes: a circle stays a circle.
        let half = 0.5 * (x1 - x0).max(y1 - y0);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("test sample {}", ex.index), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(cx - half..cx + half, cy - half..cy + half)
            .map_err(|x| e(&x))?;
        chart.configure_mesh().x_desc("x (m)").y_desc("y (m)").draw().map_err(|x| e(&x))?;
        for &(ox, oy) in &obstacles {
            let ring = (0..=48).map(|k| {
                let a = k as f64 / 48.0 * std::f64::consts::TAU;
                (ox + r_dist * a.cos(), oy + r_dist * a.sin())
            });
            chart
                .draw_series(std::iter::once(Polygon::new(ring.collect::<Vec<_>>(), RED.mix(0.7).filled())))
                .map_err(|x| e(&x))?;
        }
        chart
            .draw_series(DashedLineSeries::new(pred, 8, 5, GREY.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label("predicted warm start")
            .legend(line_key(GREY.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(conv.clone(), BLUE.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label(if ex.converged.is_some() { "converged from it" } else { "dataset optimum" })
            .legend(line_key(BLUE.stroke_width(2)));
        let arrow = 0.06 * half;
        let green = RGBColor(0, 150, 0);
        for t in (0..layout.nodes).step_by(5) {
            let s = layout.state(t);
            let (x, y, xi) = (converged[s], converged[s + 1], converged[s + 2]);
            let tip = (x + arrow * xi.cos(), y + arrow * xi.sin());
            let wing = |d: f64| (tip.0 - 0.4 * arrow * (xi + d).cos(), tip.1 - 0.4 * arrow * (xi + d).sin());
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x, y), tip, wing(0.5), tip, wing(-0.5)],
                    green.stroke_width(2),
                )))
                .map_err(|x| e(&x))?;
        }
        legend_box(&mut chart, SeriesLabelPosition::UpperRight, path)?;
    }
    root.present().map_err(|x| e(&x))
}

/// Paper Fig. 8: altitude against horizontal distance to the landing site for the
/// straight-line guess (grey dashed), each model's prediction (dashed) and what IPOPT
/// converged to from it (solid), one panel per example. `series[m][k]` is model `m`'s
/// example `k`.
pub fn pdg_trajectories(
    series: &[(String, Vec<Example>)],
    layout: &Layout,
    title: &str,
    path: &Path,
) -> Result<(), String> {
    let e = err(path);
    let n = series.iter().map(|s| s.1.len()).min().unwrap_or(0).max(1);
    let root = canvas(path, (520 * n as u32, 520))?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(|x| e(&x))?;
    let profile = |w: &[f64]| -> Vec<(f64, f64)> {
        (0..layout.nodes)
            .map(|t| {
                let s = layout.state(t);
                (w[s].hypot(w[s + 1]), w[s + 2])
            })
            .collect()
    };
    for (k, panel) in root.split_evenly((1, n)).iter().enumerate() {
        let Some(first) = series.first().and_then(|s| s.1.get(k)) else { break };
        let cold = profile(&first.cold);
        let mut lines = vec![cold.clone()];
        for (_, exs) in series {
            lines.push(profile(&exs[k].predicted));
            lines.push(profile(exs[k].converged.as_ref().unwrap_or(&exs[k].optimum)));
        }
        let (x0, x1) = span(lines.iter().flatten().map(|p| p.0));
        let (y0, y1) = span(lines.iter().flatten().map(|p| p.1));
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("test sample {}", first.index), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc("horizontal distance to the site (m)")
            .y_desc("altitude (m)")
            .draw()
            .map_err(|x| e(&x))?;
        chart
            .draw_series(DashedLineSeries::new(cold, 8, 5, GREY.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label("straight line")
            .legend(line_key(GREY.stroke_width(2)));
        for (m, (name, exs)) in series.iter().enumerate() {
            let c = PALETTE[m % PALETTE.len()];
            chart
                .draw_series(DashedLineSeries::new(profile(&exs[k].predicted), 6, 4, c.stroke_width(2)))
                .map_err(|x| e(&x))?
                .label(format!("{name} prediction"))
                .legend(line_key(c.stroke_width(2)));
            let conv = profile(exs[k].converged.as_ref().unwrap_or(&exs[k].optimum));
            chart
                .draw_series(LineSeries::new(conv, c.stroke_width(3)))
                .map_err(|x| e(&x))?
                .label(format!("{name} converged"))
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
