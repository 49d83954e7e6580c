//! consor-knowledge's integration tests, one binary: each module is one file of tests.

mod knowledge;
mod lexicon;
mod open;
mod properties;
