//! Pairwise similarity tables of all categories, computed once at load.

use crate::{ObjectId, ObjectInfo, WordNet};

#[derive(Debug)]
pub(crate) struct Tables {
    n: usize,
    wup: Vec<Option<f64>>,
    retail: Vec<Option<f64>>,
    affordance: Vec<Option<f64>>,
}

impl Tables {
    pub(crate) fn build(objects: &[ObjectInfo], wordnet: &WordNet) -> Tables {
        let n = objects.len();
        let mut t = Tables {
            n,
            wup: vec![None; n * n],
            retail: vec![None; n * n],
            affordance: vec![None; n * n],
        };
        for (i, a) in objects.iter().enumerate() {
            for (j, b) in objects.iter().enumerate().skip(i) {
                let wup = match (a.synset, b.synset) {
                    (Some(x), Some(y)) => wordnet.wup_similarity(x, y),
                    _ => None,
                };
                let retail = retail_similarity(&a.retail_paths, &b.retail_paths);
                let affordance = match (a.affordances, b.affordances) {
                    (Some(x), Some(y)) => Some(jaccard_distance(&x, &y)),
                    _ => None,
                };
                for (p, q) in [(i, j), (j, i)] {
                    t.wup[p * n + q] = wup;
                    t.retail[p * n + q] = retail;
                    t.affordance[p * n + q] = affordance;
                }
            }
        }
        t
    }

    pub(crate) fn wup(&self, a: ObjectId, b: ObjectId) -> Option<f64> {
        self.wup[a.index() * self.n + b.index()]
    }

    pub(crate) fn retail(&self, a: ObjectId, b: ObjectId) -> Option<f64> {
        self.retail[a.index() * self.n + b.index()]
    }

    pub(crate) fn affordance(&self, a: ObjectId, b: ObjectId) -> Option<f64> {
        self.affordance[a.index() * self.n + b.index()]
    }
}

/// Retail-tree similarity of docs/spec.md §3: identical paths give 1; otherwise an object's
/// depth is its path length + 1 and sim = 2·depth(LCS) / (depth_a + depth_b), where the
/// LCS is the deepest node on both paths (the root `Object` has depth 1). Maximum over
/// path pairs.
pub fn retail_similarity(a: &[Vec<String>], b: &[Vec<String>]) -> Option<f64> {
    let mut best: Option<f64> = None;
    for pa in a {
        for pb in b {
            let sim = if pa == pb {
                1.0
            } else {
                let lcs_depth = pa
                    .iter()
                    .enumerate()
                    .filter(|(_, node)| pb.contains(node))
                    .map(|(i, _)| i + 1)
                    .max()
                    .unwrap_or(0);
                2.0 * lcs_depth as f64 / ((pa.len() + 1) + (pb.len() + 1)) as f64
            };
            best = Some(best.map_or(sim, |x: f64| x.max(sim)));
        }
    }
    best
}

/// Jaccard distance of two binary label vectors; 0 when they are equal (both empty too).
pub fn jaccard_distance(a: &[bool; 6], b: &[bool; 6]) -> f64 {
    if a == b {
        return 0.0;
    }
    let both = a.iter().zip(b).filter(|(x, y)| **x && **y).count();
    let either = a.iter().zip(b).filter(|(x, y)| **x || **y).count();
    1.0 - both as f64 / either as f64
}
