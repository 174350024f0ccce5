//! `cargo bench -p mtlrp-model --bench phases [--features flex] [-- lrp] [flex]`: microseconds per training step spent
//! gathering the batch, in forward + loss, in backward and in Adam (synthetic data, B = 100),
//! for the step as `train` takes it (`first_layer::loss_and_grads`: x · Wᵀ outside autodiff,
//! first-layer gradient by hand). "forward+loss" and "backward" are split by one extra loss evaluation
//! without backward; "loss+grads" is the step's real cost.

use burn::module::Module;
use burn::optim::AdamConfig;
use mtlrp_model::bench::SyntheticData;
use mtlrp_model::first_layer::loss_and_grads;
use mtlrp_model::*;
use std::time::Instant;

fn main() {
    let lrp = std::env::args().any(|a| a == "lrp");
    let data = SyntheticData::new(80, 100, 768, 0);
    let tr = data.transitions();
    let backend = if std::env::args().any(|a| a == "flex") { Backend::Flex } else { Backend::Ndarray };
    let device = backend.device().expect("the backend is built").autodiff();
    let stats = NormStats::fit(&data.observations, 768, &tr.observation_rows());
    let cfg = if lrp { EncoderConfig::Lrp(LrpConfig::new()) } else { EncoderConfig::Gated(GatedConfig::new()) };
    let mut model = cfg.init(&stats, 0, &device);
    let mut optim = AdamConfig::new().with_epsilon(1e-8).init();
    let loss = LossConfig::new();
    let idx: Vec<usize> = (0..8000).collect();
    let mut t = [0.0f64; 4];
    let steps = 400;
    rayon::scope(|_| {
        for s in 0..steps {
            let i = &idx[(s * 100 * 7) % 7900..][..100];
            let t0 = Instant::now();
            let batch = Batch::gather(&tr, i, &stats, &device);
            let t1 = Instant::now();
            // The forward pass alone, as the step computes it (its graph is dropped unused).
            let x = batch.inputs.clone().without_autodiff();
            let z = x.matmul(model.valid().fused_weights().transpose()).autodiff().require_grad();
            let _ = mtlrp_model::loss::loss_terms_of(model.head(z), &model, &batch, &loss);
            let t2 = Instant::now();
            let (_terms, grads) = loss_and_grads(&model, &batch, &loss);
            let t3 = Instant::now();
            model = optim.step(0.005, model, grads);
            let t4 = Instant::now();
            if s >= 50 {
                t[0] += (t1 - t0).as_secs_f64();
                t[1] += (t2 - t1).as_secs_f64();
                t[2] += (t3 - t2).as_secs_f64();
                t[3] += (t4 - t3).as_secs_f64();
            }
        }
    });
    let n = (steps - 50) as f64;
    let us = |x: f64| x / n * 1e6;
    println!(
        "per step µs: gather {:.0}  forward+loss {:.0}  backward {:.0}  (loss+grads {:.0})  adam {:.0}  => epoch {:.4}s",
        us(t[0]),
        us(t[1]),
        us(t[2] - t[1]),
        us(t[2]),
        us(t[3]),
        (t[0] + t[2] + t[3]) / n * 80.0
    );
}
