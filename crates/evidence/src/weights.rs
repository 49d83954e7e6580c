//! Fitted weights with where they came from, one file layout for every fit
//! ([`FittedWeights`] of a [`FeatureSet`]): the evidence weights
//! (`data/evidence-weights-*.json`) and the memory weights
//! (`data/memory-weights-*.json`). One weight a feature, keyed by the feature's id,
//! the embedding they were fitted with (checked when they are loaded), the data, the
//! command and the recalibration.

use crate::features::{Feature, Features};
use crate::EvidenceError;
use consor_knowledge::open::EmbeddingModel;
use serde::{Deserialize, Serialize};

/// A placement's probability recalibrated: `σ((slope + slope_per_log_places ·
/// ln(places)) · logit(p) + offset + per_log_places · ln(places) + if_empty · [the
/// receptacle holds nothing])`, with
/// `places` the scene's number of distinct places (a house of 60 receptacles is not as
/// sure as a closet of three; a placement on names alone not as sure as one on
/// examples). Fitted on out-of-fold placements ([`crate::fit::fit_calibration`]).
/// A scene of more places than [`Calibration::most_places`] counts as that many: the
/// recalibration is not extrapolated past the scenes it was fitted on (a fit on
/// households of a few places does not sharpen a house of sixty).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Multiplies the log-odds.
    pub slope: f64,
    /// Added to the log-odds.
    pub offset: f64,
    /// Times the log of the number of places, added to the log-odds.
    pub per_log_places: f64,
    /// Added to the log-odds when the chosen receptacle holds nothing yet.
    pub if_empty: f64,
    /// Added to the slope per unit of the log of the number of places.
    #[serde(default)]
    pub slope_per_log_places: f64,
    /// The most places of any scene of the placements it was fitted on (`None`: no
    /// bound).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub most_places: Option<usize>,
}

impl Default for Calibration {
    /// No change.
    fn default() -> Self {
        Calibration {
            slope: 1.0,
            offset: 0.0,
            per_log_places: 0.0,
            if_empty: 0.0,
            slope_per_log_places: 0.0,
            most_places: None,
        }
    }
}

impl Calibration {
    /// The recalibrated probability of `p` in a scene of `places` places, for a
    /// receptacle that holds nothing yet when `empty`.
    pub fn apply(&self, p: f64, places: usize, empty: bool) -> f64 {
        let p = p.clamp(1e-9, 1.0 - 1e-9);
        let log_places = self.log_places(places);
        let z = (self.slope + self.slope_per_log_places * log_places) * (p / (1.0 - p)).ln()
            + self.offset
            + self.per_log_places * log_places
            + if empty { self.if_empty } else { 0.0 };
        1.0 / (1.0 + (-z).exp())
    }

    /// The log of a scene's number of places, at most that of [`Calibration::most_places`].
    fn log_places(&self, places: usize) -> f64 {
        log_places(places.min(self.most_places.unwrap_or(usize::MAX)))
    }
}

/// The log of a scene's number of places (0 for a scene of none): what the features and
/// the recalibration that grow with the places multiply.
pub fn log_places(places: usize) -> f64 {
    (places.max(1) as f64).ln()
}

impl std::fmt::Display for Calibration {
    /// "slope 1.105 + -0.067 per log place, offset 0.301, per log place -0.071, if empty
    /// 0.327, scenes counted up to 65 places".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "slope {:.3} + {:.3} per log place, offset {:.3}, per log place {:.3}, if empty {:.3}",
            self.slope, self.slope_per_log_places, self.offset, self.per_log_places, self.if_empty
        )?;
        match self.most_places {
            Some(n) => write!(f, ", scenes counted up to {n} places"),
            None => Ok(()),
        }
    }
}

/// The features a weights file weighs: the evidence features ([`Feature`]) and the
/// memory features ([`crate::memory::MemoryFeature`]). One file layout
/// ([`FittedWeights`]) carries either, read and checked once, when it is loaded.
pub trait FeatureSet {
    /// One weight per feature, in [`FeatureSet::ids`] order.
    type Vector: Copy + Default + PartialEq + std::fmt::Debug;
    /// How a fit's probabilities are recalibrated (written as the file's
    /// `calibration`; a file without one reads as its default).
    type Calibration: Clone
        + Default
        + PartialEq
        + std::fmt::Debug
        + Serialize
        + serde::de::DeserializeOwned;
    /// The command that fits them (named when a file cannot be used).
    const FIT_COMMAND: &'static str;
    /// Each feature's id (its weight's key in the file), in vector order.
    fn ids() -> Vec<&'static str>;
    /// What feature `i` measures, in words.
    fn describe(i: usize) -> &'static str;
    /// The vector's weights, in order.
    fn values(v: &Self::Vector) -> &[f64];
    /// The vector's weights, to be set.
    fn values_mut(v: &mut Self::Vector) -> &mut [f64];
    /// The shipped file for an embedding: its text and its path in the repository.
    fn shipped_file(embedding: EmbeddingModel) -> (&'static str, &'static str);
}

/// Fitted weights with where they came from: one weight per feature of `F`, the
/// embedding they were fitted with (checked at load), the development files, the
/// command and the recalibration.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedWeights<F: FeatureSet> {
    /// One weight a feature.
    pub weights: F::Vector,
    /// The embedding the features were computed with.
    pub embedding: EmbeddingModel,
    /// The development files they were fitted on.
    pub fitted_on: Vec<String>,
    /// The command that fitted them.
    pub command: String,
    /// How a placement's probability is recalibrated.
    pub calibration: F::Calibration,
}

/// The evidence placement's weights (`data/evidence-weights-*.json`).
pub type Weights = FittedWeights<Feature>;

/// The file's layout: weights keyed by feature id, in the feature set's order.
#[derive(Serialize, Deserialize)]
struct Stored<C> {
    weights: serde_json::Map<String, serde_json::Value>,
    /// The embedding's name ([`EmbeddingModel::name`]).
    embedding: String,
    fitted_on: Vec<String>,
    command: String,
    #[serde(default)]
    calibration: C,
}

impl FeatureSet for Feature {
    type Vector = Features;
    type Calibration = Calibration;
    const FIT_COMMAND: &'static str = "consor fit-evidence";

    fn ids() -> Vec<&'static str> {
        Feature::ALL.iter().map(|f| f.id()).collect()
    }

    fn describe(i: usize) -> &'static str {
        Feature::ALL[i].describe()
    }

    fn values(v: &Features) -> &[f64] {
        &v.0
    }

    fn values_mut(v: &mut Features) -> &mut [f64] {
        &mut v.0
    }

    fn shipped_file(embedding: EmbeddingModel) -> (&'static str, &'static str) {
        match embedding {
            EmbeddingModel::MpNet => (
                include_str!("../../../data/evidence-weights-mpnet.json"),
                "data/evidence-weights-mpnet.json",
            ),
            EmbeddingModel::MiniLm => (
                include_str!("../../../data/evidence-weights-minilm.json"),
                "data/evidence-weights-minilm.json",
            ),
        }
    }
}

impl<F: FeatureSet> FittedWeights<F> {
    /// Weights just fitted for features computed with `embedding`, not yet recalibrated
    /// and with no record of their data.
    pub fn fitted(weights: F::Vector, embedding: EmbeddingModel) -> FittedWeights<F> {
        FittedWeights {
            weights,
            embedding,
            fitted_on: Vec::new(),
            command: String::new(),
            calibration: F::Calibration::default(),
        }
    }

    /// Reads weights for features computed with `embedding`, refusing ones for other
    /// features or fitted with another embedding.
    pub fn from_json(
        text: &str,
        source_name: &str,
        embedding: EmbeddingModel,
    ) -> Result<FittedWeights<F>, EvidenceError> {
        let bad = |problem: String| EvidenceError::BadWeights {
            source_name: source_name.to_string(),
            problem,
        };
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
        if value
            .get("weights")
            .is_some_and(serde_json::Value::is_array)
        {
            return Err(bad(format!(
                "its weights are a list by position (an older consor's file), not keyed by \
                 feature; fit them again with `{}`",
                F::FIT_COMMAND
            )));
        }
        let stored: Stored<F::Calibration> =
            serde_json::from_value(value).map_err(|e| bad(e.to_string()))?;
        if stored.embedding != embedding.name() {
            return Err(bad(format!(
                "they were fitted with {} embeddings, and names are embedded here with {}; use \
                 weights fitted with it (`{} --embedding {}`)",
                stored.embedding,
                embedding.name(),
                F::FIT_COMMAND,
                embedding.key()
            )));
        }
        Ok(FittedWeights {
            weights: weights_by_id::<F>(&stored.weights).map_err(bad)?,
            embedding,
            fitted_on: stored.fitted_on,
            command: stored.command,
            calibration: stored.calibration,
        })
    }

    /// The shipped weights for an embedding.
    pub fn shipped(embedding: EmbeddingModel) -> Result<FittedWeights<F>, EvidenceError> {
        let (text, name) = F::shipped_file(embedding);
        FittedWeights::from_json(text, name, embedding)
    }

    /// The file's text: weights keyed by feature id in the feature set's order.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(&self.stored()).unwrap_or_default() + "\n"
    }

    fn stored(&self) -> Stored<F::Calibration> {
        Stored {
            weights: F::ids()
                .into_iter()
                .zip(F::values(&self.weights))
                .map(|(id, w)| (id.to_string(), serde_json::json!(w)))
                .collect(),
            embedding: self.embedding.name().to_string(),
            fitted_on: self.fitted_on.clone(),
            command: self.command.clone(),
            calibration: self.calibration.clone(),
        }
    }
}

impl Weights {
    /// `w · f`.
    pub fn score(&self, f: &Features) -> f64 {
        self.weights.iter().zip(f.iter()).map(|(w, x)| w * x).sum()
    }
}

impl<F: FeatureSet> Serialize for FittedWeights<F> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.stored().serialize(serializer)
    }
}

/// One finite weight for every feature, and none for a feature this build does not
/// compute.
fn weights_by_id<F: FeatureSet>(
    stored: &serde_json::Map<String, serde_json::Value>,
) -> Result<F::Vector, String> {
    let ids = F::ids();
    if let Some(unknown) = stored.keys().find(|k| !ids.contains(&k.as_str())) {
        return Err(format!(
            "they weigh the feature \"{unknown}\", which this build does not compute (it \
             computes {})",
            ids.join(", ")
        ));
    }
    let mut weights = F::Vector::default();
    for (i, (id, w)) in ids.iter().zip(F::values_mut(&mut weights)).enumerate() {
        let stored = stored
            .get(*id)
            .ok_or_else(|| format!("no weight for \"{id}\" ({})", F::describe(i)))?;
        *w = stored
            .as_f64()
            .filter(|w| w.is_finite())
            .ok_or_else(|| format!("the weight of \"{id}\" is not a finite number"))?;
    }
    Ok(weights)
}
