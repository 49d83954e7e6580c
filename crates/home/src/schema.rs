//! The store's layout and how a file is brought up to it.

use crate::HomeError;
use rusqlite::{Connection, TransactionBehavior};
use std::path::Path;
use std::time::Duration;

/// The layout, one step a schema version: `MIGRATIONS[v]` takes version `v` to `v + 1`.
/// Steps are only ever appended; a released one is never edited.
pub(crate) const MIGRATIONS: &[&str] = &[
    // 1: homes, their receptacles, and one row per object in a receptacle.
    "-- AUTOINCREMENT: a forgotten home's id is never given to another home
     CREATE TABLE homes (
         id INTEGER PRIMARY KEY AUTOINCREMENT,
         name TEXT UNIQUE NOT NULL,
         created INTEGER NOT NULL,
         updated INTEGER NOT NULL,
         evicted INTEGER NOT NULL DEFAULT 0,
         -- the home's rows in memories and their names' bytes, kept by each write:
         -- counting them at each write would read all of the home's rows
         rows INTEGER NOT NULL DEFAULT 0,
         bytes INTEGER NOT NULL DEFAULT 0
     );
     CREATE TABLE receptacles (
         home_id INTEGER NOT NULL REFERENCES homes (id) ON DELETE CASCADE,
         key TEXT NOT NULL,
         name TEXT NOT NULL,
         last_seen INTEGER,
         created INTEGER NOT NULL,
         PRIMARY KEY (home_id, key)
     );
     CREATE TABLE memories (
         id INTEGER PRIMARY KEY,
         -- checked through the receptacle's key (below): one lookup an insert, not two
         home_id INTEGER NOT NULL,
         object_key TEXT NOT NULL,
         object TEXT NOT NULL,
         receptacle_key TEXT NOT NULL,
         receptacle TEXT NOT NULL,
         source TEXT NOT NULL CHECK (source IN ('placed', 'seen', 'corrected')),
         probability REAL,
         at INTEGER NOT NULL,
         UNIQUE (home_id, object_key, receptacle_key),
         FOREIGN KEY (home_id, receptacle_key)
             REFERENCES receptacles (home_id, key) ON DELETE CASCADE
     );
     -- eviction, oldest first
     CREATE INDEX memories_at ON memories (home_id, at);
     -- a receptacle's rows, and a home's rows in the order they are read
     CREATE INDEX memories_receptacle ON memories (home_id, receptacle_key, object_key);",
];

/// The schema version this build writes (`PRAGMA user_version`).
pub(crate) const SCHEMA_VERSION: i64 = MIGRATIONS.len() as i64;

/// The store at `path`, created or migrated as needed.
pub(crate) fn open_file(path: &Path) -> Result<Connection, HomeError> {
    let at = |source| HomeError::Open {
        path: path.to_path_buf(),
        source,
    };
    let connection = Connection::open(path).map_err(at)?;
    connection
        .busy_timeout(Duration::from_secs(5))
        .map_err(at)?;
    // Before any pragma that writes: a newer store is left exactly as it was.
    refuse_newer(user_version(&connection).map_err(at)?)?;
    connection
        .pragma_update(None, "journal_mode", "WAL")
        .map_err(at)?;
    // Every commit reaches the disk before it returns: a remembered correction is
    // never lost to a power cut, even at the price of a sync a write.
    connection
        .pragma_update(None, "synchronous", "FULL")
        .map_err(at)?;
    prepared(connection, &at)
}

/// A new store in memory.
pub(crate) fn open_in_memory() -> Result<Connection, HomeError> {
    prepared(Connection::open_in_memory()?, &HomeError::Sqlite)
}

fn prepared(
    mut connection: Connection,
    at: &dyn Fn(rusqlite::Error) -> HomeError,
) -> Result<Connection, HomeError> {
    // Per connection, and outside any transaction: forgetting a home or receptacle
    // takes its rows with it.
    connection
        .pragma_update(None, "foreign_keys", true)
        .map_err(at)?;
    // A write uses about 20 statements; the default cache of 16 would prepare some
    // again at every write.
    connection.set_prepared_statement_cache_capacity(64);
    migrate(&mut connection, at)?;
    Ok(connection)
}

fn user_version(connection: &Connection) -> rusqlite::Result<i64> {
    connection.pragma_query_value(None, "user_version", |r| r.get(0))
}

fn refuse_newer(found: i64) -> Result<(), HomeError> {
    if found > SCHEMA_VERSION {
        return Err(HomeError::NewerSchema {
            found,
            supported: SCHEMA_VERSION,
        });
    }
    if found < 0 {
        return Err(HomeError::Invalid(format!(
            "the home store has schema version {found}, which no consor writes"
        )));
    }
    Ok(())
}

/// Applies the steps from the stored version up, one transaction each, so that a
/// process killed while migrating leaves a store at some whole version.
fn migrate(
    connection: &mut Connection,
    at: &dyn Fn(rusqlite::Error) -> HomeError,
) -> Result<(), HomeError> {
    if user_version(connection).map_err(at)? == SCHEMA_VERSION {
        return Ok(());
    }
    loop {
        let tx = connection
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(at)?;
        // Read again under the write lock: another process may have migrated since.
        let found = user_version(&tx).map_err(at)?;
        refuse_newer(found)?;
        let Some(step) = usize::try_from(found).ok().and_then(|v| MIGRATIONS.get(v)) else {
            return Ok(());
        };
        tx.execute_batch(step).map_err(at)?;
        tx.pragma_update(None, "user_version", found + 1)
            .map_err(at)?;
        tx.commit().map_err(at)?;
    }
}
