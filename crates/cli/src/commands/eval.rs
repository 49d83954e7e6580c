//! `consor eval`: success rate, M_NSED and the consistency ceiling of a method on a
//! dataset file.

use super::load;
use super::models::{load_model, model_name};
use crate::Failure;
use consor_eval::evaluate_method;
use consor_knowledge::Knowledge;
use consor_model::encoding::TokenOrder;
use consor_model::ModelMethod;
use std::path::PathBuf;

/// Arguments of `consor eval`.
#[derive(clap::Args)]
pub struct Args {
    /// Dataset file (consor `.jsonl` or the published `.json`).
    #[arg(long)]
    data: PathBuf,
    /// Checkpoint (default: the shipped one).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Feed the inputs in this token order instead of the model's own.
    #[arg(long, value_enum)]
    token_order: Option<TokenOrder>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let knowledge = Knowledge::builtin();
    let examples = load(&args.data)?;
    let model = load_model(args.model.as_deref())?;
    let order = args.token_order.unwrap_or(model.config.token_order);
    let method = ModelMethod {
        model: &model,
        knowledge,
        order,
        name: "consor".to_string(),
    };
    let result = evaluate_method(knowledge, &method, &examples);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&result)?);
    } else {
        println!(
            "consor ({}, {:?} token order) on {}: {} examples\n",
            model_name(args.model.as_deref()),
            order,
            args.data.display(),
            result.examples
        );
        print!("{}", result.table());
    }
    Ok(())
}
