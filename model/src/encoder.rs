//! One type over both networks, so that training, evaluation and checkpoints treat MT-LRP and
//! LRP alike. An [`Encoder`] is its input normalisation followed by its network.

use std::path::{Path, PathBuf};

use burn::config::Config;
use burn::module::Module;
use burn::store::RecordError;
use burn::tensor::{Device, Tensor};
use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;

use crate::gated::{Gated, GatedConfig};
use crate::limits::{MAX_GATES, MAX_INPUTS, MAX_PARAMETERS, MAX_PHI_PRE_LAYERS, MAX_PHI_PRE_WIDTH, MAX_STATE_DIM};
use crate::linear::{Lrp, LrpConfig};
use crate::normalization::{NormStats, Normalization};

/// File name of the encoder's burnpack record inside a checkpoint folder.
pub const RECORD_FILE: &str = "encoder.bpk";

/// Which network, and its shape.
#[derive(Config, Debug, PartialEq)]
pub enum EncoderConfig {
    /// MT-LRP: gate χ and gating tensor G (Eq. 2).
    Gated(GatedConfig),
    /// LRP: one linear map, no gate.
    Lrp(LrpConfig),
}

/// The network behind an encoder.
#[derive(Module, Debug)]
pub enum Net {
    /// MT-LRP.
    Gated(Gated),
    /// LRP.
    Lrp(Lrp),
}

/// Normalisation + network. Its record holds both (see [`Normalization`]).
#[derive(Module, Debug)]
pub struct Encoder {
    /// Per-pixel mean / global std of the training observations; never trained.
    pub normalization: Normalization,
    /// MT-LRP or LRP.
    pub net: Net,
}

/// Gives the parameters the ids 1, 2, … in module order. Burn draws a random id for each
/// parameter and writes it into the record, so two trainings to the same weights would make
/// files that differ in those bytes. A loaded encoder only encodes (resumable training keeps its
/// own snapshot, optimiser state included), so nothing depends on the drawn ids.
#[derive(Default)]
struct NumberedIds(u64);

impl burn::module::ModuleMapper for NumberedIds {
    fn map_float<const D: usize>(
        &mut self,
        mut param: burn::module::Param<Tensor<D>>,
    ) -> burn::module::Param<Tensor<D>> {
        self.0 += 1;
        param.id = burn::module::ParamId::from(self.0);
        param
    }
}

impl EncoderConfig {
    /// An MT-LRP network: N inputs, T gates, M state dimensions, φ_pre's layer widths
    /// (empty for the identity).
    pub fn gated(n_inputs: usize, n_gates: usize, state_dim: usize, phi_pre: Vec<usize>) -> Self {
        Self::Gated(
            GatedConfig::new()
                .with_n_inputs(n_inputs)
                .with_n_gates(n_gates)
                .with_state_dim(state_dim)
                .with_phi_pre(phi_pre),
        )
    }

    /// An LRP network: N inputs, M state dimensions.
    pub fn lrp(n_inputs: usize, state_dim: usize) -> Self {
        Self::Lrp(LrpConfig::new().with_n_inputs(n_inputs).with_state_dim(state_dim))
    }

    /// `Ok` when the shape is one mtlrp trains (the bounds of [`crate::limits`]): 1 to
    /// [`MAX_INPUTS`] inputs, 1 to [`MAX_GATES`] gates, 1 to [`MAX_STATE_DIM`] state
    /// dimensions and at most [`MAX_PHI_PRE_LAYERS`] φ_pre widths, each 1 to
    /// [`MAX_PHI_PRE_WIDTH`]; else a message naming the shape. Check before
    /// [`Self::init`] or [`Self::load`] allocate the encoder.
    pub fn check_shape(&self) -> Result<(), String> {
        let (n_inputs, n_gates, state_dim) = (self.n_inputs(), self.n_gates(), self.state_dim());
        let phi_pre: &[usize] = match self {
            Self::Gated(c) => &c.phi_pre,
            Self::Lrp(_) => &[],
        };
        let ok = (1..=MAX_INPUTS).contains(&n_inputs)
            && (1..=MAX_GATES).contains(&n_gates)
            && (1..=MAX_STATE_DIM).contains(&state_dim)
            && phi_pre.len() <= MAX_PHI_PRE_LAYERS
            && phi_pre.iter().all(|w| (1..=MAX_PHI_PRE_WIDTH).contains(w));
        if !ok {
            return Err(format!(
                "shapes out of range (n_inputs {n_inputs}, n_gates {n_gates}, state_dim {state_dim}, phi_pre {phi_pre:?})"
            ));
        }
        match self.n_parameters() {
            Some(p) if p <= MAX_PARAMETERS => Ok(()),
            p => Err(format!(
                "{} weights (n_inputs {n_inputs}, n_gates {n_gates}, state_dim {state_dim}, phi_pre {phi_pre:?}), \
                 more than the {MAX_PARAMETERS} an encoder may have",
                p.map_or("too many".to_string(), |p| p.to_string())
            )),
        }
    }

    /// Weights of the encoder, its normalisation's N means included; `None` on overflow.
    pub fn n_parameters(&self) -> Option<usize> {
        let (n, t, m) = (self.n_inputs(), self.n_gates(), self.state_dim());
        let linear = |i: usize, o: usize| i.checked_mul(o)?.checked_add(o);
        let net = match self {
            // χ_pre N → T, G [T, M, F], φ_pre's layers.
            Self::Gated(c) => {
                let widths: Vec<usize> = std::iter::once(n).chain(c.phi_pre.iter().copied()).collect();
                let phi_pre = widths.windows(2).try_fold(0usize, |sum, w| sum.checked_add(linear(w[0], w[1])?))?;
                let g = t.checked_mul(m)?.checked_mul(c.n_features())?;
                linear(n, t)?.checked_add(g)?.checked_add(phi_pre)?
            }
            // W [M, N].
            Self::Lrp(_) => m.checked_mul(n)?,
        };
        net.checked_add(n)
    }

    /// N.
    pub fn n_inputs(&self) -> usize {
        match self {
            Self::Gated(c) => c.n_inputs,
            Self::Lrp(c) => c.n_inputs,
        }
    }

    /// T (1 for LRP).
    pub fn n_gates(&self) -> usize {
        match self {
            Self::Gated(c) => c.n_gates,
            Self::Lrp(_) => 1,
        }
    }

    /// M.
    pub fn state_dim(&self) -> usize {
        match self {
            Self::Gated(c) => c.state_dim,
            Self::Lrp(c) => c.state_dim,
        }
    }

    /// A fresh encoder with Glorot weights drawn from a generator seeded with `seed` (see
    /// [`crate::init`]: the same seed gives the same weights, whatever runs beside it), and
    /// the given input statistics (`NormStats::fit` on the training data, or
    /// `NormStats::identity`).
    pub fn init(&self, stats: &NormStats, seed: u64, device: &Device) -> Encoder {
        self.build(stats, seed, device)
    }

    /// Load `dir/encoder.bpk` into an encoder of this shape on `device`. A record of another
    /// kind or shape is an error, not a panic.
    pub fn load(&self, dir: &Path, device: &Device) -> Result<Encoder, RecordError> {
        let path = dir.join(RECORD_FILE);
        let record =
            burn::store::ModuleRecord::load(&path).map_err(|e| RecordError::Io(format!("{}: {e}", path.display())))?;
        // The record replaces every value of this blank encoder.
        let blank = self.build(&NormStats::identity(self.n_inputs()), 0, device);
        blank.try_load_record(record)
    }

    fn build(&self, stats: &NormStats, seed: u64, device: &Device) -> Encoder {
        assert_eq!(stats.mean.len(), self.n_inputs(), "normalisation size ≠ N");
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let net = match self {
            Self::Gated(c) => Net::Gated(c.init(&mut rng, device)),
            Self::Lrp(c) => Net::Lrp(c.init(&mut rng, device)),
        };
        Encoder { normalization: Normalization::new(stats, device), net }
    }
}

impl Encoder {
    /// Every linear map of the network that reads the inputs, as the rows of one `[K, N]`
    /// matrix (K = T + M·T for MT-LRP, M for LRP): the first layer of the forward pass (see
    /// [`crate::population`]).
    pub fn fused_weights(&self) -> Tensor<2> {
        match &self.net {
            Net::Gated(net) => net.fused_weights(),
            Net::Lrp(net) => net.fused_weights(),
        }
    }

    /// The configuration this encoder has the shape of.
    pub fn config(&self) -> EncoderConfig {
        match &self.net {
            Net::Gated(net) => {
                let [n, t, m] = net.dims();
                EncoderConfig::gated(n, t, m, net.phi_pre_widths())
            }
            Net::Lrp(net) => {
                let [n, m] = net.dims();
                EncoderConfig::lrp(n, m)
            }
        }
    }

    /// N.
    pub fn n_inputs(&self) -> usize {
        self.config().n_inputs()
    }

    /// T (1 for LRP).
    pub fn n_gates(&self) -> usize {
        self.config().n_gates()
    }

    /// M.
    pub fn state_dim(&self) -> usize {
        self.config().state_dim()
    }

    /// Write the record to `dir/encoder.bpk` (the folder must exist); returns the path. Equal
    /// weights give equal bytes (and checksums): see [`NumberedIds`].
    pub fn save(&self, dir: &Path) -> Result<PathBuf, RecordError> {
        let path = dir.join(RECORD_FILE);
        self.clone().map(&mut NumberedIds::default()).save_file(&path)?;
        Ok(path)
    }

    /// Write the weights and the normalisation to a safetensors file at `path` (replacing it
    /// atomically), for PyTorch and numpy users: linear weights in PyTorch's `[out, in]`
    /// layout, G as `[T, M, F]`, `normalization.mean` `[N]` and `normalization.std` `[1]`;
    /// `metadata` goes into the file's header beside Burn's own.
    pub fn export_safetensors(&self, path: &Path, metadata: &[(&str, String)]) -> Result<(), String> {
        use burn::store::{BurnToPyTorchAdapter, ModuleSnapshot, SafetensorsStore};
        let mut store = SafetensorsStore::from_file(path)
            .overwrite(true)
            .skip_enum_variants(true)
            .with_to_adapter(BurnToPyTorchAdapter);
        for (key, value) in metadata {
            store = store.metadata(*key, value.clone());
        }
        self.valid().save_into(&mut store).map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_shape_accepts_exactly_the_limits() {
        let gated = |n, t, m, phi_pre: &[usize]| EncoderConfig::gated(n, t, m, phi_pre.to_vec());
        let max_phi_pre = vec![MAX_PHI_PRE_WIDTH; MAX_PHI_PRE_LAYERS];
        for valid in [
            gated(768, 5, 2, &[]),
            gated(1, 1, 1, &[1]),
            gated(768, 5, 2, &max_phi_pre),
            gated(768, MAX_GATES, MAX_STATE_DIM, &[]),
            gated(MAX_INPUTS, 5, 2, &[]),
            EncoderConfig::lrp(768, 4),
            EncoderConfig::lrp(1, 1),
            // (M + 1) · N = 2²⁶ weights, normalisation included: MAX_PARAMETERS exactly.
            EncoderConfig::lrp(MAX_INPUTS, MAX_STATE_DIM - 1),
        ] {
            assert_eq!(valid.check_shape(), Ok(()), "{valid:?}");
        }

        let too_many_layers = vec![8; MAX_PHI_PRE_LAYERS + 1];
        for invalid in [
            gated(MAX_INPUTS + 1, 5, 2, &[]),
            gated(768, MAX_GATES + 1, 2, &[]),
            gated(768, 5, MAX_STATE_DIM + 1, &[]),
            gated(768, 5, 2, &too_many_layers),
            gated(768, 5, 2, &[16, MAX_PHI_PRE_WIDTH + 1]),
            gated(0, 5, 2, &[]),
            gated(768, 0, 2, &[]),
            gated(768, 5, 0, &[]),
            gated(768, 5, 2, &[16, 0]),
            EncoderConfig::lrp(MAX_INPUTS + 1, 4),
            EncoderConfig::lrp(768, MAX_STATE_DIM + 1),
            EncoderConfig::lrp(0, 4),
            EncoderConfig::lrp(768, 0),
            // Each bound holds, but not their product (16 GiB of weights).
            gated(MAX_INPUTS, 5, 2, &[MAX_PHI_PRE_WIDTH]),
            gated(MAX_INPUTS, MAX_GATES, MAX_STATE_DIM, &[]),
            EncoderConfig::lrp(MAX_INPUTS, MAX_STATE_DIM),
        ] {
            assert!(invalid.check_shape().is_err(), "{invalid:?}");
        }
    }

    #[test]
    fn n_parameters_counts_every_weight() {
        // χ_pre 768·5 + 5, G 5·2·16, φ_pre 768·16 + 16, normalisation 768.
        let gated = EncoderConfig::gated(768, 5, 2, vec![16]);
        assert_eq!(gated.n_parameters(), Some(768 * 5 + 5 + 5 * 2 * 16 + 768 * 16 + 16 + 768));
        assert_eq!(EncoderConfig::lrp(768, 4).n_parameters(), Some(4 * 768 + 768));
        assert_eq!(EncoderConfig::lrp(usize::MAX, 4).n_parameters(), None);
    }

    #[test]
    fn the_constructors_are_the_builder_chains() {
        let chain = GatedConfig::new().with_n_inputs(12).with_n_gates(4).with_state_dim(3).with_phi_pre(vec![6]);
        assert_eq!(EncoderConfig::gated(12, 4, 3, vec![6]), EncoderConfig::Gated(chain));
        let chain = LrpConfig::new().with_n_inputs(12).with_state_dim(3);
        assert_eq!(EncoderConfig::lrp(12, 3), EncoderConfig::Lrp(chain));
    }

    #[test]
    fn check_shape_names_the_shape() {
        let gated = EncoderConfig::gated(768, 0, 2, vec![16, 8]);
        assert_eq!(
            gated.check_shape(),
            Err("shapes out of range (n_inputs 768, n_gates 0, state_dim 2, phi_pre [16, 8])".to_string())
        );
        let lrp = EncoderConfig::lrp(0, 4);
        assert_eq!(
            lrp.check_shape(),
            Err("shapes out of range (n_inputs 0, n_gates 1, state_dim 4, phi_pre [])".to_string())
        );
    }
}
