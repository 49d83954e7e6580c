//! `consor arrange`: put every table object of a partially arranged scene away.

use super::models::{load_model, model_name};
use super::{read_input, source_name};
use crate::{bad_input, Failure};
use consor_knowledge::Knowledge;
use consor_model::config::PlacementRule;
use consor_scene::parse_scene;
use serde_json::json;
use std::path::PathBuf;

/// Arguments of `consor arrange`.
#[derive(clap::Args)]
pub struct Args {
    /// The scene (JSON, published format or consor's; `-` for stdin).
    scene: PathBuf,
    /// Checkpoint (default: the shipped one).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Place one object at a time, most confident first, re-encoding after each (true,
    /// the default) or all at once from the initial scene as the paper does (false).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    sequential: bool,
    /// Print the arranged scene as JSON, with the placements.
    #[arg(long)]
    json: bool,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let knowledge = Knowledge::builtin();
    let initial =
        parse_scene(&read_input(&args.scene)?, &source_name(&args.scene)).map_err(bad_input)?;
    if initial.table().is_empty() {
        return Err(bad_input(anyhow::anyhow!(
            "{}: nothing is on the table, so there is nothing to put away",
            source_name(&args.scene)
        )));
    }
    let mut model = load_model(args.model.as_deref())?;
    model.sequential = args.sequential;
    model
        .check_knowledge(knowledge)
        .map_err(|e| Failure::Other(e.into()))?;
    let arranged = model.arrange(knowledge, &initial).map_err(bad_input)?;
    let measure = match model.config.placement {
        PlacementRule::Cosine => "cosine similarity",
        PlacementRule::Dot => "dot product",
    };
    if args.json {
        let mut v = serde_json::to_value(&arranged.scene)?;
        v["placements"] = arranged
            .placed
            .iter()
            .map(|p| {
                json!({
                    "object": knowledge.name(p.object),
                    "container": p.choice.container,
                    "similarity": p.choice.score,
                    "runner_up": p.choice.runner_up,
                })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!(
        "{} objects put away with {} ({measure} to the container centroids):\n",
        arranged.placed.len(),
        model_name(args.model.as_deref())
    );
    for c in 1..=initial.num_containers() {
        let before = initial.container(c);
        let mut items: Vec<String> = before
            .iter()
            .map(|&o| knowledge.name(o).to_string())
            .collect();
        items.extend(
            arranged
                .placed
                .iter()
                .filter(|p| p.choice.container == c)
                .map(|p| format!("+{}", knowledge.name(p.object))),
        );
        let shown = if items.is_empty() {
            "(empty)".to_string()
        } else {
            items.join(", ")
        };
        println!("  container {c}: {shown}");
    }
    println!("\n  + newly placed\n");
    let width = arranged
        .placed
        .iter()
        .map(|p| knowledge.name(p.object).len())
        .max()
        .unwrap_or(0);
    for p in &arranged.placed {
        let runner = p
            .choice
            .runner_up
            .map_or("no other container".to_string(), |r| {
                format!("next best {r:.3}")
            });
        println!(
            "  {:<width$} → container {}   {:.3} ({runner})",
            knowledge.name(p.object),
            p.choice.container,
            p.choice.score
        );
    }
    Ok(())
}
