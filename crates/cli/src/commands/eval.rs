//! `consor eval`: success rate, M_NSED, the uniform-prior consistency bound and the
//! Bayes bound of a method on a dataset file.

use super::load;
use super::methods::{evaluate_named, generator_prior, LlmArgs, MethodName, Setup};
use super::models::{load_open_model, model_name};
use crate::{bad_input, Failure};
use consor_baselines::context::context_placement;
use consor_baselines::nearest_placed::nearest_placed;
use consor_baselines::receptacle_affinity::{affinity_placement, ReceptacleAffinity};
use consor_eval::{bayes_bound, BayesOracle};
use consor_knowledge::Knowledge;
use consor_model::open::encoding::OpenEncoder;

/// Weight of the nearest placed object beside the receptacle-name affinity (chosen on
/// Housekeep val, own categories left out: 0 → 44.8 %, 0.25 → 43.8, 0.5 → 44.7, 1 → 45.1 % macro).
const PLACED_WEIGHT: f64 = 1.0;
/// Placements more probable than this count as confident (issue 10: accuracy above 0.8).
const CONFIDENT: f64 = 0.8;
use consor_eval::household;
use consor_knowledge::open::Vocabulary;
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
    #[arg(long, value_enum, default_value_t = MethodName::Consor)]
    method: MethodName,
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
    if let Some(text) = household_text(&args.data)? {
        return run_household(&args, &text);
    }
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
    let mut result = evaluate_named(args.method, &setup, &examples)?;
    let (prior, split) = generator_prior(&args.data)?;
    if let Some(split) = split {
        let oracle = BayesOracle::new(Knowledge::builtin(), &prior, split);
        result.attach_bayes_bound(&bayes_bound(&oracle, &examples));
    }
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

/// The file's text when it holds household scenarios (records with an `answer`).
fn household_text(path: &Path) -> Result<Option<String>, Failure> {
    if path.extension().and_then(|e| e.to_str()) != Some("jsonl") {
        return Ok(None);
    }
    // Only the first record decides; a benchmark dataset is not read twice.
    use std::io::BufRead;
    let file = std::fs::File::open(path)
        .map_err(|e| bad_input(anyhow::anyhow!("cannot read {}: {e}", path.display())))?;
    let mut first = String::new();
    for line in std::io::BufReader::new(file).lines() {
        let line =
            line.map_err(|e| bad_input(anyhow::anyhow!("cannot read {}: {e}", path.display())))?;
        if !line.trim().is_empty() {
            first = line;
            break;
        }
    }
    if !household::is_household(&first) {
        return Ok(None);
    }
    Ok(Some(super::read_input(path)?))
}

/// `consor eval` on household scenarios: macro and micro accuracy, per tag.
fn run_household(args: &Args, text: &str) -> Result<(), Failure> {
    let source = super::source_name(&args.data);
    let mut scenarios = household::read_scenarios(text, &source).map_err(bad_input)?;
    if let Some(n) = args.limit {
        scenarios.truncate(n);
    }
    let vocabulary = Vocabulary::new().map_err(|e| Failure::Other(e.into()))?;
    let affinity = match args.method {
        MethodName::Affinity | MethodName::ConsorOpen => {
            Some(ReceptacleAffinity::builtin(&vocabulary).map_err(|e| Failure::Other(e.into()))?)
        }
        _ => None,
    };
    let open_model = match args.method {
        MethodName::ConsorOpen => Some(load_open_model(args.model.as_deref().map(Path::new))?),
        _ => None,
    };
    let progress = indicatif::ProgressBar::new(scenarios.len() as u64);
    let mut placed = Vec::with_capacity(scenarios.len());
    let mut confidences = Vec::new();
    for s in &scenarios {
        let targets = match args.method {
            MethodName::Nearest => nearest_placed(&vocabulary, &s.scene)
                .map_err(|e| Failure::Other(e.into()))?
                .into_iter()
                .map(|c| c.receptacle)
                .collect(),
            MethodName::Context => {
                context_placement(&vocabulary, &s.scene)
                    .map_err(|e| Failure::Other(e.into()))?
                    .receptacles
            }
            MethodName::Affinity => affinity_placement(
                &vocabulary,
                affinity.as_ref().expect("loaded above"),
                &s.scene,
                PLACED_WEIGHT,
                true,
            )
            .map_err(|e| Failure::Other(e.into()))?,
            MethodName::ConsorOpen => {
                let encoder = OpenEncoder {
                    vocabulary: &vocabulary,
                    affinity: affinity.as_ref().expect("loaded above"),
                };
                let choices = open_model
                    .as_ref()
                    .expect("loaded above")
                    .place_scene(&encoder, &s.scene)
                    .map_err(|e| Failure::Other(e.into()))?;
                confidences.push(
                    choices
                        .iter()
                        .map(|c| (c.receptacle, c.probability))
                        .collect::<Vec<_>>(),
                );
                choices.into_iter().map(|c| c.receptacle).collect()
            }
            m => {
                return Err(bad_input(anyhow::anyhow!(
                    "{source} holds household scenarios: --method consor-open, nearest, context or affinity (not {})",
                    m.name()
                )))
            }
        };
        placed.push(targets);
        progress.inc(1);
    }
    progress.finish_and_clear();
    let scores =
        household::score(&scenarios, &placed).map_err(|e| Failure::Other(anyhow::anyhow!(e)))?;
    let calibration = (!confidences.is_empty())
        .then(|| household::calibration(&scenarios, &confidences, CONFIDENT))
        .transpose()
        .map_err(|e| Failure::Other(anyhow::anyhow!(e)))?;
    if args.json {
        let v = serde_json::json!({
            "method": args.method.name(),
            "data": source,
            "scores": scores,
            "calibration": calibration,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!(
        "{} on {source}: {} scenarios, {} objects to put away\n",
        args.method.name(),
        scores.overall.scenes,
        scores.overall.objects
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
    Ok(())
}
