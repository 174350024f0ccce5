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

/// An experiment that runs out of disk half-way stops with one error naming a path of its
/// folder; given the space back, it resumes to the results of a run that never lacked it.
#[test]
fn an_experiment_out_of_disk_stops_cleanly_and_resumes_to_the_same_results() {
    let Some(disk) = Tmpfs::mount("4m", false) else { return };
    let elsewhere = tempfile::tempdir().unwrap();
    let config = elsewhere.path().join("experiment.toml");
    std::fs::write(&config, common::TINY_EXPERIMENT).unwrap();
    let experiment =
        |out: &Path| run(&["experiment", "--config", config.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let reference = elsewhere.path().join("reference");
    assert!(experiment(&reference).status.success());
    let size: u64 = contents(&reference).iter().map(|(_, bytes)| bytes.len() as u64).sum();

    let filler = disk.path("filler");
    let free = fs_free_bytes(disk.dir.path());
    std::fs::write(&filler, vec![0u8; free.saturating_sub(size / 2) as usize]).unwrap();
    let out = disk.path("run");
    let stopped = experiment(&out);
    let stderr = String::from_utf8_lossy(&stopped.stderr);
    assert_eq!(stopped.status.code(), Some(1), "{stderr}");
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error: ")).collect();
    assert_eq!(errors.len(), 1, "{stderr}");
    assert!(errors[0].starts_with(&format!("error: {}", out.display())), "{stderr}");
    assert!(errors[0].contains("No space left on device"), "{stderr}");
    assert!(!stderr.contains("ZipWriter") && !stderr.contains("panicked"), "{stderr}");
    for (path, _) in contents(&out) {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        assert!(!name.contains(".tmp"), "a temporary was left: {}", path.display());
    }

    std::fs::remove_file(&filler).unwrap();
    let resumed = experiment(&out);
    assert!(resumed.status.success(), "{}", String::from_utf8_lossy(&resumed.stderr));
    for name in ["results.csv", "summary.json"] {
        assert!(std::fs::read(out.join(name)).unwrap() == std::fs::read(reference.join(name)).unwrap(), "{name}");
    }
}

#[test]
fn a_read_only_disk_gives_one_clean_error_naming_the_path() {
    let Some(disk) = Tmpfs::mount("100k", true) else { return };
    let data = disk.path("data");
    let collected = run(&["collect", "--episodes-per-task", "1", "--out", data.to_str().unwrap()]);
    assert_clean_error(&collected, &data, "Read-only file system");
    assert!(std::fs::read_dir(disk.dir.path()).unwrap().next().is_none(), "nothing written");
}

/// The bytes free on the file system of `dir` (`df`'s available kilobytes).
fn fs_free_bytes(dir: &Path) -> u64 {
    let out = Command::new("df").args(["-k", "--output=avail"]).arg(dir).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines().nth(1).and_then(|l| l.trim().parse::<u64>().ok()).expect("df prints the available kilobytes") * 1024
}
