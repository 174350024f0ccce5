//! MT-LRP — multi-task state representation learning with robotic priors (Raffin et al.,
//! "Unsupervised learning of state representations for multiple tasks"), in Burn 0.22.
//!
//! - [`gated`]: the MT-LRP network, gate χ and gating tensor G (Eq. 2);
//! - [`linear`]: the LRP baseline, one linear map;
//! - [`encoder`]: one type over both, with its input [`normalization`], records and config;
//! - [`priors`] (Eq. 1) and [`task_coherence`] (Eqs. 4–6), combined in [`loss`] (Eq. 3);
//! - [`train`]: Adam over seeded minibatches of borrowed [`batch::Transitions`];
//! - [`metrics`]: how well χ detects the (hidden) tasks;
//! - [`bench`]: seconds per training epoch on synthetic data.
//!
//! The crate works on whatever Burn [`Device`](burn::tensor::Device) it is given (see
//! [`device`]) and does no I/O besides encoder records.

pub mod batch;
pub mod bench;
pub mod device;
pub mod encoder;
pub mod gated;
pub mod init;
pub mod linear;
pub mod loss;
pub mod metrics;
pub mod normalization;
pub mod pairs;
pub mod priors;
pub mod task_coherence;
pub mod train;

pub use batch::{Batch, Transitions};
pub use device::{ndarray_autodiff_device, ndarray_device, Backend, BackendError};
pub use encoder::{Encoder, EncoderConfig, EncoderOutput, Net, RECORD_FILE};
pub use gated::{Gated, GatedConfig};
pub use linear::{Lrp, LrpConfig};
pub use loss::{loss_terms, LossConfig, LossTerms, LossValues, TaskCoherence, TERM_NAMES};
pub use metrics::{gate_metrics, GateMetrics};
pub use normalization::{NormStats, Normalization};
pub use train::{
    train, train_new, EpochRecord, Silent, Split, TrainConfig, TrainError, TrainObserver, TrainPlan, Trained,
};
