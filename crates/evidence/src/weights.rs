//! Fitted weights with where they came from, as shipped in
//! `data/evidence-weights-mpnet.json` and `data/evidence-weights-minilm.json`: one
//! weight a feature, keyed by [`Feature::id`], the embedding they were fitted with
//! (checked when they are loaded) and the recalibration.

use crate::features::{Feature, Features};
use crate::EvidenceError;
use consor_knowledge::open::EmbeddingModel;
use serde::{Deserialize, Serialize};

/// Fitted weights, with where they came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Weights {
    /// One weight a feature.
    pub weights: Features,
    /// The embedding the features were computed with.
    pub embedding: EmbeddingModel,
    /// The development files they were fitted on.
    pub fitted_on: Vec<String>,
    /// The command that fitted them.
    pub command: String,
    /// How a placement's probability is recalibrated.
    pub calibration: Calibration,
}

/// A placement's probability recalibrated: `σ((slope + slope_per_log_places ·
/// ln(places)) · logit(p) + offset + per_log_places · ln(places) + if_empty · [the
/// receptacle holds nothing])`, with
/// `places` the scene's number of distinct places (a house of 60 receptacles is not as
/// sure as a closet of three; a placement on names alone not as sure as one on
/// examples). Fitted on out-of-fold placements ([`crate::fit::fit_calibration`]).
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
        }
    }
}

impl Calibration {
    /// The recalibrated probability of `p` in a scene of `places` places, for a
    /// receptacle that holds nothing yet when `empty`.
    pub fn apply(&self, p: f64, places: usize, empty: bool) -> f64 {
        let p = p.clamp(1e-9, 1.0 - 1e-9);
        let log_places = (places.max(1) as f64).ln();
        let z = (self.slope + self.slope_per_log_places * log_places) * (p / (1.0 - p)).ln()
            + self.offset
            + self.per_log_places * log_places
            + if empty { self.if_empty } else { 0.0 };
        1.0 / (1.0 + (-z).exp())
    }
}

/// The file's layout.
#[derive(Serialize, Deserialize)]
struct Stored {
    /// [`Feature::id`] → weight.
    weights: serde_json::Map<String, serde_json::Value>,
    /// The embedding's name ([`EmbeddingModel::name`]).
    embedding: String,
    fitted_on: Vec<String>,
    command: String,
    #[serde(default)]
    calibration: Calibration,
}

const SHIPPED_MPNET: &str = include_str!("../../../data/evidence-weights-mpnet.json");
const SHIPPED_MINILM: &str = include_str!("../../../data/evidence-weights-minilm.json");

impl Weights {
    /// Weights just fitted for features computed with `embedding`, not yet recalibrated
    /// and with no record of their data.
    pub fn fitted(weights: Features, embedding: EmbeddingModel) -> Weights {
        Weights {
            weights,
            embedding,
            fitted_on: Vec::new(),
            command: String::new(),
            calibration: Calibration::default(),
        }
    }

    /// Reads weights for features computed with `embedding`, refusing ones for other
    /// features or fitted with another embedding.
    pub fn from_json(
        text: &str,
        source_name: &str,
        embedding: EmbeddingModel,
    ) -> Result<Weights, EvidenceError> {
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
            return Err(bad(
                "its weights are a list by position (an older consor's file), not keyed by \
                 feature; fit them again with `consor fit-evidence`"
                    .into(),
            ));
        }
        let stored: Stored = serde_json::from_value(value).map_err(|e| bad(e.to_string()))?;
        if stored.embedding != embedding.name() {
            return Err(bad(format!(
                "they were fitted with {} embeddings, and names are embedded here with {}; use \
                 weights fitted with it (`consor fit-evidence --embedding {}`)",
                stored.embedding,
                embedding.name(),
                embedding.key()
            )));
        }
        Ok(Weights {
            weights: weights_by_id(&stored.weights).map_err(bad)?,
            embedding,
            fitted_on: stored.fitted_on,
            command: stored.command,
            calibration: stored.calibration,
        })
    }

    /// The file's text: weights keyed by [`Feature::id`] in [`Feature::ALL`] order.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(&self.stored()).unwrap_or_default() + "\n"
    }

    fn stored(&self) -> Stored {
        Stored {
            weights: Feature::ALL
                .iter()
                .map(|f| (f.id().to_string(), serde_json::json!(self.weights[*f])))
                .collect(),
            embedding: self.embedding.name().to_string(),
            fitted_on: self.fitted_on.clone(),
            command: self.command.clone(),
            calibration: self.calibration,
        }
    }

    /// The shipped weights for an embedding.
    pub fn shipped(embedding: EmbeddingModel) -> Result<Weights, EvidenceError> {
        let (text, name) = match embedding {
            EmbeddingModel::MpNet => (SHIPPED_MPNET, "data/evidence-weights-mpnet.json"),
            EmbeddingModel::MiniLm => (SHIPPED_MINILM, "data/evidence-weights-minilm.json"),
        };
        Weights::from_json(text, name, embedding)
    }

    /// `w · f`.
    pub fn score(&self, f: &Features) -> f64 {
        self.weights.iter().zip(f.iter()).map(|(w, x)| w * x).sum()
    }
}

impl Serialize for Weights {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.stored().serialize(serializer)
    }
}

/// One finite weight for every feature, and none for a feature this build does not
/// compute.
fn weights_by_id(stored: &serde_json::Map<String, serde_json::Value>) -> Result<Features, String> {
    if let Some(unknown) = stored.keys().find(|k| Feature::from_id(k).is_none()) {
        return Err(format!(
            "they weigh the feature \"{unknown}\", which this build does not compute (it \
             computes {})",
            Feature::ALL.map(Feature::id).join(", ")
        ));
    }
    let mut weights = Features::default();
    for f in Feature::ALL {
        let w = stored
            .get(f.id())
            .ok_or_else(|| format!("no weight for \"{}\" ({f})", f.id()))?;
        weights[f] = w
            .as_f64()
            .filter(|w| w.is_finite())
            .ok_or_else(|| format!("the weight of \"{}\" is not a finite number", f.id()))?;
    }
    Ok(weights)
}
