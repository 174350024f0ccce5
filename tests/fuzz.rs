//! The fuzzer of the test suite (issue 15): generated and mutated `.npz` datasets, config
//! files and checkpoint metadata go through the readers the CLI uses. Whatever the input, a
//! reader returns (it never panics), an error names the file, and no single allocation exceeds
//! [`LIMIT`] (the global allocator below refuses larger ones, which aborts the test).
//!
//! CI runs a fixed seed for [`DEFAULT_CASES`] cases per reader. A longer run:
//! `MTLRP_FUZZ_CASES=20000 MTLRP_FUZZ_SEED=7 cargo test --release --workspace --features flex,wgpu
//! --test fuzz -- --nocapture`.

use ndarray::{ArrayD, IxDyn};
use ndarray_npy::NpzWriter;
use proptest::prelude::*;
use proptest::test_runner::{Config as RunnerConfig, RngAlgorithm, TestRng, TestRunner};
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use mtlrp::config::{keys::MEANINGS, Config, MAX_ROWS};
use mtlrp::dataset::Dataset;
use mtlrp::representation::checkpoint;

/// The largest single allocation allowed: four times the largest encoder tensor
/// (`limits::MAX_PARAMETERS` f32).
const LIMIT: usize = 1 << 30;

/// Records the largest allocation and refuses any above [`LIMIT`].
struct Bounded;

static LARGEST: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Bounded {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        if layout.size() > LIMIT {
            return std::ptr::null_mut();
        }
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        if layout.size() > LIMIT {
            return std::ptr::null_mut();
        }
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LARGEST.fetch_max(new_size, Ordering::Relaxed);
        if new_size > LIMIT {
            return std::ptr::null_mut();
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Bounded = Bounded;

const DEFAULT_CASES: u32 = 300;

/// A runner with a fixed seed (`MTLRP_FUZZ_SEED`, default 1) and `MTLRP_FUZZ_CASES` cases.
fn runner() -> TestRunner {
    let env = |name: &str, default: u64| std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default);
    let cases = env("MTLRP_FUZZ_CASES", DEFAULT_CASES as u64) as u32;
    let mut seed = [0u8; 32];
    seed[..8].copy_from_slice(&env("MTLRP_FUZZ_SEED", 1).to_le_bytes());
    let config = RunnerConfig { cases, failure_persistence: None, ..RunnerConfig::default() };
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &seed))
}

/// Runs `read` on what `input` writes into a fresh file named `name`: it must return, and an
/// error must name the file. Prints how many inputs were refused.
fn fuzz<T: std::fmt::Debug>(
    what: &str,
    name: &str,
    strategy: impl Strategy<Value = T>,
    write: impl Fn(&Path, &T),
    read: impl Fn(&Path) -> Result<(), String>,
) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    let refused = std::cell::Cell::new(0u32);
    let mut runner = runner();
    let cases = runner.config().cases;
    runner
        .run(&strategy, |input| {
            write(&path, &input);
            let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read(&path)));
            match outcome {
                Err(_) => Err(TestCaseError::fail(format!("{what}: the reader panicked"))),
                Ok(Err(message)) if !message.contains(name) => {
                    Err(TestCaseError::fail(format!("{what}: the error does not name {name}: {message}")))
                }
                Ok(result) => {
                    refused.set(refused.get() + u32::from(result.is_err()));
                    Ok(())
                }
            }
        })
        .unwrap_or_else(|e| panic!("{e}"));
    // An allocation above LIMIT has aborted the test already; this reports how close it came.
    let largest = LARGEST.load(Ordering::Relaxed);
    eprintln!("{what}: {cases} cases, {} refused, largest allocation so far {largest} bytes", refused.get());
}

// ---- npz datasets ----

const NAMES: [&str; 9] = [
    "observations",
    "actions",
    "rewards",
    "episode_starts",
    "positions",
    "tasks",
    "progress",
    "distractor_positions",
    "extra",
];

const FLOATS: [f64; 9] = [0.0, 1.0, 0.5, -1.0, f64::NAN, f64::INFINITY, 1e30, 1e-45, 3.0];
const INTS: [i64; 9] = [0, 1, 2, -1, 3, 1023, 1024, i64::MAX, i64::MIN];

/// One member: its name, a dtype (0 f32, 1 f64, 2 i64, 3 i32, 4 bool, 5 u8), a shape of one to
/// three axes and values drawn from [`FLOATS`] or [`INTS`].
type Member = (usize, u8, Vec<usize>, Vec<usize>);

fn member() -> impl Strategy<Value = Member> {
    (0..NAMES.len(), 0u8..6, proptest::collection::vec(0usize..7, 1..4), proptest::collection::vec(0usize..9, 1..16))
}

fn write_members(path: &Path, members: &[Member]) {
    let mut npz = NpzWriter::new(std::fs::File::create(path).unwrap());
    for (name, dtype, shape, picks) in members {
        let mut k = 0;
        let mut next = || {
            k += 1;
            picks[(k - 1) % picks.len()]
        };
        let shape = IxDyn(shape);
        let name = NAMES[*name];
        // A name drawn twice is written once: the zip writer refuses the second.
        let _ = match dtype {
            0 => npz.add_array(name, &ArrayD::from_shape_fn(shape, |_| FLOATS[next()] as f32)),
            1 => npz.add_array(name, &ArrayD::from_shape_fn(shape, |_| FLOATS[next()])),
            2 => npz.add_array(name, &ArrayD::from_shape_fn(shape, |_| INTS[next()])),
            3 => npz.add_array(name, &ArrayD::from_shape_fn(shape, |_| INTS[next()] as i32)),
            4 => npz.add_array(name, &ArrayD::from_shape_fn(shape, |_| next() % 2 == 0)),
            _ => npz.add_array(name, &ArrayD::from_shape_fn(shape, |_| next() as u8)),
        };
    }
    npz.finish().unwrap();
}

fn read_dataset(path: &Path) -> Result<(), String> {
    match Dataset::read_npz(path) {
        Ok(data) => {
            // What reading promises: one row per step in every array, episodes of two steps.
            assert_eq!(data.actions.len(), data.observations.nrows());
            assert!(data.observations.iter().all(|v| v.is_finite()));
            assert!(data.transition_rows().len() >= data.n_episodes());
            Ok(())
        }
        Err(e) => Err(e.to_string()),
    }
}

#[test]
fn generated_npz_files_are_read_or_refused_by_name() {
    let members = proptest::collection::vec(member(), 0..9);
    fuzz("generated npz", "generated.npz", members, |p, m: &Vec<Member>| write_members(p, m), read_dataset);
}

/// `configs/two-cars-static.toml`, the config the valid inputs are made with. (This binary has
/// none of `tests/it/common.rs`: it would leave most of it unused.)
fn shipped_config() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/two-cars-static.toml")
}

/// A valid small dataset with ground truth, as bytes.
fn valid_npz() -> Vec<u8> {
    let env = mtlrp::config::EnvConfig { episode_steps: 6, ..Config::load(&shipped_config()).unwrap().env };
    let random = mtlrp::sim::policy::RandomPolicy { n_actions: env.velocities.len() };
    let data = mtlrp::sim::collect::collect(&env, random, 0.3, 1, 3, |_| {}).0;
    let file = tempfile::NamedTempFile::new().unwrap();
    data.write_npz(file.path()).unwrap();
    std::fs::read(file.path()).unwrap()
}

/// The members of an `.npz`, by name, as bytes.
fn members_of(npz: &[u8]) -> Vec<(String, Vec<u8>)> {
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(npz)).unwrap();
    let mut members = Vec::new();
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).unwrap();
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut entry, &mut bytes).unwrap();
        members.push((entry.name().to_string(), bytes));
    }
    members
}

/// A well-formed zip of `members`, stored uncompressed with correct checksums, so that what
/// is edited inside a member reaches the `.npy` and dataset checks (not only the zip's CRC).
fn zip_of(members: &[(String, Vec<u8>)]) -> Vec<u8> {
    let mut out = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let stored = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (name, bytes) in members {
        out.start_file(name.as_str(), stored).unwrap();
        std::io::Write::write_all(&mut out, bytes).unwrap();
    }
    out.finish().unwrap().into_inner()
}

/// Byte edits and a cut, applied either to the whole (compressed) file or inside one member,
/// half of them within its first 128 bytes (the `.npy` header).
type Mutation = (Option<usize>, Vec<(usize, u8)>, Option<usize>);

fn mutate(bytes: &mut Vec<u8>, edits: &[(usize, u8)], cut: Option<usize>) {
    let len = bytes.len().max(1);
    for (i, &(at, value)) in edits.iter().enumerate() {
        let at = if i % 2 == 0 { at % len.min(128) } else { at % len };
        if let Some(b) = bytes.get_mut(at) {
            *b = value;
        }
    }
    bytes.truncate(cut.map_or(len, |c| c % len));
}

#[test]
fn mutated_npz_files_are_read_or_refused_by_name() {
    let deflated = valid_npz();
    let members = members_of(&deflated);
    let edits = proptest::collection::vec((any::<usize>(), any::<u8>()), 1..12);
    let mutation = (proptest::option::of(0..members.len()), edits, proptest::option::of(any::<usize>()));
    let write = |path: &Path, (member, edits, cut): &Mutation| {
        let bytes = match member {
            None => {
                let mut bytes = deflated.clone();
                mutate(&mut bytes, edits, *cut);
                bytes
            }
            Some(m) => {
                let mut edited = members.clone();
                mutate(&mut edited[*m].1, edits, *cut);
                zip_of(&edited)
            }
        };
        std::fs::write(path, bytes).unwrap();
    };
    fuzz("mutated npz", "mutated.npz", mutation, write, read_dataset);
}

// ---- config files ----

const TOML_VALUES: [&str; 22] = [
    "0",
    "1",
    "2",
    "-1",
    "100000",
    "2147483648",
    "9223372036854775807",
    "0.0",
    "0.5",
    "-0.1",
    "1e-50",
    "1e300",
    "nan",
    "inf",
    "-inf",
    "\"\"",
    "\"raw\"",
    "true",
    "[]",
    "[1, 2]",
    "[0.1, 0.2]",
    "[\"raw\", \"raw\"]",
];

fn write_config(path: &Path, pairs: &[(usize, usize)]) {
    let text: String = pairs.iter().map(|&(k, v)| format!("{} = {}\n", MEANINGS[k].0, TOML_VALUES[v])).collect();
    std::fs::write(path, text).unwrap();
}

fn read_config(path: &Path) -> Result<(), String> {
    match Config::load(path) {
        Ok(cfg) => {
            // What validation promises: the bounds hold, and the config validates again.
            let rows = cfg.env.n_cars * cfg.env.episode_steps * cfg.collect.episodes_per_task;
            assert!(rows <= MAX_ROWS, "{rows} rows");
            assert!((cfg.train.adam_epsilon as f32).is_normal() && (cfg.train.lr as f32).is_normal());
            cfg.validate(path).unwrap();
            Ok(())
        }
        Err(e) => Err(e.to_string()),
    }
}

#[test]
fn generated_configs_are_loaded_or_refused_by_name() {
    let pairs = proptest::collection::vec((0..MEANINGS.len(), 0..TOML_VALUES.len()), 0..5);
    fuzz("generated config", "generated.toml", pairs, |p, v: &Vec<(usize, usize)>| write_config(p, v), read_config);
}

// ---- checkpoint metadata ----

const JSON_VALUES: [&str; 14] = [
    "0",
    "1",
    "5",
    "-1",
    "1048576",
    "1099511627776",
    "1e300",
    "-1.5",
    "null",
    "\"lrp\"",
    "\"mtlrp\"",
    "[4096]",
    "[4096, 4096, 4096]",
    "{}",
];

const META_KEYS: [&str; 10] = [
    "format_version",
    "method",
    "n_inputs",
    "n_gates",
    "state_dim",
    "phi_pre",
    "normalization",
    "epochs",
    "record_checksum",
    "restart_final_losses",
];

#[test]
fn edited_checkpoint_metadata_is_loaded_or_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data.npz");
    valid_npz_file(&data);
    let ckpt = dir.path().join("ckpt");
    let config = shipped_config();
    assert_cmd::Command::cargo_bin("mtlrp")
        .unwrap()
        .args(["train", "--epochs", "1", "--config"])
        .arg(&config)
        .arg("--data")
        .arg(&data)
        .arg("--out")
        .arg(&ckpt)
        .assert()
        .success();
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ckpt.join("meta.json")).unwrap()).unwrap();
    let device = mtlrp_model::ndarray_device();
    let edits = proptest::collection::vec((0..META_KEYS.len(), 0..JSON_VALUES.len()), 1..4);
    let copy = dir.path().join("edited-ckpt");
    let write = |_: &Path, edits: &Vec<(usize, usize)>| {
        let _ = std::fs::remove_dir_all(&copy);
        std::fs::create_dir(&copy).unwrap();
        for file in ["encoder.bpk", "config.json"] {
            std::fs::copy(ckpt.join(file), copy.join(file)).unwrap();
        }
        let mut edited = meta.clone();
        for &(k, v) in edits {
            edited[META_KEYS[k]] = serde_json::from_str(JSON_VALUES[v]).unwrap();
        }
        std::fs::write(copy.join("meta.json"), edited.to_string()).unwrap();
    };
    let read = |_: &Path| checkpoint::load(&copy, &device).map(|_| ()).map_err(|e| e.to_string());
    fuzz("edited meta.json", "edited-ckpt", edits, write, read);
}

fn valid_npz_file(path: &Path) {
    std::fs::write(path, valid_npz()).unwrap();
}
