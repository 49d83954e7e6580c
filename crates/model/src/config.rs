//! Model and training configurations, with the paper's values as a preset.

use crate::encoding::TokenOrder;
use crate::ConfigError;
use consor_scene::Schema;
use serde::{Deserialize, Serialize};

/// How a table object's container is chosen from the container centroids.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlacementRule {
    /// Highest cosine similarity to the centroid (the paper).
    Cosine,
    /// Highest dot product with the unnormalised centroid (the published code).
    Dot,
}

/// The training objective.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LossKind {
    /// Triplet margin loss over all triplets of a scene (the paper).
    Triplet,
    /// Softmax of each table object over the scene's container centroids against its
    /// goal container (aligned with the placement rule).
    Prototype,
    /// The sum of both.
    Both,
}

/// The network and its input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Width of the encoder; when it differs from the token width (312) a linear
    /// layer projects the tokens first.
    pub d_model: usize,
    /// Encoder layers.
    pub n_layers: usize,
    /// Attention heads.
    pub n_heads: usize,
    /// Width of the feed-forward layers.
    pub d_ff: usize,
    /// Dropout in the encoder.
    pub dropout: f64,
    /// Width of the output embedding (L2-normalised).
    pub d_embedding: usize,
    /// Layer norm before (true) or after (false, the paper) each sub-layer.
    pub norm_first: bool,
    /// Token order of the input.
    pub token_order: TokenOrder,
    /// Placement rule.
    pub placement: PlacementRule,
    /// Width of the per-scene category identity code (0: the paper's tokens); see
    /// [`crate::encoding::InputSpec`].
    #[serde(default)]
    pub identity_dim: usize,
    /// Width of the per-scene container code (0: none); see
    /// [`crate::encoding::InputSpec`].
    #[serde(default)]
    pub container_code_dim: usize,
    /// Append the categories' knowledge features to the tokens; see
    /// [`crate::encoding::InputSpec`].
    #[serde(default)]
    pub knowledge_features: bool,
    /// Pair relations as attention biases; see [`crate::encoding::InputSpec`].
    #[serde(default)]
    pub relations: bool,
    /// Leave the word vectors out of the tokens; see [`crate::encoding::InputSpec`].
    #[serde(default)]
    pub no_word_vectors: bool,
    /// With [`ModelConfig::relations`], also give each pair whether its similarity
    /// passes the schema's threshold (the generator's own rule; a model given these
    /// bits is "rule-informed"); see [`crate::encoding::InputSpec`].
    #[serde(default = "yes")]
    pub threshold_bits: bool,
}

fn yes() -> bool {
    true
}

impl ModelConfig {
    /// The paper's model (SPEC §6): 3 post-norm layers, d 312, 2 heads, ff 256,
    /// ReLU, dropout 0.5, head 64, cosine placement; order-free input.
    pub fn paper() -> Self {
        ModelConfig {
            d_model: 312,
            n_layers: 3,
            n_heads: 2,
            d_ff: 256,
            dropout: 0.5,
            d_embedding: 64,
            norm_first: false,
            token_order: TokenOrder::Canonical,
            placement: PlacementRule::Cosine,
            identity_dim: 0,
            container_code_dim: 0,
            knowledge_features: false,
            relations: false,
            no_word_vectors: false,
            threshold_bits: false,
        }
    }

    /// consor's default (see the README's results for why).
    pub fn consor() -> Self {
        ModelConfig {
            d_model: 128,
            n_layers: 3,
            n_heads: 4,
            d_ff: 256,
            dropout: 0.1,
            d_embedding: 64,
            norm_first: false,
            token_order: TokenOrder::Canonical,
            placement: PlacementRule::Cosine,
            identity_dim: 16,
            container_code_dim: 0,
            knowledge_features: false,
            relations: true,
            no_word_vectors: true,
            threshold_bits: true,
        }
    }

    /// What the tokens hold.
    pub fn input(&self) -> crate::encoding::InputSpec {
        self.input_in(self.token_order)
    }

    /// The same input in another token order.
    pub fn input_in(&self, order: TokenOrder) -> crate::encoding::InputSpec {
        crate::encoding::InputSpec {
            order,
            identity_dim: self.identity_dim,
            container_code_dim: self.container_code_dim,
            positional_instance: self.token_order == TokenOrder::Published,
            knowledge_features: self.knowledge_features,
            relations: self.relations,
            no_word_vectors: self.no_word_vectors,
            threshold_bits: self.threshold_bits,
        }
    }

    /// Checks the values fit together.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.d_model == 0 || self.n_heads == 0 || !self.d_model.is_multiple_of(self.n_heads) {
            return Err(ConfigError::HeadsDoNotDivide {
                d_model: self.d_model,
                n_heads: self.n_heads,
            });
        }
        if self.n_layers == 0 || self.d_ff == 0 || self.d_embedding == 0 {
            return Err(ConfigError::NotPositive("n_layers, d_ff and d_embedding"));
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return Err(ConfigError::Dropout(self.dropout));
        }
        Ok(())
    }
}

/// Named starting points for `consor train --preset`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// consor's default model and objective.
    Consor,
    /// The paper's model and objective.
    Paper,
}

/// How the model is trained.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// The network.
    pub model: ModelConfig,
    /// The objective.
    pub loss: LossKind,
    /// Triplet margin (0.75).
    pub margin: f64,
    /// Softmax temperature of the prototype loss.
    pub temperature: f64,
    /// Adam learning rate (1e-3).
    pub learning_rate: f64,
    /// Scenes per batch (64).
    pub batch_size: usize,
    /// Epochs at most (30).
    pub epochs: usize,
    /// Stop after this many epochs without a better validation success rate.
    pub patience: usize,
    /// Seed of initialisation and batch order.
    pub seed: u64,
    /// Cosine decay of the learning rate to 5 % over the epochs (false: constant).
    pub cosine_decay: bool,
    /// Standard deviation of Gaussian noise added to the word vectors in training
    /// (0: none), so that the network learns smooth functions of them and transfers
    /// to unseen categories.
    #[serde(default)]
    pub input_noise: f64,
    /// Each epoch, redraw which objects of each training example's goal are on the
    /// table (same goal, same number moved) and relabel its containers at random.
    #[serde(default)]
    pub augment: bool,
    /// The schemas whose examples are trained and validated on (all four unless a
    /// schema is held out, as in leave-one-schema-out).
    #[serde(default = "all_schemas")]
    pub schemas: Vec<Schema>,
}

fn all_schemas() -> Vec<Schema> {
    Schema::ALL.to_vec()
}

impl TrainConfig {
    /// The settings of a preset.
    pub fn preset(p: Preset) -> Self {
        match p {
            Preset::Paper => TrainConfig {
                model: ModelConfig::paper(),
                loss: LossKind::Triplet,
                margin: 0.75,
                temperature: 0.1,
                learning_rate: 1e-3,
                batch_size: 64,
                epochs: 30,
                patience: 30,
                seed: 1,
                cosine_decay: false,
                input_noise: 0.0,
                augment: false,
                schemas: all_schemas(),
            },
            Preset::Consor => TrainConfig {
                model: ModelConfig::consor(),
                loss: LossKind::Prototype,
                margin: 0.75,
                temperature: 0.1,
                learning_rate: 1e-3,
                batch_size: 64,
                epochs: 30,
                patience: 6,
                seed: 1,
                cosine_decay: true,
                input_noise: 0.0,
                augment: true,
                schemas: all_schemas(),
            },
        }
    }
}
