//! From a scene to the model's input tokens (SPEC §6), without the ML framework.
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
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

/// Sinusoidal encoding of SPEC §6: `freq_j = 1e-4^(2·⌊j/2⌋/d)`, `cos(p·freq)` on even
/// `j`, `sin` on odd.
pub fn positional_encoding(p: usize, d: usize, out: &mut [f32]) {
    for (j, o) in out.iter_mut().enumerate().take(d) {
        let freq = 1e-4f64.powf(2.0 * (j / 2) as f64 / d as f64);
        let v = p as f64 * freq;
        *o = if j % 2 == 0 { v.cos() } else { v.sin() } as f32;
    }
}

/// One scene as tokens.
#[derive(Debug, Clone)]
pub struct EncodedScene {
    /// Token features, `len × dim` row-major.
    pub features: Vec<f32>,
    /// Width of one token.
    pub dim: usize,
    /// Initial container of each token (0 = table; a placeholder's is its container).
    pub container: Vec<usize>,
    /// Goal container of each token, when a goal was given (training).
    pub goal: Option<Vec<usize>>,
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

/// Token width: vector + container PE + instance PE + identity and container codes +
/// knowledge features.
pub fn token_dim(knowledge: &Knowledge, spec: &InputSpec) -> usize {
    word_dim(knowledge, spec)
        + CONTAINER_PE
        + INSTANCE_PE
        + spec.identity_dim
        + spec.container_code_dim
        + if spec.knowledge_features {
            knowledge.feature_dim()
        } else {
            0
        }
}

/// Width of the word-vector part of a token (0 without word vectors).
pub fn word_dim(knowledge: &Knowledge, spec: &InputSpec) -> usize {
    if spec.no_word_vectors {
        0
    } else {
        knowledge.vector_dim()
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
    /// Width of the per-scene container code (0: none): every token of an initial
    /// container (its placeholder included) gets that container's code, table tokens
    /// none; random per scene in training, fixed per container id otherwise. It says
    /// which tokens share a container more plainly than the container PE.
    pub container_code_dim: usize,
    /// The instance PE holds the token's position in the sequence instead of the
    /// per-category counter: the published loader's convention, used by models trained
    /// in the published order whatever order they are fed.
    pub positional_instance: bool,
    /// Append each category's knowledge features ([`Knowledge::features`]: WordNet
    /// ancestors, retail nodes, affordances) to its tokens; placeholders get zeros.
    /// Object knowledge only, the same for every scene: no goal information.
    pub knowledge_features: bool,
    /// Give the encoder the relation of every token pair ([`RELATION_DIM`] features:
    /// same category, same initial container, the three schema similarities of their
    /// categories and whether each links them; 0 for placeholders) as an attention bias. Relations do not
    /// name any category, so what is learned about them holds for unseen objects too;
    /// they come from the initial scene and the object knowledge, not from the goal.
    pub relations: bool,
    /// Leave the Numberbatch vectors out of the tokens, so that nothing in the input
    /// names a category (with [`InputSpec::relations`] the model then sees only how
    /// objects relate, which holds for unseen categories as for seen ones).
    pub no_word_vectors: bool,
    /// With [`InputSpec::relations`], set the three "links the pair" features
    /// (similarity past the schema's threshold: the generator's rule); false leaves
    /// them 0, so the model sees continuous similarities only (generic relations).
    pub threshold_bits: bool,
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
    goal: usize,
    table_slot: Option<usize>,
}

/// For each table object (in table order), a goal container: each container takes as
/// many of a category as its goal holds beyond what the initial scene already has.
pub fn table_goals(initial: &Scene, goal: &Scene) -> Vec<usize> {
    consor_scene::schema::table_targets(initial, goal.containers())
}

/// Encodes `initial`; `goal` labels the tokens (needed for [`TokenOrder::Published`]);
/// `rng` shuffles for [`TokenOrder::Shuffled`]; `code_rng` draws random identity codes
/// (training), else each category's fixed code is used.
pub fn encode(
    knowledge: &Knowledge,
    initial: &Scene,
    goal: Option<&Scene>,
    spec: InputSpec,
    rng: Option<&mut dyn rand::RngCore>,
    mut code_rng: Option<&mut dyn rand::RngCore>,
) -> EncodedScene {
    let order = spec.order;
    let k = initial.num_containers();
    let table_goal = goal.map(|g| table_goals(initial, g));
    let mut tokens: Vec<Token> = Vec::with_capacity(initial.objects().len() + k);
    let mut table_slot = 0;
    for p in initial.placements() {
        let (goal_c, slot) = if p.container == TABLE {
            let g = table_goal.as_ref().map_or(0, |t| t[table_slot]);
            table_slot += 1;
            (g, Some(table_slot - 1))
        } else {
            (p.container, None)
        };
        tokens.push(Token {
            word: Some(p.object.category),
            container: p.container,
            instance: p.object.instance,
            goal: goal_c,
            table_slot: slot,
        });
    }
    for c in 1..=k {
        if initial.container(c).is_empty() {
            tokens.push(Token {
                word: None,
                container: c,
                instance: 0,
                goal: c,
                table_slot: None,
            });
        }
    }
    // placements() puts the table last in table order; placeholders after it. Keep the
    // canonical order: containers by id with their placeholder, then the table.
    tokens.sort_by_key(|t| {
        if t.container == TABLE {
            (usize::MAX, 0)
        } else {
            (t.container, 0)
        }
    });
    match order {
        TokenOrder::Canonical => {}
        TokenOrder::Shuffled => {
            if let Some(rng) = rng {
                tokens.shuffle(rng);
            }
        }
        TokenOrder::Published => {
            // Container by container; each table object right after its goal container.
            tokens.sort_by_key(|t| (t.goal, t.container == TABLE));
        }
    }
    // The instance PE follows the model's convention, whatever the order.
    let positional_instance = spec.positional_instance;
    let dim = token_dim(knowledge, &spec);
    let vd = word_dim(knowledge, &spec);
    let pe_end = vd + CONTAINER_PE + INSTANCE_PE;
    let mut codes: Vec<(consor_knowledge::ObjectId, Vec<f32>)> = Vec::new();
    let container_codes: Vec<Vec<f32>> = (1..=k)
        .map(|c| {
            let mut v = vec![0f32; spec.container_code_dim];
            if spec.container_code_dim > 0 {
                code(1 << 32 | c as u64, code_rng.as_deref_mut(), &mut v);
            }
            v
        })
        .collect();
    let id_end = pe_end + spec.identity_dim;
    let code_end = id_end + spec.container_code_dim;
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
        if t.container != TABLE {
            row[id_end..code_end].copy_from_slice(&container_codes[t.container - 1]);
        }
        if let (true, Some(o)) = (spec.knowledge_features, t.word) {
            row[code_end..].copy_from_slice(knowledge.features(o));
        }
        if let Some(s) = t.table_slot {
            table_tokens[s] = i;
        }
    }
    let relations = spec.relations.then(|| {
        let n = tokens.len();
        let mut r = vec![0f32; n * n * RELATION_DIM];
        for (i, a) in tokens.iter().enumerate() {
            for (j, b) in tokens.iter().enumerate() {
                let cell = &mut r[(i * n + j) * RELATION_DIM..(i * n + j + 1) * RELATION_DIM];
                cell[1] = f32::from(u8::from(a.container != TABLE && a.container == b.container));
                if let (Some(x), Some(y)) = (a.word, b.word) {
                    cell[0] = f32::from(u8::from(x == y));
                    for (s, schema) in [Schema::Class, Schema::Utility, Schema::Affordance]
                        .into_iter()
                        .enumerate()
                    {
                        if let (Ok(d), Some(t)) =
                            (schema.distance(knowledge, x, y), schema.threshold())
                        {
                            cell[2 + s] = (1.0 - d) as f32;
                            if spec.threshold_bits {
                                cell[5 + s] = f32::from(u8::from(d < t));
                            }
                        }
                    }
                }
            }
        }
        r
    });
    EncodedScene {
        words: tokens.iter().map(|t| t.word).collect(),
        relations,
        features,
        dim,
        container: tokens.iter().map(|t| t.container).collect(),
        goal: goal.map(|_| tokens.iter().map(|t| t.goal).collect()),
        table_tokens,
        num_containers: k,
    }
}
