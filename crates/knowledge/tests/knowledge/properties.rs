//! Property knowledge measured on names labelled by hand
//! (`tests/data/property-names.tsv`, written from general knowledge, outside every
//! development set and apart from the lexicon it measures).

use consor_knowledge::open::{EmbeddingModel, Vocabulary};
use consor_knowledge::properties::{measure, read_labelled_names, totals, Property};

const FIXTURE: &str = include_str!("../data/property-names.tsv");

#[test]
fn the_fixture_holds_at_least_300_names_and_every_property() {
    let labelled = read_labelled_names(FIXTURE).unwrap();
    assert!(labelled.len() >= 300, "{} names", labelled.len());
    for p in Property::ALL {
        let n = labelled
            .iter()
            .filter(|(_, l)| l.iter().any(|(q, _)| *q == p))
            .count();
        assert!(n >= 12, "{} labelled for {}", n, p.key());
    }
}

#[test]
fn inferred_properties_are_mostly_right_on_hand_labelled_names() {
    let labelled = read_labelled_names(FIXTURE).unwrap();
    // Properties come from words and WordNet; the embedding only picks the sense of a
    // known object, so the compiled-in model measures them as the strong one would.
    let vocabulary = Vocabulary::with_embedding(EmbeddingModel::MiniLm).unwrap();
    let scores = measure(&vocabulary, &labelled).unwrap();
    let (labels, answered, right) = totals(&scores);
    for s in &scores {
        eprintln!(
            "{:14} {:3} labelled, {:3} answered, {:3} right",
            s.property.key(),
            s.labelled,
            s.answered,
            s.right
        );
    }
    let precision = right as f64 / answered as f64;
    let accuracy = right as f64 / labels as f64;
    eprintln!("all: precision {precision:.3}, accuracy {accuracy:.3}");
    // Floors a little under what was measured when the lexicon was written
    // (precision 0.956, accuracy 0.624; docs/report/open-vocabulary.md): a regression
    // fails, and the figures are printed.
    assert!(precision >= PRECISION_FLOOR, "precision {precision:.3}");
    assert!(accuracy >= ACCURACY_FLOOR, "accuracy {accuracy:.3}");
}

const PRECISION_FLOOR: f64 = 0.93;
const ACCURACY_FLOOR: f64 = 0.6;
