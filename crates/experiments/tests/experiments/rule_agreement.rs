//! The measure of the rules shown against the people's (`consor_experiments::rule_agreement`).

use consor_experiments::rule_agreement::*;
use consor_knowledge::open::Vocabulary;

#[test]
fn the_clauses_that_name_a_receptacle_lose_its_name() {
    let rule = "Fruit goes in the fruit bowl, vegetables go in the crisper drawer, and \
                dairy goes on the fridge shelf.";
    assert_eq!(
        clauses_naming(rule, "fruit bowl"),
        vec!["fruit goes in the  "]
    );
    assert_eq!(clauses_naming(rule, "Fridge Shelf").len(), 1);
    assert!(clauses_naming(rule, "pantry").is_empty());
}

#[test]
fn a_rule_is_phrased_around_its_concept_words() {
    assert_eq!(
        concept_words("kinds of edible fruit (WordNet)"),
        ["edible", "fruit"]
    );
    assert_eq!(concept_words("things made of metal"), ["metal"]);
    assert_eq!(concept_words("cleaning supplies"), ["cleaning", "supply"]);
}

#[test]
fn a_shared_word_names_the_concept_and_a_list_of_examples_does_not() {
    let vocabulary =
        Vocabulary::with_embedding(consor_knowledge::open::EmbeddingModel::MiniLm).unwrap();
    let clauses = vec!["fruits go in the  ".to_string()];
    let v = |shown: &str| verdict(&vocabulary, shown, &clauses).unwrap();
    assert_eq!(v("fruit"), Verdict::Concept);
    assert_eq!(v("things like apple and pear"), Verdict::ExamplesOnly);
    assert_eq!(v("round things"), Verdict::Other);
    let cutlery = vec!["forks go in the  ".to_string()];
    assert_eq!(
        verdict(&vocabulary, "cutlery", &cutlery).unwrap(),
        Verdict::Concept
    );
    // Read as written: folded, "clothes" would be "clothe", which WordNet has no noun
    // for.
    let clothes = vec!["clothes hang on the  ".to_string()];
    assert_eq!(
        verdict(&vocabulary, "kinds of clothing (WordNet)", &clothes).unwrap(),
        Verdict::Concept
    );
    assert_eq!(
        verdict(&vocabulary, "things made of paper", &clothes).unwrap(),
        Verdict::Other
    );
}
