//! The command-line side of the methods `consor eval` and `consor compare` run: the
//! LLM's flags. The methods themselves live in `consor_experiments::methods`.

use consor_experiments::methods::{LlmOptions, DEFAULT_KEY_ENV};
use std::path::PathBuf;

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
    #[arg(long, default_value_t = LlmOptions::default().concurrency)]
    pub concurrency: usize,
    /// Seconds one request may take.
    #[arg(long, default_value_t = LlmOptions::default().timeout_s)]
    pub timeout_s: u64,
    /// Retries after timeouts, connection errors, 429 and 5xx.
    #[arg(long, default_value_t = LlmOptions::default().max_retries)]
    pub max_retries: u32,
}

impl From<LlmArgs> for LlmOptions {
    fn from(a: LlmArgs) -> LlmOptions {
        LlmOptions {
            endpoint: a.endpoint,
            api_key_env: a.api_key_env,
            replay: a.replay,
            log: a.log,
            shots_from: a.shots_from,
            concurrency: a.concurrency,
            timeout_s: a.timeout_s,
            max_retries: a.max_retries,
        }
    }
}
