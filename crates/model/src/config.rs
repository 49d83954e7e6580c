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
}

/// The network and its input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "StoredModelConfig")]
pub struct ModelConfig {
    /// Width of the encoder; when it differs from the token width a linear layer
    /// projects the tokens first.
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
    /// Token order of the input.
    pub token_order: TokenOrder,
    /// Placement rule.
    pub placement: PlacementRule,
    /// Width of the per-scene category identity code (0: the paper's tokens); see
    /// [`crate::encoding::InputSpec`].
    pub identity_dim: usize,
    /// Pair relations as attention biases; see [`crate::encoding::InputSpec`].
    pub relations: bool,
    /// The Numberbatch word vectors in the tokens; see [`crate::encoding::InputSpec`].
    pub word_vectors: bool,
    /// With [`ModelConfig::relations`], also give each pair whether its similarity
    /// passes the schema's threshold (the generator's own rule; a model given these
    /// bits is "rule-informed"); see [`crate::encoding::InputSpec`].
    pub threshold_bits: bool,
}

/// A [`ModelConfig`] as checkpoints and run folders store it, older ones included:
/// those also name options that were measured and not kept (layer norm first,
/// per-scene container codes, knowledge features as token features) and say
/// `no_word_vectors` for `word_vectors`; they are read when those options are off.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StoredModelConfig {
    d_model: usize,
    n_layers: usize,
    n_heads: usize,
    d_ff: usize,
    dropout: f64,
    d_embedding: usize,
    token_order: TokenOrder,
    placement: PlacementRule,
    #[serde(default)]
    identity_dim: usize,
    #[serde(default)]
    relations: bool,
    word_vectors: Option<bool>,
    #[serde(default = "yes")]
    threshold_bits: bool,
    #[serde(default)]
    no_word_vectors: Option<bool>,
    #[serde(default)]
    norm_first: bool,
    #[serde(default)]
    container_code_dim: usize,
    #[serde(default)]
    knowledge_features: bool,
}

fn yes() -> bool {
    true
}

impl TryFrom<StoredModelConfig> for ModelConfig {
    type Error = ConfigError;

    fn try_from(s: StoredModelConfig) -> Result<Self, ConfigError> {
        if s.norm_first {
            return Err(ConfigError::RemovedOption("norm_first"));
        }
        if s.container_code_dim != 0 {
            return Err(ConfigError::RemovedOption("container_code_dim"));
        }
        if s.knowledge_features {
            return Err(ConfigError::RemovedOption("knowledge_features"));
        }
        let word_vectors = match (s.word_vectors, s.no_word_vectors) {
            (Some(w), None) => w,
            (None, Some(no)) => !no,
            (None, None) => true,
            (Some(_), Some(_)) => {
                return Err(ConfigError::RemovedOption(
                    "no_word_vectors (beside word_vectors)",
                ))
            }
        };
        Ok(ModelConfig {
            d_model: s.d_model,
            n_layers: s.n_layers,
            n_heads: s.n_heads,
            d_ff: s.d_ff,
            dropout: s.dropout,
            d_embedding: s.d_embedding,
            token_order: s.token_order,
            placement: s.placement,
            identity_dim: s.identity_dim,
            relations: s.relations,
            word_vectors,
            threshold_bits: s.threshold_bits,
        })
    }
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
            token_order: TokenOrder::Canonical,
            placement: PlacementRule::Cosine,
            identity_dim: 0,
            relations: false,
            word_vectors: true,
            threshold_bits: false,
        }
    }

    /// consor's default (see the README's results for why): the paper's model with
    /// what differs.
    pub fn consor() -> Self {
        ModelConfig {
            d_model: 128,
            n_heads: 4,
            dropout: 0.1,
            identity_dim: 16,
            relations: true,
            word_vectors: false,
            threshold_bits: true,
            ..ModelConfig::paper()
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
            positional_instance: self.token_order == TokenOrder::Published,
            relations: self.relations,
            word_vectors: self.word_vectors,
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
#[serde(try_from = "StoredTrainConfig")]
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
    /// Each epoch, redraw which objects of each training example's goal are on the
    /// table (same goal, same number moved) and relabel its containers at random.
    pub augment: bool,
    /// The schemas whose examples are trained and validated on (all four unless a
    /// schema is held out, as in leave-one-schema-out).
    pub schemas: Vec<Schema>,
}

/// A [`TrainConfig`] as run folders store it, older ones included (their
/// `input_noise`, Gaussian noise on the word vectors, was measured and not kept; they
/// are read when it is 0).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StoredTrainConfig {
    model: ModelConfig,
    loss: LossKind,
    margin: f64,
    temperature: f64,
    learning_rate: f64,
    batch_size: usize,
    epochs: usize,
    patience: usize,
    seed: u64,
    cosine_decay: bool,
    #[serde(default)]
    augment: bool,
    #[serde(default = "all_schemas")]
    schemas: Vec<Schema>,
    #[serde(default)]
    input_noise: f64,
}

impl TryFrom<StoredTrainConfig> for TrainConfig {
    type Error = ConfigError;

    fn try_from(s: StoredTrainConfig) -> Result<Self, ConfigError> {
        if s.input_noise != 0.0 {
            return Err(ConfigError::RemovedOption("input_noise"));
        }
        Ok(TrainConfig {
            model: s.model,
            loss: s.loss,
            margin: s.margin,
            temperature: s.temperature,
            learning_rate: s.learning_rate,
            batch_size: s.batch_size,
            epochs: s.epochs,
            patience: s.patience,
            seed: s.seed,
            cosine_decay: s.cosine_decay,
            augment: s.augment,
            schemas: s.schemas,
        })
    }
}

fn all_schemas() -> Vec<Schema> {
    Schema::ALL.to_vec()
}

impl TrainConfig {
    /// The settings of a preset: the paper's, and consor's as what differs from it.
    pub fn preset(p: Preset) -> Self {
        let paper = TrainConfig {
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
            augment: false,
            schemas: all_schemas(),
        };
        match p {
            Preset::Paper => paper,
            Preset::Consor => TrainConfig {
                model: ModelConfig::consor(),
                loss: LossKind::Prototype,
                patience: 6,
                cosine_decay: true,
                augment: true,
                ..paper
            },
        }
    }
}
