//! An experiment's results: `results.csv` (one row per method × repetition × stage),
//! `summary.json` (mean ± standard error over repetitions per method and d) and its figure.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use super::job::StageRow;
use crate::error::Result;
use crate::plot::{bar_chart, line_chart, method_colour, Bar, BarGroup, Labels, Series};
use crate::stats::mean_and_sem;

/// Mean ± s.e. over repetitions of one method at one d.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Point {
    pub samples: usize,
    pub repetitions: usize,
    pub reward: f64,
    pub reward_sem: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub entropy: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub purity: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gates_used: Option<f64>,
    /// The worst case of the gates: the smallest purity of any repetition.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub worst_purity: Option<f64>,
    /// The worst case of the encoders: the smallest per-task position R² of any repetition.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub worst_position_r2: Option<f64>,
    /// Repetitions whose encoder has every task's position R² ≥ 0.8.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub encoders_tracking_every_task: Option<usize>,
    /// The low-noise evaluation of the last stage (mean ± s.e. over repetitions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub final_reward: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub final_reward_sem: Option<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    pub title: String,
    /// Method → its learning curve, by increasing d.
    pub methods: Vec<(String, Vec<Point>)>,
}

impl Summary {
    /// The curve of `method`.
    pub fn curve(&self, method: &str) -> Option<&[Point]> {
        self.methods.iter().find(|(m, _)| m == method).map(|(_, c)| c.as_slice())
    }

    /// The point of `method` whose d is closest to `samples`.
    pub fn at(&self, method: &str, samples: usize) -> Option<&Point> {
        self.curve(method)?.iter().min_by_key(|p| p.samples.abs_diff(samples))
    }

    /// The point of `method` at exactly `samples`: none where it has not reached that stage
    /// (a `--partial` merge).
    pub fn exactly(&self, method: &str, samples: usize) -> Option<&Point> {
        self.curve(method)?.iter().find(|p| p.samples == samples)
    }
}

/// Aggregates rows per method (in `order`) and d.
pub fn summarise(title: &str, order: &[String], rows: &[StageRow]) -> Summary {
    let methods = order
        .iter()
        .map(|m| {
            let mut by_d: BTreeMap<usize, Vec<&StageRow>> = BTreeMap::new();
            rows.iter().filter(|r| &r.method == m).for_each(|r| by_d.entry(r.samples).or_default().push(r));
            let points = by_d.into_iter().map(|(samples, rs)| point(samples, &rs)).collect();
            (m.clone(), points)
        })
        .collect();
    Summary { title: title.to_string(), methods }
}

fn point(samples: usize, rows: &[&StageRow]) -> Point {
    let rewards: Vec<f64> = rows.iter().map(|r| r.reward).collect();
    let (reward, reward_sem) = mean_and_sem(&rewards);
    let mean_of = |f: &dyn Fn(&StageRow) -> Option<f64>| {
        let v: Vec<f64> = rows.iter().filter_map(|r| f(r)).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    let min_r2: Vec<f64> = rows.iter().filter_map(|r| r.min_position_r2).collect();
    let finals: Vec<f64> = rows.iter().filter_map(|r| r.final_reward).collect();
    let (final_reward, final_reward_sem) = mean_and_sem(&finals);
    Point {
        samples,
        repetitions: rows.len(),
        reward,
        reward_sem,
        entropy: mean_of(&|r| r.entropy),
        purity: mean_of(&|r| r.purity),
        gates_used: mean_of(&|r| r.gates_used.map(|g| g as f64)),
        worst_purity: rows.iter().filter_map(|r| r.purity).reduce(f64::min),
        // NaN (a task too small to fit) counts as not tracking, and as the worst case.
        worst_position_r2: (!min_r2.is_empty()).then(|| min_r2.iter().copied().fold(f64::INFINITY, nan_min)),
        encoders_tracking_every_task: (!min_r2.is_empty()).then(|| min_r2.iter().filter(|&&r| r >= 0.8).count()),
        final_reward: (!finals.is_empty()).then_some(final_reward),
        final_reward_sem: (!finals.is_empty()).then_some(final_reward_sem),
    }
}

/// The smaller of two values, NaN if either is.
pub(super) fn nan_min(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.min(b)
    }
}

/// `results.csv`: method, repetition, round, d, reward per task, overall, crash rate, the gate
/// statistics of MT-LRP, the per-task position and distractor R² of MT-LRP and LRP with their
/// minimum, and the last stage's low-noise rewards. Deterministic for a config and seed
/// (timings are elsewhere). Empty cells: not measured for that method or stage.
pub fn results_csv(rows: &[StageRow]) -> String {
    let tasks = rows.iter().map(|r| r.reward_per_task.len()).max().unwrap_or(0);
    let mut out = String::from("method,repetition,round,samples");
    (0..tasks).for_each(|t| write!(out, ",reward_task{t}").expect("String"));
    out.push_str(",reward,crash_rate,purity,entropy,gates_used");
    for prefix in ["position_r2_task", "distractor_r2_task"] {
        (0..tasks).for_each(|t| write!(out, ",{prefix}{t}").expect("String"));
    }
    out.push_str(",min_position_r2");
    (0..tasks).for_each(|t| write!(out, ",final_reward_task{t}").expect("String"));
    out.push_str(",final_reward\n");
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.6}"));
    let cells = |out: &mut String, values: &[f64], digits: usize| {
        for t in 0..tasks {
            write!(out, ",{}", values.get(t).map_or(String::new(), |v| format!("{v:.digits$}"))).expect("String");
        }
    };
    for r in rows {
        write!(out, "{},{},{},{}", r.method, r.repetition, r.round, r.samples).expect("String");
        cells(&mut out, &r.reward_per_task, 4);
        let gates = r.gates_used.map_or(String::new(), |g| g.to_string());
        write!(out, ",{:.4},{:.6},{},{},{gates}", r.reward, r.crash_rate, opt(r.purity), opt(r.entropy))
            .expect("String");
        cells(&mut out, &r.position_r2, 4);
        cells(&mut out, &r.distractor_r2, 4);
        write!(out, ",{}", opt(r.min_position_r2)).expect("String");
        cells(&mut out, &r.final_reward_per_task, 4);
        writeln!(out, ",{}", r.final_reward.map_or(String::new(), |v| format!("{v:.4}"))).expect("String");
    }
    out
}

/// `timings.csv`: seconds spent learning the representation and the policies at each stage.
pub fn timings_csv(rows: &[StageRow]) -> String {
    let mut out = String::from("method,repetition,round,samples,train_seconds,rl_seconds\n");
    for r in rows {
        writeln!(
            out,
            "{},{},{},{},{:.3},{:.3}",
            r.method, r.repetition, r.round, r.samples, r.train_seconds, r.rl_seconds
        )
        .expect("String");
    }
    out
}

/// The learning curves (mean ± s.e. bands over d, a thin line per repetition), like the
/// paper's Fig. 3 and Fig. 5, in each method's fixed colour. The y axis starts below the
/// lowest learned method's reward at the middle stage, where the methods differ; the first
/// stages, far below (−100 to −300), are drawn on the axis and marked ×. The random agent is
/// left out, as in the paper, and the note under the chart gives its reward pooled over every
/// stage; its figures are in `results.csv` and `summary.json`.
pub fn learning_curves(path: &Path, summary: &Summary, rows: &[StageRow]) -> Result<()> {
    let learned: Vec<&(String, Vec<Point>)> = summary.methods.iter().filter(|(m, _)| m != "random").collect();
    let series: Vec<Series> = learned
        .iter()
        .map(|(m, points)| Series {
            name: m.clone(),
            points: points.iter().map(|p| (p.samples as f64, p.reward)).collect(),
            band: Some(points.iter().map(|p| p.reward_sem).collect()),
            colour: Some(method_colour(m)),
            thin: repetition_lines(rows, m),
        })
        .collect();
    let random: Vec<f64> = rows.iter().filter(|r| r.method == "random").map(|r| r.reward).collect();
    let note = (!random.is_empty()).then(|| {
        let (mean, sem) = mean_and_sem(&random);
        format!(
            "The random agent is left out, as in the paper (its −84.9 ± 0.72): here {mean:.1} ± {sem:.1} over every stage. × : below the axis."
        )
    });
    let labels = Labels {
        note: note.as_deref(),
        y_floor: curve_floor(&learned),
        legend_lower_right: true,
        ..Labels::new(&summary.title, "training samples d", "mean reward per test episode")
    };
    line_chart(path, &labels, &series)
}

/// Each repetition's rewards of `method` over d.
fn repetition_lines(rows: &[StageRow], method: &str) -> Vec<Vec<(f64, f64)>> {
    let mut lines: BTreeMap<usize, Vec<(f64, f64)>> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.method == method) {
        lines.entry(r.repetition).or_default().push((r.samples as f64, r.reward));
    }
    lines.into_values().map(|mut l| (l.sort_by(|a, b| a.0.total_cmp(&b.0)), l).1).collect()
}

/// The bottom of the learning curves' axis: the lowest learned method's mean at the middle
/// stage, less half the spread from there to the highest mean. None where that would clip
/// nothing (every curve is above it) or there are fewer than three stages.
fn curve_floor(curves: &[&(String, Vec<Point>)]) -> Option<f64> {
    let stages: Vec<usize> = curves
        .iter()
        .flat_map(|(_, c)| c.iter().map(|p| p.samples))
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    if stages.len() < 3 {
        return None;
    }
    let middle = stages[stages.len() / 2];
    let at_middle = curves.iter().filter_map(|(_, c)| c.iter().find(|p| p.samples == middle)).map(|p| p.reward);
    let low = at_middle.fold(f64::INFINITY, f64::min);
    let high = curves.iter().flat_map(|(_, c)| c.iter().map(|p| p.reward)).fold(f64::NEG_INFINITY, f64::max);
    let floor = low - 0.5 * (high - low).max(0.5);
    let lowest =
        curves.iter().flat_map(|(_, c)| c.iter().map(|p| p.reward - p.reward_sem)).fold(f64::INFINITY, f64::min);
    (low.is_finite() && lowest < floor).then_some(floor)
}

/// Bars of each method's final mean reward ± s.e., like the paper's Fig. 7: beside the
/// paper's evaluation (one test episode per task) the last stage's low-noise one, with a dot
/// per repetition.
pub fn final_bars(path: &Path, summary: &Summary, rows: &[StageRow], low_noise_episodes: usize) -> Result<()> {
    let last = rows.iter().map(|r| r.samples).max().unwrap_or(0);
    let groups: Vec<BarGroup> = summary
        .methods
        .iter()
        .filter_map(|(m, points)| {
            let p = points.last()?;
            let at_last: Vec<&StageRow> = rows.iter().filter(|r| &r.method == m && r.samples == last).collect();
            let mut bars =
                vec![Bar { mean: p.reward, whisker: p.reward_sem, values: at_last.iter().map(|r| r.reward).collect() }];
            if let (Some(mean), Some(sem)) = (p.final_reward, p.final_reward_sem) {
                let values = at_last.iter().filter_map(|r| r.final_reward).collect();
                bars.push(Bar { mean, whisker: sem, values });
            }
            Some(BarGroup { name: m.clone(), colour: method_colour(m), bars })
        })
        .collect();
    let note = format!(
        "light: 1 test episode per task (the paper's); dark: {low_noise_episodes} per task; whiskers ± s.e.; dots: repetitions"
    );
    let title = format!("{} (d = {last})", summary.title);
    let labels = Labels { note: Some(&note), ..Labels::new(&title, "method", "mean reward per test episode") };
    bar_chart(path, &labels, &groups)
}
