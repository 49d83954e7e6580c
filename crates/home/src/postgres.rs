//! The PostgreSQL backend of [`crate::HomeStore`]: one database shared by many
//! servers (`--store postgres://…`).
//!
//! Every write gives the same answers as the SQLite store because it *is* the SQLite
//! store's write: the home's rows are read in one statement, the write runs on an
//! in-memory SQLite copy of that one home (the very code of [`SqliteStore`]), and
//! what changed is written back in one statement, `consor_write`, which first checks
//! that the home is at the version read (its row locked). A home changed in between
//! by another server is read again and the write redone: writers to one home are
//! serialised by its row, the limits are checked on what is committed, and nothing
//! acknowledged is lost. Two round trips a write, one a read.

use crate::location::PostgresUrl;
use crate::sqlite::{Floor, HomeRow, HomeState, MemoryRow, ReceptacleRow, SqliteStore};
use crate::tls::Tls;
use crate::types::{HomeSummary, MemoryLimits, ReceptacleMemory, Recorded};
use crate::{HomeError, HomeName, SCHEMA_VERSION};
use consor_scene::memory::{MemorySource, Remembered};
use consor_scene::names::{ObjectName, ReceptacleName};
use postgres::types::ToSql;
use postgres::{Client, Config, NoTls, Row, Statement};
use std::collections::HashMap;
use std::str::FromStr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Condvar, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// The layout in PostgreSQL, one step a schema version, numbered as SQLite's
/// (`MIGRATIONS[v]` takes version `v` to `v + 1`). Keys are compared byte by byte
/// (`COLLATE "C"`), as SQLite does, so that both stores answer in the same order.
const MIGRATIONS: &[&str] = &[r#"
CREATE TABLE homes (
    id BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
    name TEXT COLLATE "C" UNIQUE NOT NULL,
    created BIGINT NOT NULL,
    updated BIGINT NOT NULL,
    evicted BIGINT NOT NULL DEFAULT 0,
    "rows" BIGINT NOT NULL DEFAULT 0,
    bytes BIGINT NOT NULL DEFAULT 0,
    -- every write and forget adds one: a write made on an older read is redone
    version BIGINT NOT NULL DEFAULT 0
);
CREATE TABLE receptacles (
    home_id BIGINT NOT NULL REFERENCES homes (id) ON DELETE CASCADE,
    key TEXT COLLATE "C" NOT NULL,
    name TEXT NOT NULL,
    last_seen BIGINT,
    created BIGINT NOT NULL,
    -- the order receptacles were made in (SQLite's rowid)
    seq BIGINT NOT NULL,
    PRIMARY KEY (home_id, key)
);
CREATE TABLE memories (
    home_id BIGINT NOT NULL,
    -- per home: the order rows were written in (SQLite's id)
    id BIGINT NOT NULL,
    object_key TEXT COLLATE "C" NOT NULL,
    object TEXT NOT NULL,
    receptacle_key TEXT COLLATE "C" NOT NULL,
    receptacle TEXT NOT NULL,
    source TEXT NOT NULL CHECK (source IN ('placed', 'seen', 'corrected')),
    probability DOUBLE PRECISION,
    at BIGINT NOT NULL,
    PRIMARY KEY (home_id, id),
    UNIQUE (home_id, object_key, receptacle_key),
    FOREIGN KEY (home_id, receptacle_key)
        REFERENCES receptacles (home_id, key) ON DELETE CASCADE
);
CREATE INDEX memories_receptacle ON memories (home_id, receptacle_key, object_key);
-- One write of one home: its row checked at `p_version` and locked, then what
-- changed. NULL when the home changed since it was read (the write is redone).
CREATE FUNCTION consor_write(
    p_home BIGINT, p_version BIGINT, p_name TEXT,
    p_created BIGINT, p_updated BIGINT, p_evicted BIGINT, p_rows BIGINT, p_bytes BIGINT,
    del_receptacles TEXT[],
    r_key TEXT[], r_name TEXT[], r_last_seen BIGINT[], r_created BIGINT[], r_seq BIGINT[],
    del_memories BIGINT[],
    m_id BIGINT[], m_object_key TEXT[], m_object TEXT[], m_receptacle_key TEXT[],
    m_receptacle TEXT[], m_source TEXT[], m_probability DOUBLE PRECISION[], m_at BIGINT[]
) RETURNS BIGINT LANGUAGE plpgsql AS $$
DECLARE h BIGINT;
BEGIN
    IF p_home IS NULL THEN
        INSERT INTO homes (name, created, updated, evicted, "rows", bytes, version)
        VALUES (p_name, p_created, p_updated, p_evicted, p_rows, p_bytes, 1)
        ON CONFLICT (name) DO NOTHING RETURNING id INTO h;
    ELSE
        UPDATE homes SET updated = p_updated, evicted = p_evicted, "rows" = p_rows,
            bytes = p_bytes, version = version + 1
        WHERE id = p_home AND version = p_version RETURNING id INTO h;
    END IF;
    IF h IS NULL THEN
        RETURN NULL;
    END IF;
    DELETE FROM memories WHERE home_id = h AND id = ANY (del_memories);
    DELETE FROM receptacles WHERE home_id = h AND key = ANY (del_receptacles);
    INSERT INTO receptacles (home_id, key, name, last_seen, created, seq)
    SELECT h, * FROM unnest(r_key, r_name, r_last_seen, r_created, r_seq)
    ON CONFLICT (home_id, key) DO UPDATE SET name = excluded.name,
        last_seen = excluded.last_seen, created = excluded.created, seq = excluded.seq;
    INSERT INTO memories (home_id, id, object_key, object, receptacle_key, receptacle,
        source, probability, at)
    SELECT h, * FROM unnest(m_id, m_object_key, m_object, m_receptacle_key, m_receptacle,
        m_source, m_probability, m_at)
    ON CONFLICT (home_id, id) DO UPDATE SET object = excluded.object,
        receptacle = excluded.receptacle, source = excluded.source,
        probability = excluded.probability, at = excluded.at;
    RETURN h;
END $$;
"#];

const _: () = assert!(MIGRATIONS.len() as i64 == SCHEMA_VERSION);

/// Taken while migrating: servers starting together migrate one after another.
const MIGRATION_LOCK: i64 = 0x636f_6e73_6f72; // "consor"

/// The columns and joins of a home's read; `$r` and `$m` filter its receptacles and
/// rows.
macro_rules! load {
    ($extra:literal, $r:literal, $m:literal) => {
        concat!(
            r#"SELECT h.id, h.version, h.created, h.updated, h.evicted, h."rows", h.bytes,
    r.seq, r.key, r.name, r.last_seen, r.created,
    m.id, m.object_key, m.object, m.receptacle_key, m.receptacle, m.source,
    m.probability, m.at"#,
            $extra,
            r#"
FROM homes h
CROSS JOIN LATERAL (
    SELECT array_agg(seq ORDER BY seq) seq, array_agg(key ORDER BY seq) key,
        array_agg(name ORDER BY seq) name, array_agg(last_seen ORDER BY seq) last_seen,
        array_agg(created ORDER BY seq) created
    FROM receptacles WHERE home_id = h.id"#,
            $r,
            r#") r
CROSS JOIN LATERAL (
    SELECT array_agg(id ORDER BY id) id, array_agg(object_key ORDER BY id) object_key,
        array_agg(object ORDER BY id) object,
        array_agg(receptacle_key ORDER BY id) receptacle_key,
        array_agg(receptacle ORDER BY id) receptacle, array_agg(source ORDER BY id) source,
        array_agg(probability ORDER BY id) probability, array_agg(at ORDER BY id) at
    FROM memories WHERE home_id = h.id"#,
            $m,
            ") m\nWHERE h.name = $1"
        )
    };
}

/// One whole home in one statement: its row, receptacles (in `seq` order) and rows
/// (by id).
const LOAD: &str = load!("", "", "");

/// The part of a home a write names (receptacles `$2`, objects `$3`: keys), with the
/// home's receptacle count and the highest row id and receptacle `seq` of the rest.
const LOAD_PART: &str = load!(
    r#",
    (SELECT count(*) FROM receptacles WHERE home_id = h.id),
    -- backwards along the primary key: most often its first row
    (SELECT id FROM memories WHERE home_id = h.id
        AND NOT (receptacle_key = ANY ($2) OR object_key = ANY ($3))
        ORDER BY id DESC LIMIT 1),
    (SELECT max(seq) FROM receptacles WHERE home_id = h.id
        AND NOT (key = ANY ($2) OR key IN (SELECT receptacle_key FROM memories
            WHERE home_id = h.id AND object_key = ANY ($3))))"#,
    // and the receptacles of the rows read: a row is never without its receptacle
    " AND (key = ANY ($2) OR key IN (SELECT receptacle_key FROM memories
        WHERE home_id = h.id AND object_key = ANY ($3)))",
    " AND (receptacle_key = ANY ($2) OR object_key = ANY ($3))"
);

const WRITE: &str = "SELECT consor_write($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, \
     $13, $14, $15, $16, $17, $18, $19, $20, $21, $22, $23)";

const REMEMBERED: &str = "SELECT m.object, m.receptacle, m.source, m.probability, m.at
     FROM memories m JOIN homes h ON h.id = m.home_id WHERE h.name = $1
     ORDER BY m.receptacle_key, m.object_key";

const REMEMBERED_ABOUT: &str = "SELECT m.object, m.receptacle, m.source, m.probability, m.at
     FROM memories m JOIN homes h ON h.id = m.home_id
     WHERE h.name = $1 AND (m.receptacle_key = ANY ($2) OR m.object_key = ANY ($3))
     ORDER BY m.receptacle_key, m.object_key";

/// Times a write is redone when other servers keep changing its home.
const MAX_ATTEMPTS: usize = 64;

/// Connections kept open (and at most open at once) per store.
const POOL: usize = 16;

/// How long a request waits for a free connection before it is answered "unavailable".
const POOL_WAIT: Duration = Duration::from_secs(5);

/// Connecting waits at most this long unless the URL says (`connect_timeout`).
const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);

/// Checks a PostgreSQL URL without connecting: what `--store` refuses at once.
pub(crate) fn check(url: &PostgresUrl) -> Result<(), HomeError> {
    config(url).map(|_| ())
}

fn config(url: &PostgresUrl) -> Result<(Config, Tls), HomeError> {
    let (rest, tls) = crate::tls::split(url.secret(), &url.redacted())?;
    let mut config = Config::from_str(&rest).map_err(|e| {
        HomeError::Location(format!(
            "the home store {url} is not a PostgreSQL URL this build reads: {e}"
        ))
    })?;
    // libpq's variable: a password kept out of the URL (and out of `ps`).
    if config.get_password().is_none() {
        if let Some(password) = std::env::var_os("PGPASSWORD").filter(|p| !p.is_empty()) {
            config.password(password.as_encoded_bytes());
        }
    }
    if config.get_connect_timeout().is_none() {
        config.connect_timeout(CONNECT_TIMEOUT);
    }
    if config.get_application_name().is_none() {
        config.application_name("consor");
    }
    // A server that vanishes inside a transaction (forget, import) would hold its
    // home's row until TCP keepalive noticed, hours later: PostgreSQL ends such a
    // session after 10 s instead. And no statement waits for ever.
    if config.get_options().is_none() {
        config.options(
            "-c idle_in_transaction_session_timeout=10000 -c lock_timeout=10000 \
             -c statement_timeout=60000",
        );
    }
    config.ssl_mode(tls.mode);
    Ok((config, tls))
}

/// One pooled connection: the client, its prepared statements, and the in-memory
/// SQLite store each write runs on.
struct Conn {
    client: Client,
    statements: HashMap<&'static str, Statement>,
    scratch: SqliteStore,
}

/// The PostgreSQL store.
pub(crate) struct PgStore {
    config: Config,
    tls: Tls,
    shown: String,
    limits: MemoryLimits,
    idle: Mutex<(Vec<Conn>, usize)>,
    freed: Condvar,
    round_trips: AtomicU64,
}

impl std::fmt::Debug for PgStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PgStore").field("url", &self.shown).finish()
    }
}

impl Drop for PgStore {
    /// Closes the pooled connections on a thread of their own: a client of the `postgres`
    /// crate blocks on its runtime when dropped, which a thread driving async tasks (a
    /// server shutting down) may not do.
    fn drop(&mut self) {
        let idle = std::mem::take(
            &mut self
                .idle
                .get_mut()
                .unwrap_or_else(PoisonError::into_inner)
                .0,
        );
        if !idle.is_empty() {
            let _ = std::thread::spawn(move || drop(idle)).join();
        }
    }
}

/// The rows of one home and the version they were read at.
struct Loaded {
    id: Option<i64>,
    version: i64,
    state: HomeState,
}

impl PgStore {
    /// Connects to `url` (refused at once when the server cannot be reached) and
    /// brings its layout up to this build's.
    pub(crate) fn open(url: &PostgresUrl) -> Result<PgStore, HomeError> {
        let (config, tls) = config(url)?;
        let store = PgStore {
            config,
            tls,
            shown: url.redacted(),
            limits: MemoryLimits::default(),
            idle: Mutex::new((Vec::new(), 0)),
            freed: Condvar::new(),
            round_trips: AtomicU64::new(0),
        };
        store.with_conn(|store, c| store.migrate(c))?;
        Ok(store)
    }

    /// The store keeping each home within `limits`.
    pub(crate) fn with_limits(mut self, limits: MemoryLimits) -> PgStore {
        self.limits = limits;
        self
    }

    pub(crate) fn limits(&self) -> MemoryLimits {
        self.limits
    }

    /// Statements sent to PostgreSQL so far (each one round trip).
    pub(crate) fn round_trips(&self) -> u64 {
        self.round_trips.load(Ordering::Relaxed)
    }

    /// The URL, without its password.
    pub(crate) fn shown(&self) -> &str {
        &self.shown
    }

    /// `e` as the store's error: "unavailable" when it is the connection's (closed,
    /// refused, the server shutting down), else the statement's.
    fn error(&self, e: &postgres::Error) -> HomeError {
        let mut reason = e.to_string();
        let mut source = std::error::Error::source(e);
        let mut io = false;
        while let Some(s) = source {
            io |= s.is::<std::io::Error>();
            let more = s.to_string();
            if !reason.contains(&more) {
                reason = format!("{reason}: {more}");
            }
            source = s.source();
        }
        let code = e.code().map(|c| c.code().to_string()).unwrap_or_default();
        // tokio-postgres's kinds of error that are the connection's, not a statement's
        let connection = [
            "connection closed",
            "error communicating with the server",
            "error connecting to server",
            "timeout waiting for server",
            "error performing TLS handshake",
        ];
        let unavailable = e.is_closed()
            || io
            || (e.as_db_error().is_none() && connection.iter().any(|c| reason.starts_with(c)))
            || code.starts_with("08")
            || code.starts_with("57P")
            || code == "53300";
        let store = self.shown.clone();
        if unavailable {
            HomeError::Unavailable { store, reason }
        } else {
            HomeError::Postgres { store, reason }
        }
    }

    fn connect(&self) -> Result<Conn, HomeError> {
        self.round_trips.fetch_add(1, Ordering::Relaxed);
        let client = match &self.tls.connector {
            Some(tls) => self.config.connect(tls.clone()),
            None => self.config.connect(NoTls),
        }
        .map_err(|e| match self.error(&e) {
            HomeError::Postgres { store, reason } => HomeError::Unavailable { store, reason },
            other => other,
        })?;
        let mut scratch = SqliteStore::in_memory()?;
        scratch.set_limits(self.limits);
        Ok(Conn {
            client,
            statements: HashMap::new(),
            scratch,
        })
    }

    /// Runs `f` on a pooled connection (one made if none is free); a connection that
    /// broke is dropped, not pooled again.
    fn with_conn<T>(
        &self,
        f: impl FnOnce(&PgStore, &mut Conn) -> Result<T, HomeError>,
    ) -> Result<T, HomeError> {
        let mut c = self.checkout()?;
        let result = f(self, &mut c);
        let mut idle = self.idle.lock().unwrap_or_else(PoisonError::into_inner);
        if c.client.is_closed() {
            idle.1 -= 1;
        } else {
            idle.0.push(c);
        }
        drop(idle);
        self.freed.notify_one();
        result
    }

    fn checkout(&self) -> Result<Conn, HomeError> {
        let deadline = Instant::now() + POOL_WAIT;
        let mut idle = self.idle.lock().unwrap_or_else(PoisonError::into_inner);
        loop {
            if let Some(mut c) = idle.0.pop() {
                c.scratch.set_limits(self.limits);
                return Ok(c);
            }
            if idle.1 < POOL {
                idle.1 += 1;
                drop(idle);
                return self.connect().inspect_err(|_| {
                    self.idle.lock().unwrap_or_else(PoisonError::into_inner).1 -= 1;
                });
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(HomeError::Unavailable {
                    store: self.shown.clone(),
                    reason: format!("all {POOL} connections stayed busy for {POOL_WAIT:?}"),
                });
            }
            idle = self
                .freed
                .wait_timeout(idle, deadline - now)
                .unwrap_or_else(PoisonError::into_inner)
                .0;
        }
    }

    /// Runs a statement (prepared once per connection); its rows.
    fn query(
        &self,
        c: &mut Conn,
        sql: &'static str,
        params: &[&(dyn ToSql + Sync)],
    ) -> Result<Vec<Row>, HomeError> {
        let statement = match c.statements.get(sql) {
            Some(s) => s.clone(),
            None => {
                self.round_trips.fetch_add(1, Ordering::Relaxed);
                let s = c.client.prepare(sql).map_err(|e| self.error(&e))?;
                c.statements.insert(sql, s.clone());
                s
            }
        };
        self.round_trips.fetch_add(1, Ordering::Relaxed);
        c.client
            .query(&statement, params)
            .map_err(|e| self.error(&e))
    }

    /// Brings the database's layout up to [`SCHEMA_VERSION`], under an advisory lock,
    /// in one transaction; a database from a newer consor is refused and left alone.
    fn migrate(&self, c: &mut Conn) -> Result<(), HomeError> {
        self.round_trips.fetch_add(1, Ordering::Relaxed);
        let mut tx = c.client.transaction().map_err(|e| self.error(&e))?;
        let run = |tx: &mut postgres::Transaction<'_>| -> Result<(), postgres::Error> {
            tx.execute("SELECT pg_advisory_xact_lock($1)", &[&MIGRATION_LOCK])?;
            tx.batch_execute(
                "CREATE TABLE IF NOT EXISTS consor_schema (
                     version BIGINT PRIMARY KEY,
                     applied TIMESTAMPTZ NOT NULL DEFAULT now())",
            )?;
            Ok(())
        };
        run(&mut tx).map_err(|e| self.error(&e))?;
        let found: i64 = tx
            .query_one("SELECT coalesce(max(version), 0) FROM consor_schema", &[])
            .map_err(|e| self.error(&e))?
            .get(0);
        if found > SCHEMA_VERSION {
            return Err(HomeError::NewerSchema {
                found,
                supported: SCHEMA_VERSION,
            });
        }
        for (v, step) in MIGRATIONS.iter().enumerate().skip(found.max(0) as usize) {
            let version = v as i64 + 1;
            tx.batch_execute(step).map_err(|e| self.error(&e))?;
            tx.execute(
                "INSERT INTO consor_schema (version) VALUES ($1)",
                &[&version],
            )
            .map_err(|e| self.error(&e))?;
        }
        tx.commit().map_err(|e| self.error(&e))
    }

    /// The schema version the database is at.
    pub(crate) fn schema_version(&self) -> Result<i64, HomeError> {
        self.with_conn(|s, c| {
            let rows = s.query(
                c,
                "SELECT coalesce(max(version), 0) FROM consor_schema",
                &[],
            )?;
            Ok(rows[0].get(0))
        })
    }

    fn load(&self, c: &mut Conn, home: &HomeName) -> Result<Loaded, HomeError> {
        let rows = self.query(c, LOAD, &[&home.as_str()])?;
        let Some(r) = rows.first() else {
            return Ok(Loaded {
                id: None,
                version: 0,
                state: HomeState::default(),
            });
        };
        let state = loaded_state(r).map_err(|e| self.error(&e))?;
        Ok(Loaded {
            id: Some(r.get(0)),
            version: r.get(1),
            state,
        })
    }

    /// The part of a home that a write naming `keys` reads or changes, unless it may
    /// pass a limit; with the home's receptacle count and the highest id and seq of
    /// what is not read.
    fn load_part(
        &self,
        c: &mut Conn,
        home: &HomeName,
        keys: &Keys,
    ) -> Result<(Loaded, i64, Floor), HomeError> {
        let rows = self.query(
            c,
            LOAD_PART,
            &[&home.as_str(), &keys.receptacles, &keys.objects],
        )?;
        let Some(r) = rows.first() else {
            let none = Loaded {
                id: None,
                version: 0,
                state: HomeState::default(),
            };
            return Ok((none, 0, (None, None)));
        };
        let state = loaded_state(r).map_err(|e| self.error(&e))?;
        let loaded = Loaded {
            id: Some(r.get(0)),
            version: r.get(1),
            state,
        };
        Ok((loaded, r.get(20), (r.get(21), r.get(22))))
    }

    /// Runs `op` (a write of [`SqliteStore`]) on the home as committed, and commits
    /// what it changed if nobody changed the home meanwhile; else again.
    ///
    /// `op` first runs on the part of the home `keys` names: every row it reads or
    /// changes, unless it passes a limit. When it evicts, or its receptacles may pass
    /// theirs, it runs again on the whole home, which decides what goes.
    fn write(
        &self,
        home: &HomeName,
        keys: &Keys,
        op: impl Fn(&SqliteStore) -> Result<Recorded, HomeError>,
    ) -> Result<Recorded, HomeError> {
        self.with_conn(|s, c| {
            for _ in 0..MAX_ATTEMPTS {
                let (part, receptacles, floor) = s.load_part(c, home, keys)?;
                c.scratch.load(home, &part.state, Some(floor))?;
                let recorded = op(&c.scratch)?;
                let after = c.scratch.dump(home)?;
                // made by the write (one evicted without rows would not be counted)
                let had: std::collections::HashSet<&str> = part
                    .state
                    .receptacles
                    .iter()
                    .map(|r| r.key.as_str())
                    .collect();
                let made = after
                    .receptacles
                    .iter()
                    .filter(|r| !had.contains(r.key.as_str()))
                    .count() as i64;
                let whole = recorded.evicted > 0
                    || receptacles + made > i64::try_from(s.limits.receptacles).unwrap_or(i64::MAX);
                let (before, after, recorded) = if whole {
                    let before = s.load(c, home)?;
                    c.scratch.load(home, &before.state, None)?;
                    let recorded = op(&c.scratch)?;
                    (before, c.scratch.dump(home)?, recorded)
                } else {
                    (part, after, recorded)
                };
                if s.commit(c, home, &before, &after)? {
                    return Ok(recorded);
                }
            }
            Err(HomeError::Unavailable {
                store: s.shown.clone(),
                reason: format!(
                    "home {home} changed under each of {MAX_ATTEMPTS} tries of one write"
                ),
            })
        })
    }

    /// Writes the difference of `after` from `before` in one statement; whether the
    /// home was still at the version read.
    fn commit(
        &self,
        c: &mut Conn,
        home: &HomeName,
        before: &Loaded,
        after: &HomeState,
    ) -> Result<bool, HomeError> {
        let Some(h) = &after.home else {
            return Ok(true);
        };
        let d = Diff::new(&before.state, after);
        let rows = self.query(
            c,
            WRITE,
            &[
                &before.id,
                &before.version,
                &home.as_str(),
                &h.created,
                &h.updated,
                &h.evicted,
                &h.rows,
                &h.bytes,
                &d.del_receptacles,
                &d.r_key,
                &d.r_name,
                &d.r_last_seen,
                &d.r_created,
                &d.r_seq,
                &d.del_memories,
                &d.m_id,
                &d.m_object_key,
                &d.m_object,
                &d.m_receptacle_key,
                &d.m_receptacle,
                &d.m_source,
                &d.m_probability,
                &d.m_at,
            ],
        )?;
        Ok(rows
            .first()
            .and_then(|r| r.get::<_, Option<i64>>(0))
            .is_some())
    }

    pub(crate) fn record_view(
        &self,
        home: &HomeName,
        view: &[(ReceptacleName, Vec<ObjectName>)],
        at: i64,
    ) -> Result<Recorded, HomeError> {
        let keys = Keys::of(view, &[], &[]);
        self.write(home, &keys, |s| s.record_view(home, view, at))
    }

    pub(crate) fn record_arrangement(
        &self,
        home: &HomeName,
        view: &[(ReceptacleName, Vec<ObjectName>)],
        placements: &[(ObjectName, ReceptacleName, f64)],
        at: i64,
    ) -> Result<Recorded, HomeError> {
        let keys = Keys::of(view, placements, &[]);
        self.write(home, &keys, |s| {
            s.record_arrangement(home, view, placements, at)
        })
    }

    pub(crate) fn record_placements(
        &self,
        home: &HomeName,
        placements: &[(ObjectName, ReceptacleName, f64)],
        at: i64,
    ) -> Result<Recorded, HomeError> {
        let keys = Keys::of(&[], placements, &[]);
        self.write(home, &keys, |s| s.record_placements(home, placements, at))
    }

    pub(crate) fn record_corrections(
        &self,
        home: &HomeName,
        corrections: &[(ObjectName, ReceptacleName)],
        at: i64,
    ) -> Result<Recorded, HomeError> {
        let keys = Keys::of(&[], &[], corrections);
        self.write(home, &keys, |s| s.record_corrections(home, corrections, at))
    }

    pub(crate) fn remembered(&self, home: &HomeName) -> Result<Vec<Remembered>, HomeError> {
        self.with_conn(|s, c| {
            let rows = s.query(c, REMEMBERED, &[&home.as_str()])?;
            rows.iter().map(|r| s.remembered_row(r)).collect()
        })
    }

    pub(crate) fn remembered_about(
        &self,
        home: &HomeName,
        receptacles: &[ReceptacleName],
        objects: &[ObjectName],
    ) -> Result<Vec<Remembered>, HomeError> {
        let r: Vec<String> = receptacles.iter().map(ReceptacleName::key).collect();
        let o: Vec<String> = objects.iter().map(ObjectName::key).collect();
        self.with_conn(|s, c| {
            let rows = s.query(c, REMEMBERED_ABOUT, &[&home.as_str(), &r, &o])?;
            rows.iter().map(|r| s.remembered_row(r)).collect()
        })
    }

    fn remembered_row(&self, r: &Row) -> Result<Remembered, HomeError> {
        let source: String = r.get(2);
        Ok(Remembered {
            object: r.get(0),
            receptacle: r.get(1),
            source: parse_source(&source).map_err(|reason| HomeError::Postgres {
                store: self.shown.clone(),
                reason,
            })?,
            probability: r.get(3),
            at: r.get(4),
        })
    }

    /// The home as committed, one statement: a consistent picture while others write.
    pub(crate) fn state(&self, home: &HomeName) -> Result<HomeState, HomeError> {
        self.with_conn(|s, c| Ok(s.load(c, home)?.state))
    }

    pub(crate) fn summary(&self, home: &HomeName) -> Result<Option<HomeSummary>, HomeError> {
        let state = self.state(home)?;
        summary_of(home, &state, self.limits).map_err(|reason| HomeError::Postgres {
            store: self.shown.clone(),
            reason,
        })
    }

    pub(crate) fn forget_home(&self, home: &HomeName) -> Result<bool, HomeError> {
        self.with_conn(|s, c| {
            let rows = s.query(
                c,
                "WITH d AS (DELETE FROM homes WHERE name = $1 RETURNING 1) SELECT count(*) FROM d",
                &[&home.as_str()],
            )?;
            Ok(rows[0].get::<_, i64>(0) > 0)
        })
    }

    /// Forgets the rows of a receptacle (`receptacle`: its key) or of an object, and the
    /// receptacle too when `receptacle`; the rows removed. One transaction, the home's
    /// row locked first.
    pub(crate) fn forget(
        &self,
        home: &HomeName,
        key: &str,
        receptacle: bool,
    ) -> Result<usize, HomeError> {
        self.with_conn(|s, c| {
            // BEGIN, three or four statements (a prepare and an execute each), COMMIT
            let statements = if receptacle { 4 } else { 3 };
            s.round_trips
                .fetch_add(2 + 2 * statements, Ordering::Relaxed);
            let run = |client: &mut Client| -> Result<i64, postgres::Error> {
                let mut tx = client.transaction()?;
                let Some(id) = tx
                    .query_opt(
                        "SELECT id FROM homes WHERE name = $1 FOR UPDATE",
                        &[&home.as_str()],
                    )?
                    .map(|r| r.get::<_, i64>(0))
                else {
                    return Ok(0);
                };
                let column = if receptacle {
                    "receptacle_key"
                } else {
                    "object_key"
                };
                let gone: Row = tx.query_one(
                    &format!(
                        "WITH d AS (DELETE FROM memories WHERE home_id = $1 AND {column} = $2
                             RETURNING octet_length(object) + octet_length(receptacle) AS b)
                         SELECT count(*), coalesce(sum(b), 0)::BIGINT FROM d"
                    ),
                    &[&id, &key],
                )?;
                let (n, bytes): (i64, i64) = (gone.get(0), gone.get(1));
                if receptacle {
                    tx.execute(
                        "DELETE FROM receptacles WHERE home_id = $1 AND key = $2",
                        &[&id, &key],
                    )?;
                }
                tx.execute(
                    r#"UPDATE homes SET "rows" = "rows" - $2, bytes = bytes - $3,
                       version = version + 1 WHERE id = $1"#,
                    &[&id, &n, &bytes],
                )?;
                tx.commit()?;
                Ok(n)
            };
            let n = run(&mut c.client).map_err(|e| s.error(&e))?;
            Ok(usize::try_from(n).unwrap_or(0))
        })
    }

    pub(crate) fn home_count(&self) -> Result<usize, HomeError> {
        self.with_conn(|s, c| {
            let rows = s.query(c, "SELECT count(*) FROM homes", &[])?;
            Ok(usize::try_from(rows[0].get::<_, i64>(0)).unwrap_or(usize::MAX))
        })
    }

    pub(crate) fn home_names(&self) -> Result<Vec<String>, HomeError> {
        self.with_conn(|s, c| {
            let rows = s.query(c, "SELECT name FROM homes ORDER BY name", &[])?;
            Ok(rows.iter().map(|r| r.get(0)).collect())
        })
    }

    /// Replaces home `name` with `state` (rows renumbered in their order): what
    /// `consor home import` writes. One transaction.
    pub(crate) fn replace_home(&self, home: &HomeName, state: &HomeState) -> Result<(), HomeError> {
        let mut fresh = state.clone();
        for (i, r) in fresh.receptacles.iter_mut().enumerate() {
            r.seq = i as i64 + 1;
        }
        for (i, m) in fresh.memories.iter_mut().enumerate() {
            m.id = i as i64 + 1;
        }
        self.with_conn(|s, c| {
            // BEGIN, a prepare and an execute, then the write and COMMIT: one transaction
            s.round_trips.fetch_add(4, Ordering::Relaxed);
            c.client.batch_execute("BEGIN").map_err(|e| s.error(&e))?;
            let replaced = (|| {
                c.client
                    .execute("DELETE FROM homes WHERE name = $1", &[&home.as_str()])
                    .map_err(|e| s.error(&e))?;
                let empty = Loaded {
                    id: None,
                    version: 0,
                    state: HomeState::default(),
                };
                if !s.commit(c, home, &empty, &fresh)? {
                    return Err(HomeError::Postgres {
                        store: s.shown.clone(),
                        reason: format!("home {home} was written by another server while imported"),
                    });
                }
                c.client.batch_execute("COMMIT").map_err(|e| s.error(&e))
            })();
            if replaced.is_err() {
                let _ = c.client.batch_execute("ROLLBACK");
            }
            replaced
        })
    }
}

/// The keys of the receptacles and objects a write names.
struct Keys {
    receptacles: Vec<String>,
    objects: Vec<String>,
}

impl Keys {
    fn of(
        view: &[(ReceptacleName, Vec<ObjectName>)],
        placements: &[(ObjectName, ReceptacleName, f64)],
        corrections: &[(ObjectName, ReceptacleName)],
    ) -> Keys {
        let mut receptacles = Vec::new();
        let mut objects = Vec::new();
        for (r, held) in view {
            receptacles.push(r.key());
            objects.extend(held.iter().map(ObjectName::key));
        }
        for (o, r, _) in placements {
            objects.push(o.key());
            receptacles.push(r.key());
        }
        for (o, r) in corrections {
            objects.push(o.key());
            receptacles.push(r.key());
        }
        receptacles.sort();
        receptacles.dedup();
        objects.sort();
        objects.dedup();
        Keys {
            receptacles,
            objects,
        }
    }
}

/// What changed between two states of one home, as `consor_write`'s arrays.
#[derive(Default)]
struct Diff {
    del_receptacles: Vec<String>,
    r_key: Vec<String>,
    r_name: Vec<String>,
    r_last_seen: Vec<Option<i64>>,
    r_created: Vec<i64>,
    r_seq: Vec<i64>,
    del_memories: Vec<i64>,
    m_id: Vec<i64>,
    m_object_key: Vec<String>,
    m_object: Vec<String>,
    m_receptacle_key: Vec<String>,
    m_receptacle: Vec<String>,
    m_source: Vec<String>,
    m_probability: Vec<Option<f64>>,
    m_at: Vec<i64>,
}

impl Diff {
    fn new(before: &HomeState, after: &HomeState) -> Diff {
        let mut d = Diff::default();
        let old: HashMap<&str, &ReceptacleRow> = before
            .receptacles
            .iter()
            .map(|r| (r.key.as_str(), r))
            .collect();
        let new: HashMap<&str, &ReceptacleRow> = after
            .receptacles
            .iter()
            .map(|r| (r.key.as_str(), r))
            .collect();
        for r in &before.receptacles {
            if !new.contains_key(r.key.as_str()) {
                d.del_receptacles.push(r.key.clone());
            }
        }
        for r in &after.receptacles {
            if old.get(r.key.as_str()) != Some(&r) {
                d.r_key.push(r.key.clone());
                d.r_name.push(r.name.clone());
                d.r_last_seen.push(r.last_seen);
                d.r_created.push(r.created);
                d.r_seq.push(r.seq);
            }
        }
        let old: HashMap<i64, &MemoryRow> = before.memories.iter().map(|m| (m.id, m)).collect();
        let new: HashMap<i64, &MemoryRow> = after.memories.iter().map(|m| (m.id, m)).collect();
        // The same id with other keys is another row (SQLite gives a freed id again).
        let same_row = |a: &MemoryRow, b: &MemoryRow| {
            a.object_key == b.object_key && a.receptacle_key == b.receptacle_key
        };
        for m in &before.memories {
            if !new.get(&m.id).is_some_and(|n| same_row(m, n)) {
                d.del_memories.push(m.id);
            }
        }
        for m in &after.memories {
            let unchanged = old.get(&m.id).is_some_and(|o| {
                o.object == m.object
                    && same_row(o, m)
                    && o.receptacle == m.receptacle
                    && o.source == m.source
                    && o.probability.map(f64::to_bits) == m.probability.map(f64::to_bits)
                    && o.at == m.at
            });
            if !unchanged {
                d.m_id.push(m.id);
                d.m_object_key.push(m.object_key.clone());
                d.m_object.push(m.object.clone());
                d.m_receptacle_key.push(m.receptacle_key.clone());
                d.m_receptacle.push(m.receptacle.clone());
                d.m_source.push(m.source.clone());
                d.m_probability.push(m.probability);
                d.m_at.push(m.at);
            }
        }
        d
    }
}

/// The [`HomeState`] of a [`LOAD`] row.
fn loaded_state(r: &Row) -> Result<HomeState, postgres::Error> {
    fn list<'a, T: postgres::types::FromSql<'a>>(
        r: &'a Row,
        i: usize,
    ) -> Result<Vec<T>, postgres::Error> {
        Ok(r.try_get::<_, Option<Vec<T>>>(i)?.unwrap_or_default())
    }
    let home = HomeRow {
        created: r.try_get(2)?,
        updated: r.try_get(3)?,
        evicted: r.try_get(4)?,
        rows: r.try_get(5)?,
        bytes: r.try_get(6)?,
    };
    let seq: Vec<i64> = list(r, 7)?;
    let key: Vec<String> = list(r, 8)?;
    let name: Vec<String> = list(r, 9)?;
    let last_seen: Vec<Option<i64>> = list(r, 10)?;
    let created: Vec<i64> = list(r, 11)?;
    let receptacles = (0..seq.len())
        .map(|i| ReceptacleRow {
            seq: seq[i],
            key: key[i].clone(),
            name: name[i].clone(),
            last_seen: last_seen[i],
            created: created[i],
        })
        .collect();
    let id: Vec<i64> = list(r, 12)?;
    let object_key: Vec<String> = list(r, 13)?;
    let object: Vec<String> = list(r, 14)?;
    let receptacle_key: Vec<String> = list(r, 15)?;
    let receptacle: Vec<String> = list(r, 16)?;
    let source: Vec<String> = list(r, 17)?;
    let probability: Vec<Option<f64>> = list(r, 18)?;
    let at: Vec<i64> = list(r, 19)?;
    let memories = (0..id.len())
        .map(|i| MemoryRow {
            id: id[i],
            object_key: object_key[i].clone(),
            object: object[i].clone(),
            receptacle_key: receptacle_key[i].clone(),
            receptacle: receptacle[i].clone(),
            source: source[i].clone(),
            probability: probability[i],
            at: at[i],
        })
        .collect();
    Ok(HomeState {
        home: Some(home),
        receptacles,
        memories,
    })
}

fn parse_source(name: &str) -> Result<MemorySource, String> {
    MemorySource::parse(name).ok_or_else(|| format!("unknown source {name:?}"))
}

/// The [`HomeSummary`] of a home's state, ordered as SQLite orders it (keys byte by
/// byte); `None` for a home never written.
pub(crate) fn summary_of(
    home: &HomeName,
    state: &HomeState,
    limits: MemoryLimits,
) -> Result<Option<HomeSummary>, String> {
    let Some(h) = &state.home else {
        return Ok(None);
    };
    let mut receptacles: Vec<&ReceptacleRow> = state.receptacles.iter().collect();
    receptacles.sort_by(|a, b| a.key.cmp(&b.key));
    let mut by_key: HashMap<&str, usize> = HashMap::new();
    let mut out: Vec<ReceptacleMemory> = Vec::with_capacity(receptacles.len());
    for r in receptacles {
        by_key.insert(&r.key, out.len());
        out.push(ReceptacleMemory {
            name: r.name.clone(),
            last_seen: r.last_seen,
            objects: Vec::new(),
        });
    }
    let mut memories: Vec<&MemoryRow> = state.memories.iter().collect();
    memories.sort_by(|a, b| {
        (&a.receptacle_key, &a.object_key).cmp(&(&b.receptacle_key, &b.object_key))
    });
    for m in memories {
        if let Some(&i) = by_key.get(m.receptacle_key.as_str()) {
            out[i].objects.push(Remembered {
                object: m.object.clone(),
                receptacle: m.receptacle.clone(),
                source: parse_source(&m.source)?,
                probability: m.probability,
                at: m.at,
            });
        }
    }
    Ok(Some(HomeSummary {
        name: home.as_str().to_string(),
        created: h.created,
        updated: h.updated,
        receptacles: out,
        evicted: u64::try_from(h.evicted).unwrap_or(0),
        limits,
        bytes: usize::try_from(h.bytes).unwrap_or(usize::MAX),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::TestPostgres;

    #[test]
    fn the_stores_sessions_end_when_left_idle_in_a_transaction() {
        let Some(server) = TestPostgres::shared() else {
            return;
        };
        let url = crate::StoreLocation::parse(&server.fresh_database().unwrap()).unwrap();
        let crate::StoreLocation::Postgres(url) = url else {
            panic!("a PostgreSQL URL");
        };
        let store = PgStore::open(&url).unwrap();
        let mut c = store.connect().unwrap();
        for (setting, value) in [
            ("idle_in_transaction_session_timeout", "10s"),
            ("lock_timeout", "10s"),
            ("statement_timeout", "1min"),
            ("application_name", "consor"),
        ] {
            let row = c.client.query_one(&format!("SHOW {setting}"), &[]).unwrap();
            assert_eq!(row.get::<_, String>(0), value, "{setting}");
        }
        // A URL's own options are kept as they are.
        let own = PostgresUrl {
            url: format!("{}?options=-c%20lock_timeout%3D2000", url.secret()),
        };
        let store = PgStore::open(&own).unwrap();
        let mut c = store.connect().unwrap();
        let row = c.client.query_one("SHOW lock_timeout", &[]).unwrap();
        assert_eq!(row.get::<_, String>(0), "2s");
    }
}
