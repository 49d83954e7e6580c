//! `consor compare`: every method on the seen and the unseen test sets, printed as the
//! paper's Table I and Table II with the uniform-prior consistency bound, the Bayes
//! bound and the published numbers beside ours (`consor_experiments::compare`).

use crate::progress::Progress;
use crate::{experiment_failure, Failure};
use consor_experiments::compare::{compare, CompareOptions};
use consor_experiments::methods::{MethodName, DEFAULT_KEY_ENV};
use std::path::PathBuf;

/// Arguments of `consor compare`.
#[derive(clap::Args)]
pub struct Args {
    /// Dataset folder with test and unseen-test files (`consor dataset --out DIR`).
    #[arg(long)]
    data_dir: PathBuf,
    /// Methods, comma-separated.
    #[arg(
        long,
        value_parser = super::choices::methods(),
        value_delimiter = ',',
        default_value = "consor-benchmark,consor-open,abdo-cf,abdo-cf-context,oracle,bayes-oracle,llm"
    )]
    methods: Vec<MethodName>,
    /// ConSOR checkpoint (default: the shipped one).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Open-vocabulary checkpoint (default: the shipped one).
    #[arg(long)]
    open_model: Option<PathBuf>,
    /// Fitted Abdo-CF model (default: fitted now on the folder's train split, seed 1).
    #[arg(long)]
    abdo_cf: Option<PathBuf>,
    /// LLM endpoint (OpenAI-compatible); without it the LLM row is replayed from
    /// --llm-log-dir if its logs exist, else marked as not run.
    #[arg(long)]
    endpoint: Option<String>,
    /// LLM model name.
    #[arg(long)]
    llm_model: Option<String>,
    /// Environment variable holding the LLM API key.
    #[arg(long, default_value = DEFAULT_KEY_ENV)]
    api_key_env: String,
    /// Folder of the LLM logs (`test.jsonl`, `unseen-test.jsonl`).
    #[arg(long, default_value = "out/llm")]
    llm_log_dir: PathBuf,
    /// Use only the first N examples of each test set.
    #[arg(long)]
    limit: Option<usize>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let options = CompareOptions {
        data_dir: args.data_dir,
        methods: args.methods,
        model: args.model,
        open_model: args.open_model,
        abdo_cf: args.abdo_cf,
        endpoint: args.endpoint,
        llm_model: args.llm_model,
        api_key_env: args.api_key_env,
        llm_log_dir: args.llm_log_dir,
        limit: args.limit,
    };
    let comparison = compare(&options, &Progress::new("llm")).map_err(experiment_failure)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&comparison.to_json())?);
    } else {
        print!("{}", comparison.render());
    }
    Ok(())
}
