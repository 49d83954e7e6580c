use std::path::PathBuf;
use thiserror::Error;

/// What can go wrong in the home store.
#[derive(Debug, Error)]
pub enum HomeError {
    /// A name, probability or home name that the store does not accept; nothing was
    /// written.
    #[error("{0}")]
    Invalid(String),
    /// The store was written by a newer consor; it is left as it is.
    #[error(
        "the home store has schema version {found}, newer than this build reads \
         (up to {supported}); it was left as it is"
    )]
    NewerSchema {
        /// The store's `PRAGMA user_version`.
        found: i64,
        /// The newest version this build knows.
        supported: i64,
    },
    /// The store's file could not be opened, set up or migrated.
    #[error("{}: {source}", path.display())]
    Open {
        /// The store's file.
        path: PathBuf,
        /// The cause.
        source: rusqlite::Error,
    },
    /// The folder for the store's file could not be made.
    #[error("{}: {source}", path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A read or write of an open store failed.
    #[error("home store: {0}")]
    Sqlite(#[from] rusqlite::Error),
    /// A `--store` value that names no store this build opens (an unknown scheme, a
    /// malformed PostgreSQL URL); nothing was made.
    #[error("{0}")]
    Location(String),
    /// The PostgreSQL server cannot be reached, or went away mid-request: nothing was
    /// written by the request at hand; try again later. `store` never shows a password.
    #[error("the home store {store} is unavailable: {reason}")]
    Unavailable {
        /// The store's URL, its password left out.
        store: String,
        /// What failed.
        reason: String,
    },
    /// A statement of the PostgreSQL store failed.
    #[error("the home store {store}: {reason}")]
    Postgres {
        /// The store's URL, its password left out.
        store: String,
        /// What failed.
        reason: String,
    },
    /// A line of a `consor home export` file that cannot be imported; nothing of its
    /// home was written.
    #[error("line {line} of the homes file: {reason}")]
    Import {
        /// The line, from 1.
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// The homes file (of `consor home export` / `import`) could not be read or written.
    #[error("the homes file: {0}")]
    Io(#[from] std::io::Error),
    /// Neither `CONSOR_DATA`, `XDG_DATA_HOME` nor `HOME` names a folder.
    #[error("no folder for the home store: set CONSOR_DATA (or XDG_DATA_HOME or HOME)")]
    NoDataFolder,
}

/// Whose fault a store error is. Every interface answers from it, each in one place:
/// the HTTP status (`consor-server`), the exit code (`consor` CLI) and the Python
/// exception, all through `consor_service::ServiceError`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// The caller's input: a name the store does not accept, a line of a homes file, a
    /// `--store` value that names no store (HTTP 422, exit 2).
    Input,
    /// The store's server cannot be reached for now; nothing was written (HTTP 503 with
    /// `Retry-After`, exit 2).
    Unavailable,
    /// The store itself failed (HTTP 500, exit 1).
    Store,
}

impl HomeError {
    /// Whose fault it is.
    pub fn fault(&self) -> Fault {
        match self {
            HomeError::Invalid(_) | HomeError::Import { .. } | HomeError::Location(_) => {
                Fault::Input
            }
            HomeError::Unavailable { .. } => Fault::Unavailable,
            HomeError::NewerSchema { .. }
            | HomeError::Open { .. }
            | HomeError::Folder { .. }
            | HomeError::Sqlite(_)
            | HomeError::Postgres { .. }
            | HomeError::Io(_)
            | HomeError::NoDataFolder => Fault::Store,
        }
    }
}

impl From<consor_scene::names::NameError> for HomeError {
    /// A name that is no object's or receptacle's name: [`HomeError::Invalid`].
    fn from(e: consor_scene::names::NameError) -> HomeError {
        HomeError::Invalid(e.to_string())
    }
}
