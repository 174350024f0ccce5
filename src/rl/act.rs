//! `mtlrp act`: a saved agent's greedy decisions on recorded observations — for a robot, or
//! an RL stage outside mtlrp — with no simulator involved.

use ndarray::{s, Array1, Array2};
use std::path::Path;

use super::saved::SavedAgent;
use crate::error::{Error, Result};
use crate::io::write_atomic;
use crate::representation::{EncoderInput, StateEncoder};

/// What the agent makes of each observation.
#[derive(Debug, Clone, PartialEq)]
pub struct Decisions {
    /// [n] the greedy action; −1 where the detected task's gate has no policy (no training
    /// transition had it most active; mtlrp's own agent acts at random there).
    pub actions: Array1<i64>,
    /// [n, actions] Q(s, ·) of the detected task's policy (0 where it has none).
    pub q_values: Array2<f32>,
    /// [n] the detected task: the most active gate (0 for encoders without a gate).
    pub gates: Array1<i64>,
    /// [n, M] the states.
    pub states: Array2<f32>,
}

/// The decisions of `agent` (whose representation is `encoder`) on `input`.
pub fn decide(agent: &SavedAgent, encoder: &dyn StateEncoder, input: EncoderInput) -> Result<Decisions> {
    let policies = &agent.policies;
    if let Some(q) = policies.per_gate.iter().flatten().find(|q| q.state_dim() != encoder.state_dim()) {
        return Err(Error::input(
            format!("agent {}", agent.method),
            format!(
                "its policies take states of dimension {}, its encoder gives {}: the checkpoint it names \
                 is not the one it learnt on",
                q.state_dim(),
                encoder.state_dim()
            ),
        ));
    }
    let encoded = encoder.encode(input)?;
    let n = encoded.states.nrows();
    let mut actions = Array1::from_elem(n, -1i64);
    let mut q_values = Array2::zeros((n, policies.n_actions));
    for (gate, policy) in policies.per_gate.iter().enumerate() {
        let Some(policy) = policy else { continue };
        let rows: Vec<usize> = (0..n).filter(|&r| encoded.gates[r] == gate).collect();
        if rows.is_empty() {
            continue;
        }
        let states = encoded.states.select(ndarray::Axis(0), &rows);
        let q = policy.q_values_of(states.view());
        for (i, &r) in rows.iter().enumerate() {
            q_values.slice_mut(s![r, ..]).assign(&q.row(i));
            actions[r] = policy.best(q.row(i).as_slice().expect("contiguous rows")) as i64;
        }
    }
    let gates = encoded.gates.iter().map(|&g| g as i64).collect();
    Ok(Decisions { actions, q_values, gates, states: encoded.states })
}

/// Writes `actions`, `q_values`, `gates` and `states` to an `.npz`, atomically.
pub fn write_decisions(path: &Path, d: &Decisions) -> Result<()> {
    write_atomic(path, |w| {
        let mut npz = ndarray_npy::NpzWriter::new(w);
        let e = |e: ndarray_npy::WriteNpzError| e.to_string();
        npz.add_array("actions", &d.actions).map_err(e)?;
        npz.add_array("q_values", &d.q_values).map_err(e)?;
        npz.add_array("gates", &d.gates).map_err(e)?;
        npz.add_array("states", &d.states).map_err(e)?;
        npz.finish().map_err(e)?;
        Ok(())
    })
}
