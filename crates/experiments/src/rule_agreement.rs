//! Whether the rule shown for a receptacle is the person's: the rules placement shows
//! ([`consor_evidence::scene_rules`]) scored against the `rule` sentence of a
//! development scene, which is people's words, read here for scoring only and never
//! an input.
//!
//! The measure, per receptacle that holds examples:
//! 1. The person's words for it are the clauses of the rule sentence (split at `.`,
//!    `;`, `,` and ` and `) that name the receptacle, with the receptacle's name taken
//!    out ("Fruit goes in the fruit bowl" → "Fruit goes in the"). A receptacle no
//!    clause names is not scored.
//! 2. The shown rule's concept words are its content words less the words every rule
//!    is phrased with ("things", "kinds", "made", "kept", "WordNet", …).
//! 3. It **names the person's concept** when a concept word, folded (plurals), is a
//!    word of those clauses, or the WordNet sense of one (folded or as written) is a
//!    hypernym of the other's ("cutlery" for "forks", "clothing" for "clothes"). It
//!    **only lists examples** when it is "things like …".
//!    Otherwise it **names another concept**.

use crate::ExperimentError;
use consor_eval::household::Scenario;
use consor_knowledge::open::Vocabulary;
use consor_knowledge::properties::folded_words;
use serde::Serialize;

/// Words every shown rule is phrased with: they name no concept.
const PHRASING: &[&str] = &[
    "thing", "kind", "made", "kept", "like", "that", "say", "wordnet", "shop", "section", "the",
    "and", "used", "every", "day", "now", "then", "name", "its", "by", "of",
];

/// How the shown rules of one file agree with its people's rules.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct RuleAgreement {
    /// The file.
    pub file: String,
    /// Receptacles with examples that a clause of their scene's rule names.
    pub scored: usize,
    /// Of those, rules that name the person's concept.
    pub concept: usize,
    /// Rules that only list examples ("things like …").
    pub examples_only: usize,
    /// Rules that name another concept.
    pub other: usize,
    /// Receptacles with examples that no clause names (not scored).
    pub unnamed: usize,
}

impl RuleAgreement {
    /// The share of scored rules that name the person's concept.
    pub fn concept_share(&self) -> f64 {
        self.concept as f64 / self.scored.max(1) as f64
    }
}

/// What a shown rule is, measured against the person's clauses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// It names the person's concept.
    Concept,
    /// It only lists examples.
    ExamplesOnly,
    /// It names another concept.
    Other,
}

/// The clauses of `rule` that name `receptacle`, with the name taken out; empty when
/// none does.
pub fn clauses_naming(rule: &str, receptacle: &str) -> Vec<String> {
    let lower = rule.to_lowercase();
    let name = receptacle.to_lowercase();
    lower
        .split(['.', ';', ','])
        .flat_map(|c| c.split(" and "))
        .filter(|c| c.contains(&name))
        .map(|c| c.replace(&name, " "))
        .collect()
}

/// The concept words of a shown rule: its folded words less [`PHRASING`].
pub fn concept_words(shown: &str) -> Vec<String> {
    folded_words(shown)
        .into_iter()
        .filter(|w| w.chars().count() >= 3 && !PHRASING.contains(&w.as_str()))
        .collect()
}

/// The words of `text` as written (lowercase, at least three letters), less
/// [`PHRASING`] (compared folded).
fn written_words(text: &str) -> Vec<String> {
    text.split(|c: char| !c.is_alphanumeric())
        .filter(|w| w.chars().count() >= 3)
        .map(str::to_lowercase)
        .filter(|w| {
            folded_words(w)
                .first()
                .is_none_or(|f| !PHRASING.contains(&f.as_str()))
        })
        .collect()
}

/// The verdict on `shown` against the person's `clauses`.
pub fn verdict(
    vocabulary: &Vocabulary,
    shown: &str,
    clauses: &[String],
) -> Result<Verdict, ExperimentError> {
    if shown.starts_with("things like ") {
        return Ok(Verdict::ExamplesOnly);
    }
    let theirs: Vec<String> = clauses.iter().flat_map(|c| folded_words(c)).collect();
    let ours = concept_words(shown);
    if ours.iter().any(|w| theirs.contains(w)) {
        return Ok(Verdict::Concept);
    }
    // A folded word may be none WordNet knows ("clothes" is not "clothe"), and a word as
    // written may take another sense than its singular: both.
    let both = |folded: Vec<String>, written: Vec<String>| {
        let mut words: Vec<String> = folded
            .into_iter()
            .filter(|w| w.chars().count() >= 3 && !PHRASING.contains(&w.as_str()))
            .chain(written)
            .collect();
        words.sort();
        words.dedup();
        words
    };
    let theirs = both(theirs, written_words(&clauses.join(" ")));
    let ours = both(ours, written_words(shown));
    let (theirs, ours): (Vec<&str>, Vec<&str>) = (
        theirs.iter().map(String::as_str).collect(),
        ours.iter().map(String::as_str).collect(),
    );
    if ours.is_empty() || theirs.is_empty() {
        return Ok(Verdict::Other);
    }
    let mut all = ours.clone();
    all.extend(&theirs);
    let described = vocabulary.describe(&all)?;
    let (mine, person) = described.split_at(ours.len());
    let related = |a: &consor_knowledge::open::Description,
                   b: &consor_knowledge::open::Description| {
        match (&a.sense, &b.sense) {
            (Some(x), Some(y)) if !x.head_noun && !y.head_noun => {
                y.hypernym_path.contains(&x.synset) || x.hypernym_path.contains(&y.synset)
            }
            _ => false,
        }
    };
    let named = mine.iter().any(|m| person.iter().any(|p| related(m, p)));
    Ok(if named {
        Verdict::Concept
    } else {
        Verdict::Other
    })
}

/// The agreement of the rules shown for `scenarios` with their people's rules
/// ([`Scenario::rule`]), as one file's figures.
pub fn agreement(
    vocabulary: &Vocabulary,
    file: &str,
    scenarios: &[Scenario],
) -> Result<RuleAgreement, ExperimentError> {
    let mut out = RuleAgreement {
        file: file.to_string(),
        ..RuleAgreement::default()
    };
    for s in scenarios {
        let Some(rule) = &s.rule else {
            continue;
        };
        let shown = consor_evidence::scene_rules(vocabulary, &s.scene)?;
        for (r, shown) in s.scene.receptacles().iter().zip(shown) {
            let Some(shown) = shown.filter(|_| !r.objects.is_empty()) else {
                continue;
            };
            let clauses = clauses_naming(rule, &r.name);
            if clauses.is_empty() {
                out.unnamed += 1;
                continue;
            }
            out.scored += 1;
            match verdict(vocabulary, &shown.description, &clauses)? {
                Verdict::Concept => out.concept += 1,
                Verdict::ExamplesOnly => out.examples_only += 1,
                Verdict::Other => out.other += 1,
            }
        }
    }
    Ok(out)
}
