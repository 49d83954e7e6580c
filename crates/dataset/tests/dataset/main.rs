//! consor-dataset's integration tests, one binary: each module is one file of tests.

mod generate;
mod malformed;
mod open;
