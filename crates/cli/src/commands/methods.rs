//! The methods `consor eval --method` and `consor compare` can run, and how each is
//! set up from the command line.

use super::models::load_model;
use super::{load, split_file};
use crate::{bad_input, Failure};
use consor_baselines::abdo_cf::{AbdoCf, AbdoCfMethod, FitConfig, Variant};
use consor_baselines::llm::{self, LlmConfig, RunSummary};
use consor_dataset::{DatasetConfig, Example, GeneratorPrior, SplitName};
use consor_eval::{evaluate, evaluate_method, BayesOracle, Evaluation, Oracle};
use consor_knowledge::Knowledge;
use consor_model::encoding::TokenOrder;
use consor_model::ModelMethod;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A method to evaluate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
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
}

impl MethodName {
    /// Name in tables and JSON.
    pub fn name(self) -> &'static str {
        match self {
            MethodName::Consor => "consor",
            MethodName::AbdoCf => "abdo-cf",
            MethodName::AbdoCfContext => "abdo-cf-context",
            MethodName::Oracle => "oracle",
            MethodName::BayesOracle => "bayes-oracle",
            MethodName::Llm => "llm",
            MethodName::Nearest => "nearest",
            MethodName::Context => "context",
            MethodName::Affinity => "affinity",
            MethodName::ConsorOpen => "consor-open",
        }
    }
}

/// Options of the LLM baseline.
#[derive(clap::Args, Debug, Clone)]
pub struct LlmArgs {
    /// OpenAI-compatible endpoint, e.g. http://127.0.0.1:8080/v1 (llama.cpp server,
    /// vLLM, Ollama's /v1) or https://api.openai.com/v1.
    #[arg(long)]
    pub endpoint: Option<String>,
    /// Environment variable holding the API key (sent as a bearer token, never logged).
    #[arg(long, default_value = DEFAULT_KEY_ENV)]
    pub api_key_env: String,
    /// Score a recorded log without calling any endpoint.
    #[arg(long)]
    pub replay: Option<PathBuf>,
    /// Where requests and replies are appended (default: llm-<data file stem>.jsonl in
    /// the current folder); an existing log is resumed.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Training file the prompt's solved examples come from (default: train.jsonl or
    /// train.json beside the data file).
    #[arg(long)]
    pub shots_from: Option<PathBuf>,
    /// Requests in flight at once.
    #[arg(long, default_value_t = LlmArgs::default().concurrency)]
    pub concurrency: usize,
    /// Seconds one request may take.
    #[arg(long, default_value_t = LlmArgs::default().timeout_s)]
    pub timeout_s: u64,
    /// Retries after timeouts, connection errors, 429 and 5xx.
    #[arg(long, default_value_t = LlmArgs::default().max_retries)]
    pub max_retries: u32,
}

impl Default for LlmArgs {
    /// The command line's defaults.
    fn default() -> Self {
        let config = LlmConfig::new("", "");
        LlmArgs {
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

/// The environment variable the API key is read from by default.
pub const DEFAULT_KEY_ENV: &str = "CONSOR_LLM_API_KEY";

/// Everything a method may need.
pub struct Setup<'a> {
    /// `--model`: checkpoint (consor), Abdo-CF file, or the LLM's model name.
    pub model: Option<&'a str>,
    /// Token order for consor.
    pub token_order: Option<TokenOrder>,
    /// consor: place one object at a time (overrides the checkpoint's setting).
    pub sequential: Option<bool>,
    /// consor: place in the same round every object at least this sure.
    pub confident_margin: Option<f32>,
    /// LLM options.
    pub llm: &'a LlmArgs,
    /// The data file (for default paths).
    pub data: &'a Path,
}

/// Runs a method on examples and scores it.
pub fn evaluate_named(
    name: MethodName,
    setup: &Setup,
    examples: &[Example],
) -> Result<Evaluation, Failure> {
    let knowledge = Knowledge::builtin();
    match name {
        MethodName::Consor => {
            let mut model = load_model(setup.model.map(Path::new))?;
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
                name: "consor".to_string(),
            };
            Ok(evaluate_method(knowledge, &method, examples)?)
        }
        MethodName::AbdoCf | MethodName::AbdoCfContext => {
            let path = setup.model.ok_or_else(|| {
                bad_input(anyhow::anyhow!(
                    "--method {} needs --model FILE (made by `consor train-baseline abdo-cf`)",
                    name.name()
                ))
            })?;
            let model = AbdoCf::load(knowledge, Path::new(path)).map_err(bad_input)?;
            evaluate_abdo(&model, name, examples)
        }
        MethodName::Oracle => Ok(evaluate_method(
            knowledge,
            &Oracle::new(knowledge),
            examples,
        )?),
        MethodName::BayesOracle => {
            let (prior, split) = generator_prior(setup.data)?;
            let split = split.ok_or_else(|| {
                bad_input(anyhow::anyhow!(
                    "--method bayes-oracle needs to know the split: name the file after it \
                     (train, val, test, unseen-val, unseen-test), as `consor dataset` does"
                ))
            })?;
            Ok(evaluate_method(
                knowledge,
                &BayesOracle::new(knowledge, &prior, split),
                examples,
            )?)
        }
        MethodName::ConsorOpen => {
            let model = super::models::load_open_model(setup.model.map(Path::new))?;
            let vocabulary = consor_knowledge::open::Vocabulary::new()?;
            let affinity =
                consor_baselines::receptacle_affinity::ReceptacleAffinity::builtin(&vocabulary)?;
            let encoder = consor_model::open::encoding::OpenEncoder {
                vocabulary: &vocabulary,
                affinity: &affinity,
            };
            let method = consor_model::open::OpenMethod {
                model: &model,
                encoder: &encoder,
            };
            Ok(evaluate_method(knowledge, &method, examples)?)
        }
        MethodName::Nearest | MethodName::Context | MethodName::Affinity => Err(bad_input(anyhow::anyhow!(
            "--method {} places household scenarios (a JSON Lines file with answers), not ConSOR benchmark examples",
            name.name()
        ))),
        MethodName::Llm => {
            let (eval, summary) = evaluate_llm(setup, examples)?;
            eprintln!(
                "llm: {} asked, {} from the log, {} unanswered, {} retries",
                summary.requested, summary.from_log, summary.unanswered, summary.retries
            );
            Ok(eval)
        }
    }
}

/// Abdo-CF on examples (an error names any category it was not trained on).
/// Monte Carlo draws per pool behind the Bayes bound's prior (its seed: the dataset's).
pub const PRIOR_DRAWS: usize = 40_000;

/// The generator's prior for the dataset `data` belongs to (settings from the
/// `stats.json` beside it, else the defaults) and the split its file stem names.
pub fn generator_prior(data: &Path) -> Result<(GeneratorPrior, Option<SplitName>), Failure> {
    let dir = data.parent().unwrap_or(Path::new("."));
    let stats = dir.join("stats.json");
    let config = if stats.exists() {
        let text = std::fs::read_to_string(&stats)
            .map_err(|e| bad_input(anyhow::anyhow!("cannot read {}: {e}", stats.display())))?;
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| bad_input(anyhow::anyhow!("{}: {e}", stats.display())))?;
        serde_json::from_value(v["config"].clone())
            .map_err(|e| bad_input(anyhow::anyhow!("{}: config: {e}", stats.display())))?
    } else {
        DatasetConfig::default()
    };
    let split = data
        .file_stem()
        .and_then(|s| s.to_str())
        .and_then(SplitName::from_stem);
    let prior = GeneratorPrior::estimate(Knowledge::builtin(), &config, PRIOR_DRAWS, config.seed)
        .map_err(|e| Failure::Other(e.into()))?;
    Ok((prior, split))
}

pub fn evaluate_abdo(
    model: &AbdoCf,
    name: MethodName,
    examples: &[Example],
) -> Result<Evaluation, Failure> {
    let knowledge = Knowledge::builtin();
    model.check(knowledge, examples).map_err(bad_input)?;
    let variant = if name == MethodName::AbdoCfContext {
        Variant::Context
    } else {
        Variant::Published
    };
    let method = AbdoCfMethod { model, variant };
    Ok(evaluate_method(knowledge, &method, examples)?)
}

/// Fits Abdo-CF on a dataset folder's training split.
pub fn fit_abdo(dir: &Path, seed: u64) -> Result<AbdoCf, Failure> {
    let train = load(&split_file(dir, "train")?)?;
    let config = FitConfig {
        seed,
        ..FitConfig::default()
    };
    AbdoCf::fit(Knowledge::builtin(), &train, &config).map_err(bad_input)
}

/// The LLM baseline: a replay of a log, or a (resumable) run against the endpoint.
pub fn evaluate_llm(
    setup: &Setup,
    examples: &[Example],
) -> Result<(Evaluation, RunSummary), Failure> {
    let knowledge = Knowledge::builtin();
    let args = setup.llm;
    let (predictions, summary) = if let Some(log) = &args.replay {
        llm::replay(knowledge, log, examples).map_err(bad_input)?
    } else {
        let endpoint = args.endpoint.as_deref().ok_or_else(|| {
            bad_input(anyhow::anyhow!(
                "--method llm needs --endpoint URL and --model NAME, or --replay LOG"
            ))
        })?;
        let model = setup
            .model
            .ok_or_else(|| bad_input(anyhow::anyhow!("--method llm needs --model NAME")))?;
        let shots_file = match &args.shots_from {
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
        let shots = llm::choose_shots(&load(&shots_file)?).map_err(bad_input)?;
        let mut config = LlmConfig::new(endpoint, model);
        config.api_key = std::env::var(&args.api_key_env)
            .ok()
            .filter(|k| !k.is_empty());
        config.concurrency = args.concurrency;
        config.timeout = Duration::from_secs(args.timeout_s.max(1));
        config.max_retries = args.max_retries;
        let log = args.log.clone().unwrap_or_else(|| {
            let stem = setup
                .data
                .file_stem()
                .map_or("data".into(), |s| s.to_string_lossy().into_owned());
            PathBuf::from(format!("llm-{stem}.jsonl"))
        });
        let bar = ProgressBar::new(examples.len() as u64);
        bar.set_style(
            ProgressStyle::with_template("llm [{bar:30}] {pos}/{len} ({elapsed}, eta {eta})")
                .expect("valid template")
                .progress_chars("=> "),
        );
        let out = llm::run(knowledge, &config, &shots, examples, &log, &|n| {
            bar.set_position(n as u64)
        })
        .map_err(bad_input)?;
        bar.finish_and_clear();
        eprintln!("llm log: {}", log.display());
        out
    };
    Ok((evaluate(knowledge, "llm", examples, &predictions)?, summary))
}
