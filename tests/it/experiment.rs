//! The experiment protocol end to end: `reproduce --quick` makes every figure, a run killed at
//! any point resumes to the same results (also from the record `scripts/keep-run.sh` keeps), and
//! results do not depend on the thread count.

use crate::common::{config_path, mtlrp};

use std::path::{Path, PathBuf};
use std::time::Duration;

const SMALL: &str = r#"
[experiment]
title = "small"
methods = ["mtlrp", "pca-20", "true-position", "random"]
repetitions = 2
episodes_per_task = 6
retrain_every = 2

[train]
min_steps = 200
"#;

fn experiment(config: &Path, out: &Path, threads: usize) -> std::process::Command {
    let mut cmd = std::process::Command::new(assert_cmd::cargo::cargo_bin("mtlrp"));
    cmd.arg("experiment").arg("--config").arg(config).arg("--out").arg(out).arg("--threads").arg(threads.to_string());
    cmd.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null());
    cmd
}

/// A temporary folder holding the config `text` as `name`, and a finished run of it on two
/// threads in `reference/`.
fn finished_run(name: &str, text: &str) -> (tempfile::TempDir, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let (config, reference) = (dir.path().join(name), dir.path().join("reference"));
    std::fs::write(&config, text).unwrap();
    assert!(experiment(&config, &reference, 2).status().unwrap().success());
    (dir, config, reference)
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn a_killed_experiment_resumes_to_the_uninterrupted_results_and_threads_do_not_matter() {
    let (dir, config, reference) = finished_run("small.toml", SMALL);
    let expected = read(&reference.join("results.csv"));
    assert_eq!(expected.lines().count(), 1 + 4 * 2 * 3, "header + methods × repetitions × stages");

    let single = dir.path().join("one-thread");
    assert!(experiment(&config, &single, 1).status().unwrap().success());
    assert_eq!(read(&single.join("results.csv")), expected, "one thread gives the same results");
    assert_eq!(read(&single.join("summary.json")), read(&reference.join("summary.json")), "to the last bit");

    let resumed = dir.path().join("resumed");
    let mut kills = 0;
    for delay_ms in [150, 400, 700, 1000, 1400] {
        let mut child = experiment(&config, &resumed, 2).spawn().unwrap();
        std::thread::sleep(Duration::from_millis(delay_ms));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
    }
    assert!(kills >= 2, "the run was killed mid-way at least twice ({kills})");
    assert!(experiment(&config, &resumed, 2).status().unwrap().success());
    assert_eq!(read(&resumed.join("results.csv")), expected, "resumed results equal the uninterrupted run's");
    assert_eq!(read(&resumed.join("summary.json")), read(&reference.join("summary.json")));
}

const WARM: &str = r#"
[experiment]
title = "warm"
methods = ["mtlrp", "lrp-2"]
repetitions = 2
episodes_per_task = 4
retrain_every = 2
warm_start = true
warm_start_budget = 0.25

[train]
min_steps = 200
restarts = 3
"#;

#[test]
fn a_warm_started_stage_trains_the_last_encoder_and_a_fresh_one_and_resumes_alike() {
    let (dir, config, reference) = finished_run("warm.toml", WARM);

    // profile.csv: round 2 trains from scratch, 2 repetitions × 3 restarts, on fewer than 400
    // transitions (3 whole batches an epoch: 67 epochs for 200 steps); round 4 the last encoder
    // and one fresh restart (2 × 2) on a quarter of the budget, 15 epochs of 7 (over 50 steps).
    let profile = read(&reference.join("profile.csv"));
    let populations: Vec<Vec<&str>> =
        profile.lines().map(|l| l.split(',').collect::<Vec<_>>()).filter(|f| f[1] == "train").collect();
    assert_eq!(populations.len(), 4, "{profile}");
    for p in &populations {
        let (members, steps): (usize, usize) = (p[4].parse().unwrap(), p[5].parse().unwrap());
        match p[0] {
            "2" => assert_eq!((members, steps), (6, 67 * 3), "{p:?}"),
            "4" => assert_eq!((members, steps), (4, 15 * 7), "{p:?}"),
            other => panic!("a population at round {other}"),
        }
    }
    // Restart 0 continues the last stage's encoder: after 105 more steps its loss is below
    // the fresh restart's, in every repetition and both methods.
    for method in ["mtlrp", "lrp-2"] {
        for rep in ["rep00", "rep01"] {
            let encoder = reference.join("jobs").join(method).join(rep).join("agent-r4").join("encoder");
            let meta: serde_json::Value = serde_json::from_str(&read(&encoder.join("meta.json"))).unwrap();
            let losses: Vec<f64> =
                meta["restart_final_losses"].as_array().unwrap().iter().map(|l| l.as_f64().unwrap()).collect();
            assert!(losses.len() == 2 && losses[0] < losses[1], "{method} {rep}: {losses:?}");
            let config: serde_json::Value = serde_json::from_str(&read(&encoder.join("config.json"))).unwrap();
            let train = &config["train"];
            assert_eq!((&train["epochs"], &train["min_steps"]), (&15.into(), &50.into()), "the warm budget: {train}");
        }
    }

    // Killed once its first stage is on disk, the run resumes from that stage's encoder.
    let resumed = dir.path().join("resumed");
    let mut child = experiment(&config, &resumed, 2).spawn().unwrap();
    let first_stage = resumed.join("jobs").join("lrp-2").join("rep01").join("state.json");
    while !first_stage.exists() && child.try_wait().unwrap().is_none() {
        std::thread::sleep(Duration::from_millis(20));
    }
    let killed = child.try_wait().unwrap().is_none();
    child.kill().ok();
    child.wait().unwrap();
    assert!(killed, "the run was killed before it finished");
    assert!(experiment(&config, &resumed, 2).status().unwrap().success());
    assert_eq!(read(&resumed.join("results.csv")), read(&reference.join("results.csv")));
}

#[test]
fn an_experiment_split_over_two_concurrent_shards_merges_into_the_one_machine_results() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("small.toml");
    std::fs::write(&config, SMALL).unwrap();
    let reference = dir.path().join("reference");
    assert!(experiment(&config, &reference, 2).status().unwrap().success());

    let sharded = dir.path().join("sharded");
    let shard = |k: usize| {
        let mut cmd = experiment(&config, &sharded, 1);
        cmd.arg("--shard").arg(format!("{k}/2"));
        cmd
    };
    let merge = |extra: &[&str]| mtlrp().arg("experiment").arg("--merge").arg(&sharded).args(extra).output().unwrap();
    assert!(shard(0).status().unwrap().success());
    let incomplete = merge(&[]);
    let stderr = String::from_utf8_lossy(&incomplete.stderr);
    assert_eq!(incomplete.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("4 job(s) have not finished") && stderr.contains("jobs/mtlrp/rep01"), "{stderr}");
    assert!(merge(&["--partial"]).status.success(), "--partial merges the jobs so far");

    // Both shards at once on the shared folder (shard 0 again: it has finished, and says so).
    let (mut first, mut second) = (shard(0).spawn().unwrap(), shard(1).spawn().unwrap());
    assert!(first.wait().unwrap().success() && second.wait().unwrap().success());
    assert!(merge(&[]).status.success());
    for file in ["results.csv", "summary.json", "learning-curves.png"] {
        let (a, b) = (std::fs::read(reference.join(file)).unwrap(), std::fs::read(sharded.join(file)).unwrap());
        assert!(a == b, "{file}: the merge of the shards differs from the one-machine run");
    }
}

#[test]
fn two_experiments_started_at_once_on_one_folder_give_one_run_and_one_refusal() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("fast.toml");
    let fast = "[experiment]\nmethods = [\"random\", \"true-position\"]\nrepetitions = 3\nepisodes_per_task = 4\nretrain_every = 1\n";
    std::fs::write(&config, fast).unwrap();
    for trial in 0..20 {
        let out = dir.path().join(format!("out{trial}"));
        let start = || experiment(&config, &out, 1).stderr(std::process::Stdio::piped()).spawn().unwrap();
        let (a, b) = (start(), start());
        let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
        let mut codes = [a.status.code(), b.status.code()];
        codes.sort();
        assert_eq!(codes, [Some(0), Some(2)], "trial {trial}: one run and one refusal");
        let refused = if a.status.success() { &b } else { &a };
        let stderr = String::from_utf8_lossy(&refused.stderr);
        assert!(stderr.contains("another process is running it"), "trial {trial}: {stderr}");
        assert_eq!(read(&out.join("results.csv")).lines().count(), 1 + 2 * 3 * 4, "trial {trial}");
    }
}

/// The message of an experiment run that must be refused as bad input (exit code 2).
fn refusal(config: &Path, out: &Path) -> String {
    let result = experiment(config, out, 2).stderr(std::process::Stdio::piped()).output().unwrap();
    assert_eq!(result.status.code(), Some(2));
    String::from_utf8_lossy(&result.stderr).into_owned()
}

#[test]
fn an_output_folder_of_another_config_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("small.toml");
    std::fs::write(&config, SMALL.replace("episodes_per_task = 6", "episodes_per_task = 2")).unwrap();
    let out = dir.path().join("out");
    assert!(experiment(&config, &out, 2).status().unwrap().success());
    std::fs::write(&config, SMALL).unwrap();
    assert!(refusal(&config, &out).contains("another config"));

    // The same config on another backend is refused too (backends round differently), with
    // the backend to resume on. Flex may not be built here: the claim file says it ran there.
    std::fs::write(&config, SMALL.replace("episodes_per_task = 6", "episodes_per_task = 2")).unwrap();
    let claim = out.join("experiment.json");
    std::fs::write(&claim, read(&claim).replace("\"backend\": \"ndarray\"", "\"backend\": \"flex\"")).unwrap();
    let stderr = refusal(&config, &out);
    assert!(stderr.contains("holds a run on backend flex") && stderr.contains("resume it on backend flex"), "{stderr}");

    // A folder from before backends were recorded (a bare config) resumes as an ndarray run.
    let text = read(&claim);
    let value: serde_json::Value = serde_json::from_str(&text).unwrap();
    std::fs::write(&claim, serde_json::to_string_pretty(&value["config"]).unwrap()).unwrap();
    assert!(experiment(&config, &out, 2).status().unwrap().success(), "an old folder of the same config resumes");

    // A folder from before `train.final_lr` (this one's bare config, without the key) trained
    // at a constant rate: refused under today's falling one, naming the key, and resumed by a
    // config of that constant rate.
    let mut value: serde_json::Value = serde_json::from_str(&read(&claim)).unwrap();
    value["train"].as_object_mut().unwrap().remove("final_lr").expect("the claim has train.final_lr");
    std::fs::write(&claim, value.to_string()).unwrap();
    let stderr = refusal(&config, &out);
    assert!(stderr.contains("another config") && stderr.contains("differs in train.final_lr"), "{stderr}");
    let constant = SMALL
        .replace("episodes_per_task = 6", "episodes_per_task = 2")
        .replace("[train]\n", "[train]\nfinal_lr = 0.005\n");
    std::fs::write(&config, constant).unwrap();
    assert!(experiment(&config, &out, 2).status().unwrap().success(), "an old folder resumes at its constant rate");
}

#[test]
fn reproduce_quick_writes_every_figure_and_sane_results() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("quick");
    let run = mtlrp().args(["reproduce", "--quick", "--out"]).arg(&out).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    for figure in [
        "fig3-static/learning-curves.png",
        "fig3-dynamic/learning-curves.png",
        "fig5-three-cars/learning-curves.png",
        "fig7-task-coherence/final-rewards.png",
        "inspect-mtlrp/fig4-states.png",
        "inspect-mtlrp/fig6-weights.png",
        "inspect-lrp-4/fig6-weights.png",
        "inspect-dynamic-lrp-2/fig6-weights.png",
        "inspect-dynamic-mtlrp/fig4-states.png",
    ] {
        let img = image::open(out.join(figure)).unwrap_or_else(|e| panic!("{figure}: {e}"));
        assert!(img.width() >= 200 && img.height() >= 200, "{figure}");
    }
    let report = read(&out.join("report.md"));
    assert!(report.contains("| claim (paper) |") && report.contains("fig3-static/learning-curves.png"));
    let summary: serde_json::Value = serde_json::from_str(&read(&out.join("fig3-static/summary.json"))).unwrap();
    let final_reward = |method: &str| {
        let methods = summary["methods"].as_array().unwrap();
        let curve = methods.iter().find(|m| m[0] == method).unwrap()[1].as_array().unwrap();
        curve.last().unwrap()["reward"].as_f64().unwrap()
    };
    assert!(final_reward("true-position") > final_reward("random") + 50.0);
    assert!(final_reward("true-position") > 5.0, "the upper baseline beats every constant velocity but the best");
    assert!(
        report.contains("## Deviations from the paper") && report.contains("final MT-LRP encoders have every task")
    );
    assert!(report.contains("with all data (d = 2000; the paper: 8 000)"), "the quick run names its own data size");
    // Fig. 6's numbers: a row per task of each 2-D inspected encoder, from its gates.json.
    let gates: serde_json::Value = serde_json::from_str(&read(&out.join("inspect-dynamic-lrp-2/gates.json"))).unwrap();
    let spread = gates["geometry"]["per_task"][1]["radial_spread"].as_f64().unwrap();
    let expected = format!("| fig3-dynamic | lrp-2 | 1 | {spread:.3} |");
    assert!(report.contains(&expected), "{expected} in {report}");
    // The quick scale judges no claim, and says why: its data are a quarter of the paper's,
    // and 2 repetitions give no interval. No "no" is an artefact of the scale.
    let verdicts = assert_tables_are_whole(&report);
    assert!(verdicts.len() >= 15, "every claim of the paper has a row: {verdicts:#?}");
    assert!(verdicts.iter().all(|(_, v)| v.starts_with("not judged (at this scale: ")), "{verdicts:#?}");
    let verdict = |claim: &str| &verdicts.iter().find(|(c, _)| c.starts_with(claim)).expect(claim).1;
    assert_eq!(
        verdict("Fig. 4: the states trace the circuit"),
        "not judged (at this scale: fig3-static ends at d = 2000, the paper's all data is 8000; fig3-dynamic ends at d = 2000, the paper's all data is 8000; fig5-three-cars ends at d = 3000, the paper's all data is 12000)"
    );
    assert_eq!(
        verdict("all scenarios: MT-LRP as good as"),
        "not judged (at this scale: 2 repetitions; a 90 % interval needs at least 5)"
    );
    assert!(report.starts_with("# mtlrp") && report.contains("Scale: **quick**, a smoke test"), "{report:.600}");
    // The terminal's last line counts the verdicts.
    let said = String::from_utf8_lossy(&run.stdout);
    let last = said.lines().last().unwrap_or_default();
    assert!(last.contains("report.md: ") && last.contains(" claims: 0 hold, 0 partly, 0 no, "), "{said}");

    // Per-task judgement of the learned encoders at every stage, the low-noise reward at the last.
    let csv = read(&out.join("fig3-static/results.csv"));
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("{name}: {header:?}"));
    let (min_r2, r2_0, final_reward, round) =
        (column("min_position_r2"), column("position_r2_task0"), column("final_reward"), column("round"));
    for line in csv.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        let learned = cells[0] == "mtlrp" || cells[0].starts_with("lrp-");
        assert_eq!(!cells[min_r2].is_empty(), learned, "{line}");
        if learned {
            let (min, task0): (f64, f64) = (cells[min_r2].parse().unwrap(), cells[r2_0].parse().unwrap());
            assert!(min <= task0 + 1e-4, "{line}"); // the per-task cells have 4 decimals
        }
        assert_eq!(!cells[final_reward].is_empty(), cells[round] == "10", "{line}");
    }

    every_method_is_compared_against_the_best(&out.join("fig3-static"));
    a_reproduction_under_other_overrides_is_refused(&out);
    a_kept_record_continues_to_the_same_results(&out, &dir.path().join("record"));
}

/// `mtlrp compare` ranks every method of a figure, the best of each score marked once.
fn every_method_is_compared_against_the_best(figure: &Path) {
    let run = mtlrp().arg("compare").arg(figure).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let text = String::from_utf8_lossy(&run.stdout);
    assert_eq!(text.matches("**best**").count(), 2, "one best per score:\n{text}");
    for method in ["mtlrp", "lrp-4", "pca-20", "raw", "true-position", "random"] {
        assert_eq!(text.matches(&format!("\n| {method} | ")).count(), 2, "{method}:\n{text}");
    }
    assert!(text.contains("final reward (d = 2000, the last stage's further test episodes)"), "{text}");
}

/// A folder holds one protocol: the same run with a key replaced is refused before it runs.
fn a_reproduction_under_other_overrides_is_refused(out: &Path) {
    let run = mtlrp().args(["reproduce", "--quick", "--set", "experiment.seed=3", "--out"]).arg(out).output().unwrap();
    assert_eq!(run.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("it holds a reproduction at scale Quick; choose another output folder"), "{stderr}");
}

/// What scripts/keep-run.sh keeps of the finished run `out` (claims, finished jobs' rows, Fig.
/// 4/6's two jobs), less one job, continues in `record` to the same results and figures,
/// running only that job, and its report says it timed only that.
fn a_kept_record_continues_to_the_same_results(out: &Path, record: &Path) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/keep-run.sh");
    let kept = std::process::Command::new("bash").arg(script).arg(out).arg(record).output().unwrap();
    assert!(kept.status.success(), "{}", String::from_utf8_lossy(&kept.stderr));
    assert!(!record.join("fig3-static/jobs/pca-20/rep00/data-r10.npz").exists(), "only the rows of finished jobs");
    std::fs::remove_dir_all(record.join("fig7-task-coherence/jobs/mtlrp/rep01")).unwrap();
    let again = mtlrp().args(["reproduce", "--quick", "--out"]).arg(record).output().unwrap();
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    let files = ["fig3-static/results.csv", "fig5-three-cars/summary.json", "fig7-task-coherence/summary.json"];
    for file in files.iter().chain(&["inspect-mtlrp/gates.json"]) {
        assert_eq!(read(&record.join(file)), read(&out.join(file)), "{file} of the continued run");
    }
    let report = read(&record.join("report.md"));
    assert!(report.contains("for the 1 of ") && report.contains("stages this run had left (resumed"), "{report:.400}");
}

#[test]
fn a_sweep_split_over_two_shards_merges_into_one_table() {
    let dir = tempfile::tempdir().unwrap();
    let base = config_path("fig7-task-coherence.toml");
    let sweep = dir.path().join("sweep.toml");
    let text = format!(
        "base = {base:?}\n[set]\n\"experiment.methods\" = [\"mtlrp\"]\n\"experiment.repetitions\" = 1\n\"experiment.episodes_per_task\" = 3\n\"experiment.retrain_every\" = 3\n[grid]\n\"model.gates\" = [2, 3, 4]\n"
    );
    std::fs::write(&sweep, text).unwrap();
    let out = dir.path().join("out");
    let run_shard = |shard: &str| {
        let run =
            mtlrp().args(["sweep", "--config"]).arg(&sweep).arg("--out").arg(&out).args(["--shard", shard]).output();
        let run = run.unwrap();
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
        String::from_utf8_lossy(&run.stdout).into_owned()
    };
    // Shard 0 of 2 runs points 0 and 2, and says where the whole sweep stands.
    let said = run_shard("0/2");
    assert!(said.contains("this shard's 2 point(s) finished") && said.contains("has 2 of 3 finished"), "{said}");
    // A merge now would leave a point out: refused, naming it, unless --partial.
    let refused = mtlrp().args(["sweep", "--merge"]).arg(&out).output().unwrap();
    assert_eq!(refused.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("1 point(s) have not finished: p001_model.gates=3"), "{stderr}");
    let partial = mtlrp().args(["sweep", "--merge"]).arg(&out).arg("--partial").output().unwrap();
    assert!(partial.status.success());
    let said = String::from_utf8_lossy(&partial.stdout);
    assert!(
        said.contains("merged 2 finished points") && said.contains("left out 1 unfinished point(s): p001"),
        "{said}"
    );
    assert_eq!(read(&out.join("sweep.csv")).lines().count(), 1 + 2);
    let said = run_shard("1/2");
    assert!(said.contains("has 3 of 3 finished"), "{said}");
    let points: Vec<String> = std::fs::read_dir(out.join("points"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(points.len(), 3, "{points:?}");
    let config = read(&out.join("points/p001_model.gates=3/config.toml"));
    assert!(config.contains("gates = 3"), "the resolved config is saved beside its results:\n{config}");
    mtlrp().args(["sweep", "--merge"]).arg(&out).assert().success();
    let csv = read(&out.join("sweep.csv"));
    assert_eq!(csv.lines().count(), 1 + 3, "{csv}");
    assert!(csv.lines().nth(2).unwrap().starts_with("p001_model.gates=3,3,mtlrp,600,1,"), "{csv}");
    assert!(out.join("sweep-model_gates.png").exists());

    // Another grid into the same folder is refused before anything runs.
    std::fs::write(&sweep, read(&sweep).replace("[2, 3, 4]", "[2, 5]")).unwrap();
    let other = mtlrp().args(["sweep", "--config"]).arg(&sweep).arg("--out").arg(&out).output().unwrap();
    assert_eq!(other.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&other.stderr).contains("it holds another sweep"));
}

#[test]
fn sweep_points_trained_as_one_population_get_what_each_gets_alone() {
    let dir = tempfile::tempdir().unwrap();
    let base = config_path("fig7-task-coherence.toml");
    let sweep = dir.path().join("sweep.toml");
    // Two loss weights: one encoder shape and training, so both points' encoders (and both
    // repetitions of each) train in one population at every stage.
    let text = format!(
        "base = {base:?}\n[set]\n\"experiment.methods\" = [\"mtlrp\", \"lrp-4\"]\n\"experiment.repetitions\" = 2\n\"experiment.episodes_per_task\" = 4\n\"experiment.retrain_every\" = 2\n\"train.min_steps\" = 60\n[grid]\n\"loss.l1\" = [0.0, 0.01]\n"
    );
    std::fs::write(&sweep, text).unwrap();
    let out = dir.path().join("out");
    mtlrp().args(["sweep", "--config"]).arg(&sweep).arg("--out").arg(&out).assert().success();
    for point in ["p000_loss.l1=0.0", "p001_loss.l1=0.01"] {
        let point_dir = out.join("points").join(point);
        let alone = dir.path().join(format!("alone-{point}"));
        let config = point_dir.join("config.toml");
        assert!(experiment(&config, &alone, 2).status().unwrap().success());
        let (together, apart) = (read(&point_dir.join("results.csv")), read(&alone.join("results.csv")));
        assert_eq!(together.lines().count(), 1 + 2 * 2 * 2, "{together}");
        assert_eq!(together, apart, "{point}: results in the sweep's population equal a run of its own");
    }
}

/// Every table of `markdown`, parsed by a CommonMark parser with tables on, has as many cells in
/// each row as in its header, and the claims table's last cell is a verdict: a `|` left
/// unescaped inside a cell would split it, and the parser drops a row's excess cells, so the
/// verdict would read part of the test. Returns each claim and its verdict.
fn assert_tables_are_whole(markdown: &str) -> Vec<(String, String)> {
    use pulldown_cmark::{Event, Options, Parser, Tag, TagEnd};
    let (mut tables, mut header, mut row, mut cell, mut claims) = (0, 0, Vec::<String>::new(), String::new(), false);
    let mut verdicts = Vec::new();
    for event in Parser::new_ext(markdown, Options::ENABLE_TABLES) {
        match event {
            Event::Start(Tag::Table(alignments)) => {
                tables += 1;
                header = alignments.len();
            }
            Event::Start(Tag::TableHead | Tag::TableRow) => row.clear(),
            Event::Start(Tag::TableCell) => cell.clear(),
            Event::Text(text) | Event::Code(text) => cell.push_str(&text),
            Event::End(TagEnd::TableCell) => row.push(cell.trim().to_string()),
            Event::End(TagEnd::TableHead) => {
                assert_eq!(row.len(), header, "the header of table {tables}");
                claims = row[0] == "claim (paper)";
            }
            Event::End(TagEnd::TableRow) => {
                assert_eq!(row.len(), header, "a row of table {tables}: {row:?}");
                if claims {
                    let verdict = &row[header - 1];
                    let known =
                        ["holds", "partly", "no"].contains(&verdict.as_str()) || verdict.starts_with("not judged (");
                    assert!(known, "a claim's verdict: {row:?}");
                    verdicts.push((row[0].clone(), verdict.clone()));
                }
            }
            _ => {}
        }
    }
    assert!(tables >= 4, "report.md has its claims, tracking, results and deviations tables ({tables} found)");
    verdicts
}
