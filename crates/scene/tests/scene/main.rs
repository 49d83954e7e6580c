//! consor-scene's integration tests, one binary: each module is one file of tests.

mod malformed;
mod named;
mod schemas;
mod sed;
