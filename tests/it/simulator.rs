//! The slot-car simulator against its specification: calibration, the oracle, crash rule,
//! velocity noise, cues, distractors and observations.

use crate::common::load_config;

use mtlrp::config::{CornerConfig, Cue, EnvConfig, TrackConfig};
use mtlrp::sim::calibrate::calibrate;
use mtlrp::sim::env::SlotCarEnv;
use mtlrp::sim::policy::{OraclePolicy, Policy, RandomPolicy};
use mtlrp::sim::rollout::{run_rounds, EpisodeSummary};

fn scenario(name: &str) -> EnvConfig {
    load_config(name).env
}

#[test]
fn random_agent_matches_the_papers_baseline_in_both_two_car_scenarios() {
    // Paper: −84.9 ± 0.72 (s.e.). 300 rounds × 2 tasks = 600 episodes; s.e. here ≈ 1.1.
    for name in ["two-cars-static.toml", "two-cars-dynamic.toml"] {
        let cfg = scenario(name);
        let mut env = SlotCarEnv::new(&cfg);
        let mut policy = RandomPolicy { n_actions: env.n_actions() };
        let s = EpisodeSummary::of(&run_rounds(&mut env, &mut policy, 300, 2024, None, |_| {}));
        assert_eq!(s.episodes, 600);
        assert!((s.mean_reward + 85.0).abs() <= 3.0, "{name}: random agent {:.2} ± {:.2}", s.mean_reward, s.sem_reward);
    }
}

#[test]
fn oracle_almost_never_crashes_and_beats_every_constant_velocity_by_half() {
    for name in ["two-cars-static.toml", "two-cars-dynamic.toml", "three-cars-static.toml"] {
        let c = calibrate(&scenario(name), 100, 5);
        assert!(c.oracle.crash_rate < 1e-3, "{name}: oracle crash rate {}", c.oracle.crash_rate);
        for (v, s) in &c.constant {
            assert!(
                c.oracle.mean_reward >= 1.5 * s.mean_reward,
                "{name}: oracle {:.2} vs constant {v}: {:.2}",
                c.oracle.mean_reward,
                s.mean_reward
            );
        }
        assert!(c.oracle_over_best_constant >= 1.5, "{name}: ratio {}", c.oracle_over_best_constant);
    }
}

/// A circuit whose top-right corner has the given limit and no noise: steps are exact.
fn exact_env(limit: f64) -> SlotCarEnv {
    let mut cfg = EnvConfig { n_cars: 1, velocity_noise: 0.0, random_start: false, ..Default::default() };
    cfg.track.corners[0].speed_limit = Some(limit);
    SlotCarEnv::new(&cfg)
}

#[test]
fn crashing_car_stays_where_it_was_and_costs_the_crash_reward() {
    let mut env = exact_env(0.035);
    env.reset(0, 1);
    let corner = env.track().limited_curves()[0];
    // Drive at 0.01 (100 steps per 0.5 lap: lap_length 2) until the next 0.10-step would enter the corner.
    let lap = env.config().lap_length;
    while env.ground_truth().progress + 0.10 / lap < corner.start {
        assert_eq!(env.step(0).reward, 0.01);
    }
    let before = env.ground_truth();
    let step = env.step(9);
    assert!(step.crashed);
    assert_eq!(step.reward, -10.0);
    assert_eq!(env.ground_truth().progress, before.progress, "a crashed car stays where it was");
    // Slowly (0.03 < 0.035) it passes the corner without crashing.
    let mut passed = false;
    for _ in 0..200 {
        assert!(!env.step(2).crashed);
        passed |= env.ground_truth().progress > corner.start + corner.span;
    }
    assert!(passed);
}

#[test]
fn a_step_that_jumps_over_a_short_corner_still_crashes() {
    let mut cfg =
        EnvConfig { n_cars: 1, velocity_noise: 0.0, random_start: false, lap_length: 0.21, ..Default::default() };
    cfg.track = TrackConfig {
        corners: vec![
            CornerConfig { radius: 0.1, speed_limit: Some(0.05) },
            CornerConfig { radius: 0.1, speed_limit: None },
            CornerConfig { radius: 0.1, speed_limit: None },
            CornerConfig { radius: 0.1, speed_limit: None },
        ],
        ..Default::default()
    };
    let mut env = SlotCarEnv::new(&cfg);
    env.reset(0, 0);
    let corner = env.track().limited_curves()[0];
    let lap = env.config().lap_length;
    assert!(0.10 / lap > corner.span + 0.05, "a 0.10 step must be longer than the corner");
    while env.ground_truth().progress + 0.10 / lap < corner.start - 0.01 {
        env.step(0);
    }
    // From just before the corner, a 0.10 step would land beyond it: it crashes all the same.
    assert!(env.ground_truth().progress + 0.10 / lap > corner.start + corner.span);
    assert!(env.step(9).crashed);
}

#[test]
fn reset_restarts_the_episode_with_the_tasks_layout() {
    let cfg = scenario("three-cars-static.toml");
    let mut env = SlotCarEnv::new(&cfg);
    env.reset(2, 9);
    let start = env.car_progress().to_vec();
    for _ in 0..cfg.episode_steps - 1 {
        assert!(!env.step(0).done);
    }
    assert!(env.step(0).done, "an episode ends after episode_steps steps");
    env.reset(2, 9);
    assert_eq!(env.car_progress(), &start[..], "the same seed restarts the same episode");
    assert_eq!(env.ground_truth().task, 2);
    assert_eq!(env.layout().controlled, 2);
}

#[test]
fn realised_velocity_has_ten_percent_noise() {
    let mut cfg = EnvConfig { n_cars: 1, random_start: false, ..Default::default() };
    cfg.track.corners.iter_mut().for_each(|c| c.speed_limit = None);
    let mut env = SlotCarEnv::new(&cfg);
    env.reset(0, 3);
    let lap = cfg.lap_length;
    for action in [1usize, 9] {
        let v = cfg.velocities[action];
        let mut moves = Vec::new();
        for _ in 0..20_000 {
            let before = env.ground_truth().progress;
            env.step(action);
            moves.push((env.ground_truth().progress - before).rem_euclid(1.0) * lap);
        }
        let n = moves.len() as f64;
        let mean = moves.iter().sum::<f64>() / n;
        let std = (moves.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        // s.e. of the mean: 0.1·v/√20000 ≈ 7e-4·v; of the std: ≈ 0.5 %.
        assert!((mean / v - 1.0).abs() < 0.005, "v = {v}: mean {mean}");
        assert!((std / v - 0.1).abs() < 0.003, "v = {v}: std / v = {}", std / v);
    }
}

fn pixel(obs: &[f32], size: usize, y: usize, x: usize) -> [f32; 3] {
    let i = (y * size + x) * 3;
    [obs[i], obs[i + 1], obs[i + 2]]
}

#[test]
fn static_cue_patch_shows_the_controlled_cars_colour_in_every_task() {
    for n_cars in 1..=4 {
        let cfg = EnvConfig { n_cars, cue: Cue::Static, ..Default::default() };
        let mut env = SlotCarEnv::new(&cfg);
        let mut obs = vec![0.0; env.observation_len()];
        for task in 0..env.n_tasks() {
            env.reset(task, task as u64);
            env.observe(&mut obs);
            let controlled = env.layout().controlled;
            assert_eq!(controlled, task);
            for (y, x) in [(0, 0), (0, cfg.cue_patch - 1), (cfg.cue_patch - 1, 0)] {
                assert_eq!(
                    pixel(&obs, cfg.image_size, y, x),
                    mtlrp::config::rgb(cfg.car_colours[controlled]),
                    "{n_cars} cars, task {task}"
                );
            }
        }
    }
}

#[test]
fn dynamic_cue_keeps_the_driven_colour_and_moves_it_to_another_lane() {
    let cfg = EnvConfig { n_cars: 3, cue: Cue::Dynamic, ..Default::default() };
    let mut env = SlotCarEnv::new(&cfg);
    let mut lanes = Vec::new();
    for task in 0..3 {
        env.reset(task, 0);
        assert_eq!(env.layout().controlled, 0, "always the first colour");
        lanes.push(env.layout().lanes[0]);
        // The driven car's ground-truth position lies on its lane: distance from the centre
        // line's point at the same progress equals the lane offset.
        let truth = env.ground_truth();
        let centre = env.track().point(truth.progress, 0.0);
        let d = ((truth.position[0] - centre[0]).powi(2) + (truth.position[1] - centre[1]).powi(2)).sqrt();
        assert!((d - cfg.lane_offset(task).abs()).abs() < 1e-9);
    }
    assert_eq!(lanes, vec![0, 1, 2]);
}

#[test]
fn distractors_drive_at_random_velocities() {
    let cfg = scenario("three-cars-static.toml");
    let mut env = SlotCarEnv::new(&cfg);
    env.reset(0, 11);
    let mut moved = [0.0f64; 3];
    let mut distinct = std::collections::HashSet::new();
    for _ in 0..100 {
        let before = env.car_progress().to_vec();
        env.step(0);
        for car in 1..3 {
            let d = (env.car_progress()[car] - before[car]).rem_euclid(1.0);
            moved[car] += d;
            distinct.insert((d * 1e6) as i64);
        }
    }
    // Random velocities average 0.055 (minus crashes): about 2.75 laps per 100 steps at lap_length 2.
    for (car, laps) in moved.iter().enumerate().skip(1) {
        assert!(*laps > 1.0, "car {car} moved only {laps} laps");
    }
    assert!(distinct.len() > 150, "distractor moves vary");
}

#[test]
fn observations_are_16x16_rgb_in_the_unit_interval_and_show_the_cars() {
    let cfg = scenario("two-cars-static.toml");
    let mut env = SlotCarEnv::new(&cfg);
    let mut obs = vec![-1.0; env.observation_len()];
    assert_eq!(obs.len(), 768);
    let mut previous = vec![0.0; 768];
    let mut changes = 0;
    let mut policy = RandomPolicy { n_actions: 10 };
    let mut rng = rand::SeedableRng::seed_from_u64(0);
    env.reset(0, 4);
    for _ in 0..50 {
        env.observe(&mut obs);
        assert!(obs.iter().all(|v| (0.0..=1.0).contains(v)));
        changes += (obs != previous) as usize;
        previous.clone_from(&obs);
        let truth = env.ground_truth();
        let a = policy.act(&mtlrp::sim::policy::Observation { pixels: &obs, truth: &truth }, &mut rng);
        env.step(a);
    }
    assert!(changes >= 45, "the image changes as the cars move ({changes} of 50)");
}

#[test]
fn oracle_slows_down_only_near_the_limited_corner() {
    let cfg = scenario("two-cars-static.toml");
    let oracle = OraclePolicy::new(&cfg);
    let corner = SlotCarEnv::new(&cfg).track().limited_curves()[0];
    let far = (corner.start + 0.5).rem_euclid(1.0);
    assert_eq!(oracle.safe_action(far), 9, "flat out far from the hairpin");
    let inside = oracle.safe_action(corner.start + corner.span / 2.0);
    // Fastest v with v·(1 + 3.09·0.1) ≤ 0.067 is 0.05.
    assert_eq!(cfg.velocities[inside], 0.05);
}
