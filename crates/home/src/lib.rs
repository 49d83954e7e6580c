//! What each home remembers of where its things are, kept between sessions in one
//! SQLite file (`homes.sqlite` in consor's data folder, [`HomeStore::default_path`]),
//! or, for several servers that must all know every home, in one PostgreSQL database
//! ([`StoreLocation::Postgres`], cargo feature `postgres`, on by default). Both
//! backends keep the same rules below and give the same answers.
//!
//! A home (a [`HomeName`]) has receptacles, and one row ([`Remembered`]) for each
//! object remembered in a receptacle: seen there in a view of the home, placed there
//! by consor (with its probability), or put there by a person ([`MemorySource`]). An object
//! may be remembered in several receptacles (two mugs). Names are matched by
//! [`home_key`] and shown as last given.
//!
//! - A view wins: an object seen today is forgotten wherever it was not seen today,
//!   whatever said it was there; a correction at a receptacle it is seen in stays a
//!   correction. What is not in view, and empty receptacles in view, stay remembered.
//! - A placement moves what consor placed or saw, never what a person corrected.
//! - A correction moves the object, wherever it was remembered.
//!
//! Guarantees:
//! - One write is one transaction, checked in full first: all of it is kept or none.
//! - A committed write survives the process being killed and the machine losing
//!   power (SQLite: WAL journal, `synchronous = FULL`; PostgreSQL: its commit, as
//!   durable as the server is set to be).
//! - Writers to one home, in any number of processes or servers, are serialised: a
//!   PostgreSQL write commits only if the home is still as it read it (its row
//!   locked), else it is read and run again; limits hold across servers.
//! - Each home is bounded by [`MemoryLimits`]; the oldest memories go first, in the write
//!   that passes a limit, and are counted ([`Recorded::evicted`], [`HomeSummary::evicted`]).
//! - Every query is scoped to one home: one home's memories are never another's.
//! - The layout is versioned (`PRAGMA user_version`, PostgreSQL's `consor_schema`);
//!   a store from a newer consor is refused and left untouched.
//! - A PostgreSQL server that cannot be reached is [`HomeError::Unavailable`]; the
//!   store connects again on the next call. A password is never shown.
//! - No clock inside: every write is given its time, in Unix seconds.

mod error;
mod home_store;
mod location;
mod name;
#[cfg(feature = "postgres")]
mod postgres;
mod schema;
mod sqlite;
#[cfg(feature = "postgres")]
pub mod testing;
#[cfg(feature = "postgres")]
mod tls;
mod transfer;
mod types;

pub(crate) use home_store::postgres_check;

pub use consor_scene::memory::{MemorySource, Remembered};
pub use consor_scene::names::{
    home_key, ObjectName, ReceptacleName, MAX_OBJECT_NAME, MAX_RECEPTACLE_NAME,
};
pub use error::{Fault, HomeError};
pub use home_store::HomeStore;
pub use location::{PostgresUrl, StoreLocation};
pub use name::{HomeName, MAX_HOME_NAME};
pub use transfer::EXPORT_FORMAT;
pub use types::{
    view_of_names, view_of_receptacles, HomeSummary, MemoryLimits, ReceptacleMemory, Recorded,
};

/// The schema version this build reads and writes (SQLite's `PRAGMA user_version`,
/// PostgreSQL's `consor_schema` table).
pub const SCHEMA_VERSION: i64 = schema::SCHEMA_VERSION;
