//! `report.md` of `mtlrp reproduce`: the paper's claims beside what was measured, results at
//! small and full data, and the figures. The claims are checked with fixed rules, stated in the
//! table; a claim that does not hold says so with its numbers.

use std::fmt::Write as _;
use std::path::Path;

use super::claims::{calibration, claims, tracking_table};
use super::reproduce::Inspected;
use super::results::{Point, Summary};
use super::verdict::Verdict;
use super::Outcome;
use crate::config::{Config, Figure};
use crate::progress::count;
use crate::representation::inspect::decimals;

fn fmt(p: Option<&Point>) -> String {
    p.map_or("—".into(), |p| format!("{:.2} ± {:.2}", p.reward, p.reward_sem))
}

/// The d at which to report "small data" and "all data" for a run: the stage nearest 2 000
/// samples and the last one (the same stage where the last is the one nearest 2 000: Fig. 7's
/// one stage, `--quick`).
fn checkpoints(summary: &Summary) -> (usize, usize) {
    let stages = || summary.methods.iter().flat_map(|(_, c)| c.iter()).map(|p| p.samples);
    let small = stages().min_by_key(|d| d.abs_diff(2000)).unwrap_or(0);
    (small, stages().max().unwrap_or(0))
}

/// How the claims are judged, above the table.
const CLAIMS_INTRO: &str = "Each claim of the paper's §5 with the rule it is judged by. Methods share each \
repetition's data and seeds, so two methods are compared on the per-repetition paired difference: its mean ± s.e., \
its 90 % t interval and how many repetitions go each way. \"Above\" needs the interval above 0; \"on par\" is an \
equivalence test (the interval inside ±10 % of the reference method's mean); \"as good as\" and \"close to\" are \
non-inferiority tests (the interval above −10 %). A claim **holds** when its interval passes at every part, reads \
**partly** when only the point estimate passes somewhere, and **no** when the point estimate fails. Claims over a \
range of data are judged at every stage from where the curves have risen (the true position has reached half its \
final reward), with the worst stage shown. Fewer than 5 repetitions are not judged by an interval.";

/// What the tracking table counts, above it.
const TRACKING_INTRO: &str = "A stage-encoder tracks every task where each task's controlled car's position is \
fitted from the states with R² ≥ 0.8 (`representation::position_fit`). Rows below 2 500 samples start where the \
curves have risen; rows above end before the last stage, whose encoders the Fig. 4 claim judges. The last column \
is (1 − rate)^n: how likely n final encoders all track at the rate above 2 500 samples.";

/// `report.md` for the `outcomes` of every figure config and the inspected encoders'
/// `figures`; `scale` is the report's first paragraph (its scale and what that means),
/// `wall_time` how long it took.
pub fn render_report(
    scale: &str,
    out: &Path,
    outcomes: &[(&str, Config, Outcome)],
    figures: &[Inspected],
    wall_time: &str,
) -> String {
    let mut md = String::new();
    writeln!(md, "# mtlrp: reproduction of Raffin et al., multi-task state representation learning\n").unwrap();
    writeln!(md, "{scale}\n").unwrap();
    writeln!(md, "Wall time: {wall_time}. Output folder: `{}`.\n", out.display()).unwrap();
    writeln!(md, "## Claims\n").unwrap();
    writeln!(md, "{}\n", CLAIMS_INTRO).unwrap();
    md.push_str(&claims_table(outcomes));
    md.push_str(&weak_claims(outcomes));
    if let Some(line) = calibration(outcomes) {
        writeln!(md, "\n{line}").unwrap();
    }
    writeln!(md, "\n### Tracking at every stage\n").unwrap();
    writeln!(md, "{TRACKING_INTRO}\n").unwrap();
    md.push_str(&tracking_table(outcomes));
    writeln!(md, "\n## Results at small and full data\n").unwrap();
    for (name, cfg, o) in outcomes {
        let (small, full) = checkpoints(&o.summary);
        writeln!(md, "### {} (`{name}`)\n", o.summary.title).unwrap();
        if full == 0 {
            writeln!(md, "No finished stage yet ({} unfinished).\n", count(o.unfinished, "job")).unwrap();
            continue;
        }
        let low_noise = cfg.rl.final_test_episodes_per_task;
        // Where the last stage is the one nearest 2 000, a small-data column would repeat it.
        let small = (small < full).then_some(small);
        let mut header = vec!["method".to_string()];
        header.extend(small.map(|d| format!("d = {d}")));
        header.extend([format!("d = {full}"), format!("d = {full}, {low_noise} test episodes per task")]);
        md.push_str(&row(&header.iter().map(String::as_str).collect::<Vec<_>>()));
        md.push_str(&row(&vec!["---"; header.len()]));
        for (m, _) in &o.summary.methods {
            let last = o.summary.exactly(m, full);
            let final_reward = last
                .and_then(|p| Some(format!("{:.2} ± {:.2}", p.final_reward?, p.final_reward_sem?)))
                .unwrap_or_else(|| "—".into());
            let mut cells = vec![m.clone()];
            cells.extend(small.map(|d| fmt(o.summary.exactly(m, d))));
            cells.extend([fmt(last), final_reward]);
            md.push_str(&row(&cells.iter().map(String::as_str).collect::<Vec<_>>()));
        }
        let figure = match cfg.experiment.figure {
            Figure::Bars => "final-rewards.png",
            Figure::Curve => "learning-curves.png",
        };
        writeln!(md, "\n![{name}]({name}/{figure})\n").unwrap();
    }
    writeln!(md, "## Deviations from the paper\n").unwrap();
    let configs: Vec<(&str, &Config)> = outcomes.iter().map(|(name, cfg, _)| (*name, cfg)).collect();
    md.push_str(&deviations_table(&configs));
    md.push_str(&inspected_section(out, figures));
    md
}

/// Fig. 4 and Fig. 6 of the inspected encoders, figure by figure, and the numbers that test
/// the paper's reading of Fig. 6 (see [`crate::representation::geometry`]).
fn inspected_section(out: &Path, figures: &[Inspected]) -> String {
    let mut md = String::from("\n## Fig. 4 and Fig. 6 (repetition 0, all data)\n\n");
    if figures.is_empty() {
        md.push_str("No final encoder of repetition 0 to inspect yet.\n");
        return md;
    }
    md.push_str(GEOMETRY_INTRO);
    md.push_str("\n\n| figure | method | task (lane) | radial spread | lap phase coherence | R² of the state from the position | all tasks: R² from the position / from the position and the task | ring centres apart (radii) |\n");
    md.push_str("| --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for f in figures {
        let Some(g) = &f.inspection.report.geometry else { continue };
        for ring in &g.per_task {
            let whole = format!("{} / {}", decimals(g.from_position_r2, 3), decimals(g.from_position_and_task_r2, 3));
            md.push_str(&row(&[
                f.figure,
                f.method,
                &ring.task.to_string(),
                &decimals(ring.radial_spread, 3),
                &decimals(ring.lap_phase_coherence, 3),
                &decimals(ring.from_position_r2, 3),
                &whole,
                &decimals(g.centre_separation, 2),
            ]));
        }
    }
    for f in figures {
        writeln!(md, "\n### {} {}\n", f.figure, f.method).unwrap();
        for path in f.inspection.written.iter().filter(|p| p.extension().is_some_and(|e| e == "png")) {
            let rel = path.strip_prefix(out).unwrap_or(path);
            writeln!(md, "![{}]({})\n", rel.display(), rel.display()).unwrap();
        }
    }
    md
}

const GEOMETRY_INTRO: &str = "The paper explains LRP-2's success on the dynamic cue by its states forming two circles, \
one per lane (the task is the controlled car's lane). Per task: the radial spread of the states around their best-fitting \
circle (0: a ring; about 0.5 or more: a disc or a blob), how closely the angle around it follows the lap (1: one turn per \
lap), and the R² of the state from an affine map of the car's position. Over all tasks: the R² from the position alone \
and with a per-task offset, and the distance between the nearest ring centres in mean radii. Rings need 2-D states \
(– for LRP-4); MT-LRP's tasks have states of their own, so its distance between centres compares nothing.";

/// A Markdown table row of `cells`, each escaped: a `|` inside a cell (as in the rule
/// "|mean + 84.9| ≤ …") would otherwise end it, and a line break would end the row.
pub(super) fn row(cells: &[&str]) -> String {
    let escaped: Vec<String> = cells.iter().map(|c| c.replace('|', "\\|").replace('\n', " ")).collect();
    format!("| {} |\n", escaped.join(" | "))
}

/// The claims table: every claim of [`claims`], its measurement, its test and its verdict —
/// or, where a figure it needs has unfinished jobs (a `--partial` merge), so that its last
/// stage is not the final one, "not final" and why.
fn claims_table(outcomes: &[(&str, Config, Outcome)]) -> String {
    let mut md = String::from(
        "| claim (paper) | measured (per repetition, paired) | test | verdict |\n| --- | --- | --- | --- |\n",
    );
    for c in claims(outcomes) {
        let pending: Vec<String> = outcomes
            .iter()
            .filter(|(name, _, o)| c.needs.contains(name) && o.unfinished > 0)
            .map(|(name, _, o)| format!("{name}: {} unfinished", count(o.unfinished, "job")))
            .collect();
        let verdict = if pending.is_empty() { c.verdict.cell() } else { format!("not final ({})", pending.join("; ")) };
        md.push_str(&row(&[&c.claim, &c.measured, &c.test, &verdict]));
    }
    let empty: Vec<&str> = outcomes.iter().filter(|(_, _, o)| o.rows.is_empty()).map(|(n, _, _)| *n).collect();
    if !empty.is_empty() {
        writeln!(md, "\nLeft out: the claims on {} (no finished stage yet).", empty.join(", ")).unwrap();
    }
    md
}

/// The claims that read partly or no, said plainly under the table.
fn weak_claims(outcomes: &[(&str, Config, Outcome)]) -> String {
    let claims = claims(outcomes);
    let named = |v: Verdict| -> Vec<String> {
        claims.iter().filter(|c| c.verdict == v).map(|c| format!("“{}”", c.claim)).collect()
    };
    let mut md = String::new();
    for (verdict, words) in [(Verdict::Partly, "partly"), (Verdict::No, "no")] {
        let names = named(verdict);
        if !names.is_empty() {
            writeln!(
                md,
                "\n{} {} **{words}**: {}.",
                names.len(),
                if names.len() == 1 { "claim reads" } else { "claims read" },
                names.join("; ")
            )
            .unwrap();
        }
    }
    md
}

/// "N hold, N partly, N no, N not judged" of the claims of `outcomes`: the last line of the
/// terminal output of `reproduce`.
pub fn claims_summary(outcomes: &[(&str, Config, Outcome)]) -> String {
    let claims = claims(outcomes);
    let n = |f: &dyn Fn(&Verdict) -> bool| claims.iter().filter(|c| f(&c.verdict)).count();
    format!(
        "{} claims: {} hold, {} partly, {} no, {} not judged",
        claims.len(),
        n(&|v| *v == Verdict::Holds),
        n(&|v| *v == Verdict::Partly),
        n(&|v| *v == Verdict::No),
        n(&|v| matches!(v, Verdict::NotJudged(_)))
    )
}

/// `value` of the first figure's config, followed by the figures whose value differs:
/// "2 (fig5-three-cars: 4)".
fn per_figure<T: PartialEq + std::fmt::Display>(configs: &[(&str, &Config)], value: impl Fn(&Config) -> T) -> String {
    let first = value(configs[0].1);
    let others: Vec<String> = configs
        .iter()
        .filter(|(_, cfg)| value(cfg) != first)
        .map(|(name, cfg)| format!("{name}: {}", value(cfg)))
        .collect();
    if others.is_empty() {
        first.to_string()
    } else {
        format!("{first} ({})", others.join(", "))
    }
}

/// What mtlrp does that the paper does not fix, or does differently, and why (the values
/// from the first figure's config, and where a figure sets another, that too). The report's
/// section, and docs/implementation.md's (a test checks that the two agree).
pub fn deviations_table(configs: &[(&str, &Config)]) -> String {
    let cfg = configs[0].1;
    let t = &cfg.train;
    let rl = &cfg.rl;
    let limited: Vec<String> =
        cfg.env.track.corners.iter().filter_map(|c| c.speed_limit).map(|l| format!("{l}")).collect();
    let rows = [
        (
            "the track",
            format!("one tight hairpin with a speed limit ({}), three sweeping corners without one", limited.join(", ")),
            "the paper gives no track; this one is calibrated so that a random driver earns about −85 per episode (the paper's −84.9) while knowing the position pays (oracle ≥ 1.5 × the best constant velocity)",
        ),
        (
            "a crash",
            "−10 and the car stays where it was at the start of the step".into(),
            "the paper says a crash is a negative reward; staying put makes a crash cost the distance too",
        ),
        (
            "γ",
            format!("{}", rl.gamma),
            "not given in the paper; with 100-step episodes and no terminal state, 0.8 looks about five steps ahead, the reach of the hairpin",
        ),
        (
            "kNN-TD schedule",
            format!("batch TD(0) sweeps to the fixed point (tolerance {}), k = {}", rl.tolerance, rl.k),
            "the fixed point that online kNN-TD with decaying α approaches, without a learning rate to tune and independent of data order",
        ),
        (
            "prototypes",
            format!("{:?}: {} per policy for every method", rl.prototypes, rl.n_prototypes).to_lowercase(),
            "the paper does not say; one scheme for every representation, so that the RL favours no state dimension (the true-position policy reaches 93 % of the oracle with it, 92 % with a 16 × 16 grid)",
        ),
        (
            "causality weight ω_c",
            format!("{}", cfg.loss.causality),
            "the paper's 1 lets most encoders on Fig. 5's three-car data, and many on the two-car data, settle on a state of an uncontrolled car, which only causality (a reward that differs under the same action) tells from the controlled one; 2 removed most of them on the final datasets of Fig. 3 and Fig. 5, 4 was worse (docs/experiments.md); the whole protocol under the paper's ω_c and learning rate: docs/results/paper-settings.md",
        ),
        (
            "Adam's learning rate",
            if t.lr == t.final_lr {
                format!("{}, constant", t.lr)
            } else {
                format!("{} at the first epoch, falling geometrically to {} at the last", t.lr, t.final_lr)
            },
            "the paper's constant 0.005 leaves the weights noisy: the dynamic cue's states were a jittering ring (affine R² 0.67–0.80) whose priors are 5–7 × those of its own affine image; falling to 0.0005, with 60 epochs, no kept encoder had a task below 0.8 on 30 final two-car datasets (2 restarts) and 12 three-car ones (4 restarts; docs/experiments.md); under the paper's rate and ω_c on the whole protocol, 0 of 5 dynamic-cue and 1 of 5 three-car MT-LRP encoders tracked every task (docs/results/paper-settings.md)",
        ),
        (
            "training budget",
            format!("at least {} and {}", count(t.epochs, "epoch"), count(t.min_steps, "Adam step")),
            "the paper gives no epoch count; a step floor gives small data as many steps as large, and 60 epochs (not 30) take three-car encoders off a mix of two cars (chosen by the failure-rate tables, docs/experiments.md)",
        ),
        (
            "restarts",
            format!(
                "{} initialisations, the lowest final training loss kept (no labels)",
                per_figure(configs, |c| c.train.restarts)
            ),
            "not in the paper; at the paper's ω_c = 1 the lowest loss was often a wrong-car encoder's (9 of 10 of Fig. 5's final datasets); at ω_c = 2 and the falling rate every training on 10 final two-car datasets passed, but with three cars the lower loss of 2 restarts kept a state that mixes two cars on 2 of 10 fresh datasets (and 1 of 10 others), where the lowest of 4 kept the right state on all 12 retrained (docs/experiments.md)",
        ),
        (
            "input normalisation",
            "per-pixel mean subtracted, one global standard deviation".into(),
            "as the original LRP code; raw [0, 1] inputs let the gate collapse onto one unit",
        ),
        (
            "evaluation",
            format!(
                "the paper's {} greedy test episode per task per stage, and at the last stage {} more per task in a column of their own",
                rl.test_episodes_per_task, rl.final_test_episodes_per_task
            ),
            "one greedy episode is noisy (a repeated crash costs about −90); the low-noise figure tells a bad policy from an unlucky episode",
        ),
    ];
    let mut md = String::from("| what | mtlrp | why |\n| --- | --- | --- |\n");
    for (what, ours, why) in rows {
        md.push_str(&row(&[what, &ours, why]));
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::job::StageRow;
    use crate::experiment::results::summarise;

    fn outcome(unfinished: usize) -> Outcome {
        Outcome { rows: Vec::new(), summary: summarise("t", &[], &[]), seconds: 0.0, unfinished }
    }

    /// Rows of `method` at stage `d`, one per reward (repetition 0, 1, …).
    fn rows(method: &str, d: usize, rewards: &[f64]) -> Vec<StageRow> {
        rewards
            .iter()
            .enumerate()
            .map(|(rep, &reward)| StageRow {
                method: method.into(),
                repetition: rep,
                samples: d,
                reward,
                reward_per_task: vec![reward; 2],
                ..StageRow::default()
            })
            .collect()
    }

    fn with_rows(rows: Vec<StageRow>, unfinished: usize) -> Outcome {
        Outcome { rows, summary: summarise("t", &[], &[]), seconds: 0.0, unfinished }
    }

    /// The verdict cell of the claim row whose text starts with `claim`.
    fn verdict(table: &str, claim: &str) -> String {
        let line = table.lines().find(|l| l.starts_with(&format!("| {claim}"))).expect(claim);
        line.trim_end_matches(" |").rsplit(" | ").next().unwrap().to_string()
    }

    /// The measured cell of the claim row whose text starts with `claim`.
    fn measured(table: &str, claim: &str) -> String {
        let line = table.lines().find(|l| l.starts_with(&format!("| {claim}"))).expect(claim);
        line.split(" | ").nth(1).unwrap().to_string()
    }

    /// The dynamic cue at one stage: MT-LRP earns 7 in each of 5 repetitions, LRP-4 7 minus
    /// `gaps`.
    fn dynamic(gaps: &[f64]) -> Outcome {
        let lrp: Vec<f64> = gaps.iter().map(|g| 7.0 - g).collect();
        with_rows([rows("mtlrp", 8000, &[7.0; 5]), rows("lrp-4", 8000, &lrp)].concat(), 0)
    }

    #[test]
    fn on_par_is_an_equivalence_test_on_the_paired_interval_worked_out_by_hand() {
        let cfg = Config::default();
        let claim = "dynamic cue: lrp-4 on par";
        // lrp-4 − mtlrp = −0.4 … −0.8: mean −0.6, s.e. sqrt(0.025 / 5) = 0.0707, t(0.95, 4) =
        // 2.132, 90 % [−0.751, −0.449]. The margin is 10 % of MT-LRP's 7: 0.7. The point
        // estimate is inside, the interval is not: partly.
        let table = claims_table(&[("fig3-dynamic", cfg.clone(), dynamic(&[0.4, 0.5, 0.6, 0.7, 0.8]))]);
        assert_eq!(verdict(&table, claim), "**partly**", "{table}");
        assert_eq!(
            measured(&table, claim),
            "fig3-dynamic: lrp-4 − mtlrp at d = 8000: -0.60 ± 0.07, 90 % [-0.75, -0.45], higher in 0 of 5"
        );
        // −0.1 … −0.5: 90 % [−0.451, −0.149], inside ±0.7: holds. −0.6 … −1.0: mean −0.8: no.
        let table = claims_table(&[("fig3-dynamic", cfg.clone(), dynamic(&[0.1, 0.2, 0.3, 0.4, 0.5]))]);
        assert_eq!(verdict(&table, claim), "holds", "{table}");
        let table = claims_table(&[("fig3-dynamic", cfg, dynamic(&[0.6, 0.7, 0.8, 0.9, 1.0]))]);
        assert_eq!(verdict(&table, claim), "**no**", "{table}");
    }

    #[test]
    fn two_repetitions_are_not_judged_by_an_interval() {
        let rows = [rows("mtlrp", 2000, &[7.0, 7.0]), rows("lrp-4", 2000, &[1.0, 9.0])].concat();
        let table = claims_table(&[("fig3-dynamic", Config::default(), with_rows(rows, 0))]);
        assert_eq!(
            verdict(&table, "dynamic cue: lrp-4 on par"),
            "not judged (at this scale: 2 repetitions; a 90 % interval needs at least 5)"
        );
    }

    #[test]
    fn a_claim_on_a_figure_with_unfinished_jobs_is_not_final_rather_than_judged() {
        let cfg = Config::default();
        let gaps = [0.1, 0.2, 0.3, 0.4, 0.5];
        let done = claims_table(&[("fig3-dynamic", cfg.clone(), dynamic(&gaps))]);
        let unfinished = with_rows(dynamic(&gaps).rows, 3);
        let partial =
            claims_table(&[("fig3-static", cfg.clone(), static_cue(&[2000, 8000])), ("fig3-dynamic", cfg, unfinished)]);
        let on_par = "dynamic cue: lrp-4 on par";
        assert_eq!(verdict(&done, on_par), "holds", "{done}");
        assert_eq!(verdict(&partial, on_par), "not final (fig3-dynamic: 3 jobs unfinished)", "{partial}");
        // A finished figure without the methods a claim compares: not judged, and why.
        let above = "static cue: MT-LRP above";
        assert_eq!(verdict(&partial, above), "not judged (nothing to compare)", "{partial}");
        let upper = "Fig. 3: no method reaches";
        assert_eq!(verdict(&partial, upper), "not final (fig3-dynamic: 3 jobs unfinished)");
    }

    #[test]
    fn a_figure_with_no_finished_stage_says_so_rather_than_d_0_or_nan() {
        let cfg = Config::default();
        let outcomes = [("fig3-static", cfg.clone(), outcome(60)), ("fig5-three-cars", cfg, outcome(60))];
        let md = render_report("Scale: full.", Path::new("out"), &outcomes, &[], "1 s");
        assert!(md.contains("No finished stage yet (60 jobs unfinished)."), "{md}");
        assert!(md.contains("Left out: the claims on fig3-static, fig5-three-cars (no finished stage yet)."), "{md}");
        assert!(!md.contains("d = 0") && !md.contains("NaN"), "{md}");
    }

    fn curve(ds: &[usize]) -> Outcome {
        curves(&[("mtlrp", ds)])
    }

    fn curves(methods: &[(&str, &[usize])]) -> Outcome {
        let point = |samples: usize| Point {
            samples,
            repetitions: 10,
            reward: samples as f64 / 1000.0,
            reward_sem: 0.0,
            entropy: None,
            purity: None,
            gates_used: None,
            worst_purity: None,
            worst_position_r2: None,
            encoders_tracking_every_task: None,
            final_reward: None,
            final_reward_sem: None,
        };
        let methods = methods.iter().map(|(m, ds)| (m.to_string(), ds.iter().map(|&d| point(d)).collect())).collect();
        let summary = Summary { title: "t".into(), methods };
        Outcome { rows: Vec::new(), summary, seconds: 0.0, unfinished: 0 }
    }

    #[test]
    fn the_small_data_column_names_its_stage_and_a_one_stage_figure_has_none() {
        let cfg = Config::default();
        let outcomes = [
            ("fig5-three-cars", cfg.clone(), curve(&[1800, 2400, 12000])),
            ("fig7-task-coherence", cfg, curve(&[8000])),
        ];
        let md = render_report("Scale: full.", Path::new("out"), &outcomes, &[], "1 s");
        assert!(md.contains("| method | d = 1800 | d = 12000 | d = 12000, 20 test episodes per task |"), "{md}");
        assert!(md.contains("| mtlrp | 1.80 ± 0.00 | 12.00 ± 0.00 | — |"), "{md}");
        assert!(md.contains("| method | d = 8000 | d = 8000, 20 test episodes per task |"), "{md}");
        assert!(md.contains("| mtlrp | 8.00 ± 0.00 | — |"), "{md}");
        // No stage near 2 000: the smallest is shown under its own d. A method that has not
        // reached a stage yet (a partial merge) shows "—" there, not another stage's reward.
        let outcomes =
            [("fig5-three-cars", Config::default(), curves(&[("mtlrp", &[2400, 12000]), ("lrp-4", &[2400])]))];
        let md = render_report("Scale: full.", Path::new("out"), &outcomes, &[], "1 s");
        assert!(md.contains("| method | d = 2400 | d = 12000 |"), "{md}");
        assert!(md.contains("| lrp-4 | 2.40 ± 0.00 | — | — |"), "{md}");
    }

    /// The static cue with MT-LRP at 95 % of the true position's 7 at `ds` (5 repetitions).
    fn static_cue(ds: &[usize]) -> Outcome {
        let at =
            |d: usize| [rows("mtlrp", d, &[6.5, 6.6, 6.7, 6.6, 6.85]), rows("true-position", d, &[7.0; 5])].concat();
        with_rows(ds.iter().flat_map(|&d| at(d)).collect(), 0)
    }

    #[test]
    fn the_small_data_claim_is_judged_at_every_stage_below_2500_from_where_the_curves_rose() {
        let cfg = Config::default();
        let small = |o: Outcome| verdict(&claims_table(&[("fig3-static", cfg.clone(), o)]), "static cue: MT-LRP close");
        assert_eq!(small(static_cue(&[2000, 8000])), "holds");
        assert_eq!(
            small(static_cue(&[3000, 8000])),
            "not judged (no stage between d = 3000 and 2500)",
            "no stage below 2 500 at all"
        );
        // A first stage where the true position earns 1 (below half its final 7) is before the
        // curves have risen: not judged. One at 1 400 where MT-LRP earns 3 fails the claim.
        let mut early = static_cue(&[2000, 8000]);
        early.rows.extend([rows("mtlrp", 600, &[-50.0; 5]), rows("true-position", 600, &[1.0; 5])].concat());
        assert_eq!(small(early.clone()), "holds");
        early.rows.extend([rows("mtlrp", 1400, &[3.0; 5]), rows("true-position", 1400, &[7.0; 5])].concat());
        let table = claims_table(&[("fig3-static", cfg.clone(), early)]);
        assert_eq!(verdict(&table, "static cue: MT-LRP close"), "**no**", "{table}");
        assert!(
            measured(&table, "static cue: MT-LRP close")
                .starts_with("worst of 2 stages, d = 1400–2000: fig3-static: mtlrp − true-position at d = 1400: -4.00"),
            "{table}"
        );
    }

    #[test]
    fn a_setting_that_differs_between_figures_is_shown_for_each() {
        let mut three_cars = Config::default();
        three_cars.train.restarts = 4;
        let default = Config::default();
        let configs = [("fig3-static", &default), ("fig5-three-cars", &three_cars), ("fig7-task-coherence", &default)];
        let md = deviations_table(&configs);
        assert!(md.contains("| restarts | 2 (fig5-three-cars: 4) initialisations,"), "{md}");
        assert!(md.contains(&format!("| γ | {} |", Config::default().rl.gamma)), "{md}");
        assert!(md.contains("| Adam's learning rate | 0.005 at the first epoch, falling geometrically to 0.0005"));
        let mut constant = Config::default();
        constant.train.final_lr = constant.train.lr;
        let md = deviations_table(&[("fig3-static", &constant)]);
        assert!(md.contains("| Adam's learning rate | 0.005, constant |"), "{md}");
    }
}
