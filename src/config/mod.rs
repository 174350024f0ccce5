//! Configs: TOML files in sections, one file of this folder per section, each owning its
//! struct, its defaults and its `validate`. Every key has a documented default, unknown keys
//! are rejected, and validation checks ranges, naming the file and the key in its errors.
//! Command-line overrides are applied to a loaded config and validated again by the same
//! rules (see [`Config::validate`]).

mod collect;
mod env;
mod experiment;
pub mod keys;
mod loss;
mod method;
mod model;
mod rl;
mod train;

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::error::Error;
pub use collect::CollectConfig;
pub use env::{rgb, CornerConfig, Cue, EnvConfig, TrackConfig};
pub use experiment::{ExperimentConfig, Figure};
pub use loss::LossSection;
pub use method::{Method, METHOD_NAMES};
pub use model::{EncoderKind, ModelConfig};
pub use rl::{PrototypeKind, RlConfig};
pub use train::TrainSection;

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

impl Config {
    /// Reads and validates a config file.
    pub fn load(path: &Path) -> Result<Config, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::read(path, e))?;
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
        self.validate_with(&Checker { path, seen: None })
    }

    /// What validation requires of each key it checks (`"an integer from 1 to 4"`), as it
    /// checks this config: the ranges `mtlrp config` prints, which therefore cannot drift from
    /// the checks. Keys checked per entry appear per entry (`env.track.corners[0].radius`).
    pub fn ranges(&self) -> std::collections::BTreeMap<String, String> {
        let seen = std::cell::RefCell::new(std::collections::BTreeMap::new());
        // A config that fails a check stops there: the ranges of a valid one are complete.
        let _ = self.validate_with(&Checker { path: Path::new("<ranges>"), seen: Some(&seen) });
        seen.into_inner()
    }

    fn validate_with(&self, check: &Checker) -> Result<(), Error> {
        self.env.validate(check)?;
        self.collect.validate(check)?;
        self.model.validate(check)?;
        self.loss.validate(check)?;
        self.train.validate(check)?;
        self.rl.validate(check)?;
        self.experiment.validate(check)
    }
}

/// Builds range errors that name the file and the key; records what each key must be, where
/// asked to (see [`Config::ranges`]).
struct Checker<'a> {
    path: &'a Path,
    seen: Option<&'a std::cell::RefCell<std::collections::BTreeMap<String, String>>>,
}

impl Checker<'_> {
    fn require(&self, ok: bool, key: &str, expected: &str, found: impl std::fmt::Debug) -> Result<(), Error> {
        if let Some(seen) = self.seen {
            seen.borrow_mut().insert(key.to_string(), expected.to_string());
        }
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

    fn unit_colour(&self, key: &str, c: &[f64; 3]) -> Result<(), Error> {
        let ok = c.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v));
        self.require(ok, key, "an RGB triple with values in [0, 1]", c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Through serde_json's Value (as experiment.json is written) every float comes back as
    /// written: f32 fields would print 0.15 as 0.15000000596046448.
    #[test]
    fn configs_write_their_floats_as_written() {
        for (name, text) in keys::SCENARIOS {
            let cfg = Config::parse(text, Path::new(name)).unwrap();
            let json = serde_json::to_value(&cfg).unwrap().to_string();
            let long = json.split(|c: char| !(c.is_ascii_digit() || c == '.')).find(|t| t.len() > 12);
            assert_eq!(long, None, "{name}: {json:.400}");
            assert!(json.contains("[0.15,0.35,0.15]"), "{name}: background colour as written");
        }
    }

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
