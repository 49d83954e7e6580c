//! Object knowledge: everything consor knows about an object category.
//!
//! The knowledge ships inside the crate as `data/knowledge.json`, made once by
//! `tools/import-knowledge` from the ConSOR authors' `ai2thor-lite.db` and WordNet 3.0.
//! [`Knowledge::builtin`] loads and validates it on first use.
//!
//! For each category it holds the ConceptNet Numberbatch vector (the model's input),
//! the WordNet synset (class schema), retail-category paths (utility schema) and six
//! binary affordance labels (affordance schema), plus whether the paper's training
//! set uses it (seen), only its zero-shot test (unseen), or neither (other).

mod error;
mod lexicon;
mod name_similarity;
pub mod open;
pub mod properties;
pub mod receptacle_affinity;
mod similarity;
mod user_text;
mod wordnet;
pub mod words;

pub use error::KnowledgeError;
pub use lexicon::{Lexicon, SenseMatch};
pub use similarity::{jaccard_distance, retail_similarity};
pub use wordnet::WordNet;

use serde::Deserialize;
use std::collections::HashMap;
use std::fmt;
use std::sync::OnceLock;

/// The knowledge file shipped with consor.
pub const BUILTIN_KNOWLEDGE_JSON: &str = include_str!("../../../data/knowledge.json");

/// The knowledge file format this crate reads.
pub const FORMAT_VERSION: u32 = 1;

/// Index of an object category in [`Knowledge`]; categories are numbered in name order,
/// so comparing ids compares names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ObjectId(pub u16);

impl ObjectId {
    /// Position in [`Knowledge::objects`].
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Which part of the paper's protocol a category belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// One of the 28 categories of the training set.
    Seen,
    /// One of the 10 categories of the zero-shot (unseen-object) test set.
    Unseen,
    /// Another AI2-THOR object; usable in scenes, never in generated datasets.
    Other,
}

impl fmt::Display for Split {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Split::Seen => "seen",
            Split::Unseen => "unseen",
            Split::Other => "other",
        })
    }
}

/// Everything known about one object category.
#[derive(Debug, Clone)]
pub struct ObjectInfo {
    /// Canonical AI2-THOR type name, e.g. `SoapBottle`.
    pub name: String,
    /// Name as the paper prints it, e.g. `Soap Dispenser`.
    pub display_name: String,
    /// Further accepted spellings.
    pub aliases: Vec<String>,
    /// Seen, unseen or other.
    pub split: Split,
    /// ConceptNet concept the vector belongs to.
    pub conceptnet: String,
    /// WordNet synset name (index into [`Knowledge::wordnet`]), if any.
    pub synset: Option<usize>,
    /// Paths from the retail root `Object` down to each leaf category of the object.
    pub retail_paths: Vec<Vec<String>>,
    /// The six affordance labels of [`Knowledge::affordance_labels`], if known.
    pub affordances: Option<[bool; 6]>,
    /// ConceptNet Numberbatch vector (unit norm).
    pub vector: Vec<f32>,
}

/// The object knowledge base.
#[derive(Debug)]
pub struct Knowledge {
    objects: Vec<ObjectInfo>,
    lookup: HashMap<String, ObjectId>,
    wordnet: WordNet,
    affordance_labels: Vec<String>,
    vector_dim: usize,
    similarity: similarity::Tables,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawKnowledge {
    format_version: u32,
    #[allow(dead_code)]
    generated_by: String,
    #[allow(dead_code)]
    sources: HashMap<String, String>,
    vector_dim: usize,
    affordance_labels: Vec<String>,
    objects: Vec<RawObject>,
    wordnet: HashMap<String, Vec<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    name: String,
    display_name: String,
    aliases: Vec<String>,
    split: Split,
    conceptnet: String,
    synset: Option<String>,
    retail_paths: Vec<Vec<String>>,
    affordances: Option<Vec<bool>>,
    vector: Vec<f32>,
}

pub use user_text::{terminal_safe, user_message, user_text};

/// The key under which the ConSOR catalogue's names are looked up: lower case, without
/// spaces, `_` or `-` ("Soap Bottle", "soap_bottle" and "SoapBottle" are one). A
/// home's free-text names keep their words apart instead: `consor_scene::names::home_key`.
pub fn catalogue_key(name: &str) -> String {
    name.chars()
        .filter(|c| !matches!(c, ' ' | '_' | '-'))
        .flat_map(char::to_lowercase)
        .collect()
}

impl Knowledge {
    /// The knowledge shipped with consor, loaded and validated once.
    ///
    /// # Panics
    /// Never in a released build: the shipped file is validated by this crate's tests.
    pub fn builtin() -> &'static Knowledge {
        static BUILTIN: OnceLock<Knowledge> = OnceLock::new();
        BUILTIN.get_or_init(|| {
            Knowledge::from_json(BUILTIN_KNOWLEDGE_JSON)
                .expect("the shipped data/knowledge.json is valid (checked by tests)")
        })
    }

    /// Parses and validates a knowledge file.
    pub fn from_json(text: &str) -> Result<Knowledge, KnowledgeError> {
        let raw: RawKnowledge = serde_json::from_str(text).map_err(|e| KnowledgeError::Json {
            line: e.line(),
            column: e.column().max(1),
            message: e.to_string(),
        })?;
        if raw.format_version != FORMAT_VERSION {
            return Err(KnowledgeError::FormatVersion {
                found: raw.format_version,
                expected: FORMAT_VERSION,
            });
        }
        if raw.affordance_labels.len() != 6 {
            return Err(KnowledgeError::invalid(
                "affordance_labels",
                format!("expected 6 labels, found {}", raw.affordance_labels.len()),
            ));
        }
        let wordnet = WordNet::new(raw.wordnet)?;
        let mut raw_objects = raw.objects;
        raw_objects.sort_by(|a, b| a.name.cmp(&b.name));
        if raw_objects.len() > u16::MAX as usize {
            return Err(KnowledgeError::invalid("objects", "too many objects"));
        }
        let objects = raw_objects
            .into_iter()
            .map(|o| validate_object(o, raw.vector_dim, &wordnet))
            .collect::<Result<Vec<_>, _>>()?;
        let mut lookup: HashMap<String, ObjectId> = HashMap::new();
        for (i, info) in objects.iter().enumerate() {
            let id = ObjectId(i as u16);
            let mut keys = vec![catalogue_key(&info.name), catalogue_key(&info.display_name)];
            keys.extend(info.aliases.iter().map(|a| catalogue_key(a)));
            for key in keys {
                if let Some(&other) = lookup.get(&key) {
                    if other != id {
                        return Err(KnowledgeError::invalid(
                            &info.name,
                            format!(
                                "name '{key}' is already used by {}",
                                objects[other.index()].name
                            ),
                        ));
                    }
                }
                lookup.insert(key, id);
            }
        }
        // ConceptNet concepts are accepted too, unless a name already claims them
        // (AppleSliced shares Apple's concept).
        for (i, info) in objects.iter().enumerate() {
            lookup
                .entry(catalogue_key(&info.conceptnet))
                .or_insert(ObjectId(i as u16));
        }
        let similarity = similarity::Tables::build(&objects, &wordnet);
        Ok(Knowledge {
            objects,
            lookup,
            wordnet,
            affordance_labels: raw.affordance_labels,
            vector_dim: raw.vector_dim,
            similarity,
        })
    }

    /// All categories, in name order (`objects()[id.index()]`).
    pub fn objects(&self) -> &[ObjectInfo] {
        &self.objects
    }

    /// The category with this id.
    pub fn object(&self, id: ObjectId) -> &ObjectInfo {
        &self.objects[id.index()]
    }

    /// Canonical name of a category.
    pub fn name(&self, id: ObjectId) -> &str {
        &self.objects[id.index()].name
    }

    /// Ids of the categories of one split, in name order.
    pub fn split(&self, split: Split) -> Vec<ObjectId> {
        (0..self.objects.len() as u16)
            .map(ObjectId)
            .filter(|&id| self.object(id).split == split)
            .collect()
    }

    /// Resolves a name: canonical (`SoapBottle`), the paper's (`Soap Dispenser`), an
    /// alias or the ConceptNet concept, case-insensitively and ignoring spaces, `_`, `-`.
    pub fn lookup(&self, name: &str) -> Result<ObjectId, KnowledgeError> {
        if let Some(&id) = self.lookup.get(&catalogue_key(name)) {
            return Ok(id);
        }
        Err(KnowledgeError::UnknownObject {
            name: name.to_string(),
            suggestions: self.closest_names(name, 3),
        })
    }

    /// The `n` canonical names closest to `name` (Jaro–Winkler over all accepted spellings).
    pub fn closest_names(&self, name: &str, n: usize) -> Vec<String> {
        let key = catalogue_key(name);
        let mut best: HashMap<ObjectId, f64> = HashMap::new();
        for (k, &id) in &self.lookup {
            let score = strsim::jaro_winkler(&key, k);
            let entry = best.entry(id).or_insert(0.0);
            if score > *entry {
                *entry = score;
            }
        }
        let mut ranked: Vec<(ObjectId, f64)> = best.into_iter().collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        ranked
            .into_iter()
            .take(n)
            .map(|(id, _)| self.name(id).to_string())
            .collect()
    }

    /// The WordNet hypernym graph of the synsets in use.
    pub fn wordnet(&self) -> &WordNet {
        &self.wordnet
    }

    /// Names of the six affordance labels.
    pub fn affordance_labels(&self) -> &[String] {
        &self.affordance_labels
    }

    /// Length of every object vector.
    pub fn vector_dim(&self) -> usize {
        self.vector_dim
    }

    /// NLTK's Wu–Palmer similarity of the two categories' synsets (class schema);
    /// `None` when one has no synset.
    pub fn wup_similarity(&self, a: ObjectId, b: ObjectId) -> Option<f64> {
        self.similarity.wup(a, b)
    }

    /// Wu–Palmer-style similarity in the retail tree (utility schema), maximised over
    /// the objects' paths; `None` when one has no retail path.
    pub fn retail_similarity(&self, a: ObjectId, b: ObjectId) -> Option<f64> {
        self.similarity.retail(a, b)
    }

    /// Jaccard distance of the affordance labels (0 when equal); `None` when unknown.
    pub fn affordance_distance(&self, a: ObjectId, b: ObjectId) -> Option<f64> {
        self.similarity.affordance(a, b)
    }
}

fn validate_object(
    o: RawObject,
    dim: usize,
    wordnet: &WordNet,
) -> Result<ObjectInfo, KnowledgeError> {
    if o.name.is_empty() {
        return Err(KnowledgeError::invalid(
            "objects",
            "an object has an empty name",
        ));
    }
    if o.vector.len() != dim {
        return Err(KnowledgeError::invalid(
            &o.name,
            format!("vector has {} values, expected {dim}", o.vector.len()),
        ));
    }
    if let Some(pos) = o.vector.iter().position(|v| !v.is_finite()) {
        return Err(KnowledgeError::invalid(
            &o.name,
            format!("vector value {pos} is not finite"),
        ));
    }
    let norm = o
        .vector
        .iter()
        .map(|&v| f64::from(v).powi(2))
        .sum::<f64>()
        .sqrt();
    if norm == 0.0 {
        return Err(KnowledgeError::invalid(&o.name, "vector is all zeros"));
    }
    let synset =
        match &o.synset {
            None => None,
            Some(s) => Some(wordnet.index(s).ok_or_else(|| {
                KnowledgeError::invalid(&o.name, format!("unknown synset '{s}'"))
            })?),
        };
    for path in &o.retail_paths {
        if path.first().map(String::as_str) != Some("Object") {
            return Err(KnowledgeError::invalid(
                &o.name,
                "a retail path does not start at the root 'Object'",
            ));
        }
    }
    let affordances = match o.affordances {
        None => None,
        Some(v) => Some(<[bool; 6]>::try_from(v.as_slice()).map_err(|_| {
            KnowledgeError::invalid(
                &o.name,
                format!("{} affordance labels, expected 6", v.len()),
            )
        })?),
    };
    Ok(ObjectInfo {
        name: o.name,
        display_name: o.display_name,
        aliases: o.aliases,
        split: o.split,
        conceptnet: o.conceptnet,
        synset,
        retail_paths: o.retail_paths,
        affordances,
        vector: o.vector,
    })
}

pub use words::name_words;

/// Softmax of scores (max-shifted, so any finite scores work).
pub fn softmax(scores: &[f64]) -> Vec<f64> {
    let top = scores.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let e: Vec<f64> = scores.iter().map(|s| (s - top).exp()).collect();
    let total: f64 = e.iter().sum();
    e.into_iter().map(|x| x / total).collect()
}

/// Jaccard similarity of two word sets (0 when both are empty).
pub fn jaccard(
    x: &std::collections::BTreeSet<String>,
    y: &std::collections::BTreeSet<String>,
) -> f64 {
    let union = x.union(y).count();
    if union == 0 {
        0.0
    } else {
        x.intersection(y).count() as f64 / union as f64
    }
}
