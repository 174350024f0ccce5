//! `report.md` of `mtlrp reproduce`: the paper's claims beside what was measured, results at
//! small and full data, and the figures. The claims are checked with fixed rules, stated in the
//! table; a claim that does not hold says so with its numbers.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::results::{Point, Summary};
use super::Outcome;
use crate::config::{Config, Figure};

fn fmt(p: Option<&Point>) -> String {
    p.map_or("—".into(), |p| format!("{:.2} ± {:.2}", p.reward, p.reward_sem))
}

/// The d at which to report "small data" and "all data" for a run.
fn checkpoints(summary: &Summary) -> (usize, usize) {
    let last = summary.methods.iter().flat_map(|(_, c)| c.last()).map(|p| p.samples).max().unwrap_or(0);
    (2000.min(last), last)
}

/// `report.md` for the `outcomes` of every figure config and the inspected encoders'
/// `figures`; `scale` describes the run's scale in words.
pub fn render_report(
    scale: &str,
    out: &Path,
    outcomes: &[(&str, Config, Outcome)],
    figures: &[(String, PathBuf)],
    seconds: f64,
) -> String {
    let mut md = String::new();
    writeln!(md, "# mtlrp: reproduction of Raffin et al., multi-task state representation learning\n").unwrap();
    writeln!(md, "Scale: {scale}. Wall time: {seconds:.0} s. Output folder: `{}`.\n", out.display()).unwrap();
    writeln!(md, "## Claims\n").unwrap();
    md.push_str(&claims_table(outcomes, figures));
    writeln!(md, "\n## Results at small and full data\n").unwrap();
    for (name, cfg, o) in outcomes {
        let (small, full) = checkpoints(&o.summary);
        writeln!(md, "### {} (`{name}`)\n", o.summary.title).unwrap();
        writeln!(md, "| method | d ≈ {small} | d = {full} |\n| --- | --- | --- |").unwrap();
        for (m, _) in &o.summary.methods {
            writeln!(md, "| {m} | {} | {} |", fmt(o.summary.at(m, small)), fmt(o.summary.at(m, full))).unwrap();
        }
        let figure = match cfg.experiment.figure {
            Figure::Bars => "final-rewards.png",
            Figure::Curve => "learning-curves.png",
        };
        writeln!(md, "\n![{name}]({name}/{figure})\n").unwrap();
    }
    writeln!(md, "## Fig. 4 and Fig. 6 (repetition 0, static cue, all data)\n").unwrap();
    for (method, path) in figures.iter().filter(|(_, p)| p.extension().is_some_and(|e| e == "png")) {
        let rel = path.strip_prefix(out).unwrap_or(path);
        writeln!(md, "{method}: ![{}]({})\n", rel.display(), rel.display()).unwrap();
    }
    md
}

/// One row: the claim, what was measured, the rule and whether it holds.
struct Claim {
    claim: &'static str,
    measured: String,
    rule: &'static str,
    holds: bool,
}

fn claims_table(outcomes: &[(&str, Config, Outcome)], figures: &[(String, PathBuf)]) -> String {
    let find = |name: &str| outcomes.iter().find(|(n, _, _)| *n == name).map(|(_, _, o)| &o.summary);
    let mut claims = Vec::new();
    if let Some(s) = find("fig3-static") {
        let (small, full) = checkpoints(s);
        if let Some(r) = s.at("random", full) {
            let holds = (r.reward + 84.9).abs() <= 3.0 + 2.0 * r.reward_sem;
            claims.push(Claim {
                claim: "random agent ≈ −84.9 per episode",
                measured: fmt(Some(r)),
                rule: "|mean + 84.9| ≤ 3 + 2 s.e.",
                holds,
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
            claim: "static cue: MT-LRP above LRP-4, PCA-20 and raw at d = 8 000 (all data)",
            measured,
            rule: "MT-LRP mean > each",
            holds,
        });
        let (mt, tp) = (s.at("mtlrp", small), s.at("true-position", small));
        let holds = matches!((mt, tp), (Some(a), Some(b)) if a.reward >= 0.9 * b.reward);
        let measured = format!("d = {small}: MT-LRP {}, true position {}", fmt(mt), fmt(tp));
        claims.push(Claim {
            claim: "static cue: MT-LRP close to true position already for d < 2 500",
            measured,
            rule: "MT-LRP ≥ 0.9 × true position",
            holds,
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
            claim: "dynamic cue: LRP-4 (and LRP-2) on par with MT-LRP",
            measured,
            rule: "|difference| ≤ max(2 s.e., 10 %)",
            holds: on_par(mt, l4) && on_par(mt, l2),
        });
    }
    if let (Some(two), Some(three)) = (find("fig3-static"), find("fig5-three-cars")) {
        let gap = |s: &Summary| {
            let (_, full) = checkpoints(s);
            Some(s.at("mtlrp", full)?.reward - s.at("lrp-4", full)?.reward)
        };
        let (g2, g3) = (gap(two), gap(three));
        let holds = matches!((g2, g3), (Some(a), Some(b)) if b > a);
        let measured =
            format!("gap with three cars {:.2}, with two {:.2}", g3.unwrap_or(f64::NAN), g2.unwrap_or(f64::NAN));
        claims.push(Claim {
            claim: "three cars: the MT-LRP − LRP-4 gap larger than with two",
            measured,
            rule: "gap₃ > gap₂ at full data",
            holds,
        });
    }
    if let Some(s) = find("fig3-static") {
        let (_, full) = checkpoints(s);
        if let Some(p) = s.at("mtlrp", full) {
            let (purity, entropy, used) =
                (p.purity.unwrap_or(0.0), p.entropy.unwrap_or(f64::NAN), p.gates_used.unwrap_or(0.0));
            let holds = purity >= 0.95 && entropy <= 0.1 && (used - 2.0).abs() < 1e-9;
            let measured =
                format!("purity {purity:.3}, entropy {entropy:.4} nats, gates used {used:.1} (mean over repetitions)");
            claims.push(Claim {
                claim: "Fig. 4: one gate per task, χ entropy near zero",
                measured,
                rule: "purity ≥ 0.95, entropy ≤ 0.1, 2 gates",
                holds,
            });
        }
        let gates_json = figures.iter().find(|(m, p)| m == "mtlrp" && p.ends_with("gates.json")).map(|(_, p)| p);
        let r2 = gates_json
            .and_then(|p| std::fs::read_to_string(p).ok())
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v.get("position_r2").and_then(|r| r.as_f64()));
        claims.push(Claim {
            claim: "Fig. 4: the states trace the circuit",
            measured: format!(
                "R² of the true position from the states (affine, per task): {} (repetition 0; see inspect-mtlrp/fig4-states.png)",
                r2.map_or("—".into(), |r| format!("{r:.3}"))
            ),
            rule: "R² ≥ 0.5",
            holds: r2.is_some_and(|r| r >= 0.5),
        });
    }
    if let Some(s) = find("fig7-task-coherence") {
        let last = |m: &str| s.curve(m).and_then(|c| c.last());
        let (none, con, sep, both) =
            (last("mtlrp-none"), last("mtlrp-consistency"), last("mtlrp-separation"), last("mtlrp"));
        let reward = |p: Option<&Point>| p.map_or(f64::NAN, |p| p.reward);
        let entropy = |p: Option<&Point>| p.and_then(|p| p.entropy).unwrap_or(f64::NAN);
        let used = |p: Option<&Point>| p.and_then(|p| p.gates_used).unwrap_or(f64::NAN);
        let holds_none = entropy(none) > 0.5 && reward(none) < reward(both);
        claims.push(Claim {
            claim: "Fig. 7: without task coherence poor, χ high-entropy",
            measured: format!("reward {}, entropy {:.3} nats (both: {})", fmt(none), entropy(none), fmt(both)),
            rule: "entropy > 0.5 and reward < both",
            holds: holds_none,
        });
        claims.push(Claim {
            claim: "Fig. 7: separation only poor, every gate used",
            measured: format!("reward {}, gates used {:.1} (both: {})", fmt(sep), used(sep), fmt(both)),
            rule: "all 5 gates used and reward < both",
            holds: used(sep) >= 5.0 - 1e-9 && reward(sep) < reward(both),
        });
        let close = (reward(con) - reward(both)).abs() <= 0.1 * reward(both).abs().max(1.0);
        claims.push(Claim {
            claim: "Fig. 7: consistency only about as good as both",
            measured: format!("consistency {}, both {}", fmt(con), fmt(both)),
            rule: "within 10 %",
            holds: close,
        });
    }
    let mut md = String::from(
        "| claim (paper) | measured (mean ± s.e. over repetitions) | rule | holds |\n| --- | --- | --- | --- |\n",
    );
    for c in claims {
        writeln!(md, "| {} | {} | {} | {} |", c.claim, c.measured, c.rule, if c.holds { "yes" } else { "**no**" })
            .unwrap();
    }
    md
}
