//! Latency of real-time inference (forward pass + rollout, batch 1) as a distribution:
//! p50 / p90 / p99 / p99.9 / max over many predictions, per architecture, on the rover.
//!
//! ```text
//! taskset -c 0 target/release/inference-latency [--samples 5000] [--model STEM ...]
//! ```
//! Without `--model`, untrained models of the paper's sizes are used (inference costs the
//! same whatever the weights). `--export DIR` also writes, for the LSTM, the weights and
//! one input/output pair that `benches/onnx/lstm_onnx.py` uses to time ONNX Runtime on
//! the same network.

use clap::Parser;
use hdrhistogram::Histogram;
use std::path::PathBuf;
use std::time::Instant;
use toast_benches::untrained_model;
use toast_planner::{Ocp, Rover, Sampler};
use toast_predictor::infer::Predictor;
use toast_predictor::net::Arch;

/// Latency of real-time inference on the rover (batch 1): p50, p90, p99, p99.9 and max in
/// microseconds of the forward pass alone and of the whole warm start (forward pass and
/// rollout), per model, and how many cores the process may use. Pin it (`taskset -c 0`)
/// for numbers that compare.
#[derive(Parser)]
#[command(
    name = "inference-latency",
    version,
    max_term_width = 100,
    after_help = "Example:\n  taskset -c 0 inference-latency"
)]
struct Cli {
    /// Predictions timed per model and case (after 50 not counted).
    #[arg(long, default_value_t = 5000, value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
    samples: u64,
    /// A trained rover model (its stem, as `toast-predictor train --out` wrote it); repeat
    /// for several. Without it, untrained models of the paper's sizes, one per
    /// architecture (inference costs the same whatever the weights).
    #[arg(long = "model")]
    models: Vec<PathBuf>,
    /// Also write the LSTM's weights and one input/output pair here, for
    /// benches/onnx/lstm_onnx.py to time ONNX Runtime on the same network.
    #[arg(long)]
    export: Option<PathBuf>,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("inference-latency: {e}");
            std::process::ExitCode::from(1)
        }
    }
}

fn run(cli: &Cli) -> Result<(), Box<dyn std::error::Error>> {
    let samples = cli.samples as usize;
    let export = cli.export.clone();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("inference latency, rover, batch 1, {samples} predictions each; this process may use {cores} core(s)");
    println!("{:<40} {:>9} {:>9} {:>9} {:>9} {:>9}", "model", "p50 us", "p90 us", "p99 us", "p99.9 us", "max us");
    let dir = std::env::temp_dir().join(format!("toast-latency-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let mut models: Vec<(String, PathBuf)> = cli.models.iter().map(|m| (m.display().to_string(), m.clone())).collect();
    if models.is_empty() {
        for arch in Arch::ALL {
            let stem = dir.join(format!("untrained-{arch}"));
            untrained_model(Rover::default(), arch, &stem);
            models.push((format!("untrained {arch} 3x128"), stem));
        }
    }
    let thetas: Vec<Vec<f64>> =
        (0..64).map(|i| Rover::default().sample_theta(&mut Sampler::for_sample(11, i))).collect();
    for (name, stem) in &models {
        let mut p = Predictor::load(stem, Rover::default())?;
        for t in thetas.iter().take(50) {
            p.predict(t)?; // warm-up
        }
        // Forward pass alone (what ONNX Runtime is timed on), then the full warm start.
        for full in [false, true] {
            let mut hist = Histogram::<u64>::new(3)?;
            for i in 0..samples {
                let t = &thetas[i % thetas.len()];
                let start = Instant::now();
                if full {
                    p.predict(t)?;
                } else {
                    std::hint::black_box(p.network_outputs(t));
                }
                hist.record(start.elapsed().as_nanos() as u64)?;
            }
            let q = |x: f64| hist.value_at_quantile(x) as f64 / 1e3;
            let what = if full { "forward + rollout" } else { "forward" };
            println!(
                "{:<40} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1}",
                format!("{name}, {what}"),
                q(0.5),
                q(0.9),
                q(0.99),
                q(0.999),
                hist.max() as f64 / 1e3
            );
        }
        if let (Some(out), Arch::Lstm) = (&export, p.model.net.arch) {
            std::fs::create_dir_all(out)?;
            let (_, weights) = toast_predictor::model_file::model_paths(stem);
            std::fs::copy(&weights, out.join("lstm.safetensors"))?;
            let mut x = vec![0f32; p.model.layout.n_theta];
            p.model.normalization.theta(&thetas[0], &mut x);
            let y = p.network_outputs(&thetas[0]).to_vec();
            let shape = &p.model.net;
            let io = serde_json::json!({"input": x, "output": y, "steps": shape.steps, "width": shape.width, "hidden": shape.hidden, "layers": shape.layers});
            std::fs::write(out.join("lstm-io.json"), io.to_string())?;
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
