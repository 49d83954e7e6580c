//! Scenes of a real home: free-text object names and named receptacles.
//!
//! The JSON is the published scene format with any receptacle names as keys:
//!
//! ```json
//! {"scene": {"table": ["Folgers instant coffee"], "pantry": ["rice"], "top drawer": []}}
//! ```
//!
//! - When every key besides `"table"` is a plain number, the scene is in the published
//!   key style: ids `1..k` without gaps, in any order, written back in id order.
//! - Otherwise every key besides `"table"` is a receptacle name: trimmed, non-empty, at
//!   most [`MAX_RECEPTACLE_NAME`] characters, unique after trimming, case kept; a key
//!   that is "table" in another case or with spaces is refused. Receptacles keep the
//!   input's order.
//! - Object names are free text: trimmed, non-empty, at most [`MAX_OBJECT_NAME`]
//!   characters, no control characters. A repeated name is a repeated instance.
//! - `objects`, if given, must be the multiset of everything in the scene.

use crate::map::FromJsonMap;
use crate::names::{shown, ObjectName, ReceptacleName};
use crate::{Scene, SceneError};
use consor_knowledge::{Knowledge, ObjectId};
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};
use std::cell::Cell;
use std::collections::{BTreeMap, HashSet};
use std::fmt;

pub use crate::names::{MAX_OBJECT_NAME, MAX_RECEPTACLE_NAME};

/// The most objects and receptacles a scene read under [`within_limits`] (or by
/// [`parse_named_scene_within`]) may hold: reading stops where one is passed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadLimits {
    /// Objects in the receptacles and on the table together.
    pub max_objects: usize,
    /// Receptacles besides the table.
    pub max_receptacles: usize,
}

thread_local! {
    /// The limits scenes are read under on this thread, if any.
    static LIMITS: Cell<Option<ReadLimits>> = const { Cell::new(None) };
    /// Whether a scene read under them passed one.
    static PASSED: Cell<bool> = const { Cell::new(false) };
    /// Objects read so far in the scene being read.
    static OBJECTS: Cell<usize> = const { Cell::new(0) };
}

/// Runs `read` with every [`NamedScene`] deserialized on this thread meanwhile (from any
/// serde format, inside any type that holds one) read under `limits`: refused as soon
/// as it holds one receptacle or object too many. Returns what `read` returned and
/// whether a scene was refused for a limit.
//
// serde's `Deserialize` takes no arguments, and a `DeserializeSeed` would have to be
// threaded through every type a scene is read inside (a request, a dataset line), so
// the limits are scoped to the thread for the call instead.
pub fn within_limits<T>(limits: ReadLimits, read: impl FnOnce() -> T) -> (T, bool) {
    struct Restore(Option<ReadLimits>, bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            LIMITS.set(self.0);
            PASSED.set(self.1);
        }
    }
    let restore = Restore(LIMITS.replace(Some(limits)), PASSED.replace(false));
    let out = read();
    let passed = PASSED.get();
    drop(restore);
    (out, passed)
}

/// Counts `n` more objects of the scene being read against the limits, if any.
fn count_objects<E: de::Error>(n: usize) -> Result<(), E> {
    let total = OBJECTS.get() + n;
    OBJECTS.set(total);
    match LIMITS.get() {
        Some(l) if total > l.max_objects => {
            PASSED.set(true);
            Err(E::custom(format!(
                "the scene holds more than {0} objects; at most {0} are taken",
                l.max_objects
            )))
        }
        _ => Ok(()),
    }
}

/// A receptacle and what it holds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Receptacle {
    /// Its name as given (trimmed): `"top drawer"`, or `"1"` in the published style.
    pub name: String,
    /// Object names, in order.
    pub objects: Vec<String>,
}

/// How the receptacles were keyed in the input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyStyle {
    /// `"1"`..`"k"`, the published format.
    Numbered,
    /// Any names.
    Named,
}

/// A scene with free-text object names and named receptacles.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NamedScene {
    objects: Vec<String>,
    receptacles: Vec<Receptacle>,
    table: Vec<String>,
    style: KeyStyle,
}

impl NamedScene {
    /// A scene from receptacles and the table; the object list is everything in the
    /// receptacles, then the table.
    pub fn new(receptacles: Vec<Receptacle>, table: Vec<String>) -> Result<NamedScene, SceneError> {
        let objects = receptacles
            .iter()
            .flat_map(|r| r.objects.iter())
            .chain(&table)
            .cloned()
            .collect();
        NamedScene::checked(objects, receptacles, table, KeyStyle::Named)
    }

    fn checked(
        objects: Vec<String>,
        receptacles: Vec<Receptacle>,
        table: Vec<String>,
        style: KeyStyle,
    ) -> Result<NamedScene, SceneError> {
        if receptacles.is_empty() {
            return Err(SceneError::NoContainers);
        }
        let mut seen: HashSet<&str> = HashSet::with_capacity(receptacles.len());
        for r in &receptacles {
            check_receptacle_name(&r.name).map_err(SceneError::Invalid)?;
            if r.name.trim() != r.name {
                return Err(SceneError::Invalid(format!(
                    "receptacle name {} is not trimmed",
                    shown(&r.name)
                )));
            }
            if !seen.insert(&r.name) {
                return Err(SceneError::Invalid(format!(
                    "receptacle {} appears twice",
                    shown(&r.name)
                )));
            }
        }
        let placed: Vec<&String> = receptacles
            .iter()
            .flat_map(|r| &r.objects)
            .chain(&table)
            .collect();
        if placed.is_empty() {
            return Err(SceneError::Empty);
        }
        for name in placed.iter().copied().chain(&objects) {
            check_object_name(name).map_err(SceneError::Invalid)?;
        }
        let listed = counts(objects.iter());
        let held = counts(placed.into_iter());
        if listed != held {
            let (object, l, p) = listed
                .keys()
                .chain(held.keys())
                .map(|o| (*o, *listed.get(o).unwrap_or(&0), *held.get(o).unwrap_or(&0)))
                .find(|(_, l, p)| l != p)
                .expect("count maps differ");
            return Err(SceneError::ObjectsMismatch {
                object: object.to_string(),
                listed: l,
                placed: p,
            });
        }
        Ok(NamedScene {
            objects,
            receptacles,
            table,
            style,
        })
    }

    /// Every object name in the scene.
    pub fn objects(&self) -> &[String] {
        &self.objects
    }

    /// The receptacles, in the input's order (id order in the published style).
    pub fn receptacles(&self) -> &[Receptacle] {
        &self.receptacles
    }

    /// Objects on the table, to be put away.
    pub fn table(&self) -> &[String] {
        &self.table
    }

    /// Every placed object with its receptacle index, receptacle by receptacle.
    pub fn placed(&self) -> Vec<(usize, &str)> {
        self.receptacles
            .iter()
            .enumerate()
            .flat_map(|(r, x)| x.objects.iter().map(move |o| (r, o.as_str())))
            .collect()
    }

    /// The names of the placed objects (receptacle by receptacle), then of the table's.
    pub fn placed_then_table(&self) -> Vec<&str> {
        self.placed()
            .into_iter()
            .map(|p| p.1)
            .chain(self.table.iter().map(String::as_str))
            .collect()
    }

    /// How the input keyed its receptacles.
    pub fn key_style(&self) -> KeyStyle {
        self.style
    }

    /// The same scene as a ConSOR benchmark [`Scene`] (receptacle `i` is container
    /// `i + 1`), when every object name is a known object.
    pub fn to_known(&self, knowledge: &Knowledge) -> Option<Scene> {
        let ids = |names: &[String]| -> Option<Vec<ObjectId>> {
            names.iter().map(|n| knowledge.lookup(n).ok()).collect()
        };
        let containers = self
            .receptacles
            .iter()
            .map(|r| ids(&r.objects))
            .collect::<Option<Vec<_>>>()?;
        Scene::with_objects(ids(&self.objects)?, containers, ids(&self.table)?).ok()
    }

    /// A benchmark scene in the published key style, with canonical object names.
    pub fn from_known(scene: &Scene, knowledge: &Knowledge) -> NamedScene {
        let names = |ids: &[ObjectId]| -> Vec<String> {
            ids.iter()
                .map(|&id| knowledge.name(id).to_string())
                .collect()
        };
        NamedScene {
            objects: names(scene.objects()),
            receptacles: scene
                .containers()
                .iter()
                .enumerate()
                .map(|(i, c)| Receptacle {
                    name: (i + 1).to_string(),
                    objects: names(c),
                })
                .collect(),
            table: names(scene.table()),
            style: KeyStyle::Numbered,
        }
    }

    /// The scene with the `i`-th table object put into receptacle `targets[i]`
    /// (an index into [`NamedScene::receptacles`]).
    pub fn place_table_objects(&self, targets: &[usize]) -> Result<NamedScene, SceneError> {
        let some: Vec<Option<usize>> = targets.iter().copied().map(Some).collect();
        self.place_some_table_objects(&some)
    }

    /// The scene with the `i`-th table object put into receptacle `targets[i]`, or left
    /// on the table where `targets[i]` is `None` (in table order).
    pub fn place_some_table_objects(
        &self,
        targets: &[Option<usize>],
    ) -> Result<NamedScene, SceneError> {
        if targets.len() != self.table.len() {
            return Err(SceneError::PlacementCount {
                table: self.table.len(),
                given: targets.len(),
            });
        }
        let mut receptacles = self.receptacles.clone();
        let mut table = Vec::new();
        for (obj, &r) in self.table.iter().zip(targets) {
            let Some(r) = r else {
                table.push(obj.clone());
                continue;
            };
            let n = receptacles.len();
            receptacles
                .get_mut(r)
                .ok_or(SceneError::NoSuchContainer {
                    container: r + 1,
                    containers: n,
                })?
                .objects
                .push(obj.clone());
        }
        Ok(NamedScene {
            objects: self.objects.clone(),
            receptacles,
            table,
            style: self.style,
        })
    }
}

/// Why a receptacle name is refused, if it is ([`ReceptacleName::check`]).
fn check_receptacle_name(name: &str) -> Result<(), String> {
    ReceptacleName::check(name).map_err(|e| e.to_string())
}

/// Why an object name is refused, if it is ([`ObjectName::check`]).
fn check_object_name(name: &str) -> Result<(), String> {
    ObjectName::check(name).map_err(|e| e.to_string())
}

fn counts<'a>(it: impl Iterator<Item = &'a String>) -> BTreeMap<&'a str, usize> {
    let mut m = BTreeMap::new();
    for s in it {
        *m.entry(s.as_str()).or_insert(0) += 1;
    }
    m
}

/// A receptacle's or the table's objects, counted against the limits as they are read.
struct ObjectList(Vec<ObjectText>);

impl<'de> Deserialize<'de> for ObjectList {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = ObjectList;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                // what serde says for a Vec, as the messages always said
                f.write_str("a sequence")
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<ObjectList, A::Error> {
                let mut objects = Vec::new();
                while let Some(o) = seq.next_element::<ObjectText>()? {
                    count_objects(1)?;
                    objects.push(o);
                }
                Ok(ObjectList(objects))
            }
        }
        d.deserialize_seq(V)
    }
}

/// An object name, checked and trimmed as it is read (so errors carry its position).
struct ObjectText(String);

impl<'de> Deserialize<'de> for ObjectText {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = ObjectText;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an object name (a string such as \"coffee mug\")")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<ObjectText, E> {
                check_object_name(s).map_err(E::custom)?;
                Ok(ObjectText(s.trim().to_string()))
            }
        }
        d.deserialize_str(V)
    }
}

fn texts(v: Vec<ObjectText>) -> Vec<String> {
    v.into_iter().map(|t| t.0).collect()
}

struct ReceptacleMap {
    receptacles: Vec<Receptacle>,
    table: Vec<String>,
    style: KeyStyle,
}

crate::deserialize_via_map!(ReceptacleMap);

impl<'de> FromJsonMap<'de> for ReceptacleMap {
    const EXPECTING: &'static str =
        r#"a map of receptacle names (or ids "1", "2", …) and "table" to lists of object names"#;

    fn from_map<A: MapAccess<'de>>(mut map: A) -> Result<ReceptacleMap, A::Error> {
        let mut entries: Vec<(String, Vec<String>)> = Vec::new();
        let mut names: HashSet<String> = HashSet::new();
        let mut table: Option<Vec<String>> = None;
        let max_receptacles = LIMITS.get().map(|l| l.max_receptacles);
        OBJECTS.set(0);
        while let Some(key) = map.next_key::<std::borrow::Cow<'de, str>>()? {
            if key == "table" {
                if table.is_some() {
                    return Err(de::Error::custom("\"table\" appears twice"));
                }
                table = Some(texts(map.next_value::<ObjectList>()?.0));
                continue;
            }
            let name = key.trim();
            check_receptacle_name(name).map_err(de::Error::custom)?;
            if !names.insert(name.to_string()) {
                return Err(de::Error::custom(format!(
                    "receptacle {} appears twice (names are compared after trimming spaces)",
                    shown(name)
                )));
            }
            if max_receptacles.is_some_and(|max| entries.len() == max) {
                PASSED.set(true);
                return Err(de::Error::custom(format!(
                    "the scene has more than {0} receptacles; at most {0} are taken",
                    entries.len()
                )));
            }
            entries.push((name.to_string(), texts(map.next_value::<ObjectList>()?.0)));
        }
        if entries.is_empty() {
            return Err(de::Error::custom(
                "the scene has no receptacles besides the table",
            ));
        }
        let numbered = entries
            .iter()
            .all(|(n, _)| n.bytes().all(|b| b.is_ascii_digit()));
        let style = if numbered {
            KeyStyle::Numbered
        } else {
            KeyStyle::Named
        };
        if numbered {
            let mut by_id: Vec<Option<Receptacle>> = vec![None; entries.len()];
            for (name, objects) in entries {
                let k = by_id.len();
                let id: usize = match name.parse() {
                    Ok(id) if (1..=k).contains(&id) && !name.starts_with('0') => id,
                    _ => {
                        return Err(de::Error::custom(format!(
                            "container id \"{name}\": with numbered keys, ids must run 1..{k} without gaps (container id 0 is the table: name it \"table\")"
                        )))
                    }
                };
                by_id[id - 1] = Some(Receptacle { name, objects });
            }
            let receptacles = by_id
                .into_iter()
                .map(|r| r.expect("ids are 1..k, each once"))
                .collect();
            return Ok(ReceptacleMap {
                receptacles,
                table: table.unwrap_or_default(),
                style,
            });
        }
        Ok(ReceptacleMap {
            receptacles: entries
                .into_iter()
                .map(|(name, objects)| Receptacle { name, objects })
                .collect(),
            table: table.unwrap_or_default(),
            style,
        })
    }
}

/// The keys a request adds to a scene's JSON object beside the scene's own
/// (`"ask_below"` beside `"objects"` and `"scene"`), read by [`SceneWith`] in the
/// scene's one pass.
pub trait SceneOptions<'de>: Default {
    /// The added keys.
    const KEYS: &'static [&'static str];
    /// Reads the value of `key`, one of [`Self::KEYS`] (refusing a second one).
    fn read_value<A: MapAccess<'de>>(&mut self, key: &str, map: &mut A) -> Result<(), A::Error>;
}

/// No added keys: a scene alone.
impl<'de> SceneOptions<'de> for () {
    const KEYS: &'static [&'static str] = &[];
    fn read_value<A: MapAccess<'de>>(&mut self, key: &str, _: &mut A) -> Result<(), A::Error> {
        Err(de::Error::unknown_field(key, &[]))
    }
}

/// A scene and the options a request adds beside its keys, in one JSON object.
///
/// Read in one pass, so the read limits ([`within_limits`]) stop it where it passes
/// one: serde's `flatten` would first copy the whole object into memory.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneWith<O> {
    /// The scene.
    pub scene: NamedScene,
    /// The added keys' values.
    pub options: O,
}

/// Keys of `consor arrange --json`'s output, ignored when it is read back as a scene.
const OUTPUT_KEYS: [&str; 4] = ["placements", "method", "ask", "rules"];

impl<'de, O: SceneOptions<'de>> FromJsonMap<'de> for SceneWith<O> {
    const EXPECTING: &'static str =
        r#"a scene: {"objects": [...], "scene": {"pantry": [...], "table": [...]}}"#;

    fn from_map<A: MapAccess<'de>>(mut map: A) -> Result<SceneWith<O>, A::Error> {
        let mut listed: Option<Vec<ObjectText>> = None;
        let mut scene: Option<ReceptacleMap> = None;
        let mut options = O::default();
        let mut ignored = [false; OUTPUT_KEYS.len()];
        while let Some(key) = map.next_key::<std::borrow::Cow<'de, str>>()? {
            match key.as_ref() {
                "objects" if listed.is_some() => return Err(de::Error::duplicate_field("objects")),
                "objects" => {
                    listed = Some(map.next_value::<crate::map::NotNull<Vec<ObjectText>>>()?.0)
                }
                "scene" if scene.is_some() => return Err(de::Error::duplicate_field("scene")),
                "scene" => scene = Some(map.next_value()?),
                k if O::KEYS.contains(&k) => options.read_value(k, &mut map)?,
                k => match OUTPUT_KEYS.iter().position(|o| *o == k) {
                    Some(i) if ignored[i] => {
                        return Err(de::Error::duplicate_field(OUTPUT_KEYS[i]))
                    }
                    Some(i) => {
                        ignored[i] = true;
                        map.next_value::<de::IgnoredAny>()?;
                    }
                    None => {
                        let expected: Vec<String> = ["objects", "scene"]
                            .iter()
                            .chain(O::KEYS)
                            .chain(&OUTPUT_KEYS)
                            .map(|k| format!("`{k}`"))
                            .collect();
                        // serde's own wording for an unknown field
                        return Err(de::Error::custom(format_args!(
                            "unknown field `{k}`, expected one of {}",
                            expected.join(", ")
                        )));
                    }
                },
            }
        }
        let ReceptacleMap {
            receptacles,
            table,
            style,
        } = scene.ok_or_else(|| de::Error::missing_field("scene"))?;
        let objects = match listed {
            Some(o) => {
                if let Some(l) = LIMITS.get().filter(|l| o.len() > l.max_objects) {
                    PASSED.set(true);
                    return Err(de::Error::custom(format!(
                        "the scene's objects list holds {} objects; at most {} are taken",
                        o.len(),
                        l.max_objects
                    )));
                }
                texts(o)
            }
            None => receptacles
                .iter()
                .flat_map(|r| r.objects.iter())
                .chain(&table)
                .cloned()
                .collect(),
        };
        let scene =
            NamedScene::checked(objects, receptacles, table, style).map_err(de::Error::custom)?;
        Ok(SceneWith { scene, options })
    }
}

impl<'de, O: SceneOptions<'de>> Deserialize<'de> for SceneWith<O> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        crate::map::deserialize_map(d)
    }
}

impl<'de> Deserialize<'de> for NamedScene {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        SceneWith::<()>::deserialize(d).map(|s| s.scene)
    }
}

impl Serialize for NamedScene {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        struct Contents<'a>(&'a NamedScene);
        impl Serialize for Contents<'_> {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                let mut m = s.serialize_map(Some(self.0.receptacles.len() + 1))?;
                for r in &self.0.receptacles {
                    m.serialize_entry(&r.name, &r.objects)?;
                }
                m.serialize_entry("table", &self.0.table)?;
                m.end()
            }
        }
        let mut m = s.serialize_map(Some(2))?;
        m.serialize_entry("objects", &self.objects)?;
        m.serialize_entry("scene", &Contents(self))?;
        m.end()
    }
}

/// Reads a scene with free-text names from JSON text; `source_name` (a file name or
/// `<stdin>`) goes into the error, with the line and column.
pub fn parse_named_scene(text: &str, source_name: &str) -> Result<NamedScene, SceneError> {
    serde_json::from_str(text).map_err(|e| SceneError::from_json(source_name, &e))
}

/// [`parse_named_scene`] under `limits`: a scene with one receptacle or object too many
/// is refused where it passes the limit ([`SceneError::Limit`]), without reading on.
pub fn parse_named_scene_within(
    text: &str,
    source_name: &str,
    limits: ReadLimits,
) -> Result<NamedScene, SceneError> {
    let (read, passed) = within_limits(limits, || serde_json::from_str(text));
    read.map_err(|e| limit_or_json(SceneError::from_json(source_name, &e), passed))
}

/// A read error as [`SceneError::Limit`] when a limit was passed.
pub fn limit_or_json(e: SceneError, passed: bool) -> SceneError {
    match e {
        SceneError::Json {
            source_name,
            line,
            column,
            message,
        } if passed => SceneError::Limit {
            source_name,
            line,
            column,
            message,
        },
        e => e,
    }
}
