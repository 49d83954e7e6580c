//! Human-written household scenarios and their scores.
//!
//! One JSON object a line: `{"id", "room", "rule", "tags", "scene", "answer"}` where
//! `scene` is a scene with named receptacles and `answer` maps each table object to
//! its receptacle, or to the list of every acceptable receptacle (Housekeep). A
//! method sees only [`Scenario::scene`]; the `rule` is never read (people's words
//! for people reading results), and the answer is kept apart from the scene.
//!
//! A scene's accuracy is the share of its table objects put into an answer
//! receptacle; the macro mean averages scenes, the micro mean objects.

use crate::EvalError;
use consor_knowledge::user_text;
use consor_scene::{NamedScene, SceneError};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One scenario: the scene a method sees, and what a person says is right.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Its id, e.g. `kitchen-01`.
    pub id: String,
    /// Tags of the organizing rule (category, attribute, function, …).
    pub tags: Vec<String>,
    /// The partially arranged scene: the method's only input.
    pub scene: NamedScene,
    /// Per table object (in table order), the receptacles that count as right.
    pub answers: Vec<Vec<String>>,
    /// Table objects whose category no training data named (Housekeep-style data).
    pub unseen_categories: Vec<String>,
    /// The person's rule in words, when the record has one: for scoring and reading
    /// only (every method is given [`Scenario::scene`] alone).
    pub rule: Option<String>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawAnswer {
    One(String),
    Many(Vec<String>),
}

#[derive(Deserialize)]
struct RawScenario {
    id: String,
    #[serde(default)]
    tags: Vec<String>,
    scene: NamedScene,
    answer: BTreeMap<String, RawAnswer>,
    #[serde(default)]
    unseen_categories: Vec<String>,
    #[serde(default)]
    rule: Option<String>,
}

/// True when a JSON Lines text is in this format (its first record has `answer`).
pub fn is_household(text: &str) -> bool {
    text.lines()
        .find(|l| !l.trim().is_empty())
        .and_then(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .is_some_and(|v| v.get("answer").is_some())
}

/// Reads the scenarios of a JSON Lines text; errors name `source:line:column`.
pub fn read_scenarios(text: &str, source: &str) -> Result<Vec<Scenario>, SceneError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let at = |e: &serde_json::Error| SceneError::Json {
            source_name: source.to_string(),
            line: i + 1,
            column: e.column().max(1),
            message: consor_scene::json_message(e),
        };
        let raw: RawScenario = serde_json::from_str(line).map_err(|e| at(&e))?;
        let mut answers = Vec::with_capacity(raw.scene.table().len());
        for object in raw.scene.table() {
            let answer = raw.answer.get(object).ok_or_else(|| SceneError::Json {
                source_name: source.to_string(),
                line: i + 1,
                column: 1,
                message: format!(
                    "scenario {}: no answer for table object {}",
                    user_text(&raw.id, '"'),
                    user_text(object, '"')
                ),
            })?;
            answers.push(match answer {
                RawAnswer::One(r) => vec![r.clone()],
                RawAnswer::Many(rs) => rs.clone(),
            });
        }
        out.push(Scenario {
            id: raw.id,
            tags: raw.tags,
            scene: raw.scene,
            answers,
            unseen_categories: raw.unseen_categories,
            rule: raw.rule,
        });
    }
    Ok(out)
}

/// Macro and micro accuracy of a group of scenes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Accuracy {
    /// Scenes in the group.
    pub scenes: usize,
    /// Table objects in the group.
    pub objects: usize,
    /// Mean over scenes of the share of their table objects placed right.
    pub macro_accuracy: f64,
    /// Share of all table objects placed right.
    pub micro_accuracy: f64,
}

/// Scores of a method on a scenario file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HouseholdScores {
    /// Every scene.
    pub overall: Accuracy,
    /// Per tag (a scene counts under each of its tags).
    pub per_tag: BTreeMap<String, Accuracy>,
    /// Objects of categories no training data named, when the file marks any.
    pub unseen_categories: Option<Accuracy>,
}

/// Checks that there is one list of placements per scenario and one placement per
/// table object.
fn check_counts<T>(scenarios: &[Scenario], placed: &[Vec<T>]) -> Result<(), EvalError> {
    if scenarios.len() != placed.len() {
        return Err(EvalError::ScenarioCount {
            scenarios: scenarios.len(),
            predictions: placed.len(),
        });
    }
    for (s, p) in scenarios.iter().zip(placed) {
        if p.len() != s.answers.len() {
            return Err(EvalError::PlacementCount {
                scenario: s.id.clone(),
                table_objects: s.answers.len(),
                placements: p.len(),
            });
        }
    }
    Ok(())
}

/// Scores predictions: `placed[s][i]` is the receptacle (an index into the scene's
/// receptacles) chosen for the i-th table object of scenario `s`.
pub fn score(scenarios: &[Scenario], placed: &[Vec<usize>]) -> Result<HouseholdScores, EvalError> {
    check_counts(scenarios, placed)?;
    let mut per_scene: Vec<(usize, usize)> = Vec::new();
    let mut unseen_per_scene: Vec<(usize, usize)> = Vec::new();
    for (s, p) in scenarios.iter().zip(placed) {
        let mut right = 0;
        let mut unseen = (0usize, 0usize);
        for ((object, &r), answer) in s.scene.table().iter().zip(p).zip(&s.answers) {
            let name = s
                .scene
                .receptacles()
                .get(r)
                .map(|x| x.name.as_str())
                .ok_or_else(|| EvalError::NoReceptacle {
                    scenario: s.id.clone(),
                    index: r,
                })?;
            let ok = answer.iter().any(|a| a == name);
            right += usize::from(ok);
            if s.unseen_categories.contains(object) {
                unseen.0 += usize::from(ok);
                unseen.1 += 1;
            }
        }
        per_scene.push((right, s.answers.len()));
        if unseen.1 > 0 {
            unseen_per_scene.push(unseen);
        }
    }
    let accuracy = |counts: &[(usize, usize)]| -> Accuracy {
        let objects: usize = counts.iter().map(|c| c.1).sum();
        let right: usize = counts.iter().map(|c| c.0).sum();
        let shares: Vec<f64> = counts
            .iter()
            .filter(|c| c.1 > 0)
            .map(|c| c.0 as f64 / c.1 as f64)
            .collect();
        Accuracy {
            scenes: counts.len(),
            objects,
            macro_accuracy: mean(&shares),
            micro_accuracy: if objects == 0 {
                0.0
            } else {
                right as f64 / objects as f64
            },
        }
    };
    let group = |idx: &[usize]| -> Accuracy {
        accuracy(&idx.iter().map(|&i| per_scene[i]).collect::<Vec<_>>())
    };
    let all: Vec<usize> = (0..scenarios.len()).collect();
    let mut tags: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for (i, s) in scenarios.iter().enumerate() {
        for t in &s.tags {
            tags.entry(t.clone()).or_default().push(i);
        }
    }
    Ok(HouseholdScores {
        overall: group(&all),
        per_tag: tags
            .iter()
            .map(|(t, idx)| (t.clone(), group(idx)))
            .collect(),
        unseen_categories: (!unseen_per_scene.is_empty()).then(|| accuracy(&unseen_per_scene)),
    })
}

fn mean(xs: &[f64]) -> f64 {
    if xs.is_empty() {
        0.0
    } else {
        xs.iter().sum::<f64>() / xs.len() as f64
    }
}

/// How well placement probabilities are calibrated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationScore {
    /// Table objects scored.
    pub objects: usize,
    /// Expected calibration error over ten equal-width confidence bins.
    pub expected_calibration_error: f64,
    /// The confidence a placement must exceed to be kept.
    pub threshold: f64,
    /// Placements above the threshold.
    pub kept: usize,
    /// Their accuracy (0 when none is kept).
    pub kept_accuracy: f64,
}

/// Expected calibration error of (confidence, correct) pairs over `bins` equal-width
/// confidence bins: Σ_bins (n_bin / n) · |accuracy − mean confidence|.
pub fn expected_calibration_error(pairs: &[(f64, bool)], bins: usize) -> f64 {
    let bins = bins.max(1);
    let mut count = vec![0usize; bins];
    let mut confidence = vec![0.0; bins];
    let mut right = vec![0usize; bins];
    for &(c, ok) in pairs {
        let b = ((c.clamp(0.0, 1.0) * bins as f64) as usize).min(bins - 1);
        count[b] += 1;
        confidence[b] += c;
        right[b] += usize::from(ok);
    }
    let n = pairs.len().max(1) as f64;
    (0..bins)
        .filter(|&b| count[b] > 0)
        .map(|b| {
            let m = count[b] as f64;
            (m / n) * (right[b] as f64 / m - confidence[b] / m).abs()
        })
        .sum()
}

/// CalibrationScore of placements given as (receptacle index, probability) per table object.
pub fn calibration(
    scenarios: &[Scenario],
    placed: &[Vec<(usize, f64)>],
    threshold: f64,
) -> Result<CalibrationScore, EvalError> {
    check_counts(scenarios, placed)?;
    let mut pairs = Vec::new();
    for (s, p) in scenarios.iter().zip(placed) {
        for ((r, prob), answers) in p.iter().zip(&s.answers) {
            let name = s.scene.receptacles().get(*r).map(|x| x.name.as_str());
            pairs.push((*prob, name.is_some_and(|n| answers.iter().any(|a| a == n))));
        }
    }
    let kept: Vec<bool> = pairs
        .iter()
        .filter(|(p, _)| *p > threshold)
        .map(|(_, ok)| *ok)
        .collect();
    Ok(CalibrationScore {
        objects: pairs.len(),
        expected_calibration_error: expected_calibration_error(&pairs, 10),
        threshold,
        kept: kept.len(),
        kept_accuracy: if kept.is_empty() {
            0.0
        } else {
            kept.iter().filter(|k| **k).count() as f64 / kept.len() as f64
        },
    })
}
