//! What the robotic priors will see in a dataset, and warnings where a prior has nothing to
//! learn from: `mtlrp check`, and the lines `mtlrp train` prints before it trains.

use std::collections::HashMap;
use std::fmt;

use super::Dataset;
use crate::progress::count;

/// Where the README says what the priors need from the data.
pub const REMEDY: &str = "see the README's section \"What the priors need from the data\"";

/// The dataset's statistics that the priors depend on.
#[derive(Debug, Clone, PartialEq)]
pub struct DataCheck {
    pub rows: usize,
    pub episodes: usize,
    pub transitions: usize,
    /// Transitions per action (index: the action).
    pub per_action: Vec<usize>,
    /// Of all ordered pairs of transitions, the share that took the same action: the pairs
    /// proportionality, causality and repeatability compare.
    pub same_action_pairs: f64,
    /// Of all ordered pairs of transitions, the share with the same action and different
    /// rewards: the pairs causality pushes apart.
    pub same_action_different_reward: f64,
    /// The distinct rewards of the transitions (at most 2 counted: "one" or "more").
    pub distinct_rewards: usize,
    /// Rows per true task, where the file has tasks.
    pub per_task: Option<Vec<usize>>,
    /// Whether `episode_starts[0]` is set (row 0 begins an episode either way).
    pub first_row_marked: bool,
}

impl DataCheck {
    pub fn of(data: &Dataset) -> DataCheck {
        let t = data.transition_arrays();
        let n_actions = t.actions.iter().map(|&a| a as usize + 1).max().unwrap_or(0);
        let mut per_action = vec![0; n_actions];
        let mut per_reward: HashMap<(i64, u32), usize> = HashMap::new();
        for (&a, &r) in t.actions.iter().zip(&t.rewards) {
            per_action[a as usize] += 1;
            *per_reward.entry((a, r.to_bits())).or_default() += 1;
        }
        let pairs = (t.actions.len() as f64).powi(2).max(1.0);
        let same: f64 = per_action.iter().map(|&k| (k as f64).powi(2)).sum();
        let same_reward: f64 = per_reward.values().map(|&k| (k as f64).powi(2)).sum();
        let mut rewards: Vec<u32> = t.rewards.iter().map(|r| r.to_bits()).collect();
        rewards.sort_unstable();
        rewards.dedup();
        let per_task = data.tasks().map(|tasks| {
            let n = tasks.iter().map(|&k| k as usize + 1).max().unwrap_or(0);
            let mut counts = vec![0; n];
            tasks.iter().for_each(|&k| counts[k as usize] += 1);
            counts
        });
        DataCheck {
            rows: data.len(),
            episodes: data.n_episodes(),
            transitions: t.rows.len(),
            per_action,
            same_action_pairs: same / pairs,
            same_action_different_reward: (same - same_reward) / pairs,
            distinct_rewards: rewards.len(),
            per_task,
            first_row_marked: data.episode_starts.first().copied().unwrap_or(true),
        }
    }

    /// Each prior that has nothing to learn from, with the remedy.
    pub fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.distinct_rewards <= 1 {
            out.push(format!(
                "every reward is the same: causality and repeatability have no reward difference to tell states \
                 apart by, and the states may collapse to a point; record shaped rewards ({REMEDY})"
            ));
        } else if self.same_action_different_reward == 0.0 {
            out.push(format!(
                "no two transitions of the same action have different rewards: causality has nothing to push \
                 apart ({REMEDY})"
            ));
        }
        let used = self.per_action.iter().filter(|&&k| k > 0).count();
        if used <= 1 {
            out.push(format!(
                "every transition takes one action: the priors cannot tell what the actions change; record \
                 varied actions ({REMEDY})"
            ));
        }
        if self.episodes <= 1 {
            out.push(format!(
                "the data are one episode: task separation compares rows of different episodes, and an \
                 episode is one task; mark the episodes in `episode_starts` ({REMEDY})"
            ));
        }
        if !self.first_row_marked {
            out.push(
                "row 0 is not marked as an episode start (`episode_starts[0]` is false): it is taken as one; \
                 if the file was cut from a longer recording, check that the other starts are marked"
                    .into(),
            );
        }
        out
    }
}

impl fmt::Display for DataCheck {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let actions: Vec<String> = self.per_action.iter().enumerate().map(|(a, k)| format!("{a}: {k}")).collect();
        writeln!(
            f,
            "{}, {}, {}; transitions per action: {}",
            count(self.rows, "row"),
            count(self.episodes, "episode"),
            count(self.transitions, "transition"),
            actions.join(", ")
        )?;
        write!(
            f,
            "pairs of transitions with the same action: {:.1} %; of those with different rewards: {:.1} % of all pairs",
            100.0 * self.same_action_pairs,
            100.0 * self.same_action_different_reward
        )?;
        if let Some(tasks) = &self.per_task {
            let per: Vec<String> = tasks.iter().enumerate().map(|(t, k)| format!("{t}: {k}")).collect();
            write!(f, "\nrows per true task: {}", per.join(", "))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array1, Array2};

    fn data(actions: &[i64], rewards: &[f32], starts: &[bool]) -> Dataset {
        let n = actions.len();
        Dataset {
            observations: Array2::zeros((n, 4)),
            actions: Array1::from(actions.to_vec()),
            rewards: Array1::from(rewards.to_vec()),
            episode_starts: Array1::from(starts.to_vec()),
            ground_truth: None,
            scenario: None,
        }
    }

    #[test]
    fn pair_shares_match_a_count_by_hand() {
        // Transitions (rows 0–3 of one episode): actions 0, 0, 1, 1 with rewards (of rows 1–4)
        // 1, 2, 1, 1. Same action: 2² + 2² of 4² ordered pairs = 50 %; same action and
        // different rewards: action 0's pairs (1, 2) and (2, 1) = 2 of 16 = 12.5 %.
        let d = data(&[0, 0, 1, 1, 0], &[0.0, 1.0, 2.0, 1.0, 1.0], &[true, false, false, false, false]);
        let c = DataCheck::of(&d);
        assert_eq!((c.rows, c.episodes, c.transitions), (5, 1, 4));
        assert_eq!(c.per_action, vec![2, 2]);
        assert_eq!(c.same_action_pairs, 0.5);
        assert_eq!(c.same_action_different_reward, 0.125);
        let w = c.warnings();
        assert_eq!(w.len(), 1, "one episode only: {w:?}");
        assert!(w[0].starts_with("the data are one episode"));
    }

    #[test]
    fn constant_rewards_and_one_action_are_warned_of() {
        let d = data(&[2, 2, 2, 2], &[1.0; 4], &[true, false, true, false]);
        let w = DataCheck::of(&d).warnings();
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].starts_with("every reward is the same") && w[0].contains("shaped rewards"));
        assert!(w[1].starts_with("every transition takes one action"));
    }

    #[test]
    fn an_unmarked_first_row_is_warned_of_and_counted_as_a_start() {
        let starts = [false, false, false, true, false, false];
        let d = data(&[0, 1, 0, 1, 0, 0], &[0.0, 1.0, 2.0, 0.0, 1.0, 2.0], &starts);
        let c = DataCheck::of(&d);
        assert_eq!((c.episodes, c.transitions), (2, 4));
        let w = c.warnings();
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].starts_with("row 0 is not marked as an episode start"));
    }
}
