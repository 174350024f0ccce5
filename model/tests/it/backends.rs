//! The same computations on ndarray and on every other backend built (flex, wgpu): forward
//! pass, every loss term, one training step, a population's training, and a record saved on one
//! backend loaded on the other. Built with `--features flex` and/or `--features wgpu` (CI runs
//! wgpu on lavapipe, Mesa's Vulkan device on the CPU: the cases are kept small for it).
#![cfg(any(feature = "flex", feature = "wgpu"))]

use burn::module::Module;
use burn::tensor::Device;
use mtlrp_model::bench::SyntheticData;
use mtlrp_model::loss::evaluate;
use mtlrp_model::{
    train_new, Backend, Batch, Encoder, EncoderConfig, GatedConfig, LossConfig, LossWeights, LrpConfig, Population,
    Silent, TrainConfig, TERM_NAMES,
};

/// ‖a − b‖ / ‖a‖ (Euclidean): one number per compared quantity, robust to single entries
/// near zero.
fn relative_difference(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    let diff: f64 = a.iter().zip(b).map(|(x, y)| (*x as f64 - *y as f64).powi(2)).sum();
    let norm: f64 = a.iter().map(|x| (*x as f64).powi(2)).sum();
    (diff / norm.max(1e-30)).sqrt()
}

fn assert_agree(a: &[f32], b: &[f32], what: &str, other: Backend) {
    let r = relative_difference(a, b);
    let max = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
    // Printed for the record (`--nocapture`): the figures of the backend comparison.
    eprintln!("{other}: {what}: relative difference {r:.2e}, max absolute difference {max:.2e}");
    assert!(r <= 1e-4, "{what}: ndarray vs {other} relative difference {r:e}");
}

fn configs() -> [EncoderConfig; 2] {
    [
        EncoderConfig::Gated(GatedConfig::new().with_n_inputs(48).with_n_gates(3)),
        EncoderConfig::Lrp(LrpConfig::new().with_n_inputs(48).with_state_dim(4)),
    ]
}

/// Every backend built besides ndarray that starts here, each compared with ndarray.
fn others() -> Vec<Backend> {
    mtlrp_model::device::backends_to_compare().unwrap_or_else(|e| panic!("{e}"))
}

/// The devices of ndarray and `other`.
fn devices(other: Backend) -> [Device; 2] {
    let open = |b: Backend| b.open().unwrap_or_else(|e| panic!("{e}"));
    [open(Backend::Ndarray), open(other)]
}

/// One fresh encoder on ndarray and one on `other`, from the same seed and statistics.
fn encoders(config: &EncoderConfig, data: &SyntheticData, autodiff: bool, other: Backend) -> Vec<Encoder> {
    let stats = data.transitions().fit_normalization(&(0..data.rows.len()).collect::<Vec<_>>());
    devices(other).into_iter().map(|d| config.init(&stats, 7, &if autodiff { d.autodiff() } else { d })).collect()
}

fn fused(encoder: &Encoder) -> Vec<f32> {
    mtlrp_model::f32_values(encoder.valid().fused_weights())
}

#[test]
fn forward_pass_agrees() {
    let data = SyntheticData::new(2, 40, 48, 1);
    for (other, config) in others().into_iter().flat_map(|b| configs().map(|c| (b, c))) {
        let e = encoders(&config, &data, false, other);
        assert_eq!(fused(&e[0]), fused(&e[1]), "initial weights come from our own generator");
        let (s0, g0) = e[0].encode(&data.observations, 32);
        let (s1, g1) = e[1].encode(&data.observations, 32);
        assert_agree(&s0, &s1, "states", other);
        assert_agree(&g0, &g1, "gates", other);
    }
}

#[test]
fn every_loss_term_agrees() {
    let data = SyntheticData::new(2, 50, 48, 2);
    let transitions = data.transitions();
    let indices: Vec<usize> = (0..100).collect();
    for (other, config) in others().into_iter().flat_map(|b| configs().map(|c| (b, c))) {
        let values: Vec<Vec<f32>> = encoders(&config, &data, false, other)
            .iter()
            .map(|e| {
                let device = e.normalization.mean.val().device();
                let batch = Batch::of_one(&transitions, &indices, &e.normalization.stats(), &device);
                let weights = LossWeights::new(&[LossConfig::new()], config.n_gates(), &device).unwrap();
                let v = evaluate(&Population::stack(std::slice::from_ref(e)), &batch, &weights).values()[0].as_array();
                v.iter().map(|&x| x as f32).collect()
            })
            .collect();
        let names = TERM_NAMES.iter().chain(&["total"]);
        for (name, (a, b)) in names.zip(values[0].iter().zip(&values[1])) {
            assert_agree(&[*a], &[*b], name, other);
        }
    }
}

#[test]
fn one_training_step_agrees() {
    // 100 transitions and B = 100: one epoch is exactly one Adam step.
    let data = SyntheticData::new(2, 50, 48, 3);
    // Seed 7 and nothing held out: the weights and the normalisation of `encoders`.
    let train_config = TrainConfig::new().with_epochs(1).with_validation_fraction(0.0).with_seed(7);
    for (other, config) in others().into_iter().flat_map(|b| configs().map(|c| (b, c))) {
        let trained: Vec<Encoder> = devices(other)
            .iter()
            .map(|d| {
                train_new(&config, &data.transitions(), &LossConfig::new(), &train_config, d, &mut Silent).unwrap()
            })
            .map(|t| {
                assert_eq!(t.history[0].steps, 1);
                t.encoder
            })
            .collect();
        let before = fused(&encoders(&config, &data, false, other)[0]);
        let (w0, w1) = (fused(&trained[0]), fused(&trained[1]));
        assert!(relative_difference(&before, &w0) > 1e-3, "the step changed the weights");
        assert_agree(&w0, &w1, "weights after one step", other);
    }
}

#[test]
fn a_record_saved_on_one_backend_loads_on_the_other() {
    let data = SyntheticData::new(2, 40, 48, 4);
    let dir = tempfile::tempdir().unwrap();
    for (other, config) in others().into_iter().flat_map(|b| configs().map(|c| (b, c))) {
        let e = encoders(&config, &data, false, other);
        for (saved, loaded_on) in [(0, 1), (1, 0)] {
            e[saved].save(dir.path()).unwrap();
            let loaded = config.load(dir.path(), &devices(other)[loaded_on]).unwrap();
            assert_eq!(fused(&loaded), fused(&e[saved]), "the record's weights, bit for bit");
            assert_agree(
                &loaded.encode(&data.observations, 16).0,
                &e[saved].encode(&data.observations, 16).0,
                "states",
                other,
            );
        }
    }
}

#[test]
fn a_population_trains_alike_on_both_backends() {
    let data: Vec<SyntheticData> = (0..2).map(|g| SyntheticData::new(4, 30, 48, 20 + g)).collect();
    let train = TrainConfig::new().with_batch_size(40).with_epochs(2).with_validation_fraction(0.0);
    for (other, config) in others().into_iter().flat_map(|b| configs().map(|c| (b, c))) {
        let runs: Vec<Vec<f32>> = devices(other)
            .iter()
            .map(|device| {
                let groups: Vec<mtlrp_model::Group> = data
                    .iter()
                    .enumerate()
                    .map(|(g, d)| mtlrp_model::Group {
                        data: d.transitions(),
                        seed: g as u64,
                        members: (0..2).map(|k| mtlrp_model::Member::seeded(k, LossConfig::new())).collect(),
                    })
                    .collect();
                let trained = mtlrp_model::train_population(&config, &groups, &train, device, &mut Silent).unwrap();
                trained.iter().flat_map(|t| fused(&t.as_ref().unwrap().encoder)).collect()
            })
            .collect();
        assert_agree(&runs[0], &runs[1], "population weights after 2 epochs", other);
    }
}
