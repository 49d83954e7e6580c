//! Object knowledge as a fixed-width feature vector, for learned models.
//!
//! Three groups, each L2-normalised: the WordNet ancestors of the category's synset
//! (itself included), the nodes of its retail paths, and its six affordance labels.
//! Only nodes that at least two categories share and not every category has are kept:
//! a node of one category says nothing about similarity, and the roots say nothing at
//! all. The dot product of two categories' groups grows with what they share, which is
//! what the Wu–Palmer, retail and Jaccard similarities measure; nothing in the vector
//! depends on a scene or a goal.

use crate::{ObjectInfo, WordNet};
use std::collections::{BTreeMap, BTreeSet};

/// The feature vector of every category, `objects × dim`.
#[derive(Debug, Clone)]
pub(crate) struct Features {
    pub dim: usize,
    pub values: Vec<f32>,
}

impl Features {
    pub fn build(objects: &[ObjectInfo], wordnet: &WordNet) -> Features {
        let synset_sets: Vec<BTreeSet<String>> = objects
            .iter()
            .map(|o| {
                o.synset
                    .map(|s| {
                        wordnet
                            .ancestor_distances(s)
                            .keys()
                            .map(|&a| wordnet.name(a).to_string())
                            .collect()
                    })
                    .unwrap_or_default()
            })
            .collect();
        let retail_sets: Vec<BTreeSet<String>> = objects
            .iter()
            .map(|o| {
                o.retail_paths
                    .iter()
                    .flat_map(|p| (1..=p.len()).map(move |n| p[..n].join("/")))
                    .collect()
            })
            .collect();
        let synset_vocab = informative(&synset_sets);
        let retail_vocab = informative(&retail_sets);
        let groups = [synset_vocab.len(), retail_vocab.len(), 6];
        let dim = groups.iter().sum();
        let mut values = vec![0f32; objects.len() * dim];
        for (i, o) in objects.iter().enumerate() {
            let row = &mut values[i * dim..(i + 1) * dim];
            let (wn, rest) = row.split_at_mut(groups[0]);
            let (retail, aff) = rest.split_at_mut(groups[1]);
            for s in &synset_sets[i] {
                if let Some(&j) = synset_vocab.get(s) {
                    wn[j] = 1.0;
                }
            }
            for s in &retail_sets[i] {
                if let Some(&j) = retail_vocab.get(s) {
                    retail[j] = 1.0;
                }
            }
            if let Some(a) = o.affordances {
                for (x, &b) in aff.iter_mut().zip(a.iter()) {
                    *x = f32::from(u8::from(b));
                }
            }
            for group in [wn, retail, aff] {
                let norm = group.iter().map(|x| x * x).sum::<f32>().sqrt();
                if norm > 0.0 {
                    group.iter_mut().for_each(|x| *x /= norm);
                }
            }
        }
        Features { dim, values }
    }
}

/// Index of every node that at least two sets hold and not all of them do.
fn informative(sets: &[BTreeSet<String>]) -> BTreeMap<String, usize> {
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for s in sets {
        for n in s {
            *counts.entry(n).or_default() += 1;
        }
    }
    let with_any = sets.iter().filter(|s| !s.is_empty()).count();
    counts
        .into_iter()
        .filter(|&(_, c)| c >= 2 && c < with_any)
        .enumerate()
        .map(|(j, (n, _))| (n.to_string(), j))
        .collect()
}
