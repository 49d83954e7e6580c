//! The no-learning baselines (`nearest`, `context`, `affinity`) as methods that own
//! what they read. Only in builds with the `baselines` feature (the whole tool's).

use crate::methods::{Options, PlacementMethod, AFFINITY, CONTEXT};
use crate::ServiceError;
use consor_baselines::context::ContextPlacer;
use consor_baselines::nearest_placed::NearestPlacer;
use consor_baselines::receptacle_affinity::{AffinityPlacer, ReceptacleAffinity};
use consor_knowledge::open::Vocabulary;
use consor_scene::placing::{Choice, PlaceScene, Score};
use consor_scene::NamedScene;
use std::sync::Arc;

/// Weight of the nearest placed object beside the receptacle-name affinity (chosen on
/// Housekeep val, own categories left out: 0 → 44.8 %, 0.25 → 43.8, 0.5 → 44.7, 1 →
/// 45.1 % macro).
const PLACED_WEIGHT: f64 = 1.0;

/// `nearest`, `context` or `affinity` (by its name), and its name in words.
pub(crate) fn load(
    name: &'static str,
    vocabulary: &Arc<Vocabulary>,
    options: Options,
) -> Result<(Box<dyn PlacementMethod>, String), ServiceError> {
    let which = match name {
        CONTEXT => Baseline::Context,
        AFFINITY => Baseline::Affinity {
            votes: ReceptacleAffinity::builtin(vocabulary)?,
            leave_own_category_out: options.leave_own_category_out,
        },
        _ => Baseline::Nearest,
    };
    let name = format!("{name} (no learning; {} embedding)", vocabulary.model());
    let method = BaselineMethod {
        vocabulary: Arc::clone(vocabulary),
        which,
    };
    Ok((Box::new(method), name))
}

enum Baseline {
    Nearest,
    Context,
    Affinity {
        votes: ReceptacleAffinity,
        leave_own_category_out: bool,
    },
}

/// A baseline with the knowledge of names it reads.
struct BaselineMethod {
    vocabulary: Arc<Vocabulary>,
    which: Baseline,
}

impl PlaceScene for BaselineMethod {
    type Error = ServiceError;

    /// Cosines, or affinity plus weighted cosines: no probability.
    fn score(&self) -> Score {
        Score::Similarity
    }

    fn place(&self, scene: &NamedScene) -> Result<Vec<Choice>, ServiceError> {
        let vocabulary = &self.vocabulary;
        Ok(match &self.which {
            Baseline::Nearest => NearestPlacer(vocabulary).place(scene)?,
            Baseline::Context => ContextPlacer(vocabulary).place(scene)?,
            Baseline::Affinity {
                votes,
                leave_own_category_out,
            } => AffinityPlacer {
                vocabulary,
                affinity: votes,
                placed_weight: PLACED_WEIGHT,
                leave_own_category_out: *leave_own_category_out,
            }
            .place(scene)?,
        })
    }
}

impl PlacementMethod for BaselineMethod {}
