// TEMPORARY: µs per forward+backward of small op patterns on ndarray + autodiff.
use burn::tensor::{Distribution, Tensor};
use mtlrp_model::*;
use std::time::Instant;

fn time(name: &str, f: &dyn Fn() -> Tensor<1>) {
    for _ in 0..50 {
        let _ = f().backward();
    }
    let n = 400;
    let t = Instant::now();
    for _ in 0..n {
        let _ = f().backward();
    }
    let us = t.elapsed().as_secs_f64() / n as f64 * 1e6;
    println!("{name:40} {us:8.1} µs");
}

fn main() {
    let dev = ndarray_autodiff_device();
    let b = 100;
    let x = Tensor::<2>::random([b, b], Distribution::Default, &dev).require_grad();
    let w = Tensor::<2>::random([b, b], Distribution::Default, &dev);
    let c = Tensor::<2>::random([b, 1], Distribution::Default, &dev).require_grad();
    let s = Tensor::<2>::random([b, 4], Distribution::Default, &dev).require_grad();
    rayon::scope(|_| {
        time("x.sum()", &|| x.clone().sum());
        let ones = Tensor::<2>::ones([b, 1], &dev);
        time("(x*w)·1 .sum()", &|| (x.clone() * w.clone()).matmul(ones.clone()).sum());
        time("(x*w).sum_dim(1).sum()", &|| (x.clone() * w.clone()).sum_dim(1).sum());
        time("x.exp()*w .sum", &|| (x.clone().exp() * w.clone()).sum());
        time("(x*w).sum()", &|| (x.clone() * w.clone()).sum());
        time("x.exp().sum()", &|| x.clone().exp().sum());
        time("x.neg().exp().sum()", &|| x.clone().neg().exp().sum());
        time("(x*x).sum()", &|| (x.clone() * x.clone()).sum());
        time("(c^T - c).square().sum()", &|| (c.clone().transpose() - c.clone()).square().sum());
        time("s.matmul(s^T).sum()", &|| s.clone().matmul(s.clone().transpose()).sum());
        time("[B,4] s.square().sum()", &|| s.clone().square().sum());
        time("x.sum_dim(1).sum()", &|| x.clone().sum_dim(1).sum());
        time("x.reshape.sum_dim.sum()", &|| x.clone().reshape([1, b * b]).sum_dim(1).reshape([1]));
    });
}
