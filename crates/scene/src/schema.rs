//! The four organizational schemas (docs/spec.md §3) that make goal arrangements.
//!
//! class, utility and affordance link two categories when their distance is strictly
//! below the schema's threshold and put each connected group (single-linkage
//! clustering cut at the threshold) into one container; a single group is rejected.
//! Instances of one category are at distance 0, so they always share a container and
//! the clustering runs over categories. One-of-everything puts instance `j` of every
//! category into container `j + 1`.

use crate::sed::matched_objects;
use crate::{Scene, SceneError};
use consor_knowledge::{Knowledge, ObjectId};
use pathfinding::undirected::connected_components::connected_components;
use std::fmt;
use std::str::FromStr;
use thiserror::Error;

/// An organizational schema.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Schema {
    /// WordNet class (Wu–Palmer similarity), threshold 0.3.
    Class,
    /// Retail category (utility), threshold 0.59.
    Utility,
    /// Affordance labels (Jaccard distance), threshold 0.4.
    Affordance,
    /// One of everything: each container holds one instance of every category.
    Ooe,
}

impl Schema {
    /// The schemas in the order the published generator uses them.
    pub const ALL: [Schema; 4] = [
        Schema::Class,
        Schema::Affordance,
        Schema::Ooe,
        Schema::Utility,
    ];

    /// The schemas in the order of the paper's tables.
    pub const TABLE_ORDER: [Schema; 4] = [
        Schema::Class,
        Schema::Utility,
        Schema::Ooe,
        Schema::Affordance,
    ];

    /// Name as used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Schema::Class => "class",
            Schema::Utility => "utility",
            Schema::Affordance => "affordance",
            Schema::Ooe => "ooe",
        }
    }

    /// Clustering threshold (distance strictly below links two categories).
    pub fn threshold(self) -> Option<f64> {
        match self {
            Schema::Class => Some(0.3),
            Schema::Utility => Some(0.59),
            Schema::Affordance => Some(0.4),
            Schema::Ooe => None,
        }
    }

    /// Distance between two categories under this schema (not defined for ooe).
    pub fn distance(
        self,
        knowledge: &Knowledge,
        a: ObjectId,
        b: ObjectId,
    ) -> Result<f64, SchemaError> {
        let value = match self {
            Schema::Class => knowledge.wup_similarity(a, b).map(|s| 1.0 - s),
            Schema::Utility => knowledge.retail_similarity(a, b).map(|s| 1.0 - s),
            Schema::Affordance => knowledge.affordance_distance(a, b),
            Schema::Ooe => Some(if a == b { 0.0 } else { 1.0 }),
        };
        value.ok_or_else(|| {
            let missing = [a, b]
                .into_iter()
                .find(|&x| match self {
                    Schema::Class => knowledge.object(x).synset.is_none(),
                    Schema::Utility => knowledge.object(x).retail_paths.is_empty(),
                    _ => knowledge.object(x).affordances.is_none(),
                })
                .unwrap_or(a);
            SchemaError::MissingKnowledge {
                schema: self,
                object: knowledge.name(missing).to_string(),
            }
        })
    }

    /// The goal partition of `objects` under this schema; `Ok(None)` when a clustering
    /// schema puts everything into one container (the published generator rejects it).
    pub fn goal(
        self,
        knowledge: &Knowledge,
        objects: &[ObjectId],
    ) -> Result<Option<Partition>, SchemaError> {
        if objects.is_empty() {
            return Err(SchemaError::NoObjects);
        }
        let (categories, counts) = category_counts(objects);
        let groups: Vec<Vec<ObjectId>> = match self.threshold() {
            None => {
                let m = counts.iter().copied().max().unwrap_or(0);
                (0..m)
                    .map(|j| {
                        categories
                            .iter()
                            .zip(&counts)
                            .filter(|(_, &c)| c > j)
                            .map(|(&o, _)| o)
                            .collect()
                    })
                    .collect()
            }
            Some(t) => {
                let n = categories.len();
                let mut linked = vec![false; n * n];
                for i in 0..n {
                    for j in 0..n {
                        linked[i * n + j] =
                            self.distance(knowledge, categories[i], categories[j])? < t;
                    }
                }
                // Single linkage cut at t is exactly the connected components of the
                // graph of links d < t; a dendrogram (kodama) would only add a cut step.
                let starts: Vec<usize> = (0..n).collect();
                let linked = &linked;
                let components =
                    connected_components(&starts, |&i| (0..n).filter(move |&j| linked[i * n + j]));
                if components.len() < 2 {
                    return Ok(None);
                }
                components
                    .into_iter()
                    .map(|comp| {
                        comp.into_iter()
                            .flat_map(|i| std::iter::repeat_n(categories[i], counts[i]))
                            .collect()
                    })
                    .collect()
            }
        };
        Ok(Some(Partition::new(groups)))
    }
}

impl fmt::Display for Schema {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Schema {
    type Err = SchemaError;

    fn from_str(s: &str) -> Result<Schema, SchemaError> {
        match s.to_ascii_lowercase().as_str() {
            "class" => Ok(Schema::Class),
            "utility" => Ok(Schema::Utility),
            "affordance" => Ok(Schema::Affordance),
            "ooe" | "one-of-everything" => Ok(Schema::Ooe),
            _ => Err(SchemaError::UnknownSchema(s.to_string())),
        }
    }
}

/// Why a schema could not be applied.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SchemaError {
    /// The knowledge lacks what the schema needs for an object.
    #[error("the {schema} schema needs knowledge that {object} does not have")]
    MissingKnowledge {
        /// The schema.
        schema: Schema,
        /// The object without it.
        object: String,
    },
    /// An empty object list.
    #[error("no objects given")]
    NoObjects,
    /// Not one of class, utility, affordance, ooe.
    #[error("unknown schema '{0}': expected class, utility, affordance or ooe")]
    UnknownSchema(String),
}

/// Distinct categories in order of first appearance, with their counts.
fn category_counts(objects: &[ObjectId]) -> (Vec<ObjectId>, Vec<usize>) {
    let mut cats: Vec<ObjectId> = Vec::new();
    let mut counts: Vec<usize> = Vec::new();
    for &o in objects {
        match cats.iter().position(|&c| c == o) {
            Some(i) => counts[i] += 1,
            None => {
                cats.push(o);
                counts.push(1);
            }
        }
    }
    (cats, counts)
}

/// The object list made uniform: every category as often as the most frequent one,
/// categories in order of first appearance.
pub fn uniform(objects: &[ObjectId]) -> Vec<ObjectId> {
    let (cats, counts) = category_counts(objects);
    let m = counts.iter().copied().max().unwrap_or(0);
    cats.into_iter()
        .flat_map(|c| std::iter::repeat_n(c, m))
        .collect()
}

/// Number of distinct categories.
pub fn num_categories(objects: &[ObjectId]) -> usize {
    category_counts(objects).0.len()
}

/// A goal arrangement without container identities: groups of objects, each sorted by
/// name, the groups sorted lexicographically (so equal partitions compare equal).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Partition(Vec<Vec<ObjectId>>);

impl Partition {
    /// The canonical form of these groups; empty groups are dropped.
    pub fn new(mut groups: Vec<Vec<ObjectId>>) -> Partition {
        groups.retain(|g| !g.is_empty());
        groups.iter_mut().for_each(|g| g.sort_unstable());
        groups.sort();
        Partition(groups)
    }

    /// The groups (one per container).
    pub fn groups(&self) -> &[Vec<ObjectId>] {
        &self.0
    }

    /// Number of groups, i.e. containers.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// True when there is no group.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Number of objects.
    pub fn num_objects(&self) -> usize {
        self.0.iter().map(Vec::len).sum()
    }

    /// Scene edit distance to another partition of the same objects into the same
    /// number of groups; `None` otherwise.
    pub fn distance(&self, other: &Partition) -> Option<usize> {
        if self.len() != other.len() {
            return None;
        }
        let mut a: Vec<ObjectId> = self.0.concat();
        let mut b: Vec<ObjectId> = other.0.concat();
        a.sort_unstable();
        b.sort_unstable();
        if a != b {
            return None;
        }
        Some(a.len() - matched_objects(&self.0, &other.0))
    }

    /// The goal scene that puts group `i` into container `container_ids[i]`
    /// (a permutation of `1..=k`), with `objects` as the scene's object list.
    pub fn to_scene(
        &self,
        objects: &[ObjectId],
        container_ids: &[usize],
    ) -> Result<Scene, SceneError> {
        let mut containers = vec![Vec::new(); self.len()];
        for (group, &id) in self.0.iter().zip(container_ids) {
            if id == 0 || id > self.len() {
                return Err(SceneError::NoSuchContainer {
                    container: id,
                    containers: self.len(),
                });
            }
            containers[id - 1] = group.clone();
        }
        Scene::with_objects(objects.to_vec(), containers, Vec::new())
    }

    /// Where each table object of `initial` goes if the scene is to end up as this
    /// partition: containers are matched to groups as SED matches them, then
    /// [`table_targets`] fills each container towards its group.
    pub fn targets(&self, initial: &Scene) -> Vec<crate::ContainerId> {
        let k = initial.num_containers();
        let mut groups = self.0.clone();
        groups.resize(k.max(groups.len()), Vec::new());
        groups.truncate(k);
        let matching = crate::sed::container_matching(initial.containers(), &groups);
        let aligned: Vec<Vec<ObjectId>> = matching.iter().map(|&g| groups[g].clone()).collect();
        table_targets(initial, &aligned)
    }

    /// Names of the groups' objects.
    pub fn names(&self, knowledge: &Knowledge) -> Vec<Vec<String>> {
        self.0
            .iter()
            .map(|g| g.iter().map(|&o| knowledge.name(o).to_string()).collect())
            .collect()
    }
}

/// The goal partitions of one object multiset under every schema, with the aliasing
/// verdict of the published generator (docs/spec.md §4 steps 2–3).
#[derive(Debug, Clone, PartialEq)]
pub struct SchemaGoals {
    /// class, utility, affordance on the list as given; `None` where rejected.
    pub class: Option<Partition>,
    /// See `class`.
    pub utility: Option<Partition>,
    /// See `class`.
    pub affordance: Option<Partition>,
    /// One-of-everything on the list as given.
    pub ooe: Option<Partition>,
    /// `Some(true)` when two schemas give different goals with the same objects and
    /// number of containers; `None` when some schema rejects the multiset.
    pub aliased: Option<bool>,
}

impl SchemaGoals {
    /// Applies every schema to `objects`.
    pub fn compute(
        knowledge: &Knowledge,
        objects: &[ObjectId],
    ) -> Result<SchemaGoals, SchemaError> {
        let goal = |s: Schema| s.goal(knowledge, objects);
        Ok(SchemaGoals {
            class: goal(Schema::Class)?,
            utility: goal(Schema::Utility)?,
            affordance: goal(Schema::Affordance)?,
            ooe: goal(Schema::Ooe)?,
            aliased: is_aliased(knowledge, objects)?,
        })
    }

    /// The partition of one schema.
    pub fn get(&self, schema: Schema) -> Option<&Partition> {
        match schema {
            Schema::Class => self.class.as_ref(),
            Schema::Utility => self.utility.as_ref(),
            Schema::Affordance => self.affordance.as_ref(),
            Schema::Ooe => self.ooe.as_ref(),
        }
    }
}

/// The dataset's goal of every schema for `objects` (one-of-everything on the uniform
/// list), in [`Schema::ALL`] order; `None` when some schema rejects the multiset.
pub fn dataset_goals(
    knowledge: &Knowledge,
    objects: &[ObjectId],
) -> Result<Option<[Partition; 4]>, SchemaError> {
    let uniform_list = uniform(objects);
    let mut out = Vec::with_capacity(4);
    for s in Schema::ALL {
        let list = if s == Schema::Ooe {
            &uniform_list
        } else {
            objects
        };
        match s.goal(knowledge, list)? {
            Some(p) => out.push(p),
            None => return Ok(None),
        }
    }
    Ok(Some(out.try_into().expect("four schemas")))
}

/// docs/spec.md §4 step 3: whether two schemas give goals with the same objects and number of
/// containers but a non-zero edit distance, in the dataset version (one-of-everything
/// on the uniform list) or with every schema on the uniform list. `None` when some
/// schema rejects the multiset.
pub fn is_aliased(
    knowledge: &Knowledge,
    objects: &[ObjectId],
) -> Result<Option<bool>, SchemaError> {
    let Some(normal) = dataset_goals(knowledge, objects)? else {
        return Ok(None);
    };
    let uniform_list = uniform(objects);
    let mut on_uniform = Vec::with_capacity(4);
    for s in Schema::ALL {
        match s.goal(knowledge, &uniform_list)? {
            Some(p) => on_uniform.push(p),
            None => return Ok(None),
        }
    }
    Ok(Some(
        has_aliased_pair(&normal) || has_aliased_pair(&on_uniform),
    ))
}

fn has_aliased_pair(goals: &[Partition]) -> bool {
    goals.iter().enumerate().any(|(i, a)| {
        goals[i + 1..]
            .iter()
            .any(|b| matches!(a.distance(b), Some(d) if d > 0))
    })
}

/// True when some partition has one container per category ("pure class", which the
/// published generator caps at 5 %).
pub fn is_pure_class(goals: &[Partition], objects: &[ObjectId]) -> bool {
    let n = num_categories(objects);
    goals.iter().any(|p| p.len() == n)
}

impl serde::Serialize for Schema {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> serde::Deserialize<'de> for Schema {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = <std::borrow::Cow<'de, str>>::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// Where each table object of `initial` goes so that container `c` ends up holding
/// `contents[c - 1]`: each container takes as many of a category as it lacks, the first
/// container that lacks the object's category wins, and container 1 takes what fits
/// nowhere (when `contents` does not fit the scene).
pub fn table_targets(initial: &Scene, contents: &[Vec<ObjectId>]) -> Vec<crate::ContainerId> {
    let mut missing: Vec<Vec<ObjectId>> = (0..initial.num_containers())
        .map(|c| {
            let mut need = contents.get(c).cloned().unwrap_or_default();
            for o in &initial.containers()[c] {
                if let Some(i) = need.iter().position(|x| x == o) {
                    need.swap_remove(i);
                }
            }
            need
        })
        .collect();
    initial
        .table()
        .iter()
        .map(|o| {
            for (c, need) in missing.iter_mut().enumerate() {
                if let Some(i) = need.iter().position(|x| x == o) {
                    need.swap_remove(i);
                    return c + 1;
                }
            }
            1
        })
        .collect()
}
