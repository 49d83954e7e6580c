//! Examples-first placement: where a table object goes is decided by the objects
//! already in each receptacle whenever they discriminate, by their likeness and by
//! the rules they share; receptacle names and the Housekeep crowd votes are a prior
//! that counts as far as the examples leave the choice open.
//!
//! For table object `o` and receptacle `r`,
//! `P(r | o, scene) ∝ exp(w · f(o, r))`: a conditional logit over the scene's
//! receptacles whose features ([`Feature`]) are the example evidence (the two most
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
pub mod features;
pub mod fit;
pub mod hypotheses;
pub mod memory;
pub mod rules;
mod weights;

use consor_knowledge::open::Vocabulary;
use consor_knowledge::receptacle_affinity::ReceptacleAffinity;
use consor_knowledge::{softmax, KnowledgeError};
pub use consor_scene::placing::Choice;
use consor_scene::placing::{PlaceScene, Score};
use consor_scene::{KeyStyle, NamedScene};
use std::collections::HashMap;
use std::sync::Arc;

pub use features::{Feature, FeatureMask, Features, N_FEATURES, VOTE_SHARE_FLOOR};
pub use rules::Rule;
pub use weights::{log_places, Calibration, FeatureSet, FittedWeights, Weights};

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
    /// Today's scene and the home's memory do not make a scene.
    #[error("the home's memory does not fit today's scene: {0}")]
    Memory(String),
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

/// A scene placed: each table object's choice and each receptacle's rule.
#[derive(Debug, Clone)]
pub struct EvidencePlacement {
    /// In table order.
    pub choices: Vec<Choice>,
    /// Per receptacle (`None` when empty).
    pub rules: Vec<Option<Rule>>,
}

/// The evidence placement with its knowledge and weights ([`EvidencePlacer::new`]).
pub struct EvidencePlacer<'a> {
    /// Names' embeddings and descriptions.
    vocabulary: &'a Vocabulary,
    /// The Housekeep crowd votes.
    affinity: &'a ReceptacleAffinity,
    /// The fitted weights.
    weights: &'a Weights,
    /// Crowd votes of a category named like the object do not count (how an
    /// evaluation on Housekeep's own categories stays honest); false when placing.
    leave_own_category_out: bool,
}

impl<'a> EvidencePlacer<'a> {
    /// The evidence placement with `weights` (the shipped ones: [`Weights::shipped`]),
    /// as it places: every crowd vote counts.
    pub fn new(
        vocabulary: &'a Vocabulary,
        affinity: &'a ReceptacleAffinity,
        weights: &'a Weights,
    ) -> EvidencePlacer<'a> {
        EvidencePlacer {
            vocabulary,
            affinity,
            weights,
            leave_own_category_out: false,
        }
    }

    /// As an evaluation on Housekeep's own categories places: crowd votes of a category
    /// named like the object do not count.
    pub fn leaving_own_category_out(self) -> EvidencePlacer<'a> {
        EvidencePlacer {
            leave_own_category_out: true,
            ..self
        }
    }

    /// Its weights.
    pub fn weights(&self) -> &'a Weights {
        self.weights
    }

    /// Its vocabulary.
    pub fn vocabulary(&self) -> &'a Vocabulary {
        self.vocabulary
    }
}

impl PlaceScene for EvidencePlacer<'_> {
    type Error = EvidenceError;

    /// Probabilities, recalibrated ([`Calibration`]).
    fn score(&self) -> Score {
        Score::Probability
    }

    fn place(&self, scene: &NamedScene) -> Result<Vec<Choice>, EvidenceError> {
        let features = self.features(scene, self.leave_own_category_out)?;
        Ok(choices(self.weights, &features))
    }
}

fn cosine(a: &[f32], b: &[f32]) -> f64 {
    f64::from(consor_embed::cosine(a, b))
}

/// Per receptacle, the log of the voters' share for it (`None` where the votes do not
/// know it) plus [`VOTE_SHARE_FLOOR`]; a receptacle they do not know takes the mean
/// share of those they know (they say nothing of it), and a scene of none they know is
/// all 0 ([`Feature::VotesLogShare`]).
fn log_vote_shares(shares: &[Option<f64>]) -> Vec<f64> {
    let known: Vec<f64> = shares.iter().flatten().copied().collect();
    if known.is_empty() {
        return vec![0.0; shares.len()];
    }
    let mean = known.iter().sum::<f64>() / known.len() as f64;
    shares
        .iter()
        .map(|s| (s.unwrap_or(mean) + VOTE_SHARE_FLOOR).ln())
        .collect()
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
        let centroids = Centroids::of(receptacles, vector, dim);
        let facts = SceneFacts::of(self.vocabulary, scene)?;
        let hypotheses = facts.hypotheses(receptacles);
        let rules = decided_rules(self.vocabulary, scene, &hypotheses)?;
        let places = self.places(receptacles);
        let log_places = log_places(place_count_of(&places));
        let mut objects = Vec::with_capacity(scene.table().len());
        for object in scene.table() {
            let v = vector(object);
            let exclude = leave_own_category_out.then_some(object.as_str());
            let pair = Pair {
                object,
                vector: v,
                centred: v
                    .iter()
                    .zip(&centroids.mean)
                    .map(|(x, m)| f64::from(*x) - m)
                    .collect(),
                voters: self.affinity.voters(v, exclude),
                facts: &facts.of[object.as_str()],
                description: &facts.descriptions[object.as_str()],
            };
            let shares: Vec<Option<f64>> = receptacles
                .iter()
                .map(|r| self.affinity.affinity_of(&pair.voters, &r.name))
                .collect();
            let log_shares = log_vote_shares(&shares);
            let row = receptacles
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    let name = if named {
                        cosine(v, vector(&r.name))
                    } else {
                        0.0
                    };
                    let votes = shares[i].unwrap_or(0.0);
                    let prior = Prior {
                        name,
                        votes,
                        log_places,
                    };
                    if r.objects.is_empty() {
                        empty_features(&pair, &hypotheses[i], prior, centroids.occupied > 0)
                    } else {
                        let examples = Examples {
                            receptacle: r,
                            centred: &centroids.centred[i],
                            occupied: centroids.occupied,
                            rule: rules[i].as_ref(),
                            hypotheses: &hypotheses[i],
                        };
                        held_features(&pair, &examples, vector, prior)
                    }
                })
                .zip(&log_shares)
                .map(|(mut f, &s)| {
                    f[Feature::VotesLogShare] = s;
                    f
                })
                .collect();
            objects.push(covered(row));
        }
        Ok(SceneFeatures {
            objects,
            rules,
            places,
        })
    }

    /// Each receptacle's place: receptacles named as the same kind in the same room
    /// share one ([`SceneFeatures::places`]).
    fn places(&self, receptacles: &[consor_scene::Receptacle]) -> Vec<usize> {
        let mut kinds: Vec<(Option<String>, String)> = Vec::new();
        receptacles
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
            .collect()
    }

    /// Places every table object (each independently of the others' choices), with
    /// each receptacle's rule.
    pub fn place_with_rules(&self, scene: &NamedScene) -> Result<EvidencePlacement, EvidenceError> {
        let features = self.features(scene, self.leave_own_category_out)?;
        Ok(EvidencePlacement {
            choices: choices(self.weights, &features),
            rules: features.rules,
        })
    }
}

/// The receptacles' centroids for the contrast feature.
struct Centroids {
    /// The mean of every placed object.
    mean: Vec<f64>,
    /// Each receptacle's centroid less [`Centroids::mean`].
    centred: Vec<Vec<f64>>,
    /// Receptacles that hold something.
    occupied: usize,
}

impl Centroids {
    fn of<'v>(
        receptacles: &[consor_scene::Receptacle],
        vector: impl Fn(&str) -> &'v [f32],
        dim: usize,
    ) -> Centroids {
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
        Centroids {
            centred: centroids
                .iter()
                .map(|c| c.iter().zip(&all).map(|(x, m)| x - m).collect())
                .collect(),
            mean: all,
            occupied: receptacles.iter().filter(|r| !r.objects.is_empty()).count(),
        }
    }
}

/// Every object's description and the facts the rule hypotheses read from it.
struct SceneFacts<'s> {
    descriptions: HashMap<&'s str, consor_knowledge::open::Description>,
    of: HashMap<&'s str, Vec<(hypotheses::Fact, f64)>>,
}

impl<'s> SceneFacts<'s> {
    fn of(vocabulary: &Vocabulary, scene: &'s NamedScene) -> Result<Self, EvidenceError> {
        let object_names: Vec<&str> = scene.objects().iter().map(String::as_str).collect();
        let descriptions: HashMap<&str, consor_knowledge::open::Description> = object_names
            .iter()
            .copied()
            .zip(vocabulary.describe(&object_names)?)
            .collect();
        let of = descriptions
            .iter()
            .map(|(n, d)| (*n, hypotheses::facts(d)))
            .collect();
        Ok(SceneFacts { descriptions, of })
    }

    /// Each receptacle's candidate rules, from the facts of its examples.
    fn hypotheses(&self, receptacles: &[consor_scene::Receptacle]) -> Vec<hypotheses::Hypotheses> {
        let placed_facts: Vec<Vec<&[(hypotheses::Fact, f64)]>> = receptacles
            .iter()
            .map(|r| r.objects.iter().map(|o| &self.of[o.as_str()][..]).collect())
            .collect();
        let receptacle_names: Vec<&str> = receptacles.iter().map(|r| r.name.as_str()).collect();
        hypotheses::hypotheses(&placed_facts, &receptacle_names)
    }
}

/// A table object with what every receptacle's features read of it.
struct Pair<'p> {
    object: &'p str,
    vector: &'p [f32],
    /// Its embedding less the mean of every placed object.
    centred: Vec<f64>,
    voters: consor_knowledge::receptacle_affinity::Voters,
    facts: &'p [(hypotheses::Fact, f64)],
    description: &'p consor_knowledge::open::Description,
}

/// The prior of one (object, receptacle) pair.
#[derive(Clone, Copy)]
struct Prior {
    /// Cosine of the object to the receptacle's name (0 for numbered receptacles).
    name: f64,
    /// The crowd votes' affinity.
    votes: f64,
    /// Log of the scene's number of places.
    log_places: f64,
}

/// A receptacle that holds examples.
struct Examples<'e> {
    receptacle: &'e consor_scene::Receptacle,
    centred: &'e [f64],
    occupied: usize,
    rule: Option<&'e Rule>,
    hypotheses: &'e hypotheses::Hypotheses,
}

/// An object's row with each empty receptacle told how well the receptacles with
/// examples, and their rules, already cover the object ([`Feature::EmptyCoveredByExamples`],
/// [`Feature::EmptyCoveredByRules`]), and
/// each receptacle with examples how well an empty one's purpose fits it
/// ([`Feature::PurposeElsewhere`]).
fn covered(mut row: Vec<Features>) -> Vec<Features> {
    use Feature::*;
    let held = row.iter().filter(|f| f[Holds] == 1.0);
    let (examples, rules) = held.fold((0.0f64, 0.0f64), |(e, r), f| {
        let rule = f[WordRule]
            .max(f[PropertyRule])
            .max(f[KindRule])
            .max(f[AttributeRule]);
        (e.max(f[TopTwo]), r.max(rule))
    });
    let purpose = row
        .iter()
        .filter(|f| f[Holds] == 0.0)
        .map(|f| f[Purpose])
        .fold(0.0f64, f64::max);
    for f in row.iter_mut() {
        if f[Holds] == 0.0 {
            f[EmptyCoveredByExamples] = examples;
            f[EmptyCoveredByRules] = rules;
        } else {
            f[PurposeElsewhere] = purpose;
        }
    }
    row
}

/// The features of an object against an empty receptacle: its prior and purpose.
fn empty_features(
    pair: &Pair,
    hypotheses: &hypotheses::Hypotheses,
    prior: Prior,
    examples_elsewhere: bool,
) -> Features {
    use Feature::*;
    let mut f = Features::default();
    f[NameEmpty] = prior.name;
    f[VotesEmpty] = prior.votes;
    f[NameEmptyByPlaces] = prior.name * prior.log_places;
    f[VotesEmptyByPlaces] = prior.votes * prior.log_places;
    f[Purpose] = hypotheses::fit_purpose(hypotheses, pair.description, pair.facts);
    // What it competes with is the examples: in a scene of empty receptacles it is one
    // name among others.
    f[EmptyWithPurpose] = if hypotheses.purposes.is_empty() || !examples_elsewhere {
        0.0
    } else {
        1.0
    };
    f
}

/// The features of an object against a receptacle with examples: the examples'
/// evidence, the rules they share and the prior.
fn held_features<'v>(
    pair: &Pair,
    examples: &Examples,
    vector: impl Fn(&str) -> &'v [f32],
    prior: Prior,
) -> Features {
    use Feature::*;
    let mut f = Features::default();
    f[WordRule] = hypotheses::fit(examples.hypotheses, pair.facts, hypotheses::Family::Word);
    f[PropertyRule] = hypotheses::fit(
        examples.hypotheses,
        pair.facts,
        hypotheses::Family::Property,
    );
    f[KindRule] = hypotheses::fit(examples.hypotheses, pair.facts, hypotheses::Family::Kind);
    let mut sims: Vec<f64> = examples
        .receptacle
        .objects
        .iter()
        .map(|o| cosine(pair.vector, vector(o)))
        .collect();
    sims.sort_by(|a, b| b.total_cmp(a));
    f[Holds] = 1.0;
    f[TopTwo] = sims.iter().take(2).sum::<f64>() / sims.len().min(2) as f64;
    f[Contrast] = if examples.occupied > 1 {
        cosine_any(&pair.centred, examples.centred)
    } else {
        0.0
    };
    if let Some((d, value)) = examples.rule.and_then(|x| x.attribute) {
        f[AttributeRule] = match attributes::value(pair.object, d) {
            Some(x) if x == value => 1.0,
            Some(_) => -1.0,
            None => 0.0,
        };
    }
    f[NameHeld] = prior.name;
    f[VotesHeld] = prior.votes;
    f[HoldsByPlaces] = prior.log_places;
    f[NameHeldByPlaces] = prior.name * prior.log_places;
    f[VotesHeldByPlaces] = prior.votes * prior.log_places;
    f
}

/// Each receptacle's rule as placement shows it (`None` when empty and its name states
/// no purpose): what [`rules::rules`] reads off the examples, with the kind or property
/// that separates them cleanly in its place. Every answer shows this one rule for a
/// receptacle, in a scene and in a home's memory alike.
pub fn scene_rules(
    vocabulary: &Vocabulary,
    scene: &NamedScene,
) -> Result<Vec<Option<Rule>>, EvidenceError> {
    let facts = SceneFacts::of(vocabulary, scene)?;
    let hypotheses = facts.hypotheses(scene.receptacles());
    decided_rules(vocabulary, scene, &hypotheses)
}

fn decided_rules(
    vocabulary: &Vocabulary,
    scene: &NamedScene,
    hypotheses: &[hypotheses::Hypotheses],
) -> Result<Vec<Option<Rule>>, EvidenceError> {
    let mut rules = rules::rules(vocabulary, scene)?;
    describe_decisive_rules(&mut rules, hypotheses, scene.receptacles());
    Ok(rules)
}

/// Replaces a receptacle's rule by the hypothesis that separates its examples cleanly
/// (the kind of thing they are; else, unless WordNet already names their kind, a
/// property value or a size label), and gives an empty receptacle the purpose its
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
                    fact: None,
                    kind_of_thing: false,
                });
            }
            continue;
        }
        let Some(fact) = hypotheses::decisive(h, r.objects.len()) else {
            continue;
        };
        let named_kind = rule.as_ref().is_some_and(|x| x.kind_of_thing);
        if named_kind && !fact.is_kind() {
            continue;
        }
        let attribute = rule.as_ref().and_then(|x| x.attribute);
        *rule = Some(Rule {
            attribute,
            description: fact.describe(),
            kind_of_thing: fact.is_kind(),
            fact: Some(fact),
        });
    }
}

/// Each table object's most probable place under `weights`, and in it the most probable
/// receptacle; the runner-up is the best receptacle of the next place. Probabilities
/// are recalibrated by the weights' [`Calibration`] (the runner-up's scaled with the
/// rest).
pub fn choices(weights: &Weights, features: &SceneFeatures) -> Vec<Choice> {
    calibrated(weights, features, raw_choices(weights, features))
}

/// Raw choices recalibrated by the weights' [`Calibration`].
fn calibrated(weights: &Weights, features: &SceneFeatures, raw: Vec<Choice>) -> Vec<Choice> {
    raw.into_iter()
        .map(|c| recalibrated(&weights.calibration, features, c))
        .collect()
}

/// One raw choice recalibrated by `calibration` (the runner-up's probability scaled
/// with the rest).
pub fn recalibrated(calibration: &Calibration, features: &SceneFeatures, c: Choice) -> Choice {
    let empty = features.objects[0][c.receptacle][Feature::Holds] == 0.0;
    let p = calibration.apply(c.score, place_count(features), empty);
    let rest = if c.score < 1.0 {
        (1.0 - p) / (1.0 - c.score)
    } else {
        0.0
    };
    Choice {
        receptacle: c.receptacle,
        score: p,
        runner_up: c.runner_up.map(|(r, q)| (r, (q * rest).min(1.0 - p))),
        because: None,
    }
}

/// The scene's number of distinct places.
pub fn place_count(features: &SceneFeatures) -> usize {
    place_count_of(&features.places)
}

fn place_count_of(places: &[usize]) -> usize {
    let mut p = places.to_vec();
    p.sort_unstable();
    p.dedup();
    p.len()
}

/// [`choices`] before recalibration.
pub fn raw_choices(weights: &Weights, features: &SceneFeatures) -> Vec<Choice> {
    raw_choices_with(weights, features, None)
}

/// [`raw_choices`] with `extra[t][r]` added to the logit of table object `t` in
/// receptacle `r` (what a home's memory adds, [`memory`]).
pub fn raw_choices_with(
    weights: &Weights,
    features: &SceneFeatures,
    extra: Option<&[Vec<f64>]>,
) -> Vec<Choice> {
    features
        .objects
        .iter()
        .enumerate()
        .map(|(t, row)| {
            let scores: Vec<f64> = row
                .iter()
                .enumerate()
                .map(|(r, f)| weights.score(f) + extra.map_or(0.0, |e| e[t][r]))
                .collect();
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
                score: places[0].1.min(1.0),
                runner_up: places.get(1).map(|x| (x.2, x.1)),
                because: None,
            }
        })
        .collect()
}
