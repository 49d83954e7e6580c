//! The networks on burn: the open-vocabulary model (`consor-open`) and the
//! ConSOR-benchmark Transformer (`consor-benchmark`), loaded from the shipped
//! checkpoints or a file, and how they place a scene. Only in builds with the
//! `networks` feature (the default): burn is most of a release build's compile time.

use crate::methods::{Placed, PlacementMethod};
use crate::ServiceError;
use consor_knowledge::open::Vocabulary;
use consor_knowledge::receptacle_affinity::ReceptacleAffinity;
use consor_knowledge::Knowledge;
use consor_model::config::PlacementRule;
use consor_model::open::encoding::OpenEncoder;
use consor_model::open::{OpenModel, OpenPlacer};
use consor_model::shipped::{load_benchmark_model, load_open_model};
use consor_model::{Model, ModelError};
use consor_scene::placing::{Choice, PlaceScene, Score};
use consor_scene::{KeyStyle, NamedScene};
use std::path::Path;
use std::sync::Arc;

/// The open model (the shipped checkpoint or `path`) and its name in words.
pub(crate) fn open_method(
    path: Option<&Path>,
    vocabulary: &Arc<Vocabulary>,
) -> Result<(Box<dyn PlacementMethod>, String), ServiceError> {
    let model = load_open_model(path, vocabulary.model())?;
    let affinity = ReceptacleAffinity::builtin(vocabulary)?;
    let which = path.map_or_else(|| "shipped".to_string(), |p| p.display().to_string());
    Ok((
        Box::new(OpenMethod {
            model,
            affinity,
            vocabulary: Arc::clone(vocabulary),
        }),
        format!(
            "consor-open (open-vocabulary model, {which} checkpoint, {} embedding)",
            vocabulary.model()
        ),
    ))
}

/// The benchmark model (the shipped checkpoint or `path`) and its name in words;
/// `sequential`: one object at a time, most confident first.
pub(crate) fn benchmark_method(
    path: Option<&Path>,
    sequential: bool,
) -> Result<(Box<dyn PlacementMethod>, String), ServiceError> {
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
        Box::new(BenchmarkMethod(model)),
        format!("consor-benchmark, {which} ({measure} to the container centroids)"),
    ))
}

/// The open-vocabulary model (`consor-open`) with the knowledge it reads.
struct OpenMethod {
    model: OpenModel,
    affinity: ReceptacleAffinity,
    vocabulary: Arc<Vocabulary>,
}

impl PlaceScene for OpenMethod {
    type Error = ServiceError;

    fn score(&self) -> Score {
        Score::Probability
    }

    fn place(&self, scene: &NamedScene) -> Result<Vec<Choice>, ServiceError> {
        let placer = OpenPlacer {
            model: &self.model,
            encoder: OpenEncoder {
                vocabulary: &self.vocabulary,
                affinity: &self.affinity,
            },
        };
        Ok(placer.place(scene)?)
    }
}

impl PlacementMethod for OpenMethod {}

/// The ConSOR-benchmark Transformer (`consor-benchmark`): similarities, not
/// probabilities.
struct BenchmarkMethod(Model);

impl PlaceScene for BenchmarkMethod {
    type Error = ServiceError;

    fn score(&self) -> Score {
        Score::Similarity
    }

    fn place(&self, scene: &NamedScene) -> Result<Vec<Choice>, ServiceError> {
        Ok(place_benchmark(&self.0, scene)?.1)
    }
}

impl PlacementMethod for BenchmarkMethod {
    fn place_explained(&self, initial: &NamedScene) -> Result<Placed, ServiceError> {
        place_benchmark(&self.0, initial)
    }
}

/// `initial` placed by the benchmark model: only scenes of known objects in the
/// published key style, named back as the benchmark names its objects.
fn place_benchmark(model: &Model, initial: &NamedScene) -> Result<Placed, ServiceError> {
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
        .map(|p| Choice {
            receptacle: p.choice.container - 1,
            score: f64::from(p.choice.score),
            runner_up: p.choice.runner_up.map(|(c, s)| (c - 1, f64::from(s))),
            because: None,
        })
        .collect();
    // Named as the benchmark names its objects, as `arrange` always wrote them.
    Ok((NamedScene::from_known(&scene, knowledge), raw, None))
}
