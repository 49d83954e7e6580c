//! Where models come from: a checkpoint file, or the one shipped inside the binary
//! (`consor_service::placer` holds the shipped bytes).

use crate::Failure;
#[cfg(feature = "networks")]
use consor_model::Model;
#[cfg(feature = "networks")]
use std::path::Path;

/// A service error as a CLI failure: the caller's fault, and a home store's server
/// that cannot be reached, exit 2.
pub fn service_failure(e: consor_service::ServiceError) -> Failure {
    if e.is_input() || e.is_unavailable() {
        Failure::Input(e.into())
    } else {
        Failure::Other(e.into())
    }
}

/// Loads `path`, or the shipped checkpoint when `None`.
#[cfg(feature = "networks")]
pub fn load_model(path: Option<&Path>) -> Result<Model, Failure> {
    consor_model::shipped::load_benchmark_model(path).map_err(|e| service_failure(e.into()))
}

/// How to name the model in output.
#[cfg(feature = "networks")]
pub fn model_name(path: Option<&Path>) -> String {
    path.map_or_else(
        || "shipped checkpoint".to_string(),
        |p| p.display().to_string(),
    )
}
