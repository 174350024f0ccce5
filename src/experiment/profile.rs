//! `profile.csv`: where the wall time of each stage round of a run goes — collecting the
//! episodes, training the encoders' populations (each on a worker thread, and the core-seconds
//! left idle while the last of them finishes), and learning and evaluating the policies. The
//! per-job totals are in `timings.csv`; this file is for the speed work (PERFORMANCE.md).
//!
//! One row per phase and population:
//!
//! ```text
//! round,phase,method,repetitions,members,steps,seconds
//! 40,collect,,,,,0.512
//! 40,train,mtlrp,5,20,6480,88.1      <- a population: 5 repetitions × 4 restarts, thread-seconds
//! 40,train-wall,,,,,131.0            <- the training phase's wall time
//! 40,train-idle,,,,,4.2              <- threads × train-wall − Σ populations' seconds
//! 40,policies,,,,,6.3
//! ```

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::io::{remove_stale_temporaries, temporary_prefix, write_text};

/// The header of `profile.csv`.
pub const HEADER: &str = "round,phase,method,repetitions,members,steps,seconds";

/// The seconds of one stage round of a run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RoundProfile {
    pub round: usize,
    /// Worker threads the populations shared.
    pub threads: usize,
    /// Wall seconds collecting the due repetitions' episodes.
    pub collect: f64,
    /// Wall seconds of the training phase.
    pub train_wall: f64,
    pub populations: Vec<PopulationTime>,
    /// Wall seconds learning, evaluating and writing down the stages.
    pub policies: f64,
}

/// One population's training in a round.
#[derive(Debug, Clone, PartialEq)]
pub struct PopulationTime {
    pub method: String,
    /// Repetitions (batch groups) in the population.
    pub repetitions: usize,
    /// Members: repetitions × restarts.
    pub members: usize,
    /// Adam steps each member took.
    pub steps: usize,
    /// Seconds on its worker thread, checkpoints included.
    pub seconds: f64,
}

impl RoundProfile {
    /// Core-seconds no population used during the training phase.
    pub fn train_idle(&self) -> f64 {
        let busy: f64 = self.populations.iter().map(|p| p.seconds).sum();
        (self.threads as f64 * self.train_wall - busy).max(0.0)
    }

    /// This round's rows of `profile.csv`.
    pub fn csv_rows(&self) -> String {
        let r = self.round;
        let mut rows = format!("{r},collect,,,,,{:.3}\n", self.collect);
        for p in &self.populations {
            rows += &format!("{r},train,{},{},{},{},{:.3}\n", p.method, p.repetitions, p.members, p.steps, p.seconds);
        }
        rows += &format!("{r},train-wall,,,,,{:.3}\n", self.train_wall);
        rows += &format!("{r},train-idle,,,,,{:.3}\n", self.train_idle());
        rows + &format!("{r},policies,,,,,{:.3}\n", self.policies)
    }
}

/// The `profile.csv` files of a run's experiment folders, each rewritten atomically after
/// every round, and a resumed run appends its rounds to the rows already there. A run killed
/// after a round's stages were written but before its rows loses those rows (they are
/// seconds, not results; the resumed run has no such round left to time).
#[derive(Debug)]
pub struct ProfileLog {
    files: Vec<(PathBuf, String)>,
}

impl ProfileLog {
    /// The log of `name` (e.g. `profile.csv`) in each of `folders`, continuing what each holds
    /// (the run holds the locks of every job that writes to it).
    pub fn open<'a>(folders: impl IntoIterator<Item = &'a Path>, name: &str) -> Result<Self> {
        let mut files: Vec<(PathBuf, String)> = Vec::new();
        for folder in folders {
            let path = folder.join(name);
            if files.iter().any(|(p, _)| *p == path) {
                continue;
            }
            // A run killed while it wrote its last round's rows left a temporary that no
            // later write would replace (found by the kill-point test).
            remove_stale_temporaries(folder, &temporary_prefix(&path));
            let text = match std::fs::read_to_string(&path) {
                Ok(text) if text.starts_with(HEADER) => text,
                Ok(_) => return Err(Error::input(path.display().to_string(), format!("its header is not {HEADER:?}"))),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => format!("{HEADER}\n"),
                Err(e) => return Err(Error::read(&path, e)),
            };
            files.push((path, text));
        }
        Ok(Self { files })
    }

    /// Appends `round` to every file.
    pub fn add(&mut self, round: &RoundProfile) -> Result<()> {
        let rows = round.csv_rows();
        self.files.iter_mut().try_for_each(|(path, text)| {
            text.push_str(&rows);
            write_text(path, text)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round() -> RoundProfile {
        let population = |method: &str, seconds| PopulationTime {
            method: method.into(),
            repetitions: 5,
            members: 20,
            steps: 6480,
            seconds,
        };
        RoundProfile {
            round: 40,
            threads: 2,
            collect: 0.5,
            train_wall: 100.0,
            populations: vec![population("mtlrp", 90.0), population("lrp-4", 95.5)],
            policies: 6.25,
        }
    }

    #[test]
    fn idle_is_the_threads_time_no_population_used() {
        assert!((round().train_idle() - 14.5).abs() < 1e-9);
        let busy = RoundProfile { train_wall: 50.0, ..round() };
        assert_eq!(busy.train_idle(), 0.0, "overlapping timers never give negative idle time");
    }

    #[test]
    fn rows_name_each_phase_and_population() {
        let rows = round().csv_rows();
        let lines: Vec<&str> = rows.lines().collect();
        assert_eq!(
            lines,
            [
                "40,collect,,,,,0.500",
                "40,train,mtlrp,5,20,6480,90.000",
                "40,train,lrp-4,5,20,6480,95.500",
                "40,train-wall,,,,,100.000",
                "40,train-idle,,,,,14.500",
                "40,policies,,,,,6.250",
            ]
        );
        assert!(lines.iter().all(|l| l.split(',').count() == HEADER.split(',').count()));
    }

    #[test]
    fn a_resumed_log_appends_to_the_rows_there() {
        let dir = tempfile::tempdir().unwrap();
        let mut log = ProfileLog::open([dir.path()], "profile.csv").unwrap();
        log.add(&round()).unwrap();
        let stale = dir.path().join(".profile.csv.tmp-killed");
        std::fs::write(&stale, "40,collect").unwrap();
        let mut resumed = ProfileLog::open([dir.path(), dir.path()], "profile.csv").unwrap();
        assert!(!stale.exists(), "a killed write's temporary is removed");
        resumed.add(&RoundProfile { round: 41, ..round() }).unwrap();
        let text = std::fs::read_to_string(dir.path().join("profile.csv")).unwrap();
        assert_eq!(text.matches(HEADER).count(), 1);
        assert_eq!(text.lines().filter(|l| l.starts_with("40,")).count(), 6);
        assert_eq!(text.lines().filter(|l| l.starts_with("41,")).count(), 6);
        std::fs::write(dir.path().join("other.csv"), "a,b\n").unwrap();
        let err = ProfileLog::open([dir.path()], "other.csv").unwrap_err().to_string();
        assert!(err.contains("other.csv") && err.contains("header"), "{err}");
    }
}
