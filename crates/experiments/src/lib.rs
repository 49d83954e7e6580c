//! consor's experiments, as a library the CLI calls:
//!
//! - [`methods`]: every method `consor eval` and `consor compare` can run on benchmark
//!   examples, chosen by name and set up from plain options;
//! - [`household`]: the methods that place household scenarios, scored per tag;
//! - [`compare`]: every method on the seen and unseen test sets — the paper's Tables I
//!   and II with both bounds and the published numbers — and their text layout;
//! - [`memory`]: what a home's memory is worth on simulated days, and the memory
//!   weights' fit;
//! - [`report`]: the results report in typed stages (tables, context breakdown, order
//!   leak, t-SNE, training-size curve) and a renderer that writes `REPORT.md`, its
//!   figures and `results.json`.
//!
//! Long work reports to an [`Observer`]; nothing here prints.

pub mod compare;
pub mod distractors;
pub mod evidence;
pub mod household;
pub mod memory;
pub mod methods;
pub mod purposes;
pub mod report;
pub mod rule_agreement;

use consor_dataset::Example;
use consor_model::train::TrainEvent;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// What can go wrong in an experiment.
#[derive(Debug, Error)]
pub enum ExperimentError {
    /// A dataset folder lacks a split.
    #[error("{} has no {split}.jsonl or {split}.json; make one with `consor dataset --out {}`", dir.display(), dir.display())]
    MissingSplit {
        /// The folder.
        dir: PathBuf,
        /// The split's name.
        split: String,
    },
    /// The models folder of the report has no ConSOR checkpoint.
    #[error("{} has no consor.ckpt (train one with `consor train`, then copy its best.ckpt there)", dir.display())]
    MissingCheckpoint {
        /// The folder.
        dir: PathBuf,
    },
    /// A file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A dataset's `stats.json` does not hold its generator settings.
    #[error("{}: {message}", path.display())]
    Stats {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A method was asked for without what it needs, or for data it does not take.
    #[error(transparent)]
    Usage(#[from] UsageError),
    /// A dataset file is malformed or cannot be written.
    #[error(transparent)]
    Dataset(#[from] consor_dataset::DatasetError),
    /// A checkpoint could not be loaded.
    #[error("{}: {source}", path.display())]
    LoadModel {
        /// The checkpoint.
        path: PathBuf,
        /// Why.
        source: consor_model::ModelError,
    },
    /// A model chosen by name (or the shipped one) could not be loaded.
    #[error(transparent)]
    Checkpoint(#[from] consor_model::shipped::CheckpointError),
    /// A baseline's model or log is unusable, or it cannot take the examples.
    #[error(transparent)]
    Baseline(#[from] consor_baselines::BaselineError),
    /// Household scenarios are malformed.
    #[error(transparent)]
    Scene(#[from] consor_scene::SceneError),
    /// A model failed while placing or training.
    #[error(transparent)]
    Model(#[from] consor_model::ModelError),
    /// A curve model's training failed.
    #[error("training the curve model on {size} goal scenes per schema: {source}")]
    Training {
        /// Goal scenes per schema.
        size: usize,
        /// Why.
        source: consor_model::ModelError,
    },
    /// Scoring failed.
    #[error(transparent)]
    Eval(#[from] consor_eval::EvalError),
    /// Names could not be looked up (the open vocabulary, receptacle affinity).
    #[error(transparent)]
    Knowledge(#[from] consor_knowledge::KnowledgeError),
    /// The evidence placement failed or its weights are unusable.
    #[error(transparent)]
    Evidence(#[from] consor_evidence::EvidenceError),
    /// A placement method of the registry failed to load or to place.
    #[error(transparent)]
    Method(#[from] consor_service::ServiceError),
    /// A home's store failed.
    #[error(transparent)]
    Home(#[from] consor_home::HomeError),
    /// The generator's prior could not be estimated.
    #[error("the generator's prior: {0}")]
    Prior(consor_dataset::DatasetError),
    /// A figure could not be drawn.
    #[error(transparent)]
    Figure(#[from] consor_report::ReportError),
    /// The t-SNE's one-thread pool could not be started.
    #[error("starting a thread for the t-SNE: {0}")]
    Threads(#[from] rayon::ThreadPoolBuildError),
    /// Writing the report failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// Results could not be serialised.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

impl ExperimentError {
    /// Whether the caller's input is at fault (a missing or malformed file, a method
    /// asked for without what it needs) rather than the machine or the code.
    pub fn is_input(&self) -> bool {
        match self {
            ExperimentError::MissingSplit { .. }
            | ExperimentError::MissingCheckpoint { .. }
            | ExperimentError::Read { .. }
            | ExperimentError::Stats { .. }
            | ExperimentError::Usage(_)
            | ExperimentError::Dataset(_)
            | ExperimentError::LoadModel { .. }
            | ExperimentError::Baseline(_)
            | ExperimentError::Scene(_) => true,
            ExperimentError::Checkpoint(e) => {
                !matches!(e, consor_model::shipped::CheckpointError::Shipped(_))
            }
            ExperimentError::Method(e) => e.is_input(),
            _ => false,
        }
    }
}

/// A method asked for without what it needs, or for data it does not take.
#[derive(Debug, Error)]
pub enum UsageError {
    /// Abdo-CF needs its fitted model file.
    #[error("--method {method} needs --model FILE (made by `consor train-baseline abdo-cf`)")]
    AbdoCfNeedsModel {
        /// The method's name.
        method: &'static str,
    },
    /// The Bayes oracle needs the split's name.
    #[error("--method bayes-oracle needs to know the split: name the file after it (train, val, test, unseen-val, unseen-test), as `consor dataset` does")]
    BayesOracleNeedsSplit,
    /// The LLM baseline needs an endpoint or a log to replay.
    #[error("--method llm needs --endpoint URL and --model NAME, or --replay LOG")]
    LlmNeedsEndpoint,
    /// The LLM baseline needs the model name it sends.
    #[error("--method llm needs --model NAME")]
    LlmNeedsModel,
    /// A household method was given benchmark examples.
    #[error("--method {method} places household scenarios (a JSON Lines file with answers), not ConSOR benchmark examples")]
    HouseholdOnly {
        /// The method's name.
        method: &'static str,
    },
    /// A benchmark method was given household scenarios.
    #[error("{source_name} holds household scenarios: --method consor-evidence (the default), consor-open, nearest, context or affinity (not {method})")]
    BenchmarkOnly {
        /// The method's name.
        method: &'static str,
        /// The file.
        source_name: String,
    },
}

/// Where long work reports how far it got. Every method has a default that ignores
/// the report, so an observer implements only what it shows.
pub trait Observer: Sync {
    /// A message worth a line (what is being fitted or run, a log's path).
    fn note(&self, _message: &str) {}
    /// A stage of the report began.
    fn stage(&self, _name: &str) {}
    /// The stage that began last ended.
    fn stage_done(&self) {}
    /// A curve model's training advanced.
    fn training(&self, _goal_scenes_per_schema: usize, _event: &TrainEvent) {}
    /// The curve model's training ended.
    fn training_done(&self) {}
    /// Examples or scenarios answered so far, of `total`.
    fn progress(&self, _done: usize, _total: usize) {}
    /// All examples or scenarios answered.
    fn progress_done(&self) {}
}

/// An observer that shows nothing.
pub struct Quiet;

impl Observer for Quiet {}

/// Finds a split's file in a dataset folder, in either format.
pub fn split_file(dir: &Path, split: &str) -> Result<PathBuf, ExperimentError> {
    for ext in ["jsonl", "json"] {
        let p = dir.join(format!("{split}.{ext}"));
        if p.exists() {
            return Ok(p);
        }
    }
    Err(ExperimentError::MissingSplit {
        dir: dir.to_path_buf(),
        split: split.to_string(),
    })
}

/// Loads a dataset file.
pub fn load(path: &Path) -> Result<Vec<Example>, ExperimentError> {
    Ok(consor_dataset::load_examples(path)?)
}
