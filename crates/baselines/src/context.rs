//! The no-learning context baseline: per scene, pick the similarity under which the
//! objects already placed are most coherent, then place by it.
//!
//! Coherence of a similarity is leave-one-out over the placed objects: each placed
//! object in turn is taken out and put back into the receptacle of its most similar
//! remaining placed object; the similarity that puts back the most objects where they
//! were wins, and among equals the one whose margins (in units of its spread over the
//! placed pairs) are largest. Table objects are then placed as
//! [`crate::nearest_placed`] does, under that similarity.

pub use consor_knowledge::open::Similarity;
use consor_knowledge::open::{Description, Vocabulary};
use consor_knowledge::KnowledgeError;
use consor_scene::placing::{Choice, PlaceScene, Score};
use consor_scene::NamedScene;

fn std_dev(xs: &[f64]) -> f64 {
    if xs.len() < 2 {
        return 0.0;
    }
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64).sqrt()
}

/// The context baseline's decision for one scene.
#[derive(Debug, Clone, PartialEq)]
pub struct ContextPlacement {
    /// The similarity chosen for this scene.
    pub similarity: Similarity,
    /// Placed objects it puts back right in the leave-one-out check, of how many.
    pub coherence: (usize, usize),
    /// Each table object's choice under that similarity, in table order: its most
    /// similar placed object's receptacle, the runner-up the best of another.
    pub choices: Vec<Choice>,
}

/// The context baseline as a [`PlaceScene`] method.
pub struct ContextPlacer<'a>(pub &'a Vocabulary);

impl PlaceScene for ContextPlacer<'_> {
    type Error = KnowledgeError;

    /// The chosen similarity's values.
    fn score(&self) -> Score {
        Score::Similarity
    }

    fn place(&self, scene: &NamedScene) -> Result<Vec<Choice>, KnowledgeError> {
        Ok(context_placement(self.0, scene)?.choices)
    }
}

/// Places every table object of `scene` by the most coherent similarity.
pub fn context_placement(
    vocabulary: &Vocabulary,
    scene: &NamedScene,
) -> Result<ContextPlacement, KnowledgeError> {
    let placed = scene.placed();
    let names = scene.placed_then_table();
    let described = vocabulary.describe(&names)?;
    let (placed_d, table_d) = described.split_at(placed.len());
    // Each receptacle's best similarity to `d`, best first (ties to the lower index).
    let by_receptacle = |sim: Similarity, d: &Description| -> Vec<(usize, f64)> {
        let mut best: Vec<(usize, f64)> = Vec::new();
        for ((r, _), p) in placed.iter().zip(placed_d) {
            let x = sim.of(vocabulary, d, p);
            match best.iter_mut().find(|(q, _)| q == r) {
                Some(b) => b.1 = b.1.max(x),
                None => best.push((*r, x)),
            }
        }
        best.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        best
    };
    // Per similarity: placed objects put back right, then the sum of their margins
    // (own receptacle's best − the best elsewhere) in units of the similarity's spread
    // over the placed pairs, so that scales compare.
    let mut best: Option<(Similarity, usize, f64)> = None;
    for sim in Similarity::ALL {
        let pairwise: Vec<f64> = (0..placed.len())
            .flat_map(|i| (0..i).map(move |j| (i, j)))
            .map(|(i, j)| sim.of(vocabulary, &placed_d[i], &placed_d[j]))
            .collect();
        let spread = std_dev(&pairwise).max(1e-6);
        let mut right = 0;
        let mut margins = 0.0;
        for (i, ((r, _), d)) in placed.iter().zip(placed_d).enumerate() {
            let mut own = f64::NEG_INFINITY;
            let mut other = f64::NEG_INFINITY;
            for (j, ((q, _), p)) in placed.iter().zip(placed_d).enumerate() {
                if j == i {
                    continue;
                }
                let x = sim.of(vocabulary, d, p);
                if q == r {
                    own = own.max(x);
                } else {
                    other = other.max(x);
                }
            }
            if own.is_finite() && other.is_finite() {
                right += usize::from(own > other);
                margins += (own - other) / spread;
            }
        }
        let better = match best {
            None => true,
            Some((_, r, m)) => right > r || (right == r && margins > m),
        };
        if better {
            best = Some((sim, right, margins));
        }
    }
    let (similarity, right, _) = best.expect("ALL is not empty");
    let choices = table_d
        .iter()
        .map(|d| {
            let ranked = by_receptacle(similarity, d);
            Choice {
                receptacle: ranked.first().map_or(0, |b| b.0),
                score: ranked.first().map_or(0.0, |b| b.1),
                runner_up: ranked.get(1).copied(),
                because: None,
            }
        })
        .collect();
    Ok(ContextPlacement {
        similarity,
        coherence: (right, placed.len()),
        choices,
    })
}
