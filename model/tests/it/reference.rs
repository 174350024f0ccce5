//! mtlrp's loss against the JAX reference of the benchmarks (`bench/reference/jax_mtlrp.py`):
//! the same batch and weights give the same terms and the same gradient. The fixture is
//! written by `jax_mtlrp.py fixture --batch 32` (see `bench/reference/README.md`).

use burn::tensor::{Tensor, TensorData};
use mtlrp_model::first_layer::loss_and_grads;
use mtlrp_model::loss::evaluate;
use mtlrp_model::{
    ndarray_autodiff_device, ndarray_device, Batch, Net, NormStats, Population, Transitions, TERM_NAMES,
};
use ndarray::ArrayD;
use ndarray_npy::NpzReader;

use crate::common::{default_weights, grads_as_encoder, to_vec};

const FIXTURE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../bench/reference/mtlrp_batch.npz");

struct Reference {
    npz: NpzReader<std::fs::File>,
}

impl Reference {
    fn open() -> Self {
        let file = std::fs::File::open(FIXTURE).unwrap_or_else(|e| panic!("{FIXTURE}: {e}"));
        Self { npz: NpzReader::new(file).unwrap() }
    }

    fn f32(&mut self, name: &str) -> ArrayD<f32> {
        self.npz.by_name(name).unwrap_or_else(|e| panic!("{FIXTURE}: {name}: {e}"))
    }

    fn i64(&mut self, name: &str) -> Vec<i64> {
        let a: ArrayD<i64> = self.npz.by_name(name).unwrap_or_else(|e| panic!("{FIXTURE}: {name}: {e}"));
        a.into_iter().collect()
    }

    fn f64(&mut self, name: &str) -> Vec<f64> {
        let a: ArrayD<f64> = self.npz.by_name(name).unwrap_or_else(|e| panic!("{FIXTURE}: {name}: {e}"));
        a.into_iter().collect()
    }
}

fn tensor<const D: usize>(a: ArrayD<f32>, device: &burn::tensor::Device) -> Tensor<D> {
    let shape: Vec<usize> = a.shape().to_vec();
    Tensor::from_data(TensorData::new(a.into_iter().collect::<Vec<_>>(), shape), device)
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

#[test]
fn the_loss_and_its_gradient_are_the_jax_references() {
    let mut reference = Reference::open();
    let (o, o1) = (reference.f32("o"), reference.f32("o1"));
    let (b, n) = (o.shape()[0], o.shape()[1]);
    // o_t and o_{t+1} as consecutive rows, as a dataset holds them.
    let mut observations = Vec::with_capacity(2 * b * n);
    for i in 0..b {
        observations.extend(o.index_axis(ndarray::Axis(0), i).iter());
        observations.extend(o1.index_axis(ndarray::Axis(0), i).iter());
    }
    let rows: Vec<usize> = (0..b).map(|i| 2 * i).collect();
    let (actions, episodes) = (reference.i64("a"), reference.i64("e"));
    let rewards: Vec<f32> = reference.f32("r").into_iter().collect();
    let data = Transitions {
        observations: &observations,
        n_inputs: n,
        rows: &rows,
        actions: &actions,
        rewards: &rewards,
        episodes: &episodes,
    };
    let want = reference.f64("terms");

    let device = ndarray_autodiff_device();
    let w_chi = tensor::<2>(reference.f32("w_chi"), &device); // [T, N]
    let t = w_chi.dims()[0];
    let gate = burn::nn::Linear {
        weight: burn::module::Param::from_tensor(w_chi.transpose()),
        bias: Some(burn::module::Param::from_tensor(tensor::<1>(reference.f32("b_chi"), &device))),
    };
    let g = burn::module::Param::from_tensor(tensor::<3>(reference.f32("G"), &device));
    let encoder = mtlrp_model::Encoder {
        normalization: mtlrp_model::Normalization::new(&NormStats::identity(n), &device),
        net: Net::Gated(mtlrp_model::Gated { gate, g, phi_pre: Vec::new() }),
    };
    let model = Population::stack(&[encoder]);
    let indices: Vec<usize> = (0..b).collect();
    let batch = Batch::of_one(&data, &indices, &NormStats::identity(n), &device);
    let weights = default_weights(1, t, &device);

    let got = evaluate(&model, &batch, &default_weights(1, t, &ndarray_device())).values()[0].as_array();
    for (k, name) in TERM_NAMES.iter().chain(&["total"]).enumerate() {
        let err = (got[k] - want[k]).abs() / want[k].abs().max(1e-3);
        assert!(err < 1e-5, "{name}: mtlrp {} against JAX {} (rel err {err:.1e})", got[k], want[k]);
    }

    let (_, grads) = loss_and_grads(&model, &batch, &weights);
    let Net::Gated(grad) = grads_as_encoder(&model, &grads).net else { unreachable!() };
    let pairs = [
        ("χ's weight", to_vec(grad.gate.weight.val().transpose()), reference.f32("grad_w_chi")),
        ("χ's bias", to_vec(grad.gate.bias.unwrap().val()), reference.f32("grad_b_chi")),
        ("G", to_vec(grad.g.val()), reference.f32("grad_G")),
    ];
    for (what, got, want) in pairs {
        let want: Vec<f64> = want.into_iter().map(f64::from).collect();
        let scale = want.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(scale > 0.0, "{what}: the reference has a gradient");
        let diff = max_abs_diff(&got, &want);
        assert!(diff <= 1e-4 * scale, "{what}: gradients differ by {diff:.2e} (scale {scale:.2e})");
    }
}
