//! The networks: Eq. 2, gradients, where L1 reaches, records.

use crate::common::*;
use burn::module::{Module, Param};
use burn::tensor::{Tensor, TensorData};
use mtlrp_model::first_layer::loss_and_grads;
use mtlrp_model::loss::evaluate;
use mtlrp_model::{
    ndarray_autodiff_device, ndarray_device, Batch, EncoderConfig, GatedConfig, LossConfig, LossWeights, LrpConfig,
    Net, NormStats, Population, Transitions,
};

#[test]
fn eq2_matches_an_explicit_triple_loop() {
    let device = ndarray_device();
    let p = Params::random(7, 3, 2, 11);
    let plain = PlainBatch::random(5, 7, 12);
    let out = p.encoder(&device).forward(plain.inputs(&device));
    let states = to_vec(out.states);
    let gates = to_vec(out.gates);
    let log_gates = to_vec(out.log_gates);
    for (r, o) in plain.o.iter().chain(&plain.o_next).enumerate() {
        let (s, chi) = p.forward(o);
        for i in 0..2 {
            assert_close(states[r * 2 + i], s[i], 1e-5, "s_i");
        }
        for k in 0..3 {
            assert_close(gates[r * 3 + k], chi[k], 1e-5, "χ_k");
            assert_close(log_gates[r * 3 + k], chi[k].ln(), 1e-5, "log χ_k");
        }
    }
}

/// A batch of 8 transitions in which every pair set is non-empty.
fn setup(params: &Params) -> (PlainBatch, Vec<f32>, Vec<usize>) {
    let plain = PlainBatch::random(8, params.n, 3);
    let (obs, rows) = plain.interleaved();
    (plain, obs, rows)
}

fn loss_at(params: &Params, plain: &PlainBatch, obs: &[f32], rows: &[usize]) -> f64 {
    let device = ndarray_device();
    let data = Transitions {
        observations: obs,
        n_inputs: params.n,
        rows,
        actions: &plain.actions,
        rewards: &plain.rewards,
        episodes: &plain.episodes,
    };
    let model = Population::stack(&[params.encoder(&device)]);
    let idx: Vec<usize> = (0..rows.len()).collect();
    let batch = Batch::of_one(&data, &idx, &NormStats::identity(params.n), &device);
    evaluate(&model, &batch, &default_weights(1, params.t, &device)).values()[0].total
}

/// The loss `config` of `encoder` on `batch` and its gradients as the training step takes
/// them, as an encoder of gradients (see `grads_as_encoder`).
fn step_gradients(encoder: &mtlrp_model::Encoder, batch: &Batch, config: &LossConfig) -> mtlrp_model::Encoder {
    let model = Population::stack(std::slice::from_ref(encoder));
    let device = model.input_weights.val().device();
    let weights = LossWeights::new(std::slice::from_ref(config), encoder.n_gates(), &device).unwrap();
    let (_, grads) = loss_and_grads(&model, batch, &weights);
    grads_as_encoder(&model, &grads)
}

#[test]
fn loss_gradient_matches_central_finite_differences() {
    let params = Params::random(6, 3, 2, 5);
    let (plain, obs, rows) = setup(&params);
    let device = ndarray_autodiff_device();
    let data = plain.transitions(&obs, &rows);
    let idx: Vec<usize> = (0..8).collect();
    let batch = Batch::of_one(&data, &idx, &NormStats::identity(6), &device);
    let gradients = step_gradients(&params.encoder(&device), &batch, &LossConfig::new());
    let Net::Gated(net) = &gradients.net else { unreachable!() };
    let g_grad = to_vec(net.g.val());
    let w_grad = to_vec(net.gate.weight.val());
    let b_grad = to_vec(net.gate.bias.as_ref().unwrap().val());

    let h = 1e-2;
    let check = |field: &str, k: usize, analytic: f64| {
        let mut plus = params.clone();
        let mut minus = params.clone();
        let (p, m) = match field {
            "g" => (&mut plus.g, &mut minus.g),
            "w" => (&mut plus.w, &mut minus.w),
            _ => (&mut plus.b, &mut minus.b),
        };
        p[k] += h;
        m[k] -= h;
        let fd = (loss_at(&plus, &plain, &obs, &rows) - loss_at(&minus, &plain, &obs, &rows)) / (2.0 * h);
        let err = (fd - analytic).abs() / analytic.abs().max(0.05);
        assert!(err < 1e-2, "{field}[{k}]: autodiff {analytic}, finite differences {fd}");
    };
    for k in [0, 7, 13, 22, 35] {
        check("g", k, g_grad[k]);
    }
    for k in [0, 4, 9, 17] {
        check("w", k, w_grad[k]);
    }
    for (k, &grad) in b_grad.iter().enumerate() {
        check("b", k, grad);
    }
}

/// Only the L1 term, with weight 1: every other weight 0.
fn only_l1() -> LossConfig {
    LossConfig::new()
        .with_temporal(0.0)
        .with_proportionality(0.0)
        .with_causality(0.0)
        .with_repeatability(0.0)
        .with_task_coherence_weight(0.0)
        .with_l1(1.0)
}

#[test]
fn l1_reaches_g_only() {
    let params = Params::random(6, 3, 2, 8);
    let (plain, obs, rows) = setup(&params);
    let device = ndarray_autodiff_device();
    let data = plain.transitions(&obs, &rows);
    let idx: Vec<usize> = (0..8).collect();
    let batch = Batch::of_one(&data, &idx, &NormStats::fit(&obs, 6, &[0, 1, 2]), &device);
    let gradients = step_gradients(&params.encoder(&device), &batch, &only_l1());
    let Net::Gated(net) = &gradients.net else { unreachable!() };
    let signs: Vec<f64> = params.g.iter().map(|x| x.signum()).collect();
    assert_eq!(to_vec(net.g.val()), signs, "∂L1/∂G = sign(G)");
    let zero = |t: Tensor<2>| to_vec(t).iter().all(|&x| x == 0.0);
    assert!(zero(net.gate.weight.val()), "χ's weight gets no L1 gradient");
    assert!(zero(net.gate.bias.as_ref().unwrap().val().unsqueeze()), "χ's bias gets none");
}

#[test]
fn save_then_load_gives_bitwise_identical_states() {
    let device = ndarray_autodiff_device();
    let plain = PlainBatch::random(10, 12, 4);
    let (obs, _) = plain.interleaved();
    let stats = NormStats::fit(&obs, 12, &(0..20).collect::<Vec<_>>());
    for config in [
        EncoderConfig::Gated(GatedConfig::new().with_n_inputs(12).with_n_gates(4)),
        EncoderConfig::Gated(GatedConfig::new().with_n_inputs(12).with_n_gates(4).with_phi_pre(vec![6, 3])),
        EncoderConfig::Lrp(LrpConfig::new().with_n_inputs(12)),
    ] {
        let encoder = config.init(&stats, 3, &device);
        let dir = tempfile::tempdir().unwrap();
        let path = encoder.save(dir.path()).unwrap();
        assert!(path.ends_with("encoder.bpk") && path.exists());
        // Load on the plain device (inference) and on the autodiff one.
        for target in [ndarray_device(), device.clone()] {
            let loaded = config.load(dir.path(), &target).unwrap();
            assert_eq!(loaded.normalization.stats(), stats);
            assert_eq!(loaded.config(), config);
            let (s0, g0) = encoder.encode(&obs, 7);
            let (s1, g1) = loaded.encode(&obs, 7);
            assert_eq!(
                s0.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                s1.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
            assert_eq!(g0, g1);
        }
        // The same weights make the same bytes: a twin from the same seed (whose parameters
        // Burn gave other random ids) and a loaded copy saved again.
        let bytes = std::fs::read(&path).unwrap();
        for again in [config.init(&stats, 3, &device), config.load(dir.path(), &device).unwrap()] {
            let other_dir = tempfile::tempdir().unwrap();
            assert!(std::fs::read(again.save(other_dir.path()).unwrap()).unwrap() == bytes, "{config:?}");
        }
        // A record does not load into an encoder of another shape or kind.
        let other = EncoderConfig::Gated(GatedConfig::new().with_n_inputs(12).with_n_gates(5));
        assert!(other.load(dir.path(), &device).is_err());
        let other_phi_pre =
            EncoderConfig::Gated(GatedConfig::new().with_n_inputs(12).with_n_gates(4).with_phi_pre(vec![6]));
        assert!(other_phi_pre.load(dir.path(), &device).is_err(), "{config:?} loaded as {other_phi_pre:?}");
        assert!(config.load(&dir.path().join("missing"), &device).is_err());
    }
}

#[test]
fn same_seed_same_weights() {
    let device = ndarray_device();
    let config = EncoderConfig::Gated(GatedConfig::new().with_n_inputs(10));
    let a = config.init(&NormStats::identity(10), 9, &device);
    let b = config.init(&NormStats::identity(10), 9, &device);
    let x = Tensor::<2>::from_data(TensorData::new(vec![0.3f32; 20], [2, 10]), &device);
    assert_eq!(to_vec(a.forward(x.clone()).states), to_vec(b.forward(x).states));
    assert_eq!(a.num_params(), 10 * 5 + 5 + 5 * 2 * 10 + 10 + 1);
}

/// Gives every bias of a gated network (χ_pre's and φ_pre's) non-zero values, so that tests
/// see them (they start at zero).
fn randomise_biases(encoder: &mut mtlrp_model::Encoder, seed: u64) {
    let Net::Gated(net) = &mut encoder.net else { unreachable!() };
    let device = net.g.val().device();
    let mut state = seed;
    let mut values = |n: usize| -> Param<Tensor<1>> {
        let v: Vec<f32> = (0..n)
            .map(|_| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((state >> 40) as f32 / (1u64 << 24) as f32) - 0.5
            })
            .collect();
        Param::from_data(TensorData::new(v, [n]), &device)
    };
    let layers = std::iter::once(&mut net.gate).chain(net.phi_pre.iter_mut());
    for layer in layers {
        let n = layer.bias.as_ref().unwrap().val().dims()[0];
        layer.bias = Some(values(n));
    }
}

/// Eq. 2 with φ_pre one shared linear layer or a small MLP (Linear, ReLU, Linear), against
/// loops over the module's own weights; and, for the linear φ_pre, the weights φ has on the
/// pixels (G · W₁ᵀ, what Fig. 6 draws).
#[test]
fn eq2_with_a_phi_pre_matches_explicit_loops() {
    let device = ndarray_device();
    let (n, t, m) = (7, 3, 2);
    for widths in [vec![6], vec![5, 4]] {
        let config =
            EncoderConfig::Gated(GatedConfig::new().with_n_inputs(n).with_n_gates(t).with_phi_pre(widths.clone()));
        let mut encoder = config.init(&NormStats::identity(n), 4, &device);
        randomise_biases(&mut encoder, 3);
        assert_eq!(encoder.config(), config, "the shape, φ_pre included, reads back from the module");
        let Net::Gated(net) = &encoder.net else { unreachable!() };
        let bias = |l: &burn::nn::Linear| to_vec(l.bias.as_ref().unwrap().val());
        let gate = (to_vec(net.gate.weight.val()), bias(&net.gate));
        let layers: Vec<(Vec<f64>, Vec<f64>)> = net.phi_pre.iter().map(|l| (to_vec(l.weight.val()), bias(l))).collect();
        let g = to_vec(net.g.val());
        let f = *widths.last().unwrap();
        // A layer y = x W + b with W stored [in, out].
        let linear = |x: &[f64], (w, b): &(Vec<f64>, Vec<f64>)| -> Vec<f64> {
            let out = b.len();
            (0..out).map(|j| b[j] + x.iter().enumerate().map(|(i, xi)| xi * w[i * out + j]).sum::<f64>()).collect()
        };
        let plain = PlainBatch::random(4, n, 9);
        let out = encoder.forward(plain.inputs(&device));
        let (states, gates) = (to_vec(out.states), to_vec(out.gates));
        for (r, o) in plain.o.iter().chain(&plain.o_next).enumerate() {
            let logits = linear(o, &gate);
            let z: f64 = logits.iter().map(|l| l.exp()).sum();
            let chi: Vec<f64> = logits.iter().map(|l| l.exp() / z).collect();
            let mut features = o.clone();
            for (k, layer) in layers.iter().enumerate() {
                if k > 0 {
                    features.iter_mut().for_each(|h| *h = h.max(0.0));
                }
                features = linear(&features, layer);
            }
            for i in 0..m {
                let s: f64 =
                    (0..t).map(|k| chi[k] * (0..f).map(|j| g[(k * m + i) * f + j] * features[j]).sum::<f64>()).sum();
                assert_close(states[r * m + i], s, 1e-5, "s_i");
            }
            for k in 0..t {
                assert_close(gates[r * t + k], chi[k], 1e-5, "χ_k");
            }
        }
        match net.linear_phi_weights() {
            Some(w) => {
                assert_eq!(widths.len(), 1, "only a linear φ_pre has weights on the pixels");
                let (w, w1) = (to_vec(w), &layers[0].0);
                for (k, i, p) in (0..t).flat_map(|k| (0..m).flat_map(move |i| (0..n).map(move |p| (k, i, p)))) {
                    let want: f64 = (0..f).map(|j| g[(k * m + i) * f + j] * w1[p * f + j]).sum();
                    assert_close(w[(k * m + i) * n + p], want, 1e-5, "(G · W₁ᵀ)[k, i, p]");
                }
            }
            None => assert_eq!(widths.len(), 2, "a φ_pre with a ReLU has none"),
        }
    }
}

/// With a φ_pre, L1 reaches its weights too (they are φ's), but not its biases.
#[test]
fn l1_reaches_phi_pre_weights_but_not_biases() {
    let device = ndarray_autodiff_device();
    let plain = PlainBatch::random(6, 8, 2);
    let (obs, rows) = plain.interleaved();
    let data = plain.transitions(&obs, &rows);
    let config = EncoderConfig::Gated(GatedConfig::new().with_n_inputs(8).with_n_gates(3).with_phi_pre(vec![4]));
    let mut encoder = config.init(&NormStats::identity(8), 1, &device);
    // Non-zero biases: a bias at 0 would get no L1 gradient even if L1 reached it.
    randomise_biases(&mut encoder, 5);
    let batch = Batch::of_one(&data, &(0..6).collect::<Vec<_>>(), &NormStats::identity(8), &device);
    let gradients = step_gradients(&encoder, &batch, &only_l1());
    let (Net::Gated(net), Net::Gated(grad)) = (&encoder.net, &gradients.net) else { unreachable!() };
    let signs: Vec<f64> = to_vec(net.phi_pre[0].weight.val()).iter().map(|x| x.signum()).collect();
    assert_eq!(to_vec(grad.phi_pre[0].weight.val()), signs, "∂L1/∂W_pre = sign(W_pre)");
    let bias = to_vec(grad.phi_pre[0].bias.as_ref().unwrap().val());
    assert!(bias.iter().all(|&x| x == 0.0), "φ_pre's bias gets no L1 gradient");
    let g_signs: Vec<f64> = to_vec(net.g.val()).iter().map(|x| x.signum()).collect();
    assert_eq!(to_vec(grad.g.val()), g_signs, "∂L1/∂G = sign(G)");
}
