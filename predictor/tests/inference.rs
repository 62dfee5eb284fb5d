//! The real-time forward pass computes what the candle network computes, for each
//! architecture at the paper's sizes, with one plan and with several.

use candle_core::{Device, Tensor};
use toast_predictor::infer::{Engine, Weights};
use toast_predictor::net::{Arch, NetShape, Network, Params};

#[test]
fn real_time_forward_matches_candle_to_1e_5() {
    let dev = Device::Cpu;
    let tmp = tempfile::tempdir().unwrap();
    let several = [Arch::Ff, Arch::Transformer].map(|arch| (arch, 3));
    for (arch, plans) in Arch::ALL.map(|arch| (arch, 1)).into_iter().chain(several) {
        // The rover's sizes: 19 parameters, 60 steps of 35 outputs.
        let shape = NetShape { plans, ..NetShape::paper(arch, 19, 60, 35) };
        let mut params = Params::new(&dev, 3);
        let net = Network::new(shape, &mut params).unwrap();
        let path = tmp.path().join(format!("{arch}-{plans}.safetensors"));
        candle_core::safetensors::save(&params.snapshot().unwrap(), &path).unwrap();
        let mut engine = Engine::load(&shape, &Weights::read(&path).unwrap()).unwrap();
        for case in 0..3 {
            let x: Vec<f32> = (0..19).map(|i| ((i * 7 + case * 13) % 11) as f32 / 11.0).collect();
            let expected = net.forward(&Tensor::from_vec(x.clone(), (1, 19), &dev).unwrap()).unwrap();
            let expected = expected.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            assert_eq!(expected.len(), 60 * 35 * plans);
            let mut got = vec![0.0f32; expected.len()];
            engine.forward(&x, &mut got);
            let err = expected.iter().zip(&got).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
            let size = expected.iter().map(|a| a.abs()).fold(0.0f32, f32::max);
            assert!(err <= 1e-5 * size.max(1.0), "{arch} x{plans}: max difference {err:e} (outputs up to {size:e})");
        }
    }
}
