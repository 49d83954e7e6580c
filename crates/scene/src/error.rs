use thiserror::Error;

/// Why a scene is not valid, or could not be read.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SceneError {
    /// The scene has no container besides the table.
    #[error("scene has no containers (besides the table)")]
    NoContainers,
    /// The scene holds no object at all.
    #[error("scene is empty: it holds no objects")]
    Empty,
    /// The object list and the contents of the containers differ.
    #[error("the scene's objects list has {listed} × {} but the containers and table hold {placed}", consor_knowledge::user_message(.object))]
    ObjectsMismatch {
        /// The first category whose counts differ.
        object: String,
        /// How often the objects list names it.
        listed: usize,
        /// How often the containers and the table hold it.
        placed: usize,
    },
    /// A placement names a container the scene does not have.
    #[error("container {container} does not exist: the scene has containers 1..{containers}")]
    NoSuchContainer {
        /// The container asked for.
        container: usize,
        /// Number of containers.
        containers: usize,
    },
    /// The number of placements does not match the objects on the table.
    #[error("{given} placements given for {table} objects on the table")]
    PlacementCount {
        /// Objects on the table.
        table: usize,
        /// Placements given.
        given: usize,
    },
    /// A name or receptacle that a scene may not hold (empty, too long, control characters,
    /// a duplicate receptacle, a receptacle named "table").
    #[error("{0}")]
    Invalid(String),
    /// Malformed JSON, or JSON that does not describe a valid scene.
    #[error("{source_name}:{line}:{column}: {message}")]
    Json {
        /// File name or `<stdin>`.
        source_name: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// The scene passed one of the [`crate::named::ReadLimits`] it was read under,
    /// refused where it passed it.
    #[error("{source_name}:{line}:{column}: {message}")]
    Limit {
        /// File name or `<stdin>`.
        source_name: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Which limit, and by how much.
        message: String,
    },
}

impl SceneError {
    /// Where in the text the fault is, `(line, column)`, when it was read from text.
    pub fn position(&self) -> Option<(usize, usize)> {
        match self {
            SceneError::Json { line, column, .. } | SceneError::Limit { line, column, .. } => {
                Some((*line, *column))
            }
            _ => None,
        }
    }

    /// What is wrong, without the source and position.
    pub fn message(&self) -> String {
        match self {
            SceneError::Json { message, .. } | SceneError::Limit { message, .. } => message.clone(),
            e => e.to_string(),
        }
    }

    /// Wraps a serde_json error with the name of what was read.
    pub fn from_json(source_name: &str, e: &serde_json::Error) -> SceneError {
        SceneError::Json {
            source_name: source_name.to_string(),
            line: e.line(),
            // serde_json counts 0 before a line's first character; positions are 1-based.
            column: e.column().max(1),
            message: json_message(e),
        }
    }
}

/// consor's one rule for null, as messages state it (see [`crate::map::optional`]).
pub const NULL_RULE: &str = "null is not a value here: give one, or leave an optional key out";

/// serde_json's message without its " at line L column C" suffix, the input it quotes
/// escaped and bounded ([`consor_knowledge::user_message`]), and the null rule stated
/// when a null was refused.
pub fn json_message(e: &serde_json::Error) -> String {
    let s = e.to_string();
    let message = match s.rfind(" at line ") {
        Some(i) if e.line() > 0 => &s[..i],
        _ => &s,
    };
    // serde quotes keys and values as they came: escaped and bounded here.
    let message = consor_knowledge::user_message(message);
    if message.starts_with("invalid type: null") {
        format!("{message} ({NULL_RULE})")
    } else {
        message
    }
}
