//! Counts of a generated dataset, written to `stats.json` and printed as a summary.

use crate::DatasetConfig;
use crate::SplitName;
use consor_scene::{Scene, Schema};
use serde::Serialize;
use std::collections::BTreeMap;

/// Goal scenes and the examples made from them.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq, Eq)]
pub struct CountPair {
    /// Goal scenes.
    pub goal_scenes: usize,
    /// (initial, goal) examples.
    pub examples: usize,
}

/// Counts of one split.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SplitStats {
    /// All of the split.
    pub total: CountPair,
    /// Per schema, then per aliasing class (`aliased`, `unaliased`).
    pub by_schema: BTreeMap<String, BTreeMap<String, CountPair>>,
    /// Most objects in one scene.
    pub max_objects: usize,
    /// Most containers in one scene.
    pub max_containers: usize,
}

/// Sampling counts of one pool of categories.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SamplingStats {
    /// Distinct category sets drawn.
    pub object_sets_drawn: usize,
    /// Of those, rejected because a schema put everything into one container.
    pub rejected_single_container: usize,
}

/// Everything `stats.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct DatasetStats {
    /// The configuration that made the dataset.
    pub config: DatasetConfig,
    /// Per split, by file stem.
    pub splits: BTreeMap<String, SplitStats>,
    /// Per pool (`seen`, `unseen`).
    pub sampling: BTreeMap<String, SamplingStats>,
    /// Most objects in one scene over all splits.
    pub max_objects: usize,
    /// Most containers in one scene over all splits.
    pub max_containers: usize,
}

impl DatasetStats {
    pub(crate) fn new(config: DatasetConfig) -> Self {
        DatasetStats {
            config,
            splits: BTreeMap::new(),
            sampling: BTreeMap::new(),
            max_objects: 0,
            max_containers: 0,
        }
    }

    pub(crate) fn record_sampling(&mut self, pool: &str, drawn: usize, rejected: usize) {
        self.sampling.insert(
            pool.to_string(),
            SamplingStats {
                object_sets_drawn: drawn,
                rejected_single_container: rejected,
            },
        );
    }

    fn cell(
        &mut self,
        split: SplitName,
        schema: Schema,
        aliased: bool,
    ) -> (&mut SplitStats, String, String) {
        let s = self.splits.entry(split.name().to_string()).or_default();
        let class = if aliased { "aliased" } else { "unaliased" };
        (s, schema.name().to_string(), class.to_string())
    }

    /// Counts a goal scene of `split`.
    pub(crate) fn record_goal(
        &mut self,
        split: SplitName,
        schema: Schema,
        aliased: bool,
        scene: &Scene,
    ) {
        let n = scene.objects().len();
        let k = scene.num_containers();
        self.max_objects = self.max_objects.max(n);
        self.max_containers = self.max_containers.max(k);
        let (s, schema, class) = self.cell(split, schema, aliased);
        s.total.goal_scenes += 1;
        s.max_objects = s.max_objects.max(n);
        s.max_containers = s.max_containers.max(k);
        s.by_schema
            .entry(schema)
            .or_default()
            .entry(class)
            .or_default()
            .goal_scenes += 1;
    }

    /// Counts the examples made from a goal scene of `split`.
    pub(crate) fn record_examples(
        &mut self,
        split: SplitName,
        schema: Schema,
        aliased: bool,
        examples: usize,
    ) {
        let (s, schema, class) = self.cell(split, schema, aliased);
        s.total.examples += examples;
        s.by_schema
            .entry(schema)
            .or_default()
            .entry(class)
            .or_default()
            .examples += examples;
    }

    /// A readable summary table: per split and schema, goal scenes and examples of
    /// each aliasing class.
    pub fn summary(&self) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{:<12} {:<11} {:>19} {:>19}",
            "split", "schema", "aliased goals/ex.", "unaliased goals/ex."
        );
        for split in SplitName::ALL {
            let Some(s) = self.splits.get(split.name()) else {
                continue;
            };
            for (schema, by) in &s.by_schema {
                let cell = |class: &str| {
                    let c = by.get(class).copied().unwrap_or_default();
                    format!("{} / {}", c.goal_scenes, c.examples)
                };
                let _ = writeln!(
                    out,
                    "{:<12} {:<11} {:>19} {:>19}",
                    split.name(),
                    schema,
                    cell("aliased"),
                    cell("unaliased")
                );
            }
            let _ = writeln!(
                out,
                "{:<12} {:<11} {:>39}",
                split.name(),
                "total",
                format!(
                    "{} goal scenes / {} examples",
                    s.total.goal_scenes, s.total.examples
                )
            );
        }
        let _ = write!(
            out,
            "at most {} objects and {} containers per scene",
            self.max_objects, self.max_containers
        );
        out
    }
}
