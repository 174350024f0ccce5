//! Crash consistency: an `experiment`, a `train --resume` and a `sweep` are each killed with
//! SIGKILL at seeded random moments and restarted at once, again and again until they finish;
//! then their outputs must be byte-identical to an uninterrupted run's, with no temporary file
//! left, and no restart may fail. At least 100 kill points in all. The tally goes to stderr and,
//! where `MTLRP_KILL_POINTS_LOG` names a file (CI sets it), into that file.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// Kills before a run is left to finish on its own: every kill may land before the run's next
/// durable point (a training saves its epochs only every few seconds), so this many in a row
/// would never end.
const KILLS_PER_RUN: usize = 12;

/// One command to kill and restart, into its output folder.
struct Workload {
    name: &'static str,
    args: Vec<String>,
    /// The kills to reach, over as many runs as that takes.
    kills: usize,
}

impl Workload {
    fn command(&self, out: &Path) -> Command {
        let mut cmd = Command::new(assert_cmd::cargo::cargo_bin("mtlrp"));
        cmd.args(&self.args).arg("--out").arg(out).stdout(Stdio::null()).stderr(Stdio::piped());
        cmd
    }

    /// Runs it to the end without a kill; returns how long that took.
    fn uninterrupted(&self, out: &Path) -> Duration {
        let started = Instant::now();
        let done = self.command(out).output().unwrap();
        assert!(done.status.success(), "{}: {}", self.name, String::from_utf8_lossy(&done.stderr));
        started.elapsed()
    }

    /// Kills it at random moments in `[0, span)` and restarts it at once, until it finishes
    /// (after [`KILLS_PER_RUN`] kills it is left to); returns the kills.
    fn killed_until_done(&self, out: &Path, span: Duration, rng: &mut StdRng) -> usize {
        let mut kills = 0;
        loop {
            let mut child = self.command(out).spawn().unwrap();
            if kills < KILLS_PER_RUN {
                let deadline = Instant::now() + span.mul_f64(rng.random::<f64>());
                while Instant::now() < deadline && child.try_wait().unwrap().is_none() {
                    std::thread::sleep(Duration::from_millis(2));
                }
                if child.try_wait().unwrap().is_none() {
                    child.kill().unwrap(); // SIGKILL
                    child.wait().unwrap();
                    kills += 1;
                    continue;
                }
            }
            let done = child.wait_with_output().unwrap();
            let stderr = String::from_utf8_lossy(&done.stderr);
            assert!(done.status.success(), "{}: a restart after {kills} kills failed: {stderr}", self.name);
            return kills;
        }
    }
}

/// Every file under `dir` that a run writes the same way each time, with its bytes: all but the
/// job locks (their holder's pid), `state.json` and `timings.csv` (seconds), `train_log.csv`
/// (seconds per epoch) and the `profile*.csv` of each round's seconds.
fn deterministic_files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files = Vec::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(d) = pending.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            assert!(!name.contains(".tmp"), "a temporary file was left behind: {}", path.display());
            if path.is_dir() {
                pending.push(path);
            } else if ![".lock", "state.json", "timings.csv", "train_log.csv"].contains(&name.as_str())
                && !name.starts_with("profile")
            {
                files.push((path.strip_prefix(dir).unwrap().to_path_buf(), std::fs::read(&path).unwrap()));
            }
        }
    }
    files.sort();
    files
}

#[test]
fn a_hundred_random_kill_points_each_resume_to_the_uninterrupted_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let file = |name: &str, text: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path.to_string_lossy().into_owned()
    };
    let experiment = file("experiment.toml", crate::common::TINY_EXPERIMENT);
    let sweep = file("sweep.toml", crate::common::TINY_SWEEP);
    let training = file("train.toml", "[train]\nmin_steps = 300\nrestarts = 2\n");
    let data = dir.path().join("data");
    let collected = crate::common::mtlrp().args(["collect", "--episodes-per-task", "3", "--out"]).arg(&data).output();
    assert!(collected.unwrap().status.success());
    let data = data.join("dataset.npz").to_string_lossy().into_owned();
    let s = |words: &[&str]| words.iter().map(|w| w.to_string()).collect::<Vec<_>>();
    let workloads = [
        Workload { name: "train", args: s(&["train", "--config", &training, "--data", &data, "--resume"]), kills: 40 },
        Workload { name: "experiment", args: s(&["experiment", "--config", &experiment, "--threads", "2"]), kills: 30 },
        Workload { name: "sweep", args: s(&["sweep", "--config", &sweep]), kills: 30 },
    ];
    let seed = std::env::var("MTLRP_KILL_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(37);
    let mut rng = StdRng::seed_from_u64(seed);
    let mut tally = Vec::new();
    for workload in &workloads {
        let started = Instant::now();
        let reference = dir.path().join(format!("{}-reference", workload.name));
        let span = workload.uninterrupted(&reference).mul_f64(1.1);
        let expected = deterministic_files(&reference);
        assert!(!expected.is_empty());
        let (mut kills, mut runs) = (0, 0);
        while kills < workload.kills {
            let out = dir.path().join(format!("{}-killed-{runs}", workload.name));
            kills += workload.killed_until_done(&out, span, &mut rng);
            let got = deterministic_files(&out);
            let names = |files: &[(PathBuf, Vec<u8>)]| files.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
            assert_eq!(names(&got), names(&expected), "{}: the same files", workload.name);
            for ((path, bytes), (_, want)) in got.iter().zip(&expected) {
                assert!(bytes == want, "{}: {} differs from the uninterrupted run's", workload.name, path.display());
            }
            std::fs::remove_dir_all(&out).unwrap();
            runs += 1;
        }
        let seconds = (span.as_secs_f64() / 1.1, started.elapsed().as_secs_f64());
        tally.push((workload.name, kills, runs, seconds));
    }
    // Every run matched (the asserts above), so every kill point resumed to the same bytes.
    let total: usize = tally.iter().map(|(_, kills, _, _)| kills).sum();
    assert!(total >= 100, "{total} kill points");
    let parts: Vec<String> = tally
        .iter()
        .map(|(name, kills, runs, (alone, all))| {
            format!("{name} {kills} over {runs} runs, {all:.0} s in all, {alone:.1} s uninterrupted")
        })
        .collect();
    let line = format!(
        "kill points (seed {seed}): {total} tried, {total} resumed to the uninterrupted bytes ({}); no temporary file left",
        parts.join(", ")
    );
    eprintln!("{line}");
    if let Ok(log) = std::env::var("MTLRP_KILL_POINTS_LOG") {
        std::fs::write(log, format!("{line}\n")).unwrap();
    }
}

/// The kill point the test above found: a kill while a finished stage removes the agent of the
/// stage before (`agent-r1/`) leaves part of it. A resumed experiment removes the rest, and
/// its files are the uninterrupted run's.
#[test]
fn a_removal_of_an_older_agent_cut_short_is_finished_on_resume() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("experiment.toml");
    std::fs::write(&config, crate::common::TINY_EXPERIMENT).unwrap();
    let run = |out: &Path| {
        let ran = crate::common::mtlrp().args(["experiment", "--config"]).arg(&config).arg("--out").arg(out).output();
        assert!(ran.unwrap().status.success());
    };
    let reference = dir.path().join("reference");
    run(&reference);
    let out = dir.path().join("cut");
    run(&out);
    // What the kill left: the older agent with its encoder's record, without its metadata.
    let leftover = out.join("jobs/mtlrp/rep01/agent-r1/encoder");
    std::fs::create_dir_all(&leftover).unwrap();
    std::fs::write(leftover.join("encoder.bpk"), b"part of a record").unwrap();
    std::fs::write(out.join("jobs/mtlrp/rep01/agent-r1/agent.json"), b"{}").unwrap();
    run(&out);
    assert!(!out.join("jobs/mtlrp/rep01/agent-r1").exists(), "the older agent is removed");
    let (got, want) = (deterministic_files(&out), deterministic_files(&reference));
    let names = |files: &[(PathBuf, Vec<u8>)]| files.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
    assert_eq!(names(&got), names(&want));
}

/// The other kill point found: a sweep's point counts as finished once its `summary.json`
/// exists, so a kill while its figure was written after that left the figure half-written for
/// good. The summary is now the last file an experiment's outcome writes.
#[test]
fn an_experiments_summary_is_written_after_its_other_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("experiment.toml");
    std::fs::write(&config, crate::common::TINY_EXPERIMENT).unwrap();
    let out = dir.path().join("run");
    let ran = crate::common::mtlrp().args(["experiment", "--config"]).arg(&config).arg("--out").arg(&out).output();
    assert!(ran.unwrap().status.success());
    let modified = |name: &str| std::fs::metadata(out.join(name)).unwrap().modified().unwrap();
    let summary = modified("summary.json");
    for name in ["results.csv", "timings.csv", "learning-curves.png"] {
        assert!(modified(name) <= summary, "{name} was written after summary.json");
    }
}
