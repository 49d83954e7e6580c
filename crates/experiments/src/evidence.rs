//! Fitting the evidence placement's weights on the development scenes, and measuring
//! each of its features by cross-validation on every development file.
//!
//! Protocol: the scenes of every file are dealt into [`FOLDS`] folds by their position
//! in the file (scene `i` into fold `i mod 5`); each fold is placed with weights fitted
//! on the other four folds of all the files together, so every figure is on scenes
//! the weights did not see. Household files also give copies of their scenes with one
//! receptacle emptied (in the fold of the scene they were made from), since no
//! development home has an empty receptacle and real ones do. Every group (file or
//! copies) weighs the same in the fit. The recalibration is fitted on out-of-fold
//! placements, again fold by fold. The shipped weights are then fitted on every scene.
//! A second check fits on the other files and places one ([`leave_one_file_out`]): the
//! transfer to a kind of home the weights never saw.

use crate::distractors;
use crate::{ExperimentError, Observer};
use consor_eval::household::{self, CalibrationScore, HouseholdScores, Scenario};
use consor_evidence::fit::{self, Case, Group, Outcome};
use consor_evidence::{
    Choice, EvidencePlacer, Feature, FeatureMask, Features, SceneFeatures, Weights,
};
use consor_knowledge::open::{EmbeddingModel, Vocabulary};
use consor_knowledge::receptacle_affinity::ReceptacleAffinity;
use serde::Serialize;

/// Folds of the cross-validation.
pub const FOLDS: usize = 5;

/// The share of the fit given to copies with a receptacle emptied, beside 1 for each
/// file: none, they are measured only. Fitted with a share (cross-validated macro on
/// household-dev / household-written / Housekeep val), they lowered Housekeep by
/// more than a point: share 0 → 91.7 / 85.6 / 53.9 %, 0.2 → 91.8 / 86.7 / 47.9 %,
/// half of their file's → 91.8 / 86.2 / 50.2 %.
const EMPTIED_SHARE: f64 = 0.0;

/// The share of its file's one share that a household file's copies with plain places
/// added ([`distractors::FIT_NAMES`]) take in the fit; the file itself keeps the rest.
/// Chosen on the five development files by `consor fit-evidence` (out of fold; the
/// runs had one more empty-receptacle feature, since removed for adding nothing): share
/// 0 → household-dev / household-written / storing-groceries lose 7.8 / 8.2 / 10.6
/// points with two evaluation-named places added, household-properties 84.0 %, Housekeep
/// val 13.8 % left out of the fit; 0.2 → 0.0 / 0.8 / 0.9 points, 82.1 %, 41.3 %; 0.5 →
/// 0.0 / 0.4 / 0.0 points, 81.7 %, 41.3 %. No share kept household-properties' 84 %:
/// its 16 named empty receptacles lose to what the plain places teach (the purpose
/// copies, [`PURPOSE_SHARE`], now teach those). With the purpose copies in, 0.3 gave
/// the same figures within 0.2 points (Housekeep val left out 41.0 against 41.2 %).
const DISTRACTOR_SHARE: f64 = 0.5;

/// The share of its file's one share that a household file's copies with a purpose
/// receptacle added ([`crate::purposes`]) take in the fit; the file itself keeps what
/// the plain places' copies leave. Chosen on the five development files by `consor
/// fit-evidence` (mean left-out macro; household-properties is the only file with
/// purpose receptacles of its own): share 0 → household-properties 79.6 % left out,
/// mean 77.4 %; 0.05 → 83.8 %, 78.3 %; 0.1 → 84.3 %, 78.4 %; 0.2 → 84.3 %, 78.3 %
/// (Housekeep val 41.0 %); 0.35 → 84.3 %, 78.3 % (40.8 %).
const PURPOSE_SHARE: f64 = 0.1;

/// Plain places added to each scene of a distractor copy.
pub const DISTRACTORS: usize = 2;

/// What a [`DevFile`] is: a given file, or copies made from one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Copies {
    /// The file itself.
    None,
    /// One receptacle emptied (measured only).
    Emptied,
    /// [`DISTRACTORS`] plain places added, named from [`distractors::FIT_NAMES`] (fitted on).
    FitPlaces,
    /// [`DISTRACTORS`] plain places added, named from [`distractors::EVALUATION_NAMES`]
    /// (measured only: what `consor eval --distractors 2` measures, out of fold).
    EvaluationPlaces,
    /// A purpose receptacle added with table objects of its condition
    /// ([`crate::purposes`]; fitted on).
    Purposes,
}

impl Copies {
    /// The share of its file's one share that copies of this kind take (the file
    /// itself keeps what its copies leave: [`grouped`]).
    fn share(self) -> f64 {
        match self {
            Copies::None => 1.0,
            Copies::Emptied | Copies::EvaluationPlaces => EMPTIED_SHARE,
            Copies::FitPlaces => DISTRACTOR_SHARE,
            Copies::Purposes => PURPOSE_SHARE,
        }
    }
}

/// A development file with its scenes' features.
pub struct DevFile {
    /// Its name in tables (the file name).
    pub name: String,
    /// Its scenarios.
    pub scenarios: Vec<Scenario>,
    /// Their features, in order.
    pub features: Vec<SceneFeatures>,
    /// For each scenario, the position of the scene it was made from in its file (its
    /// own position unless emptied from another): what decides its fold.
    pub origins: Vec<usize>,
    /// Which of the given files it is or was made from.
    pub source: usize,
    /// Whether it is that file or copies made from it, and which.
    pub copies: Copies,
    /// The embedding its features were computed with.
    pub embedding: EmbeddingModel,
}

/// Copies of household scenes with one receptacle emptied, one per receptacle that
/// holds something (`None` when the file has an empty receptacle already or accepts
/// several receptacles per object, as Housekeep does): none of the development
/// homes has an empty shelf, real ones do. The table and the answers stay the same,
/// so the emptied receptacle's objects must go in by its name or by elimination.
fn emptied(scenarios: &[Scenario]) -> Option<(Vec<Scenario>, Vec<usize>)> {
    if !distractors::applies(scenarios) {
        return None;
    }
    let mut out = Vec::new();
    let mut origins = Vec::new();
    for (i, s) in scenarios.iter().enumerate() {
        for r in 0..s.scene.receptacles().len() {
            let mut receptacles = s.scene.receptacles().to_vec();
            receptacles[r].objects.clear();
            let Ok(scene) = consor_scene::NamedScene::new(receptacles, s.scene.table().to_vec())
            else {
                continue;
            };
            out.push(Scenario {
                id: format!("{} ({} emptied)", s.id, s.scene.receptacles()[r].name),
                scene,
                ..s.clone()
            });
            origins.push(i);
        }
    }
    Some((out, origins))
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
    let placeholder = Weights::fitted(Features::default(), vocabulary.model());
    let placer = EvidencePlacer::new(vocabulary, affinity, &placeholder).leaving_own_category_out();
    let mut sets = Vec::new();
    for (source, (name, scenarios)) in files.into_iter().enumerate() {
        let copies = emptied(&scenarios);
        let household = distractors::applies(&scenarios);
        let purposed = if household {
            Some(crate::purposes::added(vocabulary, &scenarios)?)
        } else {
            None
        };
        let origins: Vec<usize> = (0..scenarios.len()).collect();
        let mut plain = Vec::new();
        if household {
            for (kind, names, said) in [
                (Copies::FitPlaces, &distractors::FIT_NAMES[..], "fit names"),
                (
                    Copies::EvaluationPlaces,
                    &distractors::EVALUATION_NAMES[..],
                    "evaluation names",
                ),
            ] {
                plain.push((
                    format!("{name}, +{DISTRACTORS} plain places ({said})"),
                    distractors::added(&scenarios, DISTRACTORS, names)?,
                    kind,
                ));
            }
        }
        sets.push((
            name.clone(),
            scenarios,
            origins.clone(),
            source,
            Copies::None,
        ));
        if let Some((copies, origins)) = copies {
            sets.push((
                format!("{name}, a receptacle emptied"),
                copies,
                origins,
                source,
                Copies::Emptied,
            ));
        }
        for (label, scenes, kind) in plain {
            sets.push((label, scenes, origins.clone(), source, kind));
        }
        if let Some((copies, origins)) = purposed {
            sets.push((
                format!("{name}, a purpose place added"),
                copies,
                origins,
                source,
                Copies::Purposes,
            ));
        }
    }
    let total: usize = sets.iter().map(|f| f.1.len()).sum();
    let mut done = 0;
    let mut out = Vec::new();
    for (name, scenarios, origins, source, copies) in sets {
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
            origins,
            source,
            copies,
            embedding: vocabulary.model(),
        });
    }
    observer.progress_done();
    Ok(out)
}

/// The cases (one per table object) of some scenes of a file.
fn cases(file: &DevFile, keep: impl Fn(usize) -> bool) -> Vec<Case> {
    let mut out = Vec::new();
    for (i, (s, f)) in file.scenarios.iter().zip(&file.features).enumerate() {
        if !keep(file.origins[i]) {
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

/// The weights to ship from a fit on every scene of `files` and the out-of-fold
/// recalibration, rounded to four decimals so that the file reads well, with the
/// files and the `command` that fitted them.
pub fn to_ship(
    files: &[DevFile],
    fitted: &fit::Fitted,
    calibration: &consor_evidence::Calibration,
    command: String,
) -> Weights {
    let round = |x: f64| (x * 1e4).round() / 1e4;
    let mut weights = as_weights(files, fitted.clone());
    weights.weights.0.iter_mut().for_each(|w| *w = round(*w));
    weights.fitted_on = files.iter().map(|f| f.name.clone()).collect();
    weights.command = command;
    weights.calibration = consor_evidence::Calibration {
        slope: round(calibration.slope),
        offset: round(calibration.offset),
        per_log_places: round(calibration.per_log_places),
        if_empty: round(calibration.if_empty),
        slope_per_log_places: round(calibration.slope_per_log_places),
        most_places: calibration.most_places,
    };
    weights
}

/// Weights from a fit on `files`, for placing.
fn as_weights(files: &[DevFile], fitted: fit::Fitted) -> Weights {
    let embedding = files
        .first()
        .map_or(EmbeddingModel::MiniLm, |f| f.embedding);
    Weights::fitted(fitted.weights, embedding)
}

/// A variant's scores on one file.
#[derive(Debug, Clone, Serialize)]
pub struct FileScores {
    /// The file.
    pub file: String,
    /// Accuracy overall and per tag.
    pub scores: HouseholdScores,
    /// Calibration of the probabilities.
    pub calibration: CalibrationScore,
    /// The placements above each of [`CONFIDENCE_BINS`] and how many of them are right.
    pub confident: Vec<CalibrationScore>,
}

/// The confidences above which placements are counted and scored (issue 37: at least
/// 97 % right above 0.9, 99 % above 0.97).
pub const CONFIDENCE_BINS: [f64; 2] = [0.9, 0.97];

/// Each scene's placements (raw: before recalibration), per file.
type Placed = Vec<Vec<Vec<Choice>>>;

fn score_choices(file: &DevFile, choices: &[Vec<Choice>]) -> Result<FileScores, ExperimentError> {
    let (scores, calibration) = scored(&file.scenarios, choices)?;
    let probabilities: Vec<Vec<(usize, f64)>> = choices
        .iter()
        .map(|c| c.iter().map(|c| (c.receptacle, c.score)).collect())
        .collect();
    let confident = CONFIDENCE_BINS
        .iter()
        .map(|&t| household::calibration(&file.scenarios, &probabilities, t))
        .collect::<Result<_, _>>()?;
    Ok(FileScores {
        file: file.name.clone(),
        scores,
        calibration,
        confident,
    })
}

/// The accuracy and calibration of each scenario's choices.
pub(crate) fn scored(
    scenarios: &[Scenario],
    choices: &[Vec<Choice>],
) -> Result<(HouseholdScores, CalibrationScore), ExperimentError> {
    let placed: Vec<Vec<usize>> = choices
        .iter()
        .map(|c| c.iter().map(|c| c.receptacle).collect())
        .collect();
    let probabilities: Vec<Vec<(usize, f64)>> = choices
        .iter()
        .map(|c| c.iter().map(|c| (c.receptacle, c.score)).collect())
        .collect();
    Ok((
        household::score(scenarios, &placed)?,
        household::calibration(scenarios, &probabilities, crate::household::CONFIDENT)?,
    ))
}

/// Every scene placed by weights fitted without its fold, and without the file `without`
/// and its copies when given (raw probabilities).
fn out_of_fold(files: &[DevFile], mask: &FeatureMask, without: Option<usize>) -> Placed {
    let fold_weights: Vec<Weights> = (0..FOLDS)
        .map(|k| {
            let groups = grouped(files, |f| {
                if Some(f.source) == without {
                    Vec::new()
                } else {
                    cases(f, |i| i % FOLDS != k)
                }
            });
            as_weights(files, fit::fit(&groups, mask))
        })
        .collect();
    files
        .iter()
        .map(|f| {
            f.features
                .iter()
                .enumerate()
                .map(|(i, x)| consor_evidence::raw_choices(&fold_weights[f.origins[i] % FOLDS], x))
                .collect()
        })
        .collect()
}

/// The outcomes of the placements of the scenes `keep` takes, one group per file.
fn outcomes(
    files: &[DevFile],
    placed: &Placed,
    keep: impl Fn(usize) -> bool,
) -> Vec<Group<Outcome>> {
    let items: Vec<Vec<Outcome>> = files
        .iter()
        .zip(placed)
        .map(|(f, scenes)| {
            let mut out = Vec::new();
            for (i, ((s, x), choices)) in
                f.scenarios.iter().zip(&f.features).zip(scenes).enumerate()
            {
                if !keep(f.origins[i]) {
                    continue;
                }
                let places = consor_evidence::place_count(x);
                for (c, answer) in choices.iter().zip(&s.answers) {
                    let chosen = &s.scene.receptacles()[c.receptacle];
                    out.push(Outcome {
                        probability: c.score,
                        right: answer.contains(&chosen.name),
                        places,
                        empty: chosen.objects.is_empty(),
                    });
                }
            }
            out
        })
        .collect();
    let mut groups = grouped(files, |_| Vec::new());
    for (g, items) in groups.iter_mut().zip(items) {
        g.items = items;
    }
    groups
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
        .map(|(f, scenes)| recalibrated(f, scenes, |i| &per_fold[f.origins[i] % FOLDS]))
        .collect();
    (
        fit::fit_calibration(&outcomes(files, raw, |_| true)),
        placed,
    )
}

/// One file's placements, scene `i`'s recalibrated by `calibration(i)`
/// ([`consor_evidence::recalibrated`], as placement does).
fn recalibrated<'c>(
    f: &DevFile,
    scenes: &[Vec<Choice>],
    calibration: impl Fn(usize) -> &'c consor_evidence::Calibration,
) -> Vec<Vec<Choice>> {
    scenes
        .iter()
        .zip(&f.features)
        .enumerate()
        .map(|(i, (choices, x))| {
            choices
                .iter()
                .map(|c| consor_evidence::recalibrated(calibration(i), x, c.clone()))
                .collect()
        })
        .collect()
}

/// The recalibration the shipped fit would have without the file `source` and the
/// copies made from it: fitted on the other files' out-of-fold placements, whose fold
/// weights are fitted without it too.
fn calibration_without(
    files: &[DevFile],
    mask: &FeatureMask,
    source: usize,
) -> consor_evidence::Calibration {
    let raw = out_of_fold(files, mask, Some(source));
    let mut groups = outcomes(files, &raw, |_| true);
    for (g, f) in groups.iter_mut().zip(files) {
        if f.source == source {
            g.items.clear();
        }
    }
    fit::fit_calibration(&groups)
}

/// Cross-validated scores of the features `mask` keeps, per file (weights and
/// recalibration both fitted without the scene's fold), and the recalibration fitted
/// on every out-of-fold placement (the one to ship).
pub fn cross_validate(
    files: &[DevFile],
    mask: &FeatureMask,
) -> Result<(Vec<FileScores>, consor_evidence::Calibration), ExperimentError> {
    let raw = out_of_fold(files, mask, None);
    let (calibration, placed) = recalibrate(files, &raw);
    let scores = files
        .iter()
        .zip(&placed)
        .map(|(f, p)| score_choices(f, p))
        .collect::<Result<_, _>>()?;
    Ok((scores, calibration))
}

/// Scores of each file placed with weights fitted on the other files only (and not on
/// scenes made from it), its probabilities recalibrated by a recalibration fitted
/// without it too ([`calibration_without`]): the whole fit as shipped, without the file.
pub fn leave_one_file_out(
    files: &[DevFile],
    mask: &FeatureMask,
) -> Result<Vec<FileScores>, ExperimentError> {
    // Per source file (a file and the copies made from it): the weights and the
    // recalibration fitted without it, once for all its copies.
    let sources = files.iter().map(|f| f.source).max().map_or(0, |s| s + 1);
    let without: Vec<(Weights, consor_evidence::Calibration)> = (0..sources)
        .map(|source| {
            let groups = grouped(files, |f| {
                if f.source == source {
                    Vec::new()
                } else {
                    cases(f, |_| true)
                }
            });
            (
                as_weights(files, fit::fit(&groups, mask)),
                calibration_without(files, mask, source),
            )
        })
        .collect();
    files
        .iter()
        .map(|held| {
            let (w, calibration) = &without[held.source];
            let raw: Vec<Vec<Choice>> = held
                .features
                .iter()
                .map(|x| consor_evidence::raw_choices(w, x))
                .collect();
            score_choices(held, &recalibrated(held, &raw, |_| calibration))
        })
        .collect()
}

/// Weights fitted on every scene of every file.
pub fn fit_all(files: &[DevFile], mask: &FeatureMask) -> fit::Fitted {
    fit::fit(&grouped(files, |f| cases(f, |_| true)), mask)
}

/// One group per file, each given file and the copies made from it sharing one share.
fn grouped<T>(files: &[DevFile], items: impl Fn(&DevFile) -> Vec<T>) -> Vec<Group<T>> {
    files
        .iter()
        .map(|f| {
            // A given file keeps what the copies made from it leave.
            let share = match f.copies {
                Copies::None => {
                    let copies: f64 = files
                        .iter()
                        .filter(|g| g.source == f.source && g.copies != Copies::None)
                        .map(|g| g.copies.share())
                        .sum();
                    1.0 - copies
                }
                copies => copies.share(),
            };
            Group {
                share,
                items: items(f),
            }
        })
        .collect()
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
    let mut masks: Vec<(String, FeatureMask)> = vec![("all features".into(), FeatureMask::ALL)];
    masks.push((
        "two most similar examples only (names for empty receptacles)".into(),
        FeatureMask::only(&[Feature::TopTwo, Feature::NameEmpty]),
    ));
    let hypotheses = FeatureMask::ALL.without(&Feature::HYPOTHESES);
    masks.push((
        "without the three rule-hypothesis features".into(),
        hypotheses,
    ));
    masks.push((
        "without the rule hypotheses and the places terms (examples and prior only)".into(),
        hypotheses.without(&Feature::BY_PLACES),
    ));
    for f in Feature::ALL {
        masks.push((format!("without {f}"), FeatureMask::ALL.without(&[f])));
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
