//! Dataset files.
//!
//! - consor's format: JSON Lines, one example per line:
//!   `{"key", "schema", "aliased", "edit_distance", "initial", "goal"}`.
//! - the published format: one JSON object of key → `{"objects", "initial", "goal",
//!   "edit_distance", "rule", "aliased": "True"|"False"}`, indented by 4, as the
//!   authors' released files are; those load unchanged.

use crate::{DatasetError, Example};
use consor_scene::map::FromJsonMap;
use consor_scene::{scene_edit_distance, KnownObject, Scene, Schema};
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::fmt;
use std::io::{BufWriter, Write};
use std::path::Path;

/// A dataset file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileFormat {
    /// consor's JSON Lines (`.jsonl`).
    Consor,
    /// The authors' published JSON (`.json`).
    Published,
}

impl FileFormat {
    /// File extension without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            FileFormat::Consor => "jsonl",
            FileFormat::Published => "json",
        }
    }
}

#[derive(Serialize)]
struct ConsorRecord<'a> {
    key: &'a str,
    schema: Schema,
    aliased: bool,
    edit_distance: usize,
    initial: &'a Scene,
    goal: &'a Scene,
}

#[derive(Serialize)]
struct PublishedRecord<'a> {
    objects: Vec<KnownObject>,
    initial: &'a Scene,
    goal: &'a Scene,
    edit_distance: usize,
    rule: Schema,
    aliased: &'static str,
}

/// Writes examples to `path` atomically (a temporary file in the same folder, renamed
/// when complete), so an interrupted run never leaves a truncated file.
pub fn write_examples(
    path: &Path,
    examples: &[Example],
    format: FileFormat,
) -> Result<(), DatasetError> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let io = |e| DatasetError::io(path, e);
    let tmp = tempfile::NamedTempFile::new_in(dir).map_err(io)?;
    let mut w = BufWriter::with_capacity(1 << 20, tmp);
    match format {
        FileFormat::Consor => {
            for e in examples {
                let rec = ConsorRecord {
                    key: &e.key,
                    schema: e.schema,
                    aliased: e.aliased,
                    edit_distance: e.edit_distance,
                    initial: &e.initial,
                    goal: &e.goal,
                };
                serde_json::to_writer(&mut w, &rec).map_err(|e| io(e.into()))?;
                w.write_all(b"\n").map_err(io)?;
            }
        }
        FileFormat::Published => write_published(&mut w, examples).map_err(io)?,
    }
    let tmp = w.into_inner().map_err(|e| io(e.into_error()))?;
    persist(tmp, path)
}

/// Renames a finished temporary file into place, readable by all like a plain file.
fn persist(tmp: tempfile::NamedTempFile, path: &Path) -> Result<(), DatasetError> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(tmp.path(), std::fs::Permissions::from_mode(0o644))
            .map_err(|e| DatasetError::io(path, e))?;
    }
    tmp.persist(path)
        .map_err(|e| DatasetError::io(path, e.error))?;
    Ok(())
}

fn write_published(w: &mut impl Write, examples: &[Example]) -> std::io::Result<()> {
    use serde::ser::SerializeMap;
    let fmt = serde_json::ser::PrettyFormatter::with_indent(b"    ");
    let mut ser = serde_json::Serializer::with_formatter(w, fmt);
    let mut map = serde::Serializer::serialize_map(&mut ser, Some(examples.len()))?;
    for e in examples {
        let rec = PublishedRecord {
            objects: e
                .initial
                .objects()
                .iter()
                .map(|&o| KnownObject(o))
                .collect(),
            initial: &e.initial,
            goal: &e.goal,
            edit_distance: e.edit_distance,
            rule: e.schema,
            aliased: if e.aliased { "True" } else { "False" },
        };
        map.serialize_entry(&e.key, &rec)?;
    }
    map.end()?;
    Ok(())
}

/// Checks that `goal` is a goal for `initial` and that `edit_distance` is right.
fn validate(initial: &Scene, goal: &Scene, edit_distance: usize) -> Result<(), String> {
    if !goal.is_arranged() {
        return Err(format!(
            "the goal scene has {} on the table",
            plural(goal.table().len(), "object")
        ));
    }
    if initial.num_containers() != goal.num_containers() {
        return Err(format!(
            "the initial scene has {} containers, the goal {}",
            initial.num_containers(),
            goal.num_containers()
        ));
    }
    match scene_edit_distance(initial, goal) {
        None => Err("the initial and goal scenes hold different objects".to_string()),
        Some(d) if d != edit_distance => Err(format!(
            "edit_distance is {edit_distance} but the scenes are {} apart",
            plural(d, "move")
        )),
        Some(_) => Ok(()),
    }
}

fn plural(n: usize, word: &str) -> String {
    if n == 1 {
        format!("1 {word}")
    } else {
        format!("{n} {word}s")
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConsor {
    key: String,
    schema: Schema,
    aliased: bool,
    edit_distance: usize,
    initial: Scene,
    goal: Scene,
}

consor_scene::deserialize_via_map!(Example);

/// Checks the example inside `visit_map`, so serde_json attaches a position.
impl<'de> FromJsonMap<'de> for Example {
    const EXPECTING: &'static str =
        "an example object {key, schema, aliased, edit_distance, initial, goal}";

    fn from_map<A: MapAccess<'de>>(map: A) -> Result<Example, A::Error> {
        let r = RawConsor::deserialize(de::value::MapAccessDeserializer::new(map))?;
        validate(&r.initial, &r.goal, r.edit_distance).map_err(de::Error::custom)?;
        Ok(Example {
            key: r.key,
            schema: r.schema,
            aliased: r.aliased,
            edit_distance: r.edit_distance,
            initial: r.initial,
            goal: r.goal,
        })
    }
}

/// `"True"`/`"False"` as the published files write it; JSON booleans are accepted too.
struct AliasedFlag(bool);

impl<'de> Deserialize<'de> for AliasedFlag {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(AliasedVisitor)
    }
}

struct AliasedVisitor;

impl Visitor<'_> for AliasedVisitor {
    type Value = AliasedFlag;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("\"True\" or \"False\" for aliased")
    }

    fn visit_bool<E: de::Error>(self, b: bool) -> Result<AliasedFlag, E> {
        Ok(AliasedFlag(b))
    }

    fn visit_str<E: de::Error>(self, s: &str) -> Result<AliasedFlag, E> {
        match s {
            "True" | "true" => Ok(AliasedFlag(true)),
            "False" | "false" => Ok(AliasedFlag(false)),
            _ => Err(E::custom(format!(
                "aliased must be \"True\" or \"False\", not \"{s}\""
            ))),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPublished {
    objects: Vec<KnownObject>,
    initial: Scene,
    goal: Scene,
    edit_distance: usize,
    rule: Schema,
    aliased: AliasedFlag,
}

struct PublishedFile(Vec<Example>);

consor_scene::deserialize_via_map!(PublishedFile);

impl<'de> FromJsonMap<'de> for PublishedFile {
    const EXPECTING: &'static str = "a JSON object mapping example keys to examples";

    fn from_map<A: MapAccess<'de>>(mut map: A) -> Result<PublishedFile, A::Error> {
        let mut keys = HashSet::new();
        let mut out = Vec::new();
        while let Some(key) = map.next_key::<String>()? {
            let r: RawPublished = map.next_value()?;
            let mut listed: Vec<_> = r.objects.iter().map(|n| n.0).collect();
            let mut held = r.initial.objects().to_vec();
            listed.sort_unstable();
            held.sort_unstable();
            if listed != held {
                return Err(de::Error::custom(format!(
                    "example {}: its objects list differs from the objects of its scenes",
                    consor_knowledge::user_text(&key, '"')
                )));
            }
            validate(&r.initial, &r.goal, r.edit_distance).map_err(|m| {
                de::Error::custom(format!(
                    "example {}: {m}",
                    consor_knowledge::user_text(&key, '"')
                ))
            })?;
            if !keys.insert(key.clone()) {
                return Err(de::Error::custom(format!(
                    "example key {} appears twice",
                    consor_knowledge::user_text(&key, '"')
                )));
            }
            out.push(Example {
                key,
                schema: r.rule,
                aliased: r.aliased.0,
                edit_distance: r.edit_distance,
                initial: r.initial,
                goal: r.goal,
            });
        }
        Ok(PublishedFile(out))
    }
}

/// The format of a file: consor's JSON Lines when its name ends in `.jsonl` or its
/// first record starts with `{"key"`, else the published format.
pub fn detect_format(path: &Path, text: &str) -> FileFormat {
    let jsonl_name = path.extension().is_some_and(|e| e == "jsonl");
    if jsonl_name || text.trim_start().starts_with("{\"key\"") {
        FileFormat::Consor
    } else {
        FileFormat::Published
    }
}

/// Reads a dataset file in either format (see [`detect_format`]).
pub fn load_examples(path: &Path) -> Result<Vec<Example>, DatasetError> {
    let bytes = std::fs::read(path).map_err(|e| DatasetError::io(path, e))?;
    let text = consor_scene::decode_text(bytes, &path.display().to_string())
        .map_err(DatasetError::Text)?;
    parse_examples(
        &text,
        &path.display().to_string(),
        detect_format(path, &text),
    )
}

/// Parses dataset text of a known format; `source_name` goes into errors.
pub fn parse_examples(
    text: &str,
    source_name: &str,
    format: FileFormat,
) -> Result<Vec<Example>, DatasetError> {
    let err = |line: usize, e: &serde_json::Error| DatasetError::Parse {
        path: source_name.to_string(),
        line,
        column: e.column().max(1),
        message: consor_scene::json_message(e),
    };
    match format {
        FileFormat::Published => {
            let examples = serde_json::from_str::<PublishedFile>(text)
                .map(|f| f.0)
                .map_err(|e| err(e.line(), &e))?;
            if examples.is_empty() {
                return Err(DatasetError::Parse {
                    path: source_name.to_string(),
                    line: 1,
                    column: 1,
                    message: "the file holds no examples".to_string(),
                });
            }
            Ok(examples)
        }
        FileFormat::Consor => {
            let mut out = Vec::new();
            let mut keys = HashSet::new();
            for (i, line) in text.lines().enumerate() {
                if line.trim().is_empty() {
                    continue;
                }
                let ex: Example = serde_json::from_str(line).map_err(|e| err(i + 1, &e))?;
                if !keys.insert(ex.key.clone()) {
                    return Err(DatasetError::Parse {
                        path: source_name.to_string(),
                        line: i + 1,
                        column: 1,
                        message: format!(
                            "example key {} appears twice",
                            consor_knowledge::user_text(&ex.key, '"')
                        ),
                    });
                }
                out.push(ex);
            }
            if out.is_empty() {
                return Err(DatasetError::Parse {
                    path: source_name.to_string(),
                    line: 1,
                    column: 1,
                    message: "the file holds no examples".to_string(),
                });
            }
            Ok(out)
        }
    }
}

/// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), DatasetError> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let io = |e| DatasetError::io(path, e);
    let mut tmp = tempfile::NamedTempFile::new_in(dir).map_err(io)?;
    tmp.write_all(bytes).map_err(io)?;
    persist(tmp, path)
}
