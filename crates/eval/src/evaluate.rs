//! Evaluating a method's predictions on a dataset: the metrics of docs/spec.md §5 with the
//! uniform-prior consistency bound of the same examples beside them.

use crate::{ceiling::example_ceiling, EvalError, Metrics, Outcome};
use consor_dataset::Example;
use consor_knowledge::Knowledge;
use consor_scene::{scene_edit_distance, Scene, Schema};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Metrics of one group of examples with its bounds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroupResult {
    /// Number of examples.
    pub n: usize,
    /// M_SR.
    pub success_rate: f64,
    /// M_NSED mean (failures with finite SED).
    pub nsed_mean: Option<f64>,
    /// M_NSED SD.
    pub nsed_sd: Option<f64>,
    /// The uniform-prior consistency bound of the same examples (JSON `ceiling`:
    /// every schema whose goal fits the scene taken as equally likely; not an upper
    /// bound, see [`crate::bayes`]).
    pub ceiling: f64,
    /// The Bayes bound of the same examples, where the split is known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bayes_bound: Option<f64>,
    /// Its error (two standard errors of a measured success rate).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bayes_bound_error: Option<f64>,
}

impl GroupResult {
    /// `95.9 % / 3.27 (1.41)`: M_SR / M_NSED (SD), `–` for M_NSED without failures.
    pub fn cell(&self) -> String {
        match (self.nsed_mean, self.nsed_sd) {
            (Some(m), Some(sd)) => format!("{:.1} % / {m:.2} ({sd:.2})", 100.0 * self.success_rate),
            _ => format!("{:.1} % / –", 100.0 * self.success_rate),
        }
    }
}

/// The result of `consor eval` (read back from a report's `results.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// The method's name.
    pub method: String,
    /// Number of examples.
    pub examples: usize,
    /// Per schema (table order).
    pub by_schema: BTreeMap<Schema, GroupResult>,
    /// All examples.
    pub overall: GroupResult,
}

fn group(metrics: &Metrics, ceilings: &[f64]) -> GroupResult {
    GroupResult {
        n: metrics.n,
        success_rate: metrics.success_rate,
        nsed_mean: metrics.nsed_mean,
        nsed_sd: metrics.nsed_sd,
        ceiling: if ceilings.is_empty() {
            0.0
        } else {
            ceilings.iter().sum::<f64>() / ceilings.len() as f64
        },
        bayes_bound: None,
        bayes_bound_error: None,
    }
}

/// Scores predictions against the examples' goals (one prediction per example).
///
/// The predictors of ConSOR benchmark examples (the ConSOR-benchmark network, Abdo-CF,
/// the oracles, the open network by its objects' names) each have an inherent
/// `predict(&[Example]) -> Vec<Scene>` whose output comes here; `consor eval` picks
/// one by name (`consor_experiments::methods`). They are not placement methods
/// ([`consor_scene::placing::PlaceScene`]): Abdo-CF as published clusters every
/// object of the scene again, placed ones included, so its answer is a whole scene,
/// not a receptacle per table object; the network given the published token order
/// reads the goal (SPEC §6, the leak the report measures); and the networks predict
/// thousands of examples in batches.
pub fn evaluate(
    knowledge: &Knowledge,
    method: &str,
    examples: &[Example],
    predictions: &[Scene],
) -> Result<Evaluation, EvalError> {
    if examples.len() != predictions.len() {
        return Err(EvalError::PredictionCount {
            method: method.to_string(),
            examples: examples.len(),
            predictions: predictions.len(),
        });
    }
    let outcomes: Vec<Outcome> = examples
        .iter()
        .zip(predictions)
        .map(|(e, p)| Outcome {
            schema: e.schema,
            sed: scene_edit_distance(p, &e.goal),
        })
        .collect();
    let ceilings: Vec<f64> = examples
        .iter()
        .map(|e| example_ceiling(knowledge, &e.initial))
        .collect();
    let mut by_schema = BTreeMap::new();
    for (s, idx) in examples_by_schema(examples) {
        let m = Metrics::of(idx.iter().map(|&i| &outcomes[i]));
        let c: Vec<f64> = idx.iter().map(|&i| ceilings[i]).collect();
        by_schema.insert(s, group(&m, &c));
    }
    Ok(Evaluation {
        method: method.to_string(),
        examples: examples.len(),
        by_schema,
        overall: group(&Metrics::of(&outcomes), &ceilings),
    })
}

/// The indices of each schema's examples, in the tables' schema order; schemas
/// without examples are left out.
pub fn examples_by_schema(examples: &[Example]) -> Vec<(Schema, Vec<usize>)> {
    Schema::TABLE_ORDER
        .into_iter()
        .map(|s| {
            let idx: Vec<usize> = (0..examples.len())
                .filter(|&i| examples[i].schema == s)
                .collect();
            (s, idx)
        })
        .filter(|(_, idx)| !idx.is_empty())
        .collect()
}

impl Evaluation {
    /// Sets the Bayes bound of these examples beside the other figures.
    pub fn attach_bayes_bound(&mut self, bound: &crate::BayesBound) {
        for (s, g) in self.by_schema.iter_mut() {
            if let Some(b) = bound.by_schema.get(s) {
                g.bayes_bound = Some(b.bound);
                g.bayes_bound_error = Some(b.error);
            }
        }
        self.overall.bayes_bound = Some(bound.overall.bound);
        self.overall.bayes_bound_error = Some(bound.overall.error);
    }

    /// A readable table: per schema M_SR, M_NSED (SD), the uniform-prior consistency
    /// bound, the Bayes bound (where known) and the gap from M_SR to the Bayes bound.
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<11} {:>6} {:>8} {:>14} {:>12} {:>15} {:>8}",
            "schema", "n", "M_SR", "M_NSED (SD)", "uniform-prior", "Bayes bound", "gap"
        );
        let row = |s: &mut String, name: &str, g: &GroupResult| {
            let nsed = match (g.nsed_mean, g.nsed_sd) {
                (Some(m), Some(sd)) => format!("{m:.2} ({sd:.2})"),
                _ => "–".to_string(),
            };
            let (bayes, gap) = match (g.bayes_bound, g.bayes_bound_error) {
                (Some(b), Some(e)) => (
                    format!("{:.1} ± {:.1} %", 100.0 * b, 100.0 * e),
                    format!("{:.1}", 100.0 * (b - g.success_rate)),
                ),
                _ => ("–".to_string(), "–".to_string()),
            };
            let _ = writeln!(
                s,
                "{:<11} {:>6} {:>7.1}% {:>14} {:>11.1}% {:>15} {:>8}",
                name,
                g.n,
                100.0 * g.success_rate,
                nsed,
                100.0 * g.ceiling,
                bayes,
                gap
            );
        };
        for (schema, g) in &self.by_schema {
            row(&mut s, schema.name(), g);
        }
        row(&mut s, "overall", &self.overall);
        s
    }
}
