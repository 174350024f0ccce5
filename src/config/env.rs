//! `[env]`: the slot-car simulator (paper §5.1) — cars, velocities, rewards, rendering and the
//! track.

use serde::{Deserialize, Serialize};

use super::Checker;
use crate::error::Error;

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
    /// RGB of the cars, in lane order for the static cue; the first is driven under the dynamic
    /// cue. Colours are f64 here, as written, so that a config written back (config.json,
    /// experiment.json) holds 0.15, not the f32's 0.15000000596046448; the renderer draws
    /// them as f32 ([`rgb`]).
    pub car_colours: Vec<[f64; 3]>,
    /// RGB of the ground around the track.
    pub background_colour: [f64; 3],
    /// RGB of the tarmac.
    pub track_colour: [f64; 3],
    pub track: TrackConfig,
}

/// A config colour as the f32 RGB the renderer draws.
pub fn rgb(c: [f64; 3]) -> [f32; 3] {
    c.map(|v| v as f32)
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

impl EnvConfig {
    /// The scenario as one line of JSON: what the simulator writes into its datasets
    /// (`scenario`) and checkpoints record of their data.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("an env config serialises")
    }

    /// The `env.` keys whose values differ between `self` and the scenario `json` (as
    /// [`EnvConfig::to_json`] writes it), or why `json` is no scenario of this version.
    pub fn differences(&self, json: &str) -> Result<Vec<String>, String> {
        let theirs: serde_json::Value = serde_json::from_str(json).map_err(|e| e.to_string())?;
        let ours = serde_json::to_value(self).expect("an env config serialises");
        let (Some(ours), Some(theirs)) = (ours.as_object(), theirs.as_object()) else {
            return Err("expected a JSON object".into());
        };
        let mut keys: Vec<&String> = ours.keys().chain(theirs.keys()).collect();
        keys.sort();
        keys.dedup();
        Ok(keys.into_iter().filter(|k| ours.get(*k) != theirs.get(*k)).map(|k| format!("env.{k}")).collect())
    }

    pub(super) fn validate(&self, check: &Checker) -> Result<(), Error> {
        let n = self.n_cars;
        check.require((1..=4).contains(&n), "env.n_cars", "an integer from 1 to 4", n)?;
        check.count("env.episode_steps", self.episode_steps, 2, 100_000)?;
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
        // Rewards are stored and summed in f32.
        let expected = "a reward from -1 000 000 to 1 000 000";
        check.require(r.is_finite() && r.abs() <= 1e6, "env.crash_reward", expected, r)?;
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
