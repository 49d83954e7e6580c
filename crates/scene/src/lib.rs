//! Scenes and the four organizational schemas of ConSOR.
//!
//! A [`Scene`] is a table (container id 0) and `k ≥ 1` containers (ids `1..=k`), each
//! holding object categories; several instances of one category may appear. A goal
//! scene has nothing on the table; an initial (partially arranged) scene is a goal
//! scene with some objects moved to the table.
//!
//! [`schema`] builds goal arrangements by the class, utility, affordance and
//! one-of-everything rules; [`sed`] measures how far two scenes are apart.

mod error;
mod json;
pub mod map;
pub mod memory;
pub mod named;
pub mod names;
pub mod placing;
pub mod schema;
pub mod sed;
mod text;

pub use error::{json_message, SceneError};
pub use json::{parse_scene, KnownObject};
pub use named::{
    parse_named_scene, parse_named_scene_within, within_limits, KeyStyle, NamedScene, ReadLimits,
    Receptacle, SceneOptions, SceneWith,
};
pub use names::{home_key, NameError, ObjectName, ReceptacleName};
pub use schema::{Partition, Schema};
pub use sed::scene_edit_distance;
pub use text::{decode_text, foreign_encoding, utf8_text, TextFault};

use consor_knowledge::{Knowledge, ObjectId};
use std::collections::BTreeMap;

/// A container id: 0 is the table, `1..=k` the containers.
pub type ContainerId = usize;

/// The work surface's container id.
pub const TABLE: ContainerId = 0;

/// One object instance: its category and the paper's instance index `i`
/// (0 for the first bowl of a scene, 1 for the second …).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ObjectInstance {
    /// The object category.
    pub category: ObjectId,
    /// Per-category counter, in the scene's canonical order.
    pub instance: usize,
}

/// Where one object instance is, or is to be put.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct InstancePlacement {
    /// The instance.
    pub object: ObjectInstance,
    /// Its container (0 = table).
    pub container: ContainerId,
}

/// A scene: containers `1..=k` and the table, plus the scene's object list.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Scene {
    objects: Vec<ObjectId>,
    containers: Vec<Vec<ObjectId>>,
    table: Vec<ObjectId>,
}

impl Scene {
    /// A scene whose object list is everything in the containers, then the table.
    pub fn new(containers: Vec<Vec<ObjectId>>, table: Vec<ObjectId>) -> Result<Scene, SceneError> {
        let objects = containers.iter().flatten().chain(&table).copied().collect();
        Scene::with_objects(objects, containers, table)
    }

    /// A scene with an explicit object list, which must be the multiset of what the
    /// containers and the table hold.
    pub fn with_objects(
        objects: Vec<ObjectId>,
        containers: Vec<Vec<ObjectId>>,
        table: Vec<ObjectId>,
    ) -> Result<Scene, SceneError> {
        if containers.is_empty() {
            return Err(SceneError::NoContainers);
        }
        if objects.is_empty() {
            return Err(SceneError::Empty);
        }
        let listed = counts(objects.iter());
        let placed = counts(containers.iter().flatten().chain(&table));
        if listed != placed {
            let k = Knowledge::builtin();
            let (id, l, p) = listed
                .keys()
                .chain(placed.keys())
                .map(|id| {
                    (
                        *id,
                        *listed.get(id).unwrap_or(&0),
                        *placed.get(id).unwrap_or(&0),
                    )
                })
                .find(|(_, l, p)| l != p)
                .expect("count maps differ");
            return Err(SceneError::ObjectsMismatch {
                object: k.name(id).to_string(),
                listed: l,
                placed: p,
            });
        }
        Ok(Scene {
            objects,
            containers,
            table,
        })
    }

    /// The scene's object list (the multiset of all its objects).
    pub fn objects(&self) -> &[ObjectId] {
        &self.objects
    }

    /// Number of containers `k` (the table not counted).
    pub fn num_containers(&self) -> usize {
        self.containers.len()
    }

    /// Contents of container `id` (`1..=k`), or the table for 0.
    ///
    /// # Panics
    /// If `id > k`.
    pub fn container(&self, id: ContainerId) -> &[ObjectId] {
        if id == TABLE {
            &self.table
        } else {
            &self.containers[id - 1]
        }
    }

    /// Contents of containers `1..=k`, in id order.
    pub fn containers(&self) -> &[Vec<ObjectId>] {
        &self.containers
    }

    /// Objects on the table.
    pub fn table(&self) -> &[ObjectId] {
        &self.table
    }

    /// True when nothing is on the table.
    pub fn is_arranged(&self) -> bool {
        self.table.is_empty()
    }

    /// Every object instance with its container, in canonical order: containers
    /// `1..=k` in id order, then the table; the instance index counts each category.
    pub fn placements(&self) -> Vec<InstancePlacement> {
        let mut seen: BTreeMap<ObjectId, usize> = BTreeMap::new();
        let mut out = Vec::with_capacity(self.objects.len());
        let places = (1..=self.containers.len()).chain(std::iter::once(TABLE));
        for c in places {
            for &category in self.container(c) {
                let n = seen.entry(category).or_insert(0);
                out.push(InstancePlacement {
                    object: ObjectInstance {
                        category,
                        instance: *n,
                    },
                    container: c,
                });
                *n += 1;
            }
        }
        out
    }

    /// The scene with every table object put into a container: `targets[i]` is the
    /// container (`1..=k`) of the i-th table object.
    pub fn place_table_objects(&self, targets: &[ContainerId]) -> Result<Scene, SceneError> {
        if targets.len() != self.table.len() {
            return Err(SceneError::PlacementCount {
                table: self.table.len(),
                given: targets.len(),
            });
        }
        let mut containers = self.containers.clone();
        for (&obj, &c) in self.table.iter().zip(targets) {
            if c == TABLE || c > containers.len() {
                return Err(SceneError::NoSuchContainer {
                    container: c,
                    containers: containers.len(),
                });
            }
            containers[c - 1].push(obj);
        }
        Ok(Scene {
            objects: self.objects.clone(),
            containers,
            table: Vec::new(),
        })
    }
}

fn counts<'a>(it: impl Iterator<Item = &'a ObjectId>) -> BTreeMap<ObjectId, usize> {
    let mut m = BTreeMap::new();
    for &id in it {
        *m.entry(id).or_insert(0) += 1;
    }
    m
}
