//! A population: R encoders of one shape whose parameters are stacked along a leading member
//! dimension, so that one tensor operation does the work of all R. A training step is bound
//! by the number of tensor operations, not by arithmetic (model/PERFORMANCE.md), and the
//! protocol trains many encoders of identical shapes: restarts, repetitions, sweep points.
//!
//! The members are laid out as G *batch groups* of K members each, member r = g·K + k. The K
//! members of a group see the same minibatches (the restarts of one training); the groups see
//! their own (the repetitions of a stage). Inputs are `[G, rows, N]`, outputs and loss terms
//! `[G, K, …]`: G = 1 is the shared batch, K = 1 one batch per member.
//!
//! The parameters are those of [`Encoder::fused_weights`] — every linear map that reads the
//! inputs, as rows of one matrix per member — and χ_pre's bias. A member is initialised
//! exactly as [`EncoderConfig::init`] would initialise it alone with its seed, and
//! [`Population::member`] hands it back as an ordinary [`Encoder`]. φ_pre MLPs are not
//! stacked (their layers after the first would need a stack each): [`Population::supports`]
//! says which shapes are.

use burn::module::{Module, Param};
use burn::optim::GradientsParams;
use burn::tensor::activation::log_softmax;
use burn::tensor::{Device, Tensor};

use crate::encoder::{Encoder, EncoderConfig, Net};
use crate::gated::{gating_sum, Gated};
use crate::linear::Lrp;
use crate::normalization::{NormStats, Normalization};
use crate::output::{add_grad, PopulationOutput};

/// R encoders of one shape, trained together.
#[derive(Module, Debug)]
pub struct Population {
    /// Every member's [`Encoder::fused_weights`], `[R, K_f, N]`: for MT-LRP χ_pre's weight
    /// (T rows) then G (M·T rows, row T + i·T + k is G[k, i, :]); for LRP W (M rows).
    pub first: Param<Tensor<3>>,
    /// χ_pre's bias, `[R, T]`; `None` for LRP.
    pub gate_bias: Option<Param<Tensor<2>>>,
}

impl Population {
    /// Whether encoders of `config`'s shape can be stacked: LRP, and MT-LRP with the identity
    /// φ_pre (the paper's).
    pub fn supports(config: &EncoderConfig) -> bool {
        match config {
            EncoderConfig::Gated(c) => c.phi_pre.is_empty(),
            EncoderConfig::Lrp(_) => true,
        }
    }

    /// One member per seed, each with the weights [`EncoderConfig::init`] gives that seed.
    /// `None` for a shape that is not [`Self::supports`]ed or no seed at all.
    pub fn init(config: &EncoderConfig, seeds: &[u64], device: &Device) -> Option<Self> {
        if !Self::supports(config) || seeds.is_empty() {
            return None;
        }
        let identity = NormStats::identity(config.n_inputs());
        let members: Vec<Encoder> = seeds.iter().map(|&seed| config.init(&identity, seed, device)).collect();
        Some(Self::stack(&members))
    }

    /// The population of these encoders (all of one [`Self::supports`]ed shape), their
    /// normalisations left out: the training batch arrives normalised.
    pub fn stack(members: &[Encoder]) -> Self {
        let first = Tensor::stack(members.iter().map(|e| e.fused_weights()).collect(), 0);
        let biases: Option<Vec<Tensor<1>>> = members
            .iter()
            .map(|e| match &e.net {
                Net::Gated(g) => Some(g.gate.bias.as_ref().expect("χ_pre has a bias").val()),
                Net::Lrp(_) => None,
            })
            .collect();
        Self { first: leaf(first), gate_bias: biases.map(|b| leaf(Tensor::stack(b, 0))) }
    }

    /// R, the number of members.
    pub fn len(&self) -> usize {
        self.first.lazy_shape().dims::<3>()[0]
    }

    /// Whether there are no members (never, for a population from [`Self::init`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// T (1 for LRP).
    pub fn n_gates(&self) -> usize {
        self.gate_bias.as_ref().map_or(1, |b| b.lazy_shape().dims::<2>()[1])
    }

    /// M.
    pub fn state_dim(&self) -> usize {
        let [_, rows, _] = self.first.lazy_shape().dims::<3>();
        match &self.gate_bias {
            Some(_) => (rows - self.n_gates()) / self.n_gates(),
            None => rows,
        }
    }

    /// Member `r` as an ordinary encoder with the normalisation `stats`, on the population's
    /// device.
    pub fn member(&self, r: usize, stats: &NormStats) -> Encoder {
        let [_, rows, n] = self.first.lazy_shape().dims::<3>();
        let w = self.first.val().narrow(0, r, 1).reshape([rows, n]); // [K_f, N]
        let device = w.device();
        let (t, m) = (self.n_gates(), self.state_dim());
        let net = match &self.gate_bias {
            Some(bias) => Net::Gated(Gated {
                gate: burn::nn::Linear {
                    weight: leaf(w.clone().narrow(0, 0, t).transpose()), // [N, T]
                    bias: Some(leaf(bias.val().narrow(0, r, 1).reshape([t]))),
                },
                // Rows T + i·T + k are G[k, i, :].
                g: leaf(w.narrow(0, t, m * t).reshape([m, t, n]).swap_dims(0, 1)),
                phi_pre: Vec::new(),
            }),
            None => Net::Lrp(Lrp { w: leaf(w) }),
        };
        Encoder { normalization: Normalization::new(stats, &device), net }
    }

    /// Every member's output for its group's normalised inputs `x` `[G, rows, N]`.
    pub fn forward(&self, x: Tensor<3>) -> PopulationOutput {
        self.head(project(x, self.first.val()))
    }

    /// The rest of every member's network after the projections `z` `[G, K, rows, K_f]`
    /// (see [`project`]): the gate (bias, softmax) and the gating sum of Eq. 2, as in
    /// [`Gated::head`]; for LRP the projections are the states.
    pub fn head(&self, z: Tensor<4>) -> PopulationOutput {
        let [g, k, rows, _] = z.dims();
        let device = z.device();
        let Some(bias) = &self.gate_bias else {
            return PopulationOutput {
                states: z,
                gates: Tensor::ones([g, k, rows, 1], &device),
                log_gates: Tensor::zeros([g, k, rows, 1], &device),
            };
        };
        let (t, m) = (self.n_gates(), self.state_dim());
        let logits = z.clone().narrow(3, 0, t) + bias.val().reshape([g, k, 1, t]);
        let log_gates = log_softmax(logits, 3); // log χ, [G, K, rows, T]
        let gates = log_gates.clone().exp(); // χ
        let projections = z.narrow(3, t, m * t).reshape([g * k * rows, m * t]);
        let states = gating_sum(gates.clone().reshape([g * k * rows, t]), projections, m);
        PopulationOutput { states: states.reshape([g, k, rows, m]), gates, log_gates }
    }

    /// Σ |φ's weights| per member, `[R]`: G for MT-LRP, W for LRP (see `crate::loss`).
    pub fn phi_l1(&self) -> Tensor<1> {
        let [r, rows, _] = self.first.lazy_shape().dims::<3>();
        let t = self.n_gates();
        let phi = match &self.gate_bias {
            Some(_) => self.first.val().narrow(1, t, rows - t),
            None => self.first.val(),
        };
        // One contiguous row per member whatever R is, so that a member's sum is taken in
        // the same order in every population.
        let [_, phi_rows, n] = phi.dims();
        phi.abs().reshape([r, phi_rows * n]).sum_dim(1).reshape([r])
    }

    /// Add ∂L/∂[`Self::first`] = (∂L/∂z)ᵀ · x, from ∂L/∂z `[G, K, rows, K_f]` and the inputs
    /// `x` `[G, rows, N]`, to what `grads` holds for it (its L1 gradient).
    pub(crate) fn add_first_layer_grads(&self, dz: Tensor<4>, x: Tensor<3>, grads: &mut GradientsParams) {
        let [g, k, rows, kf] = dz.dims();
        let n = x.dims()[2];
        let dz = dz.swap_dims(1, 2).reshape([g, rows, k * kf]); // member-major columns
        let dw = dz.swap_dims(1, 2).matmul(x).reshape([g * k, kf, n]); // [R, K_f, N]
        add_grad(grads, self.first.id, dw);
    }
}

impl Population {
    /// The same parameters (ids included, which optimiser state is keyed by) as new leaves of
    /// the autodiff graph. A population loaded from a record onto an autodiff device needs
    /// this: trained as loaded, its first backward pass panics ("graph tape has already been
    /// consumed", burn-autodiff 0.22.1).
    pub(crate) fn into_new_leaves(self) -> Self {
        fn fresh<const D: usize>(p: Param<Tensor<D>>) -> Param<Tensor<D>> {
            Param::initialized(p.id, p.val().detach().require_grad())
        }
        Self { first: fresh(self.first), gate_bias: self.gate_bias.map(fresh) }
    }
}

/// A trainable parameter of `value`'s numbers, a new leaf whatever graph `value` came from.
fn leaf<const D: usize>(value: Tensor<D>) -> Param<Tensor<D>> {
    Param::from_tensor(value.detach())
}

/// The first layer of every member, z = x · Wᵀ: inputs `x` `[G, rows, N]`, stacked weights `w`
/// `[R, K_f, N]` (R = G·K), projections `[G, K, rows, K_f]`. One batched matmul: group g's
/// inputs times its K members' rows side by side, so a shared batch (G = 1) is one matmul
/// of x with every member's weights.
pub fn project(x: Tensor<3>, w: Tensor<3>) -> Tensor<4> {
    let [g, rows, n] = x.dims();
    let [r, kf, _] = w.dims();
    let k = r / g;
    let w = w.reshape([g, k * kf, n]);
    x.matmul(w.swap_dims(1, 2)).reshape([g, rows, k, kf]).swap_dims(1, 2)
}
