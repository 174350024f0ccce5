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
mod overrides;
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
pub use overrides::{set_dotted, Overrides};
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
        Self::load_with(path, &Overrides::default())
    }

    /// Reads a config file, lays `overrides` over its keys and validates the result.
    pub fn load_with(path: &Path, overrides: &Overrides) -> Result<Config, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::read(path, e))?;
        overrides.apply(&text, path)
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

    /// Brings a config that mtlrp stored (a checkpoint's `config.json`, a stopped training's
    /// `resume.json`, an experiment's `experiment.json`) up to today's keys. A key it lacks
    /// because an older mtlrp wrote it gets the value that version trained with, not today's
    /// default, so an old training is neither resumed nor described under a changed setting.
    pub fn upgrade_stored(value: &mut serde_json::Value) {
        let Some(train) = value.get_mut("train").and_then(serde_json::Value::as_object_mut) else {
            return;
        };
        // Before `train.final_lr` the rate was constant: `train.lr` at every epoch.
        if !train.contains_key("final_lr") {
            let lr = train.get("lr").cloned().unwrap_or_else(|| TrainSection::default().lr.into());
            train.insert("final_lr".into(), lr);
        }
    }

    /// A config that mtlrp stored, read with [`Config::upgrade_stored`].
    pub fn from_stored(mut value: serde_json::Value) -> serde_json::Result<Config> {
        Self::upgrade_stored(&mut value);
        serde_json::from_value(value)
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
        self.experiment.validate(check)?;
        self.check_rows(check)
    }

    /// The rows that `collect` or an experiment gathers, bounded as a whole (each factor is
    /// bounded by its own section).
    fn check_rows(&self, check: &Checker) -> Result<(), Error> {
        let per_episode_round = self.env.n_cars * self.env.episode_steps;
        let expected = format!(
            "from 1 to 100 000 episodes, and at most {} rows in all (env.n_cars × env.episode_steps × episodes)",
            grouped(MAX_ROWS)
        );
        for (key, episodes) in [
            ("collect.episodes_per_task", self.collect.episodes_per_task),
            ("experiment.episodes_per_task", self.experiment.episodes_per_task),
        ] {
            check.require(per_episode_round * episodes <= MAX_ROWS, key, &expected, episodes)?;
        }
        Ok(())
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

    /// A count from `lo` to `hi`: the bounds that keep every loop and allocation it sizes finite.
    fn count(&self, key: &str, value: usize, lo: usize, hi: usize) -> Result<(), Error> {
        let expected = format!("from {} to {}", grouped(lo), grouped(hi));
        self.require((lo..=hi).contains(&value), key, &expected, value)
    }

    /// A positive number up to `max` that is still a normal number in the f32 the model
    /// computes in (1e-50 would become 0).
    fn positive_f32(&self, key: &str, value: f64, max: f64) -> Result<(), Error> {
        let ok = value.is_finite() && value > 0.0 && value <= max && (value as f32).is_normal();
        let expected = format!("a positive number from {:.1e} (f32's least normal) to {max}", f32::MIN_POSITIVE);
        self.require(ok, key, &expected, value)
    }

    /// No entry twice: each names a run, a column or a folder of its own. The error shows the
    /// repeated entry.
    fn unique<T: PartialEq + std::fmt::Display>(&self, key: &str, expected: &str, items: &[T]) -> Result<(), Error> {
        match items.iter().enumerate().find(|(i, x)| items[..*i].contains(x)) {
            Some((_, repeated)) => self.require(false, key, expected, format_args!("{repeated} twice")),
            None => self.require(true, key, expected, ()),
        }
    }

    fn unit_colour(&self, key: &str, c: &[f64; 3]) -> Result<(), Error> {
        let ok = c.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v));
        self.require(ok, key, "an RGB triple with values in [0, 1]", c)
    }
}

/// `n` with its thousands spaced as the docs write them: 100 000.
fn grouped(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(' ');
        }
        out.push(c);
    }
    out
}

/// Most rows (time steps) a config may ask to collect: 4 million, 12 GB of 768-wide f32
/// observations. The episodes, steps and tasks that multiply to it are each bounded too.
pub const MAX_ROWS: usize = 4_000_000;

/// The dotted keys (`train.final_lr`) where two configs, as JSON, differ.
pub fn differing_keys(a: &serde_json::Value, b: &serde_json::Value) -> Vec<String> {
    keys_differing(a, b, "")
}

fn keys_differing(a: &serde_json::Value, b: &serde_json::Value, prefix: &str) -> Vec<String> {
    match (a, b) {
        (serde_json::Value::Object(a), serde_json::Value::Object(b)) => {
            let mut names: Vec<&String> = a.keys().chain(b.keys()).collect();
            names.sort();
            names.dedup();
            let null = serde_json::Value::Null;
            let key = |name: &str| if prefix.is_empty() { name.to_string() } else { format!("{prefix}.{name}") };
            names
                .into_iter()
                .flat_map(|n| keys_differing(a.get(n).unwrap_or(&null), b.get(n).unwrap_or(&null), &key(n)))
                .collect()
        }
        _ if a == b => Vec::new(),
        _ => vec![prefix.to_string()],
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

    /// A config stored before `train.final_lr` existed trained at a constant rate: read back,
    /// it says so (its own `lr`), not today's falling default; one that has the key keeps it.
    #[test]
    fn a_stored_config_without_final_lr_reads_as_the_constant_rate_it_trained_with() {
        let mut old = serde_json::to_value(Config::default()).unwrap();
        let train = old["train"].as_object_mut().unwrap();
        train.remove("final_lr");
        train.insert("lr".into(), 0.003.into());
        let read = Config::from_stored(old).unwrap();
        assert_eq!((read.train.lr, read.train.final_lr), (0.003, 0.003));
        let now = Config::from_stored(serde_json::to_value(Config::default()).unwrap()).unwrap();
        assert_eq!(now, Config::default());
        assert_eq!(Config::default().train.final_lr, 0.0005);
    }

    #[test]
    fn grouped_spaces_thousands() {
        let shown: Vec<String> = [0, 999, 1000, 100_000, 4_000_000].into_iter().map(grouped).collect();
        assert_eq!(shown, ["0", "999", "1 000", "100 000", "4 000 000"]);
    }

    #[test]
    fn bounds_and_f32_precision_and_repeats_are_errors_naming_the_key() {
        for (text, key) in [
            ("[collect]\nepisodes_per_task = 9223372036854775807\n", "collect.episodes_per_task"),
            ("[env]\nepisode_steps = 1000000000\n", "env.episode_steps"),
            ("[env]\nepisode_steps = 100000\n[collect]\nepisodes_per_task = 100000\n", "collect.episodes_per_task"),
            ("[experiment]\nepisodes_per_task = 1000000000000\n", "experiment.episodes_per_task"),
            ("[train]\nepochs = 1000000000\n", "train.epochs"),
            ("[train]\nadam_epsilon = 1e-50\n", "train.adam_epsilon"),
            ("[train]\nlr = 1e300\n", "train.lr"),
            ("[train]\nbatch_size = 1000000\n", "train.batch_size"),
            ("[env]\ncrash_reward = 1e300\n", "env.crash_reward"),
            ("[loss]\ntemporal = 1e300\n", "loss.temporal"),
            ("[loss]\ntemporal = -100.0\n", "loss.temporal"),
            ("[rl]\nk = 1000000000\n", "rl.k"),
            ("[rl]\nn_prototypes = 1000000000\n", "rl.n_prototypes"),
            ("[rl]\nmax_sweeps = 1000000000000\n", "rl.max_sweeps"),
            ("[rl]\npca_components = 1000000\n", "rl.pca_components"),
            ("[experiment]\nrepetitions = 1000000\n", "experiment.repetitions"),
            ("[experiment]\nmethods = [\"raw\", \"lrp-4\", \"raw\"]\n", "experiment.methods"),
            ("[experiment]\nmethods = [\"mtlrp\", \"mtlrp-both\"]\n", "experiment.methods"),
        ] {
            let msg = parse(text).unwrap_err().to_string();
            assert!(msg.contains("test.toml") && msg.contains(key), "{text}: {msg}");
        }
        let msg = parse("[experiment]\nmethods = [\"raw\", \"raw\"]\n").unwrap_err().to_string();
        assert!(msg.contains("none twice") && msg.contains("found raw twice"), "{msg}");
        // The largest values still accepted.
        parse(
            "[env]\nepisode_steps = 100000\n[collect]\nepisodes_per_task = 20\n[experiment]\nepisodes_per_task = 20\n",
        )
        .unwrap();
        parse("[train]\nadam_epsilon = 1e-37\nlr = 1000.0\n").unwrap();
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
