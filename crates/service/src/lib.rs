//! What consor answers people and programs, whichever interface asks: the CLI
//! (`consor arrange`, `consor knowledge`, `consor schemas`) and the server
//! (`consor serve`) parse their input, call this crate and print or send its typed
//! answers.
//!
//! - [`methods`]: every placement method by its one name (`consor-evidence`, the
//!   default, `consor-open`, `consor-benchmark`, `nearest`, `context`, `affinity`, or a
//!   network's checkpoint file), loaded in one place;
//! - [`placer`]: a scene arranged by the method chosen, each placement
//!   with its probability, its runner-up, the placed objects behind it and its
//!   principle, each receptacle's rule, and questions for the placements under a
//!   probability a caller names;
//! - the networks (`consor-open`, `consor-benchmark`, on burn) only with the
//!   `networks` feature, the default; without it a build places with
//!   `consor-evidence` alone and compiles in half the time;
//! - [`explain`]: how the `because`, `principle` and question of a placement are made;
//! - [`homes`]: homes that remember: a scene arranged with its home's memory, the
//!   home shown, corrected and made to forget;
//! - [`answers`]: what consor knows about names, and schema goals of known objects.

pub mod answers;
#[cfg(feature = "baselines")]
mod baselines;
pub mod explain;
pub mod homes;
pub mod methods;
#[cfg(feature = "networks")]
mod networks;
pub mod placer;

pub use methods::ModelChoice;
pub use placer::{
    Arrangement, ContainerKey, Limits, Placement, Placer, Question, RunnerUp, SceneJson,
};

use thiserror::Error;

/// Why a request could not be answered.
#[derive(Debug, Error)]
pub enum ServiceError {
    /// The request is well-formed but consor cannot take it (too many objects, a
    /// probability outside 0..1, unknown names for the benchmark model, …): the caller's
    /// fault, HTTP 422 and exit 2.
    #[error("{0}")]
    Unprocessable(String),
    /// The input passes a limit (objects or receptacles of a scene, names of one
    /// request): the caller's fault, HTTP 422 and exit 2.
    #[error("{0}")]
    Limit(String),
    /// The scene cannot be placed as given (nothing on the table; not a scene the
    /// chosen model takes): the caller's fault, HTTP 422 and exit 2.
    #[error("{0}")]
    Scene(String),
    /// A model file named by the caller cannot be read (exit 2).
    #[cfg(feature = "networks")]
    #[error(transparent)]
    BadModel(consor_model::ModelError),
    /// The model failed on an input it accepted.
    #[cfg(feature = "networks")]
    #[error(transparent)]
    Model(#[from] consor_model::ModelError),
    /// Knowledge of names failed (embedding model, shipped data).
    #[error(transparent)]
    Knowledge(#[from] consor_knowledge::KnowledgeError),
    /// The evidence placement failed (its shipped weights, naming).
    #[error(transparent)]
    Evidence(#[from] consor_evidence::EvidenceError),
    /// A home's store refused or failed: whose fault it is ([`consor_home::Fault`])
    /// decides the answer (a name it does not accept: HTTP 422, exit 2; its PostgreSQL
    /// server down or restarting: HTTP 503 with `Retry-After`, exit 2, nothing of the
    /// request written; the store failing: HTTP 500, exit 1).
    #[error("{}", home_message(.0))]
    Home(#[from] consor_home::HomeError),
}

/// A store error in words: the store's own failures say that it is the store.
fn home_message(e: &consor_home::HomeError) -> String {
    match e.fault() {
        consor_home::Fault::Store => format!("the home store: {e}"),
        _ => e.to_string(),
    }
}

#[cfg(feature = "networks")]
impl From<consor_model::shipped::CheckpointError> for ServiceError {
    fn from(e: consor_model::shipped::CheckpointError) -> ServiceError {
        use consor_model::shipped::CheckpointError;
        match e {
            CheckpointError::File(e) => ServiceError::BadModel(e),
            CheckpointError::NotShipped(why) => ServiceError::Unprocessable(why),
            CheckpointError::Shipped(e) => ServiceError::Model(e),
        }
    }
}

impl From<consor_scene::names::NameError> for ServiceError {
    /// A name that is no object's or receptacle's name: the caller's, 422 and exit 2.
    fn from(e: consor_scene::names::NameError) -> ServiceError {
        ServiceError::Unprocessable(e.to_string())
    }
}

impl ServiceError {
    /// Whether the caller's input caused it (HTTP 4xx, exit 2) rather than consor.
    pub fn is_input(&self) -> bool {
        match self {
            ServiceError::Unprocessable(_) | ServiceError::Limit(_) | ServiceError::Scene(_) => {
                true
            }
            #[cfg(feature = "networks")]
            ServiceError::BadModel(_) => true,
            ServiceError::Home(e) => e.fault() == consor_home::Fault::Input,
            _ => false,
        }
    }

    /// Whether a home's store cannot be reached for now (HTTP 503 with `Retry-After`;
    /// exit 2): nothing of the request was written, and it may be asked again.
    pub fn is_unavailable(&self) -> bool {
        matches!(self, ServiceError::Home(e) if e.fault() == consor_home::Fault::Unavailable)
    }
}

// The server shares one placer among its worker threads.
const _: fn() = || {
    fn shared<T: Send + Sync>() {}
    shared::<Placer>();
};
