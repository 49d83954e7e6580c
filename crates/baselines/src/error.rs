use std::path::PathBuf;
use thiserror::Error;

/// What can go wrong in a baseline.
#[derive(Debug, Error)]
pub enum BaselineError {
    /// The method cannot handle a category (Abdo-CF knows only its training categories).
    #[error("{method} has no ratings for {name}: it knows only the {known} categories of its training set (it is not run on unseen objects)")]
    UnknownCategory {
        /// The method.
        method: &'static str,
        /// The category.
        name: String,
        /// How many categories it knows.
        known: usize,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A file is not what it should be.
    #[error("{}:{line}:{column}: {message}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A file parses but does not hold a valid model or log.
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Writing a file failed.
    #[error(transparent)]
    Dataset(#[from] consor_dataset::DatasetError),
    /// The LLM endpoint could not be used at all.
    #[error("LLM endpoint: {0}")]
    Endpoint(String),
    /// Nothing to learn from.
    #[error("{0}")]
    Data(String),
}

impl BaselineError {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        BaselineError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn json(path: &std::path::Path, e: &serde_json::Error) -> Self {
        BaselineError::Json {
            path: path.to_path_buf(),
            line: e.line(),
            column: e.column().max(1),
            message: e.to_string(),
        }
    }
}
