//! consor-model's integration tests, one binary: each module is one file of tests.

mod model;
mod open;
