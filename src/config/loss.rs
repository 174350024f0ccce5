//! `[loss]`: the weights of the robotic priors and task coherence (paper §5.1).

use serde::{Deserialize, Serialize};

use super::Checker;
use crate::error::Error;
use mtlrp_model::{LossConfig, TaskCoherence};

/// The loss weights (`[loss]`, paper §5.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LossSection {
    /// `"none"`, `"consistency"`, `"separation"` or `"both"` (the ablation of Fig. 7).
    pub task_coherence: TaskCoherence,
    pub temporal: f64,
    pub proportionality: f64,
    pub causality: f64,
    pub repeatability: f64,
    /// ω_τ, on the task-coherence terms.
    pub task_coherence_weight: f64,
    /// L1 weight on φ's weights.
    pub l1: f64,
}

impl Default for LossSection {
    fn default() -> Self {
        // The paper's weights (the model crate's defaults), but for ω_c: the paper's 1 lets the
        // optimiser settle on a state of the uncontrolled car, which only causality tells from
        // the controlled one; 2 removed most of those encoders on the final datasets of Fig. 3
        // and Fig. 5 (README, "The causality weight against the wrong-car optimum").
        let d = LossConfig::new();
        LossSection {
            task_coherence: d.task_coherence,
            temporal: d.temporal,
            proportionality: d.proportionality,
            causality: 2.0,
            repeatability: d.repeatability,
            task_coherence_weight: d.task_coherence_weight,
            l1: d.l1,
        }
    }
}

impl LossSection {
    pub fn to_model(&self) -> LossConfig {
        LossConfig::new()
            .with_task_coherence(self.task_coherence)
            .with_temporal(self.temporal)
            .with_proportionality(self.proportionality)
            .with_causality(self.causality)
            .with_repeatability(self.repeatability)
            .with_task_coherence_weight(self.task_coherence_weight)
            .with_l1(self.l1)
    }

    pub(super) fn validate(&self, check: &Checker) -> Result<(), Error> {
        for (key, w) in [
            ("loss.temporal", self.temporal),
            ("loss.proportionality", self.proportionality),
            ("loss.causality", self.causality),
            ("loss.repeatability", self.repeatability),
            ("loss.task_coherence_weight", self.task_coherence_weight),
            ("loss.l1", self.l1),
        ] {
            // Weights scale f32 loss terms: 1e300 would make them infinite.
            check.require(w.is_finite() && (0.0..=1e6).contains(&w), key, "a weight from 0 to 1 000 000", w)?;
        }
        Ok(())
    }
}
