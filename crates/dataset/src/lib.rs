//! The ConSOR dataset: generation by the published procedure (docs/spec.md §4) and dataset
//! files in consor's own format (JSON Lines) and the authors' published format.
//!
//! A dataset is a set of [`Example`]s: a partially arranged initial scene, the goal
//! scene it was made from, the schema that made the goal and the edit distance
//! between the two.

mod config;
mod error;
mod files;
mod generate;
mod open;
mod prior;
mod stats;

pub use error::DatasetError;
pub use files::{
    detect_format, load_examples, parse_examples, write_atomic, write_examples, FileFormat,
};
pub use generate::{generate, DatasetConfig, GeneratedDataset, Progress};
pub use open::{generate_open, OpenConfig, OpenRule, OpenScene};
pub use prior::{classify, GeneratorPrior, PoolCounts, SetClass};
pub use stats::{CountPair, DatasetStats, SplitStats};

use consor_scene::{Scene, Schema};

/// One (initial, goal) pair.
#[derive(Debug, Clone, PartialEq)]
pub struct Example {
    /// Unique key, e.g. `class-aliased-id1045.dist3`.
    pub key: String,
    /// The schema that made the goal.
    pub schema: Schema,
    /// Whether the object set is aliased (its number of containers does not reveal the
    /// schema).
    pub aliased: bool,
    /// Objects moved from the goal to the table: SED(initial, goal).
    pub edit_distance: usize,
    /// The partially arranged scene.
    pub initial: Scene,
    /// The goal scene (nothing on the table).
    pub goal: Scene,
}

impl Example {
    /// The key of the goal scene this example was made from (`class-aliased-id1045`).
    pub fn goal_key(&self) -> &str {
        self.key.split('.').next().unwrap_or(&self.key)
    }
}

/// The five files of a generated dataset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SplitName {
    /// Seen objects, training.
    Train,
    /// Seen objects, validation.
    Val,
    /// Seen objects, unseen arrangements (Table I).
    Test,
    /// Unseen objects (Table II).
    UnseenTest,
    /// Unseen objects, validation (object sets disjoint from the unseen test set's).
    UnseenVal,
}

impl SplitName {
    /// All splits, in file order.
    pub const ALL: [SplitName; 5] = [
        SplitName::Train,
        SplitName::Val,
        SplitName::Test,
        SplitName::UnseenTest,
        SplitName::UnseenVal,
    ];

    /// File stem: `train`, `val`, `test`, `unseen-test`, `unseen-val`.
    pub fn name(self) -> &'static str {
        match self {
            SplitName::Train => "train",
            SplitName::Val => "val",
            SplitName::Test => "test",
            SplitName::UnseenTest => "unseen-test",
            SplitName::UnseenVal => "unseen-val",
        }
    }

    /// The split whose file stem this is.
    pub fn from_stem(stem: &str) -> Option<SplitName> {
        SplitName::ALL.into_iter().find(|s| s.name() == stem)
    }

    /// Whether its objects come from the unseen pool.
    pub fn unseen(self) -> bool {
        matches!(self, SplitName::UnseenTest | SplitName::UnseenVal)
    }
}
