//! The paper's baselines (docs/spec.md §7), each predicting benchmark examples for
//! [`consor_eval::evaluate`]:
//!
//! - [`abdo_cf`]: Abdo et al.'s collaborative filtering of pairwise ratings, placing by
//!   spectral clustering with the true schema given, and a variant that keeps the
//!   context;
//! - [`llm`]: a few-shot prompt sent to any OpenAI-compatible chat-completions endpoint,
//!   logged so that a run can be resumed and re-scored without the endpoint.

pub mod abdo_cf;
pub mod context;
mod error;
pub mod llm;
pub mod nearest_placed;
pub mod receptacle_affinity;

pub use error::BaselineError;
