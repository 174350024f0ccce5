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
use burn::tensor::{Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::batch::Batch;
use crate::encoder::Encoder;
use crate::output::EncoderOutput;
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

/// Number of terms in [`LossTerms::vector`].
pub const N_TERMS: usize = 7;

/// Names of the terms, in the order of [`LossTerms::vector`] and [`LossValues::as_array`].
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

/// Every term of the loss of one minibatch, unweighted, as `[1]` tensors, and the weighted
/// total. Nothing here has been read back from the device.
#[derive(Debug, Clone)]
pub struct LossTerms {
    /// Temporal coherence (Eq. 1).
    pub temporal: Tensor<1>,
    /// Proportionality (Eq. 1).
    pub proportionality: Tensor<1>,
    /// Causality (Eq. 1).
    pub causality: Tensor<1>,
    /// Repeatability (Eq. 1).
    pub repeatability: Tensor<1>,
    /// Task consistency (Eq. 5).
    pub consistency: Tensor<1>,
    /// Task separation (Eq. 6).
    pub separation: Tensor<1>,
    /// Σ|φ's weights| (not yet multiplied by its weight).
    pub l1: Tensor<1>,
    /// All of the above in one `[7]` tensor, order of [`TERM_NAMES`].
    pub vector: Tensor<1>,
    /// Σ weight · term: what training minimises.
    pub total: Tensor<1>,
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

impl LossTerms {
    /// Read the terms back (one device read of the term vector, one of the total).
    pub fn values(&self) -> LossValues {
        let terms = f64_values(self.vector.clone());
        LossValues::from_parts(&terms, f64_values(self.total.clone())[0])
    }
}

/// The loss of one minibatch (Eq. 3). o_t and o_{t+1} go through the encoder in one pass.
pub fn loss_terms(encoder: &Encoder, batch: &Batch, config: &LossConfig) -> LossTerms {
    let out = encoder.forward_normalized(batch.inputs.clone());
    loss_terms_of(out, encoder, batch, config)
}

/// The loss of one minibatch from the encoder's output `out` on `batch.inputs` (the L1 term
/// comes from `encoder`'s weights).
pub fn loss_terms_of(out: EncoderOutput, encoder: &Encoder, batch: &Batch, config: &LossConfig) -> LossTerms {
    let b = batch.len();
    let s = out.states.clone().narrow(0, 0, b);
    let s_next = out.states.narrow(0, b, b);
    let priors = robotic_priors(s, s_next, &batch.masks, config.norm_epsilon);
    // Task coherence looks at χ(o_t) only: o_{t+1} is the o_t of another transition.
    let tau = task_coherence(out.gates.narrow(0, 0, b), out.log_gates.narrow(0, 0, b), &batch.masks);
    let l1 = encoder.phi_l1();
    let vector = Tensor::cat(
        vec![
            priors.temporal.clone(),
            priors.proportionality.clone(),
            priors.causality.clone(),
            priors.repeatability.clone(),
            tau.consistency.clone(),
            tau.separation.clone(),
            l1.clone(),
        ],
        0,
    );
    let weights = config.weights(encoder.n_gates()).map(|w| w as f32);
    let weights = Tensor::<1>::from_data(TensorData::new(weights.to_vec(), [N_TERMS]), &vector.device());
    let total = (vector.clone() * weights).sum();
    LossTerms {
        temporal: priors.temporal,
        proportionality: priors.proportionality,
        causality: priors.causality,
        repeatability: priors.repeatability,
        consistency: tau.consistency,
        separation: tau.separation,
        l1,
        vector,
        total,
    }
}

/// Running sums of the terms `[R, 7]` and totals `[R]` of R encoders' losses (R = 1: one
/// encoder's `vector.unsqueeze()` and `total`), kept on the device: no read-back per step.
#[derive(Default)]
pub(crate) struct LossSum {
    terms: Option<(Tensor<2>, Tensor<1>)>,
    count: usize,
}

impl LossSum {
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
