//! Placement for a home that remembers: what the home remembers of receptacles in
//! today's scene counts as evidence beside what is in view.
//!
//! Today's scene is recalled into a larger one ([`Recall`]): each receptacle in view
//! also holds the objects remembered in it (matched by [`home_key`]), except objects
//! in view today (today's view wins: their memory elsewhere is stale) and objects on
//! today's table (their memory is their own evidence, not an example). The evidence
//! features are computed on the recalled scene, and [`MemoryFeature`]s add to each
//! (object, receptacle) logit: how much of the receptacle's evidence is remembered
//! rather than seen, how old it is, and whether the table object itself is
//! remembered there (seen, placed by consor, or corrected by a person). Their weights
//! ([`MemoryWeights`], `data/memory-weights-*.json`) are fitted by maximum likelihood
//! on simulated days of the development scenes with the evidence weights held fixed
//! (`consor eval-memory`). With nothing remembered every memory feature is 0 and the
//! recalled scene is today's: placement is exactly what it is without a home.

use crate::weights::{FeatureSet, FittedWeights};
use crate::{
    raw_choices_with, recalibrated, Calibration, EvidenceError, EvidencePlacement, EvidencePlacer,
    SceneFeatures,
};
use consor_knowledge::open::EmbeddingModel;
use consor_scene::memory::{MemorySource, Remembered};
use consor_scene::names::home_key;
use consor_scene::placing::Choice;
use consor_scene::{NamedScene, Receptacle};
use std::collections::{HashMap, HashSet};

/// Seconds in a day: ages are in days.
pub const DAY: f64 = 86_400.0;

/// One memory feature of a (table object, receptacle) pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MemoryFeature {
    /// The object itself was seen in the receptacle or put there by a person (1, else
    /// 0).
    KnownHere,
    /// [`MemoryFeature::KnownHere`] times ln(1 + its age in days).
    KnownHereByAge,
    /// consor placed the object in the receptacle: its probability then.
    PlacedHere,
    /// A person said the object goes in the receptacle (1, else 0), beside
    /// [`MemoryFeature::KnownHere`]: what a correction adds to a sighting.
    CorrectedHere,
    /// The share of the receptacle's examples that are remembered, not seen today.
    RecalledShare,
    /// The remembered examples' ln(1 + age in days), summed, over all its examples.
    RecalledByAge,
    /// The share of its examples that a person put there (corrections).
    CorrectedShare,
    /// The share of its examples that are consor's own unconfirmed placements.
    PlacedShare,
}

/// Number of memory features.
pub const N_MEMORY: usize = MemoryFeature::ALL.len();

impl MemoryFeature {
    /// Every memory feature, in vector order.
    pub const ALL: [MemoryFeature; 8] = [
        MemoryFeature::KnownHere,
        MemoryFeature::KnownHereByAge,
        MemoryFeature::PlacedHere,
        MemoryFeature::CorrectedHere,
        MemoryFeature::RecalledShare,
        MemoryFeature::RecalledByAge,
        MemoryFeature::CorrectedShare,
        MemoryFeature::PlacedShare,
    ];

    /// Its stable id in weights files.
    pub fn id(self) -> &'static str {
        match self {
            MemoryFeature::KnownHere => "known_here",
            MemoryFeature::KnownHereByAge => "known_here_by_age",
            MemoryFeature::PlacedHere => "placed_here",
            MemoryFeature::CorrectedHere => "corrected_here",
            MemoryFeature::RecalledShare => "recalled_share",
            MemoryFeature::RecalledByAge => "recalled_by_age",
            MemoryFeature::CorrectedShare => "corrected_share",
            MemoryFeature::PlacedShare => "placed_share",
        }
    }

    /// The features whose weights may only lower a placement: a memory counts less the
    /// older it is (the development scenes have no time in them to fit that from).
    pub const OLDER_COUNTS_LESS: [MemoryFeature; 2] =
        [MemoryFeature::KnownHereByAge, MemoryFeature::RecalledByAge];

    /// The features whose weights may only raise a placement: a person's word counts
    /// at least as much as a sighting.
    pub const CORRECTIONS_COUNT_MORE: [MemoryFeature; 1] = [MemoryFeature::CorrectedHere];

    /// Its position in a [`MemoryFeatures`] vector.
    pub fn index(self) -> usize {
        MemoryFeature::ALL
            .iter()
            .position(|f| *f == self)
            .unwrap_or_default()
    }
}

/// The memory features of one pair, in [`MemoryFeature::ALL`] order.
pub type MemoryFeatures = [f64; N_MEMORY];

/// Today's scene with what the home remembers of its receptacles.
#[derive(Debug, Clone)]
pub struct Recall {
    /// Today's receptacles, each also holding its remembered objects (after today's).
    pub scene: NamedScene,
    /// Per receptacle, the memories added to it, in the order added.
    pub added: Vec<Vec<Remembered>>,
    /// Per table object, per receptacle: the object's own memory there.
    pub own: Vec<Vec<Option<Remembered>>>,
    /// Memories not used because today's view shows the object elsewhere.
    pub overridden: usize,
}

impl Recall {
    /// Recalls `memory` into `scene`.
    pub fn of(scene: &NamedScene, memory: &[Remembered]) -> Result<Recall, EvidenceError> {
        let index: HashMap<String, usize> = scene
            .receptacles()
            .iter()
            .enumerate()
            .map(|(i, r)| (home_key(&r.name), i))
            .collect();
        let in_view: HashSet<String> = scene
            .receptacles()
            .iter()
            .flat_map(|r| r.objects.iter().map(|o| home_key(o)))
            .collect();
        let table: Vec<String> = scene.table().iter().map(|o| home_key(o)).collect();
        let n = scene.receptacles().len();
        let mut added: Vec<Vec<Remembered>> = vec![Vec::new(); n];
        let mut own: Vec<Vec<Option<Remembered>>> = vec![vec![None; n]; table.len()];
        let mut overridden = 0;
        for m in memory {
            let object = home_key(&m.object);
            if in_view.contains(&object) {
                // Seen today: where it is now is in view.
                overridden += usize::from(!held_in(scene, &index, m));
                continue;
            }
            let Some(&r) = index.get(&home_key(&m.receptacle)) else {
                continue;
            };
            let mut on_table = false;
            for (t, key) in table.iter().enumerate() {
                if *key == object {
                    own[t][r] = Some(m.clone());
                    on_table = true;
                }
            }
            if !on_table && !added[r].iter().any(|a| home_key(&a.object) == object) {
                added[r].push(m.clone());
            }
        }
        let receptacles = scene
            .receptacles()
            .iter()
            .zip(&added)
            .map(|(r, a)| Receptacle {
                name: r.name.clone(),
                objects: r
                    .objects
                    .iter()
                    .cloned()
                    .chain(a.iter().map(|m| m.object.clone()))
                    .collect(),
            })
            .collect();
        let scene = NamedScene::new(receptacles, scene.table().to_vec())
            .map_err(|e| EvidenceError::Memory(e.to_string()))?;
        Ok(Recall {
            scene,
            added,
            own,
            overridden,
        })
    }

    /// Whether anything was recalled.
    pub fn is_empty(&self) -> bool {
        self.added.iter().all(Vec::is_empty) && self.own.iter().flatten().all(Option::is_none)
    }

    /// The memory features of every table object against every receptacle, with ages
    /// counted at `now` (Unix seconds).
    pub fn features(&self, now: i64) -> Vec<Vec<MemoryFeatures>> {
        let age = |m: &Remembered| ((now - m.at).max(0) as f64 / DAY).ln_1p();
        let shares: Vec<MemoryFeatures> = self
            .scene
            .receptacles()
            .iter()
            .zip(&self.added)
            .map(|(r, added)| {
                let mut f = [0.0; N_MEMORY];
                let total = r.objects.len().max(1) as f64;
                let count = |s: MemorySource| added.iter().filter(|m| m.source == s).count() as f64;
                f[MemoryFeature::RecalledShare.index()] = added.len() as f64 / total;
                f[MemoryFeature::RecalledByAge.index()] =
                    added.iter().map(age).sum::<f64>() / total;
                f[MemoryFeature::CorrectedShare.index()] = count(MemorySource::Corrected) / total;
                f[MemoryFeature::PlacedShare.index()] = count(MemorySource::Placed) / total;
                f
            })
            .collect();
        self.own
            .iter()
            .map(|row| {
                row.iter()
                    .zip(&shares)
                    .map(|(own, share)| {
                        let mut f = *share;
                        if let Some(m) = own {
                            let at = |x: MemoryFeature| x.index();
                            if m.source == MemorySource::Placed {
                                f[at(MemoryFeature::PlacedHere)] = m.probability.unwrap_or(0.5);
                            } else {
                                f[at(MemoryFeature::KnownHere)] = 1.0;
                                f[at(MemoryFeature::KnownHereByAge)] = age(m);
                            }
                            if m.source == MemorySource::Corrected {
                                f[at(MemoryFeature::CorrectedHere)] = 1.0;
                            }
                        }
                        f
                    })
                    .collect()
            })
            .collect()
    }
}

/// Whether `m`'s object is in view today in `m`'s own receptacle (a memory confirmed,
/// not overridden).
fn held_in(scene: &NamedScene, index: &HashMap<String, usize>, m: &Remembered) -> bool {
    index.get(&home_key(&m.receptacle)).is_some_and(|&r| {
        let key = home_key(&m.object);
        scene.receptacles()[r]
            .objects
            .iter()
            .any(|o| home_key(o) == key)
    })
}

/// The fitted weights of the memory features, with where they came from
/// (`data/memory-weights-*.json`): their calibration recalibrates a placement into the
/// receptacle the table object was seen in or corrected to (fitted on out-of-fold
/// placements of simulated days); every other placement keeps the evidence weights'.
pub type MemoryWeights = FittedWeights<MemoryFeature>;

impl FeatureSet for MemoryFeature {
    type Vector = MemoryFeatures;
    type Calibration = Option<Calibration>;
    const FIT_COMMAND: &'static str = "consor eval-memory";

    fn ids() -> Vec<&'static str> {
        MemoryFeature::ALL.iter().map(|f| f.id()).collect()
    }

    fn describe(i: usize) -> &'static str {
        MemoryFeature::ALL[i].id()
    }

    fn values(v: &MemoryFeatures) -> &[f64] {
        v
    }

    fn values_mut(v: &mut MemoryFeatures) -> &mut [f64] {
        v
    }

    fn shipped_file(embedding: EmbeddingModel) -> (&'static str, &'static str) {
        match embedding {
            EmbeddingModel::MpNet => (
                include_str!("../../../data/memory-weights-mpnet.json"),
                "data/memory-weights-mpnet.json",
            ),
            EmbeddingModel::MiniLm => (
                include_str!("../../../data/memory-weights-minilm.json"),
                "data/memory-weights-minilm.json",
            ),
        }
    }
}

/// A scene placed for a home.
#[derive(Debug, Clone)]
pub struct HomePlacement {
    /// The placement: choices in table order and each receptacle's rule.
    pub placement: EvidencePlacement,
    /// Per table object, the memory its placement rests on, if any.
    pub rests_on: Vec<Option<Remembered>>,
    /// What was recalled.
    pub recall: Recall,
}

impl EvidencePlacer<'_> {
    /// Places `scene` for a home that remembers `memory`, ages counted at `now`.
    pub fn place_remembering(
        &self,
        scene: &NamedScene,
        memory: &[Remembered],
        now: i64,
        weights: &MemoryWeights,
    ) -> Result<HomePlacement, EvidenceError> {
        let w = weights.weights;
        let recall = Recall::of(scene, memory)?;
        let features = self.features(&recall.scene, self.leave_own_category_out)?;
        let memory_features = recall.features(now);
        let choices = remembering_choices(
            self.weights,
            &features,
            &memory_features,
            &w,
            weights.calibration.as_ref(),
        );
        let rests_on = choices
            .iter()
            .enumerate()
            .map(|(t, c)| rests_on(self, &recall, t, c))
            .collect::<Result<_, _>>()?;
        Ok(HomePlacement {
            placement: EvidencePlacement {
                choices,
                rules: features.rules,
            },
            rests_on,
            recall,
        })
    }
}

/// Recalibrated choices with the memory features' logits added: a placement into the
/// table object's own remembered receptacle by `own` (when given), the others by the
/// evidence weights' recalibration.
pub fn remembering_choices(
    weights: &crate::Weights,
    features: &SceneFeatures,
    memory: &[Vec<MemoryFeatures>],
    w: &MemoryFeatures,
    own: Option<&Calibration>,
) -> Vec<Choice> {
    let extra = memory_logits(memory, w);
    raw_choices_with(weights, features, Some(&extra))
        .into_iter()
        .enumerate()
        .map(|(t, c)| {
            let calibration = match own {
                Some(own) if is_own(&memory[t][c.receptacle]) => own,
                _ => &weights.calibration,
            };
            recalibrated(calibration, features, c)
        })
        .collect()
}

/// Whether a pair's memory features say the table object itself was seen there or
/// put there by a person (consor's own placements keep the evidence recalibration).
pub fn is_own(g: &MemoryFeatures) -> bool {
    g[MemoryFeature::KnownHere.index()] != 0.0
}

/// `w · g` for every (table object, receptacle).
pub fn memory_logits(memory: &[Vec<MemoryFeatures>], w: &MemoryFeatures) -> Vec<Vec<f64>> {
    memory
        .iter()
        .map(|row| {
            row.iter()
                .map(|g| g.iter().zip(w).map(|(x, w)| x * w).sum())
                .collect()
        })
        .collect()
}

/// The memory table object `t`'s choice rests on: its own memory in the chosen
/// receptacle, else the chosen receptacle's most similar example when that one is
/// remembered rather than seen.
fn rests_on(
    placer: &EvidencePlacer,
    recall: &Recall,
    t: usize,
    choice: &Choice,
) -> Result<Option<Remembered>, EvidenceError> {
    let r = choice.receptacle;
    if let Some(m) = &recall.own[t][r] {
        return Ok(Some(m.clone()));
    }
    if recall.added[r].is_empty() {
        return Ok(None);
    }
    let object = &recall.scene.table()[t];
    let examples = &recall.scene.receptacles()[r].objects;
    let mut names: Vec<&str> = examples.iter().map(String::as_str).collect();
    names.push(object);
    let vectors = placer.vocabulary.embed_by_name(&names)?;
    let best = examples.iter().enumerate().max_by(|a, b| {
        let s = |o: &String| crate::cosine(&vectors[object.as_str()], &vectors[o.as_str()]);
        s(a.1).total_cmp(&s(b.1)).then(b.0.cmp(&a.0))
    });
    let seen_today = recall.scene.receptacles()[r].objects.len() - recall.added[r].len();
    Ok(best
        .filter(|(i, _)| *i >= seen_today)
        .map(|(i, _)| recall.added[r][i - seen_today].clone()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(receptacles: &[(&str, &[&str])], table: &[&str]) -> NamedScene {
        NamedScene::new(
            receptacles
                .iter()
                .map(|(n, o)| Receptacle {
                    name: n.to_string(),
                    objects: o.iter().map(|x| x.to_string()).collect(),
                })
                .collect(),
            table.iter().map(|x| x.to_string()).collect(),
        )
        .expect("a valid scene")
    }

    fn memory(object: &str, receptacle: &str, source: MemorySource, at: i64) -> Remembered {
        Remembered {
            object: object.into(),
            receptacle: receptacle.into(),
            source,
            probability: (source == MemorySource::Placed).then_some(0.8),
            at,
        }
    }

    #[test]
    fn remembered_objects_fill_the_receptacles_in_view_and_todays_view_wins() {
        let today = scene(
            &[("Door Shelf", &[]), ("pantry", &["rice"])],
            &["oat milk", "pasta"],
        );
        let m = [
            memory("almond milk", "door shelf", MemorySource::Seen, 0),
            memory("rice", "door shelf", MemorySource::Seen, 0),
            memory("oat milk", "door  shelf", MemorySource::Corrected, 0),
            memory("ketchup", "garage", MemorySource::Seen, 0),
        ];
        let recall = Recall::of(&today, &m).expect("recalled");
        assert_eq!(
            recall.scene.receptacles()[0].objects,
            vec!["almond milk".to_string()],
            "rice is in view in the pantry: its memory in the door shelf is stale"
        );
        assert_eq!(recall.overridden, 1);
        assert_eq!(
            recall.own[0][0].as_ref().map(|x| x.source),
            Some(MemorySource::Corrected)
        );
        assert!(recall.own[1].iter().all(Option::is_none));
        let f = recall.features(DAY as i64 * 3);
        let at = |x: MemoryFeature| x.index();
        assert_eq!(f[0][0][at(MemoryFeature::CorrectedHere)], 1.0);
        assert_eq!(f[0][0][at(MemoryFeature::RecalledShare)], 1.0);
        assert!((f[0][0][at(MemoryFeature::RecalledByAge)] - 4f64.ln()).abs() < 1e-12);
        assert_eq!(f[1][1], [0.0; N_MEMORY], "the pantry recalls nothing");
    }

    #[test]
    fn nothing_remembered_recalls_todays_scene() {
        let today = scene(&[("a", &["cup"]), ("b", &[])], &["plate"]);
        let recall = Recall::of(&today, &[]).expect("recalled");
        assert!(recall.is_empty());
        assert_eq!(recall.scene, today);
        assert!(recall
            .features(0)
            .iter()
            .flatten()
            .all(|f| *f == [0.0; N_MEMORY]));
    }

    #[test]
    fn the_shipped_memory_weights_read() {
        for e in [EmbeddingModel::MpNet, EmbeddingModel::MiniLm] {
            let w = MemoryWeights::shipped(e).expect("shipped weights read");
            assert!(w.weights.iter().any(|&x| x != 0.0));
        }
        let other = MemoryWeights::fitted([0.0; N_MEMORY], EmbeddingModel::MiniLm);
        assert!(MemoryWeights::from_json(&other.to_json(), "x", EmbeddingModel::MpNet).is_err());
    }
}
