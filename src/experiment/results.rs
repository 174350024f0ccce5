//! An experiment's results: `results.csv` (one row per method × repetition × stage),
//! `summary.json` (mean ± standard error over repetitions per method and d) and its figure.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use super::job::StageRow;
use crate::error::Result;
use crate::plot::{bar_chart, line_chart, Labels, Series};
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
fn nan_min(a: f64, b: f64) -> f64 {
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

/// The learning curves (mean ± s.e. bands over d), like the paper's Fig. 3 and Fig. 5. The
/// random agent is left out, as in the paper (its −85 would squash every other curve), and the
/// note under the chart says so, with its reward; its figures are in `results.csv` and
/// `summary.json`.
pub fn learning_curves(path: &Path, summary: &Summary) -> Result<()> {
    let series: Vec<Series> = summary
        .methods
        .iter()
        .filter(|(m, _)| m != "random")
        .map(|(m, points)| Series {
            name: m.clone(),
            points: points.iter().map(|p| (p.samples as f64, p.reward)).collect(),
            band: Some(points.iter().map(|p| p.reward_sem).collect()),
        })
        .collect();
    let note = summary.curve("random").and_then(|c| c.last()).map(|p| {
        format!(
            "left out: the random agent, mean reward {:.2} ± {:.2} (results.csv, summary.json)",
            p.reward, p.reward_sem
        )
    });
    let labels = Labels {
        note: note.as_deref(),
        ..Labels::new(&summary.title, "training samples d", "mean reward per test episode")
    };
    line_chart(path, &labels, &series)
}

/// Bars of each method's final mean reward ± s.e., like the paper's Fig. 7.
pub fn final_bars(path: &Path, summary: &Summary) -> Result<()> {
    let bars: Vec<(String, f64, f64)> = summary
        .methods
        .iter()
        .filter_map(|(m, points)| points.last().map(|p| (m.clone(), p.reward, p.reward_sem)))
        .collect();
    let labels = Labels::new(&summary.title, "method", "mean reward per test episode");
    bar_chart(path, &labels, &bars)
}
