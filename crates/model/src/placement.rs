//! Centroid placement (docs/spec.md §6): each table object goes to the container whose
//! centroid (of its tokens in the initial scene, placeholder included) is most similar.
//! All objects are placed at once, from the initial scene.

use crate::config::PlacementRule;
use crate::encoding::EncodedScene;

/// The choice for one table object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choice {
    /// The chosen container (1-based).
    pub container: usize,
    /// Similarity to it (cosine or dot product, per the rule).
    pub score: f32,
    /// The second-best container (1-based) and the similarity to it (`None` with one
    /// container).
    pub runner_up: Option<(usize, f32)>,
}

/// Places the table objects of `scene` from its token embeddings (`len × d`, row-major).
pub fn place(
    embeddings: &[f32],
    d: usize,
    scene: &EncodedScene,
    rule: PlacementRule,
) -> Vec<Choice> {
    let k = scene.num_containers;
    let mut centroids = vec![0f32; k * d];
    let mut counts = vec![0usize; k];
    for (t, &c) in scene.container.iter().enumerate() {
        if c > 0 {
            counts[c - 1] += 1;
            let row = &embeddings[t * d..(t + 1) * d];
            for (a, &b) in centroids[(c - 1) * d..c * d].iter_mut().zip(row) {
                *a += b;
            }
        }
    }
    for (c, &n) in counts.iter().enumerate() {
        let cen = &mut centroids[c * d..(c + 1) * d];
        let scale = match rule {
            PlacementRule::Dot => 1.0 / n.max(1) as f32,
            PlacementRule::Cosine => {
                let norm = cen.iter().map(|x| x * x).sum::<f32>().sqrt();
                if norm > 0.0 {
                    1.0 / norm
                } else {
                    0.0
                }
            }
        };
        cen.iter_mut().for_each(|x| *x *= scale);
    }
    scene
        .table_tokens
        .iter()
        .map(|&t| {
            let e = &embeddings[t * d..(t + 1) * d];
            let mut best = (0usize, f32::NEG_INFINITY);
            let mut second: Option<(usize, f32)> = None;
            for c in 0..k {
                let s: f32 = e
                    .iter()
                    .zip(&centroids[c * d..(c + 1) * d])
                    .map(|(a, b)| a * b)
                    .sum();
                let demoted = if s > best.1 {
                    let old = best;
                    best = (c, s);
                    (old.1 > f32::NEG_INFINITY).then_some(old)
                } else {
                    Some((c, s))
                };
                if let Some(d) = demoted {
                    if second.is_none_or(|x| d.1 > x.1) {
                        second = Some(d);
                    }
                }
            }
            Choice {
                container: best.0 + 1,
                score: best.1,
                runner_up: second.map(|(c, s)| (c + 1, s)),
            }
        })
        .collect()
}
