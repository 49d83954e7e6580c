//! A trained model: configuration + network, with checkpoint files and placement of
//! whole scenes.

use crate::batch::collate;
use crate::config::ModelConfig;
use crate::encoding::{
    encode, encode_labelled, encode_with_pairs, token_dim, Draws, EncodedScene, LabelledScene,
    PairRelations, TokenOrder,
};
use crate::network::ConsorNet;
use crate::placement::{place, Choice};
use crate::{ConfigError, ModelError};
use burn::prelude::*;
use burn::store::{BurnpackStore, ModuleSnapshot};
use burn::tensor::Bytes;
use consor_knowledge::{Knowledge, ObjectId};
use consor_scene::Scene;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Checkpoint format version written and read by this consor.
/// (2: the model settings without the options not kept, `word_vectors` for
/// `no_word_vectors`; 1 is still read.)
pub const CHECKPOINT_FORMAT: u32 = 2;
const MAGIC: &[u8; 8] = b"CONSORCK";

/// What a checkpoint says about itself, before the weights.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointHeader {
    /// [`CHECKPOINT_FORMAT`] at writing.
    pub format_version: u32,
    /// The network and its input.
    #[serde(deserialize_with = "crate::config::stored_model")]
    pub model: ModelConfig,
    /// Token width the network was built for.
    pub token_dim: usize,
    /// Version of consor that wrote it.
    pub consor_version: String,
    /// Free text: how it was trained.
    pub provenance: String,
}

/// A model ready to place objects.
#[derive(Debug, Clone)]
pub struct Model {
    /// The network's configuration.
    pub config: ModelConfig,
    /// The network, on `device`.
    pub net: ConsorNet,
    /// Where it runs.
    pub device: Device,
    /// How it was made.
    pub provenance: String,
    /// Place table objects one at a time, most confident first, re-encoding the scene
    /// after each (true, the default), or all at once from the initial scene as the
    /// paper does (false). See [`Model::place_scenes`].
    pub sequential: bool,
    /// In sequential placement, every object whose margin between its best and
    /// second-best container reaches this is placed in the same round as the most
    /// confident one (fewer rounds, less time); above 2 (the largest cosine margin),
    /// one object per round (or the share [`MAX_ROUNDS`] asks of a scene with more
    /// table objects).
    pub confident_margin: f32,
}

/// The default [`Model::confident_margin`], chosen on the validation set: every margin
/// from 0.2 up to one object per round gave the same 95.3 % there, 0.4 in a fifth of
/// the time.
pub const DEFAULT_CONFIDENT_MARGIN: f32 = 0.4;

/// Scenes per network pass at inference. Small batches keep a pass's activations in
/// the cores' caches: `consor bench` evaluation (2,000 scenes of its own generated
/// set) ran 3,486–3,737 scenes/s sequential at 16 against 2,180 at 256 (and 3,215–3,578
/// at 32, 2,696–3,071 at 64) in one session; placements do not depend on it.
pub const INFERENCE_BATCH: usize = 16;

/// Sequential placement finishes within this many rounds: each round places at least
/// this fraction of the scene's initial table objects (the most confident), so a scene
/// costs at most this many network passes and time grows with the square of its object
/// count, not the cube. Benchmark scenes have at most 24 table objects, so they still
/// place one object (or more, past the margin) per round. Chosen on the validation
/// set: 24 leaves its 95.3 % as it was; 12, 8 and 4 rounds give 93.5, 92.0 and 89.0 %.
pub const MAX_ROUNDS: usize = 24;

/// One placed table object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlacedObject {
    /// Its category.
    pub object: ObjectId,
    /// Centroid choice and similarities.
    pub choice: Choice,
}

/// The outcome of arranging a scene.
#[derive(Debug, Clone)]
pub struct Arrangement {
    /// The scene with every table object placed.
    pub scene: Scene,
    /// Per table object, in the initial scene's table order.
    pub placed: Vec<PlacedObject>,
    /// Network passes it took: 1 all at once, at most [`MAX_ROUNDS`] sequentially.
    pub rounds: usize,
}

/// A scene placed by [`Model::place_group`]: the arranged scene, the choice for each
/// initial table object, and the network passes it took.
type Placed = (Scene, Vec<Choice>, usize);

impl Model {
    /// Wraps a network.
    pub fn new(config: ModelConfig, net: ConsorNet, device: Device, provenance: String) -> Self {
        Model {
            config,
            net,
            device,
            provenance,
            sequential: true,
            confident_margin: DEFAULT_CONFIDENT_MARGIN,
        }
    }

    /// Encodes a scene the way this model reads it (the published order is refused: it
    /// is read off the goal).
    pub fn encode(
        &self,
        knowledge: &Knowledge,
        initial: &Scene,
    ) -> Result<EncodedScene, ModelError> {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        encode(
            knowledge,
            initial,
            self.config.input(),
            Draws::Shuffle(&mut rng),
        )
    }

    /// Encodes a scene with its goal labels (figures of what the model learned).
    pub fn encode_labelled(
        &self,
        knowledge: &Knowledge,
        initial: &Scene,
        goal: &Scene,
    ) -> LabelledScene {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        encode_labelled(
            knowledge,
            initial,
            goal,
            self.config.input(),
            Draws::Shuffle(&mut rng),
        )
    }

    /// Unit embeddings of each scene's tokens (`len × d_embedding`, row-major).
    pub fn embed(&self, scenes: &[&EncodedScene]) -> Vec<Vec<f32>> {
        if scenes.is_empty() {
            return Vec::new();
        }
        let batch = collate(scenes, &self.device);
        let out = self
            .net
            .forward(batch.features, batch.pad, batch.relations, None);
        let [b, n, d] = out.dims();
        let data = out.into_data();
        let flat: &[f32] = data.as_slice().expect("f32 embeddings");
        (0..b)
            .map(|i| flat[i * n * d..(i * n + scenes[i].len()) * d].to_vec())
            .collect()
    }

    /// Places the table objects of many encoded scenes, `batch_size` at a time, the
    /// batches spread over the cores; scenes of similar length share a batch (less
    /// padding), results come back in input order.
    pub fn choose(&self, scenes: &[&EncodedScene], batch_size: usize) -> Vec<Vec<Choice>> {
        let d = self.config.d_embedding;
        let mut order: Vec<usize> = (0..scenes.len()).collect();
        order.sort_by_key(|&i| scenes[i].len());
        let placed: Vec<(usize, Vec<Choice>)> = order
            .par_chunks(batch_size.max(1))
            .flat_map_iter(|chunk| {
                let batch: Vec<&EncodedScene> = chunk.iter().map(|&i| scenes[i]).collect();
                let embeddings = self.embed(&batch);
                chunk
                    .iter()
                    .zip(embeddings)
                    .map(|(&i, emb)| (i, place(&emb, d, scenes[i], self.config.placement)))
                    .collect::<Vec<_>>()
            })
            .collect();
        let mut out: Vec<Vec<Choice>> = vec![Vec::new(); scenes.len()];
        for (i, c) in placed {
            out[i] = c;
        }
        out
    }

    /// Places every table object of a partially arranged scene.
    pub fn arrange(
        &self,
        knowledge: &Knowledge,
        initial: &Scene,
    ) -> Result<Arrangement, ModelError> {
        let order = self.config.token_order;
        if order == TokenOrder::Published {
            return Err(ModelError::PublishedOrderNeedsGoal);
        }
        let (scene, choices, rounds) = self
            .place_scenes_counted(knowledge, std::slice::from_ref(initial), &[], order)
            .pop()
            .unwrap_or_else(|| (initial.clone(), Vec::new(), 0));
        let placed = initial
            .table()
            .iter()
            .zip(choices)
            .map(|(&object, choice)| PlacedObject { object, choice })
            .collect();
        Ok(Arrangement {
            scene,
            placed,
            rounds,
        })
    }

    /// Places the table objects of many scenes; `goals` (one per scene) only for the
    /// published order, which reads them. When [`Model::sequential`] is set (the default) each round
    /// places only the most confident object of every scene (largest margin between
    /// its best and second-best container) and re-encodes the scene, so later
    /// placements see earlier ones; otherwise all at once from the initial scene.
    /// Returns each arranged scene with the choice made for each of its initial table
    /// objects.
    pub fn place_scenes(
        &self,
        knowledge: &Knowledge,
        scenes: &[Scene],
        goals: &[Scene],
        order: TokenOrder,
    ) -> Vec<(Scene, Vec<Choice>)> {
        self.place_scenes_counted(knowledge, scenes, goals, order)
            .into_iter()
            .map(|(scene, choices, _)| (scene, choices))
            .collect()
    }

    /// [`Model::place_scenes`] with each scene's number of network passes.
    fn place_scenes_counted(
        &self,
        knowledge: &Knowledge,
        scenes: &[Scene],
        goals: &[Scene],
        order: TokenOrder,
    ) -> Vec<Placed> {
        // Data-parallel over the cores: each scene's placements depend on that scene
        // alone, so contiguous groups run on rayon's threads and the result does not
        // depend on how many there are.
        let groups = rayon::current_num_threads().max(1);
        let group = scenes.len().div_ceil(groups).max(1);
        scenes
            .par_chunks(group)
            .enumerate()
            .flat_map_iter(|(g, chunk)| {
                let first = g * group;
                let group_goals = if order == TokenOrder::Published {
                    &goals[first..first + chunk.len()]
                } else {
                    &[]
                };
                self.place_group(knowledge, chunk, group_goals, order, first)
            })
            .collect()
    }

    /// [`Model::place_scenes`] on one thread; `first` is the index of `scenes[0]` in
    /// the whole call (it seeds each scene's shuffles).
    fn place_group(
        &self,
        knowledge: &Knowledge,
        scenes: &[Scene],
        goals: &[Scene],
        order: TokenOrder,
        first: usize,
    ) -> Vec<Placed> {
        let spec = self.config.input_in(order);
        // One generator per scene, so a scene's shuffles do not depend on its batch.
        let mut rngs: Vec<rand_chacha::ChaCha8Rng> = (0..scenes.len())
            .map(|i| rand::SeedableRng::seed_from_u64(7 ^ (((first + i) as u64) << 8)))
            .collect();
        // What depends on the categories alone is computed once per scene.
        let pairs: Vec<PairRelations> = scenes
            .iter()
            .map(|s| PairRelations::new(knowledge, s, &spec))
            .collect();
        let mut encode_all = |current: &[&Scene], idx: &[usize]| -> Vec<EncodedScene> {
            current
                .iter()
                .zip(idx)
                .map(|(s, &i)| {
                    let draws = Draws::Shuffle(&mut rngs[i]);
                    if order == TokenOrder::Published {
                        // The leak reproduced: the order is read off the goal.
                        encode_labelled(knowledge, s, &goals[i], spec, draws).input
                    } else {
                        encode_with_pairs(knowledge, s, spec, draws, &pairs[i])
                            .expect("only the published order can be refused")
                    }
                })
                .collect()
        };
        if !self.sequential {
            let refs: Vec<&Scene> = scenes.iter().collect();
            let idx: Vec<usize> = (0..scenes.len()).collect();
            let encoded = encode_all(&refs, &idx);
            let enc_refs: Vec<&EncodedScene> = encoded.iter().collect();
            return scenes
                .iter()
                .zip(self.choose(&enc_refs, INFERENCE_BATCH))
                .map(|(s, c)| {
                    let targets: Vec<usize> = c.iter().map(|c| c.container).collect();
                    let placed = s
                        .place_table_objects(&targets)
                        .expect("one valid container per table object");
                    (placed, c, 1)
                })
                .collect();
        }
        let mut current: Vec<Scene> = scenes.to_vec();
        // Initial table index of each object still on the table.
        let mut remaining: Vec<Vec<usize>> = scenes
            .iter()
            .map(|s| (0..s.table().len()).collect())
            .collect();
        let mut chosen: Vec<Vec<Option<Choice>>> =
            scenes.iter().map(|s| vec![None; s.table().len()]).collect();
        let mut rounds = vec![0usize; scenes.len()];
        loop {
            let active: Vec<usize> = (0..current.len())
                .filter(|&i| !current[i].table().is_empty())
                .collect();
            if active.is_empty() {
                break;
            }
            let refs: Vec<&Scene> = active.iter().map(|&i| &current[i]).collect();
            let encoded = encode_all(&refs, &active);
            let enc_refs: Vec<&EncodedScene> = encoded.iter().collect();
            for (&i, c) in active.iter().zip(self.choose(&enc_refs, INFERENCE_BATCH)) {
                rounds[i] += 1;
                let margin = |x: &Choice| x.runner_up.map_or(f32::INFINITY, |(_, r)| x.score - r);
                // Most confident first (ties: the earlier table object).
                let mut by_margin: Vec<usize> = (0..c.len()).collect();
                by_margin.sort_by(|&a, &b| margin(&c[b]).total_cmp(&margin(&c[a])).then(a.cmp(&b)));
                let at_least = scenes[i].table().len().div_ceil(MAX_ROUNDS).max(1);
                // The most confident objects (one, or enough to finish within
                // MAX_ROUNDS), and every other one as sure as the margin.
                let mut take: Vec<usize> = by_margin
                    .iter()
                    .enumerate()
                    .filter(|&(rank, &j)| rank < at_least || margin(&c[j]) >= self.confident_margin)
                    .map(|(_, &j)| j)
                    .collect();
                take.sort_unstable_by(|a, b| b.cmp(a));
                let s = &current[i];
                let mut containers = s.containers().to_vec();
                let mut table = s.table().to_vec();
                for j in take {
                    containers[c[j].container - 1].push(table.remove(j));
                    chosen[i][remaining[i].remove(j)] = Some(c[j]);
                }
                current[i] = Scene::with_objects(s.objects().to_vec(), containers, table)
                    .expect("moving table objects into containers keeps the scene valid");
            }
        }
        current
            .into_iter()
            .zip(chosen)
            .zip(rounds)
            .map(|((s, c), r)| (s, c.into_iter().flatten().collect(), r))
            .collect()
    }

    /// The checkpoint bytes: magic, format version, header length, JSON header, weights.
    pub fn to_bytes(&self) -> Result<Vec<u8>, ModelError> {
        let header = CheckpointHeader {
            format_version: CHECKPOINT_FORMAT,
            model: self.config.clone(),
            token_dim: self.token_dim_of_net(),
            consor_version: env!("CARGO_PKG_VERSION").to_string(),
            provenance: self.provenance.clone(),
        };
        let header = serde_json::to_vec(&header).expect("header serialises");
        let mut store = BurnpackStore::from_bytes(None);
        self.net
            .save_into(&mut store)
            .map_err(|e| ModelError::Weights(e.into()))?;
        let weights = store
            .get_bytes()
            .map_err(|e| ModelError::Weights(e.into()))?;
        let mut out = write_frame(MAGIC, CHECKPOINT_FORMAT, &header);
        out.extend_from_slice(&weights);
        Ok(out)
    }

    fn token_dim_of_net(&self) -> usize {
        match &self.net.input {
            Some(l) => l.weight.dims()[0],
            None => self.config.d_model,
        }
    }

    /// Writes the checkpoint atomically.
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        write_atomic(path, &self.to_bytes()?)
    }

    /// Reads a checkpoint file.
    pub fn load(path: &Path, device: &Device) -> Result<Model, ModelError> {
        let bytes = std::fs::read(path).map_err(crate::run::io(path))?;
        Model::from_bytes(&bytes, &path.display().to_string(), device)
    }

    /// Reads checkpoint bytes; `name` goes into errors.
    pub fn from_bytes(bytes: &[u8], name: &str, device: &Device) -> Result<Model, ModelError> {
        let corrupt = |reason: &str| ModelError::corrupt(name, reason);
        let (version, header, weights) = read_frame(bytes, MAGIC, &[1, CHECKPOINT_FORMAT], name)?;
        let header: CheckpointHeader = serde_json::from_slice(header)
            .map_err(|e| corrupt(&format!("unreadable header: {e}")))?;
        header
            .model
            .validate()
            .map_err(|e| corrupt(&e.to_string()))?;
        let mut net = ConsorNet::new(&header.model, header.token_dim, device);
        let mut store = BurnpackStore::from_bytes(Some(Bytes::from_bytes_vec(weights.to_vec())));
        if version == 1 {
            for (from, to) in crate::network::FORMAT_1_KEYS {
                store = store.with_remap_pattern(from, to);
            }
        }
        let result = net
            .load_from(&mut store)
            .map_err(|e| corrupt(&format!("unreadable weights: {e}")))?;
        if !result.errors.is_empty() || !result.missing.is_empty() {
            return Err(corrupt(&format!(
                "weights do not fit the network: {} errors, {} missing",
                result.errors.len(),
                result.missing.len()
            )));
        }
        Ok(Model {
            config: header.model,
            net,
            device: device.clone(),
            provenance: header.provenance,
            sequential: true,
            confident_margin: DEFAULT_CONFIDENT_MARGIN,
        })
    }

    /// Token width the model expects from this knowledge base.
    pub fn check_knowledge(&self, knowledge: &Knowledge) -> Result<(), ModelError> {
        let want = self.token_dim_of_net();
        let have = token_dim(knowledge, &self.config.input());
        if have != want {
            return Err(ConfigError::TokenWidth {
                model: want,
                knowledge: have,
            }
            .into());
        }
        Ok(())
    }
}

/// The start of a checkpoint file: 8 magic bytes, the format version (u32 LE), the
/// header's length (u64 LE) and the JSON header; the weights follow.
pub(crate) fn write_frame(magic: &[u8; 8], version: u32, header: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(20 + header.len());
    out.extend_from_slice(magic);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&(header.len() as u64).to_le_bytes());
    out.extend_from_slice(header);
    out
}

/// Reads [`write_frame`]'s start: the version (one of `accepted`, the newest last),
/// the header bytes and the rest; `name` goes into errors.
pub(crate) fn read_frame<'a>(
    bytes: &'a [u8],
    magic: &[u8; 8],
    accepted: &[u32],
    name: &str,
) -> Result<(u32, &'a [u8], &'a [u8]), ModelError> {
    if bytes.len() < 20 || &bytes[..8] != magic {
        return Err(ModelError::NotACheckpoint {
            path: name.to_string(),
        });
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if !accepted.contains(&version) {
        return Err(ModelError::FormatVersion {
            path: name.to_string(),
            found: version,
            expected: accepted.last().copied().unwrap_or(version),
        });
    }
    let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes")) as usize;
    let end = 20usize
        .checked_add(len)
        .filter(|&e| e <= bytes.len())
        .ok_or_else(|| ModelError::Corrupt {
            path: name.to_string(),
            reason: "truncated header".to_string(),
        })?;
    Ok((version, &bytes[20..end], &bytes[end..]))
}

/// Writes bytes atomically (a temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ModelError> {
    Ok(consor_dataset::write_atomic(path, bytes)?)
}

/// A model as an evaluation method, reading its input in a given token order (its own
/// by default; another one to show what the order carries).
pub struct ModelMethod<'a> {
    /// The model.
    pub model: &'a Model,
    /// The knowledge to encode with.
    pub knowledge: &'a Knowledge,
    /// Token order of the input.
    pub order: TokenOrder,
    /// A name for reports.
    pub name: String,
}

impl ModelMethod<'_> {
    /// The method's name in results and errors.
    pub fn name(&self) -> String {
        self.name.clone()
    }

    /// One predicted scene per example, with every table object placed.
    pub fn predict(
        &self,
        examples: &[consor_dataset::Example],
    ) -> Result<Vec<Scene>, consor_eval::EvalError> {
        let initials: Vec<Scene> = examples.iter().map(|e| e.initial.clone()).collect();
        // Only the published order looks at the goal (that is its flaw).
        let goals: Vec<Scene> = if self.order == TokenOrder::Published {
            examples.iter().map(|e| e.goal.clone()).collect()
        } else {
            Vec::new()
        };
        Ok(self
            .model
            .place_scenes(self.knowledge, &initials, &goals, self.order)
            .into_iter()
            .map(|(s, _)| s)
            .collect())
    }
}
