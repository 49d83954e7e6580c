//! Prints each property's accuracy on the hand-labelled names
//! (`crates/knowledge/tests/data/property-names.tsv`) as a Markdown table:
//! `cargo run --release -p consor-knowledge --example property_accuracy`.

use consor_knowledge::open::Vocabulary;
use consor_knowledge::properties::{measure, read_labelled_names, totals};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let text = include_str!("../tests/data/property-names.tsv");
    let labelled = read_labelled_names(text)?;
    let vocabulary = Vocabulary::new()?;
    let scores = measure(&vocabulary, &labelled)?;
    println!(
        "{} hand-labelled names, {} embedding\n",
        labelled.len(),
        vocabulary.model().name()
    );
    println!("| property | labelled | answered | right | accuracy | precision |");
    println!("|---|---|---|---|---|---|");
    for s in &scores {
        println!(
            "| {} | {} | {} | {} | {:.1} % | {:.1} % |",
            s.property.key(),
            s.labelled,
            s.answered,
            s.right,
            100.0 * s.accuracy(),
            100.0 * s.precision()
        );
    }
    let (n, a, r) = totals(&scores);
    println!(
        "| all | {n} | {a} | {r} | {:.1} % | {:.1} % |",
        100.0 * r as f64 / n as f64,
        100.0 * r as f64 / a.max(1) as f64
    );
    Ok(())
}
