//! The crowd-vote baseline: each table object goes to the receptacle with the highest
//! Housekeep affinity ([`ReceptacleAffinity`], in consor-knowledge) plus the cosine to
//! the receptacle's name and to its nearest placed object.

use consor_knowledge::open::Vocabulary;
pub use consor_knowledge::receptacle_affinity::{housekeep_categories, ReceptacleAffinity};
use consor_knowledge::KnowledgeError;
use consor_scene::placing::{Choice, PlaceScene, Score};

/// Weight of the cosine between the object and the receptacle's name, for any name
/// (chosen on Housekeep val as the others: 0 → 47.8 %, 0.2 → 48.0, 0.5 → 49.4,
/// 1 → 49.8, 2 → 49.4, 4 → 37.8 %).
const NAME_WEIGHT: f64 = 1.0;

/// Places every table object of `scene` by its affinity to each receptacle's name, plus
/// [`NAME_WEIGHT`] × its cosine to that name, plus `placed_weight` × its cosine to the
/// most similar object already there; receptacles whose names are not Housekeep-style
/// get no affinity term. Categories
/// equal to the object's own name do not vote when `leave_own_category_out` (how an
/// evaluation on annotated categories stays honest).
pub fn affinity_placement(
    vocabulary: &Vocabulary,
    affinity: &ReceptacleAffinity,
    scene: &consor_scene::NamedScene,
    placed_weight: f64,
    leave_own_category_out: bool,
) -> Result<Vec<usize>, KnowledgeError> {
    let placer = AffinityPlacer {
        vocabulary,
        affinity,
        placed_weight,
        leave_own_category_out,
    };
    Ok(placer
        .place(scene)?
        .into_iter()
        .map(|c| c.receptacle)
        .collect())
}

/// The crowd-vote baseline as a [`PlaceScene`] method ([`affinity_placement`]).
pub struct AffinityPlacer<'a> {
    /// Names' embeddings.
    pub vocabulary: &'a Vocabulary,
    /// The crowd votes.
    pub affinity: &'a ReceptacleAffinity,
    /// Weight of the cosine to the most similar placed object.
    pub placed_weight: f64,
    /// Categories named like the object do not vote.
    pub leave_own_category_out: bool,
}

impl PlaceScene for AffinityPlacer<'_> {
    type Error = KnowledgeError;

    /// Affinity plus weighted cosines: no probability.
    fn score(&self) -> Score {
        Score::Similarity
    }

    fn place(&self, scene: &consor_scene::NamedScene) -> Result<Vec<Choice>, KnowledgeError> {
        let (vocabulary, affinity) = (self.vocabulary, self.affinity);
        let (placed_weight, leave_own_category_out) =
            (self.placed_weight, self.leave_own_category_out);
        let mut names: Vec<&str> = scene.objects().iter().map(String::as_str).collect();
        names.extend(scene.receptacles().iter().map(|r| r.name.as_str()));
        let by_name = vocabulary.embed_by_name(&names)?;
        let vector = |n: &str| &by_name[n][..];
        Ok(scene
            .table()
            .iter()
            .map(|object| {
                let v = vector(object);
                let exclude = leave_own_category_out.then_some(object.as_str());
                let mut ranked: Vec<(usize, f64)> = scene
                    .receptacles()
                    .iter()
                    .enumerate()
                    .map(|(i, r)| {
                        let near = r
                            .objects
                            .iter()
                            .map(|o| f64::from(consor_embed::cosine(v, vector(o))))
                            .fold(f64::NEG_INFINITY, f64::max);
                        let near = if near.is_finite() { near } else { 0.0 };
                        let a = affinity.affinity(v, &r.name, exclude).unwrap_or(0.0);
                        let name = f64::from(consor_embed::cosine(v, vector(&r.name)));
                        (i, a + placed_weight * near + NAME_WEIGHT * name)
                    })
                    .collect();
                ranked.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
                Choice {
                    receptacle: ranked.first().map_or(0, |b| b.0),
                    score: ranked.first().map_or(0.0, |b| b.1),
                    runner_up: ranked.get(1).copied(),
                    because: None,
                }
            })
            .collect())
    }
}
