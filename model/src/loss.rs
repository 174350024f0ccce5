//! The MT-LRP objective (paper Eq. 3):
//!
//! L = ω_t L_temp + ω_p L_prop + ω_c L_caus + ω_r L_rep          (L_RP, Eq. 1)
//!   + ω_τ (L_con + L_sep)                                       (L_τ, Eqs. 4–6)
//!   + ω_1 Σ|φ's weights|                                        (L1 on φ, §5.1)
//!
//! The L1 term reaches φ's weights only — G (and φ_pre's weights, if any) for MT-LRP, W for
//! LRP — because the paper
//! regularises φ, the observation-state mapping, to make it sparse. The gate χ is left out on
//! purpose: shrinking its weights would pull its logits together, i.e. push χ towards the
//! uniform distribution, while task coherence needs it free to become confident (one gate per
//! task, entropy near zero). Biases and the input normalisation are not weights of φ either.

use std::str::FromStr;

use burn::config::Config;
use burn::module::Module;
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::batch::Batch;
use crate::output::PopulationOutput;
use crate::population::Population;
use crate::priors::robotic_priors;
use crate::task_coherence::task_coherence;
use crate::values::f64_values;

/// Which task-coherence terms the loss trains with (the ablation of Fig. 7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TaskCoherence {
    /// Robotic priors only.
    None,
    /// Task consistency only (Eq. 5).
    Consistency,
    /// Task separation only (Eq. 6).
    Separation,
    /// L_con + L_sep (Eq. 4), the paper's MT-LRP.
    #[default]
    Both,
}

impl TaskCoherence {
    /// Whether (consistency, separation) are trained.
    pub fn uses(self) -> (bool, bool) {
        match self {
            Self::None => (false, false),
            Self::Consistency => (true, false),
            Self::Separation => (false, true),
            Self::Both => (true, true),
        }
    }
}

impl FromStr for TaskCoherence {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "none" => Ok(Self::None),
            "consistency" => Ok(Self::Consistency),
            "separation" => Ok(Self::Separation),
            "both" => Ok(Self::Both),
            other => Err(format!("unknown task coherence {other:?} (none | consistency | separation | both)")),
        }
    }
}

/// Weights of the loss terms (paper §5.1) and the variant of task coherence.
#[derive(Config, Debug, PartialEq)]
pub struct LossConfig {
    /// ω_t, temporal coherence.
    #[config(default = 1.0)]
    pub temporal: f64,
    /// ω_p, proportionality.
    #[config(default = 5.0)]
    pub proportionality: f64,
    /// ω_c, causality.
    #[config(default = 1.0)]
    pub causality: f64,
    /// ω_r, repeatability.
    #[config(default = 5.0)]
    pub repeatability: f64,
    /// ω_τ, multiplies L_con + L_sep (Eq. 3 with Eq. 4).
    #[config(default = 10.0)]
    pub task_coherence_weight: f64,
    /// Weight of Σ|φ's weights|.
    #[config(default = 0.001)]
    pub l1: f64,
    /// Which task-coherence terms train.
    #[config(default = "TaskCoherence::Both")]
    pub task_coherence: TaskCoherence,
    /// ε inside the square root of ‖Δs‖.
    #[config(default = 1e-10)]
    pub norm_epsilon: f64,
}

/// Number of terms of the loss.
pub const N_TERMS: usize = 7;

/// Names of the terms, in the order of [`Loss::terms`] and [`LossValues::as_array`].
pub const TERM_NAMES: [&str; N_TERMS] =
    ["temporal", "proportionality", "causality", "repeatability", "consistency", "separation", "l1"];

impl LossConfig {
    /// The weight of each term, in the order of [`TERM_NAMES`]. Task-coherence terms that are
    /// switched off, and both of them for a single-gate encoder (LRP: χ ≡ 1 carries no task),
    /// get weight 0: they are still reported but do not train.
    pub fn weights(&self, n_gates: usize) -> [f64; N_TERMS] {
        let (con, sep) = self.task_coherence.uses();
        let tau = |on: bool| {
            if on && n_gates > 1 {
                self.task_coherence_weight
            } else {
                0.0
            }
        };
        [self.temporal, self.proportionality, self.causality, self.repeatability, tau(con), tau(sep), self.l1]
    }
}

/// The same terms as numbers.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LossValues {
    /// Temporal coherence.
    pub temporal: f64,
    /// Proportionality.
    pub proportionality: f64,
    /// Causality.
    pub causality: f64,
    /// Repeatability.
    pub repeatability: f64,
    /// Task consistency.
    pub consistency: f64,
    /// Task separation.
    pub separation: f64,
    /// Σ|φ's weights|.
    pub l1: f64,
    /// Weighted total.
    pub total: f64,
}

/// Mean loss terms of one epoch of a training (see `train`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochRecord {
    /// 1-based epoch number.
    pub epoch: usize,
    /// Adam steps taken in this epoch.
    pub steps: usize,
    /// Mean over this epoch's minibatches, each evaluated before its update.
    pub train: LossValues,
    /// Mean over the validation batches after the epoch; `None` without validation data.
    pub validation: Option<LossValues>,
    /// Wall-clock seconds of the epoch, validation included.
    pub seconds: f64,
}

impl LossValues {
    /// From the seven terms (order of [`TERM_NAMES`]) and the total.
    pub fn from_parts(terms: &[f64], total: f64) -> Self {
        Self {
            temporal: terms[0],
            proportionality: terms[1],
            causality: terms[2],
            repeatability: terms[3],
            consistency: terms[4],
            separation: terms[5],
            l1: terms[6],
            total,
        }
    }

    /// The seven terms followed by the total.
    pub fn as_array(&self) -> [f64; N_TERMS + 1] {
        [
            self.temporal,
            self.proportionality,
            self.causality,
            self.repeatability,
            self.consistency,
            self.separation,
            self.l1,
            self.total,
        ]
    }

    /// Whether every value is finite.
    pub fn is_finite(&self) -> bool {
        self.as_array().iter().all(|v| v.is_finite())
    }
}

/// Every member's loss terms on one batch, nothing read back yet.
#[derive(Debug, Clone)]
pub struct Loss {
    /// `[R, 7]`: member r's unweighted terms in the order of [`TERM_NAMES`].
    pub terms: Tensor<2>,
    /// `[R]`: member r's weighted total.
    pub totals: Tensor<1>,
    /// `[1]`: the sum of the totals, what backward runs on (each member's gradient is its own).
    pub total: Tensor<1>,
}

impl Loss {
    /// Every member's terms as numbers (one read-back of each tensor).
    pub fn values(&self) -> Vec<LossValues> {
        let mut sum = LossSum::default();
        sum.add(self.terms.clone(), self.totals.clone());
        sum.means(self.totals.dims()[0])
    }
}

/// The weights of every member's terms, `[R, 7]` ([`LossConfig::weights`] row by row), and
/// the ε of ‖Δs‖, which members share.
#[derive(Debug, Clone)]
pub struct LossWeights {
    /// `[R, 7]`.
    pub coefficients: Tensor<2>,
    /// ε inside the square root of ‖Δs‖.
    pub norm_epsilon: f64,
}

impl LossWeights {
    /// The weights of `losses` (one per member) for encoders of `n_gates` gates; `None` when
    /// the members' ε of ‖Δs‖ differ.
    pub fn new(losses: &[LossConfig], n_gates: usize, device: &Device) -> Option<Self> {
        let norm_epsilon = losses.first()?.norm_epsilon;
        if losses.iter().any(|l| l.norm_epsilon != norm_epsilon) {
            return None;
        }
        let values: Vec<f32> = losses.iter().flat_map(|l| l.weights(n_gates).map(|w| w as f32)).collect();
        let coefficients = Tensor::from_data(TensorData::new(values, [losses.len(), N_TERMS]), device);
        Some(Self { coefficients, norm_epsilon })
    }
}

/// Every member's loss (Eq. 3) on `batch` from its output `out` on `batch.inputs` (the L1
/// term comes from `model`'s weights).
pub fn loss_of(out: PopulationOutput, model: &Population, batch: &Batch, weights: &LossWeights) -> Loss {
    let b = batch.len();
    let r = model.len();
    let s = out.states.clone().narrow(2, 0, b);
    let s_next = out.states.narrow(2, b, b);
    let priors = robotic_priors(s, s_next, &batch.pairs, weights.norm_epsilon); // [G, K, 1, 4]
                                                                                // Task coherence looks at χ(o_t) only: o_{t+1} is the o_t of another transition.
    let [consistency, separation] =
        task_coherence(out.gates.narrow(2, 0, b), out.log_gates.narrow(2, 0, b), &batch.pairs);
    let [g, k, _, _] = priors.dims();
    let l1 = model.phi_l1().reshape([g, k, 1, 1]);
    let terms = Tensor::cat(vec![priors, consistency, separation, l1], 3).reshape([r, N_TERMS]);
    let totals = (terms.clone() * weights.coefficients.clone()).sum_dim(1).reshape([r]);
    Loss { terms, total: totals.clone().sum(), totals }
}

/// Every member's loss on `batch`, without autodiff (for validation and the final loss).
pub fn evaluate(model: &Population, batch: &Batch, weights: &LossWeights) -> Loss {
    let model = model.valid();
    loss_of(model.forward(batch.inputs.clone()), &model, batch, weights)
}

/// Running sums of the terms `[R, 7]` and totals `[R]` of R encoders' losses, kept on the
/// device: no read-back per step.
#[derive(Debug, Default)]
pub(crate) struct LossSum {
    terms: Option<(Tensor<2>, Tensor<1>)>,
    count: usize,
}

impl LossSum {
    /// Adds one batch's terms `[R, 7]` and totals `[R]`.
    pub(crate) fn add(&mut self, terms: Tensor<2>, totals: Tensor<1>) {
        let (t, s) = (terms.without_autodiff(), totals.without_autodiff());
        self.terms = Some(match self.terms.take() {
            None => (t, s),
            Some((st, ss)) => (st + t, ss + s),
        });
        self.count += 1;
    }

    /// Each member's mean (all zero without a batch).
    pub(crate) fn means(self, r: usize) -> Vec<LossValues> {
        let Some((terms, totals)) = self.terms else {
            return vec![LossValues::default(); r];
        };
        let n = self.count as f64;
        let (terms, totals) = (f64_values(terms), f64_values(totals));
        (0..r)
            .map(|m| {
                let row: Vec<f64> = terms[m * N_TERMS..(m + 1) * N_TERMS].iter().map(|x| x / n).collect();
                LossValues::from_parts(&row, totals[m] / n)
            })
            .collect()
    }
}
