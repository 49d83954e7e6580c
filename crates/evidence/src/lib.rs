//! Examples-first placement: where a table object goes is decided by the objects
//! already in each receptacle whenever they discriminate, by their likeness and by
//! the rules they share; receptacle names and the Housekeep crowd votes are a prior
//! that counts as far as the examples leave the choice open.
//!
//! For table object `o` and receptacle `r`,
//! `P(r | o, scene) ∝ exp(w · f(o, r))`: a conditional logit over the scene's
//! receptacles whose features ([`FEATURES`]) are the example evidence (the two most
//! similar placed objects, the receptacle's contrast with the others, the scene's
//! attribute rule), the rules as hypotheses ([`hypotheses`]: shared words and labels,
//! property values, an empty receptacle's purpose) and the prior (the name's cosine
//! and the crowd votes, each separately for receptacles with and without examples,
//! and each also times the log of the scene's number of places). Receptacles of one
//! kind in one room are one place ([`SceneFeatures::places`]). The weights are fitted
//! by maximum likelihood on the development scenes ([`fit`]) and shipped in
//! `data/evidence-weights-mpnet.json` and `data/evidence-weights-minilm.json`, with a
//! recalibration of each placement's probability ([`Calibration`]) fitted on
//! out-of-fold placements.
//!
//! The method sees only the scene: names of receptacles and objects, and which
//! objects are where. No rule, answer or goal is among its inputs.

pub mod attributes;
pub mod fit;
pub mod hypotheses;
pub mod rules;

use consor_knowledge::open::Vocabulary;
use consor_knowledge::receptacle_affinity::ReceptacleAffinity;
use consor_knowledge::KnowledgeError;
use consor_scene::{KeyStyle, NamedScene};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::Arc;

pub use rules::Rule;

/// Errors of the evidence placement.
#[derive(Debug, thiserror::Error)]
pub enum EvidenceError {
    /// Naming or embedding failed.
    #[error(transparent)]
    Knowledge(#[from] KnowledgeError),
    /// A weights file that does not fit this build's features.
    #[error("evidence weights {source_name}: {problem}")]
    BadWeights {
        /// Where the weights came from.
        source_name: String,
        /// What is wrong with them.
        problem: String,
    },
}

/// The features of one (table object, receptacle) pair, in this order.
pub const FEATURES: [&str; 16] = [
    "holds examples",
    "two most similar examples (mean cosine)",
    "contrast with the other receptacles (centred centroid cosine)",
    "the receptacle's attribute rule (+1 fits, -1 contradicts)",
    "receptacle name cosine, receptacle with examples",
    "receptacle name cosine, empty receptacle",
    "crowd votes, receptacle with examples",
    "crowd votes, empty receptacle",
    "shared word or label rule (hypotheses)",
    "property rule, less a contradicted one (hypotheses)",
    "empty receptacle's purpose by its name",
    "receptacle name cosine, empty receptacle, times the log of the scene's places",
    "crowd votes, empty receptacle, times the log of the scene's places",
    "holds examples, times the log of the scene's places",
    "receptacle name cosine, receptacle with examples, times the log of the scene's places",
    "crowd votes, receptacle with examples, times the log of the scene's places",
];

const HOLDS: usize = 0;
/// Index of the two most similar examples' mean cosine.
pub const TOP_TWO: usize = 1;
const CONTRAST: usize = 2;
const RULE: usize = 3;
const NAME_HELD: usize = 4;
/// Index of the name cosine of an empty receptacle.
pub const NAME_EMPTY: usize = 5;
const VOTES_HELD: usize = 6;
const VOTES_EMPTY: usize = 7;
const WORD_RULE: usize = 8;
const PROPERTY_RULE: usize = 9;
const PURPOSE: usize = 10;
const NAME_EMPTY_BY_PLACES: usize = 11;
const VOTES_EMPTY_BY_PLACES: usize = 12;
const HOLDS_BY_PLACES: usize = 13;
const NAME_HELD_BY_PLACES: usize = 14;
const VOTES_HELD_BY_PLACES: usize = 15;
/// Indices of the features the rule hypotheses add ([`hypotheses`]).
pub const HYPOTHESIS_FEATURES: [usize; 3] = [WORD_RULE, PROPERTY_RULE, PURPOSE];
/// Indices of the prior's terms that grow with the scene's number of places.
pub const PLACES_FEATURES: [usize; 5] = [
    NAME_EMPTY_BY_PLACES,
    VOTES_EMPTY_BY_PLACES,
    HOLDS_BY_PLACES,
    NAME_HELD_BY_PLACES,
    VOTES_HELD_BY_PLACES,
];

/// Number of features.
pub const N_FEATURES: usize = FEATURES.len();

/// One feature vector.
pub type Features = [f64; N_FEATURES];

/// Fitted weights, with where they came from.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Weights {
    /// Feature names, in [`FEATURES`] order.
    pub features: Vec<String>,
    /// One weight a feature.
    pub weights: Vec<f64>,
    /// The embedding the features were computed with.
    pub embedding: String,
    /// The development files they were fitted on.
    pub fitted_on: Vec<String>,
    /// The command that fitted them.
    pub command: String,
    /// How a placement's probability is recalibrated.
    #[serde(default)]
    pub calibration: Calibration,
}

/// A placement's probability recalibrated: `σ((slope + slope_per_log_places ·
/// ln(places)) · logit(p) + offset + per_log_places · ln(places) + if_empty · [the
/// receptacle holds nothing])`, with
/// `places` the scene's number of distinct places (a house of 60 receptacles is not as
/// sure as a closet of three; a placement on names alone not as sure as one on
/// examples). Fitted on out-of-fold placements ([`fit::fit_calibration`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Multiplies the log-odds.
    pub slope: f64,
    /// Added to the log-odds.
    pub offset: f64,
    /// Times the log of the number of places, added to the log-odds.
    pub per_log_places: f64,
    /// Added to the log-odds when the chosen receptacle holds nothing yet.
    pub if_empty: f64,
    /// Added to the slope per unit of the log of the number of places.
    #[serde(default)]
    pub slope_per_log_places: f64,
}

impl Default for Calibration {
    /// No change.
    fn default() -> Self {
        Calibration {
            slope: 1.0,
            offset: 0.0,
            per_log_places: 0.0,
            if_empty: 0.0,
            slope_per_log_places: 0.0,
        }
    }
}

impl Calibration {
    /// The recalibrated probability of `p` in a scene of `places` places, for a
    /// receptacle that holds nothing yet when `empty`.
    pub fn apply(&self, p: f64, places: usize, empty: bool) -> f64 {
        let p = p.clamp(1e-9, 1.0 - 1e-9);
        let log_places = (places.max(1) as f64).ln();
        let z = (self.slope + self.slope_per_log_places * log_places) * (p / (1.0 - p)).ln()
            + self.offset
            + self.per_log_places * log_places
            + if empty { self.if_empty } else { 0.0 };
        1.0 / (1.0 + (-z).exp())
    }
}

const SHIPPED_MPNET: &str = include_str!("../../../data/evidence-weights-mpnet.json");
const SHIPPED_MINILM: &str = include_str!("../../../data/evidence-weights-minilm.json");

impl Weights {
    /// Reads weights, refusing ones whose features are not this build's.
    pub fn from_json(text: &str, source_name: &str) -> Result<Weights, EvidenceError> {
        let bad = |problem: String| EvidenceError::BadWeights {
            source_name: source_name.to_string(),
            problem,
        };
        let w: Weights = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
        if w.features != FEATURES || w.weights.len() != N_FEATURES {
            return Err(bad(format!(
                "they are for the features {:?}, this build computes {:?}",
                w.features, FEATURES
            )));
        }
        if w.weights.iter().any(|x| !x.is_finite()) {
            return Err(bad("a weight is not a finite number".into()));
        }
        Ok(w)
    }

    /// The shipped weights for an embedding.
    pub fn shipped(
        embedding: consor_knowledge::open::EmbeddingModel,
    ) -> Result<Weights, EvidenceError> {
        use consor_knowledge::open::EmbeddingModel;
        let (text, name) = match embedding {
            EmbeddingModel::MpNet => (SHIPPED_MPNET, "data/evidence-weights-mpnet.json"),
            EmbeddingModel::MiniLm => (SHIPPED_MINILM, "data/evidence-weights-minilm.json"),
        };
        Weights::from_json(text, name)
    }

    fn score(&self, f: &Features) -> f64 {
        self.weights.iter().zip(f).map(|(w, x)| w * x).sum()
    }
}

/// The features of every table object of a scene against every receptacle.
#[derive(Debug, Clone)]
pub struct SceneFeatures {
    /// `objects[t][r]`: table object `t` against receptacle `r`.
    pub objects: Vec<Vec<Features>>,
    /// Each receptacle's rule (`None` when empty).
    pub rules: Vec<Option<Rule>>,
    /// Each receptacle's place: receptacles named as the same kind in the same room
    /// ("kitchen 0 counter 1", "kitchen 0 counter 2") share one, every other receptacle
    /// has its own. A placement's probability is its place's.
    pub places: Vec<usize>,
}

/// Where one table object goes.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// Index of the chosen receptacle.
    pub receptacle: usize,
    /// Its probability.
    pub probability: f64,
    /// The next most likely receptacle and its probability.
    pub runner_up: Option<(usize, f64)>,
}

/// A scene placed: each table object's choice and each receptacle's rule.
#[derive(Debug, Clone)]
pub struct Placement {
    /// In table order.
    pub choices: Vec<Choice>,
    /// Per receptacle (`None` when empty).
    pub rules: Vec<Option<Rule>>,
}

/// The evidence placement with its knowledge and weights.
pub struct EvidencePlacer<'a> {
    /// Names' embeddings and descriptions.
    pub vocabulary: &'a Vocabulary,
    /// The Housekeep crowd votes.
    pub affinity: &'a ReceptacleAffinity,
    /// The fitted weights.
    pub weights: &'a Weights,
}

/// Softmax of scores (max-shifted).
pub fn softmax(scores: &[f64]) -> Vec<f64> {
    let top = scores.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let e: Vec<f64> = scores.iter().map(|s| (s - top).exp()).collect();
    let total: f64 = e.iter().sum();
    e.into_iter().map(|x| x / total).collect()
}

fn cosine(a: &[f32], b: &[f32]) -> f64 {
    f64::from(consor_embed::cosine(a, b))
}

/// Cosine of two vectors that need not be unit length (0 when either is zero).
fn cosine_any(a: &[f64], b: &[f64]) -> f64 {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let na: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    let nb: f64 = b.iter().map(|x| x * x).sum::<f64>().sqrt();
    if na < 1e-9 || nb < 1e-9 {
        0.0
    } else {
        dot / (na * nb)
    }
}

impl EvidencePlacer<'_> {
    /// The features of a scene. `leave_own_category_out`: crowd votes of a category
    /// named like the object do not count (how an evaluation on Housekeep's own
    /// categories stays honest).
    pub fn features(
        &self,
        scene: &NamedScene,
        leave_own_category_out: bool,
    ) -> Result<SceneFeatures, EvidenceError> {
        let receptacles = scene.receptacles();
        let named = scene.key_style() == KeyStyle::Named;
        let mut names: Vec<&str> = scene.objects().iter().map(String::as_str).collect();
        if named {
            names.extend(receptacles.iter().map(|r| r.name.as_str()));
        }
        let by_name: HashMap<&str, Arc<[f32]>> = self.vocabulary.embed_by_name(&names)?;
        let vector = |n: &str| &by_name[n][..];
        let dim = by_name.values().next().map_or(0, |v| v.len());
        // Centroids, and the mean of every placed object, for the contrast feature.
        let mut all = vec![0.0f64; dim];
        let mut placed = 0usize;
        let centroids: Vec<Vec<f64>> = receptacles
            .iter()
            .map(|r| {
                let mut c = vec![0.0f64; dim];
                for o in &r.objects {
                    for (x, v) in c.iter_mut().zip(vector(o)) {
                        *x += f64::from(*v);
                    }
                }
                for (a, x) in all.iter_mut().zip(&c) {
                    *a += x;
                }
                placed += r.objects.len();
                let n = r.objects.len().max(1) as f64;
                c.iter_mut().for_each(|x| *x /= n);
                c
            })
            .collect();
        all.iter_mut().for_each(|x| *x /= placed.max(1) as f64);
        let occupied = receptacles.iter().filter(|r| !r.objects.is_empty()).count();
        let centred: Vec<Vec<f64>> = centroids
            .iter()
            .map(|c| c.iter().zip(&all).map(|(x, m)| x - m).collect())
            .collect();
        let mut rules = rules::rules(self.vocabulary, scene)?;
        let object_names: Vec<&str> = scene.objects().iter().map(String::as_str).collect();
        let descriptions: HashMap<&str, consor_knowledge::open::Description> = object_names
            .iter()
            .copied()
            .zip(self.vocabulary.describe(&object_names)?)
            .collect();
        let facts_of: HashMap<&str, Vec<(hypotheses::Fact, f64)>> = descriptions
            .iter()
            .map(|(n, d)| (*n, hypotheses::facts(d)))
            .collect();
        let placed_facts: Vec<Vec<&[(hypotheses::Fact, f64)]>> = receptacles
            .iter()
            .map(|r| {
                r.objects
                    .iter()
                    .map(|o| &facts_of[o.as_str()][..])
                    .collect()
            })
            .collect();
        let receptacle_names: Vec<&str> = receptacles.iter().map(|r| r.name.as_str()).collect();
        let hypotheses = hypotheses::hypotheses(&placed_facts, &receptacle_names);
        describe_decisive_rules(&mut rules, &hypotheses, receptacles);
        let mut kinds: Vec<(Option<String>, String)> = Vec::new();
        let places: Vec<usize> = receptacles
            .iter()
            .enumerate()
            .map(|(i, r)| match self.affinity.parse_receptacle(&r.name) {
                Some(kind) => {
                    let at = kinds.iter().position(|k| *k == kind).unwrap_or_else(|| {
                        kinds.push(kind);
                        kinds.len() - 1
                    });
                    receptacles.len() + at
                }
                None => i,
            })
            .collect();
        let log_places = {
            let mut distinct = places.clone();
            distinct.sort_unstable();
            distinct.dedup();
            (distinct.len().max(1) as f64).ln()
        };
        let mut objects = Vec::with_capacity(scene.table().len());
        for object in scene.table() {
            let facts = &facts_of[object.as_str()];
            let v = vector(object);
            let vc: Vec<f64> = v.iter().zip(&all).map(|(x, m)| f64::from(*x) - m).collect();
            let exclude = leave_own_category_out.then_some(object.as_str());
            let voters = self.affinity.voters(v, exclude);
            let mut row = Vec::with_capacity(receptacles.len());
            for (i, r) in receptacles.iter().enumerate() {
                let mut f = [0.0; N_FEATURES];
                let name = if named {
                    cosine(v, vector(&r.name))
                } else {
                    0.0
                };
                let votes = self.affinity.affinity_of(&voters, &r.name).unwrap_or(0.0);
                let h = &hypotheses[i];
                if r.objects.is_empty() {
                    f[NAME_EMPTY] = name;
                    f[VOTES_EMPTY] = votes;
                    f[NAME_EMPTY_BY_PLACES] = name * log_places;
                    f[VOTES_EMPTY_BY_PLACES] = votes * log_places;
                    f[PURPOSE] = hypotheses::fit_purpose(h, &descriptions[object.as_str()], facts);
                } else {
                    f[WORD_RULE] = hypotheses::fit(h, facts, hypotheses::Family::Word);
                    f[PROPERTY_RULE] = hypotheses::fit(h, facts, hypotheses::Family::Property);
                    let mut sims: Vec<f64> =
                        r.objects.iter().map(|o| cosine(v, vector(o))).collect();
                    sims.sort_by(|a, b| b.total_cmp(a));
                    f[HOLDS] = 1.0;
                    f[TOP_TWO] = sims.iter().take(2).sum::<f64>() / sims.len().min(2) as f64;
                    f[CONTRAST] = if occupied > 1 {
                        cosine_any(&vc, &centred[i])
                    } else {
                        0.0
                    };
                    if let Some((d, value)) = rules[i].as_ref().and_then(|x| x.attribute) {
                        f[RULE] = match attributes::value(object, d) {
                            Some(x) if x == value => 1.0,
                            Some(_) => -1.0,
                            None => 0.0,
                        };
                    }
                    f[NAME_HELD] = name;
                    f[VOTES_HELD] = votes;
                    f[HOLDS_BY_PLACES] = log_places;
                    f[NAME_HELD_BY_PLACES] = name * log_places;
                    f[VOTES_HELD_BY_PLACES] = votes * log_places;
                }
                row.push(f);
            }
            objects.push(row);
        }
        Ok(SceneFeatures {
            objects,
            rules,
            places,
        })
    }

    /// Places every table object (each independently of the others' choices).
    pub fn place(&self, scene: &NamedScene) -> Result<Placement, EvidenceError> {
        let features = self.features(scene, false)?;
        Ok(Placement {
            choices: choices(self.weights, &features),
            rules: features.rules,
        })
    }
}

/// Replaces a receptacle's rule by the hypothesis that separates its examples cleanly
/// (a property value or a size label), and gives an empty receptacle the purpose its
/// name states.
fn describe_decisive_rules(
    rules: &mut [Option<Rule>],
    hypotheses: &[hypotheses::Hypotheses],
    receptacles: &[consor_scene::Receptacle],
) {
    for ((rule, h), r) in rules.iter_mut().zip(hypotheses).zip(receptacles) {
        if r.objects.is_empty() {
            if let Some(p) = hypotheses::purpose(h) {
                *rule = Some(Rule {
                    attribute: None,
                    description: p,
                });
            }
        } else if let Some(fact) = hypotheses::decisive(h, r.objects.len()) {
            let attribute = rule.as_ref().and_then(|x| x.attribute);
            *rule = Some(Rule {
                attribute,
                description: fact.describe(),
            });
        }
    }
}

/// Each table object's most probable place under `weights`, and in it the most probable
/// receptacle; the runner-up is the best receptacle of the next place. Probabilities
/// are recalibrated by the weights' [`Calibration`] (the runner-up's scaled with the
/// rest).
pub fn choices(weights: &Weights, features: &SceneFeatures) -> Vec<Choice> {
    let places = place_count(features);
    raw_choices(weights, features)
        .into_iter()
        .map(|c| {
            let empty = features.objects[0][c.receptacle][HOLDS] == 0.0;
            let p = weights.calibration.apply(c.probability, places, empty);
            let rest = if c.probability < 1.0 {
                (1.0 - p) / (1.0 - c.probability)
            } else {
                0.0
            };
            Choice {
                receptacle: c.receptacle,
                probability: p,
                runner_up: c.runner_up.map(|(r, q)| (r, (q * rest).min(1.0 - p))),
            }
        })
        .collect()
}

/// The scene's number of distinct places.
pub fn place_count(features: &SceneFeatures) -> usize {
    let mut p = features.places.clone();
    p.sort_unstable();
    p.dedup();
    p.len()
}

/// [`choices`] before recalibration.
pub fn raw_choices(weights: &Weights, features: &SceneFeatures) -> Vec<Choice> {
    features
        .objects
        .iter()
        .map(|row| {
            let scores: Vec<f64> = row.iter().map(|f| weights.score(f)).collect();
            let p = softmax(&scores);
            // Per place: its probability and its most probable receptacle.
            let mut places: Vec<(usize, f64, usize)> = Vec::new();
            for (r, (&place, &pr)) in features.places.iter().zip(&p).enumerate() {
                match places.iter_mut().find(|x| x.0 == place) {
                    Some(x) => {
                        x.1 += pr;
                        if pr > p[x.2] {
                            x.2 = r;
                        }
                    }
                    None => places.push((place, pr, r)),
                }
            }
            places.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.2.cmp(&b.2)));
            Choice {
                receptacle: places[0].2,
                probability: places[0].1.min(1.0),
                runner_up: places.get(1).map(|x| (x.2, x.1)),
            }
        })
        .collect()
}
