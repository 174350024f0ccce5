//! The multi-task slot-car racing simulator of the paper's §5.1.
//!
//! Dynamics of one step, for every car: the commanded velocity v becomes the realised velocity
//! u = v·(1 + N(0, σ²)), which moves the car u / `lap_length` laps. If that move from the car's
//! progress p touches a corner whose speed limit is below u — being inside it, or reaching or
//! jumping over it — the car crashes: it stays at p (it flies off and is put back where it
//! was), and the agent gets `crash_reward`; otherwise it moves on and the agent gets v. The uncontrolled cars pick a
//! uniformly random velocity every step and obey the same dynamics. Which task an episode has
//! (see [`scenario`]) is fixed at `reset` and hidden from learners, like the car positions.

pub mod render;
pub mod scenario;
pub mod track;

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

use crate::config::{rgb, EnvConfig};
pub use crate::dataset::GroundTruth;
use crate::dataset::MAX_DISTRACTORS;
use render::{CarSprite, Renderer};
use scenario::TaskLayout;
use track::Track;

/// The outcome of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub reward: f64,
    pub crashed: bool,
    /// The episode has reached `episode_steps`.
    pub done: bool,
}

#[derive(Debug)]
pub struct SlotCarEnv {
    cfg: EnvConfig,
    track: Track,
    renderer: Renderer,
    layout: TaskLayout,
    task: usize,
    /// Lap progress of each car.
    progress: Vec<f64>,
    steps: usize,
    rng: ChaCha8Rng,
}

impl SlotCarEnv {
    /// A simulator for a validated config, set to task 0.
    pub fn new(cfg: &EnvConfig) -> Self {
        let track = Track::new(&cfg.track);
        let renderer = Renderer::new(cfg, &track);
        let mut env = SlotCarEnv {
            cfg: cfg.clone(),
            track,
            renderer,
            layout: scenario::layout(cfg, 0),
            task: 0,
            progress: vec![0.0; cfg.n_cars],
            steps: 0,
            rng: ChaCha8Rng::seed_from_u64(0),
        };
        env.reset(0, 0);
        env
    }

    /// Starts an episode of `task`; `seed` fixes everything random in it.
    pub fn reset(&mut self, task: usize, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.layout = scenario::layout(&self.cfg, task);
        self.task = task;
        self.steps = 0;
        let random_start = self.cfg.random_start;
        for p in self.progress.iter_mut() {
            *p = if random_start { self.rng.random::<f64>() } else { 0.0 };
        }
    }

    /// Drives the controlled car with velocity index `action`, the others at random.
    pub fn step(&mut self, action: usize) -> Step {
        let n_actions = self.cfg.velocities.len();
        assert!(action < n_actions, "action {action} out of range for {n_actions} velocities");
        let controlled = self.layout.controlled;
        let crashed = self.drive(controlled, action);
        for car in (0..self.cfg.n_cars).filter(|&c| c != controlled) {
            let random_action = self.rng.random_range(0..n_actions);
            self.drive(car, random_action);
        }
        self.steps += 1;
        let reward = if crashed { self.cfg.crash_reward } else { self.cfg.velocities[action] };
        Step { reward, crashed, done: self.steps >= self.cfg.episode_steps }
    }

    /// Moves `car` by the noisy velocity of `action`; returns whether it crashed.
    fn drive(&mut self, car: usize, action: usize) -> bool {
        let noise: f64 = self.rng.sample(StandardNormal);
        let velocity = (self.cfg.velocities[action] * (1.0 + self.cfg.velocity_noise * noise)).max(0.0);
        let distance = velocity / self.cfg.lap_length;
        let p = self.progress[car];
        let crashed = self.track.crashes(p, distance, velocity);
        if !crashed {
            self.progress[car] = (p + distance).rem_euclid(1.0);
        }
        crashed
    }

    /// Renders the current observation into `out` (`image_size² · 3` values, see [`render`]).
    pub fn observe(&self, out: &mut [f32]) {
        self.renderer.observe(&self.sprites(), self.layout.patch, out);
    }

    /// The current scene at the high render resolution.
    pub fn render_high(&self) -> Vec<f32> {
        self.renderer.render_high(&self.sprites(), self.layout.patch)
    }

    fn sprites(&self) -> Vec<CarSprite> {
        (0..self.cfg.n_cars)
            .map(|car| CarSprite { centre: self.car_position(car), colour: rgb(self.cfg.car_colours[car]) })
            .collect()
    }

    fn car_position(&self, car: usize) -> [f64; 2] {
        let offset = self.cfg.lane_offset(self.layout.lanes[car]);
        self.track.point(self.progress[car], offset)
    }

    pub fn ground_truth(&self) -> GroundTruth {
        let car = self.layout.controlled;
        let mut distractors = [[0.0; 2]; MAX_DISTRACTORS];
        let others = (0..self.cfg.n_cars).filter(|&c| c != car);
        for (slot, other) in distractors.iter_mut().zip(others) {
            *slot = self.car_position(other);
        }
        GroundTruth {
            position: self.car_position(car),
            progress: self.progress[car],
            task: self.task,
            distractors,
            n_distractors: self.cfg.n_cars - 1,
        }
    }

    /// Puts the controlled car at `progress` (for figures that sweep the lap).
    pub fn place_controlled(&mut self, progress: f64) {
        self.progress[self.layout.controlled] = progress.rem_euclid(1.0);
    }

    /// Lap progress of every car (index = car), for tests and figures.
    pub fn car_progress(&self) -> &[f64] {
        &self.progress
    }

    pub fn layout(&self) -> &TaskLayout {
        &self.layout
    }

    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }

    pub fn track(&self) -> &Track {
        &self.track
    }

    pub fn n_tasks(&self) -> usize {
        scenario::n_tasks(&self.cfg)
    }

    pub fn n_actions(&self) -> usize {
        self.cfg.velocities.len()
    }

    /// Length of an observation vector.
    pub fn observation_len(&self) -> usize {
        self.cfg.image_size * self.cfg.image_size * 3
    }

    /// Side of the high-resolution render.
    pub fn high_size(&self) -> usize {
        self.renderer.high_size()
    }
}
