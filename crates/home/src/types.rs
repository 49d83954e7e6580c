//! What the store answers, whichever backend keeps it.

use crate::HomeError;
use consor_scene::memory::Remembered;
use consor_scene::names::{ObjectName, ReceptacleName};
use serde::Serialize;

/// How much one home may remember; past a limit the oldest memories go.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct MemoryLimits {
    /// Receptacles (the least recently seen, or created, go first, with their rows).
    pub receptacles: usize,
    /// Remembered rows, over all receptacles.
    pub objects: usize,
    /// Bytes (UTF-8) of the object and receptacle names of the home's rows, summed.
    pub bytes: usize,
}

impl Default for MemoryLimits {
    fn default() -> MemoryLimits {
        MemoryLimits {
            receptacles: 500,
            objects: 5_000,
            bytes: 2 << 20,
        }
    }
}

/// What one write did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Recorded {
    /// Rows inserted or updated.
    pub rows: usize,
    /// Rows dropped by the limits in this write (possibly some just written).
    pub evicted: usize,
}

/// One receptacle of a home and what it is remembered to hold.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReceptacleMemory {
    /// Its name as last given.
    pub name: String,
    /// When it was last in a view (Unix seconds); `None` if it never was.
    pub last_seen: Option<i64>,
    /// What it holds, by object key.
    pub objects: Vec<Remembered>,
}

/// Everything a home remembers, and its bookkeeping.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HomeSummary {
    /// The home's name.
    pub name: String,
    /// Time of its first write (Unix seconds).
    pub created: i64,
    /// Time of its last write (Unix seconds).
    pub updated: i64,
    /// Its receptacles by key, empty ones too.
    pub receptacles: Vec<ReceptacleMemory>,
    /// Rows dropped by the limits since the home was made.
    pub evicted: u64,
    /// The limits it is kept within.
    pub limits: MemoryLimits,
    /// Its rows' name bytes, as counted against [`MemoryLimits::bytes`].
    pub bytes: usize,
}

/// Today's view from names as text (each receptacle with what it holds), every name
/// checked as an [`ObjectName`] or a [`ReceptacleName`]: what
/// [`crate::HomeStore::record_view`] takes.
pub fn view_of_names<R: AsRef<str>, O: AsRef<str>>(
    items: &[(R, Vec<O>)],
) -> Result<Vec<(ReceptacleName, Vec<ObjectName>)>, HomeError> {
    view_of(
        items
            .iter()
            .map(|(r, held)| (r.as_ref(), held.iter().map(AsRef::as_ref))),
    )
}

/// Today's view of a scene's receptacles, as [`view_of_names`] makes it.
pub fn view_of_receptacles(
    receptacles: &[consor_scene::Receptacle],
) -> Result<Vec<(ReceptacleName, Vec<ObjectName>)>, HomeError> {
    view_of(
        receptacles
            .iter()
            .map(|r| (r.name.as_str(), r.objects.iter().map(String::as_str))),
    )
}

fn view_of<'n, O: Iterator<Item = &'n str>>(
    items: impl Iterator<Item = (&'n str, O)>,
) -> Result<Vec<(ReceptacleName, Vec<ObjectName>)>, HomeError> {
    items
        .map(|(r, held)| {
            let objects = held.map(ObjectName::new).collect::<Result<Vec<_>, _>>()?;
            Ok((ReceptacleName::new(r)?, objects))
        })
        .collect()
}
