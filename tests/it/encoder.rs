//! Training encoders on simulator data: the gate finds the tasks (§5.2), the task-coherence
//! ablation shows the paper's pattern, and checkpoints reload bit for bit in another process.

use crate::common::{self, copy_dir, load_config, mtlrp, mtlrp_ok, random_data};

use mtlrp::config::{Config, EncoderKind};
use mtlrp::dataset::Dataset;
use mtlrp::representation::inspect::{gate_report, GateReport};
use mtlrp::representation::learned::LearnedEncoder;
use mtlrp::representation::training::{meta_for, save_trained, train_encoder};
use mtlrp::representation::EncoderInput;
use mtlrp_model::{ndarray_device, Silent, TaskCoherence};
use std::path::Path;

/// Random-exploration data, `episodes_per_task` episodes per task (40: 8 000 rows with two cars).
fn random_rounds(cfg: &Config, episodes_per_task: usize) -> Dataset {
    random_data(&cfg.env, 1.0, episodes_per_task, 1)
}

fn gates_after_training(cfg: &Config, data: &Dataset) -> GateReport {
    let trained = train_encoder(cfg, EncoderKind::Mtlrp, data, 3, &ndarray_device(), &mut Silent).unwrap();
    let (_, chi) = trained.best.encoder.encode(data.observations.as_slice().unwrap(), 1000);
    let chi = ndarray::Array2::from_shape_vec((data.len(), cfg.model.gates), chi).unwrap();
    gate_report(&chi, data.tasks().unwrap().as_slice().unwrap())
}

#[test]
fn mtlrp_gate_finds_the_tasks_of_the_two_car_static_scenario() {
    let cfg = load_config("two-cars-static.toml");
    let data = random_rounds(&cfg, 40);
    assert_eq!(data.len(), 8000);
    let r = gates_after_training(&cfg, &data);
    assert!(r.metrics.purity >= 0.95, "{r:?}");
    assert!(r.metrics.mean_entropy_nats <= 0.1, "{r:?}");
}

#[test]
fn task_coherence_ablation_shows_the_papers_pattern() {
    let mut cfg = load_config("two-cars-static.toml");
    let data = random_rounds(&cfg, 40);
    let mut run = |tc: TaskCoherence| {
        cfg.loss.task_coherence = tc;
        gates_after_training(&cfg, &data).metrics
    };
    // Without task coherence nothing makes χ decide: high entropy, gates mixed across tasks.
    let none = run(TaskCoherence::None);
    assert!(none.mean_entropy_nats > 0.5 && none.nmi < 0.6, "none: {none:?}");
    // Separation alone pushes every episode to its own gate: every gate unit is used.
    let separation = run(TaskCoherence::Separation);
    assert_eq!(separation.gates_used, 5, "separation: {separation:?}");
    assert!(separation.nmi < 0.6, "separation: {separation:?}");
    // Consistency alone already finds the tasks.
    let consistency = run(TaskCoherence::Consistency);
    assert!(consistency.purity >= 0.95 && consistency.mean_entropy_nats <= 0.1, "consistency: {consistency:?}");
}

#[test]
fn a_checkpoint_loaded_in_another_process_gives_identical_states() {
    let mut cfg = load_config("two-cars-dynamic.toml");
    (cfg.train.epochs, cfg.train.min_steps, cfg.train.restarts) = (2, 0, 1);
    let data = random_rounds(&cfg, 3);
    let dir = tempfile::tempdir().unwrap();
    let data_path = dir.path().join("d.npz");
    data.write_npz(&data_path).unwrap();
    for method in [EncoderKind::Mtlrp, EncoderKind::Lrp] {
        let trained = train_encoder(&cfg, method, &data, 5, &ndarray_device(), &mut Silent).unwrap();
        let ckpt = dir.path().join(format!("{method:?}"));
        save_trained(&ckpt, &trained, &meta_for(&trained, method, &data, 5), &cfg).unwrap();
        let (states, chi) = trained.best.encoder.encode(data.observations.as_slice().unwrap(), 64);
        let out = dir.path().join("states.npz");
        mtlrp()
            .args(["encode", "--encoder"])
            .arg(&ckpt)
            .arg("--data")
            .arg(&data_path)
            .arg("--out")
            .arg(&out)
            .assert()
            .success();
        let mut npz = ndarray_npy::NpzReader::new(std::fs::File::open(&out).unwrap()).unwrap();
        let loaded: ndarray::Array2<f32> = npz.by_name("states").unwrap();
        let loaded_chi: ndarray::Array2<f32> = npz.by_name("gates").unwrap();
        assert_eq!(loaded.as_slice().unwrap(), &states[..], "{method:?}: states");
        assert_eq!(loaded_chi.as_slice().unwrap(), &chi[..], "{method:?}: gates");
        // And in this process, through the checkpoint loader.
        let reloaded = LearnedEncoder::load(&ckpt, &ndarray_device()).unwrap();
        let (s2, _) = reloaded.states_and_gates(EncoderInput::of_dataset(&data)).unwrap();
        assert_eq!(s2.as_slice().unwrap(), &states[..]);
    }
}

#[test]
fn bad_checkpoints_are_refused_with_exit_code_2() {
    let mut cfg = load_config("two-cars-static.toml");
    (cfg.train.epochs, cfg.train.min_steps, cfg.train.restarts) = (1, 0, 1);
    let data = random_rounds(&cfg, 2);
    let dir = tempfile::tempdir().unwrap();
    let data_path = dir.path().join("d.npz");
    data.write_npz(&data_path).unwrap();
    let trained = train_encoder(&cfg, EncoderKind::Mtlrp, &data, 1, &ndarray_device(), &mut Silent).unwrap();
    let meta = meta_for(&trained, EncoderKind::Mtlrp, &data, 1);
    let fresh = |name: &str| {
        let p = dir.path().join(name);
        save_trained(&p, &trained, &meta, &cfg).unwrap();
        p
    };
    let truncated = fresh("truncated");
    let record = truncated.join("encoder.bpk");
    let bytes = std::fs::read(&record).unwrap();
    std::fs::write(&record, &bytes[..bytes.len() / 2]).unwrap();
    // One weight's byte changed: the record still parses, so only the checksum can tell.
    let flipped = fresh("flipped");
    let mut bytes = std::fs::read(flipped.join("encoder.bpk")).unwrap();
    let last = bytes.len() - 3;
    bytes[last] ^= 0x40;
    std::fs::write(flipped.join("encoder.bpk"), &bytes).unwrap();
    let version = fresh("version");
    let text = std::fs::read_to_string(version.join("meta.json"))
        .unwrap()
        .replace("\"format_version\": 1", "\"format_version\": 99");
    std::fs::write(version.join("meta.json"), text).unwrap();
    let shape = fresh("shape");
    let text = std::fs::read_to_string(shape.join("meta.json")).unwrap().replace("\"n_gates\": 5", "\"n_gates\": 3");
    std::fs::write(shape.join("meta.json"), text).unwrap();
    let huge = fresh("huge");
    let text =
        std::fs::read_to_string(huge.join("meta.json")).unwrap().replace("\"n_gates\": 5", "\"n_gates\": 1000000000");
    std::fs::write(huge.join("meta.json"), text).unwrap();
    for (ckpt, expected) in [
        (truncated, "encoder.bpk"),
        (flipped, "does not match the checksum in meta.json"),
        (version, "format version 99"),
        (shape, "encoder.bpk does not hold"),
        (huge, "shapes out of range"),
        (dir.path().join("missing"), "not a checkpoint folder"),
    ] {
        let out = mtlrp().args(["loss", "--encoder"]).arg(&ckpt).arg("--data").arg(&data_path).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}: {stderr}", ckpt.display());
        assert!(stderr.contains(expected) && stderr.contains(&*ckpt.to_string_lossy()), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}

/// A checkpoint trained for two epochs on every other backend built (flex, wgpu) encodes
/// alike in new processes on that backend and on ndarray.
#[cfg(any(feature = "flex", feature = "wgpu"))]
#[test]
fn a_checkpoint_trained_on_another_backend_loads_on_ndarray() {
    let cfg = load_config("two-cars-static.toml");
    let data = random_rounds(&cfg, 3);
    let dir = tempfile::tempdir().unwrap();
    let (data_path, config) = (dir.path().join("d.npz"), dir.path().join("small.toml"));
    data.write_npz(&data_path).unwrap();
    // Two epochs exactly: no step budget, one restart (wgpu may run on a CPU device in CI).
    std::fs::write(&config, "[train]\nmin_steps = 0\nrestarts = 1\n").unwrap();
    let (data_arg, config_arg) = (data_path.to_str().unwrap(), config.to_str().unwrap());
    for backend in common::other_backends().into_iter().map(|b| b.name()) {
        let ckpt = dir.path().join(format!("ckpt-{backend}"));
        let ckpt_arg = ckpt.to_str().unwrap();
        let train = ["train", "--config", config_arg, "--data", data_arg, "--out", ckpt_arg, "--epochs", "2"];
        mtlrp_ok(&[&train[..], &["--backend", backend]].concat());
        let states = |on: &str| -> Vec<f32> {
            let out = dir.path().join(format!("{backend}-on-{on}.npz"));
            let out_arg = out.to_str().unwrap();
            mtlrp_ok(&["encode", "--encoder", ckpt_arg, "--data", data_arg, "--out", out_arg, "--backend", on]);
            let mut npz = ndarray_npy::NpzReader::new(std::fs::File::open(&out).unwrap()).unwrap();
            let states: ndarray::Array2<f32> = npz.by_name("states").unwrap();
            states.into_raw_vec_and_offset().0
        };
        let (own, ndarray) = (states(backend), states("ndarray"));
        let diff: f64 = own.iter().zip(&ndarray).map(|(a, b)| (*a as f64 - *b as f64).powi(2)).sum::<f64>().sqrt();
        let norm: f64 = own.iter().map(|a| (*a as f64).powi(2)).sum::<f64>().sqrt();
        eprintln!("trained on {backend}: states on {backend} vs ndarray, relative difference {:.2e}", diff / norm);
        assert!(norm > 0.0 && diff / norm <= 1e-4, "{backend} vs ndarray states: relative difference {}", diff / norm);
    }
}

/// Fig. 6 draws φ's weights on the pixels: `inspect` writes it for a linear φ_pre (G · W₁ᵀ)
/// and leaves it out for one with a ReLU.
#[test]
fn inspect_draws_fig6_only_where_phi_is_linear() {
    let mut cfg = load_config("two-cars-static.toml");
    (cfg.train.epochs, cfg.train.min_steps, cfg.train.restarts) = (1, 0, 1);
    let data = random_rounds(&cfg, 2);
    let dir = tempfile::tempdir().unwrap();
    for (widths, drawn) in [(vec![8], true), (vec![8, 4], false)] {
        cfg.model.phi_pre = widths.clone();
        let trained = train_encoder(&cfg, EncoderKind::Mtlrp, &data, 1, &ndarray_device(), &mut Silent).unwrap();
        let ckpt = dir.path().join(format!("ckpt-{}", widths.len()));
        save_trained(&ckpt, &trained, &meta_for(&trained, EncoderKind::Mtlrp, &data, 1), &cfg).unwrap();
        let encoder = LearnedEncoder::load(&ckpt, &ndarray_device()).unwrap();
        assert_eq!(encoder.checkpoint.meta.phi_pre, widths, "meta.json keeps φ_pre");
        let out = dir.path().join(format!("inspect-{}", widths.len()));
        let written = mtlrp::representation::inspect::inspect(&encoder, &data, &out).unwrap().written;
        let fig6 = out.join("fig6-weights.png");
        assert_eq!(written.contains(&fig6), drawn, "{widths:?}: {written:?}");
        assert_eq!(fig6.exists(), drawn, "{widths:?}");
        assert!(out.join("fig4-states.png").exists() && out.join("gates.json").exists());
        // Judged per task: two tasks, each with the one uncontrolled car's score, and the minimum.
        let gates: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("gates.json")).unwrap()).unwrap();
        let per_task = gates["per_task"].as_array().unwrap();
        assert_eq!(per_task.len(), 2, "{gates}");
        assert!(
            per_task.iter().all(|t| t["distractor_r2"].as_array().unwrap().len() == 1 && t["rows"] == 200),
            "{gates}"
        );
        let r2: Vec<f64> = per_task.iter().map(|t| t["position_r2"].as_f64().unwrap()).collect();
        assert_eq!(gates["min_position_r2"].as_f64().unwrap(), r2[0].min(r2[1]));
        assert!((gates["position_r2"].as_f64().unwrap() - (r2[0] + r2[1]) / 2.0).abs() < 1e-12);
        // srl-zoo's scores per task: a KNN-MSE, and one GTC in [0, 1] per position column.
        for t in per_task {
            let gtc: Vec<f64> = t["gtc"].as_array().unwrap().iter().map(|g| g.as_f64().unwrap()).collect();
            assert!(gtc.len() == 2 && gtc.iter().all(|g| (0.0..=1.0).contains(g)), "{t}");
            assert!((t["gtc_mean"].as_f64().unwrap() - (gtc[0] + gtc[1]) / 2.0).abs() < 1e-12, "{t}");
            assert!(t["knn_mse"].as_f64().unwrap() >= 0.0, "{t}");
        }
    }
}

/// `mtlrp loss` on the data an encoder was trained on (nothing held out) gives the final loss
/// that training kept the restart by, as `meta.json` records it.
#[test]
fn loss_on_the_training_data_is_the_recorded_final_loss() {
    let cfg = load_config("two-cars-static.toml");
    let data = random_rounds(&cfg, 3);
    let dir = tempfile::tempdir().unwrap();
    let (data_path, ckpt, config) = (dir.path().join("d.npz"), dir.path().join("ckpt"), dir.path().join("c.toml"));
    data.write_npz(&data_path).unwrap();
    std::fs::write(&config, "[train]\nepochs = 2\nmin_steps = 0\nrestarts = 2\nvalidation_fraction = 0.0\n").unwrap();
    let (c, d, k) = (config.to_str().unwrap(), data_path.to_str().unwrap(), ckpt.to_str().unwrap());
    mtlrp_ok(&["train", "--config", c, "--data", d, "--out", k, "--seed", "7"]);
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ckpt.join("meta.json")).unwrap()).unwrap();
    let recorded = meta["final_loss"].as_f64().unwrap();
    let losses = meta["restart_final_losses"].as_array().unwrap();
    assert_eq!(losses.len(), 2);
    assert_eq!(losses[meta["restart"].as_u64().unwrap() as usize].as_f64().unwrap(), recorded);
    let out = mtlrp().args(["loss", "--encoder", k, "--data", d]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let total = report["weighted_total"].as_f64().unwrap();
    // One training path: the same numbers, bit for bit.
    assert_eq!(total, recorded, "loss against meta.json's final_loss");
    assert_eq!(report["seed"], 7);
    // Weighted and unweighted terms named as such: ω · term each, summing to the total.
    let term = |kind: &str, name: &str| report[kind][name].as_f64().unwrap();
    let mut sum = 0.0;
    for name in mtlrp_model::TERM_NAMES {
        let weighted = term("weights", name) * term("unweighted", name);
        assert!((term("weighted", name) - weighted).abs() <= 1e-12 * weighted.abs().max(1.0), "{name}");
        sum += weighted;
    }
    assert!((sum - total).abs() <= 1e-5 * total.abs(), "Σ ω·term {sum} against the weighted total {total}");
    assert_eq!(term("weights", "l1"), 0.001, "the L1 weight, on Σ|φ| (unweighted l1 ≫ 1)");
    let log = std::fs::read_to_string(ckpt.join("train_log.csv")).unwrap();
    let header: Vec<&str> = log.lines().next().unwrap().split(',').collect();
    assert!(header.contains(&"train_l1_unweighted") && header.contains(&"train_total_weighted"), "{header:?}");
    assert!(header.contains(&"validation_total_weighted"), "{header:?}");
}

/// `train --out` never loses the user's files: an existing checkpoint is replaced only with
/// `--force`, and a file or a folder holding anything else is refused (exit 2) before training.
#[test]
fn train_refuses_to_overwrite_what_is_not_its_own() {
    let cfg = load_config("two-cars-static.toml");
    let dir = tempfile::tempdir().unwrap();
    let (data_path, config) = (dir.path().join("d.npz"), dir.path().join("c.toml"));
    random_rounds(&cfg, 2).write_npz(&data_path).unwrap();
    std::fs::write(&config, "[train]\nepochs = 1\nmin_steps = 0\nrestarts = 1\n").unwrap();
    let (c, d) = (config.to_str().unwrap(), data_path.to_str().unwrap());
    let train = |out: &Path, force: bool| {
        let mut cmd = mtlrp();
        cmd.args(["train", "--config", c, "--data", d, "--out"]).arg(out);
        if force {
            cmd.arg("--force");
        }
        cmd.output().unwrap()
    };
    let refused = |out: &Path, force: bool, says: &str| {
        let run = train(out, force);
        assert_eq!(run.status.code(), Some(2), "{}", out.display());
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(stderr.contains(says), "{stderr}");
    };

    let ckpt = dir.path().join("ckpt");
    assert!(train(&ckpt, false).status.success());
    let first = std::fs::read(ckpt.join("encoder.bpk")).unwrap();
    refused(&ckpt, false, "holds a checkpoint already; --force replaces it");
    assert_eq!(std::fs::read(ckpt.join("encoder.bpk")).unwrap(), first, "untouched without --force");
    assert!(train(&ckpt, true).status.success(), "--force replaces a checkpoint");

    let mine = dir.path().join("my-results");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "mine").unwrap();
    refused(&mine, true, "holds \"notes.txt\", which is not a checkpoint's file");
    assert_eq!(std::fs::read_to_string(mine.join("notes.txt")).unwrap(), "mine");

    let before = std::fs::read(&data_path).unwrap();
    refused(&data_path, true, "is a file");
    assert_eq!(std::fs::read(&data_path).unwrap(), before, "--out = --data leaves the data alone");
    let hidden: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "nothing left behind: {hidden:?}");
}

/// `train` stopped by Ctrl-C (SIGINT) keeps the checkpoint of its last finished epoch, and
/// `--resume` continues it to the weights, losses and log of a training never stopped.
#[test]
fn a_training_stopped_with_ctrl_c_resumes_to_the_weights_of_an_uninterrupted_one() {
    let cfg = load_config("two-cars-static.toml");
    let dir = tempfile::tempdir().unwrap();
    let (data_path, config) = (dir.path().join("d.npz"), dir.path().join("c.toml"));
    random_rounds(&cfg, 3).write_npz(&data_path).unwrap();
    // Long enough (several seconds here) that the signal lands mid-training.
    std::fs::write(&config, "[train]\nepochs = 150\nmin_steps = 0\nrestarts = 2\n").unwrap();
    let args = |out: &Path| -> Vec<String> {
        let (c, d, o) = (config.to_str().unwrap(), data_path.to_str().unwrap(), out.to_str().unwrap());
        ["train", "--config", c, "--data", d, "--out", o].map(String::from).to_vec()
    };
    let (whole, stopped) = (dir.path().join("whole"), dir.path().join("stopped"));
    mtlrp_ok(&args(&whole).iter().map(String::as_str).collect::<Vec<_>>());

    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_mtlrp")).args(args(&stopped)).spawn().unwrap();
    while !stopped.join("meta.json").exists() {
        assert!(child.try_wait().unwrap().is_none(), "train ended before writing its first epoch");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let interrupt = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(interrupt.success());
    assert_eq!(child.wait().unwrap().code(), Some(130), "a stop on request exits 130");
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(stopped.join("meta.json")).unwrap()).unwrap();
    let done = meta["epochs"].as_u64().unwrap();
    assert!(meta["unfinished"]["planned_epochs"] == 150 && (1..150).contains(&done), "{meta}");
    assert!(stopped.join("resume").is_dir());
    // Without --resume the stopped training is not overwritten.
    let refused = mtlrp().args(args(&stopped)).output().unwrap();
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--resume"));
    // A training stopped by an mtlrp from before `train.final_lr` ran at a constant rate: it is
    // not resumed under today's falling one.
    let old = dir.path().join("old");
    copy_dir(&stopped, &old);
    let key_path = old.join("resume/resume.json");
    let mut key: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&key_path).unwrap()).unwrap();
    key["config"]["train"].as_object_mut().unwrap().remove("final_lr").expect("resume.json has train.final_lr");
    std::fs::write(&key_path, key.to_string()).unwrap();
    let old_refused = mtlrp().args([args(&old), vec!["--resume".into()]].concat()).output().unwrap();
    assert_eq!(old_refused.status.code(), Some(2));
    let message = String::from_utf8_lossy(&old_refused.stderr);
    assert!(message.contains("another config (keys train.final_lr)"), "{message}");

    mtlrp_ok(&[args(&stopped), vec!["--resume".into()]].concat().iter().map(String::as_str).collect::<Vec<_>>());
    assert!(!stopped.join("resume").exists(), "a finished checkpoint keeps no resume state");
    let load = |p: &Path| mtlrp::representation::checkpoint::load(p, &ndarray_device()).unwrap();
    let (a, b) = (load(&whole), load(&stopped));
    let weights =
        |c: &mtlrp::representation::checkpoint::Checkpoint| mtlrp_model::f32_values(c.encoder.fused_weights());
    assert_eq!(weights(&a), weights(&b), "resumed after epoch {done}: the same weights, bit for bit");
    assert_eq!(a.meta.restart_final_losses, b.meta.restart_final_losses);
    assert_eq!((a.meta.epochs, a.meta.steps, a.meta.restart), (b.meta.epochs, b.meta.steps, b.meta.restart));
    // The logs agree in every column but the seconds.
    let without_seconds = |p: &Path| -> Vec<String> {
        let log = std::fs::read_to_string(p.join("train_log.csv")).unwrap();
        log.lines().map(|l| l.split(',').enumerate().filter(|(i, _)| *i != 3).map(|(_, v)| v).collect()).collect()
    };
    assert_eq!(without_seconds(&whole), without_seconds(&stopped));
}
