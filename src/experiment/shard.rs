//! Splitting a run over machines: `--shard K/N` runs one share of the jobs, with no
//! coordination between shards but the shared output folder, and `--merge` gathers them.
//!
//! The contract, the same for `experiment`, `reproduce` and `sweep`: every shard computes the
//! same list of jobs in the same order and takes its share by index (see [`Shard::deal`]);
//! each job writes only inside its own folder, and while it runs it holds that folder's lock
//! (see [`JobLock`]), so two shards that were handed the same job by mistake cannot both run
//! it. A job's results do not depend on which jobs it ran beside, so a merge of the shards
//! equals a run on one machine.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// `K/N`: shard K of N (0 ≤ K < N).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// The whole run: one shard.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// The file a run of this shard writes its [`super::profile`] to, in each experiment
    /// folder: shards share the folders, so each has its own.
    pub fn profile_file_name(self) -> String {
        if self.is_all() {
            "profile.csv".into()
        } else {
            format!("profile-shard-{}-of-{}.csv", self.index, self.count)
        }
    }

    /// Whether this shard is the whole run.
    pub fn is_all(self) -> bool {
        self.count == 1
    }

    /// Which of `jobs` are this shard's, given whether each trains an encoder (the bulk of the
    /// cost): the heavy jobs are dealt round-robin in order, then the light ones, continuing
    /// the count, so that every shard gets an equal share of both (±1).
    pub fn deal(self, heavy: &[bool]) -> Vec<bool> {
        let mut mine = vec![false; heavy.len()];
        let order = (0..heavy.len()).filter(|&i| heavy[i]).chain((0..heavy.len()).filter(|&i| !heavy[i]));
        for (dealt, job) in order.enumerate() {
            mine[job] = dealt % self.count == self.index;
        }
        mine
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let parsed = s.split_once('/').and_then(|(k, n)| Some((k.trim().parse().ok()?, n.trim().parse().ok()?)));
        match parsed {
            Some((index, count)) if count >= 1 && index < count => Ok(Shard { index, count }),
            _ => Err(format!("expected K/N with 0 ≤ K < N (e.g. 0/4), found {s:?}")),
        }
    }
}

/// A job folder's `.lock`, held (an advisory `flock`) while a process runs the job. The
/// operating system drops it when the process ends, however it ends, so a killed shard leaves
/// nothing to clean up and its rerun resumes at once. The file says who holds it.
#[derive(Debug)]
pub struct JobLock {
    _file: File,
}

impl JobLock {
    /// Takes the lock of the job in `dir` (creating the folder), or says which process holds it.
    pub fn take(dir: &Path) -> Result<JobLock> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let path = dir.join(".lock");
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| Error::io(&path, e))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let holder = std::fs::read_to_string(&path).unwrap_or_default();
                return Err(Error::input(
                    format!("job {}", dir.display()),
                    format!(
                        "another process is running it ({}); shards must be given disjoint jobs (the \
                         same N, each K once)",
                        holder.trim()
                    ),
                ));
            }
            Err(TryLockError::Error(e)) => return Err(Error::io(&path, e)),
        }
        file.set_len(0).and_then(|()| writeln!(file, "{}", holder())).map_err(|e| Error::io(&path, e))?;
        Ok(JobLock { _file: file })
    }
}

/// Who runs a job, for the message another process gets: the pid, the host, and the Slurm
/// job if there is one.
fn holder() -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
    let mut who = format!("pid {} on host {}", std::process::id(), host.trim());
    if let Ok(job) = std::env::var("SLURM_JOB_ID") {
        who += &format!(", Slurm job {job}");
    }
    who
}

/// The jobs a merge still lacks, by folder, for its error message.
pub fn missing_jobs_error(what: String, missing: &[PathBuf]) -> Error {
    let names: Vec<String> = missing.iter().map(|p| p.display().to_string()).collect();
    Error::input(
        what,
        format!(
            "{} job(s) have not finished: {}; run their shards first (a rerun resumes), or merge the \
             finished ones with --partial",
            missing.len(),
            names.join(", ")
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse() {
        assert_eq!("1/4".parse::<Shard>().unwrap(), Shard { index: 1, count: 4 });
        assert!("4/4".parse::<Shard>().is_err());
        assert!("0/0".parse::<Shard>().is_err());
        assert!("x".parse::<Shard>().is_err());
    }

    #[test]
    fn every_job_is_dealt_to_exactly_one_shard_and_heavy_ones_evenly() {
        let heavy = [true, true, false, false, false, true, false, true, true, false];
        let shards: Vec<Vec<bool>> = (0..3).map(|k| Shard { index: k, count: 3 }.deal(&heavy)).collect();
        for job in 0..heavy.len() {
            assert_eq!(shards.iter().filter(|s| s[job]).count(), 1, "job {job}");
        }
        // Five heavy jobs over three shards: 2, 2, 1; ten jobs in all: 4, 3, 3.
        let count = |s: &[bool], only_heavy: bool| (0..10).filter(|&j| s[j] && (heavy[j] || !only_heavy)).count();
        let heavy_counts: Vec<usize> = shards.iter().map(|s| count(s, true)).collect();
        let all_counts: Vec<usize> = shards.iter().map(|s| count(s, false)).collect();
        assert_eq!(heavy_counts, [2, 2, 1]);
        assert_eq!(all_counts, [4, 3, 3]);
        assert!(Shard::ALL.deal(&heavy).iter().all(|&m| m));
    }

    #[test]
    fn a_held_job_lock_refuses_a_second_holder_until_it_is_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let job = dir.path().join("jobs/mtlrp/rep00");
        let first = JobLock::take(&job).unwrap();
        let refused = JobLock::take(&job).unwrap_err().to_string();
        assert!(refused.contains("another process is running it") && refused.contains("pid"), "{refused}");
        drop(first);
        JobLock::take(&job).unwrap();
    }
}
