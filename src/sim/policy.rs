//! Policies that drive the controlled car, and ε-greedy exploration around any of them.
//!
//! A policy sees what the simulator offers at a step: the observation (what a learner may use)
//! and the ground truth (only the oracle and the true-position baseline may read it).

use rand::rngs::ChaCha8Rng;
use rand::RngExt;

use crate::config::EnvConfig;
use crate::sim::env::track::Track;
use crate::sim::env::GroundTruth;

/// What a policy is shown at a step.
pub struct Observation<'a> {
    /// The rendered image, flattened as described in [`crate::sim::env::render`].
    pub pixels: &'a [f32],
    /// For evaluation baselines only; learners must not read it.
    pub truth: &'a GroundTruth,
}

pub trait Policy {
    /// The velocity index to command. `rng` is the policy's own source of randomness.
    fn act(&mut self, obs: &Observation, rng: &mut ChaCha8Rng) -> usize;

    /// A short name for summaries.
    fn name(&self) -> String;
}

/// The lower baseline: a uniformly random velocity every step.
pub struct RandomPolicy {
    pub n_actions: usize,
}

impl Policy for RandomPolicy {
    fn act(&mut self, _: &Observation, rng: &mut ChaCha8Rng) -> usize {
        rng.random_range(0..self.n_actions)
    }

    fn name(&self) -> String {
        "random".into()
    }
}

/// The same velocity index every step.
pub struct ConstantPolicy {
    pub action: usize,
    pub velocity: f64,
}

impl Policy for ConstantPolicy {
    fn act(&mut self, _: &Observation, _: &mut ChaCha8Rng) -> usize {
        self.action
    }

    fn name(&self) -> String {
        format!("constant {:.2}", self.velocity)
    }
}

/// The ceiling: knows the car's lap progress and commands the fastest velocity whose move
/// crashes with probability at most about 1e-3.
pub struct OraclePolicy {
    track: Track,
    velocities: Vec<f64>,
    noise: f64,
    lap_length: f64,
}

impl OraclePolicy {
    /// One-sided standard-normal quantile of 1 − 1e-3: realised velocities exceed
    /// v·(1 + 3.09σ) with probability 1e-3.
    pub const SAFETY_SIGMAS: f64 = 3.09;

    pub fn new(cfg: &EnvConfig) -> Self {
        OraclePolicy {
            track: Track::new(&cfg.track),
            velocities: cfg.velocities.clone(),
            noise: cfg.velocity_noise,
            lap_length: cfg.lap_length,
        }
    }

    /// The fastest action that is safe at `progress`, or the slowest if none is.
    pub fn safe_action(&self, progress: f64) -> usize {
        // Crashing is monotone in the distance moved (a longer move touches more curves and
        // exceeds more limits), so a move that is safe at the 1e-3 quantile is safe below it.
        let worst_case = |v: f64| v * (1.0 + Self::SAFETY_SIGMAS * self.noise);
        (0..self.velocities.len())
            .rev()
            .find(|&a| {
                let u = worst_case(self.velocities[a]);
                !self.track.crashes(progress, u / self.lap_length, u)
            })
            .unwrap_or(0)
    }
}

impl Policy for OraclePolicy {
    fn act(&mut self, obs: &Observation, _: &mut ChaCha8Rng) -> usize {
        self.safe_action(obs.truth.progress)
    }

    fn name(&self) -> String {
        "oracle".into()
    }
}

/// With probability `epsilon` a uniformly random action, otherwise the inner policy's.
pub struct EpsilonGreedy<P> {
    pub inner: P,
    pub epsilon: f64,
    pub n_actions: usize,
}

impl<P: Policy> Policy for EpsilonGreedy<P> {
    fn act(&mut self, obs: &Observation, rng: &mut ChaCha8Rng) -> usize {
        // The inner policy acts every step, so its own random draws do not depend on ε.
        let greedy = self.inner.act(obs, rng);
        if rng.random_bool(self.epsilon) {
            rng.random_range(0..self.n_actions)
        } else {
            greedy
        }
    }

    fn name(&self) -> String {
        format!("{} (ε = {})", self.inner.name(), self.epsilon)
    }
}

impl<P: Policy + ?Sized> Policy for Box<P> {
    fn act(&mut self, obs: &Observation, rng: &mut ChaCha8Rng) -> usize {
        (**self).act(obs, rng)
    }

    fn name(&self) -> String {
        (**self).name()
    }
}
