//! `consor eval`: success rate, M_NSED and the consistency ceiling of a method on a
//! dataset file.

use super::load;
use super::methods::{evaluate_named, LlmArgs, MethodName, Setup};
use super::models::model_name;
use crate::Failure;
use consor_model::encoding::TokenOrder;
use std::path::{Path, PathBuf};

/// Arguments of `consor eval`.
#[derive(clap::Args)]
pub struct Args {
    /// Dataset file (consor `.jsonl` or the published `.json`).
    #[arg(long)]
    data: PathBuf,
    /// The method to evaluate.
    #[arg(long, value_enum, default_value_t = MethodName::Consor)]
    method: MethodName,
    /// consor: checkpoint (default: the shipped one); abdo-cf: the fitted model file;
    /// llm: the model name sent to the endpoint.
    #[arg(long)]
    model: Option<String>,
    /// consor: feed the inputs in this token order instead of the model's own.
    #[arg(long, value_enum)]
    token_order: Option<TokenOrder>,
    /// consor: place one object at a time, most confident first, re-encoding after each
    /// (true) or all at once (false); default: the checkpoint's setting.
    #[arg(long)]
    sequential: Option<bool>,
    /// consor, sequential placement: also place in the same round every object whose
    /// margin between its best and second-best container reaches this (fewer rounds).
    #[arg(long)]
    confident_margin: Option<f32>,
    /// Evaluate only the first N examples (e.g. to bound an LLM run's cost).
    #[arg(long)]
    limit: Option<usize>,
    #[command(flatten)]
    llm: LlmArgs,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let mut examples = load(&args.data)?;
    if let Some(n) = args.limit {
        examples.truncate(n);
    }
    let setup = Setup {
        model: args.model.as_deref(),
        token_order: args.token_order,
        sequential: args.sequential,
        confident_margin: args.confident_margin,
        llm: &args.llm,
        data: &args.data,
    };
    let result = evaluate_named(args.method, &setup, &examples)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&result)?);
    } else {
        let what = match args.method {
            MethodName::Consor => format!(
                "consor ({}, {} token order)",
                model_name(args.model.as_deref().map(Path::new)),
                args.token_order
                    .map_or("the model's own".to_string(), |o| format!("{o:?}"))
            ),
            MethodName::Llm => format!("llm ({})", args.model.as_deref().unwrap_or("replay")),
            m => m.name().to_string(),
        };
        println!(
            "{what} on {}: {} examples\n",
            args.data.display(),
            result.examples
        );
        print!("{}", result.table());
    }
    Ok(())
}
