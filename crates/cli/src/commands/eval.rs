//! `consor eval`: success rate, M_NSED, the uniform-prior consistency bound and the
//! Bayes bound of a method on a dataset file, or accuracy on household scenarios
//! (`consor_experiments::methods`, `consor_experiments::household`).

use super::models::model_name;
use crate::progress::Progress;
use crate::{experiment_failure, Failure};
use consor_eval::household;
use consor_experiments::household::{
    evaluate_household, evaluate_with_distractors, read_household, DistractorEvaluation,
    HouseholdEvaluation,
};
use consor_experiments::methods::{evaluate_with_bound, MethodName, Setup};
use consor_knowledge::open::{choose_embedding, EmbeddingModel};
use consor_model::encoding::TokenOrder;
use std::path::{Path, PathBuf};

/// Arguments of `consor eval`.
#[derive(clap::Args)]
pub struct Args {
    /// Dataset file (consor `.jsonl` or the published `.json`), or household scenarios
    /// (`.jsonl` records with an `answer`; methods `nearest` and `context`).
    #[arg(long)]
    data: PathBuf,
    /// The method to evaluate.
    /// Default: consor on benchmark files, consor-evidence (the default of `consor
    /// arrange`) on household scenarios.
    #[arg(long, value_parser = super::choices::methods())]
    method: Option<MethodName>,
    /// consor: checkpoint (default: the shipped one); abdo-cf: the fitted model file;
    /// llm: the model name sent to the endpoint.
    #[arg(long)]
    model: Option<String>,
    /// consor: feed the inputs in this token order instead of the model's own.
    #[arg(long, value_parser = super::choices::parser(super::choices::TOKEN_ORDERS))]
    token_order: Option<TokenOrder>,
    /// consor: place one object at a time, most confident first, re-encoding after each
    /// (true) or all at once (false); default: the checkpoint's setting.
    #[arg(long)]
    sequential: Option<bool>,
    /// consor, sequential placement: also place in the same round every object whose
    /// margin between its best and second-best container reaches this (fewer rounds).
    #[arg(long)]
    confident_margin: Option<f32>,
    /// The sentence embedding behind every name similarity: `mpnet` (all-mpnet-base-v2,
    /// fetched by scripts/fetch-mpnet) or `minilm` (all-MiniLM-L6-v2, compiled in);
    /// default: mpnet when present, else minilm.
    #[arg(long, value_parser = super::choices::embeddings())]
    embedding: Option<EmbeddingModel>,
    /// Evaluate only the first N examples (e.g. to bound an LLM run's cost).
    #[arg(long)]
    limit: Option<usize>,
    /// Household scenarios: also place every scene with N plain empty receptacles
    /// added, the answers unchanged, named in turn from: sofa, armchair, floor, bed,
    /// kitchen counter, side table, windowsill, ottoman, bench, dining table. Prints
    /// the macro both ways and the objects sent to an added receptacle, per tag.
    #[arg(long, value_name = "N")]
    distractors: Option<usize>,
    #[command(flatten)]
    llm: super::methods::LlmArgs,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    choose_embedding(args.embedding);
    if let Some(mut scenarios) = read_household(&args.data).map_err(experiment_failure)? {
        if let Some(n) = args.limit {
            scenarios.truncate(n);
        }
        return print_household(&args, &scenarios);
    }
    let mut examples = consor_experiments::load(&args.data).map_err(experiment_failure)?;
    if let Some(n) = args.limit {
        examples.truncate(n);
    }
    let llm = args.llm.clone().into();
    let setup = Setup {
        model: args.model.as_deref(),
        token_order: args.token_order,
        sequential: args.sequential,
        confident_margin: args.confident_margin,
        llm: &llm,
        data: &args.data,
    };
    let method = args.method.unwrap_or(MethodName::Consor);
    let result = evaluate_with_bound(method, &setup, &examples, &Progress::new("llm"))
        .map_err(experiment_failure)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&result)?);
    } else {
        let what = match method {
            MethodName::Consor => format!(
                "consor-benchmark ({}, {} token order)",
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

/// `consor eval` on household scenarios: macro and micro accuracy, per tag.
fn print_household(args: &Args, scenarios: &[household::Scenario]) -> Result<(), Failure> {
    let source = args.data.display().to_string();
    let method = args.method.unwrap_or(MethodName::ConsorEvidence);
    let model = args.model.as_deref().map(Path::new);
    let progress = Progress::new("scenarios");
    if let Some(places) = args.distractors.filter(|n| *n > 0) {
        let result =
            evaluate_with_distractors(method, model, scenarios, places, &source, &progress)
                .map_err(experiment_failure)?;
        if args.json {
            println!("{}", serde_json::to_string_pretty(&result)?);
        } else {
            print_distractors(&result);
        }
        return Ok(());
    }
    let result = evaluate_household(method, model, scenarios, &source, &progress)
        .map_err(experiment_failure)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&result)?);
        return Ok(());
    }
    print_evaluation(&result);
    Ok(())
}

fn print_evaluation(result: &HouseholdEvaluation) {
    let (scores, calibration) = (&result.scores, &result.calibration);
    println!(
        "{} ({}) on {}: {} scenarios, {} objects to put away\n",
        result.method, result.embedding, result.data, scores.overall.scenes, scores.overall.objects
    );
    println!(
        "  {:<22} {:>7} {:>8} {:>7} {:>7}",
        "", "scenes", "objects", "macro", "micro"
    );
    let row = |name: &str, a: &household::Accuracy| {
        println!(
            "  {name:<22} {:>7} {:>8} {:>6.1} % {:>5.1} %",
            a.scenes,
            a.objects,
            100.0 * a.macro_accuracy,
            100.0 * a.micro_accuracy
        );
    };
    row("all", &scores.overall);
    for (tag, a) in &scores.per_tag {
        row(tag, a);
    }
    if let Some(a) = &scores.unseen_categories {
        row("unseen categories", a);
    }
    if let Some(c) = &calibration {
        println!(
            "\n  calibration: expected calibration error {:.3} over {} placements; {} \
             above {:.1} ({:.1} %), {:.1} % of them right",
            c.expected_calibration_error,
            c.objects,
            c.kept,
            c.threshold,
            100.0 * c.kept as f64 / c.objects.max(1) as f64,
            100.0 * c.kept_accuracy
        );
    }
}

/// The macro with and without the added places, and what went to them, per tag.
fn print_distractors(result: &DistractorEvaluation) {
    let given = &result.given.scores;
    let with = &result.with_places.scores;
    println!(
        "{} ({}) on {}: {} scenarios, {} objects; each scene also with {} plain empty \
         places ({} …)\n",
        result.given.method,
        result.given.embedding,
        result.given.data,
        given.overall.scenes,
        given.overall.objects,
        result.places,
        result.names[..3].join(", ")
    );
    println!(
        "  {:<22} {:>7} {:>12} {:>8} {:>16}",
        "", "scenes", "macro given", "+ places", "sent to a place"
    );
    let row = |name: &str,
               a: &household::Accuracy,
               b: &household::Accuracy,
               s: &consor_experiments::household::SentToAdded| {
        println!(
            "  {name:<22} {:>7} {:>10.1} % {:>6.1} % {:>9} of {}",
            a.scenes,
            100.0 * a.macro_accuracy,
            100.0 * b.macro_accuracy,
            s.sent,
            s.objects
        );
    };
    row("all", &given.overall, &with.overall, &result.sent_to_added);
    for ((tag, a), (_, b)) in given.per_tag.iter().zip(&with.per_tag) {
        let sent = result
            .sent_to_added_per_tag
            .get(tag)
            .copied()
            .unwrap_or_default();
        row(tag, a, b, &sent);
    }
}
