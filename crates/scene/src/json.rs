//! JSON form of a scene, the published one:
//! `{"objects": [...], "scene": {"table": [...], "1": [...], "2": [...]}}`.
//!
//! Reading accepts container keys in any order and an absent `objects` list or
//! `table`; names are resolved against [`Knowledge::builtin`]. Every problem is
//! reported through serde, so serde_json attaches the line and column.

use crate::map::FromJsonMap;
use crate::{Scene, SceneError};
use consor_knowledge::{Knowledge, ObjectId};
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};
use std::fmt;

/// An object category name, resolved on reading; written as its canonical name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KnownObject(pub ObjectId);

impl<'de> Deserialize<'de> for KnownObject {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_str(ObjectNameVisitor)
    }
}

/// Resolves the name inside `visit_str`, so serde_json reports the position of the
/// name itself rather than of what follows it.
struct ObjectNameVisitor;

impl Visitor<'_> for ObjectNameVisitor {
    type Value = KnownObject;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("an object name (a string such as \"Bowl\")")
    }

    fn visit_str<E: de::Error>(self, name: &str) -> Result<KnownObject, E> {
        Knowledge::builtin()
            .lookup(name)
            .map(KnownObject)
            .map_err(E::custom)
    }
}

impl Serialize for KnownObject {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(Knowledge::builtin().name(self.0))
    }
}

fn ids(names: Vec<KnownObject>) -> Vec<ObjectId> {
    names.into_iter().map(|n| n.0).collect()
}

/// The `scene` member: containers `1..=k` and the table.
struct ContainerMap {
    containers: Vec<Vec<ObjectId>>,
    table: Vec<ObjectId>,
}

crate::deserialize_via_map!(ContainerMap);

impl<'de> FromJsonMap<'de> for ContainerMap {
    const EXPECTING: &'static str =
        r#"a map of container ids ("1", "2", …) and "table" to lists of object names"#;

    fn from_map<A: MapAccess<'de>>(mut map: A) -> Result<ContainerMap, A::Error> {
        let mut by_id: Vec<Option<Vec<ObjectId>>> = Vec::new();
        let mut table: Option<Vec<ObjectId>> = None;
        while let Some(key) = map.next_key::<std::borrow::Cow<'de, str>>()? {
            if key == "table" {
                if table.is_some() {
                    return Err(de::Error::custom("\"table\" appears twice"));
                }
                table = Some(ids(map.next_value()?));
                continue;
            }
            let plain = !key.is_empty() && key.bytes().all(|b| b.is_ascii_digit());
            let id: usize = match key.parse() {
                Ok(id) if plain && (id == 0 || !key.starts_with('0')) => id,
                _ => {
                    return Err(de::Error::custom(format!(
                        "\"{key}\" is not a container id: use \"table\" or a number 1, 2, …"
                    )))
                }
            };
            if id == 0 {
                return Err(de::Error::custom(
                    "container id 0 is the table: name it \"table\", number containers from 1",
                ));
            }
            if id > 1000 {
                return Err(de::Error::custom(format!("container id {id} is too large")));
            }
            if by_id.len() < id {
                by_id.resize(id, None);
            }
            if by_id[id - 1].is_some() {
                return Err(de::Error::custom(format!("container {id} appears twice")));
            }
            by_id[id - 1] = Some(ids(map.next_value()?));
        }
        let k = by_id.len();
        let mut containers = Vec::with_capacity(k);
        for (i, c) in by_id.into_iter().enumerate() {
            containers.push(c.ok_or_else(|| {
                de::Error::custom(format!(
                    "container {} is missing: ids must run 1..{k} without gaps",
                    i + 1
                ))
            })?);
        }
        Ok(ContainerMap {
            containers,
            table: table.unwrap_or_default(),
        })
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    #[serde(default, deserialize_with = "crate::map::optional")]
    objects: Option<Vec<KnownObject>>,
    scene: ContainerMap,
    /// `consor arrange --json` adds its placements, questions, rules and method; reading its output back
    /// ignores them.
    #[allow(dead_code)]
    placements: Option<serde::de::IgnoredAny>,
    #[allow(dead_code)]
    method: Option<serde::de::IgnoredAny>,
    #[allow(dead_code)]
    ask: Option<serde::de::IgnoredAny>,
    #[allow(dead_code)]
    rules: Option<serde::de::IgnoredAny>,
}

crate::deserialize_via_map!(Scene);

/// Reads the fields with the derived `RawScene`, then checks the scene inside
/// `visit_map`, so serde_json attaches the position to scene-level errors too.
impl<'de> FromJsonMap<'de> for Scene {
    const EXPECTING: &'static str =
        r#"a scene: {"objects": [...], "scene": {"1": [...], "table": [...]}}"#;

    fn from_map<A: MapAccess<'de>>(map: A) -> Result<Scene, A::Error> {
        let raw = RawScene::deserialize(de::value::MapAccessDeserializer::new(map))?;
        let ContainerMap { containers, table } = raw.scene;
        match raw.objects {
            Some(objects) => Scene::with_objects(ids(objects), containers, table),
            None => Scene::new(containers, table),
        }
        .map_err(de::Error::custom)
    }
}

impl Serialize for Scene {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(2))?;
        m.serialize_entry("objects", &Names(&self.objects))?;
        m.serialize_entry("scene", &Containers(self))?;
        m.end()
    }
}

struct Names<'a>(&'a [ObjectId]);

impl Serialize for Names<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.0.iter().map(|&id| KnownObject(id)))
    }
}

struct Containers<'a>(&'a Scene);

impl Serialize for Containers<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.num_containers() + 1))?;
        for (i, c) in self.0.containers().iter().enumerate() {
            m.serialize_entry(&(i + 1).to_string(), &Names(c))?;
        }
        m.serialize_entry("table", &Names(self.0.table()))?;
        m.end()
    }
}

/// Reads a scene from JSON text; `source_name` (a file name or `<stdin>`) goes into
/// the error, with the line and column.
pub fn parse_scene(text: &str, source_name: &str) -> Result<Scene, SceneError> {
    serde_json::from_str(text).map_err(|e| SceneError::from_json(source_name, &e))
}
