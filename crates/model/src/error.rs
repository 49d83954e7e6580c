use std::path::PathBuf;
use thiserror::Error;

/// Settings that cannot work together.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConfigError {
    /// The attention heads do not divide the width.
    #[error("d_model {d_model} must be a positive multiple of n_heads {n_heads}")]
    HeadsDoNotDivide {
        /// The width.
        d_model: usize,
        /// The heads.
        n_heads: usize,
    },
    /// A size or count is zero.
    #[error("{0} must be positive")]
    NotPositive(&'static str),
    /// Dropout outside `[0, 1)`.
    #[error("dropout {0} must be in [0, 1)")]
    Dropout(f64),
    /// The checkpoint was made for other knowledge.
    #[error("the model reads tokens of width {model}, the knowledge gives {knowledge}")]
    TokenWidth {
        /// Width the network reads.
        model: usize,
        /// Width this knowledge gives.
        knowledge: usize,
    },
    /// A run folder resumed with other settings.
    #[error("{} was made with other settings; resume it with the same flags (only {may_change} may change), or train into a new folder", run.display())]
    ResumeWithOtherSettings {
        /// The run folder.
        run: PathBuf,
        /// The flags a resumed run may change.
        may_change: &'static str,
    },
    /// A fresh run asked for in a folder that holds one.
    #[error("{} already holds a run; pass --resume to continue it, or choose another --out", run.display())]
    RunExists {
        /// The run folder.
        run: PathBuf,
    },
    /// A stored configuration uses an option that was measured and not kept.
    #[error("the configuration sets {0}, an option this consor no longer has (measured and not kept); retrain without it")]
    RemovedOption(&'static str),
    /// An ensemble of no model.
    #[error("an ensemble needs at least one member")]
    EmptyEnsemble,
    /// Ensemble members of different sizes.
    #[error("ensemble members must have the same sizes")]
    EnsembleSizes,
}

/// What can go wrong with a model: its checkpoint, its input or its training.
#[derive(Debug, Error)]
pub enum ModelError {
    /// The file is not a consor checkpoint.
    #[error("{path}: not a consor checkpoint (bad magic bytes); train one with `consor train`")]
    NotACheckpoint {
        /// The file.
        path: String,
    },
    /// The checkpoint was written by an incompatible consor.
    #[error("{path}: checkpoint format version {found}, this consor reads version {expected}; retrain or use the consor that wrote it")]
    FormatVersion {
        /// The file.
        path: String,
        /// Version in the file.
        found: u32,
        /// Version read here.
        expected: u32,
    },
    /// The checkpoint is truncated or damaged.
    #[error("{path}: corrupt checkpoint: {reason}")]
    Corrupt {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// An open model meets names embedded by another embedding than it was trained on.
    #[error("the open-vocabulary model reads {model_dim}-dimensional name embeddings ({trained_on}), but names are embedded here with {embedding} ({dim}); use the checkpoint trained on {embedding}, or choose the embedding it was trained on")]
    EmbeddingMismatch {
        /// The width the network reads.
        model_dim: usize,
        /// The embedding of that width, in words.
        trained_on: String,
        /// The embedding in use.
        embedding: String,
        /// Its width.
        dim: usize,
    },
    /// The configuration cannot work.
    #[error("invalid model configuration: {0}")]
    Config(#[from] ConfigError),
    /// The published token order was asked for without a goal to read it from.
    #[error("the published token order is derived from the goal (it leaks the answer): it exists only to reproduce that flaw on a dataset, not to arrange scenes")]
    PublishedOrderNeedsGoal,
    /// None of the examples is of a schema being trained.
    #[error("training needs non-empty train and val sets (schemas {schemas})")]
    NoExamples {
        /// The schemas trained, comma-separated.
        schemas: String,
    },
    /// A run folder's JSON file cannot be read.
    #[error("{}: {source}", path.display())]
    RunFile {
        /// The file.
        path: PathBuf,
        /// Why.
        source: serde_json::Error,
    },
    /// Weights or optimizer state could not be written out.
    #[error("cannot serialise the weights: {0}")]
    Weights(Box<dyn std::error::Error + Send + Sync>),
    /// A dataset could not be made or written.
    #[error(transparent)]
    Dataset(#[from] consor_dataset::DatasetError),
    /// A scene cannot be used.
    #[error(transparent)]
    Scene(#[from] consor_scene::SceneError),
    /// The knowledge of names failed.
    #[error(transparent)]
    Knowledge(#[from] consor_knowledge::KnowledgeError),
    /// A model could not be evaluated.
    #[error(transparent)]
    Evaluation(#[from] consor_eval::EvalError),
    /// Reading or writing failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
}

impl ModelError {
    /// A file or byte string named `name` that is not what it should be.
    pub(crate) fn corrupt(name: &str, reason: &str) -> ModelError {
        ModelError::Corrupt {
            path: name.to_string(),
            reason: reason.to_string(),
        }
    }
}
