//! One store interface over two backends: a SQLite file on one machine, or a
//! PostgreSQL database shared by several servers. Both give the same answers: the
//! PostgreSQL backend runs SQLite's own write on a copy of the one home it writes.

#[cfg(feature = "postgres")]
use crate::postgres::PgStore;
use crate::sqlite::{HomeState, SqliteStore};
use crate::types::{HomeSummary, MemoryLimits, Recorded};
use crate::{HomeError, HomeName, StoreLocation};
use consor_scene::memory::Remembered;
use consor_scene::names::{ObjectName, ReceptacleName};
use std::path::{Path, PathBuf};

/// The homes' memories, in a SQLite file or a PostgreSQL database, shared by the
/// threads of a process; other processes (other servers) may use the same store at
/// the same time.
#[derive(Debug)]
pub struct HomeStore {
    backend: Backend,
}

#[derive(Debug)]
enum Backend {
    Sqlite(SqliteStore),
    #[cfg(feature = "postgres")]
    Postgres(Box<PgStore>),
}

/// Calls the same method on whichever backend the store has.
macro_rules! each {
    ($self:expr, $s:ident => $e:expr) => {
        match &$self.backend {
            Backend::Sqlite($s) => $e,
            #[cfg(feature = "postgres")]
            Backend::Postgres($s) => $e,
        }
    };
}

/// Checks a PostgreSQL URL without connecting (a build without PostgreSQL refuses it).
pub(crate) fn postgres_check(url: &crate::PostgresUrl) -> Result<(), HomeError> {
    #[cfg(feature = "postgres")]
    {
        crate::postgres::check(url)
    }
    #[cfg(not(feature = "postgres"))]
    {
        Err(HomeError::Location(format!(
            "the home store {url} is a PostgreSQL URL, and this build has no PostgreSQL \
             backend (cargo feature `postgres` of consor-home)"
        )))
    }
}

impl HomeStore {
    /// The SQLite store at `path`, its folder and file created, or migrated, as needed.
    pub fn open(path: &Path) -> Result<HomeStore, HomeError> {
        Ok(HomeStore {
            backend: Backend::Sqlite(SqliteStore::open(path)?),
        })
    }

    /// The store at `location`: a SQLite file (made as needed), or a PostgreSQL
    /// database (connected to now, and migrated: a server that cannot be reached is an
    /// error, [`HomeError::Unavailable`]).
    pub fn open_location(location: &StoreLocation) -> Result<HomeStore, HomeError> {
        match location {
            StoreLocation::Path(path) => HomeStore::open(path),
            #[cfg(feature = "postgres")]
            StoreLocation::Postgres(url) => Ok(HomeStore {
                backend: Backend::Postgres(Box::new(PgStore::open(url)?)),
            }),
            #[cfg(not(feature = "postgres"))]
            StoreLocation::Postgres(url) => Err(postgres_check(url).unwrap_err()),
        }
    }

    /// The store `location` names, or [`HomeStore::default_path`]'s when `None`.
    pub fn open_or_default(location: Option<&StoreLocation>) -> Result<HomeStore, HomeError> {
        match location {
            Some(l) => HomeStore::open_location(l),
            None => HomeStore::open_default(),
        }
    }

    /// The store at [`HomeStore::default_path`].
    pub fn open_default() -> Result<HomeStore, HomeError> {
        HomeStore::open(&HomeStore::default_path().ok_or(HomeError::NoDataFolder)?)
    }

    /// `$CONSOR_DATA/homes.sqlite`, else `$XDG_DATA_HOME/consor/homes.sqlite`, else
    /// `$HOME/.local/share/consor/homes.sqlite`; `None` when none is set.
    pub fn default_path() -> Option<PathBuf> {
        SqliteStore::default_path()
    }

    /// A new, empty SQLite store in memory, gone when dropped.
    pub fn in_memory() -> Result<HomeStore, HomeError> {
        Ok(HomeStore {
            backend: Backend::Sqlite(SqliteStore::in_memory()?),
        })
    }

    /// The store, keeping each home within `limits` from its next write on.
    pub fn with_limits(self, limits: MemoryLimits) -> HomeStore {
        let backend = match self.backend {
            Backend::Sqlite(s) => Backend::Sqlite(s.with_limits(limits)),
            #[cfg(feature = "postgres")]
            Backend::Postgres(s) => Backend::Postgres(Box::new(s.with_limits(limits))),
        };
        HomeStore { backend }
    }

    /// The limits each home is kept within.
    pub fn limits(&self) -> MemoryLimits {
        each!(self, s => s.limits())
    }

    /// Which backend keeps the store: `"sqlite"` or `"postgres"`.
    pub fn backend(&self) -> &'static str {
        match &self.backend {
            Backend::Sqlite(_) => "sqlite",
            #[cfg(feature = "postgres")]
            Backend::Postgres(_) => "postgres",
        }
    }

    /// Where the store is, as it may be shown: a PostgreSQL URL without its password;
    /// `None` for SQLite (its file is the caller's).
    pub fn shown(&self) -> Option<String> {
        match &self.backend {
            Backend::Sqlite(_) => None,
            #[cfg(feature = "postgres")]
            Backend::Postgres(s) => Some(s.shown().to_string()),
        }
    }

    /// Statements sent to the database server so far, each one round trip; `None` for
    /// SQLite, which has no server.
    pub fn round_trips(&self) -> Option<u64> {
        match &self.backend {
            Backend::Sqlite(_) => None,
            #[cfg(feature = "postgres")]
            Backend::Postgres(s) => Some(s.round_trips()),
        }
    }

    /// The schema version the store is at (SQLite's `PRAGMA user_version`, or
    /// PostgreSQL's `consor_schema` table).
    pub fn schema_version(&self) -> Result<i64, HomeError> {
        match &self.backend {
            Backend::Sqlite(s) => s.schema_version(),
            #[cfg(feature = "postgres")]
            Backend::Postgres(s) => s.schema_version(),
        }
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
        each!(self, s => s.record_view(home, view, at))
    }

    /// An arrangement of `home`: today's view ([`HomeStore::record_view`]) and the
    /// placements made in it ([`HomeStore::record_placements`]), in one transaction.
    pub fn record_arrangement(
        &self,
        home: &HomeName,
        view: &[(ReceptacleName, Vec<ObjectName>)],
        placements: &[(ObjectName, ReceptacleName, f64)],
        at: i64,
    ) -> Result<Recorded, HomeError> {
        each!(self, s => s.record_arrangement(home, view, placements, at))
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
        each!(self, s => s.record_placements(home, placements, at))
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
        each!(self, s => s.record_corrections(home, corrections, at))
    }

    /// Every row `home` remembers, by receptacle key then object key; empty for a
    /// home never written.
    pub fn remembered(&self, home: &HomeName) -> Result<Vec<Remembered>, HomeError> {
        each!(self, s => s.remembered(home))
    }

    /// The rows of `home` in any of `receptacles` or of any of `objects` (names,
    /// matched by key), in [`HomeStore::remembered`]'s order: what a scene with those
    /// receptacles and objects in view can use, without reading the rest of the home.
    pub fn remembered_about(
        &self,
        home: &HomeName,
        receptacles: &[ReceptacleName],
        objects: &[ObjectName],
    ) -> Result<Vec<Remembered>, HomeError> {
        each!(self, s => s.remembered_about(home, receptacles, objects))
    }

    /// What `home` remembers, receptacle by receptacle, with its bookkeeping; `None`
    /// for a home never written.
    pub fn summary(&self, home: &HomeName) -> Result<Option<HomeSummary>, HomeError> {
        each!(self, s => s.summary(home))
    }

    /// Forgets `home` and all it remembers; whether it existed.
    pub fn forget_home(&self, home: &HomeName) -> Result<bool, HomeError> {
        each!(self, s => s.forget_home(home))
    }

    /// Forgets a receptacle of `home` (by key) and every row in it; the rows removed.
    pub fn forget_receptacle(
        &self,
        home: &HomeName,
        receptacle: &ReceptacleName,
    ) -> Result<usize, HomeError> {
        match &self.backend {
            Backend::Sqlite(s) => s.forget_receptacle(home, receptacle),
            #[cfg(feature = "postgres")]
            Backend::Postgres(s) => s.forget(home, &receptacle.key(), true),
        }
    }

    /// Forgets an object of `home` (by key) wherever it is remembered; the rows
    /// removed. Its receptacles stay.
    pub fn forget_object(&self, home: &HomeName, object: &ObjectName) -> Result<usize, HomeError> {
        match &self.backend {
            Backend::Sqlite(s) => s.forget_object(home, object),
            #[cfg(feature = "postgres")]
            Backend::Postgres(s) => s.forget(home, &object.key(), false),
        }
    }

    /// How many homes the store holds.
    pub fn home_count(&self) -> Result<usize, HomeError> {
        each!(self, s => s.home_count())
    }

    /// The names of every home, in byte order.
    pub fn home_names(&self) -> Result<Vec<String>, HomeError> {
        each!(self, s => s.home_names())
    }

    /// Every row of `home` as kept, for export; `home: None` in the state when the
    /// home was never written.
    pub(crate) fn state(&self, home: &HomeName) -> Result<HomeState, HomeError> {
        match &self.backend {
            Backend::Sqlite(s) => s.dump(home),
            #[cfg(feature = "postgres")]
            Backend::Postgres(s) => s.state(home),
        }
    }

    /// Replaces `home` with `state`, in one transaction (import).
    pub(crate) fn replace_home(&self, home: &HomeName, state: &HomeState) -> Result<(), HomeError> {
        each!(self, s => s.replace_home(home, state))
    }
}
