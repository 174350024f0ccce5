//! How well the gate χ detects tasks, from gate probabilities and the true task labels
//! (ground truth the learner never sees; for evaluation only).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// Task-detection quality of χ on a set of observations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GateMetrics {
    /// Fraction of observations whose argmax gate's majority task is their task
    /// (1 = every gate unit serves one task only).
    pub purity: f64,
    /// Mean entropy of χ(o) in nats (0 = fully confident gates).
    pub mean_entropy: f64,
    /// Number of gate units that are the argmax of at least one observation.
    pub gates_used: usize,
    /// Normalised mutual information between argmax gate and task,
    /// I / sqrt(H(gate) H(task)); 1 when both are constant (nothing to tell apart).
    pub nmi: f64,
}

/// Metrics of `gates` (row-major, `n_gates` probabilities per observation) against `tasks`.
pub fn gate_metrics(gates: &[f32], n_gates: usize, tasks: &[i64]) -> GateMetrics {
    assert_eq!(gates.len(), n_gates * tasks.len(), "one χ row per task label");
    let rows: Vec<&[f32]> = gates.chunks(n_gates.max(1)).collect();
    let assigned: Vec<usize> = rows.iter().map(|row| argmax(row)).collect();
    let mean_entropy = mean(rows.iter().map(|row| entropy(row.iter().map(|&p| p as f64))));

    let mut joint: BTreeMap<(usize, i64), usize> = BTreeMap::new();
    for (&g, &t) in assigned.iter().zip(tasks) {
        *joint.entry((g, t)).or_default() += 1;
    }
    GateMetrics {
        purity: purity(&joint, tasks.len()),
        mean_entropy,
        gates_used: joint.keys().map(|&(g, _)| g).collect::<std::collections::BTreeSet<_>>().len(),
        nmi: nmi(&joint, tasks.len()),
    }
}

fn argmax(row: &[f32]) -> usize {
    (0..row.len()).fold(0, |best, k| if row[k] > row[best] { k } else { best })
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// −Σ p log p over the positive p.
fn entropy(p: impl Iterator<Item = f64>) -> f64 {
    -p.filter(|&p| p > 0.0).map(|p| p * p.ln()).sum::<f64>()
}

fn purity(joint: &BTreeMap<(usize, i64), usize>, n: usize) -> f64 {
    let mut best: BTreeMap<usize, usize> = BTreeMap::new();
    for (&(g, _), &c) in joint {
        let b = best.entry(g).or_default();
        *b = (*b).max(c);
    }
    if n == 0 {
        return 0.0;
    }
    best.values().sum::<usize>() as f64 / n as f64
}

fn nmi(joint: &BTreeMap<(usize, i64), usize>, n: usize) -> f64 {
    if n == 0 {
        return 0.0;
    }
    let nf = n as f64;
    let (mut pg, mut pt) = (BTreeMap::new(), BTreeMap::new());
    for (&(g, t), &c) in joint {
        *pg.entry(g).or_insert(0.0) += c as f64 / nf;
        *pt.entry(t).or_insert(0.0) += c as f64 / nf;
    }
    let mi: f64 = joint
        .iter()
        .map(|(&(g, t), &c)| {
            let p = c as f64 / nf;
            p * (p / (pg[&g] * pt[&t])).ln()
        })
        .sum();
    let (hg, ht) = (entropy(pg.values().copied()), entropy(pt.values().copied()));
    if hg == 0.0 && ht == 0.0 {
        1.0
    } else if hg == 0.0 || ht == 0.0 {
        0.0
    } else {
        mi / (hg * ht).sqrt()
    }
}
