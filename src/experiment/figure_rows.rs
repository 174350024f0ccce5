//! The rows of one figure's run, looked up the way the claims compare them: per method, stage
//! (d) and repetition, paired by repetition (methods share each repetition's data and seeds).

use std::collections::BTreeMap;

use super::job::StageRow;

/// Which of a stage's evaluations a reward comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Evaluation {
    /// The paper's: one greedy test episode per task, at every stage.
    Paper,
    /// The last stage's further test episodes per task (`rl.final_test_episodes_per_task`).
    LowNoise,
}

impl Evaluation {
    /// The reward of `row` under this evaluation (none where the stage has no such evaluation).
    pub fn reward(self, row: &StageRow) -> Option<f64> {
        match self {
            Evaluation::Paper => Some(row.reward),
            Evaluation::LowNoise => row.final_reward,
        }
    }
}

/// One figure's rows, by method name.
pub struct FigureRows<'a> {
    pub name: &'a str,
    rows: &'a [StageRow],
}

impl<'a> FigureRows<'a> {
    pub fn new(name: &'a str, rows: &'a [StageRow]) -> Self {
        FigureRows { name, rows }
    }

    /// Whether any row is of `method`.
    pub fn has(&self, method: &str) -> bool {
        self.rows.iter().any(|r| r.method == method)
    }

    /// The methods of the rows, in their first appearance's order.
    pub fn methods(&self) -> Vec<&'a str> {
        let mut seen: Vec<&str> = Vec::new();
        for r in self.rows {
            if !seen.contains(&r.method.as_str()) {
                seen.push(&r.method);
            }
        }
        seen
    }

    /// The stages (d) `method` has rows at, increasing.
    pub fn stages(&self, method: &str) -> Vec<usize> {
        let mut ds: Vec<usize> = self.rows.iter().filter(|r| r.method == method).map(|r| r.samples).collect();
        ds.sort_unstable();
        ds.dedup();
        ds
    }

    /// The last stage of any method (0 for no rows).
    pub fn last_stage(&self) -> usize {
        self.rows.iter().map(|r| r.samples).max().unwrap_or(0)
    }

    /// `method`'s rows at stage `d`, by repetition.
    pub fn at(&self, method: &str, d: usize) -> BTreeMap<usize, &'a StageRow> {
        self.rows.iter().filter(|r| r.method == method && r.samples == d).map(|r| (r.repetition, r)).collect()
    }

    /// `value` of `method` at `d`, by repetition (rows without one left out).
    pub fn values(&self, method: &str, d: usize, value: impl Fn(&StageRow) -> Option<f64>) -> BTreeMap<usize, f64> {
        self.at(method, d).into_iter().filter_map(|(rep, r)| Some((rep, value(r)?))).collect()
    }

    /// The mean of `value` of `method` at `d` over repetitions (none without a row).
    pub fn mean(&self, method: &str, d: usize, value: impl Fn(&StageRow) -> Option<f64>) -> Option<f64> {
        let v = self.values(method, d, value);
        (!v.is_empty()).then(|| v.values().sum::<f64>() / v.len() as f64)
    }

    /// The first stage at which the curves have risen: where the upper baseline (true
    /// position) first earns at least half its reward at the last stage. Before it every
    /// method still crashes most episodes (Fig. 3 starts at about −100 to −300), and the
    /// differences between methods say little of the representations. The first stage where
    /// the figure has no upper baseline.
    pub fn risen_stage(&self) -> usize {
        let tp = "true-position";
        let stages = self.stages(tp);
        let reward = |d: usize| self.mean(tp, d, |r| Some(r.reward)).unwrap_or(f64::NAN);
        let Some(&last) = stages.last() else {
            return self.rows.iter().map(|r| r.samples).min().unwrap_or(0);
        };
        let target = 0.5 * reward(last);
        stages.into_iter().find(|&d| reward(d) >= target).unwrap_or(last)
    }

    /// Per repetition: `value` of `a` at `da` minus `value` of `b` at `db`, for the repetitions
    /// both have.
    pub fn paired(
        &self,
        (a, da): (&str, usize),
        (b, db): (&str, usize),
        value: impl Fn(&StageRow) -> Option<f64> + Copy,
    ) -> Vec<f64> {
        let vb = self.values(b, db, value);
        self.values(a, da, value).into_iter().filter_map(|(rep, x)| Some(x - vb.get(&rep)?)).collect()
    }
}
