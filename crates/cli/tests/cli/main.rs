//! consor-cli's integration tests, one binary: each module is one file of tests.

mod cli;
mod common;
mod fuzz;
mod hostile;
mod model_commands;
