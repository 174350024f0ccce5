//! Each loss term against numbers worked out by hand / by plain f64 loops.

use crate::common::*;
use burn::tensor::{Device, Tensor, TensorData};
use mtlrp_model::pairs::{ActionPairs, PairMasks};
use mtlrp_model::priors::robotic_priors;
use mtlrp_model::task_coherence::task_coherence as tc;
use mtlrp_model::{loss_terms, ndarray_device, Batch, LossConfig};

fn t2(rows: &[[f64; 2]]) -> Tensor<2> {
    let v: Vec<f32> = rows.iter().flatten().map(|&x| x as f32).collect();
    Tensor::from_data(TensorData::new(v, [rows.len(), 2]), &ndarray_device())
}

const S: [[f64; 2]; 4] = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]];
const S1: [[f64; 2]; 4] = [[0.5, 0.0], [1.0, 1.0], [0.0, 1.0], [2.0, 1.0]];

/// The masks of a batch with its same-action pairs in each of the two forms, listed and
/// `[B, B]`, whichever `ActionPairs::new` would choose.
fn both_forms(actions: &[i64], rewards: &[f32], episodes: &[i64], device: &Device) -> [PairMasks; 2] {
    let with =
        |same_action: ActionPairs| PairMasks { same_action, ..PairMasks::new(actions, rewards, episodes, device) };
    [with(ActionPairs::listed(actions, rewards, device)), with(ActionPairs::masks(actions, rewards, device))]
}

#[test]
fn robotic_priors_match_hand_values() {
    // Δs = (0.5,0), (0,1), (0,0), (1,0); transitions 0, 1, 3 share action 0.
    for masks in both_forms(&[0, 0, 1, 0], &[1.0, 2.0, 0.0, 1.0], &[0, 0, 1, 1], &ndarray_device()) {
        let form = if matches!(masks.same_action, ActionPairs::Listed(_)) { "listed" } else { "masks" };
        let p = robotic_priors(t2(&S), t2(&S1), &masks, 1e-10);
        let e1 = (-1.0f64).exp();
        let e2 = (-2.0f64).exp();
        // (0.25 + 1 + 0 + 1) / 4
        assert_close(scalar(p.temporal.clone()), 0.5625, 1e-6, "temporal");
        // ‖Δs‖ = 0.5, 1, 1 on the 6 ordered same-action pairs: 4 · 0.25 / 6
        assert_close(scalar(p.proportionality.clone()), 1.0 / 6.0, 1e-6, &format!("proportionality, {form}"));
        // same action, other reward: (0,1), (1,0), (1,3), (3,1), all at ‖s_j − s_i‖² = 1
        assert_close(scalar(p.causality.clone()), e1, 1e-6, &format!("causality, {form}"));
        // (0,1): e⁻¹·1.25, (0,3): e⁻²·0.25, (1,3): e⁻¹·2, each twice, over 6 pairs
        let rep = (1.25 * e1 + 0.25 * e2 + 2.0 * e1) / 3.0;
        assert_close(scalar(p.repeatability.clone()), rep, 1e-6, &format!("repeatability, {form}"));

        // The same numbers from the f64 loop reference.
        let v = |x: &[[f64; 2]; 4]| x.iter().map(|r| r.to_vec()).collect::<Vec<_>>();
        let want = priors(&v(&S), &v(&S1), &[0, 0, 1, 0], &[1.0, 2.0, 0.0, 1.0]);
        let got = [p.temporal, p.proportionality, p.causality, p.repeatability].map(scalar);
        for k in 0..4 {
            assert_close(got[k], want[k], 1e-6, &format!("prior {k} vs loop, {form}"));
        }
    }
}

#[test]
fn task_coherence_matches_hand_values() {
    let chi: [[f64; 2]; 3] = [[0.9, 0.1], [0.8, 0.2], [0.1, 0.9]];
    let log_chi: Vec<[f64; 2]> = chi.iter().map(|r| [r[0].ln(), r[1].ln()]).collect();
    let masks = PairMasks::new(&[0, 1, 2], &[0.0; 3], &[7, 7, 9], &ndarray_device());
    let terms = tc(t2(&chi), t2(&log_chi), &masks);
    // consistency over (0,1), (1,0): H(p0,p1) = −(.9 ln .8 + .1 ln .2), H(p1,p0) = −(.8 ln .9 + .2 ln .1)
    let h01 = -(0.9 * 0.8f64.ln() + 0.1 * 0.2f64.ln());
    let h10 = -(0.8 * 0.9f64.ln() + 0.2 * 0.1f64.ln());
    assert_close(h01, 0.361_773, 1e-5, "hand H(p0,p1)");
    assert_close(scalar(terms.consistency), (h01 + h10) / 2.0, 1e-6, "consistency");
    // separation over the 4 ordered pairs between episodes 7 and 9
    let v: Vec<Vec<f64>> = chi.iter().map(|r| r.to_vec()).collect();
    let want = task_coherence(&v, &[7, 7, 9]);
    let h = |i: usize, j: usize| cross_entropy(&v[i], &v[j]);
    let sep = [(0, 2), (2, 0), (1, 2), (2, 1)].iter().map(|&(i, j)| (-h(i, j)).exp()).sum::<f64>() / 4.0;
    assert_close(want[1], sep, 1e-12, "loop reference");
    assert_close(scalar(terms.separation), sep, 1e-6, "separation");
}

#[test]
fn terms_without_qualifying_pairs_are_zero_not_nan() {
    // All actions differ (no proportionality/causality/repeatability pair) and all
    // transitions share one episode (no separation pair).
    let masks = PairMasks::new(&[0, 1, 2, 3], &[1.0, 2.0, 3.0, 4.0], &[5; 4], &ndarray_device());
    let p = robotic_priors(t2(&S), t2(&S1), &masks, 1e-10);
    for (name, t) in [("prop", p.proportionality), ("caus", p.causality), ("rep", p.repeatability)] {
        assert_eq!(scalar(t), 0.0, "{name}");
    }
    let chi = [[0.5, 0.5]; 4];
    let log_chi = [[0.5f64.ln(); 2]; 4];
    assert_eq!(scalar(tc(t2(&chi), t2(&log_chi), &masks).separation), 0.0);
    // Every transition in its own episode: no consistency pair.
    let masks = PairMasks::new(&[0; 4], &[0.0; 4], &[0, 1, 2, 3], &ndarray_device());
    assert_eq!(scalar(tc(t2(&chi), t2(&log_chi), &masks).consistency), 0.0);
    // Same action, same reward everywhere: causality has no pair either.
    let p = robotic_priors(t2(&S), t2(&S1), &masks, 1e-10);
    assert_eq!(scalar(p.causality), 0.0);
}

#[test]
fn a_zero_state_change_keeps_finite_terms_and_gradients() {
    let device = ndarray_device().autodiff();
    for masks in both_forms(&[0; 4], &[0.0; 4], &[0; 4], &device) {
        let s = t2(&S).autodiff().require_grad();
        let p = robotic_priors(s.clone(), s.clone(), &masks, 1e-10);
        let total = p.temporal + p.proportionality + p.causality + p.repeatability;
        let grads = total.backward();
        let g = to_vec(s.grad(&grads).unwrap());
        assert!(g.iter().all(|x| x.is_finite()), "{g:?}");
    }
}

#[test]
fn whole_loss_matches_the_f64_reference() {
    let device = ndarray_device();
    let params = Params::random(6, 3, 2, 1);
    let plain = PlainBatch::random(8, 6, 2);
    let (obs, rows) = plain.interleaved();
    let data = plain.transitions(&obs, &rows);
    let encoder = params.encoder(&device);
    let indices: Vec<usize> = (0..8).collect();
    let batch = Batch::gather(&data, &indices, &encoder.normalization.stats(), &device);
    let terms = loss_terms(&encoder, &batch, &LossConfig::new());
    let (want, want_total) = full_loss(&params, &plain);
    let got = terms.values();
    let got_terms = got.as_array();
    for (k, name) in mtlrp_model::TERM_NAMES.iter().enumerate() {
        assert!(want[k] != 0.0, "{name} should have pairs in this batch");
        assert_close(got_terms[k], want[k], 1e-5, name);
    }
    assert_close(got.total, want_total, 1e-5, "total");
}

#[test]
fn listed_pairs_and_masks_give_the_loop_reference_and_the_same_gradient() {
    // 12 transitions, 3 actions, random states: both forms of the same-action pairs.
    let device = ndarray_device().autodiff();
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(5);
    let mut draw = |n: usize| (0..n).map(|_| rand::RngExt::random::<f64>(&mut rng) * 2.0 - 1.0).collect::<Vec<_>>();
    let (s, s1) = (draw(24), draw(24));
    let actions: Vec<i64> = (0..12).map(|i| (i * 5 % 3) as i64).collect();
    let rewards: Vec<f32> = (0..12).map(|i| (i % 2) as f32).collect();
    let rows = |v: &[f64]| v.chunks(2).map(|r| r.to_vec()).collect::<Vec<_>>();
    let want = priors(&rows(&s), &rows(&s1), &actions, &rewards);
    let tensor = |v: &[f64]| {
        let v: Vec<f32> = v.iter().map(|&x| x as f32).collect();
        Tensor::<2>::from_data(TensorData::new(v, [12, 2]), &device).require_grad()
    };

    let mut gradients = Vec::new();
    for (masks, listed) in both_forms(&actions, &rewards, &[0; 12], &device).into_iter().zip([true, false]) {
        let (s, s1) = (tensor(&s), tensor(&s1));
        let p = robotic_priors(s.clone(), s1.clone(), &masks, 1e-10);
        let got = [p.temporal, p.proportionality, p.causality, p.repeatability];
        for k in 0..4 {
            assert_close(scalar(got[k].clone()), want[k], 1e-5, &format!("term {k}, listed {listed}"));
        }
        let total = Tensor::cat(got.to_vec(), 0).sum();
        let grads = total.backward();
        gradients.push([to_vec(s.grad(&grads).unwrap()), to_vec(s1.grad(&grads).unwrap())].concat());
    }
    let scale = gradients[0].iter().fold(0.0f64, |m, g| m.max(g.abs()));
    assert!(scale > 1e-3, "the priors should depend on s: {scale}");
    for (a, b) in gradients[0].iter().zip(&gradients[1]) {
        assert_close(*a, *b, 1e-5 * scale, "gradient, listed pairs vs masks");
    }
}

#[test]
fn few_same_action_pairs_are_listed_and_many_are_masks() {
    let device = ndarray_device();
    let rewards = [0.0f32; 100];
    // Ten actions in turn: 450 of the 4 950 pairs (9 %) share one.
    let varied: Vec<i64> = (0..100).map(|i| i % 10).collect();
    match ActionPairs::new(&varied, &rewards, &device) {
        ActionPairs::Listed(pairs) => assert_eq!(pairs.count, 450),
        ActionPairs::Masks { .. } => panic!("9 % of pairs should be listed"),
    }
    // Two actions: 2 450 pairs (49 %).
    let two: Vec<i64> = (0..100).map(|i| i % 2).collect();
    match ActionPairs::new(&two, &rewards, &device) {
        ActionPairs::Masks { same_action, .. } => assert_eq!(same_action.count, 2 * 2450),
        ActionPairs::Listed(_) => panic!("49 % of pairs should be masks"),
    }
}
