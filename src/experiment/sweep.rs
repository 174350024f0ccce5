//! `mtlrp sweep`: a grid of config overrides over a base config, each point an experiment.
//!
//! A sweep file names a base config (relative to the sweep file) and a grid over dotted keys:
//!
//! ```toml
//! base = "../fig3-static.toml"
//! [set]                          # applied to every point
//! "experiment.repetitions" = 3
//! [grid]                         # every combination is a point
//! "model.gates" = [2, 3, 5, 8]
//! "train.lr" = [0.001, 0.005]
//! ```
//!
//! Points are numbered in a fixed order (the grid keys sorted, the last varying fastest) and
//! named after their values, so that `--shard K/N` (points whose index ≡ K mod N) splits a sweep
//! over machines with no coordination. Each point runs in `DIR/points/NAME/` with its resolved
//! config saved there as `config.toml`; a rerun skips finished points (and resumes unfinished
//! ones). `--merge` gathers every finished point into `sweep.csv` and a PNG per swept key.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::results::Summary;
use super::run_experiments;
pub use super::shard::Shard;
use crate::config::{set_dotted, Config};
use crate::error::{Error, Result};
use crate::io::{read_json, write_new_text, write_text};
use crate::plot::{line_chart, method_colour, Labels, Series};
use mtlrp_model::Backend;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    base: PathBuf,
    #[serde(default)]
    set: BTreeMap<String, toml::Value>,
    grid: BTreeMap<String, Vec<toml::Value>>,
}

/// One grid point: its index, name, the values of the swept keys, and its config.
#[derive(Debug, Clone)]
pub struct SweepPoint {
    pub index: usize,
    pub name: String,
    pub values: Vec<(String, toml::Value)>,
    pub config: Config,
    pub toml: String,
}

/// A parsed sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub keys: Vec<String>,
    pub points: Vec<SweepPoint>,
}

/// Most points a sweep grid may have; each is a whole experiment.
pub const MAX_POINTS: usize = 10_000;

fn sweep_error(path: &Path, message: impl Into<String>) -> Error {
    Error::ConfigParse { path: path.to_path_buf(), message: message.into() }
}

impl Sweep {
    pub fn load(path: &Path) -> Result<Sweep> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::read(path, e))?;
        let file: SweepFile = toml::from_str(&text).map_err(|e| sweep_error(path, e.to_string()))?;
        let base_path = path.parent().unwrap_or(Path::new(".")).join(&file.base);
        let base_text = std::fs::read_to_string(&base_path).map_err(|e| Error::read(&base_path, e))?;
        // The base must be a valid config of its own, so that its errors name it, not the sweep.
        Config::parse(&base_text, &base_path)?;
        let mut base: toml::Table = toml::from_str(&base_text).map_err(|e| sweep_error(&base_path, e.to_string()))?;
        for (key, value) in &file.set {
            set_dotted(&mut base, key, value.clone()).map_err(|m| sweep_error(path, format!("set.\"{key}\": {m}")))?;
        }
        if let Some((key, _)) = file.grid.iter().find(|(_, v)| v.is_empty()) {
            return Err(sweep_error(path, format!("grid.\"{key}\" has no values")));
        }
        let keys: Vec<String> = file.grid.keys().cloned().collect();
        let total = file.grid.values().try_fold(1usize, |n, v| n.checked_mul(v.len())).filter(|&n| n <= MAX_POINTS);
        let Some(total) = total else {
            return Err(sweep_error(path, format!("the grid has more than {MAX_POINTS} points")));
        };
        // After the bound: the check for repeats is quadratic in a key's values.
        if let Some((key, _)) = file.grid.iter().find(|(_, v)| v.iter().enumerate().any(|(i, x)| v[..i].contains(x))) {
            return Err(sweep_error(path, format!("grid.\"{key}\" lists a value twice (points must differ)")));
        }
        let mut points = Vec::with_capacity(total);
        for index in 0..total {
            let values = combination(&file.grid, index);
            let mut table = base.clone();
            for (key, value) in &values {
                set_dotted(&mut table, key, value.clone())
                    .map_err(|m| sweep_error(path, format!("grid.\"{key}\": {m}")))?;
            }
            let toml = toml::to_string(&table).expect("a TOML table serialises");
            let name = point_name(index, &values);
            let source = PathBuf::from(format!("{} (point {name})", path.display()));
            let config = Config::parse(&toml, &source)?;
            points.push(SweepPoint { index, name, values, config, toml });
        }
        Ok(Sweep { keys, points })
    }
}

/// The `index`-th combination of the grid, the last key varying fastest.
fn combination(grid: &BTreeMap<String, Vec<toml::Value>>, mut index: usize) -> Vec<(String, toml::Value)> {
    let mut values: Vec<(String, toml::Value)> = Vec::with_capacity(grid.len());
    for (key, options) in grid.iter().rev() {
        values.push((key.clone(), options[index % options.len()].clone()));
        index /= options.len();
    }
    values.reverse();
    values
}

fn point_name(index: usize, values: &[(String, toml::Value)]) -> String {
    let mut name = format!("p{index:03}");
    for (key, value) in values {
        let v = match value {
            toml::Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        write!(name, "_{key}={v}").expect("String");
    }
    name.chars().map(|c| if c.is_ascii_alphanumeric() || "._=-".contains(c) { c } else { '-' }).collect()
}

/// Runs the points of `shard` (all by default) into `out/points/`, on `backend`. The unfinished
/// points run side by side (see [`run_experiments`]): their encoders of a shape and training
/// settings train as one population, as the repetitions of one point do, and each point's
/// results are those it gets alone.
pub fn run_sweep(sweep: &Sweep, out: &Path, shard: Option<Shard>, backend: Backend) -> Result<Vec<PathBuf>> {
    let shard = shard.unwrap_or(Shard::ALL);
    claim_sweep_folder(sweep, out)?;
    let mine: Vec<&SweepPoint> = sweep.points.iter().filter(|p| p.index % shard.count == shard.index).collect();
    let dirs: Vec<PathBuf> = mine.iter().map(|p| out.join("points").join(&p.name)).collect();
    let mut pending = Vec::new();
    for (point, dir) in mine.iter().zip(&dirs) {
        if dir.join("summary.json").exists() {
            eprintln!("{}: finished, skipped", point.name);
            continue;
        }
        eprintln!("{}", point.name);
        write_text(&dir.join("config.toml"), &point.toml)?;
        pending.push((&point.config, dir.as_path()));
    }
    if let Some((first, _)) = pending.first() {
        run_experiments(&pending, first.experiment.threads, backend)?;
    }
    Ok(dirs)
}

/// Records the sweep's points in `out/sweep-points.json`, or checks that the folder holds the
/// same sweep (shards start at once on a shared folder: one writes it, the others check it).
fn claim_sweep_folder(sweep: &Sweep, out: &Path) -> Result<()> {
    let path = out.join("sweep-points.json");
    let index = serde_json::to_value(sweep.index()).expect("sweeps serialise");
    if write_new_text(&path, &(serde_json::to_string_pretty(&index).expect("JSON serialises") + "\n"))? {
        return Ok(());
    }
    let existing: serde_json::Value = read_json(&path)?;
    if existing == index {
        return Ok(());
    }
    Err(Error::input(
        format!("output folder {}", out.display()),
        format!("it holds another sweep ({} differs); choose another output folder or delete it", path.display()),
    ))
}

/// `DIR/sweep-points.json`: the keys and points of the sweep run in DIR (the same for every
/// shard), so that `--merge DIR` needs nothing else.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SweepIndex {
    pub keys: Vec<String>,
    pub points: Vec<PointIndex>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PointIndex {
    pub index: usize,
    pub name: String,
    pub values: Vec<(String, toml::Value)>,
}

impl Sweep {
    pub fn index(&self) -> SweepIndex {
        let points = self
            .points
            .iter()
            .map(|p| PointIndex { index: p.index, name: p.name.clone(), values: p.values.clone() })
            .collect();
        SweepIndex { keys: self.keys.clone(), points }
    }
}

pub fn read_index(out: &Path) -> Result<SweepIndex> {
    read_json(&out.join("sweep-points.json"))
}

/// The points of the sweep in `out` that have not finished (no `summary.json`), by name.
pub fn unfinished_points(out: &Path) -> Result<Vec<String>> {
    let sweep = read_index(out)?;
    let finished = |p: &PointIndex| out.join("points").join(&p.name).join("summary.json").exists();
    Ok(sweep.points.iter().filter(|p| !finished(p)).map(|p| p.name.clone()).collect())
}

/// Gathers every finished point of the sweep in `out` into `sweep.csv` and one PNG per swept
/// key; returns the paths written and the number of finished points. A sweep with unfinished
/// points is an error naming them, unless `partial`.
pub fn merge_sweep(out: &Path, partial: bool) -> Result<(Vec<PathBuf>, usize)> {
    let missing = unfinished_points(out)?;
    if !missing.is_empty() && !partial {
        return Err(Error::input(
            format!("sweep {}", out.display()),
            format!(
                "{} point(s) have not finished: {}; run their shards first, or merge the finished ones \
                 with --partial",
                missing.len(),
                missing.join(", ")
            ),
        ));
    }
    let sweep = read_index(out)?;
    let mut csv = String::from("point");
    sweep.keys.iter().for_each(|k| write!(csv, ",{k}").expect("String"));
    csv.push_str(",method,samples,repetitions,reward,reward_sem,entropy,gates_used\n");
    let mut finished: Vec<(&PointIndex, Summary)> = Vec::new();
    for point in &sweep.points {
        let path = out.join("points").join(&point.name).join("summary.json");
        // A point that has not finished (or cannot be read) is left out of the merge.
        let Ok(text) = std::fs::read_to_string(&path) else { continue };
        let summary: Summary =
            serde_json::from_str(&text).map_err(|e| Error::Json { path: path.clone(), message: e.to_string() })?;
        for (method, curve) in &summary.methods {
            let Some(p) = curve.last() else { continue };
            write!(csv, "{}", point.name).expect("String");
            point.values.iter().for_each(|(_, v)| write!(csv, ",{v}").expect("String"));
            let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.6}"));
            writeln!(
                csv,
                ",{method},{},{},{:.4},{:.4},{},{}",
                p.samples,
                p.repetitions,
                p.reward,
                p.reward_sem,
                opt(p.entropy),
                opt(p.gates_used)
            )
            .expect("String");
        }
        finished.push((point, summary));
    }
    let mut written = vec![out.join("sweep.csv")];
    write_text(&written[0], &csv)?;
    for (k, key) in sweep.keys.iter().enumerate() {
        let path = out.join(format!("sweep-{}.png", key.replace('.', "_")));
        key_figure(&path, key, k, &finished)?;
        written.push(path);
    }
    Ok((written, finished.len()))
}

/// Final reward against the values of one swept key: one line per method and combination of
/// the other swept keys' values (nothing is averaged over them), a marker at each point.
/// Non-numeric values are placed at their index, named in the note under the chart.
fn key_figure(path: &Path, key: &str, k: usize, finished: &[(&PointIndex, Summary)]) -> Result<()> {
    let mut values: Vec<toml::Value> = Vec::new();
    for (p, _) in finished {
        if !values.contains(&p.values[k].1) {
            values.push(p.values[k].1.clone());
        }
    }
    let numeric = |v: &toml::Value| v.as_float().or(v.as_integer().map(|i| i as f64));
    let x_of = |v: &toml::Value| numeric(v).unwrap_or_else(|| values.iter().position(|u| u == v).unwrap_or(0) as f64);
    let methods: Vec<String> =
        finished.first().map(|(_, s)| s.methods.iter().map(|(m, _)| m.clone()).collect()).unwrap_or_default();
    let series: Vec<Series> = other_keys(k, finished)
        .iter()
        .flat_map(|others| methods.iter().map(move |m| (m, others)))
        .filter_map(|(m, others)| {
            let mut points: Vec<(f64, f64)> = finished
                .iter()
                .filter(|(p, _)| &other_values(p, k) == others)
                .filter_map(|(p, s)| s.curve(m).and_then(|c| c.last()).map(|last| (x_of(&p.values[k].1), last.reward)))
                .collect();
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            // A method keeps its colour of every other figure where it has one line.
            let (name, colour) = if others.is_empty() {
                (m.clone(), Some(method_colour(m)))
            } else {
                (format!("{m}, {}", others.join(", ")), None)
            };
            (!points.is_empty()).then_some(Series { name, points, colour, ..Series::default() })
        })
        .collect();
    let positions: Vec<String> =
        values.iter().enumerate().filter(|(_, v)| numeric(v).is_none()).map(|(i, v)| format!("{i} = {v}")).collect();
    let note = (!positions.is_empty()).then(|| format!("{key} at positions {}", positions.join(", ")));
    let title = format!("sweep over {key}");
    let labels = Labels { note: note.as_deref(), ..Labels::new(&title, key, "final mean reward per test episode") };
    line_chart(path, &labels, &series)
}

/// The values of every swept key but the `k`th, as `key=value`.
fn other_values(point: &PointIndex, k: usize) -> Vec<String> {
    point.values.iter().enumerate().filter(|(i, _)| *i != k).map(|(_, (key, v))| format!("{key}={v}")).collect()
}

/// The distinct [`other_values`] of the finished points, in order of appearance.
fn other_keys(k: usize, finished: &[(&PointIndex, Summary)]) -> Vec<Vec<String>> {
    let mut all: Vec<Vec<String>> = Vec::new();
    for (p, _) in finished {
        let others = other_values(p, k);
        if !all.contains(&others) {
            all.push(others);
        }
    }
    all
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_keys_figure_has_a_line_per_value_of_the_other_keys() {
        let point = |index: usize, a: i64, b: &str| PointIndex {
            index,
            name: format!("p{index}"),
            values: vec![("a".into(), toml::Value::Integer(a)), ("b".into(), toml::Value::from(b))],
        };
        let points = [point(0, 1, "x"), point(1, 1, "y"), point(2, 2, "x"), point(3, 2, "y")];
        assert_eq!(other_values(&points[1], 0), ["b=\"y\""]);
        assert_eq!(other_values(&points[1], 1), ["a=1"]);
        let finished: Vec<(&PointIndex, Summary)> =
            points.iter().map(|p| (p, Summary { title: String::new(), methods: Vec::new() })).collect();
        assert_eq!(other_keys(0, &finished), [vec!["b=\"x\"".to_string()], vec!["b=\"y\"".to_string()]]);
        assert_eq!(other_keys(1, &finished), [vec!["a=1".to_string()], vec!["a=2".to_string()]]);
    }

    #[test]
    fn combinations_enumerate_the_grid_last_key_fastest() {
        let mut grid = BTreeMap::new();
        grid.insert("a".to_string(), vec![toml::Value::Integer(1), toml::Value::Integer(2)]);
        grid.insert("b".to_string(), vec![toml::Value::from("x"), toml::Value::from("y"), toml::Value::from("z")]);
        let names: Vec<String> = (0..6).map(|i| point_name(i, &combination(&grid, i))).collect();
        assert_eq!(names[0], "p000_a=1_b=x");
        assert_eq!(names[1], "p001_a=1_b=y");
        assert_eq!(names[5], "p005_a=2_b=z");
    }
}
