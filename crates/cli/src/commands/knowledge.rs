//! `consor knowledge`: what consor knows or infers about each name.

use super::models::service_failure;
use crate::Failure;
use consor_knowledge::open::{Description, Vocabulary};
use consor_knowledge::properties::Property;
use consor_knowledge::terminal_safe;
use consor_service::answers;
use serde_json::Value;

/// Arguments of `consor knowledge`.
#[derive(clap::Args)]
pub struct Args {
    /// Object names, any text ("Folgers instant coffee", "dark purple socks"), as many as
    /// wanted; `-` alone reads them from stdin, one name per line (blank lines skipped).
    #[arg(required = true)]
    names: Vec<String>,
    /// Print one JSON array, an entry per name in order.
    #[arg(long)]
    json: bool,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let vocabulary = Vocabulary::new().map_err(|e| Failure::Other(e.into()))?;
    crate::progress::note_embedding();
    let names = if args.names == ["-"] {
        read_names()?
    } else {
        args.names
    };
    // The server's cap on one request is a batch here: any number of names.
    let described = answers::describe_all(&vocabulary, &names).map_err(service_failure)?;
    if args.json {
        let v: Vec<Value> = described
            .iter()
            .map(|d| answers::description_json(&vocabulary, d))
            .collect();
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("(names embedded with {})\n", vocabulary.model());
    for (i, d) in described.iter().enumerate() {
        if i > 0 {
            println!();
        }
        print_text(&vocabulary, d);
    }
    Ok(())
}

/// The names on stdin, one a line (UTF-8, a byte-order mark skipped, CRLF taken),
/// blank lines skipped.
fn read_names() -> Result<Vec<String>, Failure> {
    let text = super::read_input(std::path::Path::new("-"))?;
    let names: Vec<String> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(str::to_string)
        .collect();
    if names.is_empty() {
        return Err(crate::bad_input(anyhow::anyhow!(
            "stdin holds no names (one name per line)"
        )));
    }
    Ok(names)
}

/// The shop section: a known object's own; else the department, group and kind the
/// property lexicon reads off the name, with the section of the nearest known objects
/// marked as a guess (by hand, 103 of 200 such guesses for development names were
/// right, against 135 of 146 lexicon departments: docs/report/open-vocabulary.md).
fn print_sections(d: &Description) {
    let shown: Vec<String> = d
        .retail
        .best
        .iter()
        .zip(&d.retail_confidences)
        .map(|(n, c)| format!("{n} ({c:.2})"))
        .collect();
    if d.known.is_some() {
        println!("  retail      {}", shown.join(" > "));
        return;
    }
    let lexicon = |p: Property| d.properties.iter().find(|v| v.property == p);
    match (
        lexicon(Property::Department),
        lexicon(Property::Group),
        lexicon(Property::Kind),
    ) {
        (Some(department), Some(group), Some(kind)) => {
            let mut path = vec![department.value];
            for v in [group.value, kind.value] {
                if path.last() != Some(&v) {
                    path.push(v);
                }
            }
            println!(
                "  section     {}   (the property lexicon, from '{}')",
                path.join(" > "),
                terminal_safe(&kind.cue)
            );
        }
        _ => println!("  section     unknown to the property lexicon"),
    }
    println!(
        "  retail      a guess from the nearest known objects: {}",
        shown.join(" > ")
    );
}

fn print_text(v: &Vocabulary, d: &Description) {
    let k = v.knowledge();
    match d.known {
        Some(id) => println!("{}: known object {}", terminal_safe(&d.name), k.name(id)),
        None => println!(
            "{}: not a known object; labels inferred",
            terminal_safe(&d.name)
        ),
    }
    match &d.sense {
        Some(s) => {
            let how = if s.head_noun {
                format!(" (head noun '{}')", s.lemma)
            } else {
                String::new()
            };
            println!("  WordNet     {} [{}]{how}", s.synset, s.lexname);
            println!("  hypernyms   {}", s.hypernym_path[1..].join(" → "));
        }
        None => println!("  WordNet     no noun sense found"),
    }
    let near: Vec<String> = d
        .nearest
        .iter()
        .map(|(id, c)| format!("{} {c:.3}", k.name(*id)))
        .collect();
    println!("  nearest     {}", near.join(", "));
    print_sections(d);
    let affs: Vec<String> = d
        .affordances
        .iter()
        .zip(k.affordance_labels())
        .map(|(a, l)| match a.value {
            Some(true) => format!("{l} yes ({:.2})", a.confidence),
            Some(false) => format!("{l} no ({:.2})", a.confidence),
            None => format!(
                "{l} unknown ({:.2} {})",
                a.confidence,
                if a.best { "yes" } else { "no" }
            ),
        })
        .collect();
    println!("  affordances {}", affs.join(", "));
    let properties: Vec<String> = d
        .properties
        .iter()
        .map(|p| {
            format!(
                "{} {} ({:.2}, {})",
                p.property.key(),
                p.value,
                p.confidence,
                p.cue
            )
        })
        .collect();
    if properties.is_empty() {
        println!("  properties  none inferred");
    } else {
        println!("  properties  {}", properties.join(", "));
    }
    if !d.labels.is_empty() {
        println!("  labels      {}", d.labels.join(", "));
    }
}
