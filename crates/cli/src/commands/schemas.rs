//! `consor schemas`: the goal of an object multiset under every schema.

use super::jsonl::answer_lines;
use super::models::service_failure;
use crate::Failure;
use consor_knowledge::{Knowledge, ObjectId};
use consor_scene::schema::SchemaGoals;
use consor_scene::Schema;
use consor_service::answers;

/// Arguments of `consor schemas`.
#[derive(clap::Args)]
pub struct Args {
    /// Object names (canonical, the paper's display names, any case).
    #[arg(required_unless_present = "jsonl", conflicts_with = "jsonl")]
    objects: Vec<String>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Read one JSON array of object names per line on stdin, write one JSON object per line.
    #[arg(long, conflicts_with = "json")]
    jsonl: bool,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let knowledge = Knowledge::builtin();
    if args.jsonl {
        return run_jsonl(knowledge);
    }
    let objects = answers::resolve(knowledge, &args.objects).map_err(service_failure)?;
    let goals = answers::schema_goals(knowledge, &objects).map_err(service_failure)?;
    if args.json {
        println!("{}", answers::schema_goals_json(knowledge, &goals));
        return Ok(());
    }
    print!("{}", table(knowledge, &objects, &goals));
    Ok(())
}

fn run_jsonl(knowledge: &Knowledge) -> Result<(), Failure> {
    answer_lines(|line, n| {
        let names: Vec<String> = serde_json::from_str(line).map_err(|e| {
            format!(
                "line {n}, column {}: expected a JSON array of object names: {}",
                e.column().max(1),
                consor_scene::json_message(&e)
            )
        })?;
        let at = |e: consor_service::ServiceError| format!("line {n}: {e}");
        let objects = answers::resolve(knowledge, &names).map_err(at)?;
        let goals = answers::schema_goals(knowledge, &objects).map_err(at)?;
        Ok(answers::schema_goals_json(knowledge, &goals))
    })
}

fn table(knowledge: &Knowledge, objects: &[ObjectId], goals: &SchemaGoals) -> String {
    use std::fmt::Write as _;
    let mut counts: Vec<(ObjectId, usize)> = Vec::new();
    for &o in objects {
        match counts.iter_mut().find(|(c, _)| *c == o) {
            Some((_, n)) => *n += 1,
            None => counts.push((o, 1)),
        }
    }
    let listed: Vec<String> = counts
        .iter()
        .map(|&(o, n)| match n {
            1 => knowledge.name(o).to_string(),
            _ => format!("{} ×{n}", knowledge.name(o)),
        })
        .collect();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} objects of {} categories: {}\n",
        objects.len(),
        counts.len(),
        listed.join(", ")
    );
    for schema in Schema::TABLE_ORDER {
        match goals.get(schema) {
            None => {
                let _ = writeln!(s, "{:<11} rejected: a single container", schema.name());
            }
            Some(p) => {
                let noun = if p.len() == 1 {
                    "container"
                } else {
                    "containers"
                };
                let _ = writeln!(s, "{:<11} {} {noun}", schema.name(), p.len());
                for (i, group) in p.names(knowledge).iter().enumerate() {
                    let _ = writeln!(s, "{:<11}   {}: {}", "", i + 1, group.join(", "));
                }
            }
        }
    }
    let verdict = match goals.aliased {
        Some(true) => "yes: two schemas give different goals with the same number of containers",
        Some(false) => "no: the number of containers tells the schemas apart",
        None => "undefined: a schema rejects this multiset",
    };
    let _ = writeln!(s, "\naliased: {verdict}");
    s
}
