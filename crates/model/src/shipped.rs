//! The checkpoints compiled into the binary, and loading a model from them or from a
//! file: the ConSOR-benchmark model (`models/consor.ckpt`) and the open model once per
//! embedding (on all-MiniLM-L6-v2, `consor-open.ckpt`; on all-mpnet-base-v2,
//! `consor-open-mpnet.ckpt`). build.rs sets the cfg when the repository has them.

use crate::open::OpenModel;
use crate::{Device, Model, ModelError};
use consor_knowledge::open::EmbeddingModel;
use std::path::Path;
use thiserror::Error;

/// Why a model could not be loaded.
#[derive(Debug, Error)]
pub enum CheckpointError {
    /// The file the caller named cannot be used, or is a model for another embedding:
    /// the caller's fault.
    #[error(transparent)]
    File(ModelError),
    /// This build ships no such checkpoint (what to do instead, in words).
    #[error("{0}")]
    NotShipped(String),
    /// The shipped checkpoint failed to load: a defect of the build.
    #[error(transparent)]
    Shipped(ModelError),
}

#[cfg(shipped_model)]
const BENCHMARK: Option<&[u8]> = Some(include_bytes!("../../../models/consor.ckpt"));
#[cfg(not(shipped_model))]
const BENCHMARK: Option<&[u8]> = None;

#[cfg(shipped_open_model)]
const OPEN: Option<&[u8]> = Some(include_bytes!("../../../models/consor-open.ckpt"));
#[cfg(not(shipped_open_model))]
const OPEN: Option<&[u8]> = None;

#[cfg(shipped_open_mpnet_model)]
const OPEN_MPNET: Option<&[u8]> = Some(include_bytes!("../../../models/consor-open-mpnet.ckpt"));
#[cfg(not(shipped_open_mpnet_model))]
const OPEN_MPNET: Option<&[u8]> = None;

/// Loads a ConSOR-benchmark checkpoint at `path`, or the shipped one when `None`.
pub fn load_benchmark_model(path: Option<&Path>) -> Result<Model, CheckpointError> {
    load_or_shipped(
        path,
        BENCHMARK,
        "shipped checkpoint",
        "this build has no shipped checkpoint (models/consor.ckpt); pass a checkpoint \
         file as the model",
        Model::load,
        Model::from_bytes,
    )
}

/// Loads an open-vocabulary checkpoint at `path`, or when `None` the shipped one
/// trained on `embedding`; either way refused unless it reads that embedding.
pub fn load_open_model(
    path: Option<&Path>,
    embedding: EmbeddingModel,
) -> Result<OpenModel, CheckpointError> {
    let (shipped, file) = match embedding {
        EmbeddingModel::MiniLm => (OPEN, "models/consor-open.ckpt"),
        EmbeddingModel::MpNet => (OPEN_MPNET, "models/consor-open-mpnet.ckpt"),
    };
    let model = load_or_shipped(
        path,
        shipped,
        "shipped open-vocabulary checkpoint",
        &format!(
            "this build has no shipped open-vocabulary checkpoint for {embedding} ({file}); \
             pass a checkpoint file as the model or train one with `consor train-open`"
        ),
        OpenModel::load,
        OpenModel::from_bytes,
    )?;
    // A checkpoint of the other embedding is the caller's choice of model: refused as input.
    model
        .check_embedding(embedding)
        .map_err(CheckpointError::File)?;
    Ok(model)
}

/// A checkpoint file (a bad one is the caller's fault) or the shipped bytes (`name`
/// in errors; `missing` when this build has none).
fn load_or_shipped<M>(
    path: Option<&Path>,
    shipped: Option<&'static [u8]>,
    name: &str,
    missing: &str,
    load: fn(&Path, &Device) -> Result<M, ModelError>,
    from_bytes: fn(&[u8], &str, &Device) -> Result<M, ModelError>,
) -> Result<M, CheckpointError> {
    let device = crate::cpu_device();
    match path {
        Some(p) => load(p, &device).map_err(CheckpointError::File),
        None => {
            let bytes = shipped.ok_or_else(|| CheckpointError::NotShipped(missing.into()))?;
            from_bytes(bytes, name, &device).map_err(CheckpointError::Shipped)
        }
    }
}
