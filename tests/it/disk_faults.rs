//! Disk faults while writing outputs, on a small tmpfs: a full disk and a read-only one. Each
//! fault must end in one clean error that names the path (exit code 1), leave no half-written
//! file and no temporary one, and leave the earlier outputs as they were. Mounting needs root
//! (CI runs as root); elsewhere each test says so on stderr and returns.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::common;

/// A tmpfs of `size` mounted on a fresh folder, unmounted on drop.
struct Tmpfs {
    dir: tempfile::TempDir,
}

impl Tmpfs {
    fn mount(size: &str, read_only: bool) -> Option<Tmpfs> {
        let dir = tempfile::tempdir().unwrap();
        let options = format!("size={size}{}", if read_only { ",ro" } else { "" });
        let mounted = Command::new("mount").args(["-t", "tmpfs", "-o", &options, "tmpfs"]).arg(dir.path()).output();
        match mounted {
            Ok(out) if out.status.success() => Some(Tmpfs { dir }),
            Ok(out) => {
                eprintln!("note: disk-fault test skipped, no tmpfs: {}", String::from_utf8_lossy(&out.stderr).trim());
                None
            }
            Err(e) => {
                eprintln!("note: disk-fault test skipped, no `mount`: {e}");
                None
            }
        }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(self.dir.path()).output();
    }
}

fn run(args: &[&str]) -> Output {
    common::mtlrp().args(args).output().unwrap()
}

/// The one line of a clean error naming `path`, with `cause` in it.
fn assert_clean_error(out: &Output, path: &Path, cause: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "one line, the error alone: {stderr}");
    assert!(lines[0].starts_with(&format!("error: {}", path.display())), "{stderr}");
    assert!(lines[0].contains(cause), "{stderr}");
}

/// Every file under `dir`, as (path, bytes).
fn contents(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files.extend(contents(&path));
        } else {
            files.push((path.clone(), std::fs::read(&path).unwrap()));
        }
    }
    files.sort();
    files
}

#[test]
fn a_full_disk_gives_one_clean_error_and_keeps_the_earlier_outputs() {
    let Some(disk) = Tmpfs::mount("1500k", false) else { return };
    let data = disk.path("data");
    let p = |path: &Path| path.to_str().unwrap().to_string();
    // Outputs that fit: a dataset (about 90 KB) and a checkpoint trained from it.
    assert!(run(&["collect", "--episodes-per-task", "5", "--out", &p(&data)]).status.success());
    let ckpt = disk.path("ckpt");
    let small = ["train", "--data", &p(&data.join("dataset.npz")), "--out", &p(&ckpt), "--epochs", "1"];
    let trained = run(&small);
    assert!(trained.status.success(), "{}", String::from_utf8_lossy(&trained.stderr));
    let before = contents(disk.dir.path());

    // A dataset larger than the disk: the old one stays whole.
    let collected = run(&["collect", "--episodes-per-task", "100", "--out", &p(&data)]);
    assert_clean_error(&collected, &data.join("dataset.npz"), "No space left on device");
    assert!(!String::from_utf8_lossy(&collected.stderr).contains("ZipWriter"));
    assert_eq!(contents(disk.dir.path()), before, "nothing changed, nothing left behind");

    // Fill the disk to its last few kilobytes, then write each kind of output.
    let filler = disk.path("filler");
    let free = fs_free_bytes(disk.dir.path());
    std::fs::write(&filler, vec![0u8; free.saturating_sub(8 * 1024) as usize]).unwrap();
    let before = contents(disk.dir.path());
    let states = disk.path("states.npz");
    let encoded =
        run(&["encode", "--encoder", &p(&ckpt), "--data", &p(&data.join("dataset.npz")), "--out", &p(&states)]);
    assert_clean_error(&encoded, &states, "No space left on device");
    let other = disk.path("ckpt-2");
    let retrained = run(&["train", "--data", &p(&data.join("dataset.npz")), "--out", &p(&other), "--epochs", "1"]);
    let stderr = String::from_utf8_lossy(&retrained.stderr);
    assert_eq!(retrained.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("No space left on device") && stderr.contains(&p(&other)), "{stderr}");
    assert!(!stderr.contains("ZipWriter") && !stderr.contains("panicked"), "{stderr}");
    assert_eq!(contents(disk.dir.path()), before, "the earlier outputs as they were, nothing left behind");
}

/// `mtlrp ARGS --out OUT` on a disk with about half the space its outputs need stops with
/// one error naming a path of OUT and leaves no temporary; given the space back, the same
/// command resumes to the files `compare` of a run that never lacked it.
fn out_of_disk_then_resumed(args: &[&str], setup: &dyn Fn(&Path), compare: &[&str]) {
    let elsewhere = tempfile::tempdir().unwrap();
    setup(elsewhere.path());
    let command = |out: &Path| {
        let mut all: Vec<String> =
            args.iter().map(|a| a.replace("{DIR}", elsewhere.path().to_str().unwrap())).collect();
        all.extend(["--out".to_string(), out.to_str().unwrap().to_string()]);
        common::mtlrp().args(&all).output().unwrap()
    };
    let reference = elsewhere.path().join("reference");
    let done = command(&reference);
    assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
    let size: u64 = contents(&reference).iter().map(|(_, bytes)| bytes.len() as u64).sum();
    let disk_size = format!("{}k", (2 * size) / 1024 + 1024);
    let Some(disk) = Tmpfs::mount(&disk_size, false) else { return };

    let filler = disk.path("filler");
    let free = fs_free_bytes(disk.dir.path());
    std::fs::write(&filler, vec![0u8; free.saturating_sub(size / 2) as usize]).unwrap();
    let out = disk.path("run");
    let stopped = command(&out);
    let stderr = String::from_utf8_lossy(&stopped.stderr);
    assert_eq!(stopped.status.code(), Some(1), "{args:?}: {stderr}");
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error: ")).collect();
    assert_eq!(errors.len(), 1, "{args:?}: {stderr}");
    assert!(errors[0].starts_with(&format!("error: {}", out.display())), "{args:?}: {stderr}");
    assert!(errors[0].contains("No space left on device"), "{args:?}: {stderr}");
    assert!(!stderr.contains("ZipWriter") && !stderr.contains("panicked"), "{args:?}: {stderr}");
    for (path, _) in contents(&out) {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        assert!(!name.contains(".tmp"), "{args:?}: a temporary was left: {}", path.display());
    }

    std::fs::remove_file(&filler).unwrap();
    let resumed = command(&out);
    assert!(resumed.status.success(), "{args:?}: {}", String::from_utf8_lossy(&resumed.stderr));
    for name in compare {
        assert!(std::fs::read(out.join(name)).unwrap() == std::fs::read(reference.join(name)).unwrap(), "{name}");
    }
}

/// An experiment and a sweep that run out of disk half-way stop cleanly and resume to the
/// results of a run that never lacked space.
#[test]
fn an_experiment_and_a_sweep_out_of_disk_stop_cleanly_and_resume_to_the_same_results() {
    let configs = |dir: &Path| {
        std::fs::write(dir.join("experiment.toml"), common::TINY_EXPERIMENT).unwrap();
        std::fs::write(dir.join("sweep.toml"), common::TINY_SWEEP).unwrap();
    };
    out_of_disk_then_resumed(
        &["experiment", "--config", "{DIR}/experiment.toml"],
        &configs,
        &["results.csv", "summary.json"],
    );
    out_of_disk_then_resumed(
        &["sweep", "--config", "{DIR}/sweep.toml"],
        &configs,
        &["sweep-points.json", "points/p000_train.lr=0.005/results.csv", "points/p001_train.lr=0.002/results.csv"],
    );
}

/// `reproduce --quick` out of disk half-way (its data, agents, figures and report) resumes to
/// the results of a run that never lacked space.
#[test]
fn a_reproduce_out_of_disk_stops_cleanly_and_resumes_to_the_same_results() {
    let results = ["fig3-static/results.csv", "fig3-dynamic/results.csv", "fig5-three-cars/results.csv"];
    out_of_disk_then_resumed(
        &["reproduce", "--quick"],
        &|_| {},
        &[&results[..], &["fig7-task-coherence/results.csv"]].concat(),
    );
}

/// The single-file outputs of `export`, `rl` and `act` on a disk with a few kilobytes left:
/// one clean error naming the file, and nothing changed on the disk.
#[test]
fn exports_agents_and_actions_on_a_full_disk_are_one_clean_error() {
    let elsewhere = tempfile::tempdir().unwrap();
    let p = |path: &Path| path.to_str().unwrap().to_string();
    let (data, ckpt, agent) =
        (elsewhere.path().join("data"), elsewhere.path().join("ckpt"), elsewhere.path().join("agent"));
    let dataset = p(&data.join("dataset.npz"));
    assert!(run(&["collect", "--episodes-per-task", "3", "--out", &p(&data)]).status.success());
    assert!(run(&["train", "--data", &dataset, "--out", &p(&ckpt), "--epochs", "1"]).status.success());
    let learned = run(&["rl", "--data", &dataset, "--encoder", &p(&ckpt), "--no-eval", "--out", &p(&agent)]);
    assert!(learned.status.success(), "{}", String::from_utf8_lossy(&learned.stderr));
    let Some(disk) = Tmpfs::mount("256k", false) else { return };
    let filler = disk.path("filler");
    let free = fs_free_bytes(disk.dir.path());
    std::fs::write(&filler, vec![0u8; free.saturating_sub(8 * 1024) as usize]).unwrap();
    let before = contents(disk.dir.path());

    let exported = disk.path("encoder.safetensors");
    assert_clean_error(
        &run(&["export", "--encoder", &p(&ckpt), "--out", &p(&exported)]),
        &exported,
        "No space left on device",
    );
    let actions = disk.path("actions.npz");
    let acted = run(&["act", "--agent", &p(&agent.join("agent.json")), "--data", &dataset, "--out", &p(&actions)]);
    assert_clean_error(&acted, &actions, "No space left on device");
    let rl_out = disk.path("agent");
    let relearned = run(&["rl", "--data", &dataset, "--encoder", &p(&ckpt), "--no-eval", "--out", &p(&rl_out)]);
    let stderr = String::from_utf8_lossy(&relearned.stderr);
    assert_eq!(relearned.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("No space left on device") && stderr.contains(&p(&rl_out)), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(contents(disk.dir.path()), before, "the disk as it was, nothing left behind");
}

#[test]
fn a_read_only_disk_gives_one_clean_error_naming_the_path() {
    let elsewhere = tempfile::tempdir().unwrap();
    let p = |path: &Path| path.to_str().unwrap().to_string();
    let (data, ckpt) = (elsewhere.path().join("data"), elsewhere.path().join("ckpt"));
    let dataset = p(&data.join("dataset.npz"));
    assert!(run(&["collect", "--episodes-per-task", "2", "--out", &p(&data)]).status.success());
    assert!(run(&["train", "--data", &dataset, "--out", &p(&ckpt), "--epochs", "1"]).status.success());
    let config = elsewhere.path().join("experiment.toml");
    std::fs::write(&config, common::TINY_EXPERIMENT).unwrap();
    let Some(disk) = Tmpfs::mount("100k", true) else { return };
    let out = |name: &str| p(&disk.path(name));
    let cases: Vec<(Vec<String>, String)> = vec![
        (vec!["collect".into(), "--episodes-per-task".into(), "1".into(), "--out".into(), out("data")], out("data")),
        (
            vec![
                "train".into(),
                "--data".into(),
                dataset.clone(),
                "--epochs".into(),
                "1".into(),
                "--out".into(),
                out("ckpt"),
            ],
            out("ckpt"),
        ),
        (
            vec![
                "encode".into(),
                "--encoder".into(),
                p(&ckpt),
                "--data".into(),
                dataset.clone(),
                "--out".into(),
                out("s.npz"),
            ],
            out("s.npz"),
        ),
        (
            vec!["export".into(), "--encoder".into(), p(&ckpt), "--out".into(), out("e.safetensors")],
            out("e.safetensors"),
        ),
        (
            vec![
                "rl".into(),
                "--data".into(),
                dataset.clone(),
                "--encoder".into(),
                p(&ckpt),
                "--no-eval".into(),
                "--out".into(),
                out("agent"),
            ],
            out("agent"),
        ),
        (vec!["experiment".into(), "--config".into(), p(&config), "--out".into(), out("run")], out("run")),
    ];
    for (args, path) in cases {
        let ran = common::mtlrp().args(&args).output().unwrap();
        let stderr = String::from_utf8_lossy(&ran.stderr);
        assert_eq!(ran.status.code(), Some(1), "{args:?}: {stderr}");
        let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error: ")).collect();
        assert_eq!(errors.len(), 1, "{args:?}: {stderr}");
        assert!(errors[0].starts_with(&format!("error: {path}")), "{args:?}: {stderr}");
        assert!(errors[0].contains("Read-only file system"), "{args:?}: {stderr}");
        assert!(!errors[0].contains(".tmp-"), "{args:?}: the hidden temporary is no name for a user: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
    assert!(std::fs::read_dir(disk.dir.path()).unwrap().next().is_none(), "nothing written");
}

/// The bytes free on the file system of `dir` (`df`'s available kilobytes).
fn fs_free_bytes(dir: &Path) -> u64 {
    let out = Command::new("df").args(["-k", "--output=avail"]).arg(dir).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines().nth(1).and_then(|l| l.trim().parse::<u64>().ok()).expect("df prints the available kilobytes") * 1024
}
