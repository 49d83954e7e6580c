//! From a scene with free-text names to the open-vocabulary model's input, without the
//! ML framework.
//!
//! Tokens: every placed object (receptacle by receptacle), every table object, then
//! every receptacle, each `[embedding of its name ; role one-hot]`. Token pairs
//! carry [`RELATION_DIM`] relations and each (table object, receptacle) pair
//! [`PAIR_DIM`] features, all computable for any names and none a threshold of the
//! benchmark generator. Nothing here reads a goal: answers travel beside the input
//! (training only).

use consor_knowledge::open::Similarity;
use consor_knowledge::open::Vocabulary;
use consor_knowledge::receptacle_affinity::ReceptacleAffinity;
use consor_knowledge::KnowledgeError;
use consor_scene::NamedScene;
use std::sync::Arc;

/// Roles of a token, one-hot after its embedding: placed object, table object,
/// receptacle. A token is `embedding + ROLES` wide.
pub const ROLES: usize = 3;
/// The similarities of two objects the model reads. WordNet Wu–Palmer and the
/// retail and affordance similarities of inferred labels are left out: exact in
/// synthetic scenes made from WordNet and the benchmark's labels, noisy for the names
/// people use, and trusted too much. Measured on household-dev (the development set;
/// 4,000 training scenes, 8 epochs, no fine-tuning): all six similarities 76.4 % macro
/// (8,000 scenes, 12 epochs), without Wu–Palmer 81.6 %, without the three 82.9 %.
/// So a name needs only its embedding (no WordNet sense, no inferred labels).
pub const MODEL_SIMILARITIES: [Similarity; 3] = [
    Similarity::Embedding,
    Similarity::Words,
    Similarity::EmbeddingAndWords,
];
/// Relations of a token pair: embedding cosine, shared words, membership (same
/// receptacle, or object in receptacle), receptacle-name affinity, whether that
/// affinity is defined, object–object pair, object–receptacle pair, same token.
pub const RELATION_DIM: usize = 8;
/// Per similarity of [`MODEL_SIMILARITIES`]: the best and mean similarity to the
/// receptacle's placed objects, whether it is the best receptacle, the gap to the best
/// receptacle, the scene's coherence under the similarity and that coherence when the
/// receptacle is the best.
const PER_SIMILARITY: usize = 6;
/// Features of a (table object, receptacle) pair: [`PER_SIMILARITY`] for each
/// similarity, then the cosine and shared words to the receptacle's name, the
/// receptacle-name affinity and whether it is defined, whether the receptacle is empty,
/// and ln(1 + objects in it).
pub const PAIR_DIM: usize = PER_SIMILARITY * MODEL_SIMILARITIES.len() + 6;

/// One scene as the open model's input.
#[derive(Debug, Clone)]
pub struct OpenEncoded {
    /// Number of tokens.
    pub len: usize,
    /// Width of a token: the embedding's width + [`ROLES`].
    pub token_dim: usize,
    /// `len × token_dim` token features.
    pub features: Vec<f32>,
    /// `len × len × RELATION_DIM` pair relations.
    pub relations: Vec<f32>,
    /// Token of each table object, in table order.
    pub table_tokens: Vec<usize>,
    /// Token of each receptacle, in receptacle order.
    pub receptacle_tokens: Vec<usize>,
    /// `table × receptacles × PAIR_DIM` features.
    pub pairs: Vec<f32>,
    /// Per table object, the receptacles that are right (training only).
    pub answers: Option<Vec<Vec<usize>>>,
}

impl OpenEncoded {
    /// Number of receptacles.
    pub fn receptacles(&self) -> usize {
        self.receptacle_tokens.len()
    }
}

/// Shared words of two names (Jaccard of their lower-cased word sets).
fn shared_words(a: &str, b: &str) -> f64 {
    let words = |s: &str| {
        consor_knowledge::name_words(s)
            .into_iter()
            .filter(|w| !w.chars().all(|c| c.is_ascii_digit()))
            .collect()
    };
    consor_knowledge::jaccard(&words(a), &words(b))
}

/// Builds model inputs from the shipped knowledge.
pub struct OpenEncoder<'a> {
    /// Descriptions of names.
    pub vocabulary: &'a Vocabulary,
    /// Object ↔ receptacle-name affinity from the Housekeep votes.
    pub affinity: &'a ReceptacleAffinity,
}

impl OpenEncoder<'_> {
    /// Encodes `scene`; `answers` (per table object, the right receptacles) rides along.
    pub fn encode(
        &self,
        scene: &NamedScene,
        answers: Option<Vec<Vec<usize>>>,
    ) -> Result<OpenEncoded, KnowledgeError> {
        let receptacles = scene.receptacles();
        let placed = scene.placed();
        let table: Vec<&str> = scene.table().iter().map(String::as_str).collect();
        let object_names = scene.placed_then_table();
        let vectors = self.vocabulary.embed(&object_names)?;
        let receptacle_names: Vec<&str> = receptacles.iter().map(|r| r.name.as_str()).collect();
        let receptacle_vectors = self.vocabulary.embed(&receptacle_names)?;
        let (n_placed, n_objects, k) = (placed.len(), object_names.len(), receptacles.len());
        let n = n_objects + k;
        let tables = Tables {
            n_placed,
            n_objects,
            receptacle_of: placed.iter().map(|(r, _)| *r).collect(),
            sims: object_similarities(&object_names, &vectors),
            affinity: self.affinities(&object_names, &vectors, &receptacle_names),
            name_cos: vectors
                .iter()
                .map(|v| {
                    receptacle_vectors
                        .iter()
                        .map(|r| f64::from(consor_embed::cosine(v, r)))
                        .collect()
                })
                .collect(),
            name_words: object_names
                .iter()
                .map(|o| {
                    receptacle_names
                        .iter()
                        .map(|r| shared_words(o, r))
                        .collect()
                })
                .collect(),
            counts: receptacles.iter().map(|r| r.objects.len()).collect(),
        };
        let dim = self.vocabulary.model().dim();
        let token_dim = dim + ROLES;
        let mut features = vec![0f32; n * token_dim];
        for i in 0..n {
            let row = &mut features[i * token_dim..(i + 1) * token_dim];
            let (vector, role): (&[f32], usize) = if i < n_placed {
                (&vectors[i], 0)
            } else if i < n_objects {
                (&vectors[i], 1)
            } else {
                (&receptacle_vectors[i - n_objects], 2)
            };
            row[..dim].copy_from_slice(&vector[..dim]);
            row[dim + role] = 1.0;
        }
        let relations = tables.relations(&receptacle_vectors, &receptacle_names);
        let pairs = tables.pairs(table.len());
        Ok(OpenEncoded {
            len: n,
            token_dim,
            features,
            relations,
            table_tokens: (n_placed..n_objects).collect(),
            receptacle_tokens: (n_objects..n).collect(),
            pairs,
            answers,
        })
    }
}

/// Similarities of one scene's objects and receptacles, computed once for the
/// relations and the pair features.
struct Tables {
    /// Placed objects come first, then the table's.
    n_placed: usize,
    n_objects: usize,
    /// Each placed object's receptacle.
    receptacle_of: Vec<usize>,
    /// Object–object similarities, `n_objects²` per similarity of
    /// [`MODEL_SIMILARITIES`].
    sims: Vec<Vec<f64>>,
    /// Object × receptacle crowd-vote affinity (`None` for names not Housekeep's).
    affinity: Vec<Vec<Option<f64>>>,
    /// Object × receptacle name cosine.
    name_cos: Vec<Vec<f64>>,
    /// Object × receptacle shared words.
    name_words: Vec<Vec<f64>>,
    /// Objects in each receptacle.
    counts: Vec<usize>,
}

/// Object–object similarities, one matrix per similarity of MODEL_SIMILARITIES (as
/// `Similarity::of` gives them, from the embeddings and names alone; shared words leave
/// numbers out, so `shelf 1` and `shelf 2` share a word).
fn object_similarities(names: &[&str], vectors: &[Arc<[f32]>]) -> Vec<Vec<f64>> {
    let n = names.len();
    let mut sims = vec![vec![0.0; n * n]; MODEL_SIMILARITIES.len()];
    for i in 0..n {
        for j in 0..=i {
            let cos = f64::from(consor_embed::cosine(&vectors[i], &vectors[j]));
            let words = shared_words(names[i], names[j]);
            for (m, v) in sims.iter_mut().zip([cos, words, (cos + words) / 2.0]) {
                m[i * n + j] = v;
                m[j * n + i] = v;
            }
        }
    }
    sims
}

impl OpenEncoder<'_> {
    /// Object (row) × receptacle affinity, own name left out so that an annotated
    /// category's own votes never decide (as in training, where they are the answer).
    fn affinities(
        &self,
        object_names: &[&str],
        vectors: &[Arc<[f32]>],
        receptacle_names: &[&str],
    ) -> Vec<Vec<Option<f64>>> {
        vectors
            .iter()
            .zip(object_names)
            .map(|(v, name)| {
                receptacle_names
                    .iter()
                    .map(|r| self.affinity.affinity(v, r, Some(name)))
                    .collect()
            })
            .collect()
    }
}

impl Tables {
    fn receptacle_of(&self, i: usize) -> Option<usize> {
        (i < self.n_placed).then(|| self.receptacle_of[i])
    }

    /// The `n × n × RELATION_DIM` relations of every pair of tokens.
    fn relations(&self, receptacle_vectors: &[Arc<[f32]>], receptacle_names: &[&str]) -> Vec<f32> {
        let (embedding, words) = (0, 1);
        let n_objects = self.n_objects;
        let n = n_objects + receptacle_names.len();
        let mut relations = vec![0f32; n * n * RELATION_DIM];
        for i in 0..n {
            for j in 0..n {
                let cell = &mut relations[(i * n + j) * RELATION_DIM..][..RELATION_DIM];
                cell[7] = f32::from(u8::from(i == j));
                match (i < n_objects, j < n_objects) {
                    (true, true) => {
                        cell[0] = self.sims[embedding][i * n_objects + j] as f32;
                        cell[1] = self.sims[words][i * n_objects + j] as f32;
                        cell[2] = f32::from(u8::from(
                            self.receptacle_of(i).is_some()
                                && self.receptacle_of(i) == self.receptacle_of(j),
                        ));
                        cell[5] = 1.0;
                    }
                    (true, false) | (false, true) => {
                        let (o, r) = if i < n_objects {
                            (i, j - n_objects)
                        } else {
                            (j, i - n_objects)
                        };
                        cell[0] = self.name_cos[o][r] as f32;
                        cell[1] = self.name_words[o][r] as f32;
                        cell[2] = f32::from(u8::from(self.receptacle_of(o) == Some(r)));
                        if let Some(a) = self.affinity[o][r] {
                            cell[3] = a as f32;
                            cell[4] = 1.0;
                        }
                        cell[6] = 1.0;
                    }
                    (false, false) => {
                        let (a, b) = (i - n_objects, j - n_objects);
                        cell[0] =
                            consor_embed::cosine(&receptacle_vectors[a], &receptacle_vectors[b]);
                        cell[1] = shared_words(receptacle_names[a], receptacle_names[b]) as f32;
                    }
                }
            }
        }
        relations
    }

    /// Per similarity: the scene's leave-one-out coherence over the placed objects.
    fn coherence(&self) -> Vec<f64> {
        let (n_placed, n_objects) = (self.n_placed, self.n_objects);
        self.sims
            .iter()
            .map(|m| {
                let (mut right, mut counted) = (0usize, 0usize);
                for i in 0..n_placed {
                    let (mut own, mut other) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
                    for j in 0..n_placed {
                        if j == i {
                            continue;
                        }
                        let x = m[i * n_objects + j];
                        if self.receptacle_of[j] == self.receptacle_of[i] {
                            own = own.max(x);
                        } else {
                            other = other.max(x);
                        }
                    }
                    if own.is_finite() && other.is_finite() {
                        counted += 1;
                        right += usize::from(own > other);
                    }
                }
                if counted == 0 {
                    0.0
                } else {
                    right as f64 / counted as f64
                }
            })
            .collect()
    }

    /// The `table × receptacles × PAIR_DIM` features of each table object against each
    /// receptacle.
    fn pairs(&self, table: usize) -> Vec<f32> {
        let k = self.counts.len();
        let coherence = self.coherence();
        let mut pairs = vec![0f32; table * k * PAIR_DIM];
        for t in 0..table {
            let o = self.n_placed + t;
            for (s, m) in self.sims.iter().enumerate() {
                let mut best = vec![f64::NEG_INFINITY; k];
                let mut sum = vec![0.0; k];
                for (p, r) in self.receptacle_of.iter().enumerate() {
                    let x = m[o * self.n_objects + p];
                    best[*r] = best[*r].max(x);
                    sum[*r] += x;
                }
                let top = best.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let winner = best
                    .iter()
                    .enumerate()
                    .filter(|(_, b)| b.is_finite())
                    .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0)))
                    .map(|(r, _)| r);
                for r in 0..k {
                    let cell =
                        &mut pairs[(t * k + r) * PAIR_DIM + s * PER_SIMILARITY..][..PER_SIMILARITY];
                    if best[r].is_finite() {
                        cell[0] = best[r] as f32;
                        cell[1] = (sum[r] / self.counts[r] as f64) as f32;
                        cell[3] = (best[r] - top) as f32;
                    } else {
                        cell[3] = -1.0;
                    }
                    let is_best = winner == Some(r);
                    cell[2] = f32::from(u8::from(is_best));
                    cell[4] = coherence[s] as f32;
                    cell[5] = if is_best { coherence[s] as f32 } else { 0.0 };
                }
            }
            for r in 0..k {
                let cell =
                    &mut pairs[(t * k + r) * PAIR_DIM + PER_SIMILARITY * self.sims.len()..][..6];
                cell[0] = self.name_cos[o][r] as f32;
                cell[1] = self.name_words[o][r] as f32;
                if let Some(a) = self.affinity[o][r] {
                    cell[2] = a as f32;
                    cell[3] = 1.0;
                }
                cell[4] = f32::from(u8::from(self.counts[r] == 0));
                cell[5] = (1.0 + self.counts[r] as f32).ln();
            }
        }
        pairs
    }
}
