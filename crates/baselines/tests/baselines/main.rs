//! consor-baselines's integration tests, one binary: each module is one file of tests.

mod abdo_cf;
mod llm;
mod no_learning;
