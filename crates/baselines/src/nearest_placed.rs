//! The no-learning placement for any names: each table object goes to the receptacle
//! of the most similar placed object, by MiniLM embedding cosine.
//!
//! A receptacle that holds nothing yet is scored by the cosine of the object to the
//! receptacle's own name (only when receptacles are named, not numbered), so "pantry"
//! can still receive "rice" in an empty home.

use consor_knowledge::open::Vocabulary;
use consor_knowledge::KnowledgeError;
use consor_scene::placing::{Choice, PlaceScene, Score};
use consor_scene::{KeyStyle, NamedScene};

/// The nearest placed object as a [`PlaceScene`] method.
pub struct NearestPlacer<'a>(pub &'a Vocabulary);

impl PlaceScene for NearestPlacer<'_> {
    type Error = KnowledgeError;

    /// Embedding cosines.
    fn score(&self) -> Score {
        Score::Similarity
    }

    fn place(&self, scene: &NamedScene) -> Result<Vec<Choice>, KnowledgeError> {
        nearest_placed(self.0, scene)
    }
}

/// Places every table object of `scene`, in table order: the score is the cosine
/// behind the choice, `because` the placed object that drove it (`None` when the
/// receptacle's name did).
pub fn nearest_placed(
    vocabulary: &Vocabulary,
    scene: &NamedScene,
) -> Result<Vec<Choice>, KnowledgeError> {
    let receptacles = scene.receptacles();
    let mut names: Vec<&str> = scene.objects().iter().map(String::as_str).collect();
    let named = scene.key_style() == KeyStyle::Named;
    if named {
        names.extend(receptacles.iter().map(|r| r.name.as_str()));
    }
    // One batch for everything the scene names; repeated names are embedded once.
    let by_name = vocabulary.embed_by_name(&names)?;
    let vector = |name: &str| &by_name[name][..];
    let mut out = Vec::with_capacity(scene.table().len());
    for object in scene.table() {
        let v = vector(object);
        let mut scores: Vec<(usize, f32, Option<String>)> = Vec::new();
        for (i, r) in receptacles.iter().enumerate() {
            let best = r
                .objects
                .iter()
                .map(|o| (consor_embed::cosine(v, vector(o)), o))
                .max_by(|a, b| a.0.total_cmp(&b.0));
            match best {
                Some((s, o)) => scores.push((i, s, Some(o.clone()))),
                None if named => scores.push((i, consor_embed::cosine(v, vector(&r.name)), None)),
                None => {}
            }
        }
        if scores.is_empty() {
            // Numbered receptacles, all empty: nothing to go by but the order.
            scores.push((0, 0.0, None));
        }
        scores.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        let (receptacle, score, because) = scores[0].clone();
        out.push(Choice {
            receptacle,
            score: f64::from(score),
            runner_up: scores.get(1).map(|(i, s, _)| (*i, f64::from(*s))),
            because,
        });
    }
    Ok(out)
}
