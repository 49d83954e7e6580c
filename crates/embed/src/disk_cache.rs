//! The names' embeddings kept between processes: one SQLite file in consor's cache
//! (`names.sqlite` in [`crate::weights::cache_dir`]), keyed by model and name, shared
//! by the command line, the server, Python and the evaluations, so that a name is
//! embedded once on a machine, not once a process.
//!
//! Safe with several processes at once (WAL journal, a busy timeout, one transaction
//! a write), bounded ([`MAX_ROWS`]: the least recently stored go first), and only an
//! optimisation: a cache that cannot be opened or read is left alone and the names
//! are embedded as if it were not there. `CONSOR_NAME_CACHE=off` turns it off.
//! Embeddings are computed one length-group at a time without padding, so a stored
//! vector is bit for bit what embedding the name again would give.

use rusqlite::{params, Connection, OptionalExtension};
use std::collections::HashMap;
use std::path::Path;
use std::sync::{Arc, Mutex};

/// Most names kept, over both models (a 768-dimension vector is 3 KB).
pub const MAX_ROWS: i64 = 50_000;

/// The schema version this build writes (`PRAGMA user_version`).
const SCHEMA_VERSION: i64 = 1;

/// A persistent cache of one model's name embeddings.
#[derive(Debug)]
pub struct DiskCache {
    connection: Mutex<Connection>,
    model: &'static str,
    dim: usize,
}

impl DiskCache {
    /// The cache in consor's cache folder for `model`, unless turned off or not
    /// openable.
    pub fn open_default(model: &'static str, dim: usize) -> Option<DiskCache> {
        if std::env::var("CONSOR_NAME_CACHE").is_ok_and(|v| v == "off") {
            return None;
        }
        let dir = crate::weights::cache_dir()?;
        std::fs::create_dir_all(&dir).ok()?;
        DiskCache::open(&dir.join("names.sqlite"), model, dim).ok()
    }

    /// The cache at `path` for `model` (created when missing).
    pub fn open(path: &Path, model: &'static str, dim: usize) -> rusqlite::Result<DiskCache> {
        let connection = Connection::open(path)?;
        connection.busy_timeout(std::time::Duration::from_secs(5))?;
        connection.pragma_update(None, "journal_mode", "WAL")?;
        connection.pragma_update(None, "synchronous", "NORMAL")?;
        // Pages read from the mapped file, not a system call each (lookups of many new
        // names were mostly pread).
        connection.pragma_update(None, "mmap_size", 256i64 << 20)?;
        let version: i64 = connection.pragma_query_value(None, "user_version", |r| r.get(0))?;
        if version != SCHEMA_VERSION {
            // An older or newer layout: start again (it is only a cache).
            connection.execute_batch(
                "BEGIN IMMEDIATE;
                 DROP TABLE IF EXISTS embeddings;
                 CREATE TABLE embeddings (
                     model TEXT NOT NULL, name TEXT NOT NULL, vector BLOB NOT NULL,
                     stored INTEGER NOT NULL, PRIMARY KEY (model, name)) WITHOUT ROWID;
                 CREATE INDEX embeddings_stored ON embeddings (stored);
                 PRAGMA user_version = 1;
                 COMMIT;",
            )?;
        }
        Ok(DiskCache {
            connection: Mutex::new(connection),
            model,
            dim,
        })
    }

    /// The stored embeddings of those `names` that are stored.
    pub fn get(&self, names: &[&str]) -> HashMap<String, Arc<[f32]>> {
        let connection = self.connection.lock().unwrap_or_else(|p| p.into_inner());
        let mut out = HashMap::new();
        // One read transaction for every name: one lock and one snapshot, not one a name
        // (500 lookups otherwise took milliseconds, mostly file locking).
        let Ok(snapshot) = connection.unchecked_transaction() else {
            return out;
        };
        let Ok(mut statement) =
            snapshot.prepare_cached("SELECT vector FROM embeddings WHERE model = ?1 AND name = ?2")
        else {
            return out;
        };
        for name in names {
            let found: Option<Vec<u8>> = statement
                .query_row(params![self.model, name], |r| r.get(0))
                .optional()
                .unwrap_or(None);
            if let Some(bytes) = found.filter(|b| b.len() == 4 * self.dim) {
                let v: Vec<f32> = bytes
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                    .collect();
                out.insert((*name).to_string(), v.into());
            }
        }
        out
    }

    /// Stores embeddings in one transaction, then drops the oldest beyond
    /// [`MAX_ROWS`]. A failure leaves the cache as it was.
    pub fn put(&self, entries: &[(&str, &[f32])]) {
        if entries.is_empty() {
            return;
        }
        let mut connection = self.connection.lock().unwrap_or_else(|p| p.into_inner());
        let _ = store(&mut connection, self.model, entries);
    }
}

fn store(
    connection: &mut Connection,
    model: &str,
    entries: &[(&str, &[f32])],
) -> rusqlite::Result<()> {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as i64);
    let tx = connection.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
    {
        let mut insert = tx.prepare_cached(
            "INSERT OR REPLACE INTO embeddings (model, name, vector, stored) VALUES (?1, ?2, ?3, ?4)",
        )?;
        for (name, vector) in entries {
            let bytes: Vec<u8> = vector.iter().flat_map(|x| x.to_le_bytes()).collect();
            insert.execute(params![model, name, bytes, now])?;
        }
    }
    let rows: i64 = tx.query_row("SELECT count(*) FROM embeddings", [], |r| r.get(0))?;
    if rows > MAX_ROWS {
        tx.execute(
            "DELETE FROM embeddings WHERE (model, name) IN \
             (SELECT model, name FROM embeddings ORDER BY stored LIMIT ?1)",
            params![rows - MAX_ROWS],
        )?;
    }
    tx.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stored_vectors_come_back_bit_for_bit_and_survive_reopening() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("names.sqlite");
        let v = [0.1f32, -2.5e-7, 3.0];
        {
            let c = DiskCache::open(&path, "m", 3).unwrap();
            c.put(&[("mug", &v[..])]);
        }
        let c = DiskCache::open(&path, "m", 3).unwrap();
        let got = c.get(&["mug", "cup"]);
        assert_eq!(&got["mug"][..], &v[..]);
        assert!(!got.contains_key("cup"));
        // Another model's entries are not this one's.
        let other = DiskCache::open(&path, "other", 3).unwrap();
        assert!(other.get(&["mug"]).is_empty());
    }

    #[test]
    fn writers_in_several_threads_lose_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("names.sqlite");
        DiskCache::open(&path, "m", 1).unwrap();
        let threads: Vec<_> = (0..4)
            .map(|t| {
                let path = path.clone();
                std::thread::spawn(move || {
                    let c = DiskCache::open(&path, "m", 1).unwrap();
                    for i in 0..50 {
                        let name = format!("{t}-{i}");
                        c.put(&[(name.as_str(), &[i as f32][..])]);
                    }
                })
            })
            .collect();
        for t in threads {
            t.join().unwrap();
        }
        let c = DiskCache::open(&path, "m", 1).unwrap();
        let names: Vec<String> = (0..4)
            .flat_map(|t| (0..50).map(move |i| format!("{t}-{i}")))
            .collect();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        assert_eq!(c.get(&refs).len(), 200);
    }
}
