//! The case groups added for the bounds, the ground truth, checkpoints' own files, damaged
//! experiment state and sweeps (issue 15). Each returns cases for the table of `bad_input.rs`.

use ndarray::{Array1, Array2};
use ndarray_npy::NpzWriter;
use serde_json::Value;
use std::path::{Path, PathBuf};

use super::{s, Case};
use crate::common::{copy_dir, load_config, mtlrp, random_data};

fn path_arg(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

/// A config file per value out of its bound, in f32 or repeated: `collect --config FILE`
/// must name the file and the key before it collects anything.
pub fn config_cases(d: &Path, out: &Path) -> Vec<Case> {
    let configs: &[(&str, &str, &str)] = &[
        ("episodes-u64.toml", "[collect]\nepisodes_per_task = 9223372036854775807\n", "collect.episodes_per_task"),
        ("episodes-1e12.toml", "[collect]\nepisodes_per_task = 1000000000000\n", "collect.episodes_per_task"),
        ("steps-1e9.toml", "[env]\nepisode_steps = 1000000000\n", "env.episode_steps"),
        ("steps-1.toml", "[env]\nepisode_steps = 1\n", "env.episode_steps"),
        ("rows.toml", "[env]\nepisode_steps = 100000\n[collect]\nepisodes_per_task = 1000\n", "rows in all"),
        ("exp-episodes.toml", "[experiment]\nepisodes_per_task = 1000000000000\n", "experiment.episodes_per_task"),
        ("exp-rows.toml", "[env]\nepisode_steps = 50000\n[experiment]\nepisodes_per_task = 100\n", "rows in all"),
        ("epochs-1e9.toml", "[train]\nepochs = 1000000000\n", "train.epochs"),
        ("min-steps.toml", "[train]\nmin_steps = 1000000000000\n", "train.min_steps"),
        ("restarts-0.toml", "[train]\nrestarts = 0\n", "train.restarts"),
        ("restarts-1000.toml", "[train]\nrestarts = 1000\n", "train.restarts"),
        ("adam-epsilon-f32.toml", "[train]\nadam_epsilon = 1e-50\n", "train.adam_epsilon"),
        ("adam-epsilon-0.toml", "[train]\nadam_epsilon = 0.0\n", "train.adam_epsilon"),
        ("lr-huge.toml", "[train]\nlr = 1e300\n", "train.lr"),
        ("lr-nan.toml", "[train]\nlr = nan\n", "train.lr"),
        ("lr-f32.toml", "[train]\nlr = 1e-60\n", "train.lr"),
        ("batch-huge.toml", "[train]\nbatch_size = 1000000\n", "train.batch_size"),
        ("validation-1.toml", "[train]\nvalidation_fraction = 1.0\n", "train.validation_fraction"),
        ("crash-huge.toml", "[env]\ncrash_reward = 1e300\n", "env.crash_reward"),
        ("crash-inf.toml", "[env]\ncrash_reward = -inf\n", "env.crash_reward"),
        ("weight-negative.toml", "[loss]\ntemporal = -100.0\n", "loss.temporal"),
        ("weight-huge.toml", "[loss]\ncausality = 1e300\n", "loss.causality"),
        ("weight-nan.toml", "[loss]\nl1 = nan\n", "loss.l1"),
        ("coherence-weight.toml", "[loss]\ntask_coherence_weight = -1.0\n", "loss.task_coherence_weight"),
        ("k-0.toml", "[rl]\nk = 0\n", "rl.k"),
        ("k-1e9.toml", "[rl]\nk = 1000000000\n", "rl.k"),
        ("prototypes-0.toml", "[rl]\nn_prototypes = 0\n", "rl.n_prototypes"),
        ("prototypes-1e9.toml", "[rl]\nn_prototypes = 1000000000\n", "rl.n_prototypes"),
        ("sweeps-1e12.toml", "[rl]\nmax_sweeps = 1000000000000\n", "rl.max_sweeps"),
        ("tolerance-0.toml", "[rl]\ntolerance = 0.0\n", "rl.tolerance"),
        ("prior-negative.toml", "[rl]\nprior_weight = -1.0\n", "rl.prior_weight"),
        ("grid-0.toml", "[rl]\ngrid_size = 0\n", "rl.grid_size"),
        ("test-episodes.toml", "[rl]\ntest_episodes_per_task = 1000000000000\n", "rl.test_episodes_per_task"),
        ("final-episodes.toml", "[rl]\nfinal_test_episodes_per_task = 1000000\n", "rl.final_test_episodes_per_task"),
        ("pca-0.toml", "[rl]\npca_components = 0\n", "rl.pca_components"),
        ("pca-huge.toml", "[rl]\npca_components = 1000000\n", "rl.pca_components"),
        ("repetitions.toml", "[experiment]\nrepetitions = 1000000\n", "experiment.repetitions"),
        ("retrain-0.toml", "[experiment]\nretrain_every = 0\n", "experiment.retrain_every"),
        ("threads.toml", "[experiment]\nthreads = 1000000\n", "experiment.threads"),
        ("no-methods.toml", "[experiment]\nmethods = []\n", "experiment.methods"),
        ("methods-twice.toml", "[experiment]\nmethods = [\"raw\", \"lrp-4\", \"raw\"]\n", "experiment.methods"),
        ("methods-alias.toml", "[experiment]\nmethods = [\"mtlrp\", \"mtlrp-both\"]\n", "experiment.methods"),
        ("lrp-dim.toml", "[experiment]\nmethods = [\"lrp-1000\"]\n", "lrp-1000\": M must be 1..="),
        ("state-dim-0.toml", "[model]\nstate_dim = 0\n", "model.state_dim"),
        ("state-dim-1000.toml", "[model]\nstate_dim = 1000\n", "model.state_dim"),
        ("lrp-state-dim.toml", "[model]\nlrp_state_dim = 0\n", "model.lrp_state_dim"),
        ("gates-1000.toml", "[model]\ngates = 1000\n", "model.gates"),
        ("phi-layers.toml", "[model]\nphi_pre = [8, 8, 8, 8, 8]\n", "model.phi_pre"),
        ("phi-wide.toml", "[model]\nphi_pre = [1000000]\n", "model.phi_pre"),
        ("image-size.toml", "[env]\nimage_size = 2\n", "env.image_size"),
        ("render-scale.toml", "[env]\nrender_scale = 0\n", "env.render_scale"),
        ("car-radius.toml", "[env]\ncar_radius = 0.3\n", "env.car_radius"),
        ("lane-spacing.toml", "[env]\nlane_spacing = 0.0\n", "env.lane_spacing"),
        ("margin.toml", "[env]\ntrack_margin = -0.1\n", "env.track_margin"),
        ("cue-patch.toml", "[env]\ncue_patch = 100\n", "env.cue_patch"),
        ("colours.toml", "[env]\nn_cars = 4\ncar_colours = [[1.0, 0.0, 0.0]]\n", "env.car_colours"),
        ("velocity-negative.toml", "[env]\nvelocities = [-0.01, 0.02]\n", "env.velocities"),
        ("velocity-nan.toml", "[env]\nvelocities = [nan]\n", "env.velocities"),
        ("noise-negative.toml", "[env]\nvelocity_noise = -0.1\n", "env.velocity_noise"),
        ("track-colour.toml", "[env]\ntrack_colour = [0.5, nan, 0.5]\n", "env.track_colour"),
        ("radius.toml", "[[env.track.corners]]\nradius = 0.0\n[[env.track.corners]]\nradius = 0.1\n[[env.track.corners]]\nradius = 0.1\n[[env.track.corners]]\nradius = 0.1\n", "env.track.corners[0]"),
    ];
    configs
        .iter()
        .map(|&(name, body, key)| {
            std::fs::write(d.join(name), body).unwrap();
            let args = vec![s("collect"), s("--config"), path_arg(&d.join(name)), s("--out"), path_arg(out)];
            Case { name: s(name), args, expect: vec![s(name), s(key)] }
        })
        .collect()
}

/// Writes arrays into an `.npz` as numpy would, without the library's own writer (which
/// cannot write what it refuses to read).
fn write_raw_npz(path: &Path, dataset: &mtlrp::dataset::Dataset, starts: Array1<i64>) {
    let mut npz = NpzWriter::new(std::fs::File::create(path).unwrap());
    npz.add_array("observations", &dataset.observations).unwrap();
    npz.add_array("actions", &dataset.actions).unwrap();
    npz.add_array("rewards", &dataset.rewards).unwrap();
    npz.add_array("episode_starts", &starts).unwrap();
    npz.finish().unwrap();
}

/// Datasets whose ground truth or episode marks are wrong: `train` refuses them as it reads.
pub fn dataset_cases(d: &Path, config: &str, out: &Path) -> Vec<Case> {
    let good = random_data(&load_config("two-cars-static.toml").env, 0.3, 1, 7);
    let n = good.len();
    let mut cases = Vec::new();
    let mut add = |name: &str, data: mtlrp::dataset::Dataset, expect: &[&str]| {
        let file = d.join(format!("{name}.npz"));
        data.write_npz(&file).unwrap();
        cases.push(train_case(name, &file, config, out, expect));
    };
    let with = |f: &dyn Fn(&mut mtlrp::dataset::GroundTruthArrays)| {
        let mut data = good.clone();
        f(data.ground_truth.as_mut().unwrap());
        data
    };
    add(
        "nan-position",
        with(&|gt| gt.positions.as_mut().unwrap()[[3, 1]] = f32::NAN),
        &["positions", "row 3", "non-finite"],
    );
    add("inf-progress", with(&|gt| gt.progress.as_mut().unwrap()[5] = f32::INFINITY), &["progress", "row 5"]);
    add(
        "nan-distractor",
        with(&|gt| gt.distractors.as_mut().unwrap()[[9, 0]] = f32::NAN),
        &["distractor_positions", "row 9"],
    );
    add("task-negative", with(&|gt| gt.tasks.as_mut().unwrap()[2] = -1), &["tasks", "row 2", "-1"]);
    add("task-huge", with(&|gt| gt.tasks.as_mut().unwrap()[4] = 1 << 40), &["tasks", "row 4"]);
    add("positions-shape", with(&|gt| gt.positions = Some(Array2::zeros((n, 65)))), &["positions", "expected ["]);
    add("tasks-short", with(&|gt| gt.tasks = Some(Array1::zeros(n - 1))), &["tasks", "rows"]);
    add("progress-short", with(&|gt| gt.progress = Some(Array1::zeros(3))), &["progress", "rows"]);
    add("distractors-odd", with(&|gt| gt.distractors = Some(Array2::zeros((n, 3)))), &["distractor_positions", "2k"]);
    let mut nan_reward = good.clone();
    nan_reward.rewards[6] = f32::NAN;
    add("nan-reward", nan_reward, &["rewards", "row 6"]);
    let mut negative_action = good.clone();
    negative_action.actions[1] = -3;
    add("negative-action", negative_action, &["actions", "row 1"]);
    let one_transition = mtlrp::dataset::Dataset {
        observations: good.observations.slice(ndarray::s![..2, ..]).to_owned(),
        actions: good.actions.slice(ndarray::s![..2]).to_owned(),
        rewards: good.rewards.slice(ndarray::s![..2]).to_owned(),
        episode_starts: good.episode_starts.slice(ndarray::s![..2]).to_owned(),
        ground_truth: None,
        scenario: None,
    };
    add("one-transition", one_transition, &["one-transition.npz"]);

    let mut starts: Array1<i64> = good.episode_starts.mapv(i64::from);
    starts[10] = 2;
    let file = d.join("starts-2.npz");
    write_raw_npz(&file, &good, starts);
    cases.push(train_case("starts-2", &file, config, out, &["episode_starts", "row 10", "0 or 1"]));
    cases
}

fn train_case(name: &str, data: &Path, config: &str, out: &Path, expect: &[&str]) -> Case {
    let args = vec![s("train"), s("--config"), s(config), s("--data"), path_arg(data), s("--out"), path_arg(out)];
    let file = data.file_name().unwrap().to_string_lossy().into_owned();
    Case { name: s(name), args, expect: std::iter::once(file).chain(expect.iter().map(|e| s(e))).collect() }
}

fn edit_json(path: &Path, edit: impl FnOnce(&mut Value)) {
    let mut value: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    edit(&mut value);
    std::fs::write(path, serde_json::to_string_pretty(&value).unwrap()).unwrap();
}

/// Checkpoints whose `meta.json`, `config.json` or record were edited or damaged: `encode`
/// refuses them before it allocates an encoder.
pub fn checkpoint_cases(d: &Path, ckpt: &Path, data: &Path, out: &Path) -> Vec<Case> {
    type Damage = Box<dyn Fn(&Path)>;
    let meta = |edit: fn(&mut Value)| -> Damage { Box::new(move |c: &Path| edit_json(&c.join("meta.json"), edit)) };
    let config = |edit: fn(&mut Value)| -> Damage { Box::new(move |c: &Path| edit_json(&c.join("config.json"), edit)) };
    let damages: Vec<(&str, Damage, Vec<&str>)> = vec![
        (
            "ckpt-huge",
            meta(|m| {
                m["n_inputs"] = (1u64 << 20).into();
                m["phi_pre"] = serde_json::json!([4096]);
            }),
            vec!["meta.json", "weights"],
        ),
        ("ckpt-inputs", meta(|m| m["n_inputs"] = (1u64 << 40).into()), vec!["meta.json", "n_inputs"]),
        ("ckpt-gates", meta(|m| m["n_gates"] = 0.into()), vec!["meta.json", "n_gates 0"]),
        ("ckpt-state-dim", meta(|m| m["state_dim"] = 100000.into()), vec!["meta.json", "state_dim"]),
        (
            "ckpt-std",
            meta(|m| m["normalization"]["global_std"] = (-1.0).into()),
            vec!["meta.json", "normalization.global_std"],
        ),
        ("ckpt-version", meta(|m| m["format_version"] = 99.into()), vec!["format version 99"]),
        ("ckpt-method", meta(|m| m["method"] = "cnn".into()), vec!["meta.json", "cnn"]),
        ("ckpt-lrp-gates", meta(|m| m["method"] = "lrp".into()), vec!["meta.json", "LRP"]),
        ("ckpt-unknown-key", meta(|m| m["colour"] = "red".into()), vec!["meta.json", "colour"]),
        ("ckpt-config-value", config(|c| c["model"]["gates"] = 0.into()), vec!["config.json", "model.gates"]),
        (
            "ckpt-config-f32",
            config(|c| c["train"]["adam_epsilon"] = 1e-50.into()),
            vec!["config.json", "train.adam_epsilon"],
        ),
        ("ckpt-config-key", config(|c| c["env"]["speed"] = 1.into()), vec!["config.json", "speed"]),
        ("ckpt-no-meta", Box::new(|c: &Path| std::fs::remove_file(c.join("meta.json")).unwrap()), vec!["meta.json"]),
        (
            "ckpt-meta-text",
            Box::new(|c: &Path| std::fs::write(c.join("meta.json"), "{ not json").unwrap()),
            vec!["meta.json", "JSON"],
        ),
        (
            "ckpt-no-record",
            Box::new(|c: &Path| std::fs::remove_file(c.join("encoder.bpk")).unwrap()),
            vec!["encoder.bpk"],
        ),
        (
            "ckpt-record-byte",
            Box::new(|c: &Path| flip_last_byte(&c.join("encoder.bpk"))),
            vec!["encoder.bpk", "checksum"],
        ),
    ];
    damages
        .into_iter()
        .map(|(name, damage, expect)| {
            let copy = d.join(name);
            copy_dir(ckpt, &copy);
            damage(&copy);
            let args = vec![
                s("encode"),
                s("--encoder"),
                path_arg(&copy),
                s("--data"),
                path_arg(data),
                s("--out"),
                path_arg(out),
            ];
            Case { name: s(name), args, expect: std::iter::once(s(name)).chain(expect.into_iter().map(s)).collect() }
        })
        .collect()
}

fn flip_last_byte(path: &Path) {
    let mut bytes = std::fs::read(path).unwrap();
    *bytes.last_mut().unwrap() ^= 0x40;
    std::fs::write(path, bytes).unwrap();
}

/// A case of [`state_cases`]: its name, what it does to a `state.json`, and what the error says.
type Damage = (&'static str, Box<dyn Fn(&Path)>, &'static str);

/// A small finished experiment (raw pixels, 2 rounds) and copies of it whose job state was
/// damaged: rerunning `experiment` on one is refused, naming its `state.json`.
pub fn state_cases(d: &Path) -> Vec<Case> {
    let config = d.join("tiny-experiment.toml");
    let text = "[env]\nepisode_steps = 20\n[experiment]\nmethods = [\"raw\"]\nrepetitions = 1\nepisodes_per_task = 2\n\
                [rl]\nfinal_test_episodes_per_task = 0\nmax_sweeps = 20\n";
    std::fs::write(&config, text).unwrap();
    let finished = d.join("tiny-run");
    mtlrp().args(["experiment", "--config"]).arg(&config).arg("--out").arg(&finished).assert().success();
    let state = |run: &Path| run.join("jobs/raw/rep00/state.json");
    let damages: Vec<Damage> = vec![
        ("state-round", Box::new(|p: &Path| edit_json(p, |v| v["round"] = 7.into())), "round 7"),
        ("state-finished", Box::new(|p: &Path| edit_json(p, |v| v["finished"] = false.into())), "`finished`"),
        ("state-method", Box::new(|p: &Path| edit_json(p, |v| v["rows"][0]["method"] = "pca-20".into())), "pca-20"),
        ("state-rows", Box::new(|p: &Path| edit_json(p, |v| v["rows"] = serde_json::json!([]))), "rows of rounds"),
        (
            // Round 1 unfinished: its agent (deleted after round 2) is missing.
            "state-agent",
            Box::new(|p: &Path| {
                edit_json(p, |v| {
                    v["round"] = 1.into();
                    v["finished"] = false.into();
                    v["rows"].as_array_mut().unwrap().truncate(1);
                })
            }),
            "agent",
        ),
        (
            // Round 1 unfinished, with a row count its data-r1.npz does not hold.
            "state-samples",
            Box::new(|p: &Path| {
                edit_json(p, |v| {
                    v["round"] = 1.into();
                    v["finished"] = false.into();
                    v["rows"].as_array_mut().unwrap().truncate(1);
                    v["rows"][0]["samples"] = 12345.into();
                })
            }),
            "counts 12345 rows",
        ),
        ("state-text", Box::new(|p: &Path| std::fs::write(p, "{\"round\": ").unwrap()), "state.json"),
    ];
    damages
        .into_iter()
        .map(|(name, damage, expect)| {
            let run = d.join(name);
            copy_dir(&finished, &run);
            damage(&state(&run));
            let args = vec![s("experiment"), s("--config"), path_arg(&config), s("--out"), path_arg(&run)];
            Case { name: s(name), args, expect: vec![s("state.json"), s(expect)] }
        })
        .collect()
}

/// Sweeps too large to run, with repeated points, or on a base config with an unknown key.
pub fn sweep_cases(d: &Path, config: &str, out: &Path) -> Vec<Case> {
    let values = (1..=32).map(|v| v.to_string()).collect::<Vec<_>>().join(", ");
    let huge = format!(
        "base = {config:?}\n[grid]\n\"rl.k\" = [{values}]\n\"rl.n_prototypes\" = [{values}]\n\
         \"rl.max_sweeps\" = [{values}]\n\"rl.grid_size\" = [{values}]\n"
    );
    std::fs::write(d.join("base-typo.toml"), "[env]\nspeeed = 1\n").unwrap();
    let sweeps: [(&str, String, &[&str]); 3] = [
        ("sweep-huge.toml", huge, &["sweep-huge.toml", "10000 points"]),
        (
            "sweep-twice.toml",
            format!("base = {config:?}\n[grid]\n\"model.gates\" = [2, 3, 2]\n"),
            &["model.gates", "twice"],
        ),
        (
            "sweep-base.toml",
            "base = \"base-typo.toml\"\n[grid]\n\"model.gates\" = [2]\n".into(),
            &["base-typo.toml", "speeed"],
        ),
    ];
    let mut cases: Vec<Case> = sweeps
        .into_iter()
        .map(|(name, text, expect)| {
            std::fs::write(d.join(name), text).unwrap();
            let args = vec![s("sweep"), s("--config"), path_arg(&d.join(name)), s("--out"), path_arg(out)];
            Case { name: s(name), args, expect: expect.iter().map(|e| s(e)).collect() }
        })
        .collect();
    cases.push(Case {
        name: s("reproduce --threads 100000"),
        args: vec![s("reproduce"), s("--quick"), s("--threads"), s("100000"), s("--out"), path_arg(out)],
        expect: vec![s("--threads"), s("100000")],
    });
    cases
}

/// A case's path arguments other than `--out`: the inputs the table counts as named or not.
pub fn input_files(args: &[String], out: &Path) -> Vec<PathBuf> {
    let out = path_arg(out);
    args.iter().filter(|a| a.contains('/') && **a != out).map(PathBuf::from).collect()
}
