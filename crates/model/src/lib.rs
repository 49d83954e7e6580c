//! The learned part of consor: the ConSOR Transformer on burn.
//!
//! A partially arranged scene becomes tokens ([`encoding`]), the network
//! ([`network::ConsorNet`]) maps them to unit embeddings, and each table object goes to
//! the container whose centroid is most similar ([`placement`]).

pub mod batch;
pub mod bench;
pub mod config;
pub mod encoding;
pub mod loss;
pub mod model;
pub mod network;
pub mod open;
pub mod placement;
mod run;
pub mod shipped;
pub mod train;

mod error;

pub use error::{ConfigError, ModelError};
pub use model::{Arrangement, Model, ModelMethod, PlacedObject, MAX_ROUNDS};
pub use run::RunSummary;

/// Where tensors live (the CPU, [`cpu_device`]); re-exported so callers need not
/// depend on burn.
pub use burn::tensor::Device;

/// The CPU device consor runs on: burn's NdArray backend, measured faster than Flex on
/// this model; deprecated upstream, so the choice lives here alone.
#[allow(deprecated)]
pub fn cpu_device() -> Device {
    burn::tensor::Device::ndarray()
}
