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
    // The kind of thing has its own fixture (`kind-names.tsv`, below).
    for p in Property::ALL
        .into_iter()
        .filter(|p| !matches!(p, Property::Kind | Property::Group | Property::Department))
    {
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

const KIND_FIXTURE: &str = include_str!("../data/kind-names.tsv");

/// The kind floor the issue sets: at least 95 % of the short product names labelled by
/// hand get their kind right (a name with no kind inferred counts as wrong).
const KIND_FLOOR: f64 = 0.95;

/// The share of `fixture`'s names whose kind (or its group) is the label, with at
/// least `names` names of at least `kinds` kinds; each miss is printed.
fn kind_accuracy(fixture: &str, names: usize, kinds: usize) -> f64 {
    let labelled = read_labelled_names(fixture).unwrap();
    assert!(labelled.len() >= names, "{} names", labelled.len());
    let distinct: std::collections::BTreeSet<&str> = labelled
        .iter()
        .flat_map(|(_, l)| l.iter().filter(|(p, _)| *p == Property::Kind))
        .map(|(_, v)| v.as_str())
        .collect();
    assert!(distinct.len() >= kinds, "{} kinds", distinct.len());
    let vocabulary = Vocabulary::with_embedding(EmbeddingModel::MiniLm).unwrap();
    let names: Vec<&str> = labelled.iter().map(|(n, _)| n.as_str()).collect();
    let described = vocabulary.describe(&names).unwrap();
    let mut right = 0;
    for ((name, labels), d) in labelled.iter().zip(&described) {
        let truth = &labels.iter().find(|(p, _)| *p == Property::Kind).unwrap().1;
        // Labelled at the kind or at its group ("pantry food" for canned soup).
        let of = |property| {
            d.properties
                .iter()
                .find(|v| v.property == property)
                .map(|v| v.value)
        };
        let (kind, group) = (of(Property::Kind), of(Property::Group));
        if kind == Some(truth.as_str()) || group == Some(truth.as_str()) {
            right += 1;
        } else {
            eprintln!("{name}: labelled {truth}, inferred {kind:?}");
        }
    }
    let accuracy = right as f64 / labelled.len() as f64;
    eprintln!("kind: {right} of {} right ({accuracy:.3})", labelled.len());
    accuracy
}

#[test]
fn short_product_names_get_their_kind_right() {
    let accuracy = kind_accuracy(KIND_FIXTURE, 150, 12);
    assert!(accuracy >= KIND_FLOOR, "kind accuracy {accuracy:.3}");
}

/// Names of the household things of the lexicon's finer kinds (dental care, tools,
/// pet supplies, …), labelled by hand apart from it.
const HOUSEHOLD_KIND_FIXTURE: &str = include_str!("../data/household-kind-names.tsv");

/// 183 of the 198 names (92.4 %) were right when the fixture was written; the floor
/// keeps the finer kinds from falling back (no issue sets one for them).
const HOUSEHOLD_KIND_FLOOR: f64 = 0.9;

#[test]
fn household_things_get_their_kind_right() {
    let accuracy = kind_accuracy(HOUSEHOLD_KIND_FIXTURE, 150, 30);
    assert!(
        accuracy >= HOUSEHOLD_KIND_FLOOR,
        "kind accuracy {accuracy:.3}"
    );
}

/// A hand check of 200 development names' shop sections (issue 37): the section the
/// nearest known objects gave each, judged, and the department it belongs in,
/// labelled by hand. Read to measure only.
const SECTION_HAND_CHECK: &str = include_str!("../data/section-hand-check.tsv");

/// 135 of the 146 departments the lexicon stated were right when the check was made
/// (92.5 %; the goal of 95 % is not met); the floor keeps them from falling.
const SECTION_FLOOR: f64 = 0.9;

#[test]
fn departments_the_lexicon_states_for_development_names_are_mostly_right() {
    let rows: Vec<(&str, Vec<&str>)> = SECTION_HAND_CHECK
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("name\t"))
        .map(|l| {
            let cells: Vec<&str> = l.split('\t').collect();
            assert_eq!(cells.len(), 4, "{l}");
            (cells[0], cells[3].split('|').collect())
        })
        .collect();
    assert_eq!(rows.len(), 200);
    let vocabulary = Vocabulary::with_embedding(EmbeddingModel::MiniLm).unwrap();
    let names: Vec<&str> = rows.iter().map(|(n, _)| *n).collect();
    let described = vocabulary.describe(&names).unwrap();
    let (mut stated, mut right) = (0, 0);
    for ((name, labels), d) in rows.iter().zip(&described) {
        let Some(department) = d
            .properties
            .iter()
            .find(|v| v.property == Property::Department)
        else {
            continue;
        };
        stated += 1;
        if labels.contains(&department.value) {
            right += 1;
        } else {
            eprintln!("{name}: labelled {labels:?}, stated {}", department.value);
        }
    }
    let share = right as f64 / stated as f64;
    eprintln!("departments: {right} of {stated} stated right ({share:.3})");
    assert!(stated >= 120, "{stated} stated");
    assert!(share >= SECTION_FLOOR, "{share:.3}");
}
