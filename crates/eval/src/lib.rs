//! The metrics of the paper (docs/spec.md §5), per schema and overall:
//! success rate M_SR (the fraction of examples whose prediction has SED 0 to the goal)
//! and M_NSED (mean and SD of the SED over the examples with SED > 0).

pub mod bayes;
mod ceiling;
mod error;
mod evaluate;
pub mod household;
mod oracle;
pub mod published;

pub use bayes::{bayes_bound, BayesBound, BayesOracle, BoundValue};
pub use ceiling::{ceiling, consistent_schemas, example_ceiling};
pub use error::EvalError;
pub use evaluate::{evaluate, examples_by_schema, Evaluation, GroupResult};
pub use oracle::{predict_each, Oracle};

use consor_scene::Schema;
use serde::Serialize;
use std::collections::BTreeMap;

/// The result of one example: its schema and SED(prediction, goal), `None` if infinite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Outcome {
    /// The schema of the example's goal.
    pub schema: Schema,
    /// Scene edit distance between prediction and goal; `None` when infinite.
    pub sed: Option<usize>,
}

/// Metrics of a group of examples.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Number of examples.
    pub n: usize,
    /// M_SR: fraction with SED 0 (0 when there is no example).
    pub success_rate: f64,
    /// M_NSED: mean SED of the failures with finite SED; `None` when there is none.
    pub nsed_mean: Option<f64>,
    /// Population standard deviation of those SEDs (numpy's default).
    pub nsed_sd: Option<f64>,
    /// Examples whose prediction cannot be turned into the goal at all.
    pub infinite: usize,
}

impl Metrics {
    /// Metrics of these outcomes.
    pub fn of<'a>(outcomes: impl IntoIterator<Item = &'a Outcome>) -> Metrics {
        let mut n = 0;
        let mut successes = 0;
        let mut infinite = 0;
        let mut failures: Vec<f64> = Vec::new();
        for o in outcomes {
            n += 1;
            match o.sed {
                Some(0) => successes += 1,
                Some(d) => failures.push(d as f64),
                None => infinite += 1,
            }
        }
        let (nsed_mean, nsed_sd) = if failures.is_empty() {
            (None, None)
        } else {
            let m = failures.iter().sum::<f64>() / failures.len() as f64;
            let var = failures.iter().map(|x| (x - m).powi(2)).sum::<f64>() / failures.len() as f64;
            (Some(m), Some(var.sqrt()))
        };
        Metrics {
            n,
            success_rate: if n == 0 {
                0.0
            } else {
                successes as f64 / n as f64
            },
            nsed_mean,
            nsed_sd,
            infinite,
        }
    }
}

/// Metrics per schema and over all examples.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Keyed by schema name, in the paper's table order where present.
    pub by_schema: BTreeMap<Schema, Metrics>,
    /// All examples together.
    pub overall: Metrics,
}

impl Report {
    /// Groups outcomes by schema.
    pub fn of(outcomes: &[Outcome]) -> Report {
        let by_schema = Schema::TABLE_ORDER
            .into_iter()
            .filter_map(|s| {
                let group: Vec<&Outcome> = outcomes.iter().filter(|o| o.schema == s).collect();
                (!group.is_empty()).then(|| (s, Metrics::of(group)))
            })
            .collect();
        Report {
            by_schema,
            overall: Metrics::of(outcomes),
        }
    }
}
