//! Experience datasets and their `.npz` files, in the layout of the original robotic-priors
//! slot-car data: one row per time step,
//!
//! | array | dtype | shape | meaning |
//! | --- | --- | --- | --- |
//! | `observations` | float32 | [n, d] | the image at t, in [0, 1]; for our simulator d = 768, row-major, channel last: index (y·16 + x)·3 + c |
//! | `actions` | int64 | [n] | the action taken at t |
//! | `rewards` | float32 | [n] | the reward that followed the action at t − 1 (`rewards[t+1]` follows `actions[t]`); 0 on an episode's first row |
//! | `episode_starts` | bool | [n] | whether row t begins an episode |
//! | `positions` | float32 | [n, d] | ground truth, optional: the controlled car's (x, y) on the image plane; other data's true state, 1 ≤ d ≤ 64 |
//! | `tasks` | int64 | [n] | ground truth, optional (each array of the ground truth is): the episode's task |
//! | `progress` | float32 | [n] | ground truth, optional: the controlled car's lap progress |
//! | `distractor_positions` | float32 | [n, 2k] | ground truth, optional: the (x, y) of each of the k uncontrolled cars, in car order |
//! | `scenario` | uint8 | [bytes] | written by the simulator only: the JSON of the `[env]` section the data were collected in (`json.loads(bytes(a))`) |
//!
//! A transition (o_t, a_t, r_{t+1}, o_{t+1}) exists for every row t whose successor is in the
//! same episode. Files written by numpy (`np.savez`, `np.savez_compressed`) load. Accepted and
//! converted: float64 for any float array; integers of any width for `actions` and `tasks`;
//! bool or 0/1 integers for `episode_starts`; uint8 observations (scaled to [0, 1]) and
//! observations shaped [n, H, W, C] or [n, H, W], flattened row-major.

use ndarray::{Array1, Array2, ArrayView1};
use ndarray_npy::NpzWriter;
use std::io::Seek;
use std::path::Path;

use crate::error::{Error, Result};
use crate::io::write_atomic;
use mtlrp_model::limits::{MAX_INPUTS, MAX_STATE_DIM};

mod arrays;
pub mod check;
mod npz_guard;
pub mod srl_zoo;

use arrays::ArrayReader;

#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    pub observations: Array2<f32>,
    pub actions: Array1<i64>,
    pub rewards: Array1<f32>,
    pub episode_starts: Array1<bool>,
    pub ground_truth: Option<GroundTruthArrays>,
    /// The JSON of the simulator's `[env]` the rows were collected in; `None` for data from
    /// elsewhere (a robot, another simulator), whose policies cannot be evaluated here.
    pub scenario: Option<String>,
}

/// The ground truth of one step, as the simulator knows it and a learner must not: for
/// evaluation only (a row of [`GroundTruthArrays`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundTruth {
    /// The controlled car's centre on the image plane, x right and y down, in [0, 1].
    pub position: [f64; 2],
    /// The controlled car's lap progress in [0, 1).
    pub progress: f64,
    pub task: usize,
    /// The uncontrolled cars' centres (the first `n_distractors`, in car order).
    pub distractors: [[f64; 2]; MAX_DISTRACTORS],
    pub n_distractors: usize,
}

/// Ground-truth task ids are below this.
pub const MAX_TASK_ID: i64 = 1024;

/// The most uncontrolled cars a scenario has (four cars, one driven).
pub const MAX_DISTRACTORS: usize = 3;

impl GroundTruth {
    /// The uncontrolled cars' centres.
    pub fn distractors(&self) -> &[[f64; 2]] {
        &self.distractors[..self.n_distractors]
    }
}

/// Ground truth kept for evaluation, each array optional: the simulator's data hold all of it,
/// a user's own data often only `tasks` (which `inspect`'s purity needs) or nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundTruthArrays {
    /// [n, 2]: the controlled car's (x, y), where known.
    pub positions: Option<Array2<f32>>,
    /// [n]: each row's task, where known.
    pub tasks: Option<Array1<i64>>,
    pub progress: Option<Array1<f32>>,
    /// [n, 2k]: the k uncontrolled cars' (x, y), where known (see the module docs).
    pub distractors: Option<Array2<f32>>,
}

impl GroundTruthArrays {
    /// How many uncontrolled cars `distractors` holds (none where it is absent).
    pub fn n_distractors(&self) -> usize {
        self.distractors.as_ref().map_or(0, |d| d.ncols() / 2)
    }
}

/// A dataset's transitions as parallel arrays (transition t goes from row `rows[t]` to
/// `rows[t] + 1`), for the learners that take them in bulk.
#[derive(Debug, Clone, PartialEq)]
pub struct TransitionArrays {
    pub rows: Vec<usize>,
    pub actions: Vec<i64>,
    /// r_{t+1}: the reward that followed `actions[t]`.
    pub rewards: Vec<f32>,
    /// Episode index of each transition (0-based, in file order).
    pub episodes: Vec<i64>,
}

/// One transition, borrowing its observations from the dataset.
#[derive(Debug, Clone)]
pub struct Transition<'a> {
    /// Row of o_t; o_{t+1} is row t + 1.
    pub row: usize,
    pub observation: ArrayView1<'a, f32>,
    pub action: i64,
    /// r_{t+1}: the reward that followed `action`.
    pub reward: f32,
    pub next_observation: ArrayView1<'a, f32>,
    /// Index of the episode (0-based, in file order).
    pub episode: usize,
}

impl Dataset {
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The true tasks, where the file has them.
    pub fn tasks(&self) -> Option<&Array1<i64>> {
        self.ground_truth.as_ref()?.tasks.as_ref()
    }

    /// The controlled car's true positions, where the file has them.
    pub fn positions(&self) -> Option<&Array2<f32>> {
        self.ground_truth.as_ref()?.positions.as_ref()
    }

    /// The true tasks, or an error naming `path` (the file this dataset came from) and what
    /// needs them.
    pub fn require_tasks(&self, path: &Path, needed_by: &str) -> Result<&Array1<i64>> {
        self.tasks().ok_or_else(|| {
            Error::dataset(path, "tasks", format!("{needed_by} needs the true tasks (`tasks`), which this file lacks"))
        })
    }

    /// The true positions, or an error naming `path` and what needs them.
    pub fn require_positions(&self, path: &Path, needed_by: &str) -> Result<&Array2<f32>> {
        self.positions().ok_or_else(|| {
            Error::dataset(
                path,
                "positions",
                format!("{needed_by} needs the true positions (`positions`), which this file lacks"),
            )
        })
    }

    /// An error naming `path` (the file this dataset came from) unless it holds the two
    /// transitions (steps within an episode) that the pair priors compare at least.
    pub fn require_pairs(&self, path: &Path) -> Result<()> {
        match self.transition_rows().len() {
            n if n >= 2 => Ok(()),
            n => Err(Error::dataset(
                path,
                "episode_starts",
                format!(
                    "{}: the priors compare pairs, so training needs at least 2",
                    crate::progress::count(n, "transition")
                ),
            )),
        }
    }

    /// An error naming `path` (the file this dataset came from) if an action is not one of
    /// the `n_actions` of the scenario its policies are learned for.
    pub fn require_actions_below(&self, path: &Path, n_actions: usize) -> Result<()> {
        match self.action_outside(n_actions) {
            None => Ok(()),
            Some(message) => Err(Error::dataset(path, "actions", message)),
        }
    }

    /// What is wrong with the first action that is not one of `n_actions`, if any.
    pub fn action_outside(&self, n_actions: usize) -> Option<String> {
        let t = self.actions.iter().position(|&a| a < 0 || a as usize >= n_actions)?;
        Some(format!("row {t} holds action {}, but the scenario has {n_actions} actions", self.actions[t]))
    }

    /// Width of an observation row.
    pub fn observation_len(&self) -> usize {
        self.observations.ncols()
    }

    /// Episode index of every row. Row 0 begins an episode whether or not it is marked.
    pub fn episode_ids(&self) -> Vec<usize> {
        let mut id = 0;
        self.episode_starts
            .iter()
            .enumerate()
            .map(|(t, &start)| {
                if start && t > 0 {
                    id += 1;
                }
                id
            })
            .collect()
    }

    pub fn n_episodes(&self) -> usize {
        self.episode_ids().last().map_or(0, |last| last + 1)
    }

    /// Rows t that begin a transition: t + 1 exists and does not start a new episode.
    pub fn transition_rows(&self) -> Vec<usize> {
        (0..self.len().saturating_sub(1)).filter(|&t| !self.episode_starts[t + 1]).collect()
    }

    /// The per-transition arrays: source rows, a_t, r_{t+1} and episode ids, in file order.
    pub fn transition_arrays(&self) -> TransitionArrays {
        let rows = self.transition_rows();
        let ids = self.episode_ids();
        TransitionArrays {
            actions: rows.iter().map(|&r| self.actions[r]).collect(),
            rewards: rows.iter().map(|&r| self.rewards[r + 1]).collect(),
            episodes: rows.iter().map(|&r| ids[r] as i64).collect(),
            rows,
        }
    }

    /// Every transition in file order, without copying observations.
    pub fn transitions(&self) -> impl Iterator<Item = Transition<'_>> + '_ {
        let episodes = self.episode_ids();
        self.transition_rows().into_iter().map(move |t| Transition {
            row: t,
            observation: self.observations.row(t),
            action: self.actions[t],
            reward: self.rewards[t + 1],
            next_observation: self.observations.row(t + 1),
            episode: episodes[t],
        })
    }

    /// Writes the dataset as a compressed `.npz`, atomically: a reader never sees half a file,
    /// and a failed write leaves any earlier file in place. Same dataset → same bytes.
    pub fn write_npz(&self, path: &Path) -> Result<()> {
        write_atomic(path, |w| self.write_npz_to(w))
    }

    fn write_npz_to<W: std::io::Write + Seek>(&self, writer: &mut W) -> Result<(), String> {
        // A fixed timestamp (the zip epoch) keeps files byte-identical across runs.
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .last_modified_time(zip::DateTime::default());
        let mut npz = NpzWriter::new_with_options(writer, options);
        let e = |e: ndarray_npy::WriteNpzError| e.to_string();
        npz.add_array("observations", &self.observations).map_err(e)?;
        npz.add_array("actions", &self.actions).map_err(e)?;
        npz.add_array("rewards", &self.rewards).map_err(e)?;
        npz.add_array("episode_starts", &self.episode_starts).map_err(e)?;
        if let Some(gt) = &self.ground_truth {
            if let Some(positions) = &gt.positions {
                npz.add_array("positions", positions).map_err(e)?;
            }
            if let Some(tasks) = &gt.tasks {
                npz.add_array("tasks", tasks).map_err(e)?;
            }
            if let Some(progress) = &gt.progress {
                npz.add_array("progress", progress).map_err(e)?;
            }
            if let Some(distractors) = gt.distractors.as_ref().filter(|d| d.ncols() > 0) {
                npz.add_array("distractor_positions", distractors).map_err(e)?;
            }
        }
        if let Some(scenario) = &self.scenario {
            npz.add_array("scenario", &Array1::from(scenario.as_bytes().to_vec())).map_err(e)?;
        }
        npz.finish().map_err(e)?;
        Ok(())
    }

    /// Reads and checks a `.npz` dataset.
    pub fn read_npz(path: &Path) -> Result<Dataset> {
        let mut reader = ArrayReader::open(path)?;
        let observations = reader.images("observations")?;
        let actions = reader.int_1d("actions")?;
        let rewards = reader.float_1d("rewards")?;
        let episode_starts = reader.bool_1d("episode_starts")?;
        let truth = ["positions", "tasks", "progress", "distractor_positions"];
        let ground_truth = if truth.iter().any(|name| reader.has(name)) {
            Some(GroundTruthArrays {
                positions: if reader.has("positions") { Some(reader.float_2d("positions")?) } else { None },
                tasks: if reader.has("tasks") { Some(reader.int_1d("tasks")?) } else { None },
                progress: if reader.has("progress") { Some(reader.float_1d("progress")?) } else { None },
                distractors: if reader.has("distractor_positions") {
                    Some(reader.float_2d("distractor_positions")?)
                } else {
                    None
                },
            })
        } else {
            None
        };
        let scenario = if reader.has("scenario") { Some(reader.text("scenario")?) } else { None };
        let dataset = Dataset { observations, actions, rewards, episode_starts, ground_truth, scenario };
        dataset.check(path)?;
        Ok(dataset)
    }

    /// Checks lengths, values and episodes; errors name `path` and the array.
    pub fn check(&self, path: &Path) -> Result<()> {
        let n = self.observations.nrows();
        let err = |array: &str, message: String| Err(Error::dataset(path, array, message));
        if n == 0 || self.observations.ncols() == 0 {
            return err(
                "observations",
                format!(
                    "is empty (shape {:?}); a dataset needs at least one episode of two steps",
                    self.observations.shape()
                ),
            );
        }
        for (name, len) in [
            ("actions", self.actions.len()),
            ("rewards", self.rewards.len()),
            ("episode_starts", self.episode_starts.len()),
        ] {
            if len != n {
                return err(name, format!("has {len} rows but `observations` has {n}"));
            }
        }
        if let Some(t) = self.observations.iter().position(|v| !v.is_finite()) {
            return err("observations", format!("row {} holds a non-finite value", t / self.observations.ncols()));
        }
        if self.observations.ncols() > MAX_INPUTS {
            let message = format!(
                "rows are {} wide, more than the {MAX_INPUTS} inputs an encoder takes",
                self.observations.ncols()
            );
            return err("observations", message);
        }
        if let Some(t) = self.rewards.iter().position(|v| !v.is_finite()) {
            return err("rewards", format!("row {t} holds a non-finite value"));
        }
        if let Some(t) = self.actions.iter().position(|&a| a < 0) {
            return err("actions", format!("row {t} holds {}, expected an action index ≥ 0", self.actions[t]));
        }
        self.check_episodes(path)?;
        if let Some(gt) = &self.ground_truth {
            check_ground_truth(gt, n, path)?;
        }
        Ok(())
    }

    fn check_episodes(&self, path: &Path) -> Result<()> {
        let ids = self.episode_ids();
        let mut start = 0;
        for t in 1..=ids.len() {
            if t == ids.len() || ids[t] != ids[t - 1] {
                if t - start < 2 {
                    let message = format!(
                        "episode {} (rows {start}..{t}) has {} step; every episode needs at least 2",
                        ids[start],
                        t - start
                    );
                    return Err(Error::dataset(path, "episode_starts", message));
                }
                start = t;
            }
        }
        Ok(())
    }
}

/// The ground truth's shapes, task ids and values against the `n` rows of its dataset.
fn check_ground_truth(gt: &GroundTruthArrays, n: usize, path: &Path) -> Result<()> {
    let err = |array: &str, message: String| Err(Error::dataset(path, array, message));
    // The simulator writes the car's (x, y); other data may know a state of any small width
    // (a 3-D end effector, a pendulum's angle), which the fits and the true-state baseline take.
    if let Some(positions) =
        gt.positions.as_ref().filter(|p| p.nrows() != n || !(1..=MAX_STATE_DIM).contains(&p.ncols()))
    {
        let expected = format!("[{n}, d] with 1 ≤ d ≤ {MAX_STATE_DIM}");
        return err("positions", format!("has shape {:?}, expected {expected}", positions.shape()));
    }
    if let Some(tasks) = &gt.tasks {
        if tasks.len() != n {
            return err("tasks", format!("has {} rows but `observations` has {n}", tasks.len()));
        }
        // Task ids index tables (per task, per gate × task): a bound keeps them small.
        if let Some(t) = tasks.iter().position(|&k| !(0..MAX_TASK_ID).contains(&k)) {
            let message = format!("row {t} holds task {}, expected a task id from 0 to {}", tasks[t], MAX_TASK_ID - 1);
            return err("tasks", message);
        }
    }
    if gt.progress.as_ref().is_some_and(|p| p.len() != n) {
        return err("progress", format!("does not have {n} rows like `observations`"));
    }
    if let Some(d) = &gt.distractors {
        if d.nrows() != n || d.ncols() % 2 != 0 || d.ncols() > 2 * MAX_DISTRACTORS {
            let expected = format!("[{n}, 2k] with k ≤ {MAX_DISTRACTORS} uncontrolled cars");
            return err("distractor_positions", format!("has shape {:?}, expected {expected}", d.shape()));
        }
    }
    let finite = [
        ("positions", gt.positions.as_ref().map(|p| p.view().into_dyn())),
        ("progress", gt.progress.as_ref().map(|p| p.view().into_dyn())),
        ("distractor_positions", gt.distractors.as_ref().map(|d| d.view().into_dyn())),
    ];
    for (name, values) in finite {
        let Some(values) = values else { continue };
        let width = values.len() / n.max(1);
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return err(name, format!("row {} holds a non-finite value", i / width.max(1)));
        }
    }
    Ok(())
}

/// Accumulates rows as episodes run, then becomes a [`Dataset`].
#[derive(Debug, Default)]
pub struct DatasetBuilder {
    width: usize,
    observations: Vec<f32>,
    actions: Vec<i64>,
    rewards: Vec<f32>,
    episode_starts: Vec<bool>,
    positions: Vec<f32>,
    tasks: Vec<i64>,
    progress: Vec<f32>,
    /// 2k values per row.
    distractors: Vec<f32>,
    n_distractors: usize,
    /// See [`Dataset::scenario`].
    scenario: Option<String>,
}

impl DatasetBuilder {
    /// A builder for rows of the simulator of `env`, which its datasets name as their scenario.
    pub fn in_scenario(env: &crate::config::EnvConfig) -> Self {
        DatasetBuilder { scenario: Some(env.to_json()), ..Default::default() }
    }

    pub fn push(&mut self, pixels: &[f32], action: usize, reward: f64, episode_start: bool, truth: &GroundTruth) {
        if self.actions.is_empty() {
            self.width = pixels.len();
            self.n_distractors = truth.n_distractors;
        }
        assert_eq!(pixels.len(), self.width, "observation width changed within a dataset");
        assert_eq!(truth.n_distractors, self.n_distractors, "car count changed within a dataset");
        self.observations.extend_from_slice(pixels);
        self.actions.push(action as i64);
        self.rewards.push(reward as f32);
        self.episode_starts.push(episode_start);
        self.positions.extend(truth.position.iter().map(|&v| v as f32));
        self.tasks.push(truth.task as i64);
        self.progress.push(truth.progress as f32);
        self.distractors.extend(truth.distractors().iter().flatten().map(|&v| v as f32));
    }

    pub fn len(&self) -> usize {
        self.actions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Appends the rows of `d`, which must carry ground truth (as collected data do); returns
    /// whether it did.
    pub fn append(&mut self, d: &Dataset) -> bool {
        let Some(gt) = d.ground_truth.as_ref() else { return false };
        let (Some(positions), Some(tasks), Some(progress)) = (&gt.positions, &gt.tasks, &gt.progress) else {
            return false;
        };
        let distractors = gt.n_distractors();
        if !self.is_empty() && (d.observation_len() != self.width || distractors != self.n_distractors) {
            return false;
        }
        self.width = d.observation_len();
        self.n_distractors = distractors;
        self.scenario = self.scenario.take().or_else(|| d.scenario.clone());
        if let Some(d) = &gt.distractors {
            self.distractors.extend(d.iter());
        }
        self.observations.extend(d.observations.iter());
        self.actions.extend(d.actions.iter());
        self.rewards.extend(d.rewards.iter());
        self.episode_starts.extend(d.episode_starts.iter());
        self.positions.extend(positions.iter());
        self.tasks.extend(tasks.iter());
        self.progress.extend(progress.iter());
        true
    }

    /// Rows `from..` as a dataset, leaving the builder as it is.
    pub fn snapshot_from(&self, from: usize) -> Dataset {
        let w = self.width;
        DatasetBuilder {
            width: w,
            observations: self.observations[from * w..].to_vec(),
            actions: self.actions[from..].to_vec(),
            rewards: self.rewards[from..].to_vec(),
            episode_starts: self.episode_starts[from..].to_vec(),
            positions: self.positions[from * 2..].to_vec(),
            tasks: self.tasks[from..].to_vec(),
            progress: self.progress[from..].to_vec(),
            distractors: self.distractors[from * 2 * self.n_distractors..].to_vec(),
            n_distractors: self.n_distractors,
            scenario: self.scenario.clone(),
        }
        .finish()
    }

    /// All rows so far as a dataset, leaving the builder as it is.
    pub fn snapshot(&self) -> Dataset {
        self.snapshot_from(0)
    }

    pub fn finish(self) -> Dataset {
        let n = self.actions.len();
        let shape_err = "builder rows have consistent lengths";
        Dataset {
            observations: Array2::from_shape_vec((n, self.width), self.observations).expect(shape_err),
            actions: Array1::from(self.actions),
            rewards: Array1::from(self.rewards),
            episode_starts: Array1::from(self.episode_starts),
            ground_truth: Some(GroundTruthArrays {
                positions: Some(Array2::from_shape_vec((n, 2), self.positions).expect(shape_err)),
                tasks: Some(Array1::from(self.tasks)),
                progress: Some(Array1::from(self.progress)),
                distractors: Some(
                    Array2::from_shape_vec((n, 2 * self.n_distractors), self.distractors).expect(shape_err),
                ),
            }),
            scenario: self.scenario,
        }
    }
}
