use thiserror::Error;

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
    /// The configuration cannot work.
    #[error("invalid model configuration: {0}")]
    Config(String),
    /// The published token order was asked for without a goal to read it from.
    #[error("the published token order is derived from the goal (it leaks the answer): it exists only to reproduce that flaw on a dataset, not to arrange scenes")]
    PublishedOrderNeedsGoal,
    /// The data cannot be used for this.
    #[error("{0}")]
    Data(String),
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
