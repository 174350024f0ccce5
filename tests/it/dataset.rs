//! Datasets: the `.npz` layout, numpy interoperability, transitions and determinism.

use crate::common::{fixture, mtlrp, random_data, write_dataset};

use std::process::Command;

use mtlrp::config::EnvConfig;
use mtlrp::dataset::Dataset;
use ndarray::{array, Array1, Array2};

fn small_dataset(seed: u64) -> Dataset {
    random_data(&EnvConfig::default(), 0.3, 3, seed)
}

#[test]
fn a_file_written_by_numpy_loads_with_its_values() {
    let d = Dataset::read_npz(&fixture("numpy_dataset.npz")).unwrap();
    assert_eq!(d.observations.shape(), &[6, 4]);
    assert_eq!(d.observations[[5, 3]], 23.0 / 24.0);
    assert_eq!(d.actions, array![0i64, 3, 9, 1, 1, 2], "int32 actions are widened");
    assert_eq!(d.rewards, array![0.0f32, 0.01, -10.0, 0.0, 0.02, 0.02], "float64 rewards are narrowed");
    assert_eq!(d.n_episodes(), 2);
    assert!(d.ground_truth.is_none());
    let t: Vec<(usize, i64, f32, usize)> = d.transitions().map(|t| (t.row, t.action, t.reward, t.episode)).collect();
    // rewards[t + 1] follows actions[t]; no transition crosses the episode boundary at row 3.
    assert_eq!(t, vec![(0, 0, 0.01, 0), (1, 3, -10.0, 0), (3, 1, 0.02, 1), (4, 1, 0.02, 1)]);
}

#[test]
fn write_then_read_gives_the_same_dataset() {
    let d = small_dataset(3);
    assert_eq!(d.len(), 3 * 2 * 100);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("d.npz");
    d.write_npz(&path).unwrap();
    assert_eq!(Dataset::read_npz(&path).unwrap(), d);
}

#[test]
fn collected_data_name_their_scenario_and_the_config_tells_which_keys_differ() {
    let dynamic = crate::common::load_config("two-cars-dynamic.toml").env;
    let d = random_data(&dynamic, 0.3, 1, 1);
    let scenario = d.scenario.as_deref().expect("the simulator names its scenario");
    assert_eq!(dynamic.differences(scenario).unwrap(), Vec::<String>::new());
    assert_eq!(EnvConfig::default().differences(scenario).unwrap(), vec!["env.cue".to_string()]);
    assert!(EnvConfig::default().differences("[1, 2]").is_err());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("d.npz");
    d.write_npz(&path).unwrap();
    let script = "import json, numpy as np, sys\nprint(json.loads(bytes(np.load(sys.argv[1])['scenario']))['cue'])";
    let out = Command::new("python3").args(["-c", script]).arg(&path).output().expect("python3 runs");
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), "dynamic", "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn the_same_seed_gives_a_byte_identical_file() {
    let dir = tempfile::tempdir().unwrap();
    let write = |seed: u64, name: &str| {
        let path = dir.path().join(name);
        small_dataset(seed).write_npz(&path).unwrap();
        std::fs::read(path).unwrap()
    };
    let a = write(8, "a.npz");
    assert_eq!(a, write(8, "b.npz"));
    assert_ne!(a, write(9, "c.npz"));
}

#[test]
fn transitions_borrow_observations_and_skip_episode_ends() {
    let d = small_dataset(1);
    let transitions: Vec<_> = d.transitions().collect();
    assert_eq!(transitions.len(), d.n_episodes() * 99);
    for t in &transitions {
        assert_eq!(t.observation.as_ptr(), d.observations.row(t.row).as_ptr(), "no copy");
        assert_eq!(t.next_observation.as_ptr(), d.observations.row(t.row + 1).as_ptr());
        assert_eq!(t.reward, d.rewards[t.row + 1]);
    }
    let gt = d.ground_truth.as_ref().unwrap();
    // One episode per task per round.
    assert_eq!(gt.tasks.as_ref().unwrap().iter().step_by(100).copied().collect::<Vec<_>>(), vec![0, 1, 0, 1, 0, 1]);
}

#[test]
fn numpy_loads_our_files() {
    let d = small_dataset(2);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ours.npz");
    d.write_npz(&path).unwrap();
    let script = r#"
import sys, numpy as np
d = np.load(sys.argv[1])
assert d["observations"].dtype == np.float32 and d["observations"].shape == (600, 768)
assert d["actions"].dtype == np.int64 and d["episode_starts"].dtype == np.bool_
assert d["rewards"].dtype == np.float32 and d["positions"].shape == (600, 2)
print(int(d["actions"].sum()), int(d["episode_starts"].sum()), float(d["observations"].sum()))
"#;
    let out = match Command::new("python3").arg("-c").arg(script).arg(&path).output() {
        Ok(out) => out,
        Err(e) => panic!("python3 is needed for this test: {e}"),
    };
    let stderr = String::from_utf8_lossy(&out.stderr);
    if stderr.contains("No module named 'numpy'") && std::env::var_os("CI").is_none() {
        eprintln!("SKIPPED numpy_loads_our_files: numpy is not installed (pip install numpy); CI installs it");
        return;
    }
    assert!(out.status.success(), "numpy failed: {stderr}");
    let printed = String::from_utf8_lossy(&out.stdout);
    let fields: Vec<&str> = printed.split_whitespace().collect();
    assert_eq!(fields[0], d.actions.sum().to_string());
    assert_eq!(fields[1], "6");
    let ours: f64 = d.observations.iter().map(|&v| v as f64).sum();
    let theirs: f64 = fields[2].parse().unwrap();
    assert!((ours - theirs).abs() < 1e-3 * ours.abs(), "{ours} vs {theirs}");
}

#[test]
fn bad_datasets_are_refused_naming_file_and_array() {
    let dir = tempfile::tempdir().unwrap();
    let case = |name: &str, obs: Array2<f32>, actions: Array1<i64>, rewards: Array1<f32>, starts: Array1<bool>| {
        let path = dir.path().join(name);
        write_dataset(&path, obs, actions, rewards, starts);
        let msg = Dataset::read_npz(&path).unwrap_err().to_string();
        assert!(msg.contains(name), "{msg}");
        msg
    };
    let obs = Array2::<f32>::zeros((4, 3));
    let msg =
        case("short.npz", obs.clone(), array![0, 1, 2], array![0.0, 0.0, 0.0, 0.0], array![true, false, false, false]);
    assert!(msg.contains("`actions`") && msg.contains("3 rows"), "{msg}");
    let mut nan = obs.clone();
    nan[[2, 1]] = f32::NAN;
    let msg = case("nan.npz", nan, array![0, 1, 2, 3], array![0.0, 0.0, 0.0, 0.0], array![true, false, false, false]);
    assert!(msg.contains("`observations`") && msg.contains("row 2"), "{msg}");
    let msg = case(
        "episode.npz",
        obs.clone(),
        array![0, 1, 2, 3],
        array![0.0, 0.0, 0.0, 0.0],
        array![true, false, true, true],
    );
    assert!(msg.contains("`episode_starts`") && msg.contains("at least 2"), "{msg}");
    let msg =
        case("negative.npz", obs, array![0, -1, 2, 3], array![0.0, 0.0, 0.0, 0.0], array![true, false, false, false]);
    assert!(msg.contains("`actions`") && msg.contains("-1"), "{msg}");

    let missing = dir.path().join("missing.npz");
    let mut npz = ndarray_npy::NpzWriter::new(std::fs::File::create(&missing).unwrap());
    npz.add_array("observations", &Array2::<f32>::zeros((2, 2))).unwrap();
    npz.finish().unwrap();
    let msg = Dataset::read_npz(&missing).unwrap_err().to_string();
    assert!(msg.contains("missing.npz") && msg.contains("`actions`") && msg.contains("missing"), "{msg}");

    let garbage = dir.path().join("garbage.npz");
    std::fs::write(&garbage, b"not a zip file").unwrap();
    let msg = Dataset::read_npz(&garbage).unwrap_err().to_string();
    assert!(msg.contains("garbage.npz") && msg.contains(".npz"), "{msg}");
}

#[test]
fn a_fortran_ordered_numpy_file_loads_in_row_major_order_and_trains() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fortran.npz");
    let script = r#"
import sys, numpy as np
rng = np.random.default_rng(0)
obs = np.asfortranarray(rng.random((60, 12), dtype=np.float32))
starts = np.zeros(60, dtype=bool); starts[::20] = True
np.savez(sys.argv[1], observations=obs, actions=rng.integers(0, 3, 60), rewards=np.zeros(60, np.float32),
         episode_starts=starts)
print(float(obs[7, 5]))
"#;
    let out = Command::new("python3").arg("-c").arg(script).arg(&path).output().expect("python3 runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    if stderr.contains("No module named 'numpy'") && std::env::var_os("CI").is_none() {
        eprintln!("SKIPPED: numpy is not installed (pip install numpy); CI installs it");
        return;
    }
    assert!(out.status.success(), "numpy failed: {stderr}");
    let d = Dataset::read_npz(&path).unwrap();
    assert!(d.observations.is_standard_layout());
    let expected: f32 = String::from_utf8_lossy(&out.stdout).trim().parse().unwrap();
    assert_eq!(d.observations[[7, 5]], expected);
    let config = dir.path().join("c.toml");
    std::fs::write(&config, "[train]\nepochs = 1\nmin_steps = 0\nrestarts = 1\nbatch_size = 10\n").unwrap();
    let ckpt = dir.path().join("ck");
    mtlrp()
        .args(["train", "--config"])
        .arg(&config)
        .arg("--data")
        .arg(&path)
        .arg("--out")
        .arg(&ckpt)
        .assert()
        .success();
}

#[test]
fn task_ids_out_of_range_are_refused() {
    let mut d = small_dataset(1);
    d.ground_truth.as_mut().unwrap().tasks.as_mut().unwrap()[3] = 5000;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tasks.npz");
    d.write_npz(&path).unwrap();
    let msg = Dataset::read_npz(&path).unwrap_err().to_string();
    assert!(msg.contains("tasks.npz") && msg.contains("`tasks`") && msg.contains("row 3 holds task 5000"), "{msg}");
}

/// The formats of a replay buffer: uint8 images [n, H, W, C], integer episode starts, int16
/// tasks without positions, int32 actions; and an error that names the shape when it is wrong.
#[test]
fn uint8_images_integer_flags_and_tasks_without_positions_load() {
    let dir = tempfile::tempdir().unwrap();
    let n = 40;
    let images =
        ndarray::Array4::<u8>::from_shape_fn((n, 16, 16, 3), |(r, y, x, c)| ((r + y * 7 + x * 3 + c) % 256) as u8);
    let actions = Array1::<i32>::from_shape_fn(n, |r| (r % 3) as i32);
    let rewards = Array1::<f64>::from_shape_fn(n, |r| r as f64 * 0.5);
    let starts = Array1::<i64>::from_shape_fn(n, |r| i64::from(r % 20 == 0));
    let tasks = Array1::<i16>::from_shape_fn(n, |r| (r / 20) as i16);
    let write = |path: &std::path::Path, actions_2d: bool| {
        let mut npz = ndarray_npy::NpzWriter::new(std::fs::File::create(path).unwrap());
        npz.add_array("observations", &images).unwrap();
        if actions_2d {
            npz.add_array("actions", &actions.clone().insert_axis(ndarray::Axis(1))).unwrap();
        } else {
            npz.add_array("actions", &actions).unwrap();
        }
        npz.add_array("rewards", &rewards).unwrap();
        npz.add_array("episode_starts", &starts).unwrap();
        npz.add_array("tasks", &tasks).unwrap();
        npz.finish().unwrap();
    };
    let path = dir.path().join("buffer.npz");
    write(&path, false);
    let d = Dataset::read_npz(&path).unwrap();
    assert_eq!(d.observations.dim(), (n, 768));
    // Row-major, channel last: index (y·16 + x)·3 + c, scaled by 1/255.
    let (r, y, x, c) = (5, 2, 9, 1);
    assert_eq!(d.observations[[r, (y * 16 + x) * 3 + c]], f32::from(images[[r, y, x, c]]) / 255.0);
    assert_eq!(d.actions.to_vec(), actions.iter().map(|&a| i64::from(a)).collect::<Vec<_>>());
    assert_eq!(d.n_episodes(), 2);
    assert_eq!(d.rewards[3], 1.5);
    assert_eq!(d.tasks().unwrap().iter().filter(|&&t| t == 1).count(), 20);
    assert!(d.positions().is_none(), "tasks without positions");
    let err = d.require_positions(&path, "--baseline true-position").unwrap_err().to_string();
    assert!(err.contains("positions") && err.contains("which this file lacks"), "{err}");

    let bad = dir.path().join("bad.npz");
    write(&bad, true);
    let err = Dataset::read_npz(&bad).unwrap_err().to_string();
    assert!(err.contains("`actions`") && err.contains("expected a 1-D array [n], got shape [40, 1]"), "{err}");
}
