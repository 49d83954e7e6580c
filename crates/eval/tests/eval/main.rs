//! consor-eval's integration tests, one binary: each module is one file of tests.

mod bayes;
mod household;
mod metrics;
mod oracle;
