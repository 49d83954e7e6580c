//! Every placement method by its one name: the registry that `consor arrange`, the
//! server, Python and the household evaluations (`consor eval`, `consor fit-evidence`'s
//! neighbours) all load methods from.
//!
//! A method is a [`PlaceScene`] that owns what it needs; [`PlacementMethod`] adds what
//! an answer may ask of it beyond its choices (the receptacles' rules, the scene named
//! as it places it, a home's memory), each with a default. A new method is one type
//! that implements [`PlaceScene`] and [`PlacementMethod`], one entry of [`METHODS`]
//! and one arm of [`load`].

use crate::ServiceError;
use consor_knowledge::open::Vocabulary;
use consor_knowledge::receptacle_affinity::ReceptacleAffinity;
use consor_scene::placing::{Choice, PlaceScene, Score};
use consor_scene::NamedScene;
use std::path::PathBuf;
use std::sync::Arc;

/// The examples-first placement, the default.
pub const EVIDENCE: &str = "consor-evidence";
/// The open-vocabulary network.
pub const OPEN: &str = "consor-open";
/// The ConSOR-benchmark Transformer.
pub const BENCHMARK: &str = "consor-benchmark";
/// The receptacle of the most similar placed object.
pub const NEAREST: &str = "nearest";
/// The nearest placed object under the similarity the placed objects agree on most.
pub const CONTEXT: &str = "context";
/// The Housekeep crowd votes plus the nearest placed object.
pub const AFFINITY: &str = "affinity";

/// Every method's name and one line on it, in the order help lists them.
pub const METHODS: [(&str, &str); 6] = [
    (
        EVIDENCE,
        "the placed objects' evidence first, receptacle names and crowd votes as a prior; \
         any names, probabilities (the default)",
    ),
    (
        OPEN,
        "the open-vocabulary network: any names, probabilities (the shipped checkpoint or a \
         file)",
    ),
    (
        BENCHMARK,
        "the ConSOR-benchmark Transformer: scenes of the 67 ConSOR objects keyed \"1\"..\"k\", \
         similarities (the shipped checkpoint or a file)",
    ),
    (
        NEAREST,
        "no learning: the receptacle of the most similar placed object (embedding cosine)",
    ),
    (
        CONTEXT,
        "no learning: the nearest placed object under the similarity the placed objects \
         agree on most",
    ),
    (
        AFFINITY,
        "no learning: the Housekeep crowd votes for the receptacle's name plus the nearest \
         placed object",
    ),
];

/// What a build without the whole tool says when a method it lacks is asked for.
#[cfg(not(all(feature = "networks", feature = "baselines")))]
fn not_built(name: &str) -> ServiceError {
    ServiceError::Unprocessable(format!(
        "{name} needs the whole tool, and this consor was built without it \
         (`--no-default-features`); build it with `cargo build --release -p consor-cli`, or \
         use consor-evidence"
    ))
}

/// A method chosen by name (or a network by its checkpoint file).
#[derive(Debug, Clone, PartialEq)]
pub enum ModelChoice {
    /// `consor-evidence`, the default: any names and receptacles, probabilities; the
    /// placed objects decide whenever they discriminate, names and crowd votes are a
    /// prior (see `consor_evidence`).
    Evidence,
    /// `consor-open`: any names and receptacles, probabilities; the shipped checkpoint
    /// or a file.
    Open(Option<PathBuf>),
    /// `consor-benchmark`: scenes of the 67 ConSOR objects in the published key style,
    /// similarities; the shipped checkpoint or a file.
    Benchmark(Option<PathBuf>),
    /// `nearest`, no learning.
    Nearest,
    /// `context`, no learning.
    Context,
    /// `affinity`, no learning.
    Affinity,
}

impl ModelChoice {
    /// A method's name ([`METHODS`]) or a checkpoint file of either network (told
    /// apart by its magic bytes).
    pub fn parse(model: &str) -> Result<ModelChoice, ServiceError> {
        match model {
            EVIDENCE => Ok(ModelChoice::Evidence),
            OPEN => Ok(ModelChoice::Open(None)),
            BENCHMARK => Ok(ModelChoice::Benchmark(None)),
            NEAREST => Ok(ModelChoice::Nearest),
            CONTEXT => Ok(ModelChoice::Context),
            AFFINITY => Ok(ModelChoice::Affinity),
            path => checkpoint(PathBuf::from(path)),
        }
    }

    /// Its name ([`METHODS`]).
    pub fn name(&self) -> &'static str {
        match self {
            ModelChoice::Evidence => EVIDENCE,
            ModelChoice::Open(_) => OPEN,
            ModelChoice::Benchmark(_) => BENCHMARK,
            ModelChoice::Nearest => NEAREST,
            ModelChoice::Context => CONTEXT,
            ModelChoice::Affinity => AFFINITY,
        }
    }
}

/// The network whose checkpoint `path` is.
fn checkpoint(path: PathBuf) -> Result<ModelChoice, ServiceError> {
    let mut magic = [0u8; 8];
    let read = std::fs::File::open(&path).and_then(|mut f| {
        use std::io::Read;
        f.read(&mut magic)
    });
    let names: Vec<&str> = METHODS.iter().map(|(n, _)| *n).collect();
    match read {
        Err(e) => Err(ServiceError::Unprocessable(format!(
            "model {}: {e} (give {} or a checkpoint file)",
            path.display(),
            names.join(", ")
        ))),
        Ok(_) if &magic == b"CONSOROV" => Ok(ModelChoice::Open(Some(path))),
        Ok(_) => Ok(ModelChoice::Benchmark(Some(path))),
    }
}

/// How a method is set up beyond its choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Options {
    /// The benchmark network places one object at a time, most confident first.
    pub sequential: bool,
    /// The crowd votes of a category named like the object are left out (how an
    /// evaluation on Housekeep's annotated categories stays honest): consor-evidence
    /// and affinity.
    pub leave_own_category_out: bool,
}

/// A scene as placed: the scene (benchmark scenes come back with canonical names), each
/// table object's choice before explanation, the rules if the method inferred them.
pub type Placed = (
    NamedScene,
    Vec<Choice>,
    Option<Vec<Option<consor_evidence::Rule>>>,
);

/// The evidence placement's parts a home's memory needs: the crowd votes, the evidence
/// weights and the memory weights.
pub type MemoryParts<'e> = (
    &'e ReceptacleAffinity,
    &'e consor_evidence::Weights,
    &'e consor_evidence::memory::MemoryWeights,
);

/// A placement method as every interface runs it: its choices ([`PlaceScene`]) and
/// what an answer may ask of it besides, each a capability with a default.
pub trait PlacementMethod: PlaceScene<Error = ServiceError> + Send + Sync {
    /// The scene as placed, each table object's choice and the receptacles' rules when
    /// the method infers them: by default the scene as given and no rules.
    fn place_explained(&self, initial: &NamedScene) -> Result<Placed, ServiceError> {
        Ok((initial.clone(), self.place(initial)?, None))
    }

    /// What a home's memory needs, for the methods that read one: `None` for those
    /// that do not.
    fn memory(&self) -> Option<MemoryParts<'_>> {
        None
    }
}

/// The method chosen, loaded with what it needs, and its name and setup in words: the
/// one place a name becomes a method.
pub fn load(
    choice: &ModelChoice,
    vocabulary: &Arc<Vocabulary>,
    options: Options,
) -> Result<(Box<dyn PlacementMethod>, String), ServiceError> {
    match choice {
        ModelChoice::Evidence => EvidenceMethod::shipped(vocabulary, options),
        #[cfg(feature = "networks")]
        ModelChoice::Open(path) => crate::networks::open_method(path.as_deref(), vocabulary),
        #[cfg(feature = "networks")]
        ModelChoice::Benchmark(path) => {
            crate::networks::benchmark_method(path.as_deref(), options.sequential)
        }
        #[cfg(feature = "baselines")]
        ModelChoice::Nearest | ModelChoice::Context | ModelChoice::Affinity => {
            crate::baselines::load(choice, vocabulary, options)
        }
        #[cfg(not(all(feature = "networks", feature = "baselines")))]
        other => Err(not_built(other.name())),
    }
}

/// `consor-evidence` with its shipped weights.
struct EvidenceMethod {
    vocabulary: Arc<Vocabulary>,
    affinity: ReceptacleAffinity,
    weights: consor_evidence::Weights,
    memory: consor_evidence::memory::MemoryWeights,
    leave_own_category_out: bool,
}

impl EvidenceMethod {
    /// The shipped weights for the vocabulary's embedding, and its name in words.
    fn shipped(
        vocabulary: &Arc<Vocabulary>,
        options: Options,
    ) -> Result<(Box<dyn PlacementMethod>, String), ServiceError> {
        let method = EvidenceMethod {
            weights: consor_evidence::Weights::shipped(vocabulary.model())?,
            memory: consor_evidence::memory::MemoryWeights::shipped(vocabulary.model())?,
            affinity: ReceptacleAffinity::builtin(vocabulary)?,
            vocabulary: Arc::clone(vocabulary),
            leave_own_category_out: options.leave_own_category_out,
        };
        let name = format!(
            "consor-evidence (the placed objects' evidence first, receptacle names and crowd \
             votes as a prior; {} embedding)",
            vocabulary.model()
        );
        Ok((Box::new(method), name))
    }

    fn placer(&self) -> consor_evidence::EvidencePlacer<'_> {
        let placer =
            consor_evidence::EvidencePlacer::new(&self.vocabulary, &self.affinity, &self.weights);
        if self.leave_own_category_out {
            placer.leaving_own_category_out()
        } else {
            placer
        }
    }
}

impl PlaceScene for EvidenceMethod {
    type Error = ServiceError;

    fn score(&self) -> Score {
        Score::Probability
    }

    fn place(&self, scene: &NamedScene) -> Result<Vec<Choice>, ServiceError> {
        Ok(self.placer().place(scene)?)
    }
}

impl PlacementMethod for EvidenceMethod {
    fn place_explained(&self, initial: &NamedScene) -> Result<Placed, ServiceError> {
        let placed = self.placer().place_with_rules(initial)?;
        Ok((initial.clone(), placed.choices, Some(placed.rules)))
    }

    fn memory(&self) -> Option<MemoryParts<'_>> {
        Some((&self.affinity, &self.weights, &self.memory))
    }
}
