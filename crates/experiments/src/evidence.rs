//! Fitting the evidence placement's weights on the development scenes, and measuring
//! each of its features by cross-validation on every development file.
//!
//! Protocol: the scenes of every file are dealt into [`FOLDS`] folds by their position
//! in the file (scene `i` into fold `i mod 5`); each fold is placed with weights fitted
//! on the other four folds of all the files together, so every figure is on scenes
//! the weights did not see. The shipped weights are then fitted on every scene. A
//! second check fits on two files and places the third ([`leave_one_file_out`]): the
//! transfer to a kind of home the weights never saw.

use crate::{ExperimentError, Observer};
use consor_baselines::receptacle_affinity::ReceptacleAffinity;
use consor_eval::household::{self, Calibration, HouseholdScores, Scenario};
use consor_evidence::fit::{self, Case, Outcome};
use consor_evidence::{Choice, EvidencePlacer, SceneFeatures, Weights, FEATURES, N_FEATURES};
use consor_knowledge::open::Vocabulary;
use serde::Serialize;

/// Folds of the cross-validation.
pub const FOLDS: usize = 5;

/// A development file with its scenes' features.
pub struct DevFile {
    /// Its name in tables (the file name).
    pub name: String,
    /// Its scenarios.
    pub scenarios: Vec<Scenario>,
    /// Their features, in order.
    pub features: Vec<SceneFeatures>,
}

/// Computes the features of every scene of each file (own Housekeep categories' votes
/// left out, as in every evaluation).
pub fn prepare(
    vocabulary: &Vocabulary,
    affinity: &ReceptacleAffinity,
    files: Vec<(String, Vec<Scenario>)>,
    observer: &dyn Observer,
) -> Result<Vec<DevFile>, ExperimentError> {
    // Features do not depend on the weights.
    let placeholder = as_weights(vec![0.0; N_FEATURES]);
    let placer = EvidencePlacer {
        vocabulary,
        affinity,
        weights: &placeholder,
    };
    let total: usize = files.iter().map(|f| f.1.len()).sum();
    let mut done = 0;
    let mut out = Vec::new();
    for (name, scenarios) in files {
        let mut features = Vec::with_capacity(scenarios.len());
        for s in &scenarios {
            features.push(placer.features(&s.scene, true)?);
            done += 1;
            observer.progress(done, total);
        }
        out.push(DevFile {
            name,
            scenarios,
            features,
        });
    }
    observer.progress_done();
    Ok(out)
}

/// The cases (one per table object) of some scenes of a file.
fn cases(file: &DevFile, keep: impl Fn(usize) -> bool) -> Vec<Case> {
    let mut out = Vec::new();
    for (i, (s, f)) in file.scenarios.iter().zip(&file.features).enumerate() {
        if !keep(i) {
            continue;
        }
        for (row, answer) in f.objects.iter().zip(&s.answers) {
            out.push(Case {
                features: row.clone(),
                right: s
                    .scene
                    .receptacles()
                    .iter()
                    .map(|r| answer.contains(&r.name))
                    .collect(),
            });
        }
    }
    out
}

/// Weights from a fit, for placing.
fn as_weights(w: Vec<f64>) -> Weights {
    Weights {
        features: FEATURES.iter().map(|s| s.to_string()).collect(),
        weights: w,
        embedding: String::new(),
        fitted_on: Vec::new(),
        command: String::new(),
        calibration: consor_evidence::Calibration::default(),
    }
}

/// A variant's scores on one file.
#[derive(Debug, Clone, Serialize)]
pub struct FileScores {
    /// The file.
    pub file: String,
    /// Accuracy overall and per tag.
    pub scores: HouseholdScores,
    /// Calibration of the probabilities.
    pub calibration: Calibration,
}

/// Each scene's placements (raw: before recalibration), per file.
type Placed = Vec<Vec<Vec<Choice>>>;

fn score_choices(file: &DevFile, choices: &[Vec<Choice>]) -> Result<FileScores, ExperimentError> {
    let placed: Vec<Vec<usize>> = choices
        .iter()
        .map(|c| c.iter().map(|c| c.receptacle).collect())
        .collect();
    let probabilities: Vec<Vec<(usize, f64)>> = choices
        .iter()
        .map(|c| c.iter().map(|c| (c.receptacle, c.probability)).collect())
        .collect();
    Ok(FileScores {
        file: file.name.clone(),
        scores: household::score(&file.scenarios, &placed)?,
        calibration: household::calibration(
            &file.scenarios,
            &probabilities,
            crate::household::CONFIDENT,
        )?,
    })
}

/// Every scene placed by weights fitted without its fold (raw probabilities).
fn out_of_fold(files: &[DevFile], mask: &[bool; N_FEATURES]) -> Placed {
    let fold_weights: Vec<Weights> = (0..FOLDS)
        .map(|k| {
            let groups: Vec<Vec<Case>> = files
                .iter()
                .map(|f| cases(f, |i| i % FOLDS != k))
                .collect();
            as_weights(fit::fit(&groups, mask).weights)
        })
        .collect();
    files
        .iter()
        .map(|f| {
            f.features
                .iter()
                .enumerate()
                .map(|(i, x)| consor_evidence::raw_choices(&fold_weights[i % FOLDS], x))
                .collect()
        })
        .collect()
}

/// The outcomes of the placements of the scenes `keep` takes, one group per file.
fn outcomes(files: &[DevFile], placed: &Placed, keep: impl Fn(usize) -> bool) -> Vec<Vec<Outcome>> {
    files
        .iter()
        .zip(placed)
        .map(|(f, scenes)| {
            let mut out = Vec::new();
            for (i, ((s, x), choices)) in f.scenarios.iter().zip(&f.features).zip(scenes).enumerate() {
                if !keep(i) {
                    continue;
                }
                let places = consor_evidence::place_count(x);
                for (c, answer) in choices.iter().zip(&s.answers) {
                    let chosen = &s.scene.receptacles()[c.receptacle];
                    out.push(Outcome {
                        probability: c.probability,
                        right: answer.contains(&chosen.name),
                        places,
                        empty: chosen.objects.is_empty(),
                    });
                }
            }
            out
        })
        .collect()
}

/// The recalibration fitted on every out-of-fold placement, and the placements with
/// each fold recalibrated by a fit on the other folds' placements only.
fn recalibrate(files: &[DevFile], raw: &Placed) -> (consor_evidence::Calibration, Placed) {
    let per_fold: Vec<consor_evidence::Calibration> = (0..FOLDS)
        .map(|k| fit::fit_calibration(&outcomes(files, raw, |i| i % FOLDS != k)))
        .collect();
    let placed = files
        .iter()
        .zip(raw)
        .map(|(f, scenes)| {
            scenes
                .iter()
                .enumerate()
                .map(|(i, choices)| {
                    let places = consor_evidence::place_count(&f.features[i]);
                    let scene = &f.scenarios[i].scene;
                    choices
                        .iter()
                        .map(|c| Choice {
                            probability: per_fold[i % FOLDS].apply(
                                c.probability,
                                places,
                                scene.receptacles()[c.receptacle].objects.is_empty(),
                            ),
                            ..c.clone()
                        })
                        .collect()
                })
                .collect()
        })
        .collect();
    (fit::fit_calibration(&outcomes(files, raw, |_| true)), placed)
}

/// Cross-validated scores of the features `mask` keeps, per file (weights and
/// recalibration both fitted without the scene's fold), and the recalibration fitted
/// on every out-of-fold placement (the one to ship).
pub fn cross_validate(
    files: &[DevFile],
    mask: &[bool; N_FEATURES],
) -> Result<(Vec<FileScores>, consor_evidence::Calibration), ExperimentError> {
    let raw = out_of_fold(files, mask);
    let (calibration, placed) = recalibrate(files, &raw);
    let scores = files
        .iter()
        .zip(&placed)
        .map(|(f, p)| score_choices(f, p))
        .collect::<Result<_, _>>()?;
    Ok((scores, calibration))
}

/// Scores of each file placed with weights fitted on the other files only (raw
/// probabilities: no recalibration was fitted without the held file).
pub fn leave_one_file_out(
    files: &[DevFile],
    mask: &[bool; N_FEATURES],
) -> Result<Vec<FileScores>, ExperimentError> {
    (0..files.len())
        .map(|held| {
            let groups: Vec<Vec<Case>> = files
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != held)
                .map(|(_, f)| cases(f, |_| true))
                .collect();
            let w = as_weights(fit::fit(&groups, mask).weights);
            let placed: Vec<Vec<Choice>> = files[held]
                .features
                .iter()
                .map(|x| consor_evidence::raw_choices(&w, x))
                .collect();
            score_choices(&files[held], &placed)
        })
        .collect()
}

/// Weights fitted on every scene of every file.
pub fn fit_all(files: &[DevFile], mask: &[bool; N_FEATURES]) -> fit::Fitted {
    let groups: Vec<Vec<Case>> = files.iter().map(|f| cases(f, |_| true)).collect();
    fit::fit(&groups, mask)
}

/// One line of the ablation: a feature left out, or none.
#[derive(Debug, Clone, Serialize)]
pub struct Variant {
    /// "all features" or "without <feature>".
    pub name: String,
    /// Cross-validated scores per file.
    pub files: Vec<FileScores>,
}

/// Every feature left out in turn, beside all of them and beside the examples alone
/// (the most similar example: nearest-example as a fitted logit).
pub fn ablation(
    files: &[DevFile],
    observer: &dyn Observer,
) -> Result<Vec<Variant>, ExperimentError> {
    let mut variants = Vec::new();
    let mut masks: Vec<(String, [bool; N_FEATURES])> =
        vec![("all features".into(), [true; N_FEATURES])];
    let mut nearest = [false; N_FEATURES];
    nearest[consor_evidence::TOP_TWO] = true;
    nearest[consor_evidence::NAME_EMPTY] = true;
    masks.push((
        "two most similar examples only (names for empty receptacles)".into(),
        nearest,
    ));
    for (i, f) in FEATURES.iter().enumerate() {
        let mut m = [true; N_FEATURES];
        m[i] = false;
        masks.push((format!("without {f}"), m));
    }
    let total = masks.len();
    for (k, (name, mask)) in masks.into_iter().enumerate() {
        variants.push(Variant {
            name,
            files: cross_validate(files, &mask)?.0,
        });
        observer.progress(k + 1, total);
    }
    observer.progress_done();
    Ok(variants)
}
