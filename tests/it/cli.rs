//! The `mtlrp` binary end to end: collect, render, and clear errors on bad configs.

use crate::common::{self, config_path, mtlrp};

use std::path::{Path, PathBuf};

#[test]
fn collect_writes_8000_rows_for_two_tasks_and_prints_a_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = mtlrp()
        .args(["collect", "--config"])
        .arg(config_path("two-cars-static.toml"))
        .args(["--episodes-per-task", "40", "--seed", "1", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("8000 rows") && stdout.contains("episodes 80"), "{stdout}");
    assert!(stdout.contains("mean reward") && stdout.contains("crash rate"), "{stdout}");
    let d = mtlrp::dataset::Dataset::read_npz(&dir.path().join("dataset.npz")).unwrap();
    assert_eq!(d.len(), 8000);
    assert_eq!(d.observation_len(), 768);
}

#[test]
fn render_writes_readable_pngs() {
    let dir = tempfile::tempdir().unwrap();
    mtlrp()
        .args(["render", "--config"])
        .arg(config_path("three-cars-static.toml"))
        .arg("--out")
        .arg(dir.path())
        .assert()
        .success();
    for (name, min_width) in [("frames.png", 4 * 16 * 16), ("frames-high.png", 4 * 128), ("strip.png", 20 * 16)] {
        let img = image::open(dir.path().join(name)).unwrap();
        assert!(img.width() as usize >= min_width, "{name}: width {}", img.width());
        assert!(img.height() as usize >= 3 * 16, "{name}: one row per task");
        // Task titles in the left margin (64 px), step titles in the top one (22 px): dark text
        // on white.
        let img = img.to_rgb8();
        let dark = |xs: std::ops::Range<u32>, ys: std::ops::Range<u32>| {
            xs.flat_map(|x| ys.clone().map(move |y| (x, y))).filter(|&(x, y)| img.get_pixel(x, y)[0] < 100).count()
        };
        let task_rows = (0..3)
            .filter(|t| dark(0..60, 22 + t * (img.height() - 22) / 3..22 + (t + 1) * (img.height() - 22) / 3) > 20);
        assert_eq!(task_rows.count(), 3, "{name}: a title beside each task's row");
        assert!(dark(64..200, 0..20) > 20, "{name}: step titles above the columns");
    }
}

/// Runs `collect` on a config with `body` and returns (exit code, stderr).
fn collect_with(body: &str) -> (i32, String, PathBuf) {
    let dir = tempfile::tempdir().unwrap().keep();
    let path = dir.join("bad.toml");
    std::fs::write(&path, body).unwrap();
    let out = mtlrp().args(["collect", "--config"]).arg(&path).arg("--out").arg(dir.join("out")).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned(), dir)
}

#[test]
fn bad_configs_exit_2_naming_file_and_key_without_panicking_or_writing() {
    let cases = [
        ("[env]\nn_cars = 2\nspeed = 3\n", "speed"),
        ("[env]\nn_cars = \"two\"\n", "n_cars"),
        ("[env]\nn_cars = 0\n", "env.n_cars"),
        ("[env]\nn_cars = 5\n", "env.n_cars"),
        ("[collect]\nepsilon = 1.5\n", "collect.epsilon"),
        ("[collect]\nepsilon = -0.1\n", "collect.epsilon"),
        ("[env]\nvelocities = []\n", "env.velocities"),
        ("[env]\ncue = \"flashing\"\n", "cue"),
        ("[modl]\ngates = 5\n", "modl"),
        ("[env.track]\nwidth = 0.3\n", "env.track.width"),
        ("[env]\nlap_length = 0.1\n", "env.lap_length"),
        ("[env\nn_cars = 2\n", "bad.toml"),
    ];
    for (body, key) in cases {
        let (code, stderr, dir) = collect_with(body);
        assert_eq!(code, 2, "{body:?}: {stderr}");
        assert!(stderr.contains("bad.toml") && stderr.contains(key), "{body:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{body:?}: {stderr}");
        assert!(!dir.join("out").exists(), "{body:?}: nothing is written");
    }
}

#[test]
fn a_missing_config_is_a_clear_error() {
    let out = mtlrp().args(["collect", "--config", "/nonexistent/c.toml", "--out", "/tmp/x"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/c.toml"));
}

#[test]
fn mtlrp_config_prints_a_scenario_that_parses_back_to_it() {
    for name in ["two-cars-static", "two-cars-dynamic", "three-cars-static"] {
        let out = mtlrp().args(["config", "--scenario", name]).output().unwrap();
        assert!(out.status.success());
        let text = String::from_utf8(out.stdout).unwrap();
        let printed = mtlrp::config::Config::parse(&text, Path::new("printed.toml")).unwrap();
        assert_eq!(printed, common::load_config(&format!("{name}.toml")), "{name}");
        assert!(text.contains("# steps per episode (from 2 to 100 000)\nepisode_steps = 100\n"), "{text}");
    }
    let unknown = mtlrp().args(["config", "--scenario", "four-cars"]).output().unwrap();
    assert_eq!(unknown.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("two-cars-dynamic"));
}

#[test]
fn the_key_table_of_the_docs_is_what_mtlrp_config_markdown_prints() {
    let out = mtlrp().args(["config", "--markdown"]).output().unwrap();
    let table = String::from_utf8(out.stdout).unwrap();
    assert!(table.lines().count() > 60, "{table}");
    let docs = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/config-keys.md")).unwrap();
    assert!(
        docs.contains(table.trim_end()),
        "docs/config-keys.md's table differs from `mtlrp config --markdown`: paste that output into it"
    );
}

/// docs/implementation.md's deviations table is the one every full report writes, with the
/// values of the paper's figure configs.
#[test]
fn the_deviations_of_the_docs_are_those_the_report_writes() {
    use mtlrp::experiment::reproduce::{figure_config, Scale, FIGURES};
    let configs: Vec<(&str, mtlrp::config::Config)> = FIGURES
        .iter()
        .map(|(name, text)| (*name, figure_config(name, text, Scale::Full, &Default::default()).unwrap()))
        .collect();
    let configs: Vec<(&str, &mtlrp::config::Config)> = configs.iter().map(|(name, cfg)| (*name, cfg)).collect();
    let table = mtlrp::experiment::report::deviations_table(&configs);
    let docs = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/implementation.md")).unwrap();
    assert!(docs.contains(table.trim_end()), "docs/implementation.md's deviations differ from the report's:\n{table}");
}

/// The paper-settings overlay gives every figure the paper's learning rate and causality weight,
/// and changes nothing else: the deviations table then reads the paper's values.
#[test]
fn the_paper_settings_overlay_changes_only_the_papers_keys() {
    use mtlrp::config::Overrides;
    use mtlrp::experiment::reproduce::{figure_config, Scale, FIGURES};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let overlay = Overrides::load_overlay(&root.join("configs/overlays/paper-settings.toml")).unwrap();
    assert_eq!(overlay.describe(), "loss.causality = 1.0, train.final_lr = 0.005, train.lr = 0.005");
    for (name, text) in FIGURES {
        let ours = figure_config(name, text, Scale::Full, &Overrides::default()).unwrap();
        let mut paper = figure_config(name, text, Scale::Full, &overlay).unwrap();
        assert_eq!((paper.train.lr, paper.train.final_lr, paper.loss.causality), (0.005, 0.005, 1.0), "{name}");
        assert_ne!((ours.train.final_lr, ours.loss.causality), (0.005, 1.0), "{name}: the defaults depart");
        (paper.train.final_lr, paper.loss.causality) = (ours.train.final_lr, ours.loss.causality);
        assert_eq!(paper, ours, "{name}: nothing else differs");
    }
    // Overrides apply after the quick scale's own settings.
    let mut epochs = Overrides::default();
    epochs.insert("train.epochs".into(), toml::Value::Integer(30));
    let (name, text) = FIGURES[0];
    assert_eq!(figure_config(name, text, Scale::Quick, &epochs).unwrap().train.epochs, 30);
}

/// CI runs exactly the test command that README.md's "Tests" section gives, and nothing runs
/// under a time cap that lets a step pass unfinished.
#[test]
fn ci_runs_the_readme_test_command_to_the_end() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let tests = readme.split("\n## Tests\n").nth(1).expect("README.md has a '## Tests' section");
    let command = tests.lines().find_map(|l| l.strip_prefix("    ")).expect("a command in README's Tests");
    assert_eq!(command, "cargo test --release --workspace --features flex,wgpu");
    let ci = std::fs::read_to_string(root.join(".ci/run")).unwrap();
    let runs: Vec<&str> = ci.lines().filter(|l| l.contains("cargo test")).collect();
    assert!(runs.len() == 1 && runs[0].trim_end().ends_with(command), ".ci/run's cargo test lines: {runs:?}");
    assert!(!ci.contains("timeout "), ".ci/run must not cap a step's time");
}

/// `rl` without a representation names both ways of giving one.
#[test]
fn rl_without_a_representation_names_encoder_and_baseline() {
    let out = mtlrp().args(["rl", "--data", "d.npz", "--out", "o"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--encoder") && stderr.contains("--baseline"), "{stderr}");
}

/// `completions`, `train --json` and `rl --json`: what scripts read.
#[test]
fn completions_and_json_output_for_scripts() {
    let out = mtlrp().args(["completions", "bash"]).output().unwrap();
    let script = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && script.contains("reproduce") && script.contains("--resume"), "{script:.300}");

    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    mtlrp().args(["collect", "--episodes-per-task", "2", "--out", &p("data")]).assert().success();
    std::fs::write(p("c.toml"), "[train]\nepochs = 2\nmin_steps = 0\nrestarts = 1\n").unwrap();
    let data = p("data/dataset.npz");
    let json = |args: &[&str]| -> serde_json::Value {
        let out = mtlrp().args(args).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).expect("stdout is one JSON document")
    };
    let meta = json(&["train", "--config", &p("c.toml"), "--data", &data, "--out", &p("ckpt"), "--json"]);
    assert_eq!((meta["epochs"].as_u64(), meta["method"].as_str()), (Some(2), Some("mtlrp")));
    let on_disk: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("ckpt/meta.json")).unwrap()).unwrap();
    assert_eq!(meta, on_disk);
    let eval = json(&["rl", "--data", &data, "--baseline", "pca", "--test-episodes", "1", "--out", &p("rl"), "--json"]);
    let on_disk: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("rl/eval.json")).unwrap()).unwrap();
    assert_eq!(eval, on_disk);
    assert!(eval.to_string().contains("mean_reward"), "{eval}");
}
