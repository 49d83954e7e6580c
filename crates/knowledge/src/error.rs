use thiserror::Error;

/// What can go wrong when loading knowledge or resolving an object name.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum KnowledgeError {
    /// The knowledge file is not valid JSON of the expected shape.
    #[error("knowledge file, line {line}, column {column}: {message}")]
    Json {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What serde_json reported.
        message: String,
    },
    /// The file was written for another version of this crate.
    #[error("knowledge file has format version {found}, this consor reads version {expected}")]
    FormatVersion {
        /// Version in the file.
        found: u32,
        /// Version this crate reads.
        expected: u32,
    },
    /// The file parsed but its content is inconsistent.
    #[error("knowledge file: {what}: {problem}")]
    Invalid {
        /// The object or section concerned.
        what: String,
        /// What is wrong with it.
        problem: String,
    },
    /// The embedding model could not be loaded or run.
    #[error("{0}")]
    Embedding(String),
    /// A name that matches no known object category.
    #[error("unknown object {}{}", crate::user_text(.name, '\''), did_you_mean(.suggestions))]
    UnknownObject {
        /// The name as given.
        name: String,
        /// The closest known names, best first.
        suggestions: Vec<String>,
    },
}

fn did_you_mean(suggestions: &[String]) -> String {
    if suggestions.is_empty() {
        String::new()
    } else {
        format!("; did you mean {}?", suggestions.join(", "))
    }
}

impl KnowledgeError {
    pub(crate) fn invalid(what: impl Into<String>, problem: impl Into<String>) -> Self {
        KnowledgeError::Invalid {
            what: what.into(),
            problem: problem.into(),
        }
    }
}
