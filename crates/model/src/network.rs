//! The ConSOR encoder: Transformer encoder layers over the tokens, then
//! ReLU → Linear → L2 normalisation per token (docs/spec.md §6).
//!
//! With [`ModelConfig::relations`] the layers are [`RelationalLayer`]s instead: the same
//! post-norm layer, with a learned per-head bias from each token pair's relation
//! features added to the attention scores.

use crate::config::ModelConfig;
use crate::encoding::RELATION_DIM;
use burn::nn::transformer::{
    TransformerEncoder, TransformerEncoderConfig, TransformerEncoderInput,
};
use burn::nn::{Dropout, DropoutConfig, LayerNorm, LayerNormConfig, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::{relu, softmax};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Dropout masks drawn from a generator the caller seeds. burn's `Dropout` draws from
/// one process-wide generator, so two batch shards trained on two threads at once would
/// race for it and a run would not repeat; this draws each shard's masks from its own.
#[derive(Debug, Clone)]
pub struct DropoutMasks {
    rng: ChaCha8Rng,
    p: f64,
}

impl DropoutMasks {
    /// Masks that zero each value with probability `p` (and scale the rest by
    /// `1 / (1 - p)`), drawn from `seed`.
    pub fn new(p: f64, seed: u64) -> Self {
        DropoutMasks {
            rng: ChaCha8Rng::seed_from_u64(seed),
            p,
        }
    }

    fn apply<const D: usize>(&mut self, x: Tensor<D>) -> Tensor<D> {
        if self.p <= 0.0 {
            return x;
        }
        let shape = x.shape();
        let keep = (1.0 / (1.0 - self.p)) as f32;
        let p = self.p as f32;
        let mask: Vec<f32> = (0..shape.num_elements())
            .map(|_| if self.rng.gen::<f32>() < p { 0.0 } else { keep })
            .collect();
        let device = x.device();
        x * Tensor::<D>::from_data(TensorData::new(mask, shape), &device)
    }
}

/// The network.
#[derive(Module, Debug)]
pub struct ConsorNet {
    /// Projection of the tokens to `d_model`, when it differs from the token width.
    pub input: Option<Linear>,
    /// The encoder layers.
    pub encoder: Encoder,
    /// The output head.
    pub head: Linear,
}

/// The encoder's layers: burn's Transformer encoder (the paper's), or relational
/// layers ([`ModelConfig::relations`]).
#[derive(Module, Debug)]
pub enum Encoder {
    /// burn's post-norm Transformer encoder.
    Plain(TransformerEncoder),
    /// [`RelationalLayer`]s, which read the pair relations.
    Relational(Vec<RelationalLayer>),
}

/// Checkpoint names of format 1, before the encoder was one enum, and their names now.
pub(crate) const FORMAT_1_KEYS: [(&str, &str); 2] = [
    (r"^encoder\.layers\.", "encoder.Plain.layers."),
    (r"^relational\.", "encoder.Relational."),
];

/// A post-norm Transformer encoder layer whose attention scores get a bias from the
/// token pairs' relation features (burn's encoder layer has no such input).
#[derive(Module, Debug)]
pub struct RelationalLayer {
    query: Linear,
    key: Linear,
    value: Linear,
    output: Linear,
    /// Relation features → one bias per head.
    relation_bias: Linear,
    ff_in: Linear,
    ff_out: Linear,
    norm_attention: LayerNorm,
    norm_ff: LayerNorm,
    dropout: Dropout,
    n_heads: usize,
}

impl RelationalLayer {
    /// `n` layers of `(width, feed-forward width, heads, dropout)` with
    /// `relation_dim` relation features per token pair.
    pub(crate) fn stack(
        n: usize,
        (d, d_ff, n_heads, dropout): (usize, usize, usize, f64),
        relation_dim: usize,
        device: &Device,
    ) -> Vec<Self> {
        (0..n)
            .map(|_| RelationalLayer::new(d, d_ff, n_heads, dropout, relation_dim, device))
            .collect()
    }

    fn new(
        d: usize,
        d_ff: usize,
        n_heads: usize,
        dropout: f64,
        relation_dim: usize,
        device: &Device,
    ) -> Self {
        let linear = |i, o| LinearConfig::new(i, o).init(device);
        RelationalLayer {
            query: linear(d, d),
            key: linear(d, d),
            value: linear(d, d),
            output: linear(d, d),
            relation_bias: linear(relation_dim, n_heads),
            ff_in: linear(d, d_ff),
            ff_out: linear(d_ff, d),
            norm_attention: LayerNormConfig::new(d).init(device),
            norm_ff: LayerNormConfig::new(d).init(device),
            dropout: DropoutConfig::new(dropout).init(),
            n_heads,
        }
    }

    /// `[B, N, D]` tokens, `[B, N]` padding (`None`: there is none), `[B, H, N, N]`
    /// attention biases (from the relations, see [`relational_stack`]) → `[B, N, D]`.
    /// Dropout draws from `masks` when given, else it is burn's (identity at inference).
    fn forward(
        &self,
        x: Tensor<3>,
        pad: Option<Tensor<2, Bool>>,
        bias: Tensor<4>,
        mut masks: Option<&mut DropoutMasks>,
    ) -> Tensor<3> {
        let mut drop = |t: Tensor<4>| match masks.as_deref_mut() {
            Some(m) => m.apply(t),
            None => self.dropout.forward(t),
        };
        let [b, n, d] = x.dims();
        let h = self.n_heads;
        let dk = d / h;
        let heads = |t: Tensor<3>| t.reshape([b, n, h, dk]).swap_dims(1, 2);
        let q = heads(self.query.forward(x.clone()));
        let k = heads(self.key.forward(x.clone()));
        let v = heads(self.value.forward(x.clone()));
        let scores = q.matmul(k.transpose()).div_scalar((dk as f32).sqrt()) + bias;
        let scores = match pad {
            Some(pad) => scores.mask_fill(pad.reshape([b, 1, 1, n]), -1.0e4),
            None => scores,
        };
        let weights = drop(softmax(scores, 3));
        let context = weights.matmul(v).swap_dims(1, 2).reshape([b, n, d]);
        // The 3-d tensors go through `drop` as [1, B, N, ·].
        let mut drop3 = |t: Tensor<3>| drop(t.unsqueeze_dim::<4>(0)).squeeze_dim::<3>(0);
        let x = self
            .norm_attention
            .forward(x + drop3(self.output.forward(context)));
        let ff = self
            .ff_out
            .forward(drop3(relu(self.ff_in.forward(x.clone()))));
        self.norm_ff.forward(x + drop3(ff))
    }
}

/// Runs relational layers over `[B, N, D]` tokens with `[B, N, N, R]` relations. The
/// relation biases of all layers come from one product (`[L·H, R] × [R, B·N·N]`, the
/// same values as each layer's own `relation_bias`): a product with 8 inputs and 4
/// outputs is mostly packing, so one wide product instead of one per layer saves time.
pub(crate) fn relational_stack(
    layers: &[RelationalLayer],
    mut x: Tensor<3>,
    pad: Tensor<2, Bool>,
    relations: Tensor<4>,
    mut masks: Option<&mut DropoutMasks>,
) -> Tensor<3> {
    let Some(first) = layers.first() else {
        return x;
    };
    let [b, n, _, r] = relations.dims();
    let (l, h) = (layers.len(), first.n_heads);
    let weight = Tensor::cat(
        layers
            .iter()
            .map(|l| l.relation_bias.weight.val())
            .collect(),
        1,
    );
    let bias = Tensor::cat(
        layers
            .iter()
            .map(|l| {
                l.relation_bias
                    .bias
                    .as_ref()
                    .expect("burn's Linear has a bias by default")
                    .val()
            })
            .collect(),
        0,
    );
    // [L·H, R] × [B, R, N·N]: the biases come out as [B, L, H, N, N] in memory order,
    // so that the attention scores they are added to stay contiguous (ops on permuted
    // tensors walk memory out of order and cost several times as much).
    let all = weight
        .transpose()
        .unsqueeze_dim::<3>(0)
        .matmul(relations.reshape([b, n * n, r]).swap_dims(1, 2))
        + bias.reshape([1, l * h, 1]);
    let all = all.reshape([b, l, h, n, n]);
    // Masking a batch without padding would change nothing (one scene, or scenes of
    // one length): skip it.
    let pad = pad.clone().any().into_scalar::<bool>().then_some(pad);
    for (i, layer) in layers.iter().enumerate() {
        let layer_bias = all.clone().narrow(1, i, 1).squeeze_dim::<4>(1);
        x = layer.forward(x, pad.clone(), layer_bias, masks.as_deref_mut());
    }
    x
}

impl ConsorNet {
    /// A freshly initialised network for tokens of width `token_dim`.
    pub fn new(config: &ModelConfig, token_dim: usize, device: &Device) -> Self {
        let input = (config.d_model != token_dim)
            .then(|| LinearConfig::new(token_dim, config.d_model).init(device));
        let encoder = if config.relations {
            let widths = (config.d_model, config.d_ff, config.n_heads, config.dropout);
            Encoder::Relational(RelationalLayer::stack(
                config.n_layers,
                widths,
                RELATION_DIM,
                device,
            ))
        } else {
            Encoder::Plain(
                TransformerEncoderConfig::new(
                    config.d_model,
                    config.d_ff,
                    config.n_heads,
                    config.n_layers,
                )
                .with_dropout(config.dropout)
                .with_activation(burn::nn::activation::ActivationConfig::Relu)
                .init(device),
            )
        };
        let head = LinearConfig::new(config.d_model, config.d_embedding).init(device);
        ConsorNet {
            input,
            encoder,
            head,
        }
    }

    /// `[B, N, F]` tokens, `[B, N]` padding mask and, for a relational network,
    /// `[B, N, N, R]` pair relations → `[B, N, D]` unit embeddings.
    ///
    /// # Panics
    /// When a relational network gets no relations (the encoding and the network come
    /// from the same config, so this is a programming error).
    /// Dropout of the relational layers draws from `masks` when given (training on
    /// threads); the plain encoder's is burn's.
    pub fn forward(
        &self,
        features: Tensor<3>,
        pad: Tensor<2, Bool>,
        relations: Option<Tensor<4>>,
        masks: Option<&mut DropoutMasks>,
    ) -> Tensor<3> {
        let mut x = match &self.input {
            Some(p) => p.forward(features),
            None => features,
        };
        match &self.encoder {
            Encoder::Plain(encoder) => {
                x = encoder.forward(TransformerEncoderInput::new(x).mask_pad(pad));
            }
            Encoder::Relational(layers) => {
                let relations = relations.expect("a relational network needs the pair relations");
                x = relational_stack(layers, x, pad, relations, masks);
            }
        }
        let x = self.head.forward(relu(x));
        let norm = (x.clone().powf_scalar(2.0).sum_dim(2) + 1e-12).sqrt();
        x / norm
    }
}
