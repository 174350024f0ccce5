//! Each loss term against numbers worked out by hand / by plain f64 loops, in both forms of
//! the same-action pairs.

use crate::common::*;
use burn::tensor::{Device, Tensor, TensorData};
use mtlrp_model::pairs::{PairColumns, PairForm, PairSets};
use mtlrp_model::priors::robotic_priors;
use mtlrp_model::task_coherence::task_coherence as tc;
use mtlrp_model::{ndarray_device, Batch, Population};

/// Rows of one member's states as `[1, 1, B, 2]`.
fn t4(rows: &[[f64; 2]]) -> Tensor<4> {
    let v: Vec<f32> = rows.iter().flatten().map(|&x| x as f32).collect();
    Tensor::from_data(TensorData::new(v, [1, 1, rows.len(), 2]), &ndarray_device())
}

const S: [[f64; 2]; 4] = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]];
const S1: [[f64; 2]; 4] = [[0.5, 0.0], [1.0, 1.0], [0.0, 1.0], [2.0, 1.0]];

fn columns(actions: &[i64], rewards: &[f32], episodes: &[i64]) -> PairColumns {
    PairColumns { actions: actions.to_vec(), rewards: rewards.to_vec(), episodes: episodes.to_vec() }
}

/// The pair sets of one batch in `form`.
fn pairs(actions: &[i64], rewards: &[f32], episodes: &[i64], form: PairForm, device: &Device) -> PairSets {
    PairSets::new(&[columns(actions, rewards, episodes)], form, device)
}

/// The pair sets of a batch with its same-action pairs listed, and as `[B, B]` masks.
fn both_forms(actions: &[i64], rewards: &[f32], episodes: &[i64], device: &Device) -> [(PairSets, &'static str); 2] {
    [
        (pairs(actions, rewards, episodes, PairForm::Listed, device), "listed"),
        (pairs(actions, rewards, episodes, PairForm::Masks, device), "masks"),
    ]
}

#[test]
fn robotic_priors_match_hand_values() {
    // Δs = (0.5,0), (0,1), (0,0), (1,0); transitions 0, 1, 3 share action 0.
    for (sets, form) in both_forms(&[0, 0, 1, 0], &[1.0, 2.0, 0.0, 1.0], &[0, 0, 1, 1], &ndarray_device()) {
        let p = to_vec(robotic_priors(t4(&S), t4(&S1), &sets, 1e-10));
        let e1 = (-1.0f64).exp();
        let e2 = (-2.0f64).exp();
        // (0.25 + 1 + 0 + 1) / 4
        assert_close(p[0], 0.5625, 1e-6, "temporal");
        // ‖Δs‖ = 0.5, 1, 1 on the 6 ordered same-action pairs: 4 · 0.25 / 6
        assert_close(p[1], 1.0 / 6.0, 1e-6, &format!("proportionality, {form}"));
        // same action, other reward: (0,1), (1,0), (1,3), (3,1), all at ‖s_j − s_i‖² = 1
        assert_close(p[2], e1, 1e-6, &format!("causality, {form}"));
        // (0,1): e⁻¹·1.25, (0,3): e⁻²·0.25, (1,3): e⁻¹·2, each twice, over 6 pairs
        let rep = (1.25 * e1 + 0.25 * e2 + 2.0 * e1) / 3.0;
        assert_close(p[3], rep, 1e-6, &format!("repeatability, {form}"));

        // The same numbers from the f64 loop reference.
        let v = |x: &[[f64; 2]; 4]| x.iter().map(|r| r.to_vec()).collect::<Vec<_>>();
        let want = priors(&v(&S), &v(&S1), &[0, 0, 1, 0], &[1.0, 2.0, 0.0, 1.0]);
        for k in 0..4 {
            assert_close(p[k], want[k], 1e-6, &format!("prior {k} vs loop, {form}"));
        }
    }
}

#[test]
fn task_coherence_matches_hand_values() {
    let chi: [[f64; 2]; 3] = [[0.9, 0.1], [0.8, 0.2], [0.1, 0.9]];
    let log_chi: Vec<[f64; 2]> = chi.iter().map(|r| [r[0].ln(), r[1].ln()]).collect();
    let sets = pairs(&[0, 1, 2], &[0.0; 3], &[7, 7, 9], PairForm::Auto, &ndarray_device());
    let [consistency, separation] = tc(t4(&chi), t4(&log_chi), &sets).map(scalar4);
    // consistency over (0,1), (1,0): H(p0,p1) = −(.9 ln .8 + .1 ln .2), H(p1,p0) = −(.8 ln .9 + .2 ln .1)
    let h01 = -(0.9 * 0.8f64.ln() + 0.1 * 0.2f64.ln());
    let h10 = -(0.8 * 0.9f64.ln() + 0.2 * 0.1f64.ln());
    assert_close(h01, 0.361_773, 1e-5, "hand H(p0,p1)");
    assert_close(consistency, (h01 + h10) / 2.0, 1e-6, "consistency");
    // separation over the 4 ordered pairs between episodes 7 and 9
    let v: Vec<Vec<f64>> = chi.iter().map(|r| r.to_vec()).collect();
    let want = task_coherence(&v, &[7, 7, 9]);
    let h = |i: usize, j: usize| cross_entropy(&v[i], &v[j]);
    let sep = [(0, 2), (2, 0), (1, 2), (2, 1)].iter().map(|&(i, j)| (-h(i, j)).exp()).sum::<f64>() / 4.0;
    assert_close(want[1], sep, 1e-12, "loop reference");
    assert_close(separation, sep, 1e-6, "separation");
}

#[test]
fn terms_without_qualifying_pairs_are_zero_not_nan() {
    let device = ndarray_device();
    let chi = [[0.5, 0.5]; 4];
    let log_chi = [[0.5f64.ln(); 2]; 4];
    // All actions differ (no proportionality/causality/repeatability pair) and all
    // transitions share one episode (no separation pair).
    for (sets, form) in both_forms(&[0, 1, 2, 3], &[1.0, 2.0, 3.0, 4.0], &[5; 4], &device) {
        let p = to_vec(robotic_priors(t4(&S), t4(&S1), &sets, 1e-10));
        assert_eq!(p[1..], [0.0; 3], "proportionality, causality, repeatability, {form}");
        assert_eq!(scalar4(tc(t4(&chi), t4(&log_chi), &sets)[1].clone()), 0.0, "separation");
    }
    // Every transition in its own episode: no consistency pair. Same action, same reward
    // everywhere: causality has no pair either.
    for (sets, form) in both_forms(&[0; 4], &[0.0; 4], &[0, 1, 2, 3], &device) {
        assert_eq!(scalar4(tc(t4(&chi), t4(&log_chi), &sets)[0].clone()), 0.0, "consistency");
        let p = to_vec(robotic_priors(t4(&S), t4(&S1), &sets, 1e-10));
        assert_eq!(p[2], 0.0, "causality, {form}");
    }
}

#[test]
fn a_zero_state_change_keeps_finite_terms_and_gradients() {
    let device = ndarray_device().autodiff();
    for (sets, form) in both_forms(&[0; 4], &[0.0; 4], &[0; 4], &device) {
        let s = t4(&S).autodiff().require_grad();
        let grads = robotic_priors(s.clone(), s.clone(), &sets, 1e-10).sum().backward();
        let g = to_vec(s.grad(&grads).unwrap());
        assert!(g.iter().all(|x| x.is_finite()), "{form}: {g:?}");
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
    let batch = Batch::of_one(&data, &indices, &encoder.normalization.stats(), &device);
    let model = Population::stack(&[encoder]);
    let got = mtlrp_model::loss::evaluate(&model, &batch, &default_weights(1, 3, &device)).values()[0];
    let (want, want_total) = full_loss(&params, &plain);
    let got_terms = got.as_array();
    for (k, name) in mtlrp_model::TERM_NAMES.iter().enumerate() {
        assert!(want[k] != 0.0, "{name} should have pairs in this batch");
        assert_close(got_terms[k], want[k], 1e-5, name);
    }
    assert_close(got.total, want_total, 1e-5, "total");
}

/// 12 transitions of 3 actions, random states `[1, 1, 12, 2]` twice, and the loop reference
/// of their priors.
fn random_priors_case() -> (Vec<i64>, Vec<f32>, [Vec<f64>; 2], [f64; 4]) {
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(5);
    let mut draw = |n: usize| (0..n).map(|_| rand::RngExt::random::<f64>(&mut rng) * 2.0 - 1.0).collect::<Vec<_>>();
    let (s, s1) = (draw(24), draw(24));
    let actions: Vec<i64> = (0..12).map(|i| (i * 5 % 3) as i64).collect();
    let rewards: Vec<f32> = (0..12).map(|i| (i % 2) as f32).collect();
    let rows = |v: &[f64]| v.chunks(2).map(|r| r.to_vec()).collect::<Vec<_>>();
    let want = priors(&rows(&s), &rows(&s1), &actions, &rewards);
    (actions, rewards, [s, s1], want)
}

fn states(v: &[f64], g: usize, device: &Device) -> Tensor<4> {
    let v: Vec<f32> = v.iter().map(|&x| x as f32).collect();
    let b = v.len() / 2 / g;
    Tensor::<4>::from_data(TensorData::new(v, [g, 1, b, 2]), device).require_grad()
}

#[test]
fn listed_pairs_and_masks_give_the_loop_reference_and_the_same_gradient() {
    let device = ndarray_device().autodiff();
    let (actions, rewards, [s, s1], want) = random_priors_case();
    let mut gradients = Vec::new();
    for (sets, form) in both_forms(&actions, &rewards, &[0; 12], &device) {
        let (s, s1) = (states(&s, 1, &device), states(&s1, 1, &device));
        let got = robotic_priors(s.clone(), s1.clone(), &sets, 1e-10);
        for (k, value) in to_vec(got.clone()).into_iter().enumerate() {
            assert_close(value, want[k], 1e-5, &format!("term {k}, {form}"));
        }
        let grads = got.sum().backward();
        gradients.push([to_vec(s.grad(&grads).unwrap()), to_vec(s1.grad(&grads).unwrap())].concat());
    }
    let scale = gradients[0].iter().fold(0.0f64, |m, g| m.max(g.abs()));
    assert!(scale > 1e-3, "the priors should depend on s: {scale}");
    for (a, b) in gradients[0].iter().zip(&gradients[1]) {
        assert_close(*a, *b, 1e-5 * scale, "gradient, listed pairs vs masks");
    }
}

/// A group's terms come from its own form, whatever the forms of the other groups of its
/// batch: bit for bit, in value and in gradient.
#[test]
fn a_group_in_either_form_gives_its_own_bits_beside_a_group_in_the_other() {
    let device = ndarray_device().autodiff();
    let (_, _, [s, s1], _) = random_priors_case();
    // By the rule, at B = 12: six actions give 6 of the 66 pairs, listed; two give 30, masks.
    let actions: Vec<i64> = (0..12).map(|i| i % 6).collect();
    let two: Vec<i64> = (0..12).map(|i| i % 2).collect();
    let rewards: Vec<f32> = (0..12).map(|i| (i / 6) as f32).collect();
    let alone = |a: &[i64], s: &[f64], s1: &[f64]| {
        let sets = pairs(a, &rewards, &[0; 12], PairForm::Auto, &device);
        let (s, s1) = (states(s, 1, &device), states(s1, 1, &device));
        let terms = robotic_priors(s.clone(), s1.clone(), &sets, 1e-10);
        let grads = terms.clone().sum().backward();
        let g = [to_vec(s.grad(&grads).unwrap()), to_vec(s1.grad(&grads).unwrap())].concat();
        (to_vec(terms), g)
    };
    let (listed_alone, masks_alone) = (alone(&actions, &s, &s1), alone(&two, &s1, &s));
    let groups = [columns(&actions, &rewards, &[0; 12]), columns(&two, &rewards, &[0; 12])];
    let sets = PairSets::new(&groups, PairForm::Auto, &device);
    assert!(sets.listed.is_some() && sets.masks.is_some(), "one group in each form");
    let both_s = states(&[s.clone(), s1.clone()].concat(), 2, &device);
    let both_s1 = states(&[s1, s].concat(), 2, &device);
    let terms = robotic_priors(both_s.clone(), both_s1.clone(), &sets, 1e-10);
    let grads = terms.clone().sum().backward();
    let (gs, gs1) = (to_vec(both_s.grad(&grads).unwrap()), to_vec(both_s1.grad(&grads).unwrap()));
    let values = to_vec(terms); // [2, 1, 1, 4]
    for (g, (want_terms, want_grads)) in [listed_alone, masks_alone].into_iter().enumerate() {
        assert_eq!(values[g * 4..(g + 1) * 4], want_terms, "group {g}'s terms");
        let got_grads = [&gs[g * 24..(g + 1) * 24], &gs1[g * 24..(g + 1) * 24]].concat();
        assert_eq!(got_grads, want_grads, "group {g}'s gradients");
    }
}

#[test]
fn few_same_action_pairs_are_listed_and_many_are_masks() {
    let device = ndarray_device();
    let rewards = [0.0f32; 100];
    let nonzero = |t: Tensor<4>| to_vec(t).iter().filter(|&&w| w != 0.0).count();
    // Ten actions in turn: 450 of the 4 950 pairs (9 %) share one.
    let varied: Vec<i64> = (0..100).map(|i| i % 10).collect();
    let sets = pairs(&varied, &rewards, &[0; 100], PairForm::Auto, &device);
    assert!(sets.masks.is_none(), "9 % of pairs should be listed");
    assert_eq!(nonzero(sets.listed.expect("listed").weights), 2 * 450, "two same-action weights per pair");
    // Two actions: 2 450 pairs (49 %), both orders in the mask.
    let two: Vec<i64> = (0..100).map(|i| i % 2).collect();
    let sets = pairs(&two, &rewards, &[0; 100], PairForm::Auto, &device);
    assert!(sets.listed.is_none(), "49 % of pairs should be masks");
    assert_eq!(nonzero(sets.masks.expect("masks").same_action.weights), 2 * 2450);
}
