//! The methods `consor eval` and `consor compare` run on benchmark examples, chosen by
//! name, and how each is set up.

use crate::{load, split_file, ExperimentError, Observer, UsageError};
use consor_baselines::abdo_cf::{AbdoCf, AbdoCfMethod, FitConfig, Variant};
use consor_baselines::llm::{self, LlmConfig, RunSummary};
use consor_dataset::{DatasetConfig, Example, GeneratorPrior, SplitName};
use consor_eval::{evaluate, BayesOracle, Evaluation, Oracle};
use consor_knowledge::Knowledge;
use consor_model::encoding::TokenOrder;
use consor_model::ModelMethod;
use consor_service::methods::{self as scene_methods, ModelChoice};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A method to evaluate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MethodName {
    /// The ConSOR model (a checkpoint; the shipped one by default).
    Consor,
    /// Abdo et al.'s collaborative filtering, given the true schema (published placement).
    AbdoCf,
    /// Abdo-CF keeping the objects already placed.
    AbdoCfContext,
    /// The uniform-prior oracle: knows the four rules, takes every schema that fits
    /// as equally likely (its success rate is the uniform-prior consistency bound).
    Oracle,
    /// The Bayes oracle: knows the four rules and the generator's prior, completes the
    /// most probable goal (its success rate is the Bayes bound).
    BayesOracle,
    /// A few-shot prompt to an OpenAI-compatible chat-completions endpoint.
    Llm,
    /// Household scenarios: the receptacle of the most similar placed object (MiniLM
    /// cosine, no learning).
    Nearest,
    /// Household scenarios: per scene the similarity under which the placed objects are
    /// most coherent, then the nearest placed object under it (no learning).
    Context,
    /// Household scenarios: receptacle-name affinity from the Housekeep crowd votes
    /// (the object's own category left out) plus the nearest placed object.
    Affinity,
    /// The open-vocabulary model (a checkpoint; the shipped one by default): household
    /// scenarios, with a probability per placement, or benchmark examples given by
    /// their objects' names.
    ConsorOpen,
    /// Household scenarios: the examples-first placement (`consor-evidence`, the
    /// default of `consor arrange`): the placed objects' evidence times a prior from
    /// receptacle names and crowd votes (own categories left out), with probabilities.
    ConsorEvidence,
}

impl MethodName {
    /// Every method, in the order `--help` lists them.
    pub const ALL: [MethodName; 11] = [
        MethodName::Consor,
        MethodName::AbdoCf,
        MethodName::AbdoCfContext,
        MethodName::Oracle,
        MethodName::BayesOracle,
        MethodName::Llm,
        MethodName::Nearest,
        MethodName::Context,
        MethodName::Affinity,
        MethodName::ConsorOpen,
        MethodName::ConsorEvidence,
    ];

    /// Name in tables, JSON and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            MethodName::Consor => scene_methods::BENCHMARK,
            MethodName::AbdoCf => "abdo-cf",
            MethodName::AbdoCfContext => "abdo-cf-context",
            MethodName::Oracle => "oracle",
            MethodName::BayesOracle => "bayes-oracle",
            MethodName::Llm => "llm",
            MethodName::Nearest => scene_methods::NEAREST,
            MethodName::Context => scene_methods::CONTEXT,
            MethodName::Affinity => scene_methods::AFFINITY,
            MethodName::ConsorOpen => scene_methods::OPEN,
            MethodName::ConsorEvidence => scene_methods::EVIDENCE,
        }
    }

    /// The placement method of the registry ([`consor_service::methods`]) that places
    /// household scenes under this name (`checkpoint`: the open network's file, the
    /// shipped one when `None`); `None` for the methods of benchmark examples only.
    pub fn scene_method(self, checkpoint: Option<&Path>) -> Option<ModelChoice> {
        match self {
            MethodName::ConsorOpen => Some(ModelChoice::open(checkpoint.map(Path::to_path_buf))),
            MethodName::ConsorEvidence
            | MethodName::Nearest
            | MethodName::Context
            | MethodName::Affinity => ModelChoice::named(self.name()),
            _ => None,
        }
    }

    /// One line on what the method is.
    pub fn help(self) -> &'static str {
        match self {
            MethodName::Consor => "The ConSOR model (a checkpoint; the shipped one by default)",
            MethodName::AbdoCf => "Abdo et al.'s collaborative filtering, given the true schema (published placement)",
            MethodName::AbdoCfContext => "Abdo-CF keeping the objects already placed",
            MethodName::Oracle => "The uniform-prior oracle: knows the four rules, takes every schema that fits as equally likely (its success rate is the uniform-prior consistency bound)",
            MethodName::BayesOracle => "The Bayes oracle: knows the four rules and the generator's prior, completes the most probable goal (its success rate is the Bayes bound)",
            MethodName::Llm => "A few-shot prompt to an OpenAI-compatible chat-completions endpoint",
            MethodName::Nearest => "Household scenarios: the receptacle of the most similar placed object (MiniLM cosine, no learning)",
            MethodName::Context => "Household scenarios: per scene the similarity under which the placed objects are most coherent, then the nearest placed object under it (no learning)",
            MethodName::Affinity => "Household scenarios: receptacle-name affinity from the Housekeep crowd votes (the object's own category left out) plus the nearest placed object",
            MethodName::ConsorOpen => "The open-vocabulary model (a checkpoint; the shipped one by default): household scenarios, with a probability per placement, or benchmark examples given by their objects' names",
            MethodName::ConsorEvidence => "Household scenarios: the examples-first placement (the default of consor arrange): the placed objects' evidence times a prior from receptacle names and crowd votes (own categories left out)",
        }
    }
}

/// Options of the LLM baseline.
#[derive(Debug, Clone)]
pub struct LlmOptions {
    /// OpenAI-compatible endpoint.
    pub endpoint: Option<String>,
    /// Environment variable holding the API key (sent as a bearer token, never logged).
    pub api_key_env: String,
    /// Score a recorded log without calling any endpoint.
    pub replay: Option<PathBuf>,
    /// Where requests and replies are appended (default: `llm-<data file stem>.jsonl`
    /// in the current folder); an existing log is resumed.
    pub log: Option<PathBuf>,
    /// Training file the prompt's solved examples come from (default: the train split
    /// beside the data file).
    pub shots_from: Option<PathBuf>,
    /// Requests in flight at once.
    pub concurrency: usize,
    /// Seconds one request may take.
    pub timeout_s: u64,
    /// Retries after timeouts, connection errors, 429 and 5xx.
    pub max_retries: u32,
}

/// The environment variable the API key is read from by default.
pub const DEFAULT_KEY_ENV: &str = "CONSOR_LLM_API_KEY";

impl Default for LlmOptions {
    /// The LLM client's defaults, no endpoint.
    fn default() -> Self {
        let config = LlmConfig::new("", "");
        LlmOptions {
            endpoint: None,
            api_key_env: DEFAULT_KEY_ENV.into(),
            replay: None,
            log: None,
            shots_from: None,
            concurrency: config.concurrency,
            timeout_s: config.timeout.as_secs(),
            max_retries: config.max_retries,
        }
    }
}

/// Everything a method may need.
pub struct Setup<'a> {
    /// Checkpoint (consor, consor-open), Abdo-CF file, or the LLM's model name.
    pub model: Option<&'a str>,
    /// Token order for consor.
    pub token_order: Option<TokenOrder>,
    /// consor: place one object at a time (overrides the checkpoint's setting).
    pub sequential: Option<bool>,
    /// consor: place in the same round every object at least this sure.
    pub confident_margin: Option<f32>,
    /// LLM options.
    pub llm: &'a LlmOptions,
    /// The data file (for default paths).
    pub data: &'a Path,
}

/// Runs a method on benchmark examples and scores it.
pub fn evaluate_named(
    name: MethodName,
    setup: &Setup,
    examples: &[Example],
    observer: &dyn Observer,
) -> Result<Evaluation, ExperimentError> {
    let knowledge = Knowledge::builtin();
    // A benchmark predictor's scenes (its inherent `predict`) scored under its name.
    let scored = |name: String, predictions: Vec<consor_scene::Scene>| {
        evaluate(knowledge, &name, examples, &predictions).map_err(ExperimentError::from)
    };
    match name {
        MethodName::Consor => {
            let mut model =
                consor_model::shipped::load_benchmark_model(setup.model.map(Path::new))?;
            if let Some(seq) = setup.sequential {
                model.sequential = seq;
            }
            if let Some(m) = setup.confident_margin {
                model.confident_margin = m;
            }
            let method = ModelMethod {
                model: &model,
                knowledge,
                order: setup.token_order.unwrap_or(model.config.token_order),
                name: scene_methods::BENCHMARK.to_string(),
            };
            scored(method.name(), method.predict(examples)?)
        }
        MethodName::AbdoCf | MethodName::AbdoCfContext => {
            let path = setup.model.ok_or(UsageError::AbdoCfNeedsModel {
                method: name.name(),
            })?;
            let model = AbdoCf::load(knowledge, Path::new(path))?;
            evaluate_abdo(&model, name, examples)
        }
        MethodName::Oracle => {
            let oracle = Oracle::new(knowledge);
            scored(oracle.name(), oracle.predict(examples)?)
        }
        MethodName::BayesOracle => {
            let (prior, split) = generator_prior(setup.data)?;
            let split = split.ok_or(UsageError::BayesOracleNeedsSplit)?;
            let oracle = BayesOracle::new(knowledge, &prior, split);
            scored(oracle.name(), oracle.predict(examples)?)
        }
        MethodName::ConsorOpen => {
            let vocabulary = consor_knowledge::open::Vocabulary::new()?;
            let model = consor_model::shipped::load_open_model(
                setup.model.map(Path::new),
                vocabulary.model(),
            )?;
            let affinity =
                consor_knowledge::receptacle_affinity::ReceptacleAffinity::builtin(&vocabulary)?;
            let encoder = consor_model::open::encoding::OpenEncoder {
                vocabulary: &vocabulary,
                affinity: &affinity,
            };
            let method = consor_model::open::OpenMethod {
                model: &model,
                encoder: &encoder,
            };
            scored(method.name(), method.predict(examples)?)
        }
        MethodName::Nearest
        | MethodName::Context
        | MethodName::Affinity
        | MethodName::ConsorEvidence => Err(UsageError::HouseholdOnly {
            method: name.name(),
        }
        .into()),
        MethodName::Llm => {
            let (eval, summary) = evaluate_llm(setup, examples, observer)?;
            observer.note(&format!(
                "llm: {} asked, {} from the log, {} unanswered, {} retries",
                summary.requested, summary.from_log, summary.unanswered, summary.retries
            ));
            Ok(eval)
        }
    }
}

/// Monte Carlo draws per pool behind the Bayes bound's prior (its seed: the dataset's).
pub const PRIOR_DRAWS: usize = 40_000;

/// The generator's prior for the dataset `data` belongs to (settings from the
/// `stats.json` beside it, else the defaults) and the split its file stem names.
pub fn generator_prior(
    data: &Path,
) -> Result<(GeneratorPrior, Option<SplitName>), ExperimentError> {
    let dir = data.parent().unwrap_or(Path::new("."));
    let stats = dir.join("stats.json");
    let config = if stats.exists() {
        let text = std::fs::read_to_string(&stats).map_err(|source| ExperimentError::Read {
            path: stats.clone(),
            source,
        })?;
        let bad = |e: serde_json::Error, what: &str| ExperimentError::Stats {
            path: stats.clone(),
            message: format!("{what}{e}"),
        };
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e, ""))?;
        serde_json::from_value(v["config"].clone()).map_err(|e| bad(e, "config: "))?
    } else {
        DatasetConfig::default()
    };
    let split = data
        .file_stem()
        .and_then(|s| s.to_str())
        .and_then(SplitName::from_stem);
    let prior = GeneratorPrior::estimate(Knowledge::builtin(), &config, PRIOR_DRAWS, config.seed)
        .map_err(ExperimentError::Prior)?;
    Ok((prior, split))
}

/// Abdo-CF on examples (an error names any category it was not trained on).
pub fn evaluate_abdo(
    model: &AbdoCf,
    name: MethodName,
    examples: &[Example],
) -> Result<Evaluation, ExperimentError> {
    let knowledge = Knowledge::builtin();
    model.check(knowledge, examples)?;
    let variant = if name == MethodName::AbdoCfContext {
        Variant::Context
    } else {
        Variant::Published
    };
    let method = AbdoCfMethod { model, variant };
    let predictions = method.predict(examples)?;
    Ok(evaluate(knowledge, &method.name(), examples, &predictions)?)
}

/// Fits Abdo-CF on a dataset folder's training split.
pub fn fit_abdo(dir: &Path, seed: u64) -> Result<AbdoCf, ExperimentError> {
    let train = load(&split_file(dir, "train")?)?;
    let config = FitConfig {
        seed,
        ..FitConfig::default()
    };
    Ok(AbdoCf::fit(Knowledge::builtin(), &train, &config)?)
}

/// The LLM baseline: a replay of a log, or a (resumable) run against the endpoint.
pub fn evaluate_llm(
    setup: &Setup,
    examples: &[Example],
    observer: &dyn Observer,
) -> Result<(Evaluation, RunSummary), ExperimentError> {
    let knowledge = Knowledge::builtin();
    let options = setup.llm;
    let (predictions, summary) = if let Some(log) = &options.replay {
        llm::replay(knowledge, log, examples)?
    } else {
        let endpoint = options
            .endpoint
            .as_deref()
            .ok_or(UsageError::LlmNeedsEndpoint)?;
        let model = setup.model.ok_or(UsageError::LlmNeedsModel)?;
        let shots_file = match &options.shots_from {
            Some(p) => p.clone(),
            None => {
                let dir = setup
                    .data
                    .parent()
                    .filter(|p| !p.as_os_str().is_empty())
                    .unwrap_or(Path::new("."));
                split_file(dir, "train")?
            }
        };
        let shots = llm::choose_shots(&load(&shots_file)?)?;
        let mut config = LlmConfig::new(endpoint, model);
        config.api_key = std::env::var(&options.api_key_env)
            .ok()
            .filter(|k| !k.is_empty());
        config.concurrency = options.concurrency;
        config.timeout = Duration::from_secs(options.timeout_s.max(1));
        config.max_retries = options.max_retries;
        let log = options.log.clone().unwrap_or_else(|| {
            let stem = setup
                .data
                .file_stem()
                .map_or("data".into(), |s| s.to_string_lossy().into_owned());
            PathBuf::from(format!("llm-{stem}.jsonl"))
        });
        let total = examples.len();
        let out = llm::run(knowledge, &config, &shots, examples, &log, &|n| {
            observer.progress(n, total)
        })?;
        observer.progress_done();
        observer.note(&format!("llm log: {}", log.display()));
        out
    };
    Ok((evaluate(knowledge, "llm", examples, &predictions)?, summary))
}

/// [`evaluate_named`] with the Bayes bound attached when the data file is named after
/// its split (as `consor dataset` names them).
pub fn evaluate_with_bound(
    name: MethodName,
    setup: &Setup,
    examples: &[Example],
    observer: &dyn Observer,
) -> Result<Evaluation, ExperimentError> {
    let mut result = evaluate_named(name, setup, examples, observer)?;
    let (prior, split) = generator_prior(setup.data)?;
    if let Some(split) = split {
        let oracle = BayesOracle::new(Knowledge::builtin(), &prior, split);
        result.attach_bayes_bound(&consor_eval::bayes_bound(&oracle, examples));
    }
    Ok(result)
}
