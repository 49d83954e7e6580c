//! Household scenarios (human-written scenes with answer keys): the methods that place
//! them, scored as macro and micro accuracy per tag, and the open model's calibration.

use crate::methods::MethodName;
use crate::{ExperimentError, Observer, UsageError};
use consor_baselines::context::context_placement;
use consor_baselines::nearest_placed::nearest_placed;
use consor_baselines::receptacle_affinity::{affinity_placement, ReceptacleAffinity};
use consor_eval::household::{self, Calibration, HouseholdScores, Scenario};
use consor_knowledge::open::Vocabulary;
use consor_model::open::encoding::OpenEncoder;
use serde::Serialize;
use std::io::BufRead;
use std::path::Path;

/// Weight of the nearest placed object beside the receptacle-name affinity (chosen on
/// Housekeep val, own categories left out: 0 → 44.8 %, 0.25 → 43.8, 0.5 → 44.7, 1 → 45.1 % macro).
const PLACED_WEIGHT: f64 = 1.0;
/// Placements more probable than this count as confident (issue 10: accuracy above 0.8).
pub const CONFIDENT: f64 = 0.8;

/// A method's scores on household scenarios.
#[derive(Debug, Serialize)]
pub struct HouseholdEvaluation {
    /// The method's name.
    pub method: &'static str,
    /// Where the scenarios came from.
    pub data: String,
    /// The sentence embedding behind the name similarities (its published name).
    pub embedding: &'static str,
    /// Accuracy overall, per tag and on unseen categories.
    pub scores: HouseholdScores,
    /// Calibration of the placements' probabilities (methods that give them).
    pub calibration: Option<Calibration>,
}

/// The scenarios of a file that holds household scenarios (a `.jsonl` file whose first
/// record has an `answer`), else `None`; only the first record is read to decide, so a
/// benchmark dataset is not read twice.
pub fn read_household(path: &Path) -> Result<Option<Vec<Scenario>>, ExperimentError> {
    if path.extension().and_then(|e| e.to_str()) != Some("jsonl") {
        return Ok(None);
    }
    let unreadable = |source| ExperimentError::Read {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(unreadable)?;
    let mut reader = std::io::BufReader::new(file);
    // The first non-blank line decides; it is read leniently here, and the whole file
    // strictly below (an encoding fault is reported at its position there).
    let mut first = String::new();
    let mut line = Vec::new();
    loop {
        line.clear();
        if reader.read_until(b'\n', &mut line).map_err(unreadable)? == 0 {
            break;
        }
        let text = String::from_utf8_lossy(&line);
        if !text.trim().is_empty() {
            first = text.trim_start_matches('\u{feff}').to_string();
            break;
        }
    }
    if !household::is_household(&first) {
        return Ok(None);
    }
    let bytes = std::fs::read(path).map_err(unreadable)?;
    let text = consor_scene::decode_text(bytes, &path.display().to_string())?;
    Ok(Some(household::read_scenarios(
        &text,
        &path.display().to_string(),
    )?))
}

/// Places every scenario's table objects with `method` (`model`: the open model's
/// checkpoint, the shipped one when `None`) and scores the placements.
pub fn evaluate_household(
    method: MethodName,
    model: Option<&Path>,
    scenarios: &[Scenario],
    source: &str,
    observer: &dyn Observer,
) -> Result<HouseholdEvaluation, ExperimentError> {
    if !matches!(
        method,
        MethodName::Nearest
            | MethodName::Context
            | MethodName::Affinity
            | MethodName::ConsorOpen
            | MethodName::ConsorEvidence
    ) {
        return Err(UsageError::BenchmarkOnly {
            method: method.name(),
            source_name: source.to_string(),
        }
        .into());
    }
    let vocabulary = Vocabulary::new()?;
    let affinity = match method {
        MethodName::Affinity | MethodName::ConsorOpen | MethodName::ConsorEvidence => {
            Some(ReceptacleAffinity::builtin(&vocabulary)?)
        }
        _ => None,
    };
    let open_model = match method {
        MethodName::ConsorOpen => Some(consor_model::shipped::load_open_model(
            model,
            vocabulary.model(),
        )?),
        _ => None,
    };
    let weights = match method {
        MethodName::ConsorEvidence => Some(consor_evidence::Weights::shipped(vocabulary.model())?),
        _ => None,
    };
    let mut placed = Vec::with_capacity(scenarios.len());
    let mut confidences = Vec::new();
    for (done, s) in scenarios.iter().enumerate() {
        let targets = match (&affinity, &open_model, &weights) {
            (Some(affinity), None, Some(weights)) => {
                let placer = consor_evidence::EvidencePlacer {
                    vocabulary: &vocabulary,
                    affinity,
                    weights,
                };
                let features = placer.features(&s.scene, true)?;
                let choices = consor_evidence::choices(placer.weights, &features);
                confidences.push(
                    choices
                        .iter()
                        .map(|c| (c.receptacle, c.probability))
                        .collect::<Vec<_>>(),
                );
                choices.into_iter().map(|c| c.receptacle).collect()
            }
            (Some(affinity), Some(open_model), _) => {
                let encoder = OpenEncoder {
                    vocabulary: &vocabulary,
                    affinity,
                };
                let choices = open_model.place_scene(&encoder, &s.scene)?;
                confidences.push(
                    choices
                        .iter()
                        .map(|c| (c.receptacle, c.probability))
                        .collect::<Vec<_>>(),
                );
                choices.into_iter().map(|c| c.receptacle).collect()
            }
            (Some(affinity), None, None) => {
                affinity_placement(&vocabulary, affinity, &s.scene, PLACED_WEIGHT, true)?
            }
            _ if method == MethodName::Context => {
                context_placement(&vocabulary, &s.scene)?.receptacles
            }
            _ => nearest_placed(&vocabulary, &s.scene)?
                .into_iter()
                .map(|c| c.receptacle)
                .collect(),
        };
        placed.push(targets);
        observer.progress(done + 1, scenarios.len());
    }
    observer.progress_done();
    let scores = household::score(scenarios, &placed)?;
    let calibration = (!confidences.is_empty())
        .then(|| household::calibration(scenarios, &confidences, CONFIDENT))
        .transpose()?;
    Ok(HouseholdEvaluation {
        method: method.name(),
        data: source.to_string(),
        embedding: vocabulary.model().name(),
        scores,
        calibration,
    })
}
