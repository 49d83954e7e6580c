//! Knowledge for any name: what consor knows, or infers, about "Folgers instant
//! coffee" or "dark purple socks".
//!
//! A known object (one of the 67 AI2-THOR categories) keeps its exact knowledge. For
//! any other name, [`Vocabulary::describe`] finds
//! - its MiniLM embedding (`consor-embed`) and the three nearest known objects,
//! - its WordNet sense ([`Lexicon::resolve`]) and hypernym path,
//! - a retail category and the six affordances, inferred from the nearest known
//!   objects (embedding cosine blended with Wu–Palmer similarity of the senses) and,
//!   for the retail category, a zero-shot match of the name against the retail
//!   category names. Each label has a confidence; below the threshold chosen on held-out
//!   known objects ([`Thresholds`], one pair per embedding) it is unknown.

pub use crate::name_similarity::Similarity;
use crate::{softmax, Knowledge, KnowledgeError, Lexicon, ObjectId};
pub use consor_embed::{
    choose as choose_embedding, mpnet_dir, selected as selected_embedding, EmbeddingModel, Selected,
};
use consor_embed::{cosine, CachedEmbedder};
use std::sync::{Arc, OnceLock};

/// Embeddings of [`anchor_texts`] and the Housekeep categories by each model, made by
/// `tools/convert-minilm`'s `embed-anchors`, so that a process need not embed 350
/// names before describing its first one.
const ANCHOR_EMBEDDINGS_MINILM: &[u8] =
    include_bytes!("../../../data/anchor-embeddings.safetensors");
const ANCHOR_EMBEDDINGS_MPNET: &[u8] =
    include_bytes!("../../../data/anchor-embeddings-mpnet.safetensors");

/// The shipped file of anchor embeddings made by `model`, as its path in the repository
/// and its bytes.
pub fn anchor_embeddings_file(model: EmbeddingModel) -> (&'static str, &'static [u8]) {
    match model {
        EmbeddingModel::MiniLm => (
            "data/anchor-embeddings.safetensors",
            ANCHOR_EMBEDDINGS_MINILM,
        ),
        EmbeddingModel::MpNet => (
            "data/anchor-embeddings-mpnet.safetensors",
            ANCHOR_EMBEDDINGS_MPNET,
        ),
    }
}

/// The texts whose embeddings every description compares with: the known objects'
/// display names (in [`Knowledge::objects`] order), then the name of each retail node
/// (in the order of [`retail_nodes`]).
pub fn anchor_texts(knowledge: &Knowledge) -> Vec<String> {
    let mut texts: Vec<String> = knowledge
        .objects()
        .iter()
        .map(|o| o.display_name.clone())
        .collect();
    texts.extend(
        retail_nodes(knowledge)
            .iter()
            .map(|n| n.last().cloned().unwrap_or_default()),
    );
    texts
}

/// Every retail path prefix below the root, in first-seen order.
fn retail_nodes(knowledge: &Knowledge) -> Vec<Vec<String>> {
    let mut nodes: Vec<Vec<String>> = Vec::new();
    for path in knowledge.objects().iter().flat_map(|o| &o.retail_paths) {
        for d in 2..=path.len() {
            let node = path[1..d].to_vec();
            if !nodes.contains(&node) {
                nodes.push(node);
            }
        }
    }
    nodes
}

/// The shipped embeddings of `texts` by `model` ([`anchor_embeddings_file`]: the
/// anchor texts and the Housekeep categories), if the file holds every one of them
/// (else they are computed at run time; a test keeps the files current).
pub fn shipped_embeddings(model: EmbeddingModel, texts: &[String]) -> Option<Vec<Arc<[f32]>>> {
    let bytes = anchor_embeddings_file(model).1;
    let (_, meta) = safetensors::SafeTensors::read_metadata(bytes).ok()?;
    let listed: Vec<String> = serde_json::from_str(meta.metadata().as_ref()?.get("texts")?).ok()?;
    let file = safetensors::SafeTensors::deserialize(bytes).ok()?;
    let view = file.tensor("embeddings").ok()?;
    let dim = model.dim();
    if view.dtype() != safetensors::Dtype::F32 || view.shape() != [listed.len(), dim] {
        return None;
    }
    let row: std::collections::HashMap<&str, usize> = listed
        .iter()
        .enumerate()
        .map(|(i, t)| (t.as_str(), i))
        .collect();
    let data = view.data();
    texts
        .iter()
        .map(|t| {
            let i = *row.get(t.as_str())?;
            let bytes = &data[i * dim * 4..(i + 1) * dim * 4];
            let v: Vec<f32> = bytes
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            Some(Arc::from(v))
        })
        .collect()
}

/// How labels are inferred for an unknown name. The defaults were chosen by
/// leave-one-group-out over the known objects ([`evaluate_inference`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InferenceSettings {
    /// Neighbours that vote on an inferred label.
    pub neighbours: usize,
    /// Softmax temperature of the neighbour weights.
    pub temperature: f64,
    /// Softmax temperature of the zero-shot match against retail category names.
    pub zero_shot_temperature: f64,
    /// Weight of the zero-shot match beside the neighbour vote for retail categories.
    pub zero_shot_weight: f64,
    /// Weight of the Wu–Palmer neighbour vote beside the embedding one (where the name
    /// has a sense).
    pub wup_weight: f64,
}

impl Default for InferenceSettings {
    fn default() -> Self {
        InferenceSettings {
            neighbours: 3,
            temperature: 0.05,
            zero_shot_temperature: 0.05,
            zero_shot_weight: 0.5,
            wup_weight: 0.7,
        }
    }
}
/// Retail levels inferred below the root (department, aisle, shelf).
const RETAIL_LEVELS: usize = 3;

/// The confidences at or above which inferred labels are reported, per embedding.
/// Chosen by leave-one-group-out over the known objects ([`evaluate_inference`]): the
/// lowest threshold (in steps of 0.05) at which the kept departments are
/// [`RETAIL_TARGET`] right, and the kept affordances of the 38 known objects with
/// affordance labels [`AFFORDANCE_TARGET`] right.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thresholds {
    /// A retail level is reported at this confidence or above.
    pub retail: f64,
    /// An affordance is reported at this confidence or above.
    pub affordance: f64,
}

impl Thresholds {
    /// The thresholds chosen for `embedding` (all-MiniLM-L6-v2: 0.55 and 0.80;
    /// all-mpnet-base-v2: 0.55 and 0.85).
    pub fn of(embedding: EmbeddingModel) -> Thresholds {
        match embedding {
            EmbeddingModel::MiniLm => Thresholds {
                retail: 0.55,
                affordance: 0.8,
            },
            EmbeddingModel::MpNet => Thresholds {
                retail: 0.55,
                affordance: 0.85,
            },
        }
    }
}

/// Where a label comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Provenance {
    /// The known object's own knowledge.
    Known,
    /// Inferred for a name consor does not know.
    Inferred,
}

/// One inferred or known label with its confidence; `value` is `None` ("unknown")
/// when the confidence is below the label's threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct Label<T> {
    /// The label, or `None` when unknown.
    pub value: Option<T>,
    /// The best candidate even when it is below the threshold.
    pub best: T,
    /// Probability of `best` (1 for known labels).
    pub confidence: f64,
}

/// The WordNet sense of a name.
#[derive(Debug, Clone, PartialEq)]
pub struct Sense {
    /// NLTK name, e.g. `sock.n.01`.
    pub synset: String,
    /// Index in [`Lexicon::graph`].
    pub index: usize,
    /// Lexicographer file, e.g. `noun.artifact`.
    pub lexname: &'static str,
    /// The WordNet lemma matched (`instant_coffee`); for a known object, its own synset.
    pub lemma: String,
    /// True when only the head noun matched.
    pub head_noun: bool,
    /// Hypernym path to `entity.n.01`, this synset first.
    pub hypernym_path: Vec<String>,
}

/// Everything consor knows or infers about one name.
#[derive(Debug, Clone)]
pub struct Description {
    /// The name as given.
    pub name: String,
    /// The known object it names, if any.
    pub known: Option<ObjectId>,
    /// Known or inferred labels.
    pub provenance: Provenance,
    /// Unit MiniLM embedding of the name.
    pub embedding: Arc<[f32]>,
    /// WordNet sense, if the name (or its head noun) is a WordNet noun.
    pub sense: Option<Sense>,
    /// The three most similar known objects by embedding cosine, best first.
    pub nearest: Vec<(ObjectId, f32)>,
    /// Retail category path below the root `Object` (known: the first path): `best` is
    /// the whole inferred path, `value` its levels at [`Thresholds::retail`] or above,
    /// `confidence` that of the department (first level).
    pub retail: Label<Vec<String>>,
    /// Confidence of each level of `retail.best`, department first (they multiply down).
    pub retail_confidences: Vec<f64>,
    /// The six affordances, in [`Knowledge::affordance_labels`] order.
    pub affordances: Vec<Label<bool>>,
    /// What the thing is like (size, weight, storage, caffeine, …), one value per
    /// property it has one for ([`crate::properties`]).
    pub properties: Vec<crate::properties::PropertyValue>,
    /// The labels its name carries ("size 2T", "metric"; [`crate::properties::labels`]).
    pub labels: Vec<String>,
}

/// The retail section several described names share (the longest common start of
/// their best retail paths; empty when they share none or there are none), and whether
/// every one is a known object: a section inferred from the nearest known objects is
/// often wrong for the name, so only the known objects' own may be said.
pub fn shared_section<'d>(described: &[&'d Description]) -> (&'d [String], bool) {
    let known = described.iter().all(|d| d.known.is_some());
    let Some(first) = described.first().map(|d| &d.retail.best[..]) else {
        return (&[], known);
    };
    let depth = (0..first.len())
        .take_while(|&k| {
            described[1..]
                .iter()
                .all(|d| d.retail.best.get(k) == first.get(k))
        })
        .count();
    (&first[..depth], known)
}

/// The known objects' embeddings and the retail tree, computed once.
struct Anchors {
    objects: Vec<Arc<[f32]>>,
    /// Synset of each known object in the full noun graph.
    senses: Vec<Option<usize>>,
    /// Every retail prefix below the root, e.g. `["Food"]`, `["Food", "Pantry"]`.
    retail_nodes: Vec<Vec<String>>,
    /// Best cosine of each retail node's subtree names to a name is taken over these.
    retail_embeddings: Vec<Arc<[f32]>>,
}

/// Knowledge for any name: the known objects, WordNet and the embedding model.
pub struct Vocabulary {
    knowledge: &'static Knowledge,
    embedder: CachedEmbedder,
    anchors: OnceLock<Result<Anchors, String>>,
    /// Descriptions already made, per name (a name's knowledge never changes), the
    /// least recently used dropped beyond [`consor_embed::CACHE_CAPACITY`].
    described: std::sync::Mutex<lru::LruCache<String, Description>>,
}

impl std::fmt::Debug for Vocabulary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Vocabulary({} cached embeddings)", self.embedder.len())
    }
}

impl Vocabulary {
    /// The shipped knowledge, WordNet and the process's embedding model
    /// ([`selected_embedding`]).
    pub fn new() -> Result<Vocabulary, KnowledgeError> {
        Vocabulary::over(CachedEmbedder::new().map_err(embed_error)?)
    }

    /// The same with a given embedding model, whatever the process's choice. MPNet's
    /// files must be present ([`consor_embed::mpnet_present`]); the model loads when a
    /// name is in no cache.
    pub fn with_embedding(model: EmbeddingModel) -> Result<Vocabulary, KnowledgeError> {
        if model == EmbeddingModel::MpNet {
            consor_embed::mpnet_present().map_err(embed_error)?;
        }
        Vocabulary::over(CachedEmbedder::of_model(
            model,
            consor_embed::CACHE_CAPACITY,
        ))
    }

    /// The same with `model` loaded now and no name cache on disk: every name is new
    /// to it once (what the name benchmark measures).
    pub fn without_name_cache(model: EmbeddingModel) -> Result<Vocabulary, KnowledgeError> {
        let embedder = consor_embed::shared_model(model).map_err(embed_error)?;
        Vocabulary::over(CachedEmbedder::in_memory(
            embedder,
            consor_embed::CACHE_CAPACITY,
        ))
    }

    fn over(embedder: CachedEmbedder) -> Result<Vocabulary, KnowledgeError> {
        Ok(Vocabulary {
            knowledge: Knowledge::builtin(),
            embedder,
            anchors: OnceLock::new(),
            described: std::sync::Mutex::new(lru::LruCache::new(
                std::num::NonZeroUsize::new(consor_embed::CACHE_CAPACITY)
                    .unwrap_or(std::num::NonZeroUsize::MIN),
            )),
        })
    }

    /// Loads the embedding model now (it otherwise loads when a name is in no
    /// cache), so that a server's first new name does not wait for it.
    pub fn load_model(&self) -> Result<(), KnowledgeError> {
        self.embedder.embedder().map(|_| ()).map_err(embed_error)
    }

    /// The embedding model behind every similarity.
    pub fn model(&self) -> EmbeddingModel {
        self.embedder.model()
    }

    /// Whether the names not embedded yet would take more than `max` tokens to
    /// embed: their cost, before paying it (names already embedded cost nothing).
    pub fn uncached_tokens_exceed(
        &self,
        names: &[&str],
        max: usize,
    ) -> Result<bool, KnowledgeError> {
        self.embedder
            .uncached_tokens_exceed(names, max)
            .map_err(embed_error)
    }

    /// The known-object knowledge.
    pub fn knowledge(&self) -> &'static Knowledge {
        self.knowledge
    }

    /// WordNet nouns (loaded on first use: placing a scene by embeddings needs none).
    pub fn lexicon(&self) -> &'static Lexicon {
        Lexicon::builtin()
    }

    /// Unit embeddings of the names, in order (cached per name).
    pub fn embed(&self, names: &[&str]) -> Result<Vec<Arc<[f32]>>, KnowledgeError> {
        self.embedder.embed(names).map_err(embed_error)
    }

    /// [`Vocabulary::embed`] as a map from each name to its embedding (one batch;
    /// repeated names are embedded once).
    pub fn embed_by_name<'a>(
        &self,
        names: &[&'a str],
    ) -> Result<std::collections::HashMap<&'a str, Arc<[f32]>>, KnowledgeError> {
        Ok(names.iter().copied().zip(self.embed(names)?).collect())
    }

    fn anchors(&self) -> Result<&Anchors, KnowledgeError> {
        self.anchors
            .get_or_init(|| self.build_anchors().map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| KnowledgeError::Embedding(e.clone()))
    }

    fn build_anchors(&self) -> Result<Anchors, KnowledgeError> {
        let k = self.knowledge;
        let senses = k
            .objects()
            .iter()
            .map(|o| {
                o.synset
                    .and_then(|s| self.lexicon().graph().index(k.wordnet().name(s)))
            })
            .collect();
        let retail_nodes = retail_nodes(k);
        let texts = anchor_texts(k);
        let vectors = match shipped_embeddings(self.model(), &texts) {
            Some(v) => v,
            None => {
                let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
                self.embed(&refs)?
            }
        };
        let n = k.objects().len();
        Ok(Anchors {
            objects: vectors[..n].to_vec(),
            senses,
            retail_nodes,
            retail_embeddings: vectors[n..].to_vec(),
        })
    }

    /// What consor knows or infers about each name, in order (cached per name).
    pub fn describe(&self, names: &[&str]) -> Result<Vec<Description>, KnowledgeError> {
        {
            let mut cache = self.described.lock().unwrap_or_else(|p| p.into_inner());
            if let Some(all) = names
                .iter()
                .map(|n| cache.get(*n).cloned())
                .collect::<Option<Vec<_>>>()
            {
                return Ok(all);
            }
        }
        let embeddings = self.embed(names)?;
        let anchors = self.anchors()?;
        let household: Vec<usize> = anchors.senses.iter().flatten().copied().collect();
        let settings = InferenceSettings::default();
        let mut cache = self.described.lock().unwrap_or_else(|p| p.into_inner());
        Ok(names
            .iter()
            .zip(embeddings)
            .map(|(name, e)| {
                cache
                    .get_or_insert_ref(*name, || {
                        self.describe_one(name, e, anchors, &household, &[], &settings)
                    })
                    .clone()
            })
            .collect())
    }

    fn sense_of(&self, name: &str, known: Option<ObjectId>, household: &[usize]) -> Option<Sense> {
        let lex = self.lexicon();
        let (index, lemma, head_noun) = match known.and_then(|id| self.knowledge.object(id).synset)
        {
            Some(s) => {
                let name = self.knowledge.wordnet().name(s);
                let index = lex.graph().index(name)?;
                (index, name.to_string(), false)
            }
            None => {
                let m = lex.resolve(name, household)?;
                (m.synset, m.lemma, m.head_noun)
            }
        };
        Some(Sense {
            synset: lex.graph().name(index).to_string(),
            index,
            lexname: lex.lexname(index),
            lemma,
            head_noun,
            hypernym_path: lex
                .hypernym_path(index)
                .into_iter()
                .map(|s| lex.graph().name(s).to_string())
                .collect(),
        })
    }

    /// Describes one name; known objects in `exclude` are treated as unknown and do
    /// not vote (leave-one-out evaluation).
    fn describe_one(
        &self,
        name: &str,
        embedding: Arc<[f32]>,
        anchors: &Anchors,
        household: &[usize],
        exclude: &[ObjectId],
        settings: &InferenceSettings,
    ) -> Description {
        let k = self.knowledge;
        let thresholds = Thresholds::of(self.model());
        let known = k.lookup(name).ok().filter(|id| !exclude.contains(id));
        let sense = self.sense_of(name, known, household);
        let properties = crate::properties::PropertyLexicon::builtin().object_properties(
            name,
            sense.as_ref().map_or(&[][..], |s| &s.hypernym_path[..]),
        );
        let labels = crate::properties::labels(name);
        let ids: Vec<ObjectId> = (0..k.objects().len() as u16)
            .map(ObjectId)
            .filter(|id| !exclude.contains(id))
            .collect();
        let cos: Vec<f32> = ids
            .iter()
            .map(|id| cosine(&embedding, &anchors.objects[id.index()]))
            .collect();
        let mut nearest: Vec<(ObjectId, f32)> =
            ids.iter().copied().zip(cos.iter().copied()).collect();
        nearest.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        nearest.truncate(3);
        let found = Found {
            name,
            embedding,
            sense,
            nearest,
            properties,
            labels,
        };
        if let Some(id) = known {
            return known_description(k, id, found);
        }
        // Two neighbour votes, blended: by embedding cosine and, where the name has a
        // sense, by Wu–Palmer similarity of the senses (WordNet ancestry).
        let wup: Vec<Option<f64>> = ids
            .iter()
            .map(|id| match (&found.sense, anchors.senses[id.index()]) {
                (Some(s), Some(t)) => self.lexicon().graph().wup_similarity(s.index, t),
                _ => None,
            })
            .collect();
        let neighbours = Neighbours {
            ids: &ids,
            cos: &cos,
            wup: &wup,
            settings,
        };
        let retail_votes = neighbours.votes(&|id| !k.object(id).retail_paths.is_empty());
        let (retail, retail_confidences) =
            self.infer_retail(&found.embedding, anchors, &retail_votes, exclude, settings);
        let affordance_votes = neighbours.votes(&|id| k.object(id).affordances.is_some());
        let affordances = inferred_affordances(k, &affordance_votes, thresholds.affordance);
        Description {
            name: name.to_string(),
            known: None,
            provenance: Provenance::Inferred,
            embedding: found.embedding,
            sense: found.sense,
            nearest: found.nearest,
            retail,
            retail_confidences,
            affordances,
            properties: found.properties,
            labels: found.labels,
        }
    }

    /// Descends the retail tree: at each level the child with the highest blend of
    /// neighbour vote and zero-shot match; confidences multiply down the path.
    fn infer_retail(
        &self,
        embedding: &[f32],
        anchors: &Anchors,
        votes: &[(ObjectId, f64)],
        exclude: &[ObjectId],
        settings: &InferenceSettings,
    ) -> (Label<Vec<String>>, Vec<f64>) {
        let k = self.knowledge;
        let thresholds = Thresholds::of(self.model());
        // Retail nodes that some object still in play has, so a held-out object's own
        // unique category names are not matched.
        let usable = |node: &[String]| {
            k.objects().iter().enumerate().any(|(i, o)| {
                !exclude.contains(&ObjectId(i as u16))
                    && o.retail_paths
                        .iter()
                        .any(|p| p.len() > node.len() && p[1..=node.len()] == *node)
            })
        };
        let subtree_match = |node: &[String]| -> f64 {
            anchors
                .retail_nodes
                .iter()
                .zip(&anchors.retail_embeddings)
                .filter(|(n, _)| n.len() >= node.len() && n[..node.len()] == *node && usable(n))
                .map(|(_, e)| f64::from(cosine(embedding, e)))
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let mut path: Vec<String> = Vec::new();
        let mut confidence = 1.0;
        let mut levels: Vec<f64> = Vec::new();
        for depth in 1..=RETAIL_LEVELS {
            let children: Vec<&Vec<String>> = anchors
                .retail_nodes
                .iter()
                .filter(|n| n.len() == depth && n[..depth - 1] == path[..] && usable(n))
                .collect();
            if children.is_empty() {
                break;
            }
            let under = |node: &[String], id: ObjectId| {
                k.object(id)
                    .retail_paths
                    .iter()
                    .any(|p| p.len() > node.len() && p[1..=node.len()] == *node)
            };
            let parent_votes: f64 = votes
                .iter()
                .filter(|(id, _)| under(&path, *id) || path.is_empty())
                .map(|(_, w)| w)
                .sum();
            let zero: Vec<f64> = softmax(
                &children
                    .iter()
                    .map(|c| subtree_match(c) / settings.zero_shot_temperature)
                    .collect::<Vec<_>>(),
            );
            let scored: Vec<f64> = children
                .iter()
                .zip(&zero)
                .map(|(c, z)| {
                    let v: f64 = votes
                        .iter()
                        .filter(|(id, _)| under(c, *id))
                        .map(|(_, w)| w)
                        .sum();
                    let v = if parent_votes > 0.0 {
                        v / parent_votes
                    } else {
                        0.0
                    };
                    (1.0 - settings.zero_shot_weight) * v + settings.zero_shot_weight * z
                })
                .collect();
            let (best, p) = scored
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0)))
                .map(|(i, p)| (children[i], *p))
                .expect("children is not empty");
            confidence *= p;
            path = best.clone();
            levels.push(confidence);
        }
        let kept = levels
            .iter()
            .take_while(|&&c| c >= thresholds.retail)
            .count();
        let label = Label {
            value: (kept > 0).then(|| path[..kept].to_vec()),
            best: path,
            confidence: levels.first().copied().unwrap_or(0.0),
        };
        (label, levels)
    }
}

/// What a description holds whether the name is known or inferred.
struct Found<'n> {
    name: &'n str,
    embedding: Arc<[f32]>,
    sense: Option<Sense>,
    nearest: Vec<(ObjectId, f32)>,
    properties: Vec<crate::properties::PropertyValue>,
    labels: Vec<String>,
}

/// A known object's description: its own retail path and affordances.
fn known_description(k: &Knowledge, id: ObjectId, found: Found) -> Description {
    let info = k.object(id);
    let retail = info
        .retail_paths
        .first()
        .map(|p| p[1..].to_vec())
        .unwrap_or_default();
    let affordances = (0..6)
        .map(|a| match info.affordances {
            Some(v) => Label {
                value: Some(v[a]),
                best: v[a],
                confidence: 1.0,
            },
            None => Label {
                value: None,
                best: false,
                confidence: 0.0,
            },
        })
        .collect();
    Description {
        name: found.name.to_string(),
        known: Some(id),
        provenance: Provenance::Known,
        embedding: found.embedding,
        sense: found.sense,
        nearest: found.nearest,
        retail_confidences: vec![1.0; retail.len()],
        retail: Label {
            value: Some(retail.clone()),
            best: retail,
            confidence: 1.0,
        },
        affordances,
        properties: found.properties,
        labels: found.labels,
    }
}

/// The known objects that may vote for a name, with their similarity to it.
struct Neighbours<'a> {
    ids: &'a [ObjectId],
    /// Embedding cosine to each of `ids`.
    cos: &'a [f32],
    /// Wu–Palmer similarity of the senses to each of `ids` (none without a sense).
    wup: &'a [Option<f64>],
    settings: &'a InferenceSettings,
}

impl Neighbours<'_> {
    /// The votes of the objects that `has` the knowledge asked for: the nearest by
    /// embedding and the nearest by WordNet, each with softmax weights, blended.
    fn votes(&self, has: &dyn Fn(ObjectId) -> bool) -> Vec<(ObjectId, f64)> {
        let top = |score: &dyn Fn(usize) -> Option<f64>| {
            let mut cand: Vec<(ObjectId, f64)> = (0..self.ids.len())
                .filter(|&i| has(self.ids[i]))
                .filter_map(|i| score(i).map(|s| (self.ids[i], s)))
                .collect();
            cand.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
            cand.truncate(self.settings.neighbours);
            softmax_weights(cand, self.settings.temperature)
        };
        let by_embedding = top(&|i| Some(f64::from(self.cos[i])));
        let by_wordnet = top(&|i| self.wup[i]);
        let w = if by_wordnet.is_empty() {
            0.0
        } else {
            self.settings.wup_weight
        };
        let mut out: Vec<(ObjectId, f64)> = Vec::new();
        for (list, weight) in [(by_embedding, 1.0 - w), (by_wordnet, w)] {
            for (id, x) in list {
                match out.iter_mut().find(|(o, _)| *o == id) {
                    Some(e) => e.1 += weight * x,
                    None => out.push((id, weight * x)),
                }
            }
        }
        out
    }
}

/// The six affordances by the neighbours' votes, each kept when its confidence
/// reaches `threshold`.
fn inferred_affordances(
    k: &Knowledge,
    votes: &[(ObjectId, f64)],
    threshold: f64,
) -> Vec<Label<bool>> {
    (0..6)
        .map(|a| {
            let p: f64 = votes
                .iter()
                .filter(|(id, _)| k.object(*id).affordances.is_some_and(|v| v[a]))
                .map(|(_, w)| w)
                .sum();
            let best = p >= 0.5;
            let confidence = if best { p } else { 1.0 - p };
            Label {
                value: (confidence >= threshold).then_some(best),
                best,
                confidence,
            }
        })
        .collect()
}

fn softmax_weights(cand: Vec<(ObjectId, f64)>, temperature: f64) -> Vec<(ObjectId, f64)> {
    let w = softmax(
        &cand
            .iter()
            .map(|(_, s)| s / temperature)
            .collect::<Vec<_>>(),
    );
    cand.into_iter()
        .zip(w)
        .map(|((id, _), w)| (id, w))
        .collect()
}

fn embed_error(e: consor_embed::EmbedError) -> KnowledgeError {
    KnowledgeError::Embedding(e.to_string())
}

/// Accuracy of inferred labels on known objects held out one group at a time.
#[derive(Debug, Clone, PartialEq)]
pub struct InferenceReport {
    /// Known objects evaluated for the retail category.
    pub retail_objects: usize,
    /// Share whose best department (first retail level) is one of theirs.
    pub department_accuracy: f64,
    /// Share of objects whose department is reported at [`Thresholds::retail`].
    pub department_coverage: f64,
    /// Accuracy of the reported departments.
    pub department_kept_accuracy: f64,
    /// Share whose best aisle (second level) is one of theirs.
    pub aisle_accuracy: f64,
    /// Most frequent department among the others, as a baseline accuracy.
    pub department_majority_baseline: f64,
    /// The threshold this evaluation chooses for departments ([`RETAIL_TARGET`]).
    pub chosen_retail_threshold: f64,
    /// Labelled (object, affordance) pairs evaluated.
    pub affordance_labels: usize,
    /// Share of affordances whose best value is right.
    pub affordance_accuracy: f64,
    /// Share reported at [`Thresholds::affordance`].
    pub affordance_coverage: f64,
    /// Accuracy of the reported affordances.
    pub affordance_kept_accuracy: f64,
    /// Majority value of each label among the others, as a baseline accuracy.
    pub affordance_majority_baseline: f64,
    /// The threshold this evaluation chooses for affordances ([`AFFORDANCE_TARGET`]).
    pub chosen_affordance_threshold: f64,
}

/// Kept accuracy aimed at when choosing [`Thresholds::retail`].
pub const RETAIL_TARGET: f64 = 0.8;
/// Kept accuracy aimed at when choosing [`Thresholds::affordance`] (six binary labels
/// with a 70 % majority baseline ask for more).
pub const AFFORDANCE_TARGET: f64 = 0.9;

/// Infers each known object's labels with its group held out (objects sharing its
/// ConceptNet concept, its synset or a retail path: `AppleSliced` goes with `Apple`)
/// and the household sense prior without them, and scores them against the truth.
pub fn evaluate_inference(
    vocabulary: &Vocabulary,
    settings: &InferenceSettings,
) -> Result<InferenceReport, KnowledgeError> {
    let k = vocabulary.knowledge;
    let anchors = vocabulary.anchors()?;
    let n = k.objects().len();
    let mut dept: Vec<(f64, bool, bool)> = Vec::new(); // (confidence, best right, aisle right)
    let mut dept_majority = 0usize;
    let mut aff: Vec<(f64, bool)> = Vec::new();
    let mut aff_majority = 0usize;
    for i in 0..n {
        let me = k.object(ObjectId(i as u16));
        let group: Vec<ObjectId> = (0..n as u16)
            .map(ObjectId)
            .filter(|&j| {
                let o = k.object(j);
                o.conceptnet == me.conceptnet
                    || (o.synset.is_some() && o.synset == me.synset)
                    || o.retail_paths.iter().any(|p| me.retail_paths.contains(p))
            })
            .collect();
        let household: Vec<usize> = (0..n as u16)
            .map(ObjectId)
            .filter(|j| !group.contains(j))
            .filter_map(|j| anchors.senses[j.index()])
            .collect();
        let d = vocabulary.describe_one(
            &me.display_name,
            anchors.objects[i].clone(),
            anchors,
            &household,
            &group,
            settings,
        );
        let others = || {
            (0..n as u16)
                .map(ObjectId)
                .filter(|j| !group.contains(j))
                .map(|j| k.object(j))
        };
        if !me.retail_paths.is_empty() {
            let level = |l: usize, p: &[String]| {
                me.retail_paths
                    .iter()
                    .any(|t| t.len() > l && p.len() >= l && t[1..=l] == p[..l])
            };
            dept.push((
                d.retail.confidence,
                level(1, &d.retail.best),
                level(2, &d.retail.best),
            ));
            let mut counts: std::collections::BTreeMap<&str, usize> = Default::default();
            for o in others() {
                if let Some(p) = o.retail_paths.first() {
                    *counts.entry(p[1].as_str()).or_default() += 1;
                }
            }
            let top = counts.iter().max_by_key(|(_, c)| **c).map(|(d, _)| *d);
            dept_majority +=
                usize::from(me.retail_paths.iter().any(|p| Some(p[1].as_str()) == top));
        }
        if let Some(truth) = me.affordances {
            for (a, label) in d.affordances.iter().enumerate() {
                aff.push((label.confidence, label.best == truth[a]));
                let (yes, all) = others()
                    .filter_map(|o| o.affordances)
                    .fold((0, 0), |(y, t), v| (y + usize::from(v[a]), t + 1));
                aff_majority += usize::from((2 * yes >= all) == truth[a]);
            }
        }
    }
    let share = |x: usize, of: usize| if of == 0 { 0.0 } else { x as f64 / of as f64 };
    let kept = |pairs: &[(f64, bool)], t: f64| {
        let k: Vec<bool> = pairs
            .iter()
            .filter(|(c, _)| *c >= t)
            .map(|(_, r)| *r)
            .collect();
        (
            share(k.len(), pairs.len()),
            share(k.iter().filter(|r| **r).count(), k.len()),
        )
    };
    let choose = |pairs: &[(f64, bool)], target: f64| {
        (10..=19)
            .map(|i| f64::from(i) / 20.0)
            .find(|&t| {
                let (coverage, acc) = kept(pairs, t);
                coverage > 0.0 && acc >= target
            })
            .unwrap_or(1.0)
    };
    let dept_pairs: Vec<(f64, bool)> = dept.iter().map(|(c, r, _)| (*c, *r)).collect();
    let thresholds = Thresholds::of(vocabulary.model());
    let (department_coverage, department_kept_accuracy) = kept(&dept_pairs, thresholds.retail);
    let (affordance_coverage, affordance_kept_accuracy) = kept(&aff, thresholds.affordance);
    Ok(InferenceReport {
        retail_objects: dept.len(),
        department_accuracy: share(dept.iter().filter(|x| x.1).count(), dept.len()),
        department_coverage,
        department_kept_accuracy,
        aisle_accuracy: share(dept.iter().filter(|x| x.2).count(), dept.len()),
        department_majority_baseline: share(dept_majority, dept.len()),
        chosen_retail_threshold: choose(&dept_pairs, RETAIL_TARGET),
        affordance_labels: aff.len(),
        affordance_accuracy: share(aff.iter().filter(|x| x.1).count(), aff.len()),
        affordance_coverage,
        affordance_kept_accuracy,
        affordance_majority_baseline: share(aff_majority, aff.len()),
        chosen_affordance_threshold: choose(&aff, AFFORDANCE_TARGET),
    })
}

/// Speed of [`Vocabulary::describe`] on this machine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NameBench {
    /// The embedding timed.
    pub embedding: EmbeddingModel,
    /// Floating-point operations of one pass over a new name, at the median token count.
    pub name_flops: f64,
    /// Tokens of that name (special tokens included).
    pub name_tokens: usize,
    /// Loading the embedding model, WordNet and the known objects' embeddings, ms.
    pub load_ms: f64,
    /// Median time to describe a name never seen before (embedding included), ms.
    pub new_name_p50_ms: f64,
    /// 99th percentile of the same, ms.
    pub new_name_p99_ms: f64,
    /// Median time to describe a known object name again (described before), µs.
    pub known_name_p50_us: f64,
    /// Distinct new names timed.
    pub new_names: usize,
}

/// The names [`bench_names`] times, in order: never seen before, three words each
/// ("blue mug 1").
pub fn bench_name_texts(new_names: usize) -> Vec<String> {
    const HEADS: [&str; 10] = [
        "mug", "socks", "coffee", "stapler", "towel", "charger", "spatula", "notebook", "shampoo",
        "hammer",
    ];
    const MODIFIERS: [&str; 10] = [
        "blue", "old", "spare", "travel", "small", "striped", "kids'", "organic", "wooden", "red",
    ];
    (0..new_names)
        .map(|i| {
            format!(
                "{} {} {}",
                MODIFIERS[i % 10],
                HEADS[(i / 10) % 10],
                i / 100 + 1
            )
        })
        .collect()
}

/// Times [`Vocabulary::describe`] with `embedding`: `new_names` names never seen before
/// ([`bench_name_texts`]), one at a time, and a known name 1,000 times.
pub fn bench_names(
    embedding: EmbeddingModel,
    new_names: usize,
) -> Result<NameBench, KnowledgeError> {
    use std::time::Instant;
    let start = Instant::now();
    let vocabulary = Vocabulary::without_name_cache(embedding)?;
    vocabulary.describe(&["Bowl"])?;
    let load_ms = start.elapsed().as_secs_f64() * 1e3;
    let names = bench_name_texts(new_names);
    let mut times = Vec::with_capacity(new_names);
    for name in &names {
        let t = Instant::now();
        vocabulary.describe(&[name])?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let embedder = vocabulary.embedder.embedder().map_err(embed_error)?;
    let mut tokens = names
        .iter()
        .map(|n| embedder.token_count(n))
        .collect::<Result<Vec<_>, _>>()
        .map_err(embed_error)?;
    tokens.sort_unstable();
    let name_tokens = tokens.get(tokens.len() / 2).copied().unwrap_or(0);
    times.sort_by(f64::total_cmp);
    let pct = |v: &[f64], p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    let mut known = Vec::with_capacity(1000);
    for _ in 0..1000 {
        let t = Instant::now();
        vocabulary.describe(&["Bowl"])?;
        known.push(t.elapsed().as_secs_f64() * 1e6);
    }
    known.sort_by(f64::total_cmp);
    Ok(NameBench {
        embedding,
        name_flops: embedder.pass_flops(name_tokens),
        name_tokens,
        load_ms,
        new_name_p50_ms: pct(&times, 0.5),
        new_name_p99_ms: pct(&times, 0.99),
        known_name_p50_us: pct(&known, 0.5),
        new_names,
    })
}
