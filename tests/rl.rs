//! The RL stage on the simulator: the true-position baseline against the oracle, and policies
//! that survive a save and reload.

mod common;
use common::{load_config, random_data};

use mtlrp::representation::{EncoderInput, StateEncoder, TruePosition};
use mtlrp::rl::{evaluate, Agent, TaskPolicies};
use mtlrp::sim::calibrate::calibrate;
use mtlrp::sim::policy::OraclePolicy;

#[test]
fn true_position_policy_reaches_90_percent_of_the_oracle_and_beats_every_constant_velocity() {
    let cfg = load_config("two-cars-static.toml");
    let data = random_data(&cfg.env, 1.0, 40, 1);
    assert_eq!(data.len(), 8000);
    let encoder = TruePosition;
    let encoded = encoder.encode(EncoderInput::of_dataset(&data)).unwrap();
    let policies = TaskPolicies::learn(&encoded, &data, 1, 10, &cfg.rl, 0).unwrap();
    let seed = 1_000_003;
    let learned = evaluate(&cfg.env, &mut Agent { encoder: &encoder, policies: &policies }, 20, seed);
    let oracle = evaluate(&cfg.env, &mut OraclePolicy::new(&cfg.env), 20, seed);
    let best_constant = calibrate(&cfg.env, 20, seed).best_constant.1.mean_reward;
    eprintln!(
        "true position {:.2} ± {:.2}, oracle {:.2}, best constant {:.2} (40 test episodes each)",
        learned.overall.mean_reward, learned.overall.sem_reward, oracle.overall.mean_reward, best_constant
    );
    assert_eq!(learned.overall.episodes, 40);
    assert!(learned.overall.mean_reward >= 0.9 * oracle.overall.mean_reward);
    assert!(learned.overall.mean_reward > best_constant);
}

#[test]
fn policies_saved_and_reloaded_act_identically() {
    let cfg = load_config("two-cars-static.toml");
    let data = random_data(&cfg.env, 1.0, 5, 2);
    let encoder = TruePosition;
    let encoded = encoder.encode(EncoderInput::of_dataset(&data)).unwrap();
    let policies = TaskPolicies::learn(&encoded, &data, 1, 10, &cfg.rl, 0).unwrap();
    let json = serde_json::to_string(&policies).unwrap();
    let reloaded: TaskPolicies = serde_json::from_str(&json).unwrap();
    assert_eq!(reloaded, policies);
    let q = policies.per_gate[0].as_ref().unwrap();
    let r = reloaded.per_gate[0].as_ref().unwrap();
    assert_eq!(q.greedy(encoded.states.view()), r.greedy(encoded.states.view()));
    let a = evaluate(&cfg.env, &mut Agent { encoder: &encoder, policies: &policies }, 3, 9);
    let b = evaluate(&cfg.env, &mut Agent { encoder: &encoder, policies: &reloaded }, 3, 9);
    assert_eq!(a.per_task, b.per_task);
}
