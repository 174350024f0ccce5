//! Scenario configs: TOML files in sections (`[env]`, `[collect]`; later issues add `[model]`,
//! `[train]`, `[rl]`, `[experiment]`). Every key has a documented default, unknown keys are
//! rejected, and `validate` checks ranges, naming the file and the key in its errors.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::error::Error;
use crate::experiment::ExperimentConfig;
use crate::rl::knn_td::RlConfig;
use mtlrp_model::{EncoderConfig, GatedConfig, LossConfig, LrpConfig, TaskCoherence, TrainConfig};

/// A whole config file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub env: EnvConfig,
    pub collect: CollectConfig,
    pub model: ModelConfig,
    pub loss: LossSection,
    pub train: TrainSection,
    pub rl: RlConfig,
    pub experiment: ExperimentConfig,
}

/// Which visual cue tells the tasks apart (paper §5.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Cue {
    /// Every task keeps the same car layout; a corner patch shows the controlled car's colour.
    Static,
    /// The agent always drives the car of the first colour; task k puts it on lane k.
    Dynamic,
}

/// The slot-car simulator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvConfig {
    /// Number of cars, one per lane, 1 to 4. There are as many tasks as cars.
    pub n_cars: usize,
    /// `"static"` or `"dynamic"`.
    pub cue: Cue,
    /// Steps per episode.
    pub episode_steps: usize,
    /// Commanded velocities, one per action, ascending. The reward of a safe step is the velocity.
    pub velocities: Vec<f64>,
    /// Velocity that drives one lap per step: a car at velocity v moves v / lap_length laps.
    pub lap_length: f64,
    /// Standard deviation of the multiplicative velocity noise: v·(1 + N(0, σ²)).
    pub velocity_noise: f64,
    /// Reward of a crash (the car stays where it was at the start of the step).
    pub crash_reward: f64,
    /// Side of the square observation in pixels.
    pub image_size: usize,
    /// The scene is rendered at `image_size · render_scale` pixels and area-averaged down.
    pub render_scale: usize,
    /// Radius of a car's disc, in image units ([0, 1] across the image).
    pub car_radius: f64,
    /// Distance between neighbouring lanes, in image units.
    pub lane_spacing: f64,
    /// Half the width of the tarmac beyond the outermost lane, in image units.
    pub track_margin: f64,
    /// Side of the static-cue patch in the top-left corner, in observation pixels.
    pub cue_patch: usize,
    /// Start each car at a uniformly random lap progress (else all at the start line).
    pub random_start: bool,
    /// RGB of the cars, in lane order for the static cue; the first is driven under the dynamic cue.
    pub car_colours: Vec<[f32; 3]>,
    /// RGB of the ground around the track.
    pub background_colour: [f32; 3],
    /// RGB of the tarmac.
    pub track_colour: [f32; 3],
    pub track: TrackConfig,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            n_cars: 2,
            cue: Cue::Static,
            episode_steps: 100,
            velocities: (1..=10).map(|i| i as f64 / 100.0).collect(),
            lap_length: 2.0,
            velocity_noise: 0.1,
            crash_reward: -10.0,
            image_size: 16,
            render_scale: 8,
            car_radius: 0.035,
            lane_spacing: 0.06,
            track_margin: 0.04,
            cue_patch: 2,
            random_start: true,
            car_colours: vec![[0.9, 0.1, 0.1], [0.1, 0.3, 0.95], [0.1, 0.8, 0.2], [0.95, 0.85, 0.1]],
            background_colour: [0.15, 0.35, 0.15],
            track_colour: [0.45, 0.45, 0.45],
            track: TrackConfig::default(),
        }
    }
}

/// A rounded rectangle centred in the image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackConfig {
    /// Width of the centre line's rectangle, in image units.
    pub width: f64,
    /// Height of the centre line's rectangle, in image units.
    pub height: f64,
    /// The four corners in driving order: top-right, bottom-right, bottom-left, top-left.
    pub corners: Vec<CornerConfig>,
}

impl Default for TrackConfig {
    /// One tight hairpin (top-right) and three sweeping corners that no velocity can break:
    /// most of the lap can be driven flat out, so knowing where the car is pays, while a random
    /// driver crashes at the hairpin about nine times per 100-step episode (calibrated: see
    /// `mtlrp calibrate` and the calibration tests).
    fn default() -> Self {
        let sweeping = CornerConfig { radius: 0.2, speed_limit: None };
        TrackConfig {
            width: 0.7,
            height: 0.7,
            corners: vec![
                CornerConfig { radius: 0.13, speed_limit: Some(0.067) },
                sweeping.clone(),
                sweeping.clone(),
                sweeping,
            ],
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CornerConfig {
    /// Radius of the centre line in the corner, in image units.
    pub radius: f64,
    /// Realised velocity above which a car crashes here; none: no limit.
    #[serde(default)]
    pub speed_limit: Option<f64>,
}

/// Which encoder to learn (`[model]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelConfig {
    /// `"mtlrp"` (gated network, Eq. 2) or `"lrp"` (one linear map).
    pub method: Method,
    /// T: gate units of MT-LRP (more than the number of tasks).
    pub gates: usize,
    /// M: state dimension of MT-LRP (per task).
    pub state_dim: usize,
    /// M of the LRP baseline (the paper reports LRP-4; LRP-2 too).
    pub lrp_state_dim: usize,
    /// MT-LRP's φ_pre, features shared by every task before the gating tensor: `[]` is the
    /// identity (the paper's experiments), `[F]` one linear layer of F features, `[H, F]` a
    /// ReLU layer of H units and then F features (and so on).
    pub phi_pre: Vec<usize>,
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig { method: Method::Mtlrp, gates: 5, state_dim: 2, lrp_state_dim: 4, phi_pre: Vec::new() }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Mtlrp,
    Lrp,
}

/// The loss weights (`[loss]`, paper §5.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LossSection {
    /// `"none"`, `"consistency"`, `"separation"` or `"both"` (the ablation of Fig. 7).
    pub task_coherence: TaskCoherence,
    pub temporal: f64,
    pub proportionality: f64,
    pub causality: f64,
    pub repeatability: f64,
    /// ω_τ, on the task-coherence terms.
    pub task_coherence_weight: f64,
    /// L1 weight on φ's weights.
    pub l1: f64,
}

impl Default for LossSection {
    fn default() -> Self {
        let d = LossConfig::new();
        LossSection {
            task_coherence: d.task_coherence,
            temporal: d.temporal,
            proportionality: d.proportionality,
            causality: d.causality,
            repeatability: d.repeatability,
            task_coherence_weight: d.task_coherence_weight,
            l1: d.l1,
        }
    }
}

impl LossSection {
    pub fn to_model(&self) -> LossConfig {
        LossConfig::new()
            .with_task_coherence(self.task_coherence)
            .with_temporal(self.temporal)
            .with_proportionality(self.proportionality)
            .with_causality(self.causality)
            .with_repeatability(self.repeatability)
            .with_task_coherence_weight(self.task_coherence_weight)
            .with_l1(self.l1)
    }
}

/// Training of the encoder (`[train]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainSection {
    /// Passes over the training transitions.
    pub epochs: usize,
    /// Adam's learning rate.
    pub lr: f64,
    /// Transitions per minibatch (B; the pair terms are over B × B pairs).
    pub batch_size: usize,
    /// Fraction of episodes held out for the validation losses (0: none).
    pub validation_fraction: f64,
    /// Adam's ε (PyTorch's and Lasagne's 1e-8; Burn's default would be 1e-5).
    pub adam_epsilon: f64,
}

impl Default for TrainSection {
    fn default() -> Self {
        let d = TrainConfig::new();
        TrainSection {
            epochs: d.epochs,
            lr: d.learning_rate,
            batch_size: d.batch_size,
            validation_fraction: d.validation_fraction,
            adam_epsilon: d.adam_epsilon as f64,
        }
    }
}

impl TrainSection {
    pub fn to_model(&self, seed: u64) -> TrainConfig {
        TrainConfig::new()
            .with_epochs(self.epochs)
            .with_learning_rate(self.lr)
            .with_batch_size(self.batch_size)
            .with_validation_fraction(self.validation_fraction)
            .with_adam_epsilon(self.adam_epsilon as f32)
            .with_seed(seed)
    }
}

impl ModelConfig {
    /// The network to train for `method` on observations of width `n_inputs`.
    pub fn encoder(&self, method: Method, n_inputs: usize) -> EncoderConfig {
        match method {
            Method::Mtlrp => EncoderConfig::Gated(
                GatedConfig::new()
                    .with_n_inputs(n_inputs)
                    .with_n_gates(self.gates)
                    .with_state_dim(self.state_dim)
                    .with_phi_pre(self.phi_pre.clone()),
            ),
            Method::Lrp => {
                EncoderConfig::Lrp(LrpConfig::new().with_n_inputs(n_inputs).with_state_dim(self.lrp_state_dim))
            }
        }
    }
}

/// Data collection.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CollectConfig {
    /// Probability of a uniformly random action in ε-greedy exploration.
    pub epsilon: f64,
    /// Episodes per task (one per task per round).
    pub episodes_per_task: usize,
}

impl Default for CollectConfig {
    fn default() -> Self {
        CollectConfig { epsilon: 0.3, episodes_per_task: 40 }
    }
}

impl Config {
    /// Reads and validates a config file.
    pub fn load(path: &Path) -> Result<Config, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parses and validates config text; `path` only names the source in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Config, Error> {
        let config: Config = toml::from_str(text)
            .map_err(|e| Error::ConfigParse { path: path.to_path_buf(), message: e.to_string() })?;
        config.validate(path)?;
        Ok(config)
    }

    pub fn validate(&self, path: &Path) -> Result<(), Error> {
        let check = Checker { path };
        self.env.validate(&check)?;
        self.collect.validate(&check)?;
        self.validate_learning(&check)?;
        validate_rl(&self.rl, &check)?;
        validate_experiment(&self.experiment, &check)
    }
}

/// Builds range errors that name the file and the key.
struct Checker<'a> {
    path: &'a Path,
}

impl Checker<'_> {
    fn require(&self, ok: bool, key: &str, expected: &str, found: impl std::fmt::Debug) -> Result<(), Error> {
        if ok {
            return Ok(());
        }
        Err(Error::ConfigValue {
            path: PathBuf::from(self.path),
            key: key.to_string(),
            expected: expected.to_string(),
            found: format!("{found:?}"),
        })
    }

    fn unit_colour(&self, key: &str, c: &[f32; 3]) -> Result<(), Error> {
        let ok = c.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v));
        self.require(ok, key, "an RGB triple with values in [0, 1]", c)
    }
}

impl EnvConfig {
    fn validate(&self, check: &Checker) -> Result<(), Error> {
        let n = self.n_cars;
        check.require((1..=4).contains(&n), "env.n_cars", "an integer from 1 to 4", n)?;
        check.require(self.episode_steps >= 2, "env.episode_steps", "at least 2", self.episode_steps)?;
        let v = &self.velocities;
        let ascending = v.windows(2).all(|w| w[0] < w[1]);
        let ok = !v.is_empty() && ascending && v.iter().all(|x| x.is_finite() && *x > 0.0 && *x < 0.5);
        check.require(ok, "env.velocities", "a non-empty ascending list of velocities in (0, 0.5)", v)?;
        let lap = self.lap_length;
        let expected = "a length above twice the fastest velocity (a step covers under half a lap)";
        check.require(lap.is_finite() && lap > 2.0 * v[v.len() - 1], "env.lap_length", expected, lap)?;
        let s = self.velocity_noise;
        check.require((0.0..0.5).contains(&s), "env.velocity_noise", "a standard deviation in [0, 0.5)", s)?;
        let r = self.crash_reward;
        check.require(r.is_finite(), "env.crash_reward", "a finite number", r)?;
        check.require(
            (4..=256).contains(&self.image_size),
            "env.image_size",
            "an integer from 4 to 256",
            self.image_size,
        )?;
        check.require(
            (1..=32).contains(&self.render_scale),
            "env.render_scale",
            "an integer from 1 to 32",
            self.render_scale,
        )?;
        let c = self.car_radius;
        check.require(c > 0.0 && c < 0.25, "env.car_radius", "a radius in (0, 0.25) image units", c)?;
        let l = self.lane_spacing;
        check.require(l > 0.0 && l < 0.25, "env.lane_spacing", "a spacing in (0, 0.25) image units", l)?;
        let m = self.track_margin;
        check.require((0.0..0.25).contains(&m), "env.track_margin", "a margin in [0, 0.25) image units", m)?;
        check.require(
            self.cue_patch <= self.image_size / 2,
            "env.cue_patch",
            "at most half the image size",
            self.cue_patch,
        )?;
        let colours = &self.car_colours;
        check.require(
            colours.len() >= n,
            "env.car_colours",
            &format!("at least n_cars = {n} colours"),
            colours.len(),
        )?;
        for (i, c) in colours.iter().enumerate() {
            check.unit_colour(&format!("env.car_colours[{i}]"), c)?;
        }
        check.unit_colour("env.background_colour", &self.background_colour)?;
        check.unit_colour("env.track_colour", &self.track_colour)?;
        self.track.validate(check, self.max_lane_offset() + self.car_radius)
    }

    /// Offset of lane `lane` from the centre line: lanes are centred on it, `lane_spacing` apart.
    pub fn lane_offset(&self, lane: usize) -> f64 {
        (lane as f64 - (self.n_cars as f64 - 1.0) / 2.0) * self.lane_spacing
    }

    pub fn max_lane_offset(&self) -> f64 {
        (self.n_cars as f64 - 1.0) / 2.0 * self.lane_spacing
    }
}

impl TrackConfig {
    /// `clearance`: how far the outermost car reaches from the centre line.
    fn validate(&self, check: &Checker, clearance: f64) -> Result<(), Error> {
        let inside = |x: f64| x.is_finite() && x > 0.0 && x < 1.0 - 2.0 * clearance;
        check.require(
            inside(self.width),
            "env.track.width",
            "a width that keeps every lane inside the image",
            self.width,
        )?;
        check.require(
            inside(self.height),
            "env.track.height",
            "a height that keeps every lane inside the image",
            self.height,
        )?;
        check.require(self.corners.len() == 4, "env.track.corners", "exactly 4 corners", self.corners.len())?;
        for (i, c) in self.corners.iter().enumerate() {
            let key = format!("env.track.corners[{i}].radius");
            let expected = format!("a radius above the outermost car's reach ({clearance:.3})");
            check.require(c.radius.is_finite() && c.radius > clearance, &key, &expected, c.radius)?;
            if let Some(limit) = c.speed_limit {
                let key = format!("env.track.corners[{i}].speed_limit");
                check.require(limit.is_finite() && limit > 0.0, &key, "a positive velocity", limit)?;
            }
        }
        let r: Vec<f64> = self.corners.iter().map(|c| c.radius).collect();
        let sides = [
            ("width", self.width, r[3] + r[0]),
            ("height", self.height, r[0] + r[1]),
            ("width", self.width, r[1] + r[2]),
            ("height", self.height, r[2] + r[3]),
        ];
        for (name, side, radii) in sides {
            let expected = format!("the {name} at least the sum of its two corner radii ({radii:.3})");
            check.require(side >= radii, &format!("env.track.{name}"), &expected, side)?;
        }
        Ok(())
    }
}

impl Config {
    fn validate_learning(&self, check: &Checker) -> Result<(), Error> {
        let m = &self.model;
        check.require((1..=64).contains(&m.gates), "model.gates", "from 1 to 64 gate units", m.gates)?;
        check.require((1..=64).contains(&m.state_dim), "model.state_dim", "from 1 to 64", m.state_dim)?;
        check.require((1..=64).contains(&m.lrp_state_dim), "model.lrp_state_dim", "from 1 to 64", m.lrp_state_dim)?;
        let widths_ok = m.phi_pre.len() <= 4 && m.phi_pre.iter().all(|w| (1..=4096).contains(w));
        let expected = "at most 4 layer widths, each from 1 to 4096 ([] for the identity)";
        check.require(widths_ok, "model.phi_pre", expected, &m.phi_pre)?;
        let l = &self.loss;
        for (key, w) in [
            ("loss.temporal", l.temporal),
            ("loss.proportionality", l.proportionality),
            ("loss.causality", l.causality),
            ("loss.repeatability", l.repeatability),
            ("loss.task_coherence_weight", l.task_coherence_weight),
            ("loss.l1", l.l1),
        ] {
            check.require(w.is_finite() && w >= 0.0, key, "a finite weight ≥ 0", w)?;
        }
        let t = &self.train;
        check.require(t.epochs >= 1, "train.epochs", "at least 1", t.epochs)?;
        check.require(t.lr.is_finite() && t.lr > 0.0, "train.lr", "a positive learning rate", t.lr)?;
        check.require(t.batch_size >= 2, "train.batch_size", "at least 2 (the priors compare pairs)", t.batch_size)?;
        let v = t.validation_fraction;
        check.require((0.0..1.0).contains(&v), "train.validation_fraction", "a fraction in [0, 1)", v)?;
        let e = t.adam_epsilon;
        check.require(e.is_finite() && e > 0.0, "train.adam_epsilon", "a positive number", e)
    }
}

fn validate_rl(rl: &RlConfig, check: &Checker) -> Result<(), Error> {
    check.require(rl.k >= 1, "rl.k", "at least 1 neighbour", rl.k)?;
    check.require((0.0..1.0).contains(&rl.gamma), "rl.gamma", "a discount factor in [0, 1)", rl.gamma)?;
    check.require(
        (1..=64).contains(&rl.grid_size),
        "rl.grid_size",
        "from 1 to 64 points per dimension",
        rl.grid_size,
    )?;
    check.require(rl.n_prototypes >= 1, "rl.n_prototypes", "at least 1", rl.n_prototypes)?;
    check.require(rl.max_sweeps >= 1, "rl.max_sweeps", "at least 1", rl.max_sweeps)?;
    check.require(rl.tolerance > 0.0 && rl.tolerance.is_finite(), "rl.tolerance", "a positive number", rl.tolerance)?;
    let c = rl.prior_weight;
    check.require(c >= 0.0 && c.is_finite(), "rl.prior_weight", "a weight ≥ 0", c)?;
    let n = rl.test_episodes_per_task;
    check.require(n >= 1, "rl.test_episodes_per_task", "at least 1", n)?;
    check.require(rl.pca_components >= 1, "rl.pca_components", "at least 1", rl.pca_components)
}

fn validate_experiment(e: &ExperimentConfig, check: &Checker) -> Result<(), Error> {
    check.require(!e.methods.is_empty(), "experiment.methods", "at least one method", &e.methods)?;
    check.require(e.repetitions >= 1, "experiment.repetitions", "at least 1", e.repetitions)?;
    check.require(e.episodes_per_task >= 1, "experiment.episodes_per_task", "at least 1", e.episodes_per_task)?;
    check.require(e.retrain_every >= 1, "experiment.retrain_every", "at least 1 round", e.retrain_every)?;
    check.require(e.threads <= 1024, "experiment.threads", "0 (all cores) or a thread count", e.threads)
}

impl CollectConfig {
    fn validate(&self, check: &Checker) -> Result<(), Error> {
        let e = self.epsilon;
        check.require((0.0..=1.0).contains(&e), "collect.epsilon", "a probability in [0, 1]", e)?;
        let n = self.episodes_per_task;
        check.require(n >= 1, "collect.episodes_per_task", "at least 1", n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Config, Error> {
        Config::parse(text, Path::new("test.toml"))
    }

    #[test]
    fn empty_file_gives_the_defaults() {
        assert_eq!(parse("").unwrap(), Config::default());
    }

    #[test]
    fn lanes_are_centred_on_the_centre_line() {
        let env = EnvConfig { n_cars: 3, lane_spacing: 0.1, ..Default::default() };
        let offsets: Vec<f64> = (0..3).map(|l| env.lane_offset(l)).collect();
        assert_eq!(offsets, vec![-0.1, 0.0, 0.1]);
    }

    #[test]
    fn errors_name_file_and_key() {
        let msg = parse("[env]\nn_cars = 0\n").unwrap_err().to_string();
        assert!(msg.contains("test.toml") && msg.contains("env.n_cars"), "{msg}");
        let msg = parse("[collect]\nepsilon = 1.5\n").unwrap_err().to_string();
        assert!(msg.contains("collect.epsilon") && msg.contains("[0, 1]"), "{msg}");
        let msg = parse("[env]\nn_carz = 2\n").unwrap_err().to_string();
        assert!(msg.contains("test.toml") && msg.contains("n_carz"), "{msg}");
        let msg = parse("[env]\nn_cars = \"two\"\n").unwrap_err().to_string();
        assert!(msg.contains("test.toml") && msg.contains("n_cars"), "{msg}");
    }
}
