//! A training run's folder, shared by both trainers: its files, where it stands, the
//! optimizer state of a resumed run, and what each finished epoch writes.

use crate::model::write_atomic;
use crate::ModelError;
use burn::optim::{AdamConfig, ModuleOptimizer, OptimizerRecord};
use burn::tensor::Bytes;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A reading or writing error of `path`.
pub(crate) fn io(path: &Path) -> impl Fn(std::io::Error) -> ModelError + '_ {
    move |source| ModelError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Reads a run folder's JSON file (`config.json`, `state.json`).
pub(crate) fn read_run_file<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, ModelError> {
    serde_json::from_slice(&std::fs::read(path).map_err(io(path))?).map_err(|source| {
        ModelError::RunFile {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// The files of a run folder.
pub(crate) struct RunFiles {
    /// `config.json`: the settings.
    pub config: PathBuf,
    /// `state.json`: a [`RunState`].
    pub state: PathBuf,
    /// `last.ckpt`: the last finished epoch's model.
    pub last: PathBuf,
    /// `best.ckpt`: the best model so far.
    pub best: PathBuf,
    /// `optimizer.bpk`: Adam's state after the last finished epoch.
    optimizer: PathBuf,
    /// `log.csv`: one row per epoch.
    log: PathBuf,
}

/// `state.json`: where a run stands, with one record `R` per finished epoch.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct RunState<R> {
    pub epochs_done: usize,
    pub best_val: f64,
    pub best_epoch: usize,
    pub stale_epochs: usize,
    pub log: Vec<R>,
}

impl<R> RunState<R> {
    /// A run that has not finished an epoch.
    pub fn new() -> Self {
        RunState {
            epochs_done: 0,
            best_val: -1.0,
            best_epoch: 0,
            stale_epochs: 0,
            log: Vec::new(),
        }
    }
}

impl RunFiles {
    /// The files of the run in `dir`.
    pub fn new(dir: &Path) -> Self {
        RunFiles {
            config: dir.join("config.json"),
            state: dir.join("state.json"),
            last: dir.join("last.ckpt"),
            best: dir.join("best.ckpt"),
            optimizer: dir.join("optimizer.bpk"),
            log: dir.join("log.csv"),
        }
    }

    /// Adam with the state the run saved.
    pub fn optimizer(&self) -> Result<ModuleOptimizer, ModelError> {
        let bytes = std::fs::read(&self.optimizer).map_err(io(&self.optimizer))?;
        let record = OptimizerRecord::from_bytes(Bytes::from_bytes_vec(bytes)).map_err(|e| {
            ModelError::Corrupt {
                path: self.optimizer.display().to_string(),
                reason: e.to_string(),
            }
        })?;
        Ok(AdamConfig::new().init().load_record(record))
    }

    /// Writes everything of a finished epoch before it is reported, each file
    /// atomically: the best checkpoint when `val` beats the best so far (`save` writes
    /// the model to a path), the last checkpoint, the optimizer, `log.csv` (from
    /// `log_csv`) and `state.json`.
    #[allow(clippy::too_many_arguments)]
    pub fn finish_epoch<R: Serialize>(
        &self,
        state: &mut RunState<R>,
        epoch: usize,
        val: f64,
        record: R,
        save: impl Fn(&Path) -> Result<(), ModelError>,
        optim: &ModuleOptimizer,
        log_csv: impl Fn(&[R]) -> String,
    ) -> Result<(), ModelError> {
        if val > state.best_val {
            state.best_val = val;
            state.best_epoch = epoch;
            state.stale_epochs = 0;
            save(&self.best)?;
        } else {
            state.stale_epochs += 1;
        }
        save(&self.last)?;
        let optim_bytes = optim
            .to_record()
            .into_bytes()
            .map_err(|e| ModelError::Weights(e.into()))?;
        write_atomic(&self.optimizer, &optim_bytes)?;
        state.epochs_done = epoch;
        state.log.push(record);
        write_atomic(&self.log, log_csv(&state.log).as_bytes())?;
        write_atomic(
            &self.state,
            &serde_json::to_vec_pretty(&state).expect("state serialises"),
        )
    }
}
