use std::time::Instant;
use burn::tensor::{Distribution, Tensor};
use mtlrp_model::*;

fn time<F: FnMut()>(name: &str, mut f: F) {
    for _ in 0..20 { f(); }
    let n = 500;
    let t = Instant::now();
    for _ in 0..n { f(); }
    println!("{name:40} {:8.1} µs", t.elapsed().as_secs_f64() / n as f64 * 1e6);
}

fn main() {
    for (label, device) in [("plain", ndarray_device()), ("autodiff", ndarray_autodiff_device())] {
        println!("== {label}");
        let x = Tensor::<2>::random([200, 768], Distribution::Default, &device);
        let w = Tensor::<2>::random([768, 15], Distribution::Default, &device);
        let bb = Tensor::<2>::random([100, 100], Distribution::Default, &device);
        let bb2 = Tensor::<2>::random([100, 100], Distribution::Default, &device);
        let small = Tensor::<2>::random([100, 2], Distribution::Default, &device);
        time("matmul x[200,768]@w[768,15]", || { let _ = x.clone().matmul(w.clone()); });
        time("matmul xT[768,200]@g[200,15]", || { let _ = x.clone().transpose().matmul(Tensor::<2>::ones([200, 15], &device)); });
        time("transpose copy x^T contiguous", || { let _ = x.clone().transpose().reshape([768 * 200]); });
        time("exp [100,100]", || { let _ = bb.clone().exp(); });
        time("mul [100,100]*[100,100]", || { let _ = bb.clone() * bb2.clone(); });
        time("sum [100,100]", || { let _ = bb.clone().sum(); });
        time("mul+sum", || { let _ = (bb.clone() * bb2.clone()).sum(); });
        time("add_scalar small [100,2]", || { let _ = small.clone().add_scalar(1.0); });
        time("matmul [100,4]@[4,100]", || { let _ = Tensor::<2>::ones([100, 4], &device).matmul(Tensor::<2>::ones([4, 100], &device)); });
        time("from_data [100,100]", || { let _ = Tensor::<2>::from_data(burn::tensor::TensorData::new(vec![0.5f32; 10000], [100, 100]), &device); });
    }
    let device = ndarray_autodiff_device();
    let w = Tensor::<2>::random([768, 15], Distribution::Default, &device).require_grad();
    let x = Tensor::<2>::random([200, 768], Distribution::Default, &device);
    time("ad: matmul fwd+bwd", || { let _ = x.clone().matmul(w.clone()).sum().backward(); });
    let a = Tensor::<2>::random([100, 100], Distribution::Default, &device).require_grad();
    time("ad: exp+sum fwd+bwd [100,100]", || { let _ = a.clone().exp().sum().backward(); });
    time("ad: sum fwd+bwd [100,100]", || { let _ = a.clone().sum().backward(); });
    let s = Tensor::<2>::random([100, 2], Distribution::Default, &device).require_grad();
    time("ad: small add_scalar+sum fwd+bwd", || { let _ = s.clone().add_scalar(1.0).sum().backward(); });
    time("ad: 10 small ops fwd+bwd", || { let mut y = s.clone(); for _ in 0..10 { y = y.add_scalar(1.0); } let _ = y.sum().backward(); });
}
