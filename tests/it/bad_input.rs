//! Bad input of every kind: each case runs the CLI and asserts exit code 2, a message that
//! names the file and the key or array, no panic, and no output left behind.

mod more;

use crate::common::{config_path, mtlrp, write_dataset};

use ndarray::{Array1, Array2};
use std::path::PathBuf;

struct Case {
    name: String,
    args: Vec<String>,
    expect: Vec<String>,
}

fn s(v: &str) -> String {
    v.to_string()
}

#[test]
fn at_least_100_bad_inputs_exit_2_with_a_message_and_leave_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |name: &str| d.join(name).to_string_lossy().into_owned();
    let out = d.join("out");
    let good_config = config_path("two-cars-static.toml").to_string_lossy().into_owned();

    // Configs.
    let configs: [(&str, &str, &str); 23] = [
        ("unknown-key.toml", "[env]\nspeed = 1\n", "speed"),
        ("unknown-section.toml", "[nonsense]\na = 1\n", "nonsense"),
        ("wrong-type.toml", "[env]\nn_cars = \"two\"\n", "n_cars"),
        ("zero-cars.toml", "[env]\nn_cars = 0\n", "env.n_cars"),
        ("five-cars.toml", "[env]\nn_cars = 5\n", "env.n_cars"),
        ("epsilon-high.toml", "[collect]\nepsilon = 1.5\n", "collect.epsilon"),
        ("epsilon-low.toml", "[collect]\nepsilon = -0.1\n", "collect.epsilon"),
        ("no-velocities.toml", "[env]\nvelocities = []\n", "env.velocities"),
        ("unsorted-velocities.toml", "[env]\nvelocities = [0.02, 0.01]\n", "env.velocities"),
        ("bad-cue.toml", "[env]\ncue = \"flashing\"\n", "cue"),
        ("noise.toml", "[env]\nvelocity_noise = 2.0\n", "env.velocity_noise"),
        ("narrow-track.toml", "[env.track]\nwidth = 0.3\n", "env.track.width"),
        ("lap.toml", "[env]\nlap_length = 0.1\n", "env.lap_length"),
        ("colour.toml", "[env]\nbackground_colour = [2.0, 0.0, 0.0]\n", "env.background_colour"),
        ("corners.toml", "[[env.track.corners]]\nradius = 0.2\n", "env.track.corners"),
        ("gates.toml", "[model]\ngates = 0\n", "model.gates"),
        ("phi-pre.toml", "[model]\nphi_pre = [16, 0]\n", "model.phi_pre"),
        ("batch.toml", "[train]\nbatch_size = 1\n", "train.batch_size"),
        ("lr.toml", "[train]\nlr = -1.0\n", "train.lr"),
        ("coherence.toml", "[loss]\ntask_coherence = \"sometimes\"\n", "task_coherence"),
        ("gamma.toml", "[rl]\ngamma = 1.0\n", "rl.gamma"),
        ("method.toml", "[experiment]\nmethods = [\"cnn\"]\n", "cnn"),
        ("syntax.toml", "[env\nn_cars = 2\n", "syntax.toml"),
    ];
    let mut cases: Vec<Case> = Vec::new();
    for (name, body, key) in configs {
        std::fs::write(d.join(name), body).unwrap();
        let args = vec![s("collect"), s("--config"), p(name), s("--out"), out.to_string_lossy().into_owned()];
        cases.push(Case { name: s(name), args, expect: vec![s(name), s(key)] });
    }

    // Datasets.
    let obs = || Array2::<f32>::zeros((4, 768));
    let starts = || Array1::from(vec![true, false, false, false]);
    write_dataset(&d.join("lengths.npz"), obs(), Array1::from(vec![0, 1, 2]), Array1::zeros(4), starts());
    let mut nan = obs();
    nan[[1, 5]] = f32::INFINITY;
    write_dataset(&d.join("inf.npz"), nan, Array1::from(vec![0, 1, 2, 3]), Array1::zeros(4), starts());
    write_dataset(
        &d.join("short-episode.npz"),
        obs(),
        Array1::from(vec![0, 1, 2, 3]),
        Array1::zeros(4),
        Array1::from(vec![true, true, false, false]),
    );
    write_dataset(&d.join("actions.npz"), obs(), Array1::from(vec![0, 11, 2, 3]), Array1::zeros(4), starts());
    write_dataset(
        &d.join("width.npz"),
        Array2::zeros((4, 10)),
        Array1::from(vec![0, 1, 2, 3]),
        Array1::zeros(4),
        starts(),
    );
    write_dataset(
        &d.join("empty.npz"),
        Array2::zeros((0, 768)),
        Array1::zeros(0),
        Array1::zeros(0),
        Array1::from(Vec::<bool>::new()),
    );
    std::fs::write(d.join("garbage.npz"), b"PK not really").unwrap();
    let rl = |data: &str, baseline: &str| {
        vec![
            s("rl"),
            s("--config"),
            good_config.clone(),
            s("--data"),
            p(data),
            s("--baseline"),
            s(baseline),
            s("--out"),
            out.to_string_lossy().into_owned(),
        ]
    };
    let train = |data: &str| {
        vec![
            s("train"),
            s("--config"),
            good_config.clone(),
            s("--data"),
            p(data),
            s("--out"),
            out.to_string_lossy().into_owned(),
        ]
    };
    cases.push(Case {
        name: s("lengths"),
        args: rl("lengths.npz", "raw"),
        expect: vec![s("lengths.npz"), s("`actions`")],
    });
    cases.push(Case { name: s("inf"), args: train("inf.npz"), expect: vec![s("inf.npz"), s("non-finite")] });
    cases.push(Case {
        name: s("short-episode"),
        args: train("short-episode.npz"),
        expect: vec![s("short-episode.npz"), s("at least 2")],
    });
    cases.push(Case {
        name: s("action range"),
        args: rl("actions.npz", "raw"),
        expect: vec![s("actions.npz"), s("`actions`"), s("action 11")],
    });
    let ckpt = d.join("ckpt");
    let small = d.join("small");
    mtlrp()
        .args(["collect", "--config", &good_config, "--episodes-per-task", "1", "--out"])
        .arg(&small)
        .assert()
        .success();
    mtlrp()
        .args(["train", "--config", &good_config, "--epochs", "1", "--data"])
        .arg(small.join("dataset.npz"))
        .arg("--out")
        .arg(&ckpt)
        .assert()
        .success();
    let encode = |data: &str| {
        vec![
            s("encode"),
            s("--encoder"),
            ckpt.to_string_lossy().into_owned(),
            s("--data"),
            p(data),
            s("--out"),
            out.to_string_lossy().into_owned(),
        ]
    };
    cases.push(Case {
        name: s("width"),
        args: encode("width.npz"),
        expect: vec![s("ckpt"), s("width 768"), s("width 10")],
    });
    cases.push(Case { name: s("empty"), args: train("empty.npz"), expect: vec![s("empty.npz"), s("empty")] });
    cases.push(Case { name: s("garbage"), args: train("garbage.npz"), expect: vec![s("garbage.npz")] });
    write_dataset(&d.join("no-truth.npz"), obs(), Array1::from(vec![0, 1, 2, 3]), Array1::zeros(4), starts());
    cases.push(Case {
        name: s("no ground truth"),
        args: rl("no-truth.npz", "true-position"),
        expect: vec![s("no-truth.npz"), s("positions")],
    });
    cases.push(Case { name: s("missing data"), args: train("absent.npz"), expect: vec![s("absent.npz")] });
    let mut inspect = encode("no-truth.npz");
    inspect[0] = s("inspect");
    cases.push(Case { name: s("inspect without truth"), args: inspect, expect: vec![s("no-truth.npz"), s("tasks")] });
    cases.push(Case {
        name: s("missing checkpoint"),
        args: vec![
            s("encode"),
            s("--encoder"),
            p("no-such-ckpt"),
            s("--data"),
            p("width.npz"),
            s("--out"),
            out.to_string_lossy().into_owned(),
        ],
        expect: vec![s("no-such-ckpt"), s("not a checkpoint folder")],
    });
    std::fs::write(d.join("bad-sweep.toml"), "base = \"nowhere.toml\"\n[grid]\n\"model.gates\" = [2]\n").unwrap();
    cases.push(Case {
        name: s("sweep base"),
        args: vec![s("sweep"), s("--config"), p("bad-sweep.toml"), s("--out"), out.to_string_lossy().into_owned()],
        expect: vec![s("nowhere.toml")],
    });
    std::fs::write(d.join("bad-grid.toml"), format!("base = {good_config:?}\n[grid]\n\"model.gates\" = [0]\n"))
        .unwrap();
    cases.push(Case {
        name: s("sweep value"),
        args: vec![s("sweep"), s("--config"), p("bad-grid.toml"), s("--out"), out.to_string_lossy().into_owned()],
        expect: vec![s("bad-grid.toml"), s("model.gates")],
    });

    let small_data = small.join("dataset.npz").to_string_lossy().into_owned();
    let mut on_backend = |name: &'static str, backend: &str, expect: Vec<String>| {
        let mut args = train(&small_data);
        args.extend([s("--backend"), s(backend)]);
        cases.push(Case { name: s(name), args, expect });
    };
    on_backend("unknown backend", "tpu", vec![s("unknown backend 'tpu'"), s("ndarray, flex, wgpu, cuda")]);
    if !cfg!(feature = "cuda") {
        on_backend(
            "backend not built",
            "cuda",
            vec![s("backend 'cuda' is not built"), s("built: ndarray"), s("--features cuda")],
        );
    }

    // Command-line overrides follow the config file's rules: 0 is an error, not clamped to 1.
    let out_arg = out.to_string_lossy().into_owned();
    let overrides: [(&'static str, Vec<String>, &str); 4] = [
        ("--epochs 0", [train(&small_data), vec![s("--epochs"), s("0")]].concat(), "train.epochs"),
        (
            "--test-episodes 0",
            [rl(&small_data, "raw"), vec![s("--test-episodes"), s("0")]].concat(),
            "rl.test_episodes_per_task",
        ),
        (
            "--episodes-per-task 0",
            vec![
                s("collect"),
                s("--config"),
                good_config.clone(),
                s("--episodes-per-task"),
                s("0"),
                s("--out"),
                out_arg.clone(),
            ],
            "collect.episodes_per_task",
        ),
        (
            "--repetitions 0",
            vec![
                s("experiment"),
                s("--config"),
                good_config.clone(),
                s("--repetitions"),
                s("0"),
                s("--out"),
                out_arg.clone(),
            ],
            "experiment.repetitions",
        ),
    ];
    for (name, args, key) in overrides {
        let flag = name.split_whitespace().next().unwrap();
        cases.push(Case {
            name: s(name),
            args,
            expect: vec![s("two-cars-static.toml"), s(flag), s(key), s("found 0")],
        });
    }
    cases.push(Case {
        name: s("--rounds 0"),
        args: vec![s("calibrate"), s("--config"), good_config.clone(), s("--rounds"), s("0")],
        expect: vec![s("--rounds"), s("0")],
    });
    cases.push(Case {
        name: s("--baseline of a trained method"),
        args: rl(&small_data, "lrp-4"),
        expect: vec![s("--baseline"), s("lrp-4"), s("--encoder")],
    });

    // Inputs that cannot be read at all: exit 2 as well (they are the user's to fix).
    std::fs::create_dir(d.join("folder.toml")).unwrap();
    std::fs::write(d.join("latin1.toml"), b"[env]\n# caf\xe9\nn_cars = 2\n").unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(d.join("loop.toml"), d.join("loop.toml")).unwrap();
    for (name, why) in [("folder.toml", "folder"), ("latin1.toml", "UTF-8"), ("loop.toml", "")] {
        let args = vec![s("collect"), s("--config"), p(name), s("--out"), out.to_string_lossy().into_owned()];
        cases.push(Case { name: s(name), args, expect: vec![s(name), s(why)] });
    }
    // Each bound of [model] holds, but 16 400 inputs into 4 096 φ_pre units are 2²⁶ weights and more.
    write_dataset(
        &d.join("wide.npz"),
        Array2::from_elem((4, 16_400), 0.5),
        Array1::from(vec![0, 1, 2, 3]),
        Array1::zeros(4),
        starts(),
    );
    std::fs::write(d.join("phi-4096.toml"), "[model]\nphi_pre = [4096]\n").unwrap();
    let mut wide = train("wide.npz");
    wide[2] = p("phi-4096.toml");
    cases.push(Case { name: s("encoder weights"), args: wide, expect: vec![s("n_inputs 16400"), s("weights")] });
    std::fs::create_dir(d.join("folder.npz")).unwrap();
    cases.push(Case { name: s("data folder"), args: train("folder.npz"), expect: vec![s("folder.npz"), s("folder")] });

    cases.extend(more::config_cases(d, &out));
    cases.extend(more::dataset_cases(d, &good_config, &out));
    cases.extend(more::checkpoint_cases(d, &ckpt, &small.join("dataset.npz"), &out));
    cases.extend(more::state_cases(d));
    cases.extend(more::sweep_cases(d, &good_config, &out));

    assert!(cases.len() >= 100, "{} cases", cases.len());
    let (mut exit_2, mut with_input, mut naming_it) = (0, 0, 0);
    for case in &cases {
        let run = mtlrp().args(&case.args).output().unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        // The table of the closing note (`--nocapture` prints it).
        eprintln!("| {} | {} | {:?} |", case.name, stderr.trim().replace('\n', " "), run.status.code());
        exit_2 += usize::from(run.status.code() == Some(2));
        let inputs = more::input_files(&case.args, &out);
        with_input += usize::from(!inputs.is_empty());
        naming_it += usize::from(inputs.iter().any(|f| stderr.contains(&*f.file_name().unwrap().to_string_lossy())));
        assert_eq!(run.status.code(), Some(2), "{}: {stderr}", case.name);
        for e in &case.expect {
            assert!(stderr.contains(e.as_str()), "{}: expected {e:?} in: {stderr}", case.name);
        }
        assert!(!stderr.contains("panicked"), "{}: {stderr}", case.name);
        assert!(!out.exists(), "{}: left {} behind", case.name, out.display());
        let leftovers: Vec<PathBuf> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(".tmp")))
            .collect();
        assert!(leftovers.is_empty(), "{}: temporary files left: {leftovers:?}", case.name);
    }
    eprintln!(
        "{} bad inputs: {exit_2} exit 2; of the {with_input} with an input file, {naming_it} name it",
        cases.len()
    );
}
