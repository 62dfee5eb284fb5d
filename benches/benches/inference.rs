//! Real-time inference: network forward pass plus rollout, batch 1, for each
//! architecture on the rover (the LSTM is the paper's rover network). Run pinned to one
//! core (`taskset -c 0 cargo bench -p toast-benches --bench inference`); the forward pass
//! is single-threaded.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use toast_benches::{print_cores, untrained_model};
use toast_planner::{Ocp, Rover, Sampler};
use toast_predictor::infer::Predictor;
use toast_predictor::net::Arch;

fn inference(c: &mut Criterion) {
    print_cores("inference");
    let dir = std::env::temp_dir().join(format!("toast-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let theta = Rover::default().sample_theta(&mut Sampler::for_sample(5, 0));
    let mut group = c.benchmark_group("rover-inference");
    for arch in Arch::ALL {
        let stem = dir.join(format!("rover-{arch}"));
        untrained_model(Rover::default(), arch, &stem);
        let mut p = Predictor::load(&stem, Rover::default()).expect("model loads");
        group.bench_function(format!("{arch} forward+rollout"), |b| {
            b.iter(|| p.predict(black_box(&theta)).expect("valid theta"))
        });
        group.bench_function(format!("{arch} forward"), |b| {
            b.iter(|| {
                black_box(p.network_outputs(black_box(&theta)));
            })
        });
    }
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, inference);
criterion_main!(benches);
