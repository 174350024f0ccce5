//! kNN-TD Q-learning (Martín H., de Lope, Maravall 2009) from a batch of stored transitions.
//!
//! Q-values live on prototype states. A state's k nearest prototypes get weights
//! p_i ∝ 1/(1 + d_i²) (distances in units of the median nearest-prototype distance, see
//! [`neighbors`]), and Q(s, a) = Σ_i p_i Q_i(a).
//!
//! Learning schedule: batch TD(0) sweeps over all stored transitions. Each transition's TD
//! target y = r + γ max_a' Q(s', a') is spread over the neighbours of s by p; with the step
//! size of each (prototype, action) set to 1 / (the weight it has received), one sweep makes
//! Q_i(a) the p-weighted mean target of the transitions near i that took a:
//!
//!   Q_i(a) ← (Σ_t p_{t,i} [a_t = a] y_t + c·q₀) / (Σ_t p_{t,i} [a_t = a] + c)
//!
//! with a small prior weight c pulling prototypes without data towards q₀ = 0. This is the
//! fixed point that online kNN-TD with decaying α approaches, reached without a learning rate to
//! tune and independent of the order of the data; the sweeps are a γ-contraction, stopped when
//! no Q-value moves by more than `tolerance` (or after `max_sweeps`). No eligibility traces
//! (λ = 0): with every transition replayed each sweep, traces only reorder the same updates.
//! Episodes end by a time limit, not in a terminal state, so every transition bootstraps.

use ndarray::{Array2, ArrayView2, Axis};
use serde::{Deserialize, Serialize};

use super::neighbors::{k_nearest, median_nearest_distance, Neighbors};
use super::prototypes::{grid, sample_rows, MAX_GRID_DIM};
use crate::config::{PrototypeKind, RlConfig};
use crate::stats::argmax;

/// Stored experience in some state space: `states` has one row per dataset row; transition t
/// goes from row `rows[t]` to `rows[t] + 1` with `actions[t]` and reward `rewards[t]`.
#[derive(Debug, Clone, Copy)]
pub struct Experience<'a> {
    pub states: ArrayView2<'a, f32>,
    pub rows: &'a [usize],
    pub actions: &'a [usize],
    pub rewards: &'a [f32],
}

/// A learned Q-function on prototypes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KnnQ {
    pub prototypes: Array2<f32>,
    /// [prototypes, actions].
    pub q: Array2<f32>,
    pub k: usize,
    /// Distances are divided by this before weighting.
    pub scale: f32,
    /// Sweeps the learning took.
    pub sweeps: usize,
    /// Whether each action occurs in the transitions Q was learned from. Greedy choices and the
    /// TD target's max are over those only: an action never tried keeps Q = q₀ = 0, which
    /// would beat every negative return. Empty: every action (agents saved before it was kept).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tried: Vec<bool>,
}

impl KnnQ {
    /// Learns Q from `exp` with `n_actions` actions; `seed` fixes sampled prototypes.
    pub fn learn(exp: &Experience, n_actions: usize, cfg: &RlConfig, seed: u64) -> KnnQ {
        let prototypes = place_prototypes(exp.states, cfg, seed);
        let scale = median_nearest_distance(exp.states, prototypes.view());
        let from = exp.states.select(Axis(0), exp.rows);
        let next_rows: Vec<usize> = exp.rows.iter().map(|r| r + 1).collect();
        let to = exp.states.select(Axis(0), &next_rows);
        let near = k_nearest(from.view(), prototypes.view(), cfg.k, scale);
        let near_next = k_nearest(to.view(), prototypes.view(), cfg.k, scale);
        let mut q = Array2::<f32>::zeros((prototypes.nrows(), n_actions));
        let tried: Vec<bool> = (0..n_actions).map(|a| exp.actions.contains(&a)).collect();
        let received = received_weight(&near, exp.actions, q.dim());
        let mut sweeps = 0;
        while sweeps < cfg.max_sweeps {
            sweeps += 1;
            let mut targets = Array2::<f64>::zeros(q.dim());
            for t in 0..exp.rows.len() {
                let next = q_at(&q, &near_next, t);
                let y = exp.rewards[t] as f64 + cfg.gamma * next[best_of(&next, &tried)] as f64;
                let (idx, w) = near.of(t);
                for (&i, &p) in idx.iter().zip(w) {
                    targets[[i as usize, exp.actions[t]]] += p as f64 * y;
                }
            }
            let c = cfg.prior_weight;
            // A pair without data and without prior weight keeps q₀ = 0 instead of 0 / 0.
            let mean = |ia| if received[ia] + c > 0.0 { targets[ia] / (received[ia] + c) } else { 0.0 };
            let updated = Array2::from_shape_fn(q.dim(), |ia| mean(ia) as f32);
            let change = (&updated - &q).iter().fold(0.0f32, |m, d| m.max(d.abs()));
            q = updated;
            if (change as f64) < cfg.tolerance {
                break;
            }
        }
        KnnQ { prototypes, q, k: near.k, scale, sweeps, tried }
    }

    /// Q(s, ·) of one state.
    pub fn q_values(&self, state: &[f32]) -> Vec<f32> {
        let query = ArrayView2::from_shape((1, state.len()), state).expect("one row");
        let near = k_nearest(query, self.prototypes.view(), self.k, self.scale);
        let (idx, w) = near.of(0);
        (0..self.q.ncols()).map(|a| idx.iter().zip(w).map(|(&i, &p)| p * self.q[[i as usize, a]]).sum()).collect()
    }

    /// Q(s, ·) of each row of `states`: [n, actions].
    pub fn q_values_of(&self, states: ArrayView2<f32>) -> Array2<f32> {
        let near = k_nearest(states, self.prototypes.view(), self.k, self.scale);
        let mut out = Array2::zeros((states.nrows(), self.q.ncols()));
        for (t, mut row) in out.rows_mut().into_iter().enumerate() {
            row.assign(&ndarray::Array1::from(q_at(&self.q, &near, t)));
        }
        out
    }

    /// The greedy action of each row of `states` (ties: the slower action).
    pub fn greedy(&self, states: ArrayView2<f32>) -> Vec<usize> {
        let near = k_nearest(states, self.prototypes.view(), self.k, self.scale);
        (0..states.nrows()).map(|t| self.best(&q_at(&self.q, &near, t))).collect()
    }

    /// The greedy action of the Q-values `q` of one state: the best of the tried actions
    /// (ties: the first).
    pub fn best(&self, q: &[f32]) -> usize {
        best_of(q, &self.tried)
    }

    pub fn state_dim(&self) -> usize {
        self.prototypes.ncols()
    }
}

fn place_prototypes(states: ArrayView2<f32>, cfg: &RlConfig, seed: u64) -> Array2<f32> {
    let use_grid = match cfg.prototypes {
        PrototypeKind::Grid => true,
        PrototypeKind::Sample => false,
        PrototypeKind::Auto => states.ncols() <= MAX_GRID_DIM,
    };
    if use_grid {
        grid(states, cfg.grid_size)
    } else {
        sample_rows(states, cfg.n_prototypes, seed)
    }
}

/// Σ_t p_{t,i} [a_t = a] for every (prototype i, action a).
fn received_weight(near: &Neighbors, actions: &[usize], dim: (usize, usize)) -> Array2<f64> {
    let mut w = Array2::<f64>::zeros(dim);
    for (t, &a) in actions.iter().enumerate() {
        let (idx, p) = near.of(t);
        for (&i, &p) in idx.iter().zip(p) {
            w[[i as usize, a]] += p as f64;
        }
    }
    w
}

/// Q(s_t, ·) for query t of `near`.
fn q_at(q: &Array2<f32>, near: &Neighbors, t: usize) -> Vec<f32> {
    let (idx, w) = near.of(t);
    let mut out = vec![0.0f32; q.ncols()];
    for (&i, &p) in idx.iter().zip(w) {
        for (o, &v) in out.iter_mut().zip(q.row(i as usize)) {
            *o += p * v;
        }
    }
    out
}

/// The index of the largest of `q` among the `tried` actions (every action where none is
/// marked tried, as for an agent saved before they were kept; ties: the first).
fn best_of(q: &[f32], tried: &[bool]) -> usize {
    let allowed = |a: usize| tried.get(a).copied().unwrap_or(true) || !tried.contains(&true);
    (0..q.len())
        .filter(|&a| allowed(a))
        .fold(None, |best: Option<usize>, a| match best {
            Some(b) if q[b] >= q[a] => Some(b),
            _ => Some(a),
        })
        .unwrap_or_else(|| argmax(q))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;
    use rand::rngs::ChaCha8Rng;
    use rand::{RngExt, SeedableRng};

    /// A chain of 10 cells (state = cell index, 2-D with a constant second coordinate); action 1
    /// moves right, action 0 left; reaching the right end pays 1 and restarts at the left end.
    /// Optimal: always right. Left is never worse at one step (both pay 0), so only the
    /// bootstrapped values can tell them apart.
    #[test]
    fn learns_the_optimal_policy_of_a_chain() {
        let n = 10usize;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut cells = vec![0usize];
        let mut actions = Vec::new();
        let mut rewards = Vec::new();
        for _ in 0..4000 {
            let s = *cells.last().unwrap();
            let a = rng.random_range(0..2usize);
            let (next, r) = match (a, s) {
                (1, s) if s + 1 == n - 1 => (0, 1.0),
                (1, s) => (s + 1, 0.0),
                (_, s) => (s.saturating_sub(1), 0.0),
            };
            actions.push(a);
            rewards.push(r);
            cells.push(next);
        }
        let states = Array2::from_shape_fn((cells.len(), 2), |(t, d)| if d == 0 { cells[t] as f32 } else { 0.0 });
        let rows: Vec<usize> = (0..actions.len()).collect();
        let exp = Experience { states: states.view(), rows: &rows, actions: &actions, rewards: &rewards };
        let cfg = RlConfig {
            k: 1,
            gamma: 0.9,
            prototypes: PrototypeKind::Sample,
            n_prototypes: 1000,
            prior_weight: 0.0,
            tolerance: 1e-7,
            ..Default::default()
        };
        let q = KnnQ::learn(&exp, 2, &cfg, 0);
        assert!(q.sweeps < cfg.max_sweeps, "converged");
        let probe = Array2::from_shape_fn((n - 1, 2), |(s, d)| if d == 0 { s as f32 } else { 0.0 });
        assert_eq!(q.greedy(probe.view()), vec![1; n - 1], "always right");
        // With k = 1 on the cells themselves, Q is the tabular fixed point of a deterministic
        // chain: Q(s, right) = γ^(8 − s) Q(8, right) and Q(8, right) = 1 + γ Q(0, right), so
        // Q(0, right) = γ⁸ / (1 − γ⁹) and Q(0, left) = γ Q(0, right).
        let q0 = q.q_values(&[0.0, 0.0]);
        let right = 0.9f32.powi(8) / (1.0 - 0.9f32.powi(9));
        assert!((q0[1] - right).abs() < 1e-3, "{q0:?} vs {right}");
        assert!((q0[0] - 0.9 * right).abs() < 1e-3, "{q0:?}");
    }

    /// Data with actions 0 and 1 of 3: every return is negative, so the untried action 2 keeps
    /// Q = 0, the largest. It is never chosen, nor bootstrapped from.
    #[test]
    fn an_action_never_tried_is_never_chosen_nor_bootstrapped() {
        let states = Array2::from_shape_fn((5, 1), |(t, _)| t as f32);
        let (rows, actions, rewards) = ([0, 1, 2, 3], [0, 1, 0, 1], [-1.0, -2.0, -1.0, -2.0]);
        let exp = Experience { states: states.view(), rows: &rows, actions: &actions, rewards: &rewards };
        let cfg = RlConfig { k: 1, prototypes: PrototypeKind::Sample, prior_weight: 0.0, ..Default::default() };
        let q = KnnQ::learn(&exp, 3, &cfg, 0);
        assert_eq!(q.tried, vec![true, true, false]);
        let values = q.q_values(&[0.0]);
        assert_eq!(values[2], 0.0, "{values:?}");
        assert!(values[0] < 0.0, "{values:?}");
        assert!(q.greedy(states.view()).iter().all(|&a| a < 2));
        // A state's Q-values with a tie among tried actions: the first; without a record of
        // the tried actions (an older agent): every action may be chosen.
        assert_eq!(best_of(&[-1.0, -1.0, 0.0], &[true, true, false]), 0);
        assert_eq!(best_of(&[-1.0, -1.0, 0.0], &[]), 2);
    }
}
