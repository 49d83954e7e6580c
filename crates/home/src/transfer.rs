//! Homes moved between stores, and backed up: `consor home export` writes each home
//! as one JSON line, `consor home import` reads them back into any store. A home
//! exported, imported elsewhere and exported again gives the same line.

use crate::sqlite::{HomeRow, HomeState, MemoryRow, ReceptacleRow};
use crate::{HomeError, HomeName, HomeStore};
use consor_scene::memory::MemorySource;
use consor_scene::names::{home_key, ObjectName, ReceptacleName};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::io::{BufRead, Write};

/// The format of the lines [`HomeStore::export`] writes (`"format"` of each line).
pub const EXPORT_FORMAT: u32 = 1;

/// One home as a line of the export.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct HomeLine {
    format: u32,
    home: String,
    created: i64,
    updated: i64,
    evicted: i64,
    rows: i64,
    bytes: i64,
    /// In the order they were made.
    receptacles: Vec<ReceptacleLine>,
    /// In the order they were written.
    memories: Vec<MemoryLine>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ReceptacleLine {
    name: String,
    last_seen: Option<i64>,
    created: i64,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct MemoryLine {
    object: String,
    receptacle: String,
    source: String,
    probability: Option<f64>,
    at: i64,
}

impl HomeStore {
    /// Writes `homes` (every home when `None`, in byte order of their names) to `out`,
    /// one JSON line each; the homes written. A named home never written is an error.
    pub fn export(
        &self,
        homes: Option<&[HomeName]>,
        out: &mut dyn Write,
    ) -> Result<usize, HomeError> {
        let names: Vec<HomeName> = match homes {
            Some(h) => h.to_vec(),
            None => self
                .home_names()?
                .iter()
                .map(|n| HomeName::new(n))
                .collect::<Result<_, _>>()?,
        };
        for name in &names {
            let state = self.state(name)?;
            let Some(line) = line_of(name, &state) else {
                return Err(HomeError::Invalid(format!(
                    "no home is called {name} (nothing was ever remembered of it)"
                )));
            };
            let text = serde_json::to_string(&line)
                .map_err(|e| HomeError::Invalid(format!("home {name}: {e}")))?;
            writeln!(out, "{text}")?;
        }
        out.flush()?;
        Ok(names.len())
    }

    /// Reads homes exported by [`HomeStore::export`] from `input`, each replacing the
    /// home of its name (one transaction a home); the homes read. A line that cannot
    /// be read stops the import there, naming the line: the homes before it are in.
    pub fn import(&self, input: &mut dyn BufRead) -> Result<usize, HomeError> {
        let mut n = 0;
        for (i, line) in input.lines().enumerate() {
            let line = line?;
            if line.trim().is_empty() {
                continue;
            }
            let at = |reason: String| HomeError::Import {
                line: i + 1,
                reason,
            };
            let parsed: HomeLine = serde_json::from_str(&line).map_err(|e| at(e.to_string()))?;
            let (name, state) = state_of(parsed).map_err(at)?;
            self.replace_home(&name, &state)?;
            n += 1;
        }
        Ok(n)
    }
}

fn line_of(name: &HomeName, state: &HomeState) -> Option<HomeLine> {
    let h = state.home.as_ref()?;
    Some(HomeLine {
        format: EXPORT_FORMAT,
        home: name.as_str().to_string(),
        created: h.created,
        updated: h.updated,
        evicted: h.evicted,
        rows: h.rows,
        bytes: h.bytes,
        receptacles: state
            .receptacles
            .iter()
            .map(|r| ReceptacleLine {
                name: r.name.clone(),
                last_seen: r.last_seen,
                created: r.created,
            })
            .collect(),
        memories: state
            .memories
            .iter()
            .map(|m| MemoryLine {
                object: m.object.clone(),
                receptacle: m.receptacle.clone(),
                source: m.source.clone(),
                probability: m.probability,
                at: m.at,
            })
            .collect(),
    })
}

/// The home of a line, checked as a write would check it.
fn state_of(line: HomeLine) -> Result<(HomeName, HomeState), String> {
    if line.format != EXPORT_FORMAT {
        return Err(format!(
            "format {} (this build reads format {EXPORT_FORMAT})",
            line.format
        ));
    }
    let name = HomeName::new(&line.home).map_err(|e| e.to_string())?;
    let mut keys = HashSet::new();
    let mut receptacles = Vec::with_capacity(line.receptacles.len());
    for (i, r) in line.receptacles.into_iter().enumerate() {
        let key = ReceptacleName::new(&r.name)
            .map_err(|e| e.to_string())?
            .key();
        if !keys.insert(key.clone()) {
            return Err(format!("receptacle {:?} is given twice", r.name));
        }
        receptacles.push(ReceptacleRow {
            seq: i as i64 + 1,
            key,
            name: r.name,
            last_seen: r.last_seen,
            created: r.created,
        });
    }
    let mut pairs = HashSet::new();
    let mut memories = Vec::with_capacity(line.memories.len());
    let mut bytes = 0i64;
    for (i, m) in line.memories.into_iter().enumerate() {
        let object_key = ObjectName::new(&m.object).map_err(|e| e.to_string())?.key();
        let receptacle_key = home_key(&m.receptacle);
        if !keys.contains(&receptacle_key) {
            return Err(format!(
                "{:?} is in no receptacle of the home",
                m.receptacle
            ));
        }
        if !pairs.insert((object_key.clone(), receptacle_key.clone())) {
            return Err(format!(
                "{:?} in {:?} is given twice",
                m.object, m.receptacle
            ));
        }
        if MemorySource::parse(&m.source).is_none() {
            return Err(format!("unknown source {:?}", m.source));
        }
        if m.probability
            .is_some_and(|p| !(p.is_finite() && (0.0..=1.0).contains(&p)))
        {
            return Err(format!("probability {:?} is not in [0, 1]", m.probability));
        }
        bytes += (m.object.len() + m.receptacle.len()) as i64;
        memories.push(MemoryRow {
            id: i as i64 + 1,
            object_key,
            object: m.object,
            receptacle_key,
            receptacle: m.receptacle,
            source: m.source,
            probability: m.probability,
            at: m.at,
        });
    }
    if line.rows != memories.len() as i64 || line.bytes != bytes {
        return Err(format!(
            "the home counts {} rows of {} bytes, and holds {} of {bytes}",
            line.rows,
            line.bytes,
            memories.len()
        ));
    }
    let home = HomeRow {
        created: line.created,
        updated: line.updated,
        evicted: line.evicted,
        rows: line.rows,
        bytes: line.bytes,
    };
    Ok((
        name,
        HomeState {
            home: Some(home),
            receptacles,
            memories,
        },
    ))
}
