// TEMPORARY: µs of forward + backward of each piece of the MT-LRP loss at B = 100.
use burn::tensor::{Distribution, Tensor};
use mtlrp_model::bench::SyntheticData;
use mtlrp_model::pairs::PairMasks;
use mtlrp_model::priors::robotic_priors;
use mtlrp_model::task_coherence::task_coherence;
use mtlrp_model::*;
use std::time::Instant;

fn time(name: &str, f: &dyn Fn() -> Tensor<1>) {
    for _ in 0..50 {
        let _ = f().backward();
    }
    let mut v = vec![];
    for _ in 0..5 {
        let n = 200;
        let t = Instant::now();
        for _ in 0..n {
            let _ = f().backward();
        }
        v.push(t.elapsed().as_secs_f64() / n as f64 * 1e6);
    }
    v.sort_by(f64::total_cmp);
    println!("{name:40} {:8.1} µs", v[2]);
}

fn main() {
    let dev = ndarray_autodiff_device();
    let data = SyntheticData::new(80, 100, 768, 0);
    let tr = data.transitions();
    let stats = NormStats::fit(&data.observations, 768, &tr.observation_rows());
    let enc = EncoderConfig::Gated(GatedConfig::new()).init(&stats, 0, &dev);
    let idx: Vec<usize> = (0..100).map(|i| i * 7).collect();
    let batch = Batch::gather(&tr, &idx, &stats, &dev);
    let masks: &PairMasks = &batch.masks;
    let x = batch.inputs.clone().without_autodiff();
    let z0 = x.clone().matmul(enc.fused_weights().without_autodiff());
    let loss = LossConfig::new();
    rayon::scope(|_| {
        let z = || z0.clone().autodiff().require_grad();
        time("head", &|| {
            let o = enc.head(z());
            o.states.sum() + o.gates.sum() + o.log_gates.sum()
        });
        let o = enc.head(z0.clone());
        let s = o.states.clone().narrow(0, 0, 100).without_autodiff().autodiff().require_grad();
        let s1 = o.states.clone().narrow(0, 100, 100).without_autodiff().autodiff().require_grad();
        time("priors", &|| {
            let p = robotic_priors(s.clone(), s1.clone(), masks, 1e-10);
            p.temporal + p.proportionality + p.causality + p.repeatability
        });
        let g = o.gates.clone().narrow(0, 0, 100).without_autodiff().autodiff().require_grad();
        let lg = o.log_gates.clone().narrow(0, 0, 100).without_autodiff().autodiff().require_grad();
        time("task coherence", &|| {
            let t = task_coherence(g.clone(), lg.clone(), masks);
            t.consistency + t.separation
        });
        time("l1", &|| enc.phi_l1());
        time("loss_terms (full autodiff)", &|| loss_terms(&enc, &batch, &loss).total);
        let w = enc.fused_weights().without_autodiff();
        let t = Instant::now();
        for _ in 0..200 {
            let _ = x.clone().matmul(w.clone()).into_data();
        }
        println!("x·W plain {:.1} µs", t.elapsed().as_secs_f64() / 200.0 * 1e6);
        let dz = Tensor::<2>::random([200, 15], Distribution::Default, &x.device());
        let t = Instant::now();
        for _ in 0..200 {
            let _ = dz.clone().transpose().matmul(x.clone()).into_data();
        }
        println!("dzT·x plain {:.1} µs", t.elapsed().as_secs_f64() / 200.0 * 1e6);
        let t = Instant::now();
        for _ in 0..200 {
            let _ = enc.fused_weights().without_autodiff().into_data();
        }
        println!("fused_weights {:.1} µs", t.elapsed().as_secs_f64() / 200.0 * 1e6);
    });
}
