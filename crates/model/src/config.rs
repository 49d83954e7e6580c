//! Model and training settings as burn [`Config`]s: their defaults are consor's
//! shipped settings, and the paper's preset states what differs from them.
//!
//! Checkpoints and run folders are read through [`StoredModelConfig`] and
//! [`StoredTrainConfig`], which also take the names older versions wrote.

use crate::encoding::TokenOrder;
use crate::ConfigError;
use burn::config::Config;
use consor_scene::Schema;
use serde::{Deserialize, Deserializer, Serialize};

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

/// The network and its input; the defaults are consor's shipped model.
#[derive(Config, Debug, PartialEq)]
pub struct ModelConfig {
    /// Width of the encoder; when it differs from the token width a linear layer
    /// projects the tokens first.
    #[config(default = 128)]
    pub d_model: usize,
    /// Encoder layers.
    #[config(default = 3)]
    pub n_layers: usize,
    /// Attention heads.
    #[config(default = 4)]
    pub n_heads: usize,
    /// Width of the feed-forward layers.
    #[config(default = 256)]
    pub d_ff: usize,
    /// Dropout in the encoder.
    #[config(default = 0.1)]
    pub dropout: f64,
    /// Width of the output embedding (L2-normalised).
    #[config(default = 64)]
    pub d_embedding: usize,
    /// Token order of the input.
    #[config(default = "TokenOrder::Canonical")]
    pub token_order: TokenOrder,
    /// Placement rule.
    #[config(default = "PlacementRule::Cosine")]
    pub placement: PlacementRule,
    /// Width of the per-scene category identity code (0: the paper's tokens); see
    /// [`crate::encoding::InputSpec`].
    #[config(default = 16)]
    pub identity_dim: usize,
    /// Pair relations as attention biases; see [`crate::encoding::InputSpec`].
    #[config(default = true)]
    pub relations: bool,
    /// The Numberbatch word vectors in the tokens; see [`crate::encoding::InputSpec`].
    #[config(default = false)]
    pub word_vectors: bool,
    /// With [`ModelConfig::relations`], also give each pair whether its similarity
    /// passes the schema's threshold (the generator's own rule; a model given these
    /// bits is "rule-informed"); see [`crate::encoding::InputSpec`].
    #[config(default = true)]
    pub threshold_bits: bool,
}

/// A [`ModelConfig`] as checkpoints and run folders store it, older ones included:
/// those also name options that were measured and not kept (layer norm first,
/// per-scene container codes, knowledge features as token features) and say
/// `no_word_vectors` for `word_vectors`; they are read when those options are off.
/// Unknown names are refused.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StoredModelConfig {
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
    /// The paper's model (docs/spec.md §6): 3 post-norm layers, d 312, 2 heads, ff 256,
    /// ReLU, dropout 0.5, head 64, cosine placement; order-free input without the
    /// relations and identity codes consor adds.
    pub fn paper() -> Self {
        ModelConfig::new()
            .with_d_model(312)
            .with_n_heads(2)
            .with_dropout(0.5)
            .with_identity_dim(0)
            .with_relations(false)
            .with_word_vectors(true)
            .with_threshold_bits(false)
    }

    /// consor's shipped model (see the README's results for why): the defaults.
    pub fn consor() -> Self {
        ModelConfig::new()
    }

    /// Reads settings as checkpoints and run folders store them (older names taken,
    /// removed options refused when on, unknown names refused).
    pub fn from_stored(value: serde_json::Value) -> Result<ModelConfig, serde_json::Error> {
        let stored: StoredModelConfig = serde_json::from_value(value)?;
        stored.try_into().map_err(serde::de::Error::custom)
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

/// How the model is trained; the defaults are consor's shipped training.
#[derive(Config, Debug, PartialEq)]
pub struct TrainConfig {
    /// The network.
    #[config(default = "ModelConfig::new()")]
    pub model: ModelConfig,
    /// The objective.
    #[config(default = "LossKind::Prototype")]
    pub loss: LossKind,
    /// Triplet margin (0.75).
    #[config(default = 0.75)]
    pub margin: f64,
    /// Softmax temperature of the prototype loss.
    #[config(default = 0.1)]
    pub temperature: f64,
    /// Adam learning rate (1e-3).
    #[config(default = 1e-3)]
    pub learning_rate: f64,
    /// Scenes per batch (64).
    #[config(default = 64)]
    pub batch_size: usize,
    /// Epochs at most (30).
    #[config(default = 30)]
    pub epochs: usize,
    /// Stop after this many epochs without a better validation success rate.
    #[config(default = 6)]
    pub patience: usize,
    /// Seed of initialisation and batch order.
    #[config(default = 1)]
    pub seed: u64,
    /// Cosine decay of the learning rate to 5 % over the epochs (false: constant).
    #[config(default = true)]
    pub cosine_decay: bool,
    /// Each epoch, redraw which objects of each training example's goal are on the
    /// table (same goal, same number moved) and relabel its containers at random.
    #[config(default = true)]
    pub augment: bool,
    /// The schemas whose examples are trained and validated on (all four unless a
    /// schema is held out, as in leave-one-schema-out).
    #[config(default = "Schema::ALL.to_vec()")]
    pub schemas: Vec<Schema>,
}

/// A [`TrainConfig`] as run folders store it, older ones included (their
/// `input_noise`, Gaussian noise on the word vectors, was measured and not kept; they
/// are read when it is 0). Unknown names are refused.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StoredTrainConfig {
    #[serde(deserialize_with = "stored_model")]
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

/// Deserialises a [`ModelConfig`] through [`StoredModelConfig`] (for
/// `#[serde(deserialize_with)]`).
pub fn stored_model<'de, D: Deserializer<'de>>(d: D) -> Result<ModelConfig, D::Error> {
    let stored = StoredModelConfig::deserialize(d)?;
    stored.try_into().map_err(serde::de::Error::custom)
}

impl TrainConfig {
    /// The settings of a preset: consor's are the defaults, the paper's state what
    /// differs from them.
    pub fn preset(p: Preset) -> Self {
        match p {
            Preset::Consor => TrainConfig::new(),
            Preset::Paper => TrainConfig::new()
                .with_model(ModelConfig::paper())
                .with_loss(LossKind::Triplet)
                .with_patience(30)
                .with_cosine_decay(false)
                .with_augment(false),
        }
    }

    /// Reads settings as run folders store them (older names taken, removed options
    /// refused when on, unknown names refused).
    pub fn from_stored(value: serde_json::Value) -> Result<TrainConfig, serde_json::Error> {
        let stored: StoredTrainConfig = serde_json::from_value(value)?;
        stored.try_into().map_err(serde::de::Error::custom)
    }
}
