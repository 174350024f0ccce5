//! The RL stage on the simulator: the true-position baseline against the oracle, and policies
//! that survive a save and reload.

use crate::common::{self, load_config, random_data};

use mtlrp::representation::{EncoderInput, StateEncoder, TruePosition};
use mtlrp::rl::{evaluate, Agent, TaskPolicies};
use mtlrp::sim::calibrate::calibrate;
use mtlrp::sim::policy::OraclePolicy;

#[test]
fn true_position_policy_reaches_90_percent_of_the_oracle_and_beats_every_constant_velocity() {
    let cfg = load_config("two-cars-static.toml");
    let data = random_data(&cfg.env, 1.0, 40, 1);
    assert_eq!(data.len(), 8000);
    let encoder = TruePosition;
    let encoded = encoder.encode(EncoderInput::of_dataset(&data)).unwrap();
    let policies = TaskPolicies::learn(&encoded, &data, 1, 10, &cfg.rl, 0).unwrap();
    let seed = 1_000_003;
    let learned = evaluate(&cfg.env, &mut Agent { encoder: &encoder, policies: &policies }, 20, seed);
    let oracle = evaluate(&cfg.env, &mut OraclePolicy::new(&cfg.env), 20, seed);
    let best_constant = calibrate(&cfg.env, 20, seed).best_constant.1.mean_reward;
    eprintln!(
        "true position {:.2} ± {:.2}, oracle {:.2}, best constant {:.2} (40 test episodes each)",
        learned.overall.mean_reward, learned.overall.sem_reward, oracle.overall.mean_reward, best_constant
    );
    assert_eq!(learned.overall.episodes, 40);
    assert!(learned.overall.mean_reward >= 0.9 * oracle.overall.mean_reward);
    assert!(learned.overall.mean_reward > best_constant);
}

#[test]
fn policies_saved_and_reloaded_act_identically() {
    let cfg = load_config("two-cars-static.toml");
    let data = random_data(&cfg.env, 1.0, 5, 2);
    let encoder = TruePosition;
    let encoded = encoder.encode(EncoderInput::of_dataset(&data)).unwrap();
    let policies = TaskPolicies::learn(&encoded, &data, 1, 10, &cfg.rl, 0).unwrap();
    let json = serde_json::to_string(&policies).unwrap();
    let reloaded: TaskPolicies = serde_json::from_str(&json).unwrap();
    assert_eq!(reloaded, policies);
    let q = policies.per_gate[0].as_ref().unwrap();
    let r = reloaded.per_gate[0].as_ref().unwrap();
    assert_eq!(q.greedy(encoded.states.view()), r.greedy(encoded.states.view()));
    let a = evaluate(&cfg.env, &mut Agent { encoder: &encoder, policies: &policies }, 3, 9);
    let b = evaluate(&cfg.env, &mut Agent { encoder: &encoder, policies: &reloaded }, 3, 9);
    assert_eq!(a.per_task, b.per_task);
}

/// A robot's recorded data of width 300 (not the simulator's 768): `n_actions` actions, two
/// tasks, each a blob moving along a line, one of them with a bright band; the reward of action
/// a is 0.1 a + `offset`.
fn own_robot_data(path: &std::path::Path, n_actions: i64, offset: f32) {
    let (n, width) = (600, 300);
    let mut obs = ndarray::Array2::<f32>::zeros((n, width));
    let mut rng = <rand::rngs::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(5);
    let actions: ndarray::Array1<i64> = (0..n).map(|_| rand::RngExt::random_range(&mut rng, 0..n_actions)).collect();
    let mut position = 0usize;
    for r in 0..n {
        position = (position + actions[r] as usize) % (width - 40);
        let task = (r / 50) % 2;
        for c in position..position + 8 {
            obs[[r, c]] = 1.0;
        }
        if task == 1 {
            obs.slice_mut(ndarray::s![r, width - 30..]).fill(0.5);
        }
    }
    let rewards = actions.mapv(|a| a as f32 * 0.1 + offset);
    let starts = (0..n).map(|r| r % 50 == 0).collect();
    common::write_dataset(path, obs, actions, rewards, starts);
}

#[test]
fn policies_learnt_from_another_robots_data_act_on_it_after_their_folder_moved() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("own.npz");
    own_robot_data(&data, 4, 0.0);
    let (ckpt, rl) = (dir.path().join("ckpt"), dir.path().join("rl"));
    common::mtlrp_ok(&["train", "--data", p(&data), "--out", p(&ckpt), "--epochs", "2"]);

    // The simulator did not collect these data: its test episodes would say nothing of them.
    let in_simulator = ["rl", "--data", p(&data), "--encoder", p(&ckpt), "--out", p(&rl)];
    let refused = common::mtlrp().args(in_simulator).output().unwrap();
    assert_eq!(refused.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("array `scenario`: is missing") && stderr.contains("--no-eval"), "{stderr}");
    // Told to all the same, the encoder cannot read a frame: refused before any episode.
    let refused = common::mtlrp().args(in_simulator).arg("--eval-anyway").output().unwrap();
    assert_eq!(refused.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        stderr.contains("width 300") && stderr.contains("renders width 768") && stderr.contains("--no-eval"),
        "{stderr}"
    );
    assert!(!rl.exists(), "nothing written");

    let args = ["rl", "--data", p(&data), "--encoder", p(&ckpt), "--out", p(&rl), "--no-eval"];
    common::mtlrp_ok(&args);
    let learn: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(rl.join("learn.json")).unwrap()).unwrap();
    assert_eq!(learn["n_actions"], 4);
    assert_eq!(learn["transitions"].as_u64().unwrap() + 12, 600, "one transition fewer per episode");
    assert!(!rl.join("eval.json").exists());

    // The agent and its checkpoint move together: agent.json names the checkpoint relative to itself.
    let moved = dir.path().join("elsewhere");
    std::fs::create_dir(&moved).unwrap();
    std::fs::rename(&rl, moved.join("rl")).unwrap();
    std::fs::rename(&ckpt, moved.join("ckpt")).unwrap();
    let actions = dir.path().join("actions.npz");
    let agent = moved.join("rl/agent.json");
    common::mtlrp_ok(&["act", "--agent", p(&agent), "--data", p(&data), "--out", p(&actions)]);

    let mut npz = ndarray_npy::NpzReader::new(std::fs::File::open(&actions).unwrap()).unwrap();
    let acted: ndarray::Array1<i64> = npz.by_name("actions").unwrap();
    let q: ndarray::Array2<f32> = npz.by_name("q_values").unwrap();
    let gates: ndarray::Array1<i64> = npz.by_name("gates").unwrap();
    let states: ndarray::Array2<f32> = npz.by_name("states").unwrap();
    assert_eq!((acted.len(), q.dim(), states.nrows()), (600, (600, 4), 600));
    // The same decisions as the agent's policies on the encoder's own states.
    let saved = mtlrp::rl::saved::load_agent(&agent).unwrap();
    let encoder =
        mtlrp::representation::learned::LearnedEncoder::load(&moved.join("ckpt"), &mtlrp_model::ndarray_device())
            .unwrap();
    let dataset = mtlrp::dataset::Dataset::read_npz(&data).unwrap();
    let encoded = encoder.encode(EncoderInput::of_dataset(&dataset)).unwrap();
    assert_eq!(states, encoded.states);
    for r in 0..600 {
        let gate = encoded.gates[r];
        assert_eq!(gates[r], gate as i64);
        match &saved.policies.per_gate[gate] {
            Some(policy) => {
                let row = encoded.states.slice(ndarray::s![r..r + 1, ..]);
                assert_eq!(acted[r], policy.greedy(row)[0] as i64, "row {r}");
                let expected = policy.q_values(row.as_slice().unwrap());
                assert_eq!(q.row(r).to_vec(), expected, "row {r}");
            }
            None => assert_eq!(acted[r], -1, "row {r}: no policy for gate {gate}"),
        }
    }
}

#[test]
fn rl_without_evaluation_takes_the_action_count_from_the_data_and_never_acts_outside_it() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("three.npz");
    // Three actions and only negative rewards: an action without data keeps Q = 0, the best.
    own_robot_data(&data, 3, -1.0);
    let ckpt = dir.path().join("ckpt");
    common::mtlrp_ok(&["train", "--data", p(&data), "--out", p(&ckpt), "--epochs", "2"]);
    let n_actions = |rl: &std::path::Path| {
        let learn: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(rl.join("learn.json")).unwrap()).unwrap();
        learn["n_actions"].as_u64().unwrap()
    };
    let inferred = dir.path().join("inferred");
    common::mtlrp_ok(&["rl", "--data", p(&data), "--encoder", p(&ckpt), "--out", p(&inferred), "--no-eval"]);
    assert_eq!(n_actions(&inferred), 3);

    let raised = dir.path().join("raised");
    let run = common::mtlrp()
        .args(["rl", "--data", p(&data), "--encoder", p(&ckpt), "--out", p(&raised), "--no-eval", "--actions", "5"])
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let warned = String::from_utf8_lossy(&run.stderr);
    assert!(
        warned.contains("warning: the data hold no transition with action 3, 4: the policies will never choose them"),
        "{warned}"
    );
    assert_eq!(n_actions(&raised), 5);
    let out = dir.path().join("actions.npz");
    common::mtlrp_ok(&["act", "--agent", p(&raised.join("agent.json")), "--data", p(&data), "--out", p(&out)]);
    let mut npz = ndarray_npy::NpzReader::new(std::fs::File::open(&out).unwrap()).unwrap();
    let acted: ndarray::Array1<i64> = npz.by_name("actions").unwrap();
    let q: ndarray::Array2<f32> = npz.by_name("q_values").unwrap();
    assert!(acted.iter().all(|&a| (-1..3).contains(&a)), "an action outside the data: {acted:?}");
    assert!(acted.iter().any(|&a| a >= 0));
    // The untried actions' Q-values are the prior 0, above every tried one: not chosen anyway.
    let row = acted.iter().position(|&a| a >= 0).unwrap();
    assert!(q[[row, 3]] > q[[row, acted[row] as usize]], "{:?}", q.row(row));

    let lowered = common::mtlrp()
        .args(["rl", "--data", p(&data), "--encoder", p(&ckpt), "--out", p(&dir.path().join("low")), "--no-eval"])
        .args(["--actions", "2"])
        .output()
        .unwrap();
    assert_eq!(lowered.status.code(), Some(2), "{}", String::from_utf8_lossy(&lowered.stderr));
}

#[test]
fn an_encoder_is_not_evaluated_in_a_scenario_it_was_not_trained_on() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = load_config("two-cars-static.toml");
    let data = dir.path().join("static.npz");
    random_data(&cfg.env, 1.0, 3, 4).write_npz(&data).unwrap();
    let ckpt = dir.path().join("ckpt");
    let config = common::config_path("two-cars-static.toml");
    common::mtlrp_ok(&["train", "--config", p(&config), "--data", p(&data), "--out", p(&ckpt), "--epochs", "1"]);
    let dynamic = common::config_path("two-cars-dynamic.toml");
    let out = dir.path().join("rl");
    let run = |config: &std::path::Path| {
        common::mtlrp()
            .args(["rl", "--config", p(config), "--data", p(&data), "--encoder", p(&ckpt), "--out", p(&out)])
            .output()
            .unwrap()
    };
    let refused = run(&dynamic);
    assert_eq!(refused.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("collected in another scenario") && stderr.contains("env.cue"), "{stderr}");
    assert!(run(&config).status.success(), "its own scenario is evaluated");
    assert!(out.join("eval.json").exists());
}

fn p(path: &std::path::Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn check_and_train_warn_of_constant_rewards_and_name_the_remedy() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("constant.npz");
    own_robot_data(&data, 3, 0.0);
    let mut d = mtlrp::dataset::Dataset::read_npz(&data).unwrap();
    d.rewards.fill(1.0); // CartPole's reward
    d.write_npz(&data).unwrap();
    let checked = common::mtlrp().args(["check", "--data", p(&data)]).output().unwrap();
    assert!(checked.status.success());
    let said = String::from_utf8_lossy(&checked.stdout);
    assert!(said.contains("600 rows, 12 episodes, 588 transitions; transitions per action: 0: "), "{said}");
    assert!(said.contains("warning: every reward is the same") && said.contains("shaped rewards"), "{said}");
    assert!(said.contains("What the priors need from the data"), "{said}");
    let trained = common::mtlrp()
        .args(["train", "--data", p(&data), "--out", p(&dir.path().join("ckpt")), "--epochs", "1"])
        .output()
        .unwrap();
    assert!(trained.status.success(), "{}", String::from_utf8_lossy(&trained.stderr));
    assert!(String::from_utf8_lossy(&trained.stderr).contains("warning: every reward is the same"));
    // Varied rewards: no warning.
    own_robot_data(&data, 3, 0.0);
    let said = common::mtlrp().args(["check", "--data", p(&data)]).output().unwrap().stdout;
    assert!(String::from_utf8_lossy(&said).ends_with("every prior has pairs to learn from\n"));
}
