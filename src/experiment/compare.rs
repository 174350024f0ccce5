//! `mtlrp compare`: every method of a finished experiment ranked on its final reward and on
//! the area under its learning curve, each paired against the best method per repetition
//! (methods share each repetition's data and seeds) with a 90 % t interval. It is how the
//! paper's "for each method we evaluate different M and report only the best performing M"
//! (§5.1) is judged: a method whose interval against the best reaches 0 is not told apart
//! from it.

use std::fmt::Write as _;
use std::path::Path;

use super::claimed_run;
use super::figure_rows::{Evaluation, FigureRows};
use super::job::{experiment_rows, StageRow};
use super::shard::missing_jobs_error;
use super::sweep::read_index;
use crate::error::{Error, Result};
use crate::stats::{mean_and_sem, t_interval, Interval};

/// The comparison of the experiment in `dir`, or of every point of the sweep in `dir`, in
/// markdown. Jobs that have not finished are an error naming them, unless `partial`, which
/// compares the stages finished so far (the last stage is then the last any job reached).
pub fn compare_folder(dir: &Path, partial: bool) -> Result<String> {
    if dir.join("experiment.json").exists() {
        return compare_experiment(dir, &dir.display().to_string(), partial);
    }
    if !dir.join("sweep-points.json").exists() {
        return Err(Error::input(
            format!("folder {}", dir.display()),
            "it holds neither an experiment (experiment.json) nor a sweep (sweep-points.json)",
        ));
    }
    let mut text = String::new();
    for point in read_index(dir)?.points {
        let values: Vec<String> = point.values.iter().map(|(k, v)| format!("{k} = {v}")).collect();
        let title = format!("{}: {}", point.name, values.join(", "));
        text += &compare_experiment(&dir.join("points").join(&point.name), &title, partial)?;
        text += "\n";
    }
    Ok(text)
}

fn compare_experiment(dir: &Path, title: &str, partial: bool) -> Result<String> {
    let (cfg, _) = claimed_run(dir)?;
    let (rows, unfinished) = experiment_rows(&cfg, dir)?;
    if !unfinished.is_empty() && !partial {
        return Err(missing_jobs_error(format!("experiment {}", dir.display()), &unfinished));
    }
    Ok(comparison(title, &rows))
}

/// One method's two scores, per repetition.
struct Scores<'a> {
    method: &'a str,
    /// The last stage's reward, by repetition: the low-noise evaluation where the run has one.
    final_reward: Vec<(usize, f64)>,
    /// The mean of the paper's reward over the curve's stages, by repetition: the area under
    /// the learning curve divided by its number of stages.
    area: Vec<(usize, f64)>,
}

/// The markdown comparison of the methods of `rows` (one experiment's): a table of the final
/// reward and then one of the area under the curve, each with the worst repetition and every
/// method's paired difference from the best of that column.
pub fn comparison(title: &str, rows: &[StageRow]) -> String {
    let figure = FigureRows::new(title, rows);
    let last = figure.last_stage();
    let low_noise = rows.iter().any(|r| r.final_reward.is_some());
    let evaluation = if low_noise { Evaluation::LowNoise } else { Evaluation::Paper };
    let scores: Vec<Scores> = figure
        .methods()
        .into_iter()
        .map(|method| Scores {
            method,
            final_reward: figure.values(method, last, |r| evaluation.reward(r)).into_iter().collect(),
            area: area_by_repetition(&figure, method),
        })
        .collect();
    let stages = figure.stages(figure.methods().first().copied().unwrap_or_default()).len();
    let final_name = match evaluation {
        Evaluation::LowNoise => format!("final reward (d = {last}, the last stage's further test episodes)"),
        Evaluation::Paper => format!("final reward (d = {last}, one test episode per task)"),
    };
    let mut text = format!("### {title}\n\n");
    text += &table(&final_name, &scores, |s| &s.final_reward);
    text += "\n";
    let over = if stages == 1 { "its one stage".to_string() } else { format!("its {stages} stages") };
    text += &table(&format!("area under the curve (mean reward over {over})"), &scores, |s| &s.area);
    text
}

/// The mean of the paper's reward over the stages `method` has, per repetition that has every
/// one of them.
fn area_by_repetition(figure: &FigureRows, method: &str) -> Vec<(usize, f64)> {
    let stages = figure.stages(method);
    let per_stage: Vec<_> = stages.iter().map(|&d| figure.values(method, d, |r| Some(r.reward))).collect();
    let Some(first) = per_stage.first() else {
        return Vec::new();
    };
    first
        .keys()
        .filter_map(|rep| {
            let sum: Option<f64> = per_stage.iter().map(|s| s.get(rep).copied()).sum();
            Some((*rep, sum? / stages.len() as f64))
        })
        .collect()
}

/// One score's table: every method's mean ± s.e., worst repetition, and paired difference from
/// the method with the highest mean (marked), best first.
fn table<'a>(name: &str, scores: &'a [Scores<'a>], score: impl Fn(&'a Scores<'a>) -> &'a [(usize, f64)]) -> String {
    let mean = |s: &'a Scores<'a>| mean_and_sem(&values(score(s))).0;
    let mut order: Vec<&Scores> = scores.iter().filter(|s| !score(s).is_empty()).collect();
    order.sort_by(|a, b| mean(b).total_cmp(&mean(a)));
    let mut text = format!(
        "{name}:\n\n| method | mean ± s.e. | worst repetition | − best, paired (90 % interval) | repetitions |\n| --- | --- | --- | --- | --- |\n"
    );
    let Some(best) = order.first() else {
        return text + "| (no finished rows) | | | | |\n";
    };
    for s in &order {
        let v = values(score(s));
        let (m, sem) = mean_and_sem(&v);
        let worst = v.iter().copied().fold(f64::INFINITY, f64::min);
        let against = if std::ptr::eq(*s, *best) {
            "**best**".to_string()
        } else {
            match t_interval(&paired(score(s), score(best))) {
                Some(i) => describe(&i),
                None => "no interval (under two shared repetitions)".into(),
            }
        };
        writeln!(text, "| {} | {m:.3} ± {sem:.3} | {worst:.3} | {against} | {} |", s.method, v.len()).expect("String");
    }
    text
}

fn values(scores: &[(usize, f64)]) -> Vec<f64> {
    scores.iter().map(|(_, v)| *v).collect()
}

/// `a − b` for the repetitions both have.
fn paired(a: &[(usize, f64)], b: &[(usize, f64)]) -> Vec<f64> {
    a.iter().filter_map(|(rep, x)| Some(x - b.iter().find(|(r, _)| r == rep)?.1)).collect()
}

/// "−0.412 [−0.700, −0.124]", and whether the interval tells the method from the best.
fn describe(i: &Interval) -> String {
    let verdict = if i.hi < 0.0 { "below the best" } else { "not told apart" };
    format!("{:.3} [{:.3}, {:.3}]: {verdict}", i.mean, i.lo, i.hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(method: &str, repetition: usize, samples: usize, reward: f64, final_reward: Option<f64>) -> StageRow {
        StageRow { method: method.into(), repetition, samples, reward, final_reward, ..StageRow::default() }
    }

    #[test]
    fn methods_are_ranked_and_paired_against_the_best_per_repetition() {
        // Two repetitions of two stages; b is a's rewards minus 1 and 3 at the last stage
        // (paired differences −1, −3: mean −2, s.e. 1, t(1; 0.95) = 6.3138 → [−8.314, 4.314]).
        let rows = vec![
            row("a", 0, 100, 1.0, None),
            row("a", 1, 100, 3.0, None),
            row("a", 0, 200, 5.0, Some(6.0)),
            row("a", 1, 200, 7.0, Some(10.0)),
            row("b", 0, 100, 2.0, None),
            row("b", 1, 100, 2.0, None),
            row("b", 0, 200, 4.0, Some(5.0)),
            row("b", 1, 200, 4.0, Some(7.0)),
        ];
        let text = comparison("two methods", &rows);
        assert!(text.contains("| a | 8.000 ± 2.000 | 6.000 | **best** | 2 |"), "{text}");
        assert!(text.contains("| b | 6.000 ± 1.000 | 5.000 | -2.000 [-8.314, 4.314]: not told apart | 2 |"), "{text}");
        // Areas: a (1+5)/2 = 3, (3+7)/2 = 5; b 3, 3: differences 0, −2.
        assert!(text.contains("mean reward over its 2 stages"), "{text}");
        assert!(text.contains("| a | 4.000 ± 1.000 | 3.000 | **best** | 2 |"), "{text}");
        assert!(text.contains("| b | 3.000 ± 0.000 | 3.000 | -1.000 [-7.314, 5.314]: not told apart | 2 |"), "{text}");
        assert!(text.find("| a | 8.000").unwrap() < text.find("| b | 6.000").unwrap(), "best first");
    }
}
