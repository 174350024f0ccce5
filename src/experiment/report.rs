//! `report.md` of `mtlrp reproduce`: the paper's claims beside what was measured, results at
//! small and full data, and the figures. The claims are checked with fixed rules, stated in the
//! table; a claim that does not hold says so with its numbers.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::results::{Point, Summary};
use super::Outcome;
use crate::config::{Config, Figure};
use crate::progress::count;

fn fmt(p: Option<&Point>) -> String {
    p.map_or("—".into(), |p| format!("{:.2} ± {:.2}", p.reward, p.reward_sem))
}

/// `x` to two decimals, or "—" where it could not be measured (a figure with no finished stage).
fn fmt_number(x: Option<f64>) -> String {
    x.map_or("—".into(), |x| format!("{x:.2}"))
}

/// "d = 8000", or, for a figure with no finished stage yet (a `--partial` merge), says so.
fn data_size(d: usize) -> String {
    if d == 0 {
        "no finished stage yet".into()
    } else {
        format!("d = {d}")
    }
}

/// The d at which to report "small data" and "all data" for a run: the stage nearest 2 000
/// samples and the last one (the same stage where the last is the one nearest 2 000: Fig. 7's
/// one stage, `--quick`).
fn checkpoints(summary: &Summary) -> (usize, usize) {
    let stages = || summary.methods.iter().flat_map(|(_, c)| c.iter()).map(|p| p.samples);
    let small = stages().min_by_key(|d| d.abs_diff(2000)).unwrap_or(0);
    (small, stages().max().unwrap_or(0))
}

/// `report.md` for the `outcomes` of every figure config and the inspected encoders'
/// `figures`; `scale` describes the run's scale in words, `wall_time` how long it took.
pub fn render_report(
    scale: &str,
    out: &Path,
    outcomes: &[(&str, Config, Outcome)],
    figures: &[(String, PathBuf)],
    wall_time: &str,
) -> String {
    let mut md = String::new();
    writeln!(md, "# mtlrp: reproduction of Raffin et al., multi-task state representation learning\n").unwrap();
    writeln!(md, "Scale: {scale}. Wall time: {wall_time}. Output folder: `{}`.\n", out.display()).unwrap();
    writeln!(md, "## Claims\n").unwrap();
    md.push_str(&claims_table(outcomes));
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
    md.push_str(&deviations_table(outcomes));
    writeln!(md, "\n## Fig. 4 and Fig. 6 (repetition 0, static cue, all data)\n").unwrap();
    for (method, path) in figures.iter().filter(|(_, p)| p.extension().is_some_and(|e| e == "png")) {
        let rel = path.strip_prefix(out).unwrap_or(path);
        writeln!(md, "{method}: ![{}]({})\n", rel.display(), rel.display()).unwrap();
    }
    md
}

/// A Markdown table row of `cells`, each escaped: a `|` inside a cell (as in the rule
/// "|mean + 84.9| ≤ …") would otherwise end it, and a line break would end the row.
fn row(cells: &[&str]) -> String {
    let escaped: Vec<String> = cells.iter().map(|c| c.replace('|', "\\|").replace('\n', " ")).collect();
    format!("| {} |\n", escaped.join(" | "))
}

/// One row: the claim, what was measured, the rule and whether it holds, judged on the
/// figures it `needs`.
struct Claim {
    claim: String,
    measured: String,
    rule: &'static str,
    holds: bool,
    needs: &'static [&'static str],
}

impl Claim {
    /// "yes", "**no**", or — where a figure it needs has unfinished jobs (a `--partial`
    /// merge), so that its last stage is not the final one — "not final" and why.
    fn verdict(&self, outcomes: &[(&str, Config, Outcome)]) -> String {
        let pending: Vec<String> = outcomes
            .iter()
            .filter(|(name, _, o)| self.needs.contains(name) && o.unfinished > 0)
            .map(|(name, _, o)| format!("{name}: {} unfinished", count(o.unfinished, "job")))
            .collect();
        match (pending.is_empty(), self.holds) {
            (false, _) => format!("not final ({})", pending.join("; ")),
            (true, true) => "yes".into(),
            (true, false) => "**no**".into(),
        }
    }
}

/// The figures whose final MT-LRP encoders the tracking claim judges.
const TRACKING: &[&str] = &["fig3-static", "fig3-dynamic", "fig5-three-cars"];
const FIG7: &[&str] = &["fig7-task-coherence"];

fn claims_table(outcomes: &[(&str, Config, Outcome)]) -> String {
    let find = |name: &str| outcomes.iter().find(|(n, _, _)| *n == name).map(|(_, _, o)| &o.summary);
    let mut claims = Vec::new();
    if let Some(s) = find("fig3-static") {
        let (small, full) = checkpoints(s);
        if let Some(r) = s.at("random", full) {
            let holds = (r.reward + 84.9).abs() <= 3.0 + 2.0 * r.reward_sem;
            claims.push(Claim {
                claim: "random agent ≈ −84.9 per episode".into(),
                measured: fmt(Some(r)),
                rule: "|mean + 84.9| ≤ 3 + 2 s.e.",
                holds,
                needs: &["fig3-static"],
            });
        }
        let mt = s.at("mtlrp", full);
        let others: Vec<(&str, Option<&Point>)> =
            ["lrp-4", "pca-20", "raw"].iter().map(|m| (*m, s.at(m, full))).collect();
        let holds = mt.is_some_and(|mt| others.iter().all(|(_, o)| o.is_some_and(|o| mt.reward > o.reward)));
        let measured = format!(
            "MT-LRP {}; {}",
            fmt(mt),
            others.iter().map(|(m, o)| format!("{m} {}", fmt(*o))).collect::<Vec<_>>().join("; ")
        );
        claims.push(Claim {
            claim: format!(
                "static cue: MT-LRP above LRP-4, PCA-20 and raw with all data (here {}; the paper: 8 000)",
                data_size(full)
            ),
            measured,
            rule: "MT-LRP mean > each",
            holds,
            needs: &["fig3-static"],
        });
        let (mt, tp) = (s.at("mtlrp", small), s.at("true-position", small));
        let holds = small < 2500 && matches!((mt, tp), (Some(a), Some(b)) if a.reward >= 0.9 * b.reward);
        let measured = format!("{}: MT-LRP {}, true position {}", data_size(small), fmt(mt), fmt(tp));
        claims.push(Claim {
            claim: "static cue: MT-LRP close to true position already for d < 2 500".into(),
            measured,
            rule: "MT-LRP ≥ 0.9 × true position",
            holds,
            needs: &["fig3-static"],
        });
    }
    if let Some(s) = find("fig3-dynamic") {
        let (_, full) = checkpoints(s);
        let (mt, l4, l2) = (s.at("mtlrp", full), s.at("lrp-4", full), s.at("lrp-2", full));
        let on_par = |a: Option<&Point>, b: Option<&Point>| match (a, b) {
            (Some(a), Some(b)) => {
                (a.reward - b.reward).abs()
                    <= (2.0 * (a.reward_sem.powi(2) + b.reward_sem.powi(2)).sqrt()).max(0.1 * a.reward.abs())
            }
            _ => false,
        };
        let measured = format!("MT-LRP {}, LRP-4 {}, LRP-2 {}", fmt(mt), fmt(l4), fmt(l2));
        claims.push(Claim {
            claim: "dynamic cue: LRP-4 (and LRP-2) on par with MT-LRP".into(),
            measured,
            rule: "|difference| ≤ max(2 s.e., 10 %)",
            holds: on_par(mt, l4) && on_par(mt, l2),
            needs: &["fig3-dynamic"],
        });
    }
    if let (Some(two), Some(three)) = (find("fig3-static"), find("fig5-three-cars")) {
        let gap = |s: &Summary| {
            let (_, full) = checkpoints(s);
            Some(s.at("mtlrp", full)?.reward - s.at("lrp-4", full)?.reward)
        };
        let (g2, g3) = (gap(two), gap(three));
        let holds = matches!((g2, g3), (Some(a), Some(b)) if b > a);
        let measured = format!("gap with three cars {}, with two {}", fmt_number(g3), fmt_number(g2));
        claims.push(Claim {
            claim: "three cars: the MT-LRP − LRP-4 gap larger than with two".into(),
            measured,
            rule: "gap₃ > gap₂ at full data",
            holds,
            needs: &["fig3-static", "fig5-three-cars"],
        });
    }
    if let Some(s) = find("fig3-static") {
        let (_, full) = checkpoints(s);
        if let Some(p) = s.at("mtlrp", full) {
            let (purity, entropy, used) =
                (p.purity.unwrap_or(0.0), p.entropy.unwrap_or(f64::NAN), p.gates_used.unwrap_or(0.0));
            let holds = purity >= 0.95 && entropy <= 0.1 && (used - 2.0).abs() < 1e-9;
            let measured =
                format!(
                    "purity {purity:.3} (worst repetition {:.3}), entropy {entropy:.4} nats, gates used {used:.1} (mean over repetitions)",
                    p.worst_purity.unwrap_or(f64::NAN)
                );
            claims.push(Claim {
                claim: "Fig. 4: one gate per task, χ entropy near zero".into(),
                measured,
                rule: "purity ≥ 0.95, entropy ≤ 0.1, 2 gates",
                holds,
                needs: &["fig3-static"],
            });
        }
    }
    claims.push(tracking_claim(outcomes));
    if let Some(s) = find("fig7-task-coherence") {
        let last = |m: &str| s.curve(m).and_then(|c| c.last());
        let (none, con, sep, both) =
            (last("mtlrp-none"), last("mtlrp-consistency"), last("mtlrp-separation"), last("mtlrp"));
        let reward = |p: Option<&Point>| p.map_or(f64::NAN, |p| p.reward);
        let entropy = |p: Option<&Point>| p.and_then(|p| p.entropy).unwrap_or(f64::NAN);
        let used = |p: Option<&Point>| p.and_then(|p| p.gates_used).unwrap_or(f64::NAN);
        let holds_none = entropy(none) > 0.5 && reward(none) < reward(both);
        claims.push(Claim {
            claim: "Fig. 7: without task coherence poor, χ high-entropy".into(),
            measured: format!("reward {}, entropy {:.3} nats (both: {})", fmt(none), entropy(none), fmt(both)),
            rule: "entropy > 0.5 and reward < both",
            holds: holds_none,
            needs: FIG7,
        });
        claims.push(Claim {
            claim: "Fig. 7: separation only poor, every gate used".into(),
            measured: format!("reward {}, gates used {:.1} (both: {})", fmt(sep), used(sep), fmt(both)),
            rule: "all 5 gates used and reward < both",
            holds: used(sep) >= 5.0 - 1e-9 && reward(sep) < reward(both),
            needs: FIG7,
        });
        let close = (reward(con) - reward(both)).abs() <= 0.1 * reward(both).abs().max(1.0);
        claims.push(Claim {
            claim: "Fig. 7: consistency only about as good as both".into(),
            measured: format!("consistency {}, both {}", fmt(con), fmt(both)),
            rule: "within 10 %",
            holds: close,
            needs: FIG7,
        });
    }
    let mut md = String::from(
        "| claim (paper) | measured (mean ± s.e. over repetitions) | rule | holds |\n| --- | --- | --- | --- |\n",
    );
    for c in claims {
        md.push_str(&row(&[&c.claim, &c.measured, c.rule, &c.verdict(outcomes)]));
    }
    md
}

/// Fig. 4's "the states trace the circuit", judged per encoder and per task: every final
/// MT-LRP encoder of the two- and three-car figures must give every task's car with R² ≥ 0.8.
fn tracking_claim(outcomes: &[(&str, Config, Outcome)]) -> Claim {
    let (mut tracking, mut encoders, mut worst, mut parts) = (0, 0, f64::INFINITY, Vec::new());
    for name in TRACKING {
        let Some((_, _, o)) = outcomes.iter().find(|(n, _, _)| *n == *name) else { continue };
        let Some(p) = o.summary.curve("mtlrp").and_then(|c| c.last()) else { continue };
        let (k, w) = (p.encoders_tracking_every_task.unwrap_or(0), p.worst_position_r2.unwrap_or(f64::NAN));
        tracking += k;
        encoders += p.repetitions;
        worst = if w.is_nan() || worst.is_nan() { f64::NAN } else { worst.min(w) };
        let stage = if o.unfinished > 0 { " (its last stage so far, not final)" } else { "" };
        parts.push(format!("{name} {k} of {}{stage}, worst {w:.3}", p.repetitions));
    }
    let measured = if parts.is_empty() {
        "no MT-LRP encoder gathered".into()
    } else {
        format!(
            "{tracking} of {encoders} final MT-LRP encoders have every task's position R² ≥ 0.8 ({}; worst {worst:.3})",
            parts.join("; ")
        )
    };
    Claim {
        claim: "Fig. 4: the states trace the circuit, for every task".into(),
        measured,
        rule: "every encoder, every task: R² ≥ 0.8",
        holds: encoders > 0 && tracking == encoders,
        needs: TRACKING,
    }
}

/// `value` of the first figure's config, followed by the figures whose value differs:
/// "2 (fig5-three-cars: 4)".
fn per_figure<T: PartialEq + std::fmt::Display>(
    outcomes: &[(&str, Config, Outcome)],
    value: impl Fn(&Config) -> T,
) -> String {
    let first = value(&outcomes[0].1);
    let others: Vec<String> = outcomes
        .iter()
        .filter(|(_, cfg, _)| value(cfg) != first)
        .map(|(name, cfg, _)| format!("{name}: {}", value(cfg)))
        .collect();
    if others.is_empty() {
        first.to_string()
    } else {
        format!("{first} ({})", others.join(", "))
    }
}

/// What mtlrp does that the paper does not fix, or does differently, and why (the values
/// from the first figure's config, and where a figure sets another, that too).
fn deviations_table(outcomes: &[(&str, Config, Outcome)]) -> String {
    let cfg = &outcomes[0].1;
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
            "the paper does not say; one scheme for every representation, so that RL does not favour a state dimension",
        ),
        (
            "causality weight ω_c",
            format!("{}", cfg.loss.causality),
            "the paper's 1 lets most encoders on Fig. 5's three-car data, and many on the two-car data, settle on a state of an uncontrolled car, which only causality (a reward that differs under the same action) tells from the controlled one; 2 removed most of them on the final datasets of Fig. 3 and Fig. 5, 4 was worse (README)",
        ),
        (
            "Adam's learning rate",
            if t.lr == t.final_lr {
                format!("{}, constant", t.lr)
            } else {
                format!("{} at the first epoch, falling geometrically to {} at the last", t.lr, t.final_lr)
            },
            "the paper's constant 0.005 leaves the weights noisy: the dynamic cue's states were a jittering ring (affine R² 0.67–0.80) whose priors are 5–7 × those of its own affine image; falling to 0.0005, with 60 epochs, no kept encoder had a task below 0.8 on 30 final two-car datasets (2 restarts) and 12 three-car ones (4 restarts; README)",
        ),
        (
            "training budget",
            format!("at least {} and {}", count(t.epochs, "epoch"), count(t.min_steps, "Adam step")),
            "the paper gives no epoch count; a step floor gives small data as many steps as large, and 60 epochs (not 30) take three-car encoders off a mix of two cars (chosen by the failure-rate tables, README)",
        ),
        (
            "restarts",
            format!(
                "{} initialisations, the lowest final training loss kept (no labels)",
                per_figure(outcomes, |c| c.train.restarts)
            ),
            "not in the paper; at the paper's ω_c = 1 the lowest loss was often a wrong-car encoder's (9 of 10 of Fig. 5's final datasets); at ω_c = 2 and the falling rate every training on 10 final two-car datasets passed, but with three cars the lower loss of 2 restarts kept a state that mixes two cars on 2 of 10 fresh datasets (and 1 of 10 others), where the lowest of 4 kept the right state on all 12 retrained (README)",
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
    use crate::experiment::results::summarise;

    fn outcome(unfinished: usize) -> Outcome {
        Outcome { rows: Vec::new(), summary: summarise("t", &[], &[]), seconds: 0.0, unfinished }
    }

    /// The verdict cell of the claim row whose text starts with `claim`.
    fn verdict(table: &str, claim: &str) -> String {
        let line = table.lines().find(|l| l.starts_with(&format!("| {claim}"))).expect(claim);
        line.trim_end_matches(" |").rsplit(" | ").next().unwrap().to_string()
    }

    #[test]
    fn a_claim_on_a_figure_with_unfinished_jobs_is_not_final_rather_than_failed() {
        let cfg = Config::default();
        let done = claims_table(&[("fig3-static", cfg.clone(), outcome(0)), ("fig3-dynamic", cfg.clone(), outcome(0))]);
        let partial = claims_table(&[("fig3-static", cfg.clone(), outcome(0)), ("fig3-dynamic", cfg, outcome(3))]);
        let dynamic = "dynamic cue: LRP-4";
        assert_eq!(verdict(&done, dynamic), "**no**", "no rows of a finished figure: the claim fails\n{done}");
        assert_eq!(verdict(&partial, dynamic), "not final (fig3-dynamic: 3 jobs unfinished)", "{partial}");
        let tracking = "Fig. 4: the states trace";
        assert_eq!(verdict(&partial, tracking), "not final (fig3-dynamic: 3 jobs unfinished)");
        assert!(partial.contains("| no MT-LRP encoder gathered |"), "{partial}");
        // A claim on a finished figure keeps its verdict beside an unfinished one.
        assert_eq!(verdict(&partial, "static cue: MT-LRP above"), "**no**");
    }

    #[test]
    fn a_figure_with_no_finished_stage_says_so_rather_than_d_0_or_nan() {
        let cfg = Config::default();
        let outcomes = [("fig3-static", cfg.clone(), outcome(60)), ("fig5-three-cars", cfg, outcome(60))];
        let md = render_report("full", Path::new("out"), &outcomes, &[], "1 s");
        assert!(md.contains("No finished stage yet (60 jobs unfinished)."), "{md}");
        assert!(md.contains("(here no finished stage yet; the paper: 8 000)"), "{md}");
        assert!(md.contains("gap with three cars —, with two —"), "{md}");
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
        let md = render_report("full", Path::new("out"), &outcomes, &[], "1 s");
        assert!(md.contains("| method | d = 1800 | d = 12000 | d = 12000, 20 test episodes per task |"), "{md}");
        assert!(md.contains("| mtlrp | 1.80 ± 0.00 | 12.00 ± 0.00 | — |"), "{md}");
        assert!(md.contains("| method | d = 8000 | d = 8000, 20 test episodes per task |"), "{md}");
        assert!(md.contains("| mtlrp | 8.00 ± 0.00 | — |"), "{md}");
        // No stage near 2 000: the smallest is shown under its own d. A method that has not
        // reached a stage yet (a partial merge) shows "—" there, not another stage's reward.
        let outcomes =
            [("fig5-three-cars", Config::default(), curves(&[("mtlrp", &[2400, 12000]), ("lrp-4", &[2400])]))];
        let md = render_report("full", Path::new("out"), &outcomes, &[], "1 s");
        assert!(md.contains("| method | d = 2400 | d = 12000 |"), "{md}");
        assert!(md.contains("| lrp-4 | 2.40 ± 0.00 | — | — |"), "{md}");
    }

    #[test]
    fn the_small_data_claim_needs_a_stage_below_2500() {
        let cfg = Config::default();
        let small = |ds: &[usize]| {
            let o = curves(&[("mtlrp", ds), ("true-position", ds)]);
            verdict(&claims_table(&[("fig3-static", cfg.clone(), o)]), "static cue: MT-LRP close")
        };
        assert_eq!(small(&[2000, 8000]), "yes");
        assert_eq!(small(&[3000, 8000]), "**no**", "judged at d = 3000, past the claim's 2 500");
    }

    #[test]
    fn a_setting_that_differs_between_figures_is_shown_for_each() {
        let mut three_cars = Config::default();
        three_cars.train.restarts = 4;
        let outcomes = [
            ("fig3-static", Config::default(), outcome(0)),
            ("fig5-three-cars", three_cars, outcome(0)),
            ("fig7-task-coherence", Config::default(), outcome(0)),
        ];
        let md = deviations_table(&outcomes);
        assert!(md.contains("| restarts | 2 (fig5-three-cars: 4) initialisations,"), "{md}");
        assert!(md.contains(&format!("| γ | {} |", Config::default().rl.gamma)), "{md}");
        assert!(md.contains("| Adam's learning rate | 0.005 at the first epoch, falling geometrically to 0.0005"));
        let mut constant = Config::default();
        constant.train.final_lr = constant.train.lr;
        let md = deviations_table(&[("fig3-static", constant, outcome(0))]);
        assert!(md.contains("| Adam's learning rate | 0.005, constant |"), "{md}");
    }
}
