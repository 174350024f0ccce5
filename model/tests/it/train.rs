//! The training loop on small synthetic problems.

use mtlrp_model::bench::SyntheticData;
use mtlrp_model::{
    ndarray_device, restart_seed, train_new, train_population, train_restart, train_restarts, EncoderConfig,
    EpochRecord, GatedConfig, Group, LossConfig, LrpConfig, Member, NormStats, Silent, Split, TrainConfig, TrainError,
    TrainObserver, TrainPlan, Transitions,
};

fn config() -> EncoderConfig {
    EncoderConfig::Gated(GatedConfig::new().with_n_inputs(48).with_n_gates(3))
}

fn train_config() -> TrainConfig {
    TrainConfig::new().with_batch_size(50).with_epochs(8).with_seed(4).with_validation_fraction(0.34)
}

#[derive(Default)]
struct Log {
    plan: Option<TrainPlan>,
    epochs: Vec<usize>,
}

impl TrainObserver for Log {
    fn on_start(&mut self, plan: &TrainPlan) {
        self.plan = Some(*plan);
    }
    fn on_epoch(&mut self, record: &EpochRecord) {
        self.epochs.push(record.epoch);
    }
}

#[test]
fn a_short_run_lowers_the_loss_and_reports_every_epoch() {
    let data = SyntheticData::new(6, 50, 48, 1);
    let mut log = Log::default();
    let trained =
        train_new(&config(), &data.transitions(), &LossConfig::new(), &train_config(), &ndarray_device(), &mut log)
            .unwrap();
    let h = &trained.history;
    assert_eq!(h.len(), 8);
    assert_eq!(log.epochs, (1..=8).collect::<Vec<_>>());
    // 6 episodes · 0.34 → 2 held out: 200 training transitions, 4 steps of 50.
    let plan = log.plan.unwrap();
    assert_eq!((plan.n_train, plan.n_validation, plan.steps_per_epoch), (200, 100, 4));
    let (first, last) = (h[0].train.total, h[7].train.total);
    assert!(last < 0.9 * first, "training loss {first} → {last}");
    let (v0, v7) = (h[0].validation.unwrap().total, h[7].validation.unwrap().total);
    assert!(v7 < v0, "validation loss {v0} → {v7}");
    assert!(h.iter().all(|r| r.train.is_finite() && r.seconds > 0.0));
}

#[test]
fn same_seed_same_history() {
    let data = SyntheticData::new(6, 50, 48, 2);
    let run = || {
        train_new(
            &config(),
            &data.transitions(),
            &LossConfig::new(),
            &train_config().with_epochs(3),
            &ndarray_device(),
            &mut mtlrp_model::Silent,
        )
        .unwrap()
        .history
        .into_iter()
        .map(|r| (r.train, r.validation))
        .collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}

#[test]
fn the_validation_split_keeps_episodes_whole() {
    let data = SyntheticData::new(10, 20, 4, 3);
    let split = Split::new(&data.transitions(), &TrainConfig::new().with_validation_fraction(0.3));
    assert_eq!(split.validation.len(), 3 * 20);
    assert_eq!(split.train.len() + split.validation.len(), 200);
    let episodes = |idx: &[usize]| idx.iter().map(|&i| data.episodes[i]).collect::<std::collections::BTreeSet<_>>();
    assert!(episodes(&split.train).is_disjoint(&episodes(&split.validation)));
    // Too few episodes for the fraction: nothing held out.
    let small = SyntheticData::new(2, 20, 4, 3);
    assert!(Split::new(&small.transitions(), &TrainConfig::new()).validation.is_empty());
}

#[test]
fn a_non_finite_loss_stops_with_the_last_good_encoder() {
    let mut data = SyntheticData::new(2, 50, 8, 4);
    data.observations[8 * 10] = f32::NAN;
    let lrp = EncoderConfig::Lrp(LrpConfig::new().with_n_inputs(8));
    let cfg = TrainConfig::new().with_validation_fraction(0.0).with_epochs(3);
    match train_new(&lrp, &data.transitions(), &LossConfig::new(), &cfg, &ndarray_device(), &mut mtlrp_model::Silent) {
        Err(TrainError::NonFinite { epoch, last_good, history, .. }) => {
            assert_eq!(epoch, 1);
            assert!(history.is_empty());
            // The initial weights (the normalisation, fitted on the NaN, is not).
            let initial = lrp.init(&NormStats::identity(8), 0, &ndarray_device());
            assert_eq!(weights(&last_good), weights(&initial));
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
}

#[test]
fn bad_data_is_an_error() {
    let data = SyntheticData::new(2, 10, 8, 5);
    let mut t: Transitions = data.transitions();
    let rows: Vec<usize> = vec![21; 20]; // row 21 is the last: it has no next row
    t.rows = &rows;
    let err = train_new(
        &EncoderConfig::Lrp(LrpConfig::new().with_n_inputs(8)),
        &t,
        &LossConfig::new(),
        &TrainConfig::new(),
        &ndarray_device(),
        &mut mtlrp_model::Silent,
    );
    assert!(matches!(err, Err(TrainError::InvalidData(_))), "{err:?}");
    let wrong_n = EncoderConfig::Lrp(LrpConfig::new().with_n_inputs(9));
    let err = train_new(
        &wrong_n,
        &data.transitions(),
        &LossConfig::new(),
        &TrainConfig::new(),
        &ndarray_device(),
        &mut mtlrp_model::Silent,
    );
    assert!(matches!(err, Err(TrainError::InvalidData(_))));
}

/// The encoder's weights as bits, for exact comparisons.
fn weights(encoder: &mtlrp_model::Encoder) -> Vec<f32> {
    mtlrp_model::f32_values(encoder.fused_weights())
}

#[test]
fn one_restart_trains_like_a_plain_training() {
    let data = SyntheticData::new(6, 50, 48, 1);
    let (loss, train) = (LossConfig::new(), train_config());
    let plain =
        train_new(&config(), &data.transitions(), &loss, &train, &ndarray_device(), &mut Log::default()).unwrap();
    let restarts =
        train_restarts(&config(), &data.transitions(), &loss, &train, 1, &ndarray_device(), &mut Log::default())
            .unwrap();
    assert_eq!(restarts.chosen, 0);
    // Both are the same population of one: the same numbers, bit for bit.
    assert_eq!(restarts.final_losses[0], plain.final_loss.total);
    assert_eq!(weights(&restarts.best.encoder), weights(&plain.encoder));
    let totals = |h: &[EpochRecord]| h.iter().map(|r| r.train.total).collect::<Vec<_>>();
    assert_eq!(totals(&restarts.best.history), totals(&plain.history));
}

#[test]
fn restarts_differ_in_their_start_and_the_lowest_final_loss_is_kept() {
    let data = SyntheticData::new(6, 50, 48, 1);
    let (loss, train) = (LossConfig::new(), train_config().with_epochs(2));
    let mut log = Log::default();
    let r = train_restarts(&config(), &data.transitions(), &loss, &train, 3, &ndarray_device(), &mut log).unwrap();
    assert_eq!((r.final_losses.len(), r.histories.len()), (3, 3));
    let best = (0..3).min_by(|&a, &b| r.final_losses[a].total_cmp(&r.final_losses[b])).unwrap();
    assert_eq!(r.chosen, best);
    assert_eq!(r.best.final_loss.total, r.final_losses[best]);
    assert!(r.final_losses[0] != r.final_losses[1] && r.final_losses[1] != r.final_losses[2], "{:?}", r.final_losses);
    // Restart 1 trained on its own (a population of one, built by hand and by `train_restart`)
    // ends where it ended among the three, to the bit.
    let alone = Group {
        data: data.transitions(),
        seed: train.seed,
        members: vec![Member::seeded(restart_seed(train.seed, 1), loss.clone())],
    };
    let one = train_population(&config(), &[alone], &train, &ndarray_device(), &mut Silent).unwrap();
    assert_eq!(one[0].as_ref().unwrap().final_loss.total, r.final_losses[1]);
    let plain = train_restart(&config(), &data.transitions(), &loss, &train, 1, &ndarray_device(), &mut Log::default())
        .unwrap();
    assert_eq!(plain.final_loss.total, r.final_losses[1]);
    // The observer sees the population's epochs once, with its plan.
    assert_eq!(log.epochs, vec![1, 2]);
}

#[test]
fn a_member_starts_from_the_weights_it_is_given() {
    let data = SyntheticData::new(6, 50, 48, 1);
    let (loss, train, device) = (LossConfig::new(), train_config().with_epochs(2), ndarray_device());
    let group = |member: Member| Group { data: data.transitions(), seed: train.seed, members: vec![member] };
    let run = |member: Member| train_population(&config(), &[group(member)], &train, &device, &mut Silent);
    let final_loss = |member: Member| run(member).unwrap()[0].as_ref().unwrap().final_loss.total;
    // Started from the weights seed 9 gives (under any normalisation: it is not used), it
    // trains to the bits of the member seeded with 9, and not to those of its own seed.
    let start = config().init(&NormStats::fit(&data.observations, 48, &[0, 1, 2]), 9, &device);
    let seeded = final_loss(Member::seeded(9, loss.clone()));
    let started = final_loss(Member { start: Some(start), ..Member::seeded(5, loss.clone()) });
    assert_eq!(started, seeded);
    assert_ne!(final_loss(Member::seeded(5, loss.clone())), seeded);
    // A start of another shape is refused, naming both.
    let lrp = EncoderConfig::Lrp(LrpConfig::new().with_n_inputs(48)).init(&NormStats::identity(48), 1, &device);
    let err = run(Member { start: Some(lrp), ..Member::seeded(5, loss) }).unwrap_err().to_string();
    assert!(err.contains("Lrp") && err.contains("Gated"), "{err}");
}

#[test]
fn a_step_budget_gives_small_data_more_epochs() {
    let data = SyntheticData::new(6, 50, 48, 1);
    // 200 training transitions, batches of 50: 4 steps an epoch; 21 steps need 6 epochs.
    let train = train_config().with_epochs(2).with_min_steps(21);
    let mut log = Log::default();
    let trained =
        train_new(&config(), &data.transitions(), &LossConfig::new(), &train, &ndarray_device(), &mut log).unwrap();
    assert_eq!(trained.history.len(), 6);
    assert_eq!(log.plan.unwrap().epochs, 6);
    assert_eq!(trained.history.iter().map(|r| r.steps).sum::<usize>(), 24);
    // With more epochs asked for than the steps need, the epochs win.
    let train = train_config().with_epochs(7).with_min_steps(21);
    let trained =
        train_new(&config(), &data.transitions(), &LossConfig::new(), &train, &ndarray_device(), &mut log).unwrap();
    assert_eq!(trained.history.len(), 7);
}

#[test]
fn the_learning_rate_falls_geometrically_from_the_first_epoch_to_the_last() {
    let schedule = TrainConfig::new().with_learning_rate(0.005).with_final_learning_rate(Some(0.0005));
    // 0.005 · 0.1^((e − 1) / 2): 0.005, 0.005 / √10, 0.0005.
    let rates: Vec<f64> = (1..=3).map(|e| schedule.learning_rate_at(e, 3)).collect();
    for (got, want) in rates.iter().zip([0.005, 0.001_581_138_830_084_19, 0.0005]) {
        assert!((got - want).abs() <= 1e-15, "{rates:?}");
    }
    assert_eq!(schedule.learning_rate_at(1, 1), 0.005, "a one-epoch training keeps the first rate");
    let constant = TrainConfig::new().with_learning_rate(0.005);
    assert!((1..=30).all(|e| constant.learning_rate_at(e, 30) == 0.005));
}

#[test]
fn a_falling_learning_rate_trains_alike_alone_and_as_restarts_and_changes_the_result() {
    let data = SyntheticData::new(6, 50, 48, 1);
    let loss = LossConfig::new();
    let falling = train_config().with_final_learning_rate(Some(0.0005));
    let train_with = |train: &TrainConfig| {
        train_new(&config(), &data.transitions(), &loss, train, &ndarray_device(), &mut Log::default()).unwrap()
    };
    let (plain, constant) = (train_with(&falling), train_with(&train_config()));
    let restarts =
        train_restarts(&config(), &data.transitions(), &loss, &falling, 1, &ndarray_device(), &mut Log::default())
            .unwrap();
    assert_eq!(restarts.final_losses[0], plain.final_loss.total, "as restarts and alone");
    let (x, y) = (weights(&restarts.best.encoder), weights(&plain.encoder));
    assert_eq!(x, y, "as restarts and alone");
    let close = |x: f32, y: f32| (x - y).abs() <= 1e-4 * y.abs().max(0.1);
    let z = weights(&constant.encoder);
    let moved = y.iter().zip(&z).filter(|(&y, &z)| !close(y, z)).count();
    assert!(moved > y.len() / 2, "only {moved} of {} weights differ from the constant rate's", y.len());
}
