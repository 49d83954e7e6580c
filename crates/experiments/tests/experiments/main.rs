//! The experiments' tests, one binary.

mod distractors;
mod report;
mod rule_agreement;
