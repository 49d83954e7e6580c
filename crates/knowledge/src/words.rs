//! The words of names, read the same way by every crate: a name's words, its content
//! words (one stop-word list), and the WordNet helpers that turn synsets into words.

/// The lower-cased words of a name: its runs of letters and digits, each lower-cased.
pub fn name_words(name: &str) -> Vec<String> {
    name.split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_lowercase)
        .collect()
}

/// Words that say nothing about what a thing is or what a receptacle holds.
pub const STOP_WORDS: &[&str] = &["the", "and", "with", "for", "set", "box", "bag", "pack"];

/// The lower-case content words of a name: its words of three characters or more that
/// are neither numbers nor [`STOP_WORDS`].
pub fn content_words(name: &str) -> Vec<String> {
    name_words(name)
        .into_iter()
        .filter(|w| w.chars().count() >= 3 && !w.chars().all(|c| c.is_ascii_digit()))
        .filter(|w| !STOP_WORDS.contains(&w.as_str()))
        .collect()
}

/// WordNet synsets too general to describe what a receptacle holds or what objects
/// have in common.
pub const TOO_GENERAL: &[&str] = &[
    "entity.n.01",
    "physical_entity.n.01",
    "abstraction.n.06",
    "object.n.01",
    "whole.n.02",
    "artifact.n.01",
    "instrumentality.n.03",
    "matter.n.03",
    "substance.n.01",
    "substance.n.07",
    "thing.n.12",
    "causal_agent.n.01",
    "living_thing.n.01",
    "organism.n.01",
    "part.n.02",
    "relation.n.01",
    "commodity.n.01",
    "solid.n.01",
    "device.n.01",
    "implement.n.01",
    "container.n.01",
    "equipment.n.01",
    "article.n.02",
    "covering.n.02",
    "structure.n.01",
    "material.n.01",
    "psychological_feature.n.01",
    "group.n.01",
    "food.n.01",
    "food.n.02",
];

/// The lemma of a synset name: `coffee_mug.n.01` → `coffee mug`.
pub fn lemma(synset: &str) -> String {
    synset.split('.').next().unwrap_or(synset).replace('_', " ")
}
