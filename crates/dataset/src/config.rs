//! The generator's settings.

use serde::Serialize;

/// Settings of the generator; [`Default`] gives the published ones.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct DatasetConfig {
    /// Seed of every random choice (default: the published generator's 843846553).
    pub seed: u64,
    /// Seen-object goal scenes per schema, split 90/5/5 (default 2200).
    pub goal_scenes_per_schema: usize,
    /// Unseen-object goal scenes per schema, all test (default 174).
    pub unseen_goal_scenes_per_schema: usize,
    /// Fewest categories in an object set (4).
    pub min_categories: usize,
    /// Most categories in an object set (6).
    pub max_categories: usize,
    /// Most instances of one category (4).
    pub max_instances: usize,
}

impl Default for DatasetConfig {
    fn default() -> Self {
        DatasetConfig {
            seed: 843_846_553,
            goal_scenes_per_schema: 2200,
            unseen_goal_scenes_per_schema: 174,
            min_categories: 4,
            max_categories: 6,
            max_instances: 4,
        }
    }
}
