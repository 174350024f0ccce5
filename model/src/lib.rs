//! MT-LRP — multi-task state representation learning with robotic priors (Raffin et al.,
//! "Unsupervised learning of state representations for multiple tasks"), in Burn 0.22.
//!
//! The modules, bottom-up: each imports only modules above it in this list.
//!
//! - leaves: [`device`] (the Burn backends), [`init`] (seeded Glorot weights), [`limits`] (the
//!   shapes mtlrp trains), [`normalization`] (the encoder's input normalisation),
//!   [`values`] (tensors read back) and [`output`] (what an encoder computes,
//!   [`EncoderOutput`]);
//! - data: [`pairs`] (the pair sets the priors average over) and [`batch`] (borrowed
//!   [`batch::Transitions`] and the minibatches drawn from them);
//! - networks: [`gated`] (MT-LRP: gate χ and gating tensor G, Eq. 2) and [`linear`] (the LRP
//!   baseline, one linear map);
//! - [`encoder`]: one type over both networks, with its normalisation, records and config;
//! - [`population`]: R encoders' parameters stacked, in G batch groups of K members, and
//!   their forward pass — the one implementation of the networks, through which one encoder
//!   is a population of one;
//! - loss terms: [`priors`] (the robotic priors, Eq. 1) and [`task_coherence`] (Eqs. 4–6);
//! - [`loss`]: the objective (Eq. 3) of every member, always differentiated by autodiff, and
//!   the records of an epoch's loss terms;
//! - [`first_layer`]: the training step's loss and gradients — the one hand-written gradient,
//!   of the first layer, beside its pure-autodiff reference;
//! - [`snapshot`]: a training's state after an epoch (its population, Adam's moments, the
//!   records), to stop and resume from;
//! - [`train`](mod@train): Adam over seeded minibatches, for at least a number of epochs and of
//!   steps, for every member of a population;
//! - [`restarts`]: K initialisations on the same batches, the lowest final loss kept — for one
//!   training or many (repetitions);
//! - [`metrics`]: how well χ detects the (hidden) tasks; [`bench`](mod@bench): seconds per
//!   training epoch on synthetic data, for one encoder and for populations.
//!
//! The crate works on whatever Burn [`Device`](burn::tensor::Device) it is given (see
//! [`device`]) and does no I/O besides encoder records. Why the training step is written as
//! it is, with the measurements: `model/PERFORMANCE.md`.

pub mod batch;
pub mod bench;
pub mod device;
pub mod encoder;
pub mod first_layer;
pub mod gated;
pub mod init;
pub mod limits;
pub mod linear;
pub mod loss;
pub mod metrics;
pub mod normalization;
pub mod output;
pub mod pairs;
pub mod population;
pub mod priors;
pub mod restarts;
pub mod snapshot;
pub mod task_coherence;
pub mod train;
pub mod values;

pub use batch::{Batch, GroupRows, Transitions};
pub use device::{ndarray_autodiff_device, ndarray_device, Backend, BackendError};
pub use encoder::{Encoder, EncoderConfig, Net, RECORD_FILE};
pub use gated::{Gated, GatedConfig};
pub use linear::{Lrp, LrpConfig};
pub use loss::{Loss, LossConfig, LossValues, LossWeights, TaskCoherence, TERM_NAMES};
pub use metrics::{gate_metrics, GateMetrics};
pub use normalization::{NormStats, Normalization};
pub use output::EncoderOutput;
pub use population::Population;
pub use restarts::{
    restart_seed, resume_restarts, train_new, train_restart, train_restarts, train_restarts_together, Restarts,
    Training,
};
pub use snapshot::Snapshot;
pub use train::{
    resume_population, train_population, EpochRecord, Group, Member, Silent, Split, TrainConfig, TrainError,
    TrainObserver, TrainPlan, Trained,
};
pub use values::{f32_values, f64_values};
