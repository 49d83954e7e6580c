//! Every placement method by its one name: the registry that `consor arrange`, the
//! server, Python and the household evaluations (`consor eval`, `consor fit-evidence`'s
//! neighbours) all load methods from.
//!
//! A method is a [`PlaceScene`] that owns what it needs; [`PlacementMethod`] adds what
//! an answer may ask of it beyond its choices (the receptacles' rules, the scene named
//! as it places it, a home's memory), each with a default. A new method is one type
//! that implements [`PlaceScene`] and [`PlacementMethod`] and one entry of
//! [`METHODS`].

use crate::ServiceError;
use consor_knowledge::open::Vocabulary;
use consor_knowledge::receptacle_affinity::ReceptacleAffinity;
use consor_scene::placing::{Choice, PlaceScene, Score};
use consor_scene::NamedScene;
use std::path::{Path, PathBuf};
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

/// One method of the registry: its one name, a line on it, and how it is loaded (with
/// the checkpoint file of a network, when one is given).
pub struct MethodEntry {
    /// Its name in the CLI, HTTP, Python and reports.
    pub name: &'static str,
    /// One line on what it is.
    pub help: &'static str,
    load: Loader,
}

/// What a loaded method is: the method, and its name and setup in words.
type Loaded = Result<(Box<dyn PlacementMethod>, String), ServiceError>;

/// How a method is loaded: from the knowledge of names, a checkpoint file (networks
/// only) and the options.
type Loader = fn(&Arc<Vocabulary>, Option<&Path>, Options) -> Loaded;

/// Every placement method, in the order help lists them: a new method is one type
/// implementing [`PlaceScene`] and [`PlacementMethod`] and one entry here.
pub const METHODS: [MethodEntry; 6] = [
    MethodEntry {
        name: EVIDENCE,
        help: "the placed objects' evidence first, receptacle names and crowd votes as a \
               prior; any names, probabilities (the default)",
        load: |vocabulary, _, options| EvidenceMethod::shipped(vocabulary, options),
    },
    MethodEntry {
        name: OPEN,
        help: "the open-vocabulary network: any names, probabilities (the shipped checkpoint \
               or a file)",
        load: open_network,
    },
    MethodEntry {
        name: BENCHMARK,
        help: "the ConSOR-benchmark Transformer: scenes of the 67 ConSOR objects keyed \
               \"1\"..\"k\", similarities (the shipped checkpoint or a file)",
        load: benchmark_network,
    },
    MethodEntry {
        name: NEAREST,
        help: "no learning: the receptacle of the most similar placed object (embedding \
               cosine)",
        load: |vocabulary, _, options| baseline(NEAREST, vocabulary, options),
    },
    MethodEntry {
        name: CONTEXT,
        help: "no learning: the nearest placed object under the similarity the placed \
               objects agree on most",
        load: |vocabulary, _, options| baseline(CONTEXT, vocabulary, options),
    },
    MethodEntry {
        name: AFFINITY,
        help: "no learning: the Housekeep crowd votes for the receptacle's name plus the \
               nearest placed object",
        load: |vocabulary, _, options| baseline(AFFINITY, vocabulary, options),
    },
];

#[cfg(feature = "networks")]
fn open_network(vocabulary: &Arc<Vocabulary>, checkpoint: Option<&Path>, _: Options) -> Loaded {
    crate::networks::open_method(checkpoint, vocabulary)
}

#[cfg(feature = "networks")]
fn benchmark_network(_: &Arc<Vocabulary>, checkpoint: Option<&Path>, options: Options) -> Loaded {
    crate::networks::benchmark_method(checkpoint, options.sequential)
}

#[cfg(not(feature = "networks"))]
fn open_network(_: &Arc<Vocabulary>, _: Option<&Path>, _: Options) -> Loaded {
    Err(not_built(OPEN))
}

#[cfg(not(feature = "networks"))]
fn benchmark_network(_: &Arc<Vocabulary>, _: Option<&Path>, _: Options) -> Loaded {
    Err(not_built(BENCHMARK))
}

#[cfg(feature = "baselines")]
fn baseline(name: &'static str, vocabulary: &Arc<Vocabulary>, options: Options) -> Loaded {
    crate::baselines::load(name, vocabulary, options)
}

#[cfg(not(feature = "baselines"))]
fn baseline(name: &'static str, _: &Arc<Vocabulary>, _: Options) -> Loaded {
    Err(not_built(name))
}

/// What a build without the whole tool says when a method it lacks is asked for.
#[cfg(not(all(feature = "networks", feature = "baselines")))]
fn not_built(name: &str) -> ServiceError {
    ServiceError::Unprocessable(format!(
        "{name} needs the whole tool, and this consor was built without it \
         (`--no-default-features`); build it with `cargo build --release -p consor-cli`, or \
         use consor-evidence"
    ))
}

/// A method chosen by name, or a network by its checkpoint file.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelChoice {
    name: &'static str,
    checkpoint: Option<PathBuf>,
}

impl ModelChoice {
    /// `consor-evidence`, the default.
    pub fn evidence() -> ModelChoice {
        ModelChoice {
            name: EVIDENCE,
            checkpoint: None,
        }
    }

    /// The open network with its checkpoint file (`None`: the shipped one).
    pub fn open(checkpoint: Option<PathBuf>) -> ModelChoice {
        ModelChoice {
            name: OPEN,
            checkpoint,
        }
    }

    /// The method of the registry called `name` ([`METHODS`]), if there is one.
    pub fn named(name: &str) -> Option<ModelChoice> {
        METHODS
            .iter()
            .find(|m| m.name == name)
            .map(|m| ModelChoice {
                name: m.name,
                checkpoint: None,
            })
    }

    /// A method's name ([`METHODS`]) or a checkpoint file of either network (told
    /// apart by its magic bytes).
    pub fn parse(model: &str) -> Result<ModelChoice, ServiceError> {
        match ModelChoice::named(model) {
            Some(choice) => Ok(choice),
            None => checkpoint(PathBuf::from(model)),
        }
    }

    /// Its name ([`METHODS`]).
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// Its entry of the registry.
    fn entry(&self) -> &'static MethodEntry {
        METHODS
            .iter()
            .find(|m| m.name == self.name)
            .expect("a choice is made of a name of the registry")
    }
}

/// The network whose checkpoint `path` is.
fn checkpoint(path: PathBuf) -> Result<ModelChoice, ServiceError> {
    let mut magic = [0u8; 8];
    let read = std::fs::File::open(&path).and_then(|mut f| {
        use std::io::Read;
        f.read(&mut magic)
    });
    let name = match read {
        Err(e) => {
            let names: Vec<&str> = METHODS.iter().map(|m| m.name).collect();
            return Err(ServiceError::Unprocessable(format!(
                "model {}: {e} (give {} or a checkpoint file)",
                path.display(),
                names.join(", ")
            )));
        }
        Ok(_) if &magic == b"CONSOROV" => OPEN,
        Ok(_) => BENCHMARK,
    };
    Ok(ModelChoice {
        name,
        checkpoint: Some(path),
    })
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

/// The method chosen, loaded with what it needs, and its name and setup in words.
pub fn load(choice: &ModelChoice, vocabulary: &Arc<Vocabulary>, options: Options) -> Loaded {
    (choice.entry().load)(vocabulary, choice.checkpoint.as_deref(), options)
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
    fn shipped(vocabulary: &Arc<Vocabulary>, options: Options) -> Loaded {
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
