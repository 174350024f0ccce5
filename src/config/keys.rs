//! What every config key means, and the config written out as commented TOML (`mtlrp config`)
//! or as the key table of docs/config-keys.md. The ranges come from validation itself (see
//! [`Config::ranges`]), the defaults from the config, so only the meanings are written here;
//! a test checks that every key has one and that no meaning names a key that is gone.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::Config;

/// The scenario configs shipped in `configs/`, embedded for `mtlrp config --scenario`.
pub const SCENARIOS: [(&str, &str); 3] = [
    ("two-cars-static", include_str!("../../configs/two-cars-static.toml")),
    ("two-cars-dynamic", include_str!("../../configs/two-cars-dynamic.toml")),
    ("three-cars-static", include_str!("../../configs/three-cars-static.toml")),
];

/// Each key (`section.key`) and what it means.
pub const MEANINGS: &[(&str, &str)] = &[
    ("env.n_cars", "cars, one per lane; there are as many tasks as cars"),
    ("env.cue", "how the observation shows the task: \"static\" (a coloured patch) or \"dynamic\" (the car that moves)"),
    ("env.episode_steps", "steps per episode"),
    ("env.velocities", "commanded velocities, one per action, ascending; a safe step's reward is its velocity"),
    ("env.lap_length", "a car at velocity v moves v / lap_length laps per step"),
    ("env.velocity_noise", "standard deviation σ of the multiplicative velocity noise v·(1 + N(0, σ²))"),
    ("env.crash_reward", "reward of a crash (the car stays where it was)"),
    ("env.image_size", "side of the square observation, in pixels (N = 3 · side²)"),
    ("env.render_scale", "the scene is rendered at image_size · render_scale pixels and area-averaged down"),
    ("env.car_radius", "radius of a car's disc, in image units (0 to 1 across the image)"),
    ("env.lane_spacing", "distance between neighbouring lanes, in image units"),
    ("env.track_margin", "tarmac beyond the outermost lane, in image units"),
    ("env.cue_patch", "side of the static cue's patch in the top-left corner, in pixels"),
    ("env.random_start", "start every car at a uniformly random lap progress (else at the start line)"),
    ("env.car_colours", "RGB of the cars in lane order; the first is driven under the dynamic cue"),
    ("env.background_colour", "RGB of the ground around the track"),
    ("env.track_colour", "RGB of the tarmac"),
    ("env.track.width", "width of the centre line's rectangle, in image units"),
    ("env.track.height", "height of the centre line's rectangle, in image units"),
    ("env.track.corners", "the four corners in driving order (top-right, bottom-right, bottom-left, top-left): the radius of the centre line there and the speed_limit above which a car crashes (none: no limit)"),
    ("collect.epsilon", "probability of a uniformly random action in ε-greedy exploration"),
    ("collect.episodes_per_task", "episodes per task that `mtlrp collect` records (one per task per round)"),
    ("model.method", "\"mtlrp\" (the gated network, Eq. 2) or \"lrp\" (one linear map)"),
    ("model.gates", "T: gate units of MT-LRP (more than the tasks there are)"),
    ("model.state_dim", "M: state dimensions of MT-LRP, per task"),
    ("model.lrp_state_dim", "M of the LRP baseline"),
    ("model.phi_pre", "features shared by every task before the gating tensor: [] the identity (the paper), [F] one linear layer, [H, F] a ReLU layer and then F features"),
    ("loss.task_coherence", "task-coherence terms: \"none\", \"consistency\", \"separation\" or \"both\" (Fig. 7)"),
    ("loss.temporal", "weight of the temporal-coherence prior"),
    ("loss.proportionality", "weight of the proportionality prior"),
    ("loss.causality", "weight of the causality prior (the paper: 1)"),
    ("loss.repeatability", "weight of the repeatability prior"),
    ("loss.task_coherence_weight", "ω_τ, the weight of the task-coherence terms"),
    ("loss.l1", "L1 weight on φ's weights"),
    ("train.epochs", "passes over the training transitions, at least"),
    ("train.min_steps", "Adam steps, at least: small datasets get more epochs (0: epochs alone)"),
    ("train.restarts", "initialisations trained on the same minibatches; the lowest final training loss is kept (Fig. 5 trains 4: three cars needed them)"),
    ("train.lr", "Adam's learning rate at the first epoch (the paper: 0.005, constant)"),
    ("train.final_lr", "Adam's learning rate at the last epoch, reached geometrically from train.lr (train.lr: constant)"),
    ("train.batch_size", "transitions per minibatch (B; the pair terms are over B × B pairs)"),
    ("train.validation_fraction", "fraction of episodes held out for the validation losses (0: none)"),
    ("train.adam_epsilon", "Adam's ε"),
    ("rl.k", "nearest prototypes per state in kNN-TD"),
    ("rl.gamma", "discount factor γ"),
    ("rl.prototypes", "\"sample\" (n_prototypes stored states), \"grid\" (grid_size points per dimension) or \"auto\" (a grid up to 3-D states)"),
    ("rl.grid_size", "grid points per state dimension"),
    ("rl.n_prototypes", "prototypes drawn from the stored states when sampling"),
    ("rl.max_sweeps", "most batch TD sweeps"),
    ("rl.tolerance", "stop when no Q-value moves by more than this in a sweep"),
    ("rl.prior_weight", "prior weight c towards Q = 0 for (prototype, action) pairs with little data"),
    ("rl.test_episodes_per_task", "greedy test episodes per task in an evaluation (the paper: 1)"),
    ("rl.final_test_episodes_per_task", "further greedy test episodes per task at an experiment's last stage, in a column of their own (0: none)"),
    ("rl.pca_components", "dimensions of the PCA baseline"),
    ("experiment.title", "title of the figure"),
    ("experiment.methods", "methods to compare: mtlrp, mtlrp-none, mtlrp-consistency, mtlrp-separation, lrp-M, pca-M, raw, true-position, random, oracle"),
    ("experiment.repetitions", "independent repetitions, each its own seed"),
    ("experiment.episodes_per_task", "rounds of one episode per task (the paper: 40, 8 000 samples with two tasks)"),
    ("experiment.retrain_every", "rounds between relearning the representation and the policies (and evaluating)"),
    ("experiment.seed", "base seed of the repetitions"),
    ("experiment.threads", "worker threads (0: all cores); results do not depend on it"),
    ("experiment.figure", "\"curve\": learning curves over d (Fig. 3, 5); \"bars\": final rewards (Fig. 7)"),
    ("experiment.warm_start", "from the second stage on, train each encoder from the previous stage's kept one plus one fresh restart, on a shorter budget (false: relearn from scratch, the paper)"),
    ("experiment.warm_start_budget", "the share of train.epochs and train.min_steps a warm-started training gets (rounded up)"),
];

/// The keys of `cfg` as written to TOML, each with its value, section by section in file order
/// (a nested table such as `env.track` is a section of its own, after its parent's keys).
pub fn keys_and_values(cfg: &Config) -> Vec<(String, Vec<(String, toml::Value)>)> {
    let table = toml::Table::try_from(cfg).expect("configs serialise to TOML");
    let mut sections = Vec::new();
    for (name, value) in table {
        flatten_section(&name, value, &mut sections);
    }
    sections
}

fn flatten_section(name: &str, value: toml::Value, sections: &mut Vec<(String, Vec<(String, toml::Value)>)>) {
    let toml::Value::Table(table) = value else { return };
    let (nested, plain): (Vec<_>, Vec<_>) = table.into_iter().partition(|(_, v)| v.is_table());
    sections.push((name.to_string(), plain.into_iter().map(|(k, v)| (k, tidy(v))).collect()));
    for (key, value) in nested {
        flatten_section(&format!("{name}.{key}"), value, sections);
    }
}

/// Floats that are f32 in the config (the colours) as the user writes them: 0.15, not its f32
/// widened to 0.15000000596046448; they parse back to the same f32.
fn tidy(value: toml::Value) -> toml::Value {
    match value {
        toml::Value::Float(x) if (x as f32) as f64 == x => {
            toml::Value::Float((x as f32).to_string().parse().expect("a float's own text parses"))
        }
        toml::Value::Array(items) => toml::Value::Array(items.into_iter().map(tidy).collect()),
        toml::Value::Table(table) => toml::Value::Table(table.into_iter().map(|(k, v)| (k, tidy(v))).collect()),
        other => other,
    }
}

fn meaning(key: &str) -> &'static str {
    MEANINGS.iter().find(|(k, _)| *k == key).map_or("", |(_, m)| m)
}

/// The range validation accepts for `key`: from [`Config::ranges`]; a per-entry check
/// (`env.track.corners[0].radius`) stands for its list.
fn range<'a>(ranges: &'a BTreeMap<String, String>, key: &str) -> Option<&'a str> {
    ranges
        .get(key)
        .or_else(|| ranges.iter().find(|(k, _)| k.starts_with(&format!("{key}["))).map(|(_, v)| v))
        .map(|s| s.as_str())
}

/// `cfg` as TOML, every key with its meaning and range in a comment above it; it parses back
/// to `cfg`. `title` heads it.
pub fn commented_toml(cfg: &Config, title: &str) -> String {
    let ranges = cfg.ranges();
    let mut out = format!("# {title}\n# Every key with its value; a file needs only the keys it changes.\n");
    for (section, keys) in keys_and_values(cfg) {
        writeln!(out, "\n[{section}]").expect("String");
        for (key, value) in keys {
            let full = format!("{section}.{key}");
            let mut comment = meaning(&full).to_string();
            if let Some(r) = range(&ranges, &full) {
                write!(comment, " ({r})").expect("String");
            }
            writeln!(out, "# {comment}\n{key} = {value}").expect("String");
        }
    }
    out
}

/// The key table of docs/config-keys.md: key, default, range, meaning.
pub fn markdown_table(cfg: &Config) -> String {
    let ranges = cfg.ranges();
    let mut out = String::from("| key | default | range | meaning |\n| --- | --- | --- | --- |\n");
    for (section, keys) in keys_and_values(cfg) {
        for (key, value) in keys {
            let full = format!("{section}.{key}");
            let text = value.to_string();
            let shown = if text.len() > 40 { "(long: see `mtlrp config`)".into() } else { format!("`{text}`") };
            let cell = |s: &str| s.replace('|', "\\|");
            writeln!(
                out,
                "| `{full}` | {} | {} | {} |",
                cell(&shown),
                cell(range(&ranges, &full).unwrap_or("")),
                cell(meaning(&full))
            )
            .expect("String");
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all_keys(cfg: &Config) -> Vec<String> {
        keys_and_values(cfg)
            .into_iter()
            .flat_map(|(s, keys)| keys.into_iter().map(move |(k, _)| format!("{s}.{k}")))
            .collect()
    }

    #[test]
    fn every_key_has_a_meaning_and_every_meaning_a_key() {
        let keys = all_keys(&Config::default());
        for key in &keys {
            assert!(!meaning(key).is_empty(), "{key} has no meaning in MEANINGS");
        }
        for (key, _) in MEANINGS {
            assert!(keys.iter().any(|k| k == key), "MEANINGS names {key}, which the config does not have");
        }
        assert_eq!(keys.len(), MEANINGS.len());
    }

    #[test]
    fn the_commented_config_parses_back_to_itself_for_every_shipped_scenario() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
        for name in
            ["two-cars-static.toml", "two-cars-dynamic.toml", "three-cars-static.toml", "fig7-task-coherence.toml"]
        {
            let cfg = Config::load(&dir.join(name)).unwrap();
            let text = commented_toml(&cfg, name);
            assert_eq!(Config::parse(&text, std::path::Path::new(name)).unwrap(), cfg, "{name}");
        }
        let text = commented_toml(&Config::default(), "defaults");
        assert!(
            text.contains(
                "# cars, one per lane; there are as many tasks as cars (an integer from 1 to 4)\nn_cars = 2\n"
            ),
            "{text}"
        );
        assert!(text.contains("(from 1 to 64)\nrestarts = 2\n"), "{text}");
    }

    #[test]
    fn validation_reports_a_range_for_nearly_every_key() {
        let cfg = Config::default();
        let ranges = cfg.ranges();
        let without: Vec<String> = all_keys(&cfg).into_iter().filter(|k| range(&ranges, k).is_none()).collect();
        // Free text and free choices: the title, seeds, booleans and the enumerated kinds
        // (whose values serde checks by name).
        let free = [
            "env.cue",
            "env.random_start",
            "model.method",
            "loss.task_coherence",
            "rl.prototypes",
            "experiment.title",
            "experiment.seed",
            "experiment.figure",
            "experiment.warm_start",
        ];
        assert_eq!(without, free, "keys without a range");
    }
}
