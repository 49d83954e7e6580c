//! The uniform-prior schema oracle: a rule-based method that knows the four rules.
//!
//! It applies the four schema rules to the scene's objects, keeps the schemas that
//! agree with the scene ([`consistent_schemas`]), and completes the scene as the most
//! common kept partition (ties: the first in [`Schema::ALL`] order). Where the kept
//! schemas all agree it cannot fail, and its expected success rate under equally
//! likely schemas is the uniform-prior consistency bound. The Bayes oracle
//! ([`crate::BayesOracle`]) also knows the generator's prior.

use crate::{consistent_schemas, EvalError};
use consor_dataset::Example;
use consor_knowledge::Knowledge;
use consor_scene::{Partition, Scene, SceneError};

/// The oracle of the uniform-prior consistency bound (docs/spec.md §9's ceiling).
pub struct Oracle<'a> {
    knowledge: &'a Knowledge,
}

impl<'a> Oracle<'a> {
    /// The oracle with this object knowledge.
    pub fn new(knowledge: &'a Knowledge) -> Self {
        Oracle { knowledge }
    }

    /// The partition the oracle completes `initial` to; `None` when no schema fits.
    pub fn choose(&self, initial: &Scene) -> Option<Partition> {
        let kept = consistent_schemas(self.knowledge, initial);
        let mut best: Option<(&Partition, usize)> = None;
        for (_, p) in &kept {
            let votes = kept.iter().filter(|(_, q)| q == p).count();
            if best.is_none_or(|(_, v)| votes > v) {
                best = Some((p, votes));
            }
        }
        best.map(|(p, _)| p.clone())
    }

    /// `initial` with every table object placed (into container 1 when no schema fits).
    pub fn arrange(&self, initial: &Scene) -> Result<Scene, SceneError> {
        complete(initial, self.choose(initial).as_ref())
    }
}

/// `initial` with every table object placed towards `goal` (into container 1 without
/// one), as both oracles place.
pub(crate) fn complete(initial: &Scene, goal: Option<&Partition>) -> Result<Scene, SceneError> {
    let targets = match goal {
        Some(p) => p.targets(initial),
        None => vec![1; initial.table().len()],
    };
    initial.place_table_objects(&targets)
}

/// Each example's scene arranged by `arrange`, the first failure named (for
/// `predict` of the methods that take one scene at a time).
pub fn predict_each<E: std::error::Error + Send + Sync + 'static>(
    method: &str,
    examples: &[Example],
    arrange: impl Fn(&Scene) -> Result<Scene, E>,
) -> Result<Vec<Scene>, EvalError> {
    examples
        .iter()
        .enumerate()
        .map(|(i, e)| {
            arrange(&e.initial).map_err(|source| EvalError::Failed {
                method: method.to_string(),
                example: i,
                source: source.into(),
            })
        })
        .collect()
}

impl Oracle<'_> {
    /// The method's name in results and errors.
    pub fn name(&self) -> String {
        "oracle".into()
    }

    /// One predicted scene per example, with every table object placed.
    pub fn predict(&self, examples: &[Example]) -> Result<Vec<Scene>, EvalError> {
        predict_each("oracle", examples, |s| self.arrange(s))
    }
}
