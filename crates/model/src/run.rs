//! A training run's folder, shared by both trainers: its files, where it stands, the
//! optimizer state of a resumed run, and what each finished epoch writes.

use crate::model::write_atomic;
use crate::{ConfigError, ModelError};
use burn::optim::{AdamConfig, ModuleOptimizer, OptimizerRecord};
use burn::tensor::Bytes;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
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

/// One epoch's row of a run's log.
pub(crate) trait EpochLog: Serialize {
    /// The columns of `log.csv`.
    const CSV_HEADER: &'static str;
    /// The row of `log.csv`.
    fn csv_row(&self) -> String;
}

/// The seeded generators of one epoch, the same for both trainers: the batch order's
/// and the redrawn scenes' (augmentation); also seeds `device`'s generator.
pub(crate) fn epoch_generators(
    seed: u64,
    epoch: usize,
    device: &crate::Device,
) -> (ChaCha8Rng, ChaCha8Rng) {
    let mut order = ChaCha8Rng::seed_from_u64(seed);
    order.set_stream(epoch as u64);
    device.seed(seed.wrapping_mul(1000).wrapping_add(epoch as u64));
    let mut redraw = ChaCha8Rng::seed_from_u64(seed ^ 0xA06);
    redraw.set_stream(epoch as u64);
    (order, redraw)
}

/// The mean training loss of an epoch so far, each batch weighted by its scenes.
#[derive(Debug, Default, Clone, Copy)]
pub(crate) struct RunningLoss {
    sum: f64,
    /// Scenes trained on so far.
    pub scenes: usize,
}

impl RunningLoss {
    /// Adds a batch of `scenes` scenes and mean loss `loss`.
    pub fn add(&mut self, loss: f64, scenes: usize) {
        self.sum += loss * scenes as f64;
        self.scenes += scenes;
    }

    /// The mean so far (0 before any batch).
    pub fn mean(&self) -> f64 {
        self.sum / self.scenes.max(1) as f64
    }
}

/// How a training run ended.
#[derive(Debug, Clone)]
pub struct RunSummary<R> {
    /// Every epoch of the run (earlier sessions included).
    pub log: Vec<R>,
    /// Best validation score and its epoch.
    pub best: (f64, usize),
    /// Where the best checkpoint is.
    pub best_checkpoint: PathBuf,
    /// True when early stopping ended the run.
    pub stopped_early: bool,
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
    /// The next epoch of a run of at most `epochs`, unless they are done or the last
    /// `patience` epochs brought no better validation score.
    pub fn next_epoch(&self, epochs: usize, patience: usize) -> Option<usize> {
        (self.epochs_done < epochs && self.stale_epochs < patience).then_some(self.epochs_done + 1)
    }

    /// Whether early stopping ended the run before its last epoch.
    pub fn stopped_early(&self, epochs: usize, patience: usize) -> bool {
        self.epochs_done < epochs && self.stale_epochs >= patience
    }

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

/// How a run resumes: the state it saved and Adam's state; `None`: a fresh run.
pub(crate) type Resumed<R> = Option<(RunState<R>, ModuleOptimizer)>;

impl RunFiles {
    /// Opens the run in `dir` and writes `config` to `config.json`. With `resume` and a
    /// saved state, the saved settings must be `config` but for what `may_change`
    /// names (`unchanged` reads the stored settings and compares them), and the run's
    /// state and optimizer are returned; otherwise an existing run is refused and
    /// `None` returned (a fresh run).
    pub fn open<C: Serialize, R: serde::de::DeserializeOwned>(
        &self,
        dir: &Path,
        resume: bool,
        config: &C,
        unchanged: impl FnOnce(serde_json::Value) -> Result<bool, serde_json::Error>,
        may_change: &'static str,
    ) -> Result<Resumed<R>, ModelError> {
        let resumed = if resume && self.state.exists() {
            let same =
                unchanged(read_run_file(&self.config)?).map_err(|source| ModelError::RunFile {
                    path: self.config.clone(),
                    source,
                })?;
            if !same {
                return Err(ConfigError::ResumeWithOtherSettings {
                    run: dir.to_path_buf(),
                    may_change,
                }
                .into());
            }
            Some((read_run_file(&self.state)?, self.optimizer()?))
        } else if self.state.exists() {
            return Err(ConfigError::RunExists {
                run: dir.to_path_buf(),
            }
            .into());
        } else {
            None
        };
        let json = serde_json::to_vec_pretty(config).expect("settings serialise");
        write_atomic(&self.config, &json)?;
        Ok(resumed)
    }

    /// The summary of a run of at most `epochs` epochs with `patience` that stands at
    /// `state`.
    pub fn summary<R>(self, state: RunState<R>, epochs: usize, patience: usize) -> RunSummary<R> {
        let stopped_early = state.stopped_early(epochs, patience);
        RunSummary {
            log: state.log,
            best: (state.best_val, state.best_epoch),
            best_checkpoint: self.best,
            stopped_early,
        }
    }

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
    /// the model to a path), the last checkpoint, the optimizer, `log.csv` and
    /// `state.json`.
    pub fn finish_epoch<R: EpochLog>(
        &self,
        state: &mut RunState<R>,
        epoch: usize,
        val: f64,
        record: R,
        optim: &ModuleOptimizer,
        save: impl Fn(&Path) -> Result<(), ModelError>,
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
        let mut csv = format!("{}\n", R::CSV_HEADER);
        for r in &state.log {
            csv += &r.csv_row();
            csv.push('\n');
        }
        write_atomic(&self.log, csv.as_bytes())?;
        write_atomic(
            &self.state,
            &serde_json::to_vec_pretty(&state).expect("state serialises"),
        )
    }
}
