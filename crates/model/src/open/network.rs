//! The open-vocabulary network: relational Transformer layers over the scene's tokens
//! (placed objects, table objects, receptacles), then a scorer of every (table object,
//! receptacle) pair from their contextual embeddings and the pair features; a softmax
//! over a scene's receptacles gives each placement's probability.

use super::encoding::{OpenEncoded, PAIR_DIM, RELATION_DIM, ROLES};
use crate::network::{relational_stack, RelationalLayer};
use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

/// Sizes of the open network; the defaults are the shipped model's.
#[derive(Config, Debug, PartialEq)]
pub struct OpenNetConfig {
    /// Token width inside the encoder.
    #[config(default = 64)]
    pub d_model: usize,
    /// Feed-forward width.
    #[config(default = 128)]
    pub d_ff: usize,
    /// Attention heads.
    #[config(default = 4)]
    pub n_heads: usize,
    /// Relational layers.
    #[config(default = 2)]
    pub n_layers: usize,
    /// Hidden width of the pair scorer.
    #[config(default = 64)]
    pub d_pair: usize,
    /// Dropout in training.
    #[config(default = 0.1)]
    pub dropout: f64,
    /// Width of the name embeddings the network reads: 384 (all-MiniLM-L6-v2) or 768
    /// (all-mpnet-base-v2). Checkpoints written before it was a setting are MiniLM's.
    #[config(default = 384)]
    pub embedding_dim: usize,
}

impl Default for OpenNetConfig {
    fn default() -> Self {
        OpenNetConfig::new()
    }
}

impl OpenNetConfig {
    /// Checks that the sizes fit together.
    pub fn validate(&self) -> Result<(), crate::ConfigError> {
        use crate::ConfigError;
        if self.d_model == 0 || self.n_heads == 0 || !self.d_model.is_multiple_of(self.n_heads) {
            return Err(ConfigError::HeadsDoNotDivide {
                d_model: self.d_model,
                n_heads: self.n_heads,
            });
        }
        if self.d_ff == 0 || self.d_pair == 0 || self.embedding_dim == 0 {
            return Err(ConfigError::NotPositive("d_ff, d_pair and embedding_dim"));
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return Err(ConfigError::Dropout(self.dropout));
        }
        Ok(())
    }
}

/// The network.
#[derive(Module, Debug)]
pub struct OpenNet {
    input: Linear,
    layers: Vec<RelationalLayer>,
    pair_hidden: Linear,
    pair_out: Linear,
}

/// A padded batch of encoded scenes.
#[derive(Debug, Clone)]
pub struct OpenBatch {
    /// `[B, N, embedding + ROLES]`.
    pub features: Tensor<3>,
    /// `[B, N]`, true at padding.
    pub pad: Tensor<2, Bool>,
    /// `[B, N, N, RELATION_DIM]`.
    pub relations: Tensor<4>,
    /// `[B, T, N]` one-hot token of each table object.
    pub table_select: Tensor<3>,
    /// `[B, K, N]` one-hot token of each receptacle.
    pub receptacle_select: Tensor<3>,
    /// `[B, T, K, PAIR_DIM]`.
    pub pairs: Tensor<4>,
    /// `[B, T, K]`: 0 for a real receptacle, −1e4 for padding.
    pub receptacle_mask: Tensor<3>,
    /// `[B, T]`: 1 at real table objects.
    pub table_valid: Tensor<2>,
    /// `[B, T, K]`: 1 at right receptacles (training only).
    pub answers: Option<Tensor<3>>,
}

/// Pads and stacks scenes, all encoded with one embedding.
pub fn collate(scenes: &[&OpenEncoded], device: &Device) -> OpenBatch {
    let b = scenes.len();
    let n = scenes.iter().map(|s| s.len).max().unwrap_or(1).max(1);
    let t = scenes
        .iter()
        .map(|s| s.table_tokens.len())
        .max()
        .unwrap_or(1)
        .max(1);
    let k = scenes
        .iter()
        .map(|s| s.receptacles())
        .max()
        .unwrap_or(1)
        .max(1);
    let f = scenes.first().map_or(ROLES, |s| s.token_dim);
    let (r, p) = (RELATION_DIM, PAIR_DIM);
    let mut features = vec![0f32; b * n * f];
    let mut pad = vec![true; b * n];
    let mut relations = vec![0f32; b * n * n * r];
    let mut table_select = vec![0f32; b * t * n];
    let mut receptacle_select = vec![0f32; b * k * n];
    let mut pairs = vec![0f32; b * t * k * p];
    let mut mask = vec![-1.0e4f32; b * t * k];
    let mut table_valid = vec![0f32; b * t];
    let with_answers = !scenes.is_empty() && scenes.iter().all(|s| s.answers.is_some());
    let mut answers = vec![0f32; if with_answers { b * t * k } else { 0 }];
    for (i, s) in scenes.iter().enumerate() {
        let len = s.len;
        features[i * n * f..(i * n + len) * f].copy_from_slice(&s.features);
        pad[i * n..i * n + len].fill(false);
        for a in 0..len {
            let dst = (i * n + a) * n * r;
            relations[dst..dst + len * r].copy_from_slice(&s.relations[a * len * r..][..len * r]);
        }
        let ks = s.receptacles();
        for (x, &tok) in s.table_tokens.iter().enumerate() {
            table_select[(i * t + x) * n + tok] = 1.0;
            table_valid[i * t + x] = 1.0;
            mask[(i * t + x) * k..][..ks].fill(0.0);
            for y in 0..ks {
                let dst = ((i * t + x) * k + y) * p;
                pairs[dst..dst + p].copy_from_slice(&s.pairs[(x * ks + y) * p..][..p]);
            }
            if let Some(ans) = &s.answers {
                for &y in &ans[x] {
                    answers[(i * t + x) * k + y] = 1.0;
                }
            }
        }
        for (y, &tok) in s.receptacle_tokens.iter().enumerate() {
            receptacle_select[(i * k + y) * n + tok] = 1.0;
        }
    }
    let t3 =
        |v: Vec<f32>, shape: [usize; 3]| Tensor::<3>::from_data(TensorData::new(v, shape), device);
    let t4 =
        |v: Vec<f32>, shape: [usize; 4]| Tensor::<4>::from_data(TensorData::new(v, shape), device);
    OpenBatch {
        features: t3(features, [b, n, f]),
        pad: Tensor::<2, Bool>::from_data(TensorData::new(pad, [b, n]), device),
        relations: t4(relations, [b, n, n, r]),
        table_select: t3(table_select, [b, t, n]),
        receptacle_select: t3(receptacle_select, [b, k, n]),
        pairs: t4(pairs, [b, t, k, p]),
        receptacle_mask: t3(mask, [b, t, k]),
        table_valid: Tensor::<2>::from_data(TensorData::new(table_valid, [b, t]), device),
        answers: with_answers.then(|| t3(answers, [b, t, k])),
    }
}

impl OpenNet {
    /// A freshly initialised network.
    pub fn new(config: &OpenNetConfig, device: &Device) -> Self {
        let linear = |i, o| LinearConfig::new(i, o).init(device);
        let widths = (config.d_model, config.d_ff, config.n_heads, config.dropout);
        OpenNet {
            input: linear(config.embedding_dim + ROLES, config.d_model),
            layers: RelationalLayer::stack(config.n_layers, widths, RELATION_DIM, device),
            pair_hidden: linear(config.d_model + PAIR_DIM, config.d_pair),
            pair_out: linear(config.d_pair, 1),
        }
    }

    /// `[B, T, K]` logits of each table object for each receptacle, padding at −1e4.
    pub fn forward(&self, batch: &OpenBatch) -> Tensor<3> {
        let x = relational_stack(
            &self.layers,
            self.input.forward(batch.features.clone()),
            batch.pad.clone(),
            batch.relations.clone(),
            None,
        );
        let table = batch.table_select.clone().matmul(x.clone()); // [B, T, D]
        let receptacles = batch.receptacle_select.clone().matmul(x); // [B, K, D]
        let [b, t, _] = table.dims();
        let k = receptacles.dims()[1];
        let joint = table.unsqueeze_dim::<4>(2) * receptacles.unsqueeze_dim::<4>(1); // [B, T, K, D]
        let input = Tensor::cat(vec![joint, batch.pairs.clone()], 3);
        let hidden = relu(self.pair_hidden.forward(input));
        let logits = self.pair_out.forward(hidden).reshape([b, t, k]);
        logits + batch.receptacle_mask.clone()
    }
}

/// Mean over real table objects of −log(probability of the right receptacles).
pub fn loss(logits: Tensor<3>, batch: &OpenBatch) -> Tensor<1> {
    let answers = batch
        .answers
        .clone()
        .expect("a training batch carries answers");
    let log_z = logsumexp(logits.clone());
    let right = logits + (answers.neg() + 1.0) * -1.0e4;
    let log_right = logsumexp(right);
    let per = (log_z - log_right) * batch.table_valid.clone();
    per.sum() / batch.table_valid.clone().sum().clamp_min(1.0)
}

/// `[B, T, K]` → `[B, T]` log-sum-exp over receptacles.
fn logsumexp(x: Tensor<3>) -> Tensor<2> {
    let max = x.clone().max_dim(2).detach();
    ((x - max.clone()).exp().sum_dim(2).log() + max).squeeze_dim::<2>(2)
}
