//! Household scenarios (human-written scenes with answer keys): the methods that place
//! them, scored as macro and micro accuracy per tag, and the open model's calibration.

use crate::methods::MethodName;
use crate::{ExperimentError, Observer, UsageError};
use consor_eval::household::{self, CalibrationScore, HouseholdScores, Scenario};
use consor_knowledge::open::Vocabulary;
use consor_scene::placing::Score;
use serde::Serialize;
use std::io::BufRead;
use std::path::Path;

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
    pub calibration: Option<CalibrationScore>,
    /// Each scenario's chosen receptacles, in table order.
    #[serde(skip)]
    pub placed: Vec<Vec<usize>>,
}

/// A method's scores on household scenarios as given and with plain empty places added
/// to every scene ([`crate::distractors`]).
#[derive(Debug, Serialize)]
pub struct DistractorEvaluation {
    /// On the scenarios as given.
    pub given: HouseholdEvaluation,
    /// With the places added.
    pub with_places: HouseholdEvaluation,
    /// Places added to each scene.
    pub places: usize,
    /// The names they were given, in turn.
    pub names: Vec<&'static str>,
    /// Table objects that went to an added place, of all, overall.
    pub sent_to_added: SentToAdded,
    /// The same per tag.
    pub sent_to_added_per_tag: std::collections::BTreeMap<String, SentToAdded>,
}

/// Table objects that went to an added place.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct SentToAdded {
    /// Objects placed in an added place.
    pub sent: usize,
    /// All objects placed.
    pub objects: usize,
}

/// [`evaluate_household`] on the scenarios as given and with `places` plain empty
/// places added to each scene (named from [`crate::distractors::EVALUATION_NAMES`]).
pub fn evaluate_with_distractors(
    method: MethodName,
    model: Option<&Path>,
    scenarios: &[Scenario],
    places: usize,
    source: &str,
    observer: &dyn Observer,
) -> Result<DistractorEvaluation, ExperimentError> {
    use crate::distractors::{added, sent_to_added, EVALUATION_NAMES};
    let given = evaluate_household(method, model, scenarios, source, observer)?;
    let copies = added(scenarios, places, &EVALUATION_NAMES)?;
    let with_places = evaluate_household(method, model, &copies, source, observer)?;
    let originals: Vec<usize> = scenarios
        .iter()
        .map(|s| s.scene.receptacles().len())
        .collect();
    let count = |keep: &dyn Fn(&Scenario) -> bool| {
        let (o, p): (Vec<usize>, Vec<Vec<usize>>) = scenarios
            .iter()
            .zip(&originals)
            .zip(&with_places.placed)
            .filter(|((s, _), _)| keep(s))
            .map(|((_, n), p)| (*n, p.clone()))
            .unzip();
        let (sent, objects) = sent_to_added(&o, &p);
        SentToAdded { sent, objects }
    };
    let tags: std::collections::BTreeSet<&String> =
        scenarios.iter().flat_map(|s| &s.tags).collect();
    Ok(DistractorEvaluation {
        sent_to_added: count(&|_| true),
        sent_to_added_per_tag: tags
            .into_iter()
            .map(|t| (t.clone(), count(&|s: &Scenario| s.tags.contains(t))))
            .collect(),
        given,
        with_places,
        places,
        names: EVALUATION_NAMES.to_vec(),
    })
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
    let choice = method
        .scene_method(model)
        .ok_or_else(|| UsageError::BenchmarkOnly {
            method: method.name(),
            source_name: source.to_string(),
        })?;
    let vocabulary = std::sync::Arc::new(Vocabulary::new()?);
    let (placer, _) = consor_service::methods::load(
        &choice,
        &vocabulary,
        consor_service::methods::Options {
            leave_own_category_out: true,
            ..Default::default()
        },
    )?;
    let probabilities = placer.score() == Score::Probability;
    let mut placed = Vec::with_capacity(scenarios.len());
    let mut confidences = Vec::new();
    for (done, s) in scenarios.iter().enumerate() {
        let choices = placer.place(&s.scene)?;
        if probabilities {
            confidences.push(
                choices
                    .iter()
                    .map(|c| (c.receptacle, c.score))
                    .collect::<Vec<_>>(),
            );
        }
        placed.push(choices.into_iter().map(|c| c.receptacle).collect());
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
        placed,
    })
}
