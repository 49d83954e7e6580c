//! The networks on burn: the open-vocabulary model (`consor-open`) and the
//! ConSOR-benchmark Transformer (`consor-benchmark`), loaded from the shipped
//! checkpoints or a file, and how they place a scene. Only in builds with the
//! `networks` feature (the default): burn is most of a release build's compile time.

use crate::placer::{Engine, Placed, Raw};
use crate::{shipped, ServiceError};
use consor_baselines::receptacle_affinity::ReceptacleAffinity;
use consor_knowledge::open::{EmbeddingModel, Vocabulary};
use consor_knowledge::Knowledge;
use consor_model::config::PlacementRule;
use consor_model::open::encoding::OpenEncoder;
use consor_model::open::OpenModel;
use consor_model::{Device, Model, ModelError};
use consor_scene::{KeyStyle, NamedScene};
use std::path::Path;

/// Loads a ConSOR-benchmark checkpoint at `path`, or the shipped one when `None`.
pub fn load_benchmark_model(path: Option<&Path>) -> Result<Model, ServiceError> {
    load_or_shipped(
        path,
        shipped::BENCHMARK,
        "shipped checkpoint",
        "this build has no shipped checkpoint (models/consor.ckpt); pass a checkpoint \
         file as the model",
        Model::load,
        Model::from_bytes,
    )
}

/// Loads an open-vocabulary checkpoint at `path`, or when `None` the shipped one
/// trained on `embedding`; either way refused unless it reads that embedding.
pub fn load_open_model(
    path: Option<&Path>,
    embedding: EmbeddingModel,
) -> Result<OpenModel, ServiceError> {
    let (shipped, file) = match embedding {
        EmbeddingModel::MiniLm => (shipped::OPEN, "models/consor-open.ckpt"),
        EmbeddingModel::MpNet => (shipped::OPEN_MPNET, "models/consor-open-mpnet.ckpt"),
    };
    let model = load_or_shipped(
        path,
        shipped,
        "shipped open-vocabulary checkpoint",
        &format!(
            "this build has no shipped open-vocabulary checkpoint for {embedding} ({file}); \
             pass a checkpoint file as the model or train one with `consor train-open`"
        ),
        OpenModel::load,
        OpenModel::from_bytes,
    )?;
    // A checkpoint of the other embedding is the caller's choice of model: refused as input.
    model
        .check_embedding(embedding)
        .map_err(ServiceError::BadModel)?;
    Ok(model)
}

/// A checkpoint file (a bad one is the caller's fault) or the shipped bytes (`name`
/// in errors; `missing` when this build has none).
fn load_or_shipped<M>(
    path: Option<&Path>,
    shipped: Option<&'static [u8]>,
    name: &str,
    missing: &str,
    load: fn(&Path, &Device) -> Result<M, ModelError>,
    from_bytes: fn(&[u8], &str, &Device) -> Result<M, ModelError>,
) -> Result<M, ServiceError> {
    let device = consor_model::cpu_device();
    match path {
        Some(p) => load(p, &device).map_err(ServiceError::BadModel),
        None => {
            let bytes = shipped.ok_or_else(|| ServiceError::Unprocessable(missing.into()))?;
            Ok(from_bytes(bytes, name, &device)?)
        }
    }
}

/// The open model's engine (the shipped checkpoint or `path`) and its name in words.
pub(crate) fn open_engine(
    path: Option<&Path>,
    vocabulary: &Vocabulary,
) -> Result<(Engine, String), ServiceError> {
    let model = load_open_model(path, vocabulary.model())?;
    let affinity = ReceptacleAffinity::builtin(vocabulary)?;
    let which = path.map_or_else(|| "shipped".to_string(), |p| p.display().to_string());
    Ok((
        Engine::Open { model, affinity },
        format!(
            "consor-open (open-vocabulary model, {which} checkpoint, {} embedding)",
            vocabulary.model()
        ),
    ))
}

/// The benchmark model's engine (the shipped checkpoint or `path`) and its name in
/// words; `sequential`: one object at a time, most confident first.
pub(crate) fn benchmark_engine(
    path: Option<&Path>,
    sequential: bool,
) -> Result<(Engine, String), ServiceError> {
    let mut model = load_benchmark_model(path)?;
    model.sequential = sequential;
    model.check_knowledge(Knowledge::builtin())?;
    let which = path.map_or_else(
        || "shipped checkpoint".to_string(),
        |p| p.display().to_string(),
    );
    let measure = match model.config.placement {
        PlacementRule::Cosine => "cosine similarity",
        PlacementRule::Dot => "dot product",
    };
    Ok((
        Engine::Benchmark(model),
        format!("consor-benchmark, {which} ({measure} to the container centroids)"),
    ))
}

/// `initial` placed by the open model.
pub(crate) fn place_open(
    model: &OpenModel,
    vocabulary: &Vocabulary,
    affinity: &ReceptacleAffinity,
    initial: &NamedScene,
) -> Result<Placed, ServiceError> {
    let encoder = OpenEncoder {
        vocabulary,
        affinity,
    };
    let choices = model.place_scene(&encoder, initial)?;
    let raw = choices
        .iter()
        .map(|c| Raw {
            receptacle: c.receptacle,
            score: c.probability,
            runner_up: c.runner_up,
        })
        .collect();
    Ok((initial.clone(), raw, None))
}

/// `initial` placed by the benchmark model: only scenes of known objects in the
/// published key style, named back as the benchmark names its objects.
pub(crate) fn place_benchmark(model: &Model, initial: &NamedScene) -> Result<Placed, ServiceError> {
    let knowledge = Knowledge::builtin();
    let known = match initial.key_style() {
        KeyStyle::Numbered => initial.to_known(knowledge),
        KeyStyle::Named => None,
    };
    let scene = known.ok_or_else(|| {
        ServiceError::Scene(
            "the ConSOR-benchmark model places only scenes of the 67 ConSOR \
                 objects with receptacles keyed \"1\"..\"k\"; use consor-open for any \
                 other scene"
                .into(),
        )
    })?;
    let arranged = model.arrange(knowledge, &scene).map_err(|e| match e {
        e @ ModelError::PublishedOrderNeedsGoal => ServiceError::Unprocessable(e.to_string()),
        e => ServiceError::Model(e),
    })?;
    let raw = arranged
        .placed
        .iter()
        .map(|p| Raw {
            receptacle: p.choice.container - 1,
            score: f64::from(p.choice.score),
            runner_up: p.choice.runner_up.map(|(c, s)| (c - 1, f64::from(s))),
        })
        .collect();
    // Named as the benchmark names its objects, as `arrange` always wrote them.
    Ok((NamedScene::from_known(&scene, knowledge), raw, None))
}
