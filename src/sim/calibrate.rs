//! Calibration of a scenario: what the random agent, every constant velocity and the oracle earn.
//! The default track is tuned so that the random agent earns about −85 per episode (the paper's
//! −84.9) while the oracle earns at least 1.5 × the best constant velocity: knowing where the
//! car is must pay, or no representation can look better than another.

use super::env::SlotCarEnv;
use super::policy::{ConstantPolicy, OraclePolicy, Policy, RandomPolicy};
use super::rollout::{run_rounds, EpisodeSummary};
use crate::config::EnvConfig;

#[derive(Debug, Clone, serde::Serialize)]
pub struct Calibration {
    pub random: EpisodeSummary,
    /// One entry per velocity, in action order.
    pub constant: Vec<(f64, EpisodeSummary)>,
    /// The velocity whose constant policy earns the most, and what it earns.
    pub best_constant: (f64, EpisodeSummary),
    pub oracle: EpisodeSummary,
    /// oracle mean / best constant mean.
    pub oracle_over_best_constant: f64,
    /// Fraction of the lap inside corners with a speed limit.
    pub limited_fraction: f64,
}

/// Runs `rounds` rounds (one episode per task each) of every reference policy with `seed`.
pub fn calibrate(cfg: &EnvConfig, rounds: usize, seed: u64) -> Calibration {
    let mut env = SlotCarEnv::new(cfg);
    let mut evaluate =
        |policy: &mut dyn Policy| EpisodeSummary::of(&run_rounds(&mut env, policy, rounds, seed, None, |_| {}));
    let n_actions = cfg.velocities.len();
    let random = evaluate(&mut RandomPolicy { n_actions });
    let constant: Vec<(f64, EpisodeSummary)> = cfg
        .velocities
        .iter()
        .enumerate()
        .map(|(action, &velocity)| (velocity, evaluate(&mut ConstantPolicy { action, velocity })))
        .collect();
    let best_constant = *constant
        .iter()
        .max_by(|a, b| a.1.mean_reward.total_cmp(&b.1.mean_reward))
        .expect("a config has at least one velocity");
    let oracle = evaluate(&mut OraclePolicy::new(cfg));
    Calibration {
        random,
        oracle_over_best_constant: oracle.mean_reward / best_constant.1.mean_reward,
        constant,
        best_constant,
        oracle,
        limited_fraction: env.track().limited_fraction(),
    }
}
