//! A population: R encoders of one shape whose parameters are stacked along a leading member
//! dimension, so that one tensor operation does the work of all R. A training step is bound
//! by the number of tensor operations, not by arithmetic (model/PERFORMANCE.md), and the
//! protocol trains many encoders of identical shapes: restarts, repetitions, sweep points.
//! One encoder trains as a population of one: this is the only implementation of the
//! networks' training-time forward pass.
//!
//! The members are laid out as G *batch groups* of K members each, member r = g·K + k. The K
//! members of a group see the same minibatches (the restarts of one training); the groups see
//! their own (the repetitions of a stage). Inputs are `[G, rows, N]`, outputs and loss terms
//! `[G, K, …]`: G = 1 is the shared batch, K = 1 one batch per member.
//!
//! The parameters are those of [`Encoder::fused_weights`] — every linear map that reads the
//! inputs, as rows of one matrix per member — χ_pre's bias, and for a φ_pre MLP the rest of
//! φ_pre and G, each stacked. A member is initialised exactly as [`EncoderConfig::init`]
//! would initialise it alone with its seed, and [`Population::member`] hands it back as an
//! ordinary [`Encoder`].

use burn::module::{Module, ModuleMapper, Param};
use burn::nn::Linear;
use burn::optim::GradientsParams;
use burn::tensor::activation::{log_softmax, relu};
use burn::tensor::{Device, Tensor, TensorData};

use crate::encoder::{Encoder, EncoderConfig, Net};
use crate::gated::Gated;
use crate::linear::Lrp;
use crate::normalization::{NormStats, Normalization};
use crate::output::{add_grad, EncoderOutput, PopulationOutput};
use crate::values::f32_values;

/// R encoders of one shape, trained together.
#[derive(Module, Debug)]
pub struct Population {
    /// Every member's [`Encoder::fused_weights`], `[R, K_f, N]`: for MT-LRP χ_pre's weight
    /// (T rows) then G (M·T rows, row T + i·T + k is G[k, i, :]) or φ_pre's first weight (H
    /// rows); for LRP W (M rows).
    pub input_weights: Param<Tensor<3>>,
    /// χ_pre's bias, `[R, T]`; `None` for LRP.
    pub gate_bias: Option<Param<Tensor<2>>>,
    /// φ_pre after its first weight, and G; `None` for the identity φ_pre and for LRP.
    pub features: Option<Features>,
}

/// A φ_pre MLP's parameters that do not read the inputs, stacked.
#[derive(Module, Debug)]
pub struct Features {
    /// φ_pre's first bias, `[R, H]` (its weight is in [`Population::input_weights`]).
    pub first_bias: Param<Tensor<2>>,
    /// φ_pre's further layers.
    pub layers: Vec<StackedLinear>,
    /// G as `[R, M·T, F]`: row i·T + k is G[k, i, :].
    pub g: Param<Tensor<3>>,
}

/// One linear layer of every member.
#[derive(Module, Debug)]
pub struct StackedLinear {
    /// `[R, in, out]` (Burn's input-major layout).
    pub weight: Param<Tensor<3>>,
    /// `[R, out]`.
    pub bias: Param<Tensor<2>>,
}

impl Population {
    /// One member per seed, each with the weights [`EncoderConfig::init`] gives that seed.
    /// `None` without a seed.
    pub fn init(config: &EncoderConfig, seeds: &[u64], device: &Device) -> Option<Self> {
        if seeds.is_empty() {
            return None;
        }
        let identity = NormStats::identity(config.n_inputs());
        let members: Vec<Encoder> = seeds.iter().map(|&seed| config.init(&identity, seed, device)).collect();
        Some(Self::stack(&members))
    }

    /// The population of these encoders (all of one shape), their normalisations left out:
    /// the training batch arrives normalised.
    pub fn stack(members: &[Encoder]) -> Self {
        let gated_members: Vec<&Gated> = members.iter().filter_map(gated).collect();
        let stack2 =
            |f: &dyn Fn(&Gated) -> Tensor<1>| leaf(Tensor::stack(gated_members.iter().map(|g| f(g)).collect(), 0));
        let stack3 =
            |f: &dyn Fn(&Gated) -> Tensor<2>| leaf(Tensor::stack(gated_members.iter().map(|g| f(g)).collect(), 0));
        let input_weights = leaf(Tensor::stack(members.iter().map(Encoder::fused_weights).collect(), 0));
        let Some(first) = members.first().and_then(gated) else {
            return Self { input_weights, gate_bias: None, features: None };
        };
        let gate_bias = Some(stack2(&|g| bias(&g.gate)));
        let features = (!first.phi_pre.is_empty()).then(|| Features {
            first_bias: stack2(&|g| bias(&g.phi_pre[0])),
            layers: (1..first.phi_pre.len())
                .map(|l| StackedLinear {
                    weight: stack3(&|g| g.phi_pre[l].weight.val()),
                    bias: stack2(&|g| bias(&g.phi_pre[l])),
                })
                .collect(),
            g: stack3(&|g| g.g_rows()),
        });
        Self { input_weights, gate_bias, features }
    }

    /// R, the number of members.
    pub fn len(&self) -> usize {
        self.input_weights.lazy_shape().dims::<3>()[0]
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
        let [_, rows, _] = self.input_weights.lazy_shape().dims::<3>();
        match (&self.gate_bias, &self.features) {
            (_, Some(f)) => f.g.lazy_shape().dims::<3>()[1] / self.n_gates(),
            (Some(_), None) => (rows - self.n_gates()) / self.n_gates(),
            (None, None) => rows,
        }
    }

    /// Member `r` as an ordinary encoder with the normalisation `stats`, on the population's
    /// device.
    pub fn member(&self, r: usize, stats: &NormStats) -> Encoder {
        let w = member_of(self.input_weights.val(), r); // [K_f, N]
        let device = w.device();
        let (t, m) = (self.n_gates(), self.state_dim());
        let Some(gate_bias) = &self.gate_bias else {
            return Encoder { normalization: Normalization::new(stats, &device), net: Net::Lrp(Lrp { w: leaf(w) }) };
        };
        let k_f = w.dims()[0];
        let gate = linear(w.clone().narrow(0, 0, t).transpose(), member_of(gate_bias.val(), r)); // [N, T]
        let rest = w.narrow(0, t, k_f - t);
        let (g_rows, phi_pre) = match &self.features {
            None => (rest, Vec::new()),
            Some(f) => {
                let mut layers = vec![linear(rest.transpose(), member_of(f.first_bias.val(), r))];
                layers
                    .extend(f.layers.iter().map(|l| linear(member_of(l.weight.val(), r), member_of(l.bias.val(), r))));
                (member_of(f.g.val(), r), layers)
            }
        };
        let f = g_rows.dims()[1];
        // Row i·T + k is G[k, i, :].
        let g = leaf(g_rows.reshape([m, t, f]).swap_dims(0, 1));
        let net = Net::Gated(Gated { gate, g, phi_pre });
        Encoder { normalization: Normalization::new(stats, &device), net }
    }

    /// Every member's output for its group's normalised inputs `x` `[G, rows, N]`.
    pub fn forward(&self, x: Tensor<3>) -> PopulationOutput {
        self.head(project(x, self.input_weights.val()))
    }

    /// The rest of every member's network after the projections `z` `[G, K, rows, K_f]`
    /// (see [`project`]): the gate (bias, softmax), φ_pre's remaining layers and G if any,
    /// and the gating sum of Eq. 2; for LRP the projections are the states.
    pub fn head(&self, z: Tensor<4>) -> PopulationOutput {
        let [g, k, rows, k_f] = z.dims();
        let device = z.device();
        let Some(bias) = &self.gate_bias else {
            return PopulationOutput {
                states: z,
                gates: Tensor::ones([g, k, rows, 1], &device),
                log_gates: Tensor::zeros([g, k, rows, 1], &device),
            };
        };
        let (t, m) = (self.n_gates(), self.state_dim());
        // The bias enters as the outer product 1 · bᵀ: its gradient is then a matmul, not a
        // reduction over the rows (model/PERFORMANCE.md, "Why ops are fused").
        let ones = Tensor::ones([g, k, rows, 1], &device);
        let logits = z.clone().narrow(3, 0, t) + ones.matmul(bias.val().reshape([g, k, 1, t]));
        let log_gates = log_softmax(logits, 3); // log χ, [G, K, rows, T]
        let gates = log_gates.clone().exp(); // χ
        let rest = z.narrow(3, t, k_f - t);
        let projections = match &self.features {
            None => rest, // ⟨G[k, i, :], o⟩ at column i·T + k, [G, K, rows, M·T]
            Some(features) => features.projections(rest),
        };
        let states = gating_sum(gates.clone(), projections, m);
        PopulationOutput { states, gates, log_gates }
    }

    /// Σ |φ's weights| per member, `[R]`: G and φ_pre's weights for MT-LRP, W for LRP (see
    /// `crate::loss`).
    pub fn phi_l1(&self) -> Tensor<1> {
        let rows = self.input_weights.lazy_shape().dims::<3>()[1];
        let t = if self.gate_bias.is_some() { self.n_gates() } else { 0 };
        let from_inputs = l1_per_member(self.input_weights.val().narrow(1, t, rows - t));
        let Some(features) = &self.features else {
            return from_inputs;
        };
        let later = features.layers.iter().map(|l| l1_per_member(l.weight.val()));
        later.fold(from_inputs + l1_per_member(features.g.val()), |sum, l1| sum + l1)
    }

    /// Add ∂L/∂[`Self::input_weights`] = (∂L/∂z)ᵀ · x, from ∂L/∂z `[G, K, rows, K_f]` and the
    /// inputs `x` `[G, rows, N]`, to what `grads` holds for it (its L1 gradient).
    pub(crate) fn add_first_layer_grads(&self, dz: Tensor<4>, x: Tensor<3>, grads: &mut GradientsParams) {
        let [g, k, rows, kf] = dz.dims();
        let n = x.dims()[2];
        let dz = dz.swap_dims(1, 2).reshape([g, rows, k * kf]); // member-major columns
        let dw = dz.swap_dims(1, 2).matmul(x).reshape([g * k, kf, n]); // [R, K_f, N]
        add_grad(grads, self.input_weights.id, dw);
    }

    /// The same parameters (ids included, which optimiser state is keyed by) as new leaves of
    /// the autodiff graph. A population loaded from a record onto an autodiff device needs
    /// this: trained as loaded, its first backward pass panics ("graph tape has already been
    /// consumed", burn-autodiff 0.22.1). Weights from a device without autodiff (a warm
    /// start's encoder, loaded to encode) become autodiff tensors.
    pub(crate) fn into_new_leaves(self) -> Self {
        struct NewLeaves;
        impl ModuleMapper for NewLeaves {
            fn map_float<const D: usize>(&mut self, p: Param<Tensor<D>>) -> Param<Tensor<D>> {
                Param::initialized(p.id, p.val().detach().autodiff().require_grad())
            }
        }
        self.map(&mut NewLeaves)
    }
}

/// An encoder's forward pass, through the population code as a population of one (the
/// networks have one implementation).
impl Encoder {
    /// Encode raw observations `[R, N]` (values as recorded, e.g. in [0, 1]).
    pub fn forward(&self, observations: Tensor<2>) -> EncoderOutput {
        self.forward_normalized(self.normalization.forward(observations))
    }

    /// Encode inputs that are already normalised with this encoder's statistics, through
    /// the population code as a population of one (the networks have one implementation).
    /// The output carries no gradient to the encoder's parameters.
    pub fn forward_normalized(&self, x: Tensor<2>) -> EncoderOutput {
        Population::stack(std::slice::from_ref(self)).forward(x.unsqueeze()).squeeze_member()
    }

    /// States and gate probabilities of `n_rows` raw observations (row-major, N per row),
    /// computed without autodiff in chunks of `chunk` rows. Returns (states `[n_rows × M]`,
    /// χ `[n_rows × T]`), row-major.
    pub fn encode(&self, observations: &[f32], chunk: usize) -> (Vec<f32>, Vec<f32>) {
        let model = self.valid();
        let n = self.n_inputs();
        let device = model.normalization.mean.val().device();
        let network = Population::stack(std::slice::from_ref(&model));
        let (mut states, mut gates) = (Vec::new(), Vec::new());
        for rows in observations.chunks(chunk.max(1) * n) {
            let x = Tensor::<2>::from_data(TensorData::new(rows.to_vec(), [rows.len() / n, n]), &device);
            let out = network.forward(model.normalization.forward(x).unsqueeze()).squeeze_member();
            states.extend(f32_values(out.states));
            gates.extend(f32_values(out.gates));
        }
        (states, gates)
    }
}

impl Features {
    /// The projections ⟨G[k, i, :], φ_pre(o)⟩ `[G, K, rows, M·T]` (column i·T + k) from the
    /// part of z after the gate logits, x times φ_pre's first weight: the first bias, then
    /// ReLU and a layer for each further one (the last layer is linear), then G.
    fn projections(&self, after_logits: Tensor<4>) -> Tensor<4> {
        let [g, k, _, h] = after_logits.dims();
        let mut features = after_logits + self.first_bias.val().reshape([g, k, 1, h]);
        for layer in &self.layers {
            let [_, inputs, outputs] = layer.weight.lazy_shape().dims::<3>();
            let weight = layer.weight.val().reshape([g, k, inputs, outputs]);
            features = relu(features).matmul(weight) + layer.bias.val().reshape([g, k, 1, outputs]);
        }
        let [_, mt, f] = self.g.lazy_shape().dims::<3>();
        features.matmul(self.g.val().reshape([g, k, mt, f]).swap_dims(2, 3))
    }
}

/// The MT-LRP network of `encoder`, if it is one.
fn gated(encoder: &Encoder) -> Option<&Gated> {
    match &encoder.net {
        Net::Gated(g) => Some(g),
        Net::Lrp(_) => None,
    }
}

/// A linear layer's bias (every layer of the networks has one).
fn bias(layer: &Linear) -> Tensor<1> {
    layer.bias.as_ref().expect("the layer has a bias").val()
}

/// A linear layer of these values, as new leaves.
fn linear(weight: Tensor<2>, bias: Tensor<1>) -> Linear {
    Linear { weight: leaf(weight), bias: Some(leaf(bias)) }
}

/// Member `r`'s slice of a stacked parameter, without the member dimension.
fn member_of<const D: usize, const E: usize>(stacked: Tensor<D>, r: usize) -> Tensor<E> {
    stacked.narrow(0, r, 1).squeeze_dim(0)
}

/// Σ |x| per member of a stacked `[R, rows, cols]` tensor, `[R]`. One contiguous row per
/// member whatever R is, so that a member's sum is taken in the same order in every
/// population.
fn l1_per_member(x: Tensor<3>) -> Tensor<1> {
    let [r, rows, cols] = x.dims();
    x.abs().reshape([r, rows * cols]).sum_dim(1).reshape([r])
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

/// s_i = Σ_k χ_k ⟨G[k,i,:], φ_pre(o)⟩ (Eq. 2) from χ `[G, K, rows, T]` and the projections
/// `[G, K, rows, M·T]` (column i·T + k): χ repeated once per state dimension, times the
/// projections, summed in blocks of T columns — two matmuls with 0/1 matrices rather than a
/// slice, a product and a row sum per state dimension (model/PERFORMANCE.md, "The gate
/// head's 0/1 matmuls"). `[G, K, rows, M]`.
fn gating_sum(gates: Tensor<4>, projections: Tensor<4>, m: usize) -> Tensor<4> {
    let t = gates.dims()[3];
    let device = gates.device();
    let repeat = block_matrix([t, m * t], |r, c| c % t == r, &device).unsqueeze();
    let block_sums = block_matrix([m * t, m], |r, c| r / t == c, &device).unsqueeze();
    (gates.matmul(repeat) * projections).matmul(block_sums)
}

/// A `[rows, cols]` 0/1 matrix, 1 where `one(r, c)`.
fn block_matrix(shape: [usize; 2], one: impl Fn(usize, usize) -> bool, device: &Device) -> Tensor<2> {
    let [rows, cols] = shape;
    let values = (0..rows * cols).map(|at| if one(at / cols, at % cols) { 1.0f32 } else { 0.0 }).collect();
    Tensor::from_data(TensorData::new(values, shape), device)
}
