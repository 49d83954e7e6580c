//! The open-vocabulary model: infers a household's organization from the placed
//! objects over any names, with a probability for each placement.
//!
//! Input ([`encoding`]): MiniLM tokens for the placed objects, the table objects and the
//! receptacles' names, generic pair relations, and per (table object, receptacle) pair
//! features (similarities to what the receptacle holds under six similarities, how
//! coherent the scene is under each, the receptacle-name affinity). Network
//! ([`network`]): relational Transformer layers, then a pair scorer; a softmax over the
//! scene's receptacles, divided by a temperature chosen on synthetic validation scenes,
//! gives probabilities. Training ([`train`]) uses the broad-vocabulary scenes of
//! `consor_dataset::generate_open`.

pub mod encoding;
pub mod network;
pub mod train;

use crate::ModelError;
use burn::prelude::*;
use burn::store::{BurnpackStore, ModuleSnapshot};
use burn::tensor::activation::softmax;
use burn::tensor::Bytes;
use encoding::{OpenEncoded, OpenEncoder};
use network::{collate, OpenNet, OpenNetConfig};
use serde::{Deserialize, Serialize};
use std::path::Path;

use consor_knowledge::open::EmbeddingModel;

const MAGIC: &[u8; 8] = b"CONSOROV";
/// Open-model checkpoint format written and read by this consor (2: several members).
pub const OPEN_CHECKPOINT_FORMAT: u32 = 2;

/// What an open-model checkpoint says about itself.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenHeader {
    /// [`OPEN_CHECKPOINT_FORMAT`] at writing.
    pub format_version: u32,
    /// The network's sizes.
    pub net: OpenNetConfig,
    /// Networks whose probabilities are averaged; their weights follow the header in
    /// order, each as a little-endian u64 length and that many bytes (format 1: one
    /// network, its weights unprefixed).
    #[serde(default = "one")]
    pub members: usize,
    /// Softmax temperature that calibrates the probabilities.
    pub temperature: f64,
    /// Version of consor that wrote it.
    pub consor_version: String,
    /// How it was trained.
    pub provenance: String,
}

fn one() -> usize {
    1
}

pub use consor_scene::placing::Choice;
use consor_scene::placing::{PlaceScene, Score};

/// A trained open-vocabulary model: one network, or an ensemble of networks trained
/// alike from other seeds whose probabilities are averaged.
#[derive(Debug, Clone)]
pub struct OpenModel {
    /// The networks' sizes.
    pub config: OpenNetConfig,
    /// The networks (at least one).
    pub members: Vec<OpenNet>,
    /// Softmax temperature (probabilities = softmax(logits / temperature)).
    pub temperature: f64,
    /// How it was made.
    pub provenance: String,
    device: Device,
}

impl OpenModel {
    /// A model from a network.
    pub fn new(
        config: OpenNetConfig,
        net: OpenNet,
        temperature: f64,
        provenance: String,
        device: Device,
    ) -> Self {
        OpenModel {
            config,
            members: vec![net],
            temperature,
            provenance,
            device,
        }
    }

    /// An ensemble of models of the same sizes (their own temperatures are dropped).
    pub fn ensemble(
        models: Vec<OpenModel>,
        temperature: f64,
        provenance: String,
    ) -> Result<OpenModel, ModelError> {
        let first = models.first().ok_or(crate::ConfigError::EmptyEnsemble)?;
        if models.iter().any(|m| m.config != first.config) {
            return Err(crate::ConfigError::EnsembleSizes.into());
        }
        let (config, device) = (first.config.clone(), first.device.clone());
        Ok(OpenModel {
            config,
            members: models.into_iter().flat_map(|m| m.members).collect(),
            temperature,
            provenance,
            device,
        })
    }

    /// Per scene, per table object, the probability of each receptacle.
    pub fn probabilities(&self, scenes: &[&OpenEncoded]) -> Vec<Vec<Vec<f64>>> {
        self.probabilities_at(scenes, self.temperature)
    }

    /// [`OpenModel::probabilities`] at another temperature (calibration).
    pub fn probabilities_at(
        &self,
        scenes: &[&OpenEncoded],
        temperature: f64,
    ) -> Vec<Vec<Vec<f64>>> {
        let mut out = Vec::with_capacity(scenes.len());
        let share = 1.0 / self.members.len().max(1) as f64;
        for chunk in scenes.chunks(64) {
            let batch = collate(chunk, &self.device);
            let mut mean: Option<Tensor<3>> = None;
            for net in &self.members {
                let p = softmax(net.forward(&batch) / temperature, 2) * share;
                mean = Some(match mean {
                    Some(m) => m + p,
                    None => p,
                });
            }
            let p = mean.expect("a model has a member");
            let [_, t, k] = p.dims();
            let p = p.into_data();
            let flat: &[f32] = p.as_slice().expect("f32 probabilities");
            for (i, s) in chunk.iter().enumerate() {
                out.push(
                    (0..s.table_tokens.len())
                        .map(|x| {
                            (0..s.receptacles())
                                .map(|y| f64::from(flat[(i * t + x) * k + y]))
                                .collect()
                        })
                        .collect(),
                );
            }
        }
        out
    }

    /// Places every table object of each scene at its most probable receptacle.
    pub fn place(&self, scenes: &[&OpenEncoded]) -> Vec<Vec<Choice>> {
        self.probabilities(scenes)
            .into_iter()
            .map(|scene| scene.iter().map(|p| best_two(p)).collect())
            .collect()
    }

    /// The embedding the network was trained on (by its width), if consor has it.
    pub fn embedding(&self) -> Option<EmbeddingModel> {
        EmbeddingModel::ALL
            .into_iter()
            .find(|m| m.dim() == self.config.embedding_dim)
    }

    /// Refuses an embedding other than the one the network reads.
    pub fn check_embedding(&self, embedding: EmbeddingModel) -> Result<(), ModelError> {
        if embedding.dim() == self.config.embedding_dim {
            return Ok(());
        }
        Err(ModelError::EmbeddingMismatch {
            model_dim: self.config.embedding_dim,
            trained_on: self
                .embedding()
                .map_or_else(|| "an embedding consor lacks".into(), |m| m.name().into()),
            embedding: embedding.name().into(),
            dim: embedding.dim(),
        })
    }

    /// Encodes and places one named scene (refused when the encoder's embedding is not
    /// the network's).
    pub fn place_scene(
        &self,
        encoder: &OpenEncoder<'_>,
        scene: &consor_scene::NamedScene,
    ) -> Result<Vec<Choice>, ModelError> {
        self.check_embedding(encoder.vocabulary.model())?;
        let encoded = encoder.encode(scene, None)?;
        Ok(self.place(&[&encoded]).pop().unwrap_or_default())
    }

    /// The checkpoint bytes: magic, format version, header length, JSON header, weights.
    pub fn to_bytes(&self) -> Result<Vec<u8>, ModelError> {
        let header = OpenHeader {
            format_version: OPEN_CHECKPOINT_FORMAT,
            net: self.config.clone(),
            members: self.members.len(),
            temperature: self.temperature,
            consor_version: env!("CARGO_PKG_VERSION").to_string(),
            provenance: self.provenance.clone(),
        };
        let header = serde_json::to_vec(&header).expect("header serialises");
        let mut out = crate::model::write_frame(MAGIC, OPEN_CHECKPOINT_FORMAT, &header);
        for net in &self.members {
            let mut store = BurnpackStore::from_bytes(None);
            net.save_into(&mut store)
                .map_err(|e| ModelError::Weights(e.into()))?;
            let weights = store
                .get_bytes()
                .map_err(|e| ModelError::Weights(e.into()))?;
            out.extend_from_slice(&(weights.len() as u64).to_le_bytes());
            out.extend_from_slice(&weights);
        }
        Ok(out)
    }

    /// Writes the checkpoint atomically.
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        crate::model::write_atomic(path, &self.to_bytes()?)
    }

    /// Reads a checkpoint file.
    pub fn load(path: &Path, device: &Device) -> Result<OpenModel, ModelError> {
        let bytes = std::fs::read(path).map_err(crate::run::io(path))?;
        OpenModel::from_bytes(&bytes, &path.display().to_string(), device)
    }

    /// Reads checkpoint bytes; `name` goes into errors.
    pub fn from_bytes(bytes: &[u8], name: &str, device: &Device) -> Result<OpenModel, ModelError> {
        let corrupt = |reason: &str| ModelError::corrupt(name, reason);
        let (version, header, weights) =
            crate::model::read_frame(bytes, MAGIC, &[1, OPEN_CHECKPOINT_FORMAT], name)?;
        let mut header: serde_json::Value = serde_json::from_slice(header)
            .map_err(|e| corrupt(&format!("unreadable header: {e}")))?;
        // Checkpoints from before the embedding was a setting read MiniLM's 384.
        if let Some(net) = header.get_mut("net").and_then(|n| n.as_object_mut()) {
            net.entry("embedding_dim")
                .or_insert_with(|| serde_json::json!(EmbeddingModel::MiniLm.dim()));
        }
        let header: OpenHeader = serde_json::from_value(header)
            .map_err(|e| corrupt(&format!("unreadable header: {e}")))?;
        header.net.validate().map_err(|e| corrupt(&e.to_string()))?;
        if !(header.temperature.is_finite() && header.temperature > 0.0) {
            return Err(corrupt("the temperature must be positive"));
        }
        if header.members == 0 || header.members > 64 {
            return Err(corrupt("an open model has 1 to 64 members"));
        }
        let mut members = Vec::with_capacity(header.members);
        let mut at = 0;
        for m in 0..header.members {
            let member = if version == 1 {
                at = weights.len();
                weights
            } else {
                let len = weights
                    .get(at..at + 8)
                    .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")) as usize)
                    .ok_or_else(|| corrupt(&format!("member {}: truncated", m + 1)))?;
                let member = weights
                    .get(at + 8..)
                    .and_then(|rest| rest.get(..len))
                    .ok_or_else(|| corrupt(&format!("member {}: truncated weights", m + 1)))?;
                at += 8 + len;
                member
            };
            let mut net = OpenNet::new(&header.net, device);
            let mut store = BurnpackStore::from_bytes(Some(Bytes::from_bytes_vec(member.to_vec())));
            let result = net
                .load_from(&mut store)
                .map_err(|e| corrupt(&format!("member {}: unreadable weights: {e}", m + 1)))?;
            if !result.errors.is_empty() || !result.missing.is_empty() {
                return Err(corrupt(&format!(
                    "member {}: weights do not fit the network: {} errors, {} missing",
                    m + 1,
                    result.errors.len(),
                    result.missing.len()
                )));
            }
            members.push(net);
        }
        if at != weights.len() {
            return Err(corrupt("bytes after the last member"));
        }
        Ok(OpenModel {
            config: header.net,
            members,
            temperature: header.temperature,
            provenance: header.provenance,
            device: device.clone(),
        })
    }
}

/// The open model placing named scenes through [`PlaceScene`].
pub struct OpenPlacer<'a> {
    /// The trained networks.
    pub model: &'a OpenModel,
    /// The knowledge its inputs are built from.
    pub encoder: OpenEncoder<'a>,
}

impl PlaceScene for OpenPlacer<'_> {
    type Error = ModelError;

    /// Probabilities (temperature-scaled on validation scenes).
    fn score(&self) -> Score {
        Score::Probability
    }

    fn place(&self, scene: &consor_scene::NamedScene) -> Result<Vec<Choice>, ModelError> {
        self.model.place_scene(&self.encoder, scene)
    }
}

/// The best and second-best receptacle of one probability row.
fn best_two(p: &[f64]) -> Choice {
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by(|&a, &b| p[b].total_cmp(&p[a]).then(a.cmp(&b)));
    Choice {
        receptacle: order.first().copied().unwrap_or(0),
        score: order.first().map_or(0.0, |&i| p[i]),
        runner_up: order.get(1).map(|&i| (i, p[i])),
        because: None,
    }
}

/// For each placement, the placed object of its receptacle most similar to the placed
/// object by MiniLM cosine (what a person would check the placement against), if the
/// receptacle holds any.
pub fn most_similar_placed(
    vocabulary: &consor_knowledge::open::Vocabulary,
    scene: &consor_scene::NamedScene,
    placements: &[Choice],
) -> Result<Vec<Option<String>>, consor_knowledge::KnowledgeError> {
    let names: Vec<&str> = scene.objects().iter().map(String::as_str).collect();
    let vector = vocabulary.embed_by_name(&names)?;
    Ok(scene
        .table()
        .iter()
        .zip(placements)
        .map(|(object, p)| {
            let v = &vector[object.as_str()];
            scene.receptacles().get(p.receptacle).and_then(|r| {
                r.objects
                    .iter()
                    .map(|o| (o, consor_embed::cosine(v, &vector[o.as_str()])))
                    .max_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(o, _)| o.clone())
            })
        })
        .collect())
}

/// Timings of [`bench_scene`].
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SceneBench {
    /// Objects in the scene (placed and on the table).
    pub objects: usize,
    /// Receptacles in the scene.
    pub receptacles: usize,
    /// The first placement, names not yet described (MiniLM passes included).
    pub first_ms: f64,
    /// Median of the later placements (names cached): encoding and network.
    pub p50_ms: f64,
    /// 99th percentile of the later placements.
    pub p99_ms: f64,
    /// Median of the encoding alone (pair features from cached descriptions).
    pub encode_p50_ms: f64,
    /// Placements timed after the first.
    pub repeats: usize,
}

/// Times placing `scene` once with its names new to `encoder`'s vocabulary, then
/// `repeats` times with them cached.
pub fn bench_scene(
    model: &OpenModel,
    encoder: &OpenEncoder<'_>,
    scene: &consor_scene::NamedScene,
    repeats: usize,
) -> Result<SceneBench, ModelError> {
    let time = |f: &mut dyn FnMut() -> Result<(), ModelError>| -> Result<f64, ModelError> {
        let t = std::time::Instant::now();
        f()?;
        Ok(t.elapsed().as_secs_f64() * 1e3)
    };
    let first_ms = time(&mut || model.place_scene(encoder, scene).map(|_| ()))?;
    let mut total = Vec::with_capacity(repeats);
    let mut encode = Vec::with_capacity(repeats);
    for _ in 0..repeats.max(1) {
        total.push(time(&mut || model.place_scene(encoder, scene).map(|_| ()))?);
        encode.push(time(&mut || {
            encoder
                .encode(scene, None)
                .map(|_| ())
                .map_err(ModelError::from)
        })?);
    }
    let pct = |v: &mut Vec<f64>, q: f64| {
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * q).round() as usize]
    };
    Ok(SceneBench {
        objects: scene.objects().len(),
        receptacles: scene.receptacles().len(),
        first_ms,
        p50_ms: pct(&mut total, 0.5),
        p99_ms: pct(&mut total, 0.99),
        encode_p50_ms: pct(&mut encode, 0.5),
        repeats: total.len(),
    })
}

/// The open model on ConSOR benchmark examples: each scene given with the known
/// objects' display names (`soap dispenser`) and receptacles named `1`..`k`, so that
/// nothing but the names and the placed objects informs it (no schema threshold).
pub struct OpenMethod<'a> {
    /// The model.
    pub model: &'a OpenModel,
    /// Its input builder.
    pub encoder: &'a OpenEncoder<'a>,
}

impl OpenMethod<'_> {
    /// The method's name in results and errors.
    pub fn name(&self) -> String {
        "consor-open".to_string()
    }

    /// One predicted scene per example, with every table object placed.
    pub fn predict(
        &self,
        examples: &[consor_dataset::Example],
    ) -> Result<Vec<consor_scene::Scene>, consor_eval::EvalError> {
        let failed = |example: usize, source: Box<dyn std::error::Error + Send + Sync>| {
            consor_eval::EvalError::Failed {
                method: self.name(),
                example,
                source,
            }
        };
        let knowledge = self.encoder.vocabulary.knowledge();
        let display = |ids: &[consor_knowledge::ObjectId]| -> Vec<String> {
            ids.iter()
                .map(|&id| knowledge.object(id).display_name.to_lowercase())
                .collect()
        };
        let mut out = Vec::with_capacity(examples.len());
        for (c, chunk) in examples.chunks(256).enumerate() {
            let encoded: Vec<OpenEncoded> = chunk
                .iter()
                .enumerate()
                .map(|(i, e)| {
                    let receptacles = e
                        .initial
                        .containers()
                        .iter()
                        .enumerate()
                        .map(|(i, c)| consor_scene::Receptacle {
                            name: (i + 1).to_string(),
                            objects: display(c),
                        })
                        .collect();
                    let example = c * 256 + i;
                    let scene =
                        consor_scene::NamedScene::new(receptacles, display(e.initial.table()))
                            .map_err(|s| failed(example, s.into()))?;
                    self.encoder
                        .encode(&scene, None)
                        .map_err(|s| failed(example, s.into()))
                })
                .collect::<Result<_, _>>()?;
            let ready: Vec<&OpenEncoded> = encoded.iter().collect();
            for (i, (e, p)) in chunk.iter().zip(self.model.place(&ready)).enumerate() {
                let targets: Vec<usize> = p.iter().map(|c| c.receptacle + 1).collect();
                let scene = e
                    .initial
                    .place_table_objects(&targets)
                    .map_err(|s| failed(c * 256 + i, s.into()))?;
                out.push(scene);
            }
        }
        Ok(out)
    }
}
