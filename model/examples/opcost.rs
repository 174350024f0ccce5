//! `cargo run --release -p mtlrp-model --example opcost [--features flex] [-- flex]`: microseconds
//! of single tensor operations at the shapes of a population step (R = 8 members, B = 100,
//! N = 768, K_f = 15), the figures behind model/PERFORMANCE.md's "Populations" and "One thread
//! per matmul" (run with `MATMUL_NUM_THREADS=1` and `=2` to compare).

use burn::tensor::{Distribution, Tensor};
use mtlrp_model::Backend;
use std::time::Instant;

fn time<F: FnMut()>(name: &str, mut f: F) {
    for _ in 0..20 {
        f();
    }
    let n = 200;
    let t = Instant::now();
    for _ in 0..n {
        f();
    }
    println!("{name:40} {:8.1} µs", t.elapsed().as_secs_f64() / n as f64 * 1e6);
}

fn main() {
    let flex = std::env::args().any(|a| a == "flex");
    let d = if flex { Backend::Flex } else { Backend::Ndarray }.device().unwrap();
    let r = 8;
    let x = Tensor::<3>::random([r, 200, 768], Distribution::Default, &d);
    let w = Tensor::<3>::random([r, 15, 768], Distribution::Default, &d);
    let dz = Tensor::<3>::random([r, 200, 15], Distribution::Default, &d);
    let bb = Tensor::<4>::random([r, 1, 100, 100], Distribution::Default, &d);
    let bb2 = Tensor::<4>::random([r, 1, 100, 100], Distribution::Default, &d);
    let s = Tensor::<4>::random([r, 1, 100, 4], Distribution::Default, &d);
    let s3 = Tensor::<4>::random([r, 1, 100, 3], Distribution::Default, &d);
    time("project x·Wᵀ [8,200,768]·[8,768,15]", || {
        let _ = x.clone().matmul(w.clone().swap_dims(1, 2)).into_data();
    });
    time("dW dzᵀ·x", || {
        let _ = dz.clone().swap_dims(1, 2).matmul(x.clone()).into_data();
    });
    time("exp [8,1,100,100]", || {
        let _ = bb.clone().exp().into_data();
    });
    time("mul same shape", || {
        let _ = (bb.clone() * bb2.clone()).into_data();
    });
    time("add scalar", || {
        let _ = bb.clone().add_scalar(1.0).into_data();
    });
    time("sum_dim(3).sum_dim(2)", || {
        let _ = bb.clone().sum_dim(3).sum_dim(2).into_data();
    });
    time("sum_dim(3)", || {
        let _ = bb.clone().sum_dim(3).into_data();
    });
    time("matmul [100,4]·[4,100] ×8", || {
        let _ = s.clone().matmul(s.clone().swap_dims(2, 3)).into_data();
    });
    time("matmul [100,100]·[100,3] ×8", || {
        let _ = bb.clone().matmul(s3.clone()).into_data();
    });
    time("swap_dims sub (broadcast) [100,1]", || {
        let a = s3.clone().narrow(3, 0, 1);
        let _ = (a.clone().swap_dims(2, 3) - a).into_data();
    });
    time("tiny op [8,1,100,4] mul", || {
        let _ = (s.clone() * s.clone()).into_data();
    });
    time("cat 3 [8,1,100,·]", || {
        let _ = Tensor::cat(vec![s.clone(), s3.clone(), s3.clone()], 3).into_data();
    });
    time("expand [8,1,100,1]->[8,1,100,100]", || {
        let _ = s3.clone().narrow(3, 0, 1).expand([r, 1, 100, 100]).into_data();
    });
    let x2: Vec<Tensor<2>> = (0..r).map(|i| x.clone().narrow(0, i, 1).reshape([200, 768])).collect();
    let w2: Vec<Tensor<2>> = (0..r).map(|i| w.clone().narrow(0, i, 1).reshape([15, 768])).collect();
    time("project as 8 2D matmuls x·Wᵀ", || {
        for i in 0..r {
            let _ = x2[i].clone().matmul(w2[i].clone().transpose()).into_data();
        }
    });
    time("project zᵀ = W·xᵀ batched", || {
        let _ = w.clone().matmul(x.clone().swap_dims(1, 2)).into_data();
    });
    let wt = w.clone().swap_dims(1, 2).reshape([r, 768, 15]) * 1.0;
    time("project x·Wᵀ with Wᵀ contiguous", || {
        let _ = x.clone().matmul(wt.clone()).into_data();
    });
    time("dWᵀ = xᵀ·dz batched", || {
        let _ = x.clone().swap_dims(1, 2).matmul(dz.clone()).into_data();
    });
    let xs = Tensor::<2>::random([200, 768], Distribution::Default, &d);
    let wall = Tensor::<2>::random([768, 15 * 8], Distribution::Default, &d);
    time("shared x·W_all [200,768]·[768,120]", || {
        let _ = xs.clone().matmul(wall.clone()).into_data();
    });
    time("transpose copy [8,15,768]->[8,768,15]", || {
        let _ = (w.clone().swap_dims(1, 2) * 1.0).into_data();
    });
    time("reshape copy of swapped", || {
        let _ = w.clone().swap_dims(1, 2).reshape([r * 768, 15]).into_data();
    });
    let xt = Tensor::<3>::random([r, 768, 200], Distribution::Default, &d);
    time("dW [N,K] = xᵀ(contiguous)·dz", || {
        let _ = xt.clone().matmul(dz.clone()).into_data();
    });
    let dzt = Tensor::<3>::random([r, 15, 200], Distribution::Default, &d);
    time("dW [K,N] = dzᵀ(contiguous)·x", || {
        let _ = dzt.clone().matmul(x.clone()).into_data();
    });
    let ad = d.clone().autodiff();
    let wmask = Tensor::<4>::random([r, 1, 100, 100], Distribution::Default, &ad);
    let base = Tensor::<4>::random([r, 1, 100, 100], Distribution::Default, &ad);
    time("AD mean: mul, sum_dim(3).sum_dim(2), backward", || {
        let v = base.clone().require_grad();
        let m = (v.clone() * wmask.clone()).sum_dim(3).sum_dim(2).sum();
        let _ = m.backward();
    });
    time("AD mean: mul, reshape, sum_dim(3), backward", || {
        let v = base.clone().require_grad();
        let m = (v.clone() * wmask.clone()).reshape([r, 1, 1, 10000]).sum_dim(3).sum();
        let _ = m.backward();
    });
    time("AD mean: mul, sum(), backward", || {
        let v = base.clone().require_grad();
        let m = (v.clone() * wmask.clone()).sum();
        let _ = m.backward();
    });
    time("AD exp + backward", || {
        let v = base.clone().require_grad();
        let m = v.exp().sum();
        let _ = m.backward();
    });
    time("ones [8,1,100,100]", || {
        let _ = Tensor::<4>::ones([r, 1, 100, 100], &d).into_data();
    });
}
