//! Why a placement was made, in terms a person can check.
//!
//! These are read off the scene after the model has chosen, not out of the network:
//! - `because`: the placed objects of the chosen receptacle most like the object by
//!   MiniLM cosine (the similarity the open model's pair features start from): the
//!   best, and any within [`BECAUSE_MARGIN`] of it, at most [`BECAUSE_MAX`];
//! - the principle: what the object has in common with those objects, the first of
//!   (1) a word they all share ("red", "coffee"), (2) their most specific common
//!   WordNet hypernym unless it is too general to say anything ("kinds of
//!   tableware"), (3) the shared start of their retail categories, when all are known
//!   objects (an inferred section is often wrong for the name), (4) closeness in
//!   meaning alone; where the receptacle's rule is a kind or a property the object
//!   fits, that rule instead, and where the object does not fit it, the likeness and
//!   that the rule was not what decided;
//! - a question: the object with the placed objects of its two most likely receptacles.

use crate::ServiceError;
use consor_knowledge::open::{shared_section, Vocabulary};
use consor_knowledge::words::{content_words, lemma, TOO_GENERAL};
use consor_scene::{KeyStyle, NamedScene};
use std::sync::Arc;

/// Objects within this cosine of the most similar one are named too.
pub const BECAUSE_MARGIN: f32 = 0.05;
/// At most this many placed objects are named.
pub const BECAUSE_MAX: usize = 3;

/// The embeddings of a scene's objects, for naming the objects behind placements.
pub struct Evidence<'a> {
    scene: &'a NamedScene,
    vectors: std::collections::HashMap<&'a str, Arc<[f32]>>,
}

impl<'a> Evidence<'a> {
    /// Embeds the scene's object names (cached by the vocabulary).
    pub fn new(vocabulary: &Vocabulary, scene: &'a NamedScene) -> Result<Self, ServiceError> {
        let names: Vec<&str> = scene.objects().iter().map(String::as_str).collect();
        let vectors = vocabulary.embed(&names)?;
        Ok(Evidence {
            scene,
            vectors: names.into_iter().zip(vectors).collect(),
        })
    }

    /// The placed objects of receptacle `r` most like table object `t`, best first.
    pub fn because(&self, t: usize, r: usize) -> Vec<String> {
        let object = &self.vectors[self.scene.table()[t].as_str()];
        let mut scored: Vec<(&String, f32)> = self.scene.receptacles()[r]
            .objects
            .iter()
            .map(|o| (o, consor_embed::cosine(object, &self.vectors[o.as_str()])))
            .collect();
        scored.sort_by(|a, b| b.1.total_cmp(&a.1));
        let best = scored.first().map_or(0.0, |s| s.1);
        let mut out: Vec<String> = Vec::new();
        for (o, s) in scored {
            if out.len() == BECAUSE_MAX || s < best - BECAUSE_MARGIN {
                break;
            }
            if !out.contains(o) {
                out.push(o.clone());
            }
        }
        out
    }

    /// Table object `t`'s name.
    pub fn object(&self, t: usize) -> &str {
        &self.scene.table()[t]
    }

    /// How a receptacle is called in sentences.
    pub fn label(&self, r: usize) -> String {
        receptacle_label(self.scene, r)
    }
}

/// How receptacle `r` of `scene` is called in sentences: its name, or "container N" in
/// the published key style.
pub fn receptacle_label(scene: &NamedScene, r: usize) -> String {
    match scene.key_style() {
        KeyStyle::Numbered => format!("container {}", r + 1),
        KeyStyle::Named => scene.receptacles()[r].name.clone(),
    }
}

/// What table object `t` has in common with `because`, in words.
pub fn principle(
    vocabulary: &Vocabulary,
    evidence: &Evidence<'_>,
    t: usize,
    because: &[String],
) -> Result<String, ServiceError> {
    let object = evidence.scene.table()[t].as_str();
    if because.is_empty() {
        return Ok("starts a group of its own: nothing placed is like it".to_string());
    }
    let shared: Vec<String> = content_words(object)
        .into_iter()
        .filter(|w| because.iter().all(|b| content_words(b).contains(w)))
        .collect();
    if let Some(w) = shared.first() {
        return Ok(format!("things that say \u{201c}{w}\u{201d}"));
    }
    let mut names: Vec<&str> = vec![object];
    names.extend(because.iter().map(String::as_str));
    let described = vocabulary.describe(&names)?;
    let paths: Option<Vec<&Vec<String>>> = described
        .iter()
        .map(|d| d.sense.as_ref().map(|s| &s.hypernym_path))
        .collect();
    if let Some(paths) = paths {
        let common = paths[0]
            .iter()
            .find(|s| paths[1..].iter().all(|p| p.contains(s)));
        if let Some(s) = common.filter(|s| !TOO_GENERAL.contains(&s.as_str())) {
            let what = lemma(s);
            return Ok(if paths.iter().all(|p| p.first() == Some(s)) {
                format!("the same kind of thing: {what} (WordNet)")
            } else {
                format!("kinds of {what} (WordNet)")
            });
        }
    }
    // Only the known objects' own sections are said ([`shared_section`]).
    let all: Vec<&consor_knowledge::open::Description> = described.iter().collect();
    let (section, known) = shared_section(&all);
    if known && !section.is_empty() {
        return Ok(format!("the same shop section: {}", section.join(" > ")));
    }
    Ok(format!("closest in meaning to {}", because[0]))
}

/// The question for table object `t` over receptacles `options` (most likely first).
pub fn question(evidence: &Evidence<'_>, t: usize, options: &[usize]) -> String {
    let object = &evidence.scene.table()[t];
    let with = |r: usize| match evidence.because(t, r).first() {
        Some(o) => format!("with the {o} ({})", evidence.label(r)),
        None => format!("in the empty {}", evidence.label(r)),
    };
    match options {
        [a, b, ..] => format!("Should the {object} go {} or {}?", with(*a), with(*b)),
        [a] => format!("Should the {object} go {}?", with(*a)),
        [] => format!("Where should the {object} go?"),
    }
}
