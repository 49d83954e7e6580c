//! The uniform-prior consistency bound (docs/spec.md §9's "consistency ceiling", `ceiling` in
//! JSON): the expected success rate of a method that knows the four schema rules and
//! takes every schema whose goal fits a scene as equally likely. It is not an upper
//! bound: the generator makes the schemas unequally likely given a scene (see
//! [`crate::bayes`] for the bound that is one).

use consor_knowledge::Knowledge;
use consor_scene::sed::matched_objects;
use consor_scene::{Partition, Scene, Schema};
use std::collections::HashMap;

/// The schemas whose goal for the scene's objects has exactly the scene's number of
/// containers and agrees with every object already placed (some one-to-one matching
/// of containers to goal groups puts each placed object into its own group), each
/// with its goal partition.
pub fn consistent_schemas(knowledge: &Knowledge, initial: &Scene) -> Vec<(Schema, Partition)> {
    let placed: usize = initial.containers().iter().map(Vec::len).sum();
    Schema::ALL
        .into_iter()
        .filter_map(|s| {
            let p = s.goal(knowledge, initial.objects()).ok()??;
            if p.len() != initial.num_containers() {
                return None;
            }
            (matched_objects(initial.containers(), p.groups()) == placed).then_some((s, p))
        })
        .collect()
}

/// One example's uniform-prior consistency bound: among the consistent schemas, the share
/// of those that give the most common partition (1 when they all agree).
pub fn example_ceiling(knowledge: &Knowledge, initial: &Scene) -> f64 {
    let kept = consistent_schemas(knowledge, initial);
    if kept.is_empty() {
        // Only when the initial scene contradicts all four rules (not a dataset scene).
        return 0.0;
    }
    let mut votes: HashMap<&Partition, usize> = HashMap::new();
    for (_, p) in &kept {
        *votes.entry(p).or_default() += 1;
    }
    let best = votes.values().copied().max().unwrap_or(0);
    best as f64 / kept.len() as f64
}

/// The uniform-prior consistency bound of a set of examples: the mean of [`example_ceiling`] over their initial
/// scenes (0 for an empty set).
pub fn ceiling<'a>(knowledge: &Knowledge, initials: impl IntoIterator<Item = &'a Scene>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for s in initials {
        sum += example_ceiling(knowledge, s);
        n += 1;
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}
