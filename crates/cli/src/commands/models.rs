//! Where models come from: a checkpoint file, or the one shipped inside the binary.

use crate::{bad_input, Failure};
use consor_model::open::OpenModel;
use consor_model::Model;
use std::path::Path;

#[cfg(shipped_model)]
const SHIPPED: Option<&[u8]> = Some(include_bytes!("../../../../models/consor.ckpt"));
#[cfg(not(shipped_model))]
const SHIPPED: Option<&[u8]> = None;

/// Loads `path`, or the shipped checkpoint when `None`.
pub fn load_model(path: Option<&Path>) -> Result<Model, Failure> {
    let device = consor_model::cpu_device();
    match path {
        Some(p) => Model::load(p, &device).map_err(bad_input),
        None => {
            let bytes = SHIPPED.ok_or_else(|| {
                bad_input(anyhow::anyhow!(
                    "this build has no shipped checkpoint (models/consor.ckpt); pass --model PATH"
                ))
            })?;
            Model::from_bytes(bytes, "shipped checkpoint", &device)
                .map_err(|e| Failure::Other(e.into()))
        }
    }
}

/// How to name the model in output.
pub fn model_name(path: Option<&Path>) -> String {
    path.map_or_else(
        || "shipped checkpoint".to_string(),
        |p| p.display().to_string(),
    )
}

#[cfg(shipped_open_model)]
const SHIPPED_OPEN: Option<&[u8]> = Some(include_bytes!("../../../../models/consor-open.ckpt"));
#[cfg(not(shipped_open_model))]
const SHIPPED_OPEN: Option<&[u8]> = None;

/// Loads an open-vocabulary checkpoint at `path`, or the shipped one when `None`.
pub fn load_open_model(path: Option<&Path>) -> Result<OpenModel, Failure> {
    let device = consor_model::cpu_device();
    match path {
        Some(p) => OpenModel::load(p, &device).map_err(bad_input),
        None => {
            let bytes = SHIPPED_OPEN.ok_or_else(|| {
                bad_input(anyhow::anyhow!(
                    "this build has no shipped open-vocabulary checkpoint \
                     (models/consor-open.ckpt); pass --model PATH or train one with \
                     `consor train-open`"
                ))
            })?;
            OpenModel::from_bytes(bytes, "shipped open-vocabulary checkpoint", &device)
                .map_err(|e| Failure::Other(e.into()))
        }
    }
}
