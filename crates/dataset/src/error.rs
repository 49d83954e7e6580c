use consor_scene::schema::SchemaError;
use std::path::PathBuf;
use thiserror::Error;

/// What can go wrong when generating, reading or writing a dataset.
#[derive(Debug, Error)]
pub enum DatasetError {
    /// Every distinct category set has been drawn before the quotas were met.
    #[error(
        "the {pool} objects are exhausted: all {sets} distinct category sets were drawn, \
         giving {aliased} aliased and {unaliased} unaliased object sets of the {needed} \
         needed of each; ask for fewer goal scenes"
    )]
    Exhausted {
        /// `seen` or `unseen`.
        pool: &'static str,
        /// Number of distinct category sets that exist.
        sets: u64,
        /// Aliased object sets collected.
        aliased: usize,
        /// Unaliased object sets collected.
        unaliased: usize,
        /// Object sets needed of each class.
        needed: usize,
    },
    /// A category never appears in the split that must cover it.
    #[error("category {category} never appears in the {split} split; try another seed or more goal scenes")]
    Coverage {
        /// The category.
        category: String,
        /// The split.
        split: &'static str,
    },
    /// A configuration that cannot work.
    #[error("invalid dataset configuration: {0}")]
    Config(String),
    /// A schema could not be applied.
    #[error(transparent)]
    Schema(#[from] SchemaError),
    /// A dataset file is not UTF-8 text (see [`consor_scene::decode_text`]).
    #[error(transparent)]
    Text(consor_scene::SceneError),
    /// A dataset file is malformed.
    #[error("{path}:{line}:{column}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// Reading or writing failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

impl DatasetError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DatasetError::Io {
            path: path.into(),
            source,
        }
    }
}
