//! The README's own-data walk-through, its commands run as written on data made here: two
//! Gymnasium-style buffers (two tasks, 3 actions, uint8 [n, 32, 32, 3] images, `tasks` from
//! the converter and no `positions`), once with shaped rewards and once with CartPole's
//! constant 1.

use std::path::Path;
use std::process::Output;

use ndarray::{Array1, Array4};
use ndarray_npy::{NpzReader, NpzWriter};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use crate::common;

const SIDE: usize = 32;
const STEPS: usize = 40;
const EPISODES: usize = 15;

/// A bar that the actions move (0: back, 1: stay, 2: ahead): upright and red in task 0,
/// lying and green in task 1; a shaped reward (minus the distance to the middle after the
/// step) or a constant 1. Written as a Gymnasium loop records it.
fn write_buffer(path: &Path, task: usize, shaped: bool, seed: u64) {
    let mut rng = StdRng::seed_from_u64(seed);
    let n = STEPS * EPISODES;
    let mut obs = Array4::<u8>::zeros((n, SIDE, SIDE, 3));
    let (mut actions, mut rewards) = (Array1::<i64>::zeros(n), Array1::<f64>::zeros(n));
    let mut truncated = Array1::from_elem(n, false);
    let mut position = 0i64;
    for t in 0..n {
        if t % STEPS == 0 {
            position = rng.random_range(0..24);
        }
        for i in position as usize..position as usize + 8 {
            for j in 0..SIDE {
                let (y, x) = if task == 0 { (j, i) } else { (i, j) };
                obs[[t, y, x, task]] = 255;
            }
        }
        actions[t] = rng.random_range(0..3);
        position = (position + 2 * (actions[t] - 1)).clamp(0, 24);
        rewards[t] = if shaped { -((position - 12).abs() as f64) / 12.0 } else { 1.0 };
        truncated[t] = t % STEPS == STEPS - 1;
    }
    let mut npz = NpzWriter::new(std::fs::File::create(path).unwrap());
    npz.add_array("obs", &obs).unwrap();
    npz.add_array("action", &actions).unwrap();
    npz.add_array("reward", &rewards).unwrap();
    npz.add_array("terminated", &Array1::from_elem(n, false)).unwrap();
    npz.add_array("truncated", &truncated).unwrap();
    npz.finish().unwrap();
}

/// The command lines of the README's section "Your own data".
fn readme_commands() -> Vec<String> {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let section = readme.split("### Your own data").nth(1).unwrap().split("\n### ").next().unwrap();
    let lines: Vec<String> = section
        .lines()
        .filter_map(|l| l.strip_prefix("    "))
        .filter(|l| l.starts_with("mtlrp ") || l.starts_with("python3 scripts/"))
        .map(|l| l.split(" #").next().unwrap().trim().to_string())
        .collect();
    assert!(lines.len() >= 7, "the section's commands: {lines:?}");
    lines
}

/// Runs the README's commands in `dir`, which holds the two buffers and `my.toml`; returns each
/// command's first word after the program (`check`, `train`, …, `gymnasium_to_npz.py`) and output.
fn run_readme(dir: &Path) -> Vec<(String, Output)> {
    readme_commands()
        .iter()
        .map(|line| {
            let words: Vec<&str> = line.split_whitespace().collect();
            let out = if words[0] == "python3" {
                let script = Path::new(env!("CARGO_MANIFEST_DIR")).join(words[1]);
                let mut c = std::process::Command::new("python3");
                c.arg(script).args(&words[2..]).current_dir(dir).output().expect("python3 runs")
            } else {
                common::mtlrp().args(&words[1..]).current_dir(dir).output().unwrap()
            };
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(out.status.success(), "{line}: {stderr}");
            let name = Path::new(words[1]).file_name().unwrap().to_string_lossy().into_owned();
            (name, out)
        })
        .collect()
}

fn said(outputs: &[(String, Output)], command: &str) -> (String, String) {
    let (_, out) = outputs.iter().find(|(name, _)| name == command).unwrap_or_else(|| panic!("no {command}"));
    (String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// The walk-through in `dir`: the buffers, a small training, the README's commands.
fn walk_through(dir: &Path, shaped: bool) -> Vec<(String, Output)> {
    write_buffer(&dir.join("cartpole.npz"), 0, shaped, 1);
    write_buffer(&dir.join("mountaincar.npz"), 1, shaped, 2);
    std::fs::write(dir.join("my.toml"), "[train]\nepochs = 30\nmin_steps = 0\nrestarts = 1\n").unwrap();
    run_readme(dir)
}

#[test]
fn the_readme_walk_through_on_shaped_rewards_learns_three_actions_and_two_tasks() {
    let dir = tempfile::tempdir().unwrap();
    let outputs = walk_through(dir.path(), true);
    let (converted, _) = said(&outputs, "gymnasium_to_npz.py");
    assert!(converted.contains("task 1, 15 episodes, 600 rows"), "{converted}");
    assert!(converted.contains("1200 rows, observations [1200, 16, 16, 3]"), "{converted}");
    let (checked, _) = said(&outputs, "check");
    assert!(checked.contains("1200 rows, 30 episodes, 1170 transitions"), "{checked}");
    assert!(checked.contains("rows per true task: 0: 600, 1: 600"), "{checked}");
    assert!(checked.ends_with("every prior has pairs to learn from\n"), "{checked}");
    let (trained, warned) = said(&outputs, "train");
    assert!(!warned.contains("warning"), "{warned}");
    assert!(trained.contains("spread of the states: gate "), "{trained}");
    assert!(trained.contains("validation loss") && trained.contains("held out"), "{trained}");

    // Purity from the tasks alone; no position fits without positions.
    let gates: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("my-inspect/gates.json")).unwrap()).unwrap();
    assert!(gates["purity"].as_f64().unwrap() >= 0.9, "{gates}");
    assert!(gates["position_r2"].is_null(), "{gates}");

    let learn: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("my-agent/learn.json")).unwrap()).unwrap();
    assert_eq!(learn["n_actions"], 3, "inferred from the data");
    let mut npz = NpzReader::new(std::fs::File::open(dir.path().join("actions.npz")).unwrap()).unwrap();
    let acted: Array1<i64> = npz.by_name("actions").unwrap();
    assert_eq!(acted.len(), 1200);
    assert!(acted.iter().all(|a| (0..3).contains(a)), "every action is one the data hold");

    // The simulator did not collect these data: no evaluation there, with the way out named.
    let args = ["rl", "--data", "my.npz", "--encoder", "my-encoder", "--out", "in-simulator"];
    let refused = common::mtlrp().args(args).current_dir(dir.path()).output().unwrap();
    assert_eq!(refused.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("my.npz: array `scenario`: is missing") && stderr.contains("--no-eval"), "{stderr}");
    let meta = std::fs::read_to_string(dir.path().join("my-encoder/meta.json")).unwrap();
    assert!(meta.contains("\"origin\": \"own data\""), "{meta}");
}

#[test]
fn the_readme_walk_through_on_constant_rewards_warns_before_and_after_training() {
    let dir = tempfile::tempdir().unwrap();
    let outputs = walk_through(dir.path(), false);
    let (checked, _) = said(&outputs, "check");
    assert!(checked.contains("warning: every reward is the same") && checked.contains("shaped rewards"), "{checked}");
    let (_, warned) = said(&outputs, "train");
    assert!(warned.contains("warning: every reward is the same"), "{warned}");
    assert!(warned.contains("have collapsed: their spread is"), "{warned}");
}

/// The converter against rows worked out by hand: rewards move down one row within each
/// episode, an episode's last reward is dropped without `next_obs` and kept on one more row with
/// it, and a file is one task.
#[test]
fn the_converter_shifts_rewards_within_episodes_as_worked_out_by_hand() {
    let dir = tempfile::tempdir().unwrap();
    let script = "import numpy as np, sys\n\
        obs = np.arange(10 * 12, dtype=np.float32).reshape(10, 12) / 200\n\
        ends = np.zeros(10, bool); ends[3] = True\n\
        np.savez(sys.argv[1] + '/a.npz', obs=obs, action=np.arange(10) % 3, reward=np.arange(10) + 1.0, dones=ends)\n\
        np.savez(sys.argv[1] + '/b.npz', obs=obs[:3], action=[2, 1, 0], reward=[5.0, 6.0, 7.0],\n\
                 terminated=[False, False, True], truncated=[False] * 3, next_obs=obs[1:4])\n";
    let made = std::process::Command::new("python3").args(["-c", script]).arg(dir.path()).output().unwrap();
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let converter = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/gymnasium_to_npz.py");
    let out = std::process::Command::new("python3")
        .arg(converter)
        .args(["a.npz", "b.npz", "--out", "my.npz"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let d = mtlrp::dataset::Dataset::read_npz(&dir.path().join("my.npz")).unwrap();
    // a: episodes of steps 0–3 and 4–9 (the file's end), 10 rows; b: 3 steps and the final frame.
    assert_eq!(d.rewards.to_vec(), vec![0.0, 1.0, 2.0, 3.0, 0.0, 5.0, 6.0, 7.0, 8.0, 9.0, 0.0, 5.0, 6.0, 7.0]);
    let starts: Vec<usize> = (0..d.len()).filter(|&t| d.episode_starts[t]).collect();
    assert_eq!(starts, vec![0, 4, 10]);
    assert_eq!(d.actions.to_vec(), vec![0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 2, 1, 0, 0]);
    assert_eq!(d.tasks().unwrap().to_vec(), [vec![0; 10], vec![1; 4]].concat());
    assert_eq!(d.observations.row(13), d.observations.row(3), "b's final frame is next_obs[2] = obs[3]");
    assert_eq!(d.transition_rows().len(), 3 + 5 + 3);
}
