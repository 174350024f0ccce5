//! Config keys replaced by dotted name (`experiment.seed = 3`) over a config's own text: a
//! sweep's `[set]` and grid, and `--overlay FILE --set KEY=VALUE` of `mtlrp experiment` (over
//! its config) and of `mtlrp reproduce` (over every figure's embedded config).
//!
//! An overlay is a partial config file: the keys it names replace the figure's, every other key
//! keeps the figure's value.
//!
//! ```toml
//! # configs/overlays/paper-settings.toml
//! [train]
//! final_lr = 0.005
//! [loss]
//! causality = 1.0
//! ```

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::Config;
use crate::error::Error;

/// Keys to replace, by dotted name, with their TOML values.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Overrides(BTreeMap<String, toml::Value>);

impl Overrides {
    /// Reads an overlay file: a partial config, valid on its own (so that a misspelt key is an
    /// error naming this file), flattened to dotted keys.
    pub fn load_overlay(path: &Path) -> Result<Overrides, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::read(path, e))?;
        Config::parse(&text, path)?;
        let table: toml::Table = toml::from_str(&text)
            .map_err(|e| Error::ConfigParse { path: path.to_path_buf(), message: e.to_string() })?;
        let mut overrides = Overrides::default();
        flatten("", table, &mut overrides.0);
        Ok(overrides)
    }

    /// Parses a command line's `KEY=VALUE`, VALUE in TOML (`3`, `0.005`, `"dynamic"`, `[2, 3]`);
    /// a bare word that is no TOML value is a string (`env.cue=dynamic`).
    pub fn parse_set(arg: &str) -> Result<(String, toml::Value), String> {
        let (key, value) = arg.split_once('=').ok_or_else(|| format!("`{arg}`: expected KEY=VALUE"))?;
        let key = key.trim();
        if key.is_empty() || key.split('.').any(str::is_empty) {
            return Err(format!("`{arg}`: expected a dotted key such as experiment.seed before `=`"));
        }
        let value = value.trim();
        let parsed = toml::from_str::<toml::Table>(&format!("v = {value}")).ok().and_then(|mut t| t.remove("v"));
        Ok((key.to_string(), parsed.unwrap_or_else(|| toml::Value::String(value.to_string()))))
    }

    /// Sets `key` to `value`, over an earlier value of the same key.
    pub fn insert(&mut self, key: String, value: toml::Value) {
        self.0.insert(key, value);
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// `text`'s config with these keys replaced, validated; `source` names `text` in errors,
    /// which also list the overrides.
    pub fn apply(&self, text: &str, source: &Path) -> Result<Config, Error> {
        if self.is_empty() {
            return Config::parse(text, source);
        }
        let parse_error = |message: String| Error::ConfigParse { path: source.to_path_buf(), message };
        let mut table: toml::Table = toml::from_str(text).map_err(|e| parse_error(e.to_string()))?;
        for (key, value) in &self.0 {
            set_dotted(&mut table, key, value.clone()).map_err(|m| parse_error(format!("override `{key}`: {m}")))?;
        }
        let text = toml::to_string(&table).expect("a TOML table serialises");
        Config::parse(&text, &PathBuf::from(format!("{} with {}", source.display(), self.describe())))
    }

    /// Checks the overrides on their own, laid over the defaults, so that a misspelt key or a
    /// bad value is an error naming `source` (the command line's options) before anything runs.
    pub fn validate(&self, source: &str) -> Result<(), Error> {
        self.apply("", Path::new(source)).map(|_| ())
    }

    /// The overrides in one line: "experiment.seed = 3, loss.causality = 1.0".
    pub fn describe(&self) -> String {
        let pairs: Vec<String> = self.0.iter().map(|(key, value)| format!("{key} = {value}")).collect();
        pairs.join(", ")
    }
}

/// Adds every leaf of `table` to `out` under its dotted name (arrays are leaves).
fn flatten(prefix: &str, table: toml::Table, out: &mut BTreeMap<String, toml::Value>) {
    for (key, value) in table {
        let name = if prefix.is_empty() { key } else { format!("{prefix}.{key}") };
        match value {
            toml::Value::Table(inner) => flatten(&name, inner, out),
            leaf => {
                out.insert(name, leaf);
            }
        }
    }
}

/// Sets `a.b.c = value` in `table`, creating sections as needed.
pub fn set_dotted(table: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    let (last, sections) = parts.split_last().ok_or("empty key")?;
    let mut current = table;
    for section in sections {
        let entry = current.entry(section.to_string()).or_insert_with(|| toml::Value::Table(Default::default()));
        current = entry.as_table_mut().ok_or_else(|| format!("`{section}` is not a section"))?;
    }
    current.insert(last.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_set_argument_is_a_toml_value_or_else_a_string() {
        let value = |arg: &str| Overrides::parse_set(arg).unwrap();
        assert_eq!(value("experiment.seed=3"), ("experiment.seed".into(), toml::Value::Integer(3)));
        assert_eq!(value("train.final_lr = 0.005"), ("train.final_lr".into(), toml::Value::Float(0.005)));
        assert_eq!(value("env.cue=dynamic"), ("env.cue".into(), toml::Value::String("dynamic".into())));
        assert_eq!(value("env.cue=\"dynamic\""), ("env.cue".into(), toml::Value::String("dynamic".into())));
        let list = toml::Value::Array(vec![toml::Value::Integer(2), toml::Value::Integer(3)]);
        assert_eq!(value("model.phi_pre=[2, 3]"), ("model.phi_pre".into(), list));
        for bad in ["experiment.seed", "=3", "experiment..seed=3"] {
            assert!(Overrides::parse_set(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn overrides_replace_only_their_keys_and_are_validated() {
        let mut overrides = Overrides::default();
        overrides.insert("experiment.seed".into(), toml::Value::Integer(3));
        overrides.insert("loss.causality".into(), toml::Value::Float(1.0));
        let base = "[env]\nn_cars = 3\n[loss]\ncausality = 2.0\nrepeatability = 4.0\n";
        let cfg = overrides.apply(base, Path::new("base.toml")).unwrap();
        assert_eq!((cfg.experiment.seed, cfg.loss.causality, cfg.loss.repeatability), (3, 1.0, 4.0));
        assert_eq!(cfg.env.n_cars, 3);
        assert_eq!(overrides.describe(), "experiment.seed = 3, loss.causality = 1.0");

        overrides.insert("env.n_cars".into(), toml::Value::Integer(9));
        let err = overrides.apply(base, Path::new("base.toml")).unwrap_err().to_string();
        assert!(err.contains("base.toml with") && err.contains("env.n_cars"), "{err}");
    }
}
