//! The ConSOR encoder: Transformer encoder layers over the tokens, then
//! ReLU → Linear → L2 normalisation per token (SPEC §6).

use crate::config::ModelConfig;
use burn::nn::transformer::{
    TransformerEncoder, TransformerEncoderConfig, TransformerEncoderInput,
};
use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

/// The network.
#[derive(Module, Debug)]
pub struct ConsorNet {
    /// Projection of the tokens to `d_model`, when it differs from the token width.
    pub input: Option<Linear>,
    /// The encoder layers.
    pub encoder: TransformerEncoder,
    /// The output head.
    pub head: Linear,
}

impl ConsorNet {
    /// A freshly initialised network for tokens of width `token_dim`.
    pub fn new(config: &ModelConfig, token_dim: usize, device: &Device) -> Self {
        let input = (config.d_model != token_dim)
            .then(|| LinearConfig::new(token_dim, config.d_model).init(device));
        let encoder = TransformerEncoderConfig::new(
            config.d_model,
            config.d_ff,
            config.n_heads,
            config.n_layers,
        )
        .with_dropout(config.dropout)
        .with_norm_first(config.norm_first)
        .with_activation(burn::nn::activation::ActivationConfig::Relu)
        .init(device);
        let head = LinearConfig::new(config.d_model, config.d_embedding).init(device);
        ConsorNet {
            input,
            encoder,
            head,
        }
    }

    /// `[B, N, F]` tokens and `[B, N]` padding mask → `[B, N, D]` unit embeddings.
    pub fn forward(&self, features: Tensor<3>, pad: Tensor<2, Bool>) -> Tensor<3> {
        let x = match &self.input {
            Some(p) => p.forward(features),
            None => features,
        };
        let x = self
            .encoder
            .forward(TransformerEncoderInput::new(x).mask_pad(pad));
        let x = self.head.forward(relu(x));
        let norm = (x.clone().powf_scalar(2.0).sum_dim(2) + 1e-12).sqrt();
        x / norm
    }
}
