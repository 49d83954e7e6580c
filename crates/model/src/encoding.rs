//! From a scene to the model's input tokens (docs/spec.md §6), without the ML framework.
//!
//! One token per object instance of the initial scene and one placeholder token per
//! empty container: `[Numberbatch 300 ; PE(initial container) 4 ; PE(instance) 8]`.
//! The instance index is the paper's per-category counter (first bowl 0, second 1),
//! so the default input carries no information about the goal and no meaning in its
//! order. [`TokenOrder::Published`] reproduces the published data loader's leak for
//! comparison only: tokens container by container with each table object right after
//! the objects of its *goal* container, and the instance PE replaced by the position.

use consor_knowledge::Knowledge;
use consor_scene::{Scene, Schema, TABLE};
use rand::seq::SliceRandom;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Width of the container positional encoding.
pub const CONTAINER_PE: usize = 4;
/// Width of the instance positional encoding.
pub const INSTANCE_PE: usize = 8;
/// Features of a token pair ([`InputSpec::relations`]): same category, same initial
/// container, the Wu–Palmer, retail and affordance similarities of their categories,
/// and for each of the three whether it links the pair (distance below the schema's
/// threshold).
pub const RELATION_DIM: usize = 8;

/// How tokens are ordered and what the instance encoding holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TokenOrder {
    /// Containers in id order, then the table; the instance PE is the per-category
    /// counter (the default: no goal information).
    Canonical,
    /// A random permutation of the canonical tokens (same information).
    Shuffled,
    /// The published loader's leaky order (needs the goal; comparison only).
    Published,
}

/// Sinusoidal encoding of docs/spec.md §6: `freq_j = 1e-4^(2·⌊j/2⌋/d)`, `cos(p·freq)` on even
/// `j`, `sin` on odd.
pub fn positional_encoding(p: usize, d: usize, out: &mut [f32]) {
    for (j, o) in out.iter_mut().enumerate().take(d) {
        let freq = 1e-4f64.powf(2.0 * (j / 2) as f64 / d as f64);
        let v = p as f64 * freq;
        *o = if j % 2 == 0 { v.cos() } else { v.sin() } as f32;
    }
}

/// One scene as the model's input tokens. It holds nothing of the goal: training
/// labels live beside it in [`LabelledScene`].
#[derive(Debug, Clone)]
pub struct EncodedScene {
    /// Token features, `len × dim` row-major.
    pub features: Vec<f32>,
    /// Width of one token.
    pub dim: usize,
    /// Initial container of each token (0 = table; a placeholder's is its container).
    pub container: Vec<usize>,
    /// Token of each table object, in the order of the scene's table list.
    pub table_tokens: Vec<usize>,
    /// Number of containers `k`.
    pub num_containers: usize,
    /// `len × len × RELATION_DIM` pair features, when the spec asks for them.
    pub relations: Option<Vec<f32>>,
    /// The category of each token (`None` for a placeholder).
    pub words: Vec<Option<consor_knowledge::ObjectId>>,
}

impl EncodedScene {
    /// Number of tokens.
    pub fn len(&self) -> usize {
        self.container.len()
    }

    /// True when there is no token (never for a valid scene).
    pub fn is_empty(&self) -> bool {
        self.container.is_empty()
    }
}

/// A training scene: the input tokens and, separately, each token's goal container.
#[derive(Debug, Clone)]
pub struct LabelledScene {
    /// What the model reads.
    pub input: EncodedScene,
    /// Goal container of each token (a placeholder's is its own container).
    pub goal: Vec<usize>,
}

/// Token width: vector + container PE + instance PE + identity code.
pub fn token_dim(knowledge: &Knowledge, spec: &InputSpec) -> usize {
    word_dim(knowledge, spec) + CONTAINER_PE + INSTANCE_PE + spec.identity_dim
}

/// Width of the word-vector part of a token (0 without word vectors).
pub fn word_dim(knowledge: &Knowledge, spec: &InputSpec) -> usize {
    if spec.word_vectors {
        knowledge.vector_dim()
    } else {
        0
    }
}

/// What goes into the tokens.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InputSpec {
    /// Token order.
    pub order: TokenOrder,
    /// Width of the per-scene category identity code (0: none, the paper's tokens).
    ///
    /// Each distinct category of a scene gets a code vector, the same for all its
    /// instances: random per scene in training, a fixed one per category otherwise. It
    /// says only which tokens share a category (which the word vectors say too), in a
    /// form that does not depend on the category, so "one of everything" transfers to
    /// unseen categories. It carries no goal information.
    pub identity_dim: usize,
    /// The instance PE holds the token's position in the sequence instead of the
    /// per-category counter: the published loader's convention, used by models trained
    /// in the published order whatever order they are fed.
    pub positional_instance: bool,
    /// Give the encoder the relation of every token pair ([`RELATION_DIM`] features:
    /// same category, same initial container, the three schema similarities of their
    /// categories and whether each links them; 0 for placeholders) as an attention bias. Relations do not
    /// name any category, so what is learned about them holds for unseen objects too;
    /// they come from the initial scene and the object knowledge, not from the goal.
    pub relations: bool,
    /// Put the Numberbatch vectors into the tokens; without them nothing in the input
    /// names a category (with [`InputSpec::relations`] the model then sees only how
    /// objects relate, which holds for unseen categories as for seen ones).
    pub word_vectors: bool,
    /// With [`InputSpec::relations`], set the three "links the pair" features
    /// (similarity past the schema's threshold: the generator's rule); false leaves
    /// them 0, so the model sees continuous similarities only (generic relations).
    pub threshold_bits: bool,
}

/// What an encoding draws at random.
pub enum Draws<'a> {
    /// Nothing: tokens in the spec's order as they are, each category's fixed identity
    /// code (inference with the canonical order).
    Fixed,
    /// Shuffle the tokens of [`TokenOrder::Shuffled`] with this generator; fixed codes.
    Shuffle(&'a mut dyn rand::RngCore),
    /// Training: shuffle with `shuffle`, draw each scene's identity codes from `codes`.
    Training {
        /// Shuffles [`TokenOrder::Shuffled`].
        shuffle: &'a mut dyn rand::RngCore,
        /// Draws the per-scene identity codes.
        codes: &'a mut dyn rand::RngCore,
    },
}

impl Draws<'_> {
    fn shuffle(&mut self) -> Option<&mut dyn rand::RngCore> {
        match self {
            Draws::Fixed => None,
            Draws::Shuffle(r) => Some(&mut **r),
            Draws::Training { shuffle, .. } => Some(&mut **shuffle),
        }
    }

    fn codes(&mut self) -> Option<&mut dyn rand::RngCore> {
        match self {
            Draws::Training { codes, .. } => Some(&mut **codes),
            _ => None,
        }
    }
}

/// A code vector: random from `rng`, or fixed for `key`.
fn code<R: rand::RngCore + ?Sized>(key: u64, rng: Option<&mut R>, out: &mut [f32]) {
    match rng {
        Some(r) => fill_unit(r, out),
        None => {
            let mut fixed =
                <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0x1D_C0DE ^ key);
            fill_unit(&mut fixed, out)
        }
    }
}

/// A random unit vector.
fn fill_unit<R: rand::RngCore + ?Sized>(rng: &mut R, out: &mut [f32]) {
    for x in out.iter_mut() {
        *x = rng.gen_range(-1.0f32..1.0);
    }
    let norm = out.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-6);
    out.iter_mut().for_each(|x| *x /= norm);
}

struct Token {
    word: Option<consor_knowledge::ObjectId>,
    container: usize,
    instance: usize,
    table_slot: Option<usize>,
}

/// For each table object (in table order), a goal container: each container takes as
/// many of a category as its goal holds beyond what the initial scene already has.
pub fn table_goals(initial: &Scene, goal: &Scene) -> Vec<usize> {
    consor_scene::schema::table_targets(initial, goal.containers())
}

/// The relation features of a scene's token pairs that depend on their categories
/// alone (same category, the three similarities, the threshold bits): computed once per
/// scene and reused by every round of sequential placement, where only "same
/// container" changes.
#[derive(Debug, Clone, Default)]
pub struct PairRelations {
    categories: Vec<consor_knowledge::ObjectId>,
    /// `categories² × RELATION_DIM`, the "same container" feature left 0.
    values: Vec<f32>,
}

impl PairRelations {
    /// The pair features of `scene`'s categories (empty unless `spec` asks for
    /// relations).
    pub fn new(knowledge: &Knowledge, scene: &Scene, spec: &InputSpec) -> Self {
        if !spec.relations {
            return PairRelations::default();
        }
        let mut categories = scene.objects().to_vec();
        categories.sort_unstable();
        categories.dedup();
        let c = categories.len();
        let mut values = vec![0f32; c * c * RELATION_DIM];
        for (i, &x) in categories.iter().enumerate() {
            for (j, &y) in categories.iter().enumerate() {
                let cell = &mut values[(i * c + j) * RELATION_DIM..(i * c + j + 1) * RELATION_DIM];
                cell[0] = f32::from(u8::from(x == y));
                for (s, schema) in [Schema::Class, Schema::Utility, Schema::Affordance]
                    .into_iter()
                    .enumerate()
                {
                    if let (Ok(d), Some(t)) = (schema.distance(knowledge, x, y), schema.threshold())
                    {
                        cell[2 + s] = (1.0 - d) as f32;
                        if spec.threshold_bits {
                            cell[5 + s] = f32::from(u8::from(d < t));
                        }
                    }
                }
            }
        }
        PairRelations { categories, values }
    }

    /// Index of a category of the scene.
    fn index(&self, o: consor_knowledge::ObjectId) -> usize {
        self.categories
            .binary_search(&o)
            .expect("the pair relations were made from this scene's categories")
    }

    /// `len × len × RELATION_DIM` features of these tokens.
    fn of(&self, tokens: &[Token]) -> Vec<f32> {
        let n = tokens.len();
        let c = self.categories.len();
        let index: Vec<Option<usize>> = tokens
            .iter()
            .map(|t| t.word.map(|o| self.index(o)))
            .collect();
        let mut r = vec![0f32; n * n * RELATION_DIM];
        for (i, a) in tokens.iter().enumerate() {
            for (j, b) in tokens.iter().enumerate() {
                let cell = &mut r[(i * n + j) * RELATION_DIM..(i * n + j + 1) * RELATION_DIM];
                if let (Some(x), Some(y)) = (index[i], index[j]) {
                    cell.copy_from_slice(
                        &self.values[(x * c + y) * RELATION_DIM..(x * c + y + 1) * RELATION_DIM],
                    );
                }
                cell[1] = f32::from(u8::from(a.container != TABLE && a.container == b.container));
            }
        }
        r
    }
}

/// The scene's tokens in the canonical order: containers by id, each with its
/// objects (or its placeholder when empty), then the table.
fn canonical_tokens(initial: &Scene) -> Vec<Token> {
    let k = initial.num_containers();
    let mut tokens: Vec<Token> = Vec::with_capacity(initial.objects().len() + k);
    let mut table_slot = 0;
    for p in initial.placements() {
        let slot = (p.container == TABLE).then(|| {
            table_slot += 1;
            table_slot - 1
        });
        tokens.push(Token {
            word: Some(p.object.category),
            container: p.container,
            instance: p.object.instance,
            table_slot: slot,
        });
    }
    for c in 1..=k {
        if initial.container(c).is_empty() {
            tokens.push(Token {
                word: None,
                container: c,
                instance: 0,
                table_slot: None,
            });
        }
    }
    // placements() puts the table last; placeholders came after it.
    tokens.sort_by_key(|t| {
        if t.container == TABLE {
            usize::MAX
        } else {
            t.container
        }
    });
    tokens
}

/// Each canonical token's goal container: its own container for placed objects and
/// placeholders, [`table_goals`] for table objects.
fn goal_labels(initial: &Scene, goal: &Scene, tokens: &[Token]) -> Vec<usize> {
    let table_goal = table_goals(initial, goal);
    tokens
        .iter()
        .map(|t| t.table_slot.map_or(t.container, |s| table_goal[s]))
        .collect()
}

/// Encodes `initial` for the model: nothing here reads a goal. The published order is
/// read off the goal, so it is refused ([`encode_labelled`] builds it for training and
/// for reproducing that flaw).
pub fn encode(
    knowledge: &Knowledge,
    initial: &Scene,
    spec: InputSpec,
    draws: Draws<'_>,
) -> Result<EncodedScene, crate::ModelError> {
    encode_with_pairs(
        knowledge,
        initial,
        spec,
        draws,
        &PairRelations::new(knowledge, initial, &spec),
    )
}

/// [`encode`] with the scene's pair relations already computed (sequential placement
/// reuses them between rounds).
pub fn encode_with_pairs(
    knowledge: &Knowledge,
    initial: &Scene,
    spec: InputSpec,
    mut draws: Draws<'_>,
    pairs: &PairRelations,
) -> Result<EncodedScene, crate::ModelError> {
    let mut tokens = canonical_tokens(initial);
    match spec.order {
        TokenOrder::Canonical => {}
        TokenOrder::Shuffled => {
            if let Some(rng) = draws.shuffle() {
                tokens.shuffle(rng);
            }
        }
        TokenOrder::Published => return Err(crate::ModelError::PublishedOrderNeedsGoal),
    }
    Ok(assemble(
        knowledge,
        initial,
        spec,
        draws.codes(),
        &tokens,
        pairs,
    ))
}

/// Encodes a training scene: the input (in the spec's order; the published order is
/// derived from `goal`, which is that order's leak) and each token's goal container.
pub fn encode_labelled(
    knowledge: &Knowledge,
    initial: &Scene,
    goal: &Scene,
    spec: InputSpec,
    mut draws: Draws<'_>,
) -> LabelledScene {
    let tokens = canonical_tokens(initial);
    let labels = goal_labels(initial, goal, &tokens);
    let mut order: Vec<usize> = (0..tokens.len()).collect();
    match spec.order {
        TokenOrder::Canonical => {}
        TokenOrder::Shuffled => {
            if let Some(rng) = draws.shuffle() {
                order.shuffle(rng);
            }
        }
        TokenOrder::Published => {
            // Container by container; each table object right after its goal container.
            order.sort_by_key(|&i| (labels[i], tokens[i].container == TABLE));
        }
    }
    let goal = order.iter().map(|&i| labels[i]).collect();
    let mut slots: Vec<Option<Token>> = tokens.into_iter().map(Some).collect();
    let tokens: Vec<Token> = order
        .iter()
        .map(|&i| slots[i].take().expect("a permutation"))
        .collect();
    let pairs = PairRelations::new(knowledge, initial, &spec);
    LabelledScene {
        input: assemble(knowledge, initial, spec, draws.codes(), &tokens, &pairs),
        goal,
    }
}

/// Token features and pair relations of tokens in their final order.
fn assemble(
    knowledge: &Knowledge,
    initial: &Scene,
    spec: InputSpec,
    mut code_rng: Option<&mut dyn rand::RngCore>,
    tokens: &[Token],
    pairs: &PairRelations,
) -> EncodedScene {
    let k = initial.num_containers();
    // The instance PE follows the model's convention, whatever the order.
    let positional_instance = spec.positional_instance;
    let dim = token_dim(knowledge, &spec);
    let vd = word_dim(knowledge, &spec);
    let pe_end = vd + CONTAINER_PE + INSTANCE_PE;
    let mut codes: Vec<(consor_knowledge::ObjectId, Vec<f32>)> = Vec::new();
    let id_end = pe_end + spec.identity_dim;
    if spec.identity_dim > 0 {
        for o in initial.objects() {
            if !codes.iter().any(|(c, _)| c == o) {
                let mut v = vec![0f32; spec.identity_dim];
                code(u64::from(o.0), code_rng.as_deref_mut(), &mut v);
                codes.push((*o, v));
            }
        }
    }
    let placeholder = 1.0 / (knowledge.vector_dim() as f32).sqrt();
    let mut features = vec![0f32; tokens.len() * dim];
    let mut table_tokens = vec![0; initial.table().len()];
    for (i, t) in tokens.iter().enumerate() {
        let row = &mut features[i * dim..(i + 1) * dim];
        match t.word {
            _ if vd == 0 => {}
            Some(o) => row[..vd].copy_from_slice(&knowledge.object(o).vector),
            None => row[..vd].fill(placeholder),
        }
        positional_encoding(t.container, CONTAINER_PE, &mut row[vd..vd + CONTAINER_PE]);
        let inst = if positional_instance { i } else { t.instance };
        positional_encoding(inst, INSTANCE_PE, &mut row[vd + CONTAINER_PE..pe_end]);
        if let Some(o) = t.word {
            if let Some((_, code)) = codes.iter().find(|(c, _)| *c == o) {
                row[pe_end..id_end].copy_from_slice(code);
            }
        }
        if let Some(s) = t.table_slot {
            table_tokens[s] = i;
        }
    }
    EncodedScene {
        words: tokens.iter().map(|t| t.word).collect(),
        relations: spec.relations.then(|| pairs.of(tokens)),
        features,
        dim,
        container: tokens.iter().map(|t| t.container).collect(),
        table_tokens,
        num_containers: k,
    }
}
