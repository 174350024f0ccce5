//! Populations: R encoders trained in one graph give each member what it would get alone.

use burn::module::Module;
use burn::tensor::Device;
use mtlrp_model::bench::SyntheticData;
use mtlrp_model::first_layer::{loss_and_grads, loss_and_grads_autodiff};
use mtlrp_model::loss::loss_of;
use mtlrp_model::{
    ndarray_autodiff_device, ndarray_device, train_population, Batch, Encoder, EncoderConfig, GatedConfig, Group,
    GroupRows, LossConfig, LossWeights, LrpConfig, Member, NormStats, Population, Silent, TrainConfig, Trained,
};

use crate::common::gradients_of;

fn gated() -> EncoderConfig {
    EncoderConfig::Gated(GatedConfig::new().with_n_inputs(48).with_n_gates(3))
}

fn lrp() -> EncoderConfig {
    EncoderConfig::Lrp(LrpConfig::new().with_n_inputs(48).with_state_dim(3))
}

/// MT-LRP with a φ_pre MLP: a ReLU layer of 8 units, then 5 features.
fn phi_pre() -> EncoderConfig {
    EncoderConfig::Gated(GatedConfig::new().with_n_inputs(48).with_n_gates(3).with_phi_pre(vec![8, 5]))
}

/// Every kind of network: the identity φ_pre, a φ_pre MLP, LRP.
fn configs() -> [EncoderConfig; 3] {
    [gated(), phi_pre(), lrp()]
}

use mtlrp_model::f32_values as values;

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

/// Every value of an encoder's network, in module order.
fn weights_of(e: &Encoder) -> Vec<f32> {
    struct Collect(Vec<f32>);
    impl burn::module::ModuleVisitor for Collect {
        fn visit_float<const D: usize>(&mut self, param: &burn::module::Param<burn::tensor::Tensor<D>>) {
            self.0.extend(values(param.val()));
        }
    }
    let mut collect = Collect(Vec::new());
    e.valid().net.visit(&mut collect);
    collect.0
}

/// Three datasets of equal size, the batch of transitions `idx` of each (normalised with
/// its own statistics), and a population of `k` members per group.
struct Setup {
    data: Vec<SyntheticData>,
    stats: Vec<NormStats>,
}

impl Setup {
    fn new(groups: usize) -> Self {
        let data: Vec<SyntheticData> = (0..groups).map(|g| SyntheticData::new(4, 30, 48, 10 + g as u64)).collect();
        let stats = data.iter().map(SyntheticData::stats).collect();
        Self { data, stats }
    }

    fn batch(&self, idx: &[usize], device: &Device) -> Batch {
        let transitions: Vec<_> = self.data.iter().map(|d| d.transitions()).collect();
        let rows: Vec<GroupRows> =
            transitions.iter().zip(&self.stats).map(|(data, stats)| GroupRows { data, indices: idx, stats }).collect();
        Batch::gather(&rows, device)
    }
}

#[test]
fn each_members_loss_is_its_lone_encoders_loss() {
    let device = ndarray_device();
    let setup = Setup::new(2);
    let idx: Vec<usize> = (0..40).map(|i| (i * 7) % 120).collect();
    for config in configs() {
        // 2 groups × 2 members, the second member with other loss weights.
        let seeds = [3, 4, 5, 6];
        let population = Population::init(&config, &seeds, &device).unwrap();
        let losses = [LossConfig::new(), LossConfig::new().with_l1(0.1).with_temporal(2.0)];
        let losses: Vec<LossConfig> = (0..4).map(|r| losses[r % 2].clone()).collect();
        let weights = LossWeights::new(&losses, config.n_gates(), &device).unwrap();
        let batch = setup.batch(&idx, &device);
        let loss = loss_of(population.forward(batch.inputs.clone()), &population, &batch, &weights);
        let (terms, totals) = (values(loss.terms), values(loss.totals));
        for (r, &seed) in seeds.iter().enumerate() {
            // A population of one: the member's own group's batch, its own loss weights.
            let g = r / 2;
            let lone = Population::init(&config, &[seed], &device).unwrap();
            let t = setup.data[g].transitions();
            let lone_batch = Batch::of_one(&t, &idx, &setup.stats[g], &device);
            let lone_weights = LossWeights::new(&losses[r..r + 1], config.n_gates(), &device).unwrap();
            let lone_loss = loss_of(lone.forward(lone_batch.inputs.clone()), &lone, &lone_batch, &lone_weights);
            let want: Vec<f32> = [values(lone_loss.terms), values(lone_loss.totals)].concat();
            let got: Vec<f32> = terms[r * 7..(r + 1) * 7].iter().copied().chain([totals[r]]).collect();
            assert_eq!(got, want, "{config:?} member {r}: bit for bit");
        }
    }
}

/// The training step takes the first layer's gradient by hand (`first_layer::loss_and_grads`):
/// it must agree with autodiff through the whole network (`first_layer::loss_and_grads_autodiff`)
/// for every kind of network, with shared and with own batches.
#[test]
fn the_first_layer_gradient_is_the_autodiff_gradient() {
    let device = ndarray_autodiff_device();
    let setup = Setup::new(3);
    let idx: Vec<usize> = (0..30).map(|i| (i * 11) % 120).collect();
    let cases = [(gated(), 3), (gated(), 1), (phi_pre(), 3), (phi_pre(), 1), (lrp(), 3)];
    for (config, groups) in cases {
        let setup = Setup { data: setup.data[..groups].to_vec(), stats: setup.stats[..groups].to_vec() };
        let population = Population::init(&config, &[1, 2, 3, 4, 5, 6], &device).unwrap();
        let weights = LossWeights::new(&vec![LossConfig::new(); 6], config.n_gates(), &device).unwrap();
        let batch = setup.batch(&idx, &device);
        let (by_hand, hand) = loss_and_grads(&population, &batch, &weights);
        let (reference, auto) = loss_and_grads_autodiff(&population, &batch, &weights);
        assert!(max_abs_diff(&values(by_hand.totals), &values(reference.totals)) < 1e-5);
        let (hand, auto) = (gradients_of(&population, &hand), gradients_of(&population, &auto));
        assert_eq!(hand.len(), auto.len());
        for (p, (h, a)) in hand.iter().zip(&auto).enumerate() {
            let (h, a) = (h.as_ref().expect("a gradient by hand"), a.as_ref().expect("an autodiff gradient"));
            let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            assert!(scale > 0.0, "{config:?}: parameter {p} has a gradient");
            let diff = h.iter().zip(a).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            assert!(diff <= 1e-4 * scale, "{config:?}, {groups} groups: parameter {p}'s gradients differ by {diff}");
        }
    }
}

fn short_training() -> TrainConfig {
    TrainConfig::new().with_batch_size(40).with_epochs(3).with_validation_fraction(0.25)
}

fn members(seeds: &[u64]) -> Vec<Member> {
    seeds.iter().map(|&init_seed| Member::seeded(init_seed, LossConfig::new())).collect()
}

/// Trains group g of `setup` (with seed `100 + first_seed + g`) with the members `seeds[g]`,
/// on `device` under `train`.
fn train_groups_on(
    config: &EncoderConfig,
    setup: &Setup,
    seeds: &[&[u64]],
    first_seed: u64,
    train: &TrainConfig,
    device: &Device,
) -> Vec<Trained> {
    let transitions: Vec<_> = setup.data.iter().map(|d| d.transitions()).collect();
    let groups: Vec<Group> = transitions
        .iter()
        .zip(seeds)
        .enumerate()
        .map(|(g, (data, s))| Group { data: *data, seed: 100 + first_seed + g as u64, members: members(s) })
        .collect();
    let results = train_population(config, &groups, train, device, &mut Silent).unwrap();
    results.into_iter().map(Result::unwrap).collect()
}

fn train_groups(config: &EncoderConfig, setup: &Setup, seeds: &[&[u64]], first_seed: u64) -> Vec<Trained> {
    train_groups_on(config, setup, seeds, first_seed, &short_training(), &ndarray_device())
}

/// Trained `all` member `r` and `alone` member 0 are the same, bit for bit.
fn assert_same_member(all: &[Trained], r: usize, alone: &[Trained], what: &str) {
    assert_eq!(weights_of(&all[r].encoder), weights_of(&alone[0].encoder), "{what}");
    assert_eq!(all[r].final_loss, alone[0].final_loss, "{what}");
    let curve = |t: &Trained| t.history.iter().map(|r| (r.train, r.validation)).collect::<Vec<_>>();
    assert_eq!(curve(&all[r]), curve(&alone[0]), "{what}");
}

#[test]
fn a_member_trains_to_the_same_bits_whatever_else_is_in_its_population() {
    let setup = Setup::new(3);
    for config in configs() {
        let all = train_groups(&config, &setup, &[&[7, 8], &[9, 10], &[11, 12]], 0);
        // Group 1 alone, with its first member only: the same member as all[2].
        let second_group = Setup { data: vec![setup.data[1].clone()], stats: vec![setup.stats[1].clone()] };
        let alone = train_groups(&config, &second_group, &[&[9]], 1);
        assert_same_member(&all, 2, &alone, &format!("{config:?}"));
    }
}

/// The same on every CPU backend built, at B = 100, with groups whose same-action pairs are
/// listed in numbers on both sides of the padding's steps (`pairs::padded_pair_count`): with
/// 30, 12, 9 and 7 actions, a batch's list holds about 174, 449, 541 and 698 pairs, which
/// flex pads to 384, 512, 640 and 768 (all under `pairs::MAX_LISTED_FRACTION`, 742). Alone, a
/// group pads its list to its own length; in the population, to the longest.
#[test]
fn a_member_trains_to_the_same_bits_on_every_cpu_backend_whatever_the_pair_counts() {
    let n_actions = [30, 12, 9, 7];
    let data: Vec<SyntheticData> = n_actions
        .iter()
        .enumerate()
        .map(|(g, &actions)| {
            let mut d = SyntheticData::new(8, 60, 48, 20 + g as u64);
            d.actions.iter_mut().enumerate().for_each(|(i, a)| *a = (i * 7 + i / 3) as i64 % actions);
            d
        })
        .collect();
    // A batch's expected list length, and the length flex pads it to: four different ones.
    let pairs: Vec<f64> = data.iter().map(|d| expected_same_action_pairs(&d.actions, 100)).collect();
    let padded: Vec<f64> = pairs.iter().map(|p| (p / 128.0).ceil().max(3.0) * 128.0).collect();
    assert_eq!(padded, [384.0, 512.0, 640.0, 768.0], "{pairs:?}");
    assert!(pairs[3] < mtlrp_model::pairs::MAX_LISTED_FRACTION * 4950.0, "{pairs:?}");
    let stats = data.iter().map(SyntheticData::stats).collect();
    let setup = Setup { data, stats };
    let train = TrainConfig::new().with_batch_size(100).with_epochs(3).with_validation_fraction(0.25);
    let cpu_backends = mtlrp_model::Backend::built().into_iter().filter(|b| b.runs_on_cpu());
    for device in cpu_backends.map(|b| b.device().unwrap()) {
        for config in [gated(), lrp()] {
            let seeds: [&[u64]; 4] = [&[7, 8], &[9, 10], &[11, 12], &[13, 14]];
            let all = train_groups_on(&config, &setup, &seeds, 0, &train, &device);
            for g in 0..4 {
                let one = Setup { data: vec![setup.data[g].clone()], stats: vec![setup.stats[g].clone()] };
                let seeds: [&[u64]; 1] = [&[[7, 9, 11, 13][g]]];
                let alone = train_groups_on(&config, &one, &seeds, g as u64, &train, &device);
                assert_same_member(&all, 2 * g, &alone, &format!("{device:?} {config:?}, group {g}"));
            }
        }
    }
}

/// The expected number of unordered pairs with the same action in a batch of `b` transitions
/// drawn from `actions` without replacement.
fn expected_same_action_pairs(actions: &[i64], b: usize) -> f64 {
    let n = actions.len() as f64;
    let mut counts = std::collections::BTreeMap::new();
    actions.iter().for_each(|a| *counts.entry(a).or_insert(0.0) += 1.0);
    let sharing: f64 = counts.values().map(|c| c * (c - 1.0) / 2.0).sum();
    sharing / (n * (n - 1.0) / 2.0) * (b * (b - 1) / 2) as f64
}

#[test]
fn a_member_is_an_ordinary_encoder() {
    let device = ndarray_device();
    let setup = Setup::new(2);
    for config in configs() {
        let population = Population::init(&config, &[1, 2, 3, 4], &device).unwrap();
        let m = config.state_dim();
        let idx: Vec<usize> = (0..20).collect();
        let out = population.forward(setup.batch(&idx, &device).inputs);
        let states = values(out.states);
        for r in 0..4 {
            let member = population.member(r, &setup.stats[r / 2]);
            let obs: Vec<f32> = idx
                .iter()
                .flat_map(|&i| {
                    let row = setup.data[r / 2].rows[i];
                    setup.data[r / 2].observations[row * 48..(row + 1) * 48].to_vec()
                })
                .collect();
            let (lone, _) = member.encode(&obs, 64);
            // Member r's states of o_t are rows 0..20 of its block (M state dims, 40 rows).
            let block = &states[r * 40 * m..r * 40 * m + 20 * m];
            assert!(max_abs_diff(block, &lone) < 1e-5, "{config:?} member {r}");
            assert_eq!(member.config(), config);
            // Stacked again, it is the same population member.
            let again = Population::stack(&[member]);
            assert_eq!(
                weights_of(&again.member(0, &setup.stats[r / 2])),
                weights_of(&population.member(r, &setup.stats[r / 2]))
            );
        }
        // The L1 of a member is its lone encoder's: Σ |φ's weights|, worked out from the member.
        let l1 = values(population.phi_l1());
        let member = population.member(3, &setup.stats[1]);
        let want: f32 = match &member.net {
            mtlrp_model::Net::Gated(g) => {
                let phi_pre =
                    g.phi_pre.iter().map(|l| values(l.weight.val()).iter().map(|x| x.abs()).sum::<f32>()).sum::<f32>();
                values(g.g.val()).iter().map(|x| x.abs()).sum::<f32>() + phi_pre
            }
            mtlrp_model::Net::Lrp(l) => values(l.w.val()).iter().map(|x| x.abs()).sum(),
        };
        assert!((l1[3] - want).abs() < 1e-3 * want, "{config:?}: L1 {} vs {want}", l1[3]);
    }
}

#[test]
fn groups_of_unequal_size_are_an_error() {
    let (a, b) = (SyntheticData::new(4, 30, 48, 1), SyntheticData::new(4, 20, 48, 2));
    let groups =
        [a.transitions(), b.transitions()].map(|data| Group { data, seed: 0, members: members(&[1]) }).to_vec();
    let err = train_population(&gated(), &groups, &short_training(), &ndarray_device(), &mut Silent).unwrap_err();
    assert!(err.to_string().contains("differ in size"), "{err}");
}

#[test]
fn a_member_whose_loss_stops_being_finite_fails_alone() {
    let mut bad = SyntheticData::new(4, 30, 48, 1);
    bad.observations[48 * 7] = f32::NAN;
    let good = SyntheticData::new(4, 30, 48, 2);
    let groups: Vec<Group> = [bad.transitions(), good.transitions()]
        .into_iter()
        .enumerate()
        .map(|(g, data)| Group { data, seed: g as u64, members: members(&[1, 2]) })
        .collect();
    let results = train_population(&gated(), &groups, &short_training(), &ndarray_device(), &mut Silent).unwrap();
    for (r, result) in results.iter().take(2).enumerate() {
        match result {
            Err(mtlrp_model::TrainError::NonFinite { epoch, last_good, .. }) => {
                assert_eq!(*epoch, 1);
                assert!(weights_of(last_good).iter().all(|x| x.is_finite()));
            }
            other => panic!("member {r}: expected NonFinite, got {other:?}"),
        }
    }
    // The other group trains on, to what it reaches without the failing one.
    let alone = Group { data: good.transitions(), seed: 1, members: members(&[1, 2]) };
    let expected = train_population(&gated(), &[alone], &short_training(), &ndarray_device(), &mut Silent).unwrap();
    for r in 0..2 {
        let (got, want) = (results[2 + r].as_ref().unwrap(), expected[r].as_ref().unwrap());
        assert_eq!(weights_of(&got.encoder), weights_of(&want.encoder));
        assert!(got.final_loss.is_finite());
    }
}

#[test]
fn trainings_of_other_sizes_train_apart_and_give_what_each_gives_alone() {
    let sizes = [30, 20, 30];
    let data: Vec<SyntheticData> =
        sizes.iter().enumerate().map(|(i, &steps)| SyntheticData::new(4, steps, 48, i as u64)).collect();
    let trainings: Vec<mtlrp_model::Training> = data
        .iter()
        .enumerate()
        .map(|(i, d)| mtlrp_model::Training {
            data: d.transitions(),
            seed: 50 + i as u64,
            loss: LossConfig::new(),
            warm: None,
        })
        .collect();
    let device = ndarray_device();
    let together =
        mtlrp_model::train_restarts_together(&gated(), &trainings, &short_training(), 2, &device, &mut Silent).unwrap();
    assert_eq!(together.len(), 3);
    for (t, result) in trainings.iter().zip(&together) {
        let alone = mtlrp_model::train_restarts(
            &gated(),
            &t.data,
            &t.loss,
            &short_training().with_seed(t.seed),
            2,
            &device,
            &mut Silent,
        )
        .unwrap();
        let result = result.as_ref().unwrap();
        assert_eq!(result.final_losses, alone.final_losses);
        assert_eq!(result.chosen, alone.chosen);
        assert_eq!(weights_of(&result.best.encoder), weights_of(&alone.best.encoder));
    }
}

/// Collects the snapshots of a training and, with `stop_after = Some(e)`, stops it in the
/// epoch after epoch e, as a signal handler would.
struct Stopper {
    stop_after: Option<usize>,
    signal: std::sync::atomic::AtomicBool,
    snapshots: Vec<mtlrp_model::Snapshot>,
}

impl mtlrp_model::TrainObserver for Stopper {
    fn stop_signal(&self) -> Option<&std::sync::atomic::AtomicBool> {
        Some(&self.signal)
    }
    fn wants_snapshots(&self) -> bool {
        true
    }
    fn on_snapshot(&mut self, snapshot: mtlrp_model::Snapshot) {
        if Some(snapshot.epoch()) == self.stop_after {
            self.signal.store(true, std::sync::atomic::Ordering::Relaxed);
        }
        self.snapshots.push(snapshot);
    }
}

#[test]
fn a_stopped_training_resumes_to_the_bits_of_an_uninterrupted_one() {
    use mtlrp_model::{resume_restarts, train_restarts, Snapshot, TrainError, Training};
    let data = SyntheticData::new(4, 30, 48, 5);
    let train_config = short_training().with_epochs(5).with_seed(3);
    let training = Training { data: data.transitions(), seed: 3, loss: LossConfig::new(), warm: None };
    let device = ndarray_device();
    for config in configs() {
        let stopper = |stop_after| Stopper { stop_after, signal: false.into(), snapshots: Vec::new() };
        let mut whole = stopper(None);
        let uninterrupted =
            train_restarts(&config, &training.data, &training.loss, &train_config, 2, &device, &mut whole);
        let uninterrupted = uninterrupted.unwrap();
        assert_eq!(whole.snapshots.len(), 5, "one snapshot per epoch");

        let mut stopped = stopper(Some(2));
        let err = train_restarts(&config, &training.data, &training.loss, &train_config, 2, &device, &mut stopped);
        assert!(matches!(err, Err(TrainError::Stopped { epochs: 2 })), "{err:?}");
        // Through the files, as `mtlrp train --resume` reads them.
        let dir = tempfile::tempdir().unwrap();
        stopped.snapshots.pop().unwrap().save(dir.path()).unwrap();
        let snapshot = Snapshot::load(dir.path(), &config, &device).unwrap();
        assert_eq!((snapshot.epoch(), snapshot.len()), (2, 2));
        let resumed = resume_restarts(&config, &training, &train_config, 2, &device, &mut Silent, snapshot).unwrap();

        assert_eq!(weights_of(&resumed.best.encoder), weights_of(&uninterrupted.best.encoder), "{config:?}");
        assert_eq!(resumed.final_losses, uninterrupted.final_losses);
        let curves = |h: &[Vec<mtlrp_model::EpochRecord>]| {
            h.iter().map(|h| h.iter().map(|r| (r.epoch, r.train, r.validation)).collect::<Vec<_>>()).collect::<Vec<_>>()
        };
        assert_eq!(curves(&resumed.histories), curves(&uninterrupted.histories));
        // A snapshot's member is an ordinary encoder: after the last epoch, the kept one.
        let last = whole.snapshots[4].member(uninterrupted.chosen);
        assert_eq!(weights_of(&last), weights_of(&uninterrupted.best.encoder));
        assert_eq!(last.normalization.stats(), uninterrupted.best.encoder.normalization.stats());
    }
}
