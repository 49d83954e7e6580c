//! The experiments' tests, one binary.

mod distractors;
mod purposes;
mod report;
mod rule_agreement;
