use crate::types::{HomeSummary, MemoryLimits, ReceptacleMemory, Recorded};
use crate::{schema, HomeError, HomeName};
use consor_knowledge::user_text;
use consor_scene::memory::{MemorySource, Remembered};
use consor_scene::names::{ObjectName, ReceptacleName};
use rusqlite::{params, Connection, OptionalExtension, Transaction, TransactionBehavior};
use std::collections::{HashMap, HashSet};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// The bytes a row counts against [`MemoryLimits::bytes`], in SQL.
macro_rules! row_bytes {
    () => {
        "length(CAST(object AS BLOB)) + length(CAST(receptacle AS BLOB))"
    };
}

/// The columns `Row::read` reads.
macro_rules! row_columns {
    () => {
        concat!(
            "id, receptacle_key, object, source, probability, at, ",
            row_bytes!()
        )
    };
}

/// The SQLite backend of [`crate::HomeStore`]: one connection, shared by the threads of a process;
/// other processes may open the same file at the same time.
#[derive(Debug)]
pub struct SqliteStore {
    connection: Mutex<Connection>,
    limits: MemoryLimits,
}

impl SqliteStore {
    /// The store at `path`, its folder and file created, or migrated, as needed.
    pub fn open(path: &Path) -> Result<SqliteStore, HomeError> {
        if let Some(folder) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(folder).map_err(|source| HomeError::Folder {
                path: folder.to_path_buf(),
                source,
            })?;
        }
        Ok(SqliteStore::with_connection(schema::open_file(path)?))
    }

    /// `$CONSOR_DATA/homes.sqlite`, else `$XDG_DATA_HOME/consor/homes.sqlite`, else
    /// `$HOME/.local/share/consor/homes.sqlite`; `None` when none is set.
    pub fn default_path() -> Option<PathBuf> {
        default_path_from(|name| std::env::var_os(name))
    }

    /// A new, empty store in memory, gone when dropped.
    pub fn in_memory() -> Result<SqliteStore, HomeError> {
        Ok(SqliteStore::with_connection(schema::open_in_memory()?))
    }

    fn with_connection(connection: Connection) -> SqliteStore {
        SqliteStore {
            connection: Mutex::new(connection),
            limits: MemoryLimits::default(),
        }
    }

    /// The store, keeping each home within `limits` from its next write on.
    pub fn with_limits(self, limits: MemoryLimits) -> SqliteStore {
        SqliteStore { limits, ..self }
    }

    /// The limits each home is kept within.
    pub fn limits(&self) -> MemoryLimits {
        self.limits
    }

    fn connection(&self) -> MutexGuard<'_, Connection> {
        // A panic elsewhere cannot leave a transaction half done: it rolls back.
        self.connection.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// One write of `home` at `at` in one transaction: `change` makes it and says how
    /// many rows it wrote, then the limits are enforced and it commits.
    fn write(
        &self,
        home: &HomeName,
        at: i64,
        change: impl FnOnce(&mut Write<'_>) -> Result<usize, HomeError>,
    ) -> Result<Recorded, HomeError> {
        let mut connection = self.connection();
        let mut w = Write::begin(&mut connection, home, at)?;
        let rows = change(&mut w)?;
        let evicted = w.finish(self.limits)?;
        Ok(Recorded { rows, evicted })
    }

    /// Today's view of `home`: each receptacle in view with what it holds, at `at`.
    /// Every receptacle in view is marked seen; every object in view is remembered
    /// where it is seen (a correction there stays a correction) and forgotten
    /// everywhere else. Nothing else is forgotten. One transaction.
    pub fn record_view(
        &self,
        home: &HomeName,
        view: &[(ReceptacleName, Vec<ObjectName>)],
        at: i64,
    ) -> Result<Recorded, HomeError> {
        let view = View::of(view);
        self.write(home, at, |w| Ok(w.view(&view, at)?))
    }

    /// An arrangement of `home`: today's view ([`SqliteStore::record_view`]) and the
    /// placements made in it ([`SqliteStore::record_placements`]), in one transaction.
    pub fn record_arrangement(
        &self,
        home: &HomeName,
        view: &[(ReceptacleName, Vec<ObjectName>)],
        placements: &[(ObjectName, ReceptacleName, f64)],
        at: i64,
    ) -> Result<Recorded, HomeError> {
        let view = View::of(view);
        let items = checked_placements(placements)?;
        self.write(home, at, |w| {
            Ok(w.view(&view, at)? + w.placements(&items, at)?)
        })
    }

    /// consor's placements in `home`: (object, receptacle, probability), in order.
    /// Each forgets the object where consor placed or saw it elsewhere (not where a
    /// person put it); a placement where the object is already remembered only
    /// refreshes the time. One transaction.
    pub fn record_placements(
        &self,
        home: &HomeName,
        placements: &[(ObjectName, ReceptacleName, f64)],
        at: i64,
    ) -> Result<Recorded, HomeError> {
        let items = checked_placements(placements)?;
        self.write(home, at, |w| Ok(w.placements(&items, at)?))
    }

    /// A person's corrections (or confirmations) in `home`: (object, receptacle), in
    /// order. Each forgets the object everywhere else and remembers it there as
    /// corrected. One transaction.
    pub fn record_corrections(
        &self,
        home: &HomeName,
        corrections: &[(ObjectName, ReceptacleName)],
        at: i64,
    ) -> Result<Recorded, HomeError> {
        let items: Vec<(Named, Named)> = corrections
            .iter()
            .map(|(object, receptacle)| (Named::object(object), Named::receptacle(receptacle)))
            .collect();
        self.write(home, at, |w| {
            for (object, receptacle) in &items {
                w.receptacle(receptacle, false)?;
                let mut here = None;
                for row in w.rows_of(&object.key)? {
                    if row.receptacle_key == receptacle.key {
                        here = Some(row);
                    } else {
                        w.delete(&row)?;
                    }
                }
                match here {
                    Some(row) => w.update(&row, &object.name, MemorySource::Corrected, None, at)?,
                    None => w.insert(object, receptacle, MemorySource::Corrected, None)?,
                }
            }
            Ok(items.len())
        })
    }

    /// Every row `home` remembers, by receptacle key then object key; empty for a
    /// home never written.
    pub fn remembered(&self, home: &HomeName) -> Result<Vec<Remembered>, HomeError> {
        let connection = self.connection();
        let mut rows = connection.prepare_cached(
            "SELECT object, receptacle, source, probability, at FROM memories
             WHERE home_id = (SELECT id FROM homes WHERE name = ?1)
             ORDER BY receptacle_key, object_key",
        )?;
        let remembered = rows
            .query_map([home.as_str()], |r| remembered_row(r, 0))?
            .collect::<rusqlite::Result<_>>()?;
        Ok(remembered)
    }

    /// The rows of `home` in any of `receptacles` or of any of `objects` (names,
    /// matched by key), in [`SqliteStore::remembered`]'s order: what a scene with those
    /// receptacles and objects in view can use, without reading the rest of the home.
    pub fn remembered_about(
        &self,
        home: &HomeName,
        receptacles: &[ReceptacleName],
        objects: &[ObjectName],
    ) -> Result<Vec<Remembered>, HomeError> {
        // Keys as JSON arrays, read by json_each: one statement (and one cached plan)
        // for any number of names; each half of the union reads its own index, and the
        // keys are selected because a union orders only by its result columns.
        let receptacle_keys: Vec<String> = receptacles.iter().map(ReceptacleName::key).collect();
        let object_keys: Vec<String> = objects.iter().map(ObjectName::key).collect();
        let keys = |keys: &[String]| serde_json::Value::from(keys.to_vec()).to_string();
        let connection = self.connection();
        let Some(id) = home_id(&connection, home)? else {
            return Ok(Vec::new());
        };
        let mut rows = connection.prepare_cached(
            "SELECT object, receptacle, source, probability, at, receptacle_key, object_key
             FROM memories
             WHERE home_id = ?1 AND receptacle_key IN (SELECT value FROM json_each(?2))
             UNION
             SELECT object, receptacle, source, probability, at, receptacle_key, object_key
             FROM memories
             WHERE home_id = ?1 AND object_key IN (SELECT value FROM json_each(?3))
             ORDER BY receptacle_key, object_key",
        )?;
        let remembered = rows
            .query_map(
                params![id, keys(&receptacle_keys), keys(&object_keys)],
                |r| remembered_row(r, 0),
            )?
            .collect::<rusqlite::Result<_>>()?;
        Ok(remembered)
    }

    /// What `home` remembers, receptacle by receptacle, with its bookkeeping; `None`
    /// for a home never written.
    pub fn summary(&self, home: &HomeName) -> Result<Option<HomeSummary>, HomeError> {
        let mut connection = self.connection();
        // One read transaction: a consistent picture while other processes write.
        let tx = connection.transaction()?;
        let found = tx
            .prepare_cached(
                "SELECT id, name, created, updated, evicted, bytes FROM homes WHERE name = ?1",
            )?
            .query_row([home.as_str()], |r| {
                Ok((
                    r.get::<_, i64>(0)?,
                    r.get::<_, String>(1)?,
                    r.get::<_, i64>(2)?,
                    r.get::<_, i64>(3)?,
                    r.get::<_, i64>(4)?,
                    r.get::<_, i64>(5)?,
                ))
            })
            .optional()?;
        let Some((home_id, name, created, updated, evicted, bytes)) = found else {
            return Ok(None);
        };
        let mut receptacles: Vec<ReceptacleMemory> = Vec::new();
        let mut by_key: HashMap<String, usize> = HashMap::new();
        {
            let mut rows = tx.prepare_cached(
                "SELECT key, name, last_seen FROM receptacles WHERE home_id = ?1 ORDER BY key",
            )?;
            let mut found = rows.query([home_id])?;
            while let Some(r) = found.next()? {
                by_key.insert(r.get(0)?, receptacles.len());
                receptacles.push(ReceptacleMemory {
                    name: r.get(1)?,
                    last_seen: r.get(2)?,
                    objects: Vec::new(),
                });
            }
        }
        {
            let mut rows = tx.prepare_cached(
                "SELECT receptacle_key, object, receptacle, source, probability, at FROM memories
                 WHERE home_id = ?1 ORDER BY receptacle_key, object_key",
            )?;
            let mut found = rows.query([home_id])?;
            while let Some(r) = found.next()? {
                let key: String = r.get(0)?;
                // Every row has its receptacle (a foreign key); a row without would be
                // left out rather than shown under another.
                if let Some(&i) = by_key.get(&key) {
                    receptacles[i].objects.push(remembered_row(r, 1)?);
                }
            }
        }
        Ok(Some(HomeSummary {
            name,
            created,
            updated,
            receptacles,
            evicted: u64::try_from(evicted).unwrap_or(0),
            limits: self.limits,
            bytes: usize::try_from(bytes).unwrap_or(usize::MAX),
        }))
    }

    /// Forgets `home` and all it remembers; whether it existed.
    pub fn forget_home(&self, home: &HomeName) -> Result<bool, HomeError> {
        let connection = self.connection();
        let removed = connection
            .prepare_cached("DELETE FROM homes WHERE name = ?1")?
            .execute([home.as_str()])?;
        Ok(removed > 0)
    }

    /// Forgets a receptacle of `home` (by key) and every row in it; the rows removed.
    pub fn forget_receptacle(
        &self,
        home: &HomeName,
        receptacle: &ReceptacleName,
    ) -> Result<usize, HomeError> {
        self.forget(
            home,
            &receptacle.key(),
            concat!(
                "DELETE FROM memories WHERE home_id = ?1 AND receptacle_key = ?2 RETURNING ",
                row_bytes!()
            ),
            Some("DELETE FROM receptacles WHERE home_id = ?1 AND key = ?2"),
        )
    }

    /// Forgets an object of `home` (by key) wherever it is remembered; the rows
    /// removed. Its receptacles stay.
    pub fn forget_object(&self, home: &HomeName, object: &ObjectName) -> Result<usize, HomeError> {
        self.forget(
            home,
            &object.key(),
            concat!(
                "DELETE FROM memories WHERE home_id = ?1 AND object_key = ?2 RETURNING ",
                row_bytes!()
            ),
            None,
        )
    }

    /// Runs `rows` (a delete returning each row's bytes) and then `then` on `key` of
    /// a home, if it exists, keeping its counts; the rows deleted.
    fn forget(
        &self,
        home: &HomeName,
        key: &str,
        rows: &str,
        then: Option<&str>,
    ) -> Result<usize, HomeError> {
        let mut connection = self.connection();
        let tx = connection.transaction_with_behavior(TransactionBehavior::Immediate)?;
        let Some(home_id) = home_id(&tx, home)? else {
            return Ok(0);
        };
        let (n, bytes) = deleted(&mut tx.prepare_cached(rows)?, params![home_id, key])?;
        if let Some(then) = then {
            tx.prepare_cached(then)?.execute(params![home_id, key])?;
        }
        tx.prepare_cached("UPDATE homes SET rows = rows - ?2, bytes = bytes - ?3 WHERE id = ?1")?
            .execute(params![home_id, n, bytes])?;
        tx.commit()?;
        Ok(usize::try_from(n).unwrap_or(0))
    }

    /// The file's schema version (`PRAGMA user_version`).
    pub fn schema_version(&self) -> Result<i64, HomeError> {
        Ok(self
            .connection()
            .pragma_query_value(None, "user_version", |r| r.get(0))?)
    }

    /// How many homes the store holds.
    pub fn home_count(&self) -> Result<usize, HomeError> {
        let connection = self.connection();
        let n: i64 = connection
            .prepare_cached("SELECT count(*) FROM homes")?
            .query_row([], |r| r.get(0))?;
        Ok(usize::try_from(n).unwrap_or(usize::MAX))
    }
}

/// One home's rows as a backend other than SQLite keeps them: what the write engine
/// ([`SqliteStore::load`], [`SqliteStore::dump`]) is given and gives back.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct HomeState {
    /// The home's row; `None` for a home never written.
    pub home: Option<HomeRow>,
    /// Its receptacles, in the order they were made.
    pub receptacles: Vec<ReceptacleRow>,
    /// Its rows, by id.
    pub memories: Vec<MemoryRow>,
}

/// A home's own row.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct HomeRow {
    pub created: i64,
    pub updated: i64,
    pub evicted: i64,
    pub rows: i64,
    pub bytes: i64,
}

/// A receptacle's row; `seq` orders receptacles made at the same time (SQLite's rowid).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ReceptacleRow {
    pub seq: i64,
    pub key: String,
    pub name: String,
    pub last_seen: Option<i64>,
    pub created: i64,
}

/// A remembered row; `id` orders rows written at the same time.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct MemoryRow {
    pub id: i64,
    pub object_key: String,
    pub object: String,
    pub receptacle_key: String,
    pub receptacle: String,
    pub source: String,
    pub probability: Option<f64>,
    pub at: i64,
}

/// The highest row id and receptacle `seq` of the part of a home not read.
#[cfg_attr(not(feature = "postgres"), allow(dead_code))]
pub(crate) type Floor = (Option<i64>, Option<i64>);

/// The scratch store's one home has this id.
#[cfg_attr(not(feature = "postgres"), allow(dead_code))]
const SCRATCH_HOME: i64 = 1;

/// The id of the placeholder home of a scratch store holding part of a home.
#[cfg_attr(not(feature = "postgres"), allow(dead_code))]
const PLACEHOLDER: i64 = 2;

impl SqliteStore {
    /// Sets the limits each home is kept within.
    #[cfg_attr(not(feature = "postgres"), allow(dead_code))]
    pub(crate) fn set_limits(&mut self, limits: MemoryLimits) {
        self.limits = limits;
    }

    /// Makes this (scratch, in-memory) store hold `state` as home `name`, and only
    /// that: the writes of [`SqliteStore`] then run on it as they would on a file.
    /// `floor`: when `state` holds only part of the home, the highest row id and
    /// receptacle `seq` of the rest; a placeholder of another home holds them, so
    /// that rows and receptacles made by a write take the ids they would take in the
    /// whole home (SQLite gives the highest id in use, plus one).
    #[cfg_attr(not(feature = "postgres"), allow(dead_code))]
    pub(crate) fn load(
        &self,
        name: &HomeName,
        state: &HomeState,
        floor: Option<Floor>,
    ) -> Result<(), HomeError> {
        let mut connection = self.connection();
        let tx = connection.transaction()?;
        tx.execute_batch("DELETE FROM memories; DELETE FROM receptacles; DELETE FROM homes;")?;
        if let Some((id, seq)) = floor.filter(|(id, seq)| id.is_some() || seq.is_some()) {
            tx.prepare_cached(
                "INSERT INTO homes (id, name, created, updated) VALUES (?1, ' placeholder', 0, 0)",
            )?
            .execute([PLACEHOLDER])?;
            // a negative rowid when only an id is held: below every seq
            tx.prepare_cached(
                "INSERT INTO receptacles (rowid, home_id, key, name, created)
                 VALUES (?1, ?2, 'p', 'p', 0)",
            )?
            .execute(params![seq.unwrap_or(-1), PLACEHOLDER])?;
            if let Some(id) = id {
                tx.prepare_cached(
                    "INSERT INTO memories (id, home_id, object_key, object, receptacle_key,
                         receptacle, source, at)
                     VALUES (?1, ?2, 'p', 'p', 'p', 'p', 'seen', 0)",
                )?
                .execute(params![id, PLACEHOLDER])?;
            }
        }
        if let Some(h) = &state.home {
            tx.prepare_cached(
                "INSERT INTO homes (id, name, created, updated, evicted, rows, bytes)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
            )?
            .execute(params![
                SCRATCH_HOME,
                name.as_str(),
                h.created,
                h.updated,
                h.evicted,
                h.rows,
                h.bytes
            ])?;
            let mut insert = tx.prepare_cached(
                "INSERT INTO receptacles (rowid, home_id, key, name, last_seen, created)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
            )?;
            for r in &state.receptacles {
                insert.execute(params![
                    r.seq,
                    SCRATCH_HOME,
                    r.key,
                    r.name,
                    r.last_seen,
                    r.created
                ])?;
            }
            let mut insert = tx.prepare_cached(
                "INSERT INTO memories (id, home_id, object_key, object, receptacle_key,
                     receptacle, source, probability, at)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)",
            )?;
            for m in &state.memories {
                insert.execute(params![
                    m.id,
                    SCRATCH_HOME,
                    m.object_key,
                    m.object,
                    m.receptacle_key,
                    m.receptacle,
                    m.source,
                    m.probability,
                    m.at
                ])?;
            }
        }
        tx.commit()?;
        Ok(())
    }

    /// Home `name` as this store holds it, rows in [`HomeState`]'s orders.
    pub(crate) fn dump(&self, name: &HomeName) -> Result<HomeState, HomeError> {
        let mut connection = self.connection();
        let tx = connection.transaction()?;
        let Some((id, home)) = tx
            .prepare_cached(
                "SELECT id, created, updated, evicted, rows, bytes FROM homes WHERE name = ?1",
            )?
            .query_row([name.as_str()], |r| {
                Ok((
                    r.get::<_, i64>(0)?,
                    HomeRow {
                        created: r.get(1)?,
                        updated: r.get(2)?,
                        evicted: r.get(3)?,
                        rows: r.get(4)?,
                        bytes: r.get(5)?,
                    },
                ))
            })
            .optional()?
        else {
            return Ok(HomeState::default());
        };
        let receptacles = tx
            .prepare_cached(
                "SELECT rowid, key, name, last_seen, created FROM receptacles
                 WHERE home_id = ?1 ORDER BY rowid",
            )?
            .query_map([id], |r| {
                Ok(ReceptacleRow {
                    seq: r.get(0)?,
                    key: r.get(1)?,
                    name: r.get(2)?,
                    last_seen: r.get(3)?,
                    created: r.get(4)?,
                })
            })?
            .collect::<rusqlite::Result<_>>()?;
        let memories = tx
            .prepare_cached(
                "SELECT id, object_key, object, receptacle_key, receptacle, source, probability, at
                 FROM memories WHERE home_id = ?1 ORDER BY id",
            )?
            .query_map([id], |r| {
                Ok(MemoryRow {
                    id: r.get(0)?,
                    object_key: r.get(1)?,
                    object: r.get(2)?,
                    receptacle_key: r.get(3)?,
                    receptacle: r.get(4)?,
                    source: r.get(5)?,
                    probability: r.get(6)?,
                    at: r.get(7)?,
                })
            })?
            .collect::<rusqlite::Result<_>>()?;
        Ok(HomeState {
            home: Some(home),
            receptacles,
            memories,
        })
    }

    /// The names of every home, in name order.
    pub(crate) fn home_names(&self) -> Result<Vec<String>, HomeError> {
        let connection = self.connection();
        let names = connection
            .prepare_cached("SELECT name FROM homes ORDER BY name")?
            .query_map([], |r| r.get(0))?
            .collect::<rusqlite::Result<_>>()?;
        Ok(names)
    }

    /// Replaces home `name` with `state` (a home's rows read from another store):
    /// what `consor home import` writes. One transaction.
    pub(crate) fn replace_home(&self, name: &HomeName, state: &HomeState) -> Result<(), HomeError> {
        let mut connection = self.connection();
        let tx = connection.transaction_with_behavior(TransactionBehavior::Immediate)?;
        tx.prepare_cached("DELETE FROM homes WHERE name = ?1")?
            .execute([name.as_str()])?;
        let Some(h) = &state.home else {
            tx.commit()?;
            return Ok(());
        };
        let id: i64 = tx
            .prepare_cached(
                "INSERT INTO homes (name, created, updated, evicted, rows, bytes)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6) RETURNING id",
            )?
            .query_row(
                params![
                    name.as_str(),
                    h.created,
                    h.updated,
                    h.evicted,
                    h.rows,
                    h.bytes
                ],
                |r| r.get(0),
            )?;
        {
            let mut insert = tx.prepare_cached(
                "INSERT INTO receptacles (home_id, key, name, last_seen, created)
                 VALUES (?1, ?2, ?3, ?4, ?5)",
            )?;
            for r in &state.receptacles {
                insert.execute(params![id, r.key, r.name, r.last_seen, r.created])?;
            }
            let mut insert = tx.prepare_cached(
                "INSERT INTO memories (home_id, object_key, object, receptacle_key,
                     receptacle, source, probability, at)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
            )?;
            for m in &state.memories {
                insert.execute(params![
                    id,
                    m.object_key,
                    m.object,
                    m.receptacle_key,
                    m.receptacle,
                    m.source,
                    m.probability,
                    m.at
                ])?;
            }
        }
        tx.commit()?;
        Ok(())
    }
}

/// The store's file under the first of these variables that is set (and not empty).
fn default_path_from(var: impl Fn(&str) -> Option<OsString>) -> Option<PathBuf> {
    let set = |name: &str| var(name).filter(|v| !v.is_empty()).map(PathBuf::from);
    let folder = set("CONSOR_DATA")
        .or_else(|| set("XDG_DATA_HOME").map(|d| d.join("consor")))
        .or_else(|| set("HOME").map(|h| h.join(".local/share/consor")))?;
    Some(folder.join("homes.sqlite"))
}

/// A name as stored (trimmed) and its key.
#[derive(Debug, Clone)]
struct Named {
    key: String,
    name: String,
}

impl Named {
    fn object(name: &ObjectName) -> Named {
        Named {
            key: name.key(),
            name: name.as_str().to_string(),
        }
    }

    fn receptacle(name: &ReceptacleName) -> Named {
        Named {
            key: name.key(),
            name: name.as_str().to_string(),
        }
    }
}

/// A view merged by key: receptacles in the order first given, and each
/// object with the receptacles (indices) it is seen in.
struct View {
    receptacles: Vec<Named>,
    receptacle_at: HashMap<String, usize>,
    objects: Vec<(Named, Vec<usize>)>,
    /// (object, receptacle) indices of `objects` and `receptacles`.
    pairs: HashSet<(usize, usize)>,
}

impl View {
    /// Whether object `oi` is in view in the receptacle keyed `key`.
    fn holds(&self, oi: usize, key: &str) -> bool {
        self.receptacle_at
            .get(key)
            .is_some_and(|&ri| self.pairs.contains(&(oi, ri)))
    }

    fn of(view: &[(ReceptacleName, Vec<ObjectName>)]) -> View {
        let mut receptacles: Vec<Named> = Vec::new();
        let mut receptacle_at: HashMap<String, usize> = HashMap::new();
        let mut objects: Vec<(Named, Vec<usize>)> = Vec::new();
        let mut object_at: HashMap<String, usize> = HashMap::new();
        let mut pairs = HashSet::new();
        for (receptacle, held) in view {
            let r = Named::receptacle(receptacle);
            let ri = match receptacle_at.get(&r.key) {
                Some(&i) => {
                    receptacles[i].name = r.name;
                    i
                }
                None => {
                    receptacle_at.insert(r.key.clone(), receptacles.len());
                    receptacles.push(r);
                    receptacles.len() - 1
                }
            };
            for object in held {
                let o = Named::object(object);
                let oi = match object_at.get(&o.key) {
                    Some(&i) => {
                        objects[i].0.name = o.name;
                        i
                    }
                    None => {
                        object_at.insert(o.key.clone(), objects.len());
                        objects.push((o, Vec::new()));
                        objects.len() - 1
                    }
                };
                if pairs.insert((oi, ri)) {
                    objects[oi].1.push(ri);
                }
            }
        }
        View {
            receptacles,
            receptacle_at,
            objects,
            pairs,
        }
    }
}

/// Placements with their probabilities checked (their names are checked by their types).
fn checked_placements(
    placements: &[(ObjectName, ReceptacleName, f64)],
) -> Result<Vec<(Named, Named, f64)>, HomeError> {
    let mut items = Vec::with_capacity(placements.len());
    for (object, receptacle, probability) in placements {
        let object = Named::object(object);
        let receptacle = Named::receptacle(receptacle);
        if !(probability.is_finite() && (0.0..=1.0).contains(probability)) {
            return Err(HomeError::Invalid(format!(
                "the probability of placing {} in {} is {probability}; it must be in [0, 1]",
                user_text(&object.name, '"'),
                user_text(&receptacle.name, '"'),
            )));
        }
        items.push((object, receptacle, *probability));
    }
    Ok(items)
}

fn home_id(connection: &Connection, home: &HomeName) -> rusqlite::Result<Option<i64>> {
    connection
        .prepare_cached("SELECT id FROM homes WHERE name = ?1")?
        .query_row([home.as_str()], |r| r.get(0))
        .optional()
}

/// A row of the home as it was before the write at hand changed it.
#[derive(Debug, Clone)]
struct Row {
    id: i64,
    receptacle_key: String,
    object: String,
    source: MemorySource,
    probability: Option<f64>,
    at: i64,
    bytes: i64,
}

impl Row {
    /// The row from the [`row_columns`] starting at column `first`.
    fn read(r: &rusqlite::Row<'_>, first: usize) -> rusqlite::Result<Row> {
        Ok(Row {
            id: r.get(first)?,
            receptacle_key: r.get(first + 1)?,
            object: r.get(first + 2)?,
            source: source(r, first + 3)?,
            probability: r.get(first + 4)?,
            at: r.get(first + 5)?,
            bytes: r.get(first + 6)?,
        })
    }
}

/// One write to a home: its transaction, and the home's row and byte counts as the
/// write changes them, stored with the commit.
struct Write<'c> {
    tx: Transaction<'c>,
    home: i64,
    at: i64,
    rows: i64,
    bytes: i64,
}

impl<'c> Write<'c> {
    /// Starts the write, making the home if new and stamping it with `at`.
    fn begin(
        connection: &'c mut Connection,
        home: &HomeName,
        at: i64,
    ) -> rusqlite::Result<Write<'c>> {
        let tx = connection.transaction_with_behavior(TransactionBehavior::Immediate)?;
        let (id, rows, bytes) = tx
            .prepare_cached(
                "INSERT INTO homes (name, created, updated) VALUES (?1, ?2, ?2)
                 ON CONFLICT (name) DO UPDATE SET updated = excluded.updated
                 RETURNING id, rows, bytes",
            )?
            .query_row(params![home.as_str(), at], |r| {
                Ok((r.get(0)?, r.get(1)?, r.get(2)?))
            })?;
        Ok(Write {
            tx,
            home: id,
            at,
            rows,
            bytes,
        })
    }

    /// Makes or renames a receptacle, marking it seen if `seen`; its rows take a new
    /// name too.
    fn receptacle(&mut self, r: &Named, seen: bool) -> rusqlite::Result<()> {
        let last_seen = seen.then_some(self.at);
        let old: Option<String> = self
            .tx
            .prepare_cached("SELECT name FROM receptacles WHERE home_id = ?1 AND key = ?2")?
            .query_row(params![self.home, r.key], |r| r.get(0))
            .optional()?;
        let Some(old) = old else {
            self.tx
                .prepare_cached(
                    "INSERT INTO receptacles (home_id, key, name, last_seen, created)
                     VALUES (?1, ?2, ?3, ?4, ?5)",
                )?
                .execute(params![self.home, r.key, r.name, last_seen, self.at])?;
            return Ok(());
        };
        if seen {
            self.tx
                .prepare_cached(
                    "UPDATE receptacles SET name = ?3, last_seen = ?4
                     WHERE home_id = ?1 AND key = ?2",
                )?
                .execute(params![self.home, r.key, r.name, last_seen])?;
        } else if old != r.name {
            self.tx
                .prepare_cached("UPDATE receptacles SET name = ?3 WHERE home_id = ?1 AND key = ?2")?
                .execute(params![self.home, r.key, r.name])?;
        }
        if old != r.name {
            let (n, old_bytes): (i64, i64) = self
                .tx
                .prepare_cached(
                    "SELECT count(*), coalesce(sum(length(CAST(receptacle AS BLOB))), 0)
                     FROM memories WHERE home_id = ?1 AND receptacle_key = ?2 AND receptacle <> ?3",
                )?
                .query_row(params![self.home, r.key, r.name], |r| {
                    Ok((r.get(0)?, r.get(1)?))
                })?;
            self.tx
                .prepare_cached(
                    "UPDATE memories SET receptacle = ?3
                     WHERE home_id = ?1 AND receptacle_key = ?2 AND receptacle <> ?3",
                )?
                .execute(params![self.home, r.key, r.name])?;
            self.bytes += n * as_i64(r.name.len()) - old_bytes;
        }
        Ok(())
    }

    /// The rows of one object.
    fn rows_of(&self, object_key: &str) -> rusqlite::Result<Vec<Row>> {
        self.tx
            .prepare_cached(concat!(
                "SELECT ",
                row_columns!(),
                " FROM memories WHERE home_id = ?1 AND object_key = ?2"
            ))?
            .query_map(params![self.home, object_key], |r| Row::read(r, 0))?
            .collect()
    }

    /// Every row of the home, by object key.
    fn all_rows(&self) -> rusqlite::Result<HashMap<String, Vec<Row>>> {
        let mut all: HashMap<String, Vec<Row>> = HashMap::new();
        let mut statement = self.tx.prepare_cached(concat!(
            "SELECT object_key, ",
            row_columns!(),
            " FROM memories WHERE home_id = ?1"
        ))?;
        let mut rows = statement.query([self.home])?;
        while let Some(r) = rows.next()? {
            all.entry(r.get(0)?).or_default().push(Row::read(r, 1)?);
        }
        Ok(all)
    }

    fn delete(&mut self, row: &Row) -> rusqlite::Result<()> {
        self.tx
            .prepare_cached("DELETE FROM memories WHERE id = ?1")?
            .execute([row.id])?;
        self.rows -= 1;
        self.bytes -= row.bytes;
        Ok(())
    }

    fn insert(
        &mut self,
        object: &Named,
        receptacle: &Named,
        source: MemorySource,
        probability: Option<f64>,
    ) -> rusqlite::Result<()> {
        self.tx
            .prepare_cached(
                "INSERT INTO memories
                     (home_id, object_key, object, receptacle_key, receptacle, source, probability, at)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
            )?
            .execute(params![
                self.home,
                object.key,
                object.name,
                receptacle.key,
                receptacle.name,
                source.as_str(),
                probability,
                self.at
            ])?;
        self.rows += 1;
        self.bytes += as_i64(object.name.len() + receptacle.name.len());
        Ok(())
    }

    /// Sets a row's object name, source, probability and time, writing only what
    /// changes: most rows of a view only have their time moved on.
    fn update(
        &mut self,
        row: &Row,
        object: &str,
        source: MemorySource,
        probability: Option<f64>,
        at: i64,
    ) -> rusqlite::Result<()> {
        let bits = |p: Option<f64>| p.map(f64::to_bits);
        if object == row.object
            && source == row.source
            && bits(probability) == bits(row.probability)
        {
            if at != row.at {
                self.tx
                    .prepare_cached("UPDATE memories SET at = ?2 WHERE id = ?1")?
                    .execute(params![row.id, at])?;
            }
            return Ok(());
        }
        self.tx
            .prepare_cached(
                "UPDATE memories SET object = ?2, source = ?3, probability = ?4, at = ?5
                 WHERE id = ?1",
            )?
            .execute(params![row.id, object, source.as_str(), probability, at])?;
        self.bytes += as_i64(object.len()) - as_i64(row.object.len());
        Ok(())
    }

    /// Writes today's view ([`SqliteStore::record_view`]); the rows written.
    fn view(&mut self, view: &View, at: i64) -> rusqlite::Result<usize> {
        for r in &view.receptacles {
            self.receptacle(r, true)?;
        }
        // One read of the whole home is cheaper than one an object once the view
        // holds a good part of it.
        let mut whole_home = if as_i64(view.objects.len()) * 3 >= self.rows {
            Some(self.all_rows()?)
        } else {
            None
        };
        let mut rows = 0;
        for (oi, (object, in_view)) in view.objects.iter().enumerate() {
            let existing = match &mut whole_home {
                Some(all) => all.remove(&object.key).unwrap_or_default(),
                None => self.rows_of(&object.key)?,
            };
            let mut kept: HashMap<&str, &Row> = HashMap::with_capacity(existing.len());
            for row in &existing {
                if view.holds(oi, &row.receptacle_key) {
                    kept.insert(&row.receptacle_key, row);
                } else {
                    self.delete(row)?;
                }
            }
            for &i in in_view {
                let r = &view.receptacles[i];
                match kept.get(r.key.as_str()) {
                    Some(row) => {
                        let source = match row.source {
                            MemorySource::Corrected => MemorySource::Corrected,
                            MemorySource::Placed | MemorySource::Seen => MemorySource::Seen,
                        };
                        self.update(row, &object.name, source, None, at)?;
                    }
                    None => self.insert(object, r, MemorySource::Seen, None)?,
                }
                rows += 1;
            }
        }
        Ok(rows)
    }

    /// Writes consor's placements ([`SqliteStore::record_placements`]); the rows written.
    fn placements(&mut self, items: &[(Named, Named, f64)], at: i64) -> rusqlite::Result<usize> {
        for (object, receptacle, probability) in items {
            self.receptacle(receptacle, false)?;
            let mut here = None;
            for row in self.rows_of(&object.key)? {
                if row.receptacle_key == receptacle.key {
                    here = Some(row);
                } else if row.source == MemorySource::Corrected {
                    // Kept where a person put it, under the name as last given.
                    self.update(&row, &object.name, row.source, row.probability, row.at)?;
                } else {
                    self.delete(&row)?;
                }
            }
            match here {
                Some(row) => self.update(&row, &object.name, row.source, row.probability, at)?,
                None => {
                    self.insert(object, receptacle, MemorySource::Placed, Some(*probability))?
                }
            }
        }
        Ok(items.len())
    }

    /// Brings the home within `limits`, stores its counts and commits; the rows
    /// dropped.
    fn finish(mut self, limits: MemoryLimits) -> rusqlite::Result<usize> {
        let evicted = self.enforce(limits)?;
        self.tx
            .prepare_cached(
                "UPDATE homes SET rows = ?2, bytes = ?3, evicted = evicted + ?4 WHERE id = ?1",
            )?
            .execute(params![self.home, self.rows, self.bytes, evicted])?;
        self.tx.commit()?;
        Ok(usize::try_from(evicted).unwrap_or(0))
    }

    /// Drops the oldest of the home past each limit in turn; the rows dropped.
    fn enforce(&mut self, limits: MemoryLimits) -> rusqlite::Result<i64> {
        let mut evicted = 0;
        let receptacles: i64 = self
            .tx
            .prepare_cached("SELECT count(*) FROM receptacles WHERE home_id = ?1")?
            .query_row([self.home], |r| r.get(0))?;
        let excess = receptacles - as_i64(limits.receptacles);
        if excess > 0 {
            let keys: Vec<String> = self
                .tx
                .prepare_cached(
                    "SELECT key FROM receptacles WHERE home_id = ?1
                     ORDER BY coalesce(last_seen, created), created, rowid LIMIT ?2",
                )?
                .query_map(params![self.home, excess], |r| r.get(0))?
                .collect::<rusqlite::Result<_>>()?;
            for key in keys {
                let (n, bytes) = deleted(
                    &mut self.tx.prepare_cached(concat!(
                        "DELETE FROM memories WHERE home_id = ?1 AND receptacle_key = ?2 RETURNING ",
                        row_bytes!()
                    ))?,
                    params![self.home, key],
                )?;
                self.tx
                    .prepare_cached("DELETE FROM receptacles WHERE home_id = ?1 AND key = ?2")?
                    .execute(params![self.home, key])?;
                self.rows -= n;
                self.bytes -= bytes;
                evicted += n;
            }
        }
        let excess = self.rows - as_i64(limits.objects);
        if excess > 0 {
            let (n, bytes) = deleted(
                &mut self.tx.prepare_cached(concat!(
                    "DELETE FROM memories WHERE id IN ",
                    "(SELECT id FROM memories WHERE home_id = ?1 ORDER BY at, id LIMIT ?2) ",
                    "RETURNING ",
                    row_bytes!()
                ))?,
                params![self.home, excess],
            )?;
            self.rows -= n;
            self.bytes -= bytes;
            evicted += n;
        }
        let mut over = self.bytes - as_i64(limits.bytes);
        if over > 0 {
            let mut oldest = Vec::new();
            {
                let mut statement = self.tx.prepare_cached(concat!(
                    "SELECT id, ",
                    row_bytes!(),
                    " FROM memories WHERE home_id = ?1 ORDER BY at, id"
                ))?;
                let mut rows = statement.query([self.home])?;
                while over > 0 {
                    let Some(r) = rows.next()? else { break };
                    let bytes: i64 = r.get(1)?;
                    oldest.push((r.get::<_, i64>(0)?, bytes));
                    over -= bytes;
                }
            }
            let mut delete = self
                .tx
                .prepare_cached("DELETE FROM memories WHERE id = ?1")?;
            for (id, bytes) in oldest {
                delete.execute([id])?;
                self.rows -= 1;
                self.bytes -= bytes;
                evicted += 1;
            }
        }
        Ok(evicted)
    }
}

/// Steps a delete that returns each row's bytes; the rows and bytes deleted.
fn deleted(
    statement: &mut rusqlite::CachedStatement<'_>,
    params: impl rusqlite::Params,
) -> rusqlite::Result<(i64, i64)> {
    let mut rows = statement.query(params)?;
    let (mut n, mut bytes) = (0, 0);
    while let Some(r) = rows.next()? {
        n += 1;
        bytes += r.get::<_, i64>(0)?;
    }
    Ok((n, bytes))
}

/// The [`MemorySource`] in column `i`.
fn source(r: &rusqlite::Row<'_>, i: usize) -> rusqlite::Result<MemorySource> {
    let name = r.get_ref(i)?.as_str()?;
    MemorySource::parse(name).ok_or_else(|| {
        rusqlite::Error::FromSqlConversionFailure(
            i,
            rusqlite::types::Type::Text,
            format!("unknown source {name:?}").into(),
        )
    })
}

/// A [`Remembered`] from the columns object, receptacle, source, probability, at
/// starting at `first`.
fn remembered_row(r: &rusqlite::Row<'_>, first: usize) -> rusqlite::Result<Remembered> {
    Ok(Remembered {
        object: r.get(first)?,
        receptacle: r.get(first + 1)?,
        source: source(r, first + 2)?,
        probability: r.get(first + 3)?,
        at: r.get(first + 4)?,
    })
}

fn as_i64(n: usize) -> i64 {
    i64::try_from(n).unwrap_or(i64::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_path_follows_the_first_variable_set() {
        let from = |vars: &[(&str, &str)]| {
            let vars: Vec<(String, String)> = vars
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect();
            default_path_from(move |name| {
                vars.iter()
                    .find(|(k, _)| k == name)
                    .map(|(_, v)| OsString::from(v))
            })
        };
        let all = [
            ("CONSOR_DATA", "/data"),
            ("XDG_DATA_HOME", "/xdg"),
            ("HOME", "/home/a"),
        ];
        assert_eq!(from(&all), Some(PathBuf::from("/data/homes.sqlite")));
        assert_eq!(
            from(&all[1..]),
            Some(PathBuf::from("/xdg/consor/homes.sqlite"))
        );
        assert_eq!(
            from(&[("CONSOR_DATA", ""), ("HOME", "/home/a")]),
            Some(PathBuf::from("/home/a/.local/share/consor/homes.sqlite"))
        );
        assert_eq!(from(&[]), None);
    }

    #[test]
    fn the_counts_kept_by_writes_are_those_of_the_rows() {
        let limits = MemoryLimits {
            receptacles: 6,
            objects: 25,
            bytes: 600,
        };
        let store = SqliteStore::in_memory().unwrap().with_limits(limits);
        let h = HomeName::new("h").unwrap();
        // Views, placements, corrections, renames, forgetting and evictions, mixed.
        for day in 0..60i64 {
            let view: Vec<(String, Vec<String>)> = (0..3)
                .map(|r| {
                    let shelf = (day + r) % 8;
                    let name = if day % 3 == 0 {
                        format!("Shelf {shelf}")
                    } else {
                        format!("shelf  {shelf}")
                    };
                    let objects = (0..day % 5)
                        .map(|o| format!("thing {}", (o * 7 + day) % 13))
                        .collect();
                    (name, objects)
                })
                .collect();
            let view = crate::view_of_names(&view).unwrap();
            store.record_view(&h, &view, day * 10).unwrap();
            let placed = (
                ObjectName::new(&format!("Thing {}", day % 13)).unwrap(),
                ReceptacleName::new(&format!("box {}", day % 4)).unwrap(),
                0.5,
            );
            store
                .record_placements(&h, &[placed], day * 10 + 1)
                .unwrap();
            if day % 4 == 0 {
                let corrected = (
                    ObjectName::new(&format!("thing {}", (day + 3) % 13)).unwrap(),
                    ReceptacleName::new(&format!("SHELF {}", day % 8)).unwrap(),
                );
                store
                    .record_corrections(&h, &[corrected], day * 10 + 2)
                    .unwrap();
            }
            if day % 9 == 0 {
                store
                    .forget_object(
                        &h,
                        &ObjectName::new(&format!("thing {}", day % 13)).unwrap(),
                    )
                    .unwrap();
            }
            if day % 11 == 0 {
                store
                    .forget_receptacle(
                        &h,
                        &ReceptacleName::new(&format!("box {}", day % 4)).unwrap(),
                    )
                    .unwrap();
            }
            let c = store.connection();
            let kept: (i64, i64) = c
                .query_row("SELECT rows, bytes FROM homes WHERE name = 'h'", [], |r| {
                    Ok((r.get(0)?, r.get(1)?))
                })
                .unwrap();
            let counted: (i64, i64) = c
                .query_row(
                    concat!(
                        "SELECT count(*), coalesce(sum(",
                        row_bytes!(),
                        "), 0) FROM memories"
                    ),
                    [],
                    |r| Ok((r.get(0)?, r.get(1)?)),
                )
                .unwrap();
            assert_eq!(kept, counted, "day {day}");
            assert!(kept.0 <= 25 && kept.1 <= 600, "day {day}: {kept:?}");
            let stale: i64 = c
                .query_row(
                    "SELECT count(*) FROM memories m JOIN receptacles r
                     ON r.home_id = m.home_id AND r.key = m.receptacle_key
                     WHERE r.name <> m.receptacle",
                    [],
                    |r| r.get(0),
                )
                .unwrap();
            assert_eq!(stale, 0, "day {day}: rows show an old receptacle name");
        }
        assert!(store.summary(&h).unwrap().unwrap().evicted > 0);
    }

    #[test]
    fn a_forgotten_home_leaves_nothing_behind() {
        let store = SqliteStore::in_memory().unwrap();
        let (a, b) = (HomeName::new("a").unwrap(), HomeName::new("b").unwrap());
        for h in [&a, &b] {
            store
                .record_view(
                    h,
                    &[(
                        ReceptacleName::new("shelf").unwrap(),
                        vec![ObjectName::new("mug").unwrap()],
                    )],
                    1,
                )
                .unwrap();
        }
        assert!(store.forget_home(&b).unwrap());
        let c = store.connection();
        let left: (i64, i64) = c
            .query_row(
                "SELECT (SELECT count(*) FROM receptacles), (SELECT count(*) FROM memories)",
                [],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .unwrap();
        assert_eq!(left, (1, 1), "only a's receptacle and row are left");
        drop(c);
        // A home made after is not given the forgotten one's id, nor its memories.
        let new = HomeName::new("c").unwrap();
        store.record_view(&new, &[], 2).unwrap();
        assert!(store.remembered(&new).unwrap().is_empty());
        let ids: Vec<i64> = store
            .connection()
            .prepare("SELECT id FROM homes ORDER BY id")
            .unwrap()
            .query_map([], |r| r.get(0))
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(ids, vec![1, 3]);
    }

    #[test]
    fn the_store_is_shared_between_threads() {
        fn shared<T: Send + Sync>() {}
        shared::<SqliteStore>();
    }
}
