//! What a home's memory is worth, measured on simulated days of the development
//! scenes (`consor eval-memory`), and the memory weights' fit.
//!
//! Every day is lived through a real [`HomeStore`] (in memory), so the store's rules
//! (today's view wins, corrections stay, placements move things) are what is
//! measured. Per scene:
//!
//! Memories are 1, 2, 7 or 30 days old, in turn by scene ("yesterday" below is that
//! earlier day).
//!
//! - **emptied**: yesterday's view is the whole scene; today one receptacle that held something is empty (up to
//!   [`EMPTIED_PER_SCENE`] copies a scene, one per receptacle);
//! - **corrections**: the first half of the table is placed (no memory yet), its
//!   mistakes corrected by a person, and a day later the second half is placed; beside
//!   it the same with no corrections (consor's own placements remembered) and with no
//!   memory. **Back on the table**: the first half is on the table again the day after;
//! - **moved**: yesterday one object was seen in another receptacle; today's view
//!   shows it where it belongs, and the table is placed. A day later that object is on
//!   the table: today's view wins when it goes where today's view showed it.
//!
//! The evidence weights are the shipped ones and stay fixed; only the memory weights
//! are fitted ([`consor_evidence::fit::fit_memory`]), with the recalibration of a
//! placement into the object's own remembered receptacle, out of fold as in
//! [`crate::evidence`] (scene `i` in fold `i mod 5`, all files together), one group a
//! (file, setting).

use crate::evidence::FOLDS;
use crate::{ExperimentError, Observer};
use consor_eval::household::{self, Scenario};
use consor_evidence::fit::{self, Group, MemoryCase, Outcome};
use consor_evidence::memory::{
    is_own, memory_logits, remembering_choices, MemoryFeature, MemoryFeatures, MemoryWeights,
    Recall, DAY, N_MEMORY,
};
use consor_evidence::{Calibration, Choice, EvidencePlacer, Feature, SceneFeatures, Weights};
use consor_home::{HomeError, HomeName, HomeStore, ObjectName, ReceptacleName};
use consor_knowledge::open::Vocabulary;
use consor_knowledge::receptacle_affinity::ReceptacleAffinity;
use consor_scene::{NamedScene, Receptacle};
use serde::Serialize;

/// Copies with one receptacle emptied, at most, per scene.
pub const EMPTIED_PER_SCENE: usize = 4;

/// Yesterday's ages for the emptied copies, in days, in turn.
const AGES: [i64; 4] = [1, 2, 7, 30];

/// When the simulated days begin (Unix seconds; any fixed time).
const START: i64 = 1_800_000_000;

/// A simulated situation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Setting {
    /// The whole scene, nothing emptied, no memory: what emptied copies aim at.
    Full,
    /// A receptacle emptied today, full yesterday.
    Emptied,
    /// The second half of the table after the first half was placed.
    SecondHalf,
    /// The first half of the table again, the day after it was placed.
    BackOnTable,
    /// Today's view contradicts yesterday's.
    Moved,
    /// The moved object on the table the day after.
    MovedBack,
}

impl Setting {
    /// Its name in tables.
    pub fn describe(self) -> &'static str {
        match self {
            Setting::Full => "whole scene",
            Setting::Emptied => "a receptacle emptied",
            Setting::SecondHalf => "second half of the table",
            Setting::BackOnTable => "first half back on the table",
            Setting::Moved => "moved since yesterday",
            Setting::MovedBack => "moved object back on the table",
        }
    }
}

/// What a day was placed with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Memory {
    /// Nothing remembered: today's scene alone.
    None,
    /// consor's own placements remembered, nobody corrected them.
    Uncorrected,
    /// Everything remembered, corrections included.
    Remembered,
}

/// One simulated day of one scene.
struct Day {
    setting: Setting,
    memory: Memory,
    /// The scene's position in its file (decides the fold).
    origin: usize,
    /// Today's scene and the answers of its table.
    scenario: Scenario,
    features: SceneFeatures,
    remembered: Vec<Vec<MemoryFeatures>>,
}

/// One file's simulated days.
pub struct MemoryFile {
    /// The file's name.
    pub name: String,
    days: Vec<Day>,
    /// Memories that reached a recalled scene although today's view showed the
    /// object elsewhere (0 when today's view wins).
    pub stale_recalled: usize,
}

/// Lives through every simulated day of each file.
pub fn simulate(
    vocabulary: &Vocabulary,
    affinity: &ReceptacleAffinity,
    weights: &Weights,
    files: Vec<(String, Vec<Scenario>)>,
    observer: &dyn Observer,
) -> Result<Vec<MemoryFile>, ExperimentError> {
    let placer = EvidencePlacer::new(vocabulary, affinity, weights).leaving_own_category_out();
    let total: usize = files.iter().map(|f| f.1.len()).sum();
    let mut done = 0;
    let mut out = Vec::new();
    for (name, scenarios) in files {
        let mut sim = Simulation {
            placer: &placer,
            store: HomeStore::in_memory()?,
            homes: 0,
            days: Vec::new(),
            stale: 0,
        };
        for (i, s) in scenarios.iter().enumerate() {
            sim.scene(i, s)?;
            done += 1;
            observer.progress(done, total);
        }
        out.push(MemoryFile {
            name,
            days: sim.days,
            stale_recalled: sim.stale,
        });
    }
    observer.progress_done();
    Ok(out)
}

struct Simulation<'p, 'v> {
    placer: &'p EvidencePlacer<'v>,
    store: HomeStore,
    homes: usize,
    days: Vec<Day>,
    stale: usize,
}

impl Simulation<'_, '_> {
    fn home(&mut self) -> Result<HomeName, ExperimentError> {
        self.homes += 1;
        Ok(HomeName::new(&format!("sim-{}", self.homes))?)
    }

    fn scene(&mut self, origin: usize, s: &Scenario) -> Result<(), ExperimentError> {
        self.day(Setting::Full, Memory::None, origin, s.clone(), None)?;
        self.emptied(origin, s)?;
        self.halves(origin, s)?;
        self.moved(origin, s)
    }

    /// Places `today` with what `home` remembers at `now` (nothing when `None`).
    fn day(
        &mut self,
        setting: Setting,
        memory: Memory,
        origin: usize,
        today: Scenario,
        home: Option<(&HomeName, i64)>,
    ) -> Result<(), ExperimentError> {
        let (features, remembered) = match home {
            None => {
                let f = self.placer.features(&today.scene, true)?;
                let zeros = vec![vec![[0.0; N_MEMORY]; f.places.len()]; f.objects.len()];
                (f, zeros)
            }
            Some((home, now)) => {
                let recall = Recall::of(&today.scene, &self.store.remembered(home)?)?;
                self.stale += stale_in(&today.scene, &recall);
                let f = self.placer.features(&recall.scene, true)?;
                (f, recall.features(now))
            }
        };
        self.days.push(Day {
            setting,
            memory,
            origin,
            scenario: today,
            features,
            remembered,
        });
        Ok(())
    }

    fn emptied(&mut self, origin: usize, s: &Scenario) -> Result<(), ExperimentError> {
        let held: Vec<usize> = (0..s.scene.receptacles().len())
            .filter(|&r| !s.scene.receptacles()[r].objects.is_empty())
            .take(EMPTIED_PER_SCENE)
            .collect();
        for (j, r) in held.into_iter().enumerate() {
            let mut receptacles = s.scene.receptacles().to_vec();
            receptacles[r].objects.clear();
            let Ok(scene) = NamedScene::new(receptacles, s.scene.table().to_vec()) else {
                continue;
            };
            let today = Scenario { scene, ..s.clone() };
            let age = AGES[(origin + j) % AGES.len()];
            let home = self.home()?;
            self.store
                .record_view(&home, &view(&s.scene)?, START - age * DAY as i64)?;
            self.day(Setting::Emptied, Memory::None, origin, today.clone(), None)?;
            self.day(
                Setting::Emptied,
                Memory::Remembered,
                origin,
                today,
                Some((&home, START)),
            )?;
        }
        Ok(())
    }

    fn halves(&mut self, origin: usize, s: &Scenario) -> Result<(), ExperimentError> {
        let n = s.scene.table().len();
        if n < 2 {
            return Ok(());
        }
        let first = with_table(s, 0..n / 2)?;
        let second = with_table(s, n / 2..n)?;
        let placed = self.placer.place_with_rules(&first.scene)?.choices;
        let corrected = self.home()?;
        let uncorrected = self.home()?;
        let placements = first
            .scene
            .table()
            .iter()
            .zip(&placed)
            .map(|(o, c)| {
                let r = &first.scene.receptacles()[c.receptacle].name;
                Ok((ObjectName::new(o)?, ReceptacleName::new(r)?, c.score))
            })
            .collect::<Result<Vec<_>, HomeError>>()?;
        let corrections = placements
            .iter()
            .zip(&first.answers)
            .filter(|((_, r, _), answer)| !answer.iter().any(|a| a == r.as_str()))
            .filter_map(|((o, _, _), answer)| Some((o.clone(), answer.first()?)))
            .map(|(o, a)| Ok((o, ReceptacleName::new(a)?)))
            .collect::<Result<Vec<_>, HomeError>>()?;
        let today = view(&s.scene)?;
        for home in [&corrected, &uncorrected] {
            self.store.record_view(home, &today, START)?;
            self.store.record_placements(home, &placements, START)?;
        }
        self.store
            .record_corrections(&corrected, &corrections, START)?;
        let tomorrow = START + AGES[origin % AGES.len()] * DAY as i64;
        for (setting, today) in [(Setting::SecondHalf, second), (Setting::BackOnTable, first)] {
            self.day(setting, Memory::None, origin, today.clone(), None)?;
            self.day(
                setting,
                Memory::Uncorrected,
                origin,
                today.clone(),
                Some((&uncorrected, tomorrow)),
            )?;
            self.day(
                setting,
                Memory::Remembered,
                origin,
                today,
                Some((&corrected, tomorrow)),
            )?;
        }
        Ok(())
    }

    fn moved(&mut self, origin: usize, s: &Scenario) -> Result<(), ExperimentError> {
        let receptacles = s.scene.receptacles();
        let Some(from) = receptacles.iter().position(|r| !r.objects.is_empty()) else {
            return Ok(());
        };
        if receptacles.len() < 2 {
            return Ok(());
        }
        let to = (from + 1) % receptacles.len();
        let object = receptacles[from].objects[0].clone();
        let mut yesterday = receptacles.to_vec();
        yesterday[from].objects.remove(0);
        yesterday[to].objects.push(object.clone());
        let home = self.home()?;
        let yesterday_view = consor_home::view_of_receptacles(&yesterday)?;
        let age = AGES[origin % AGES.len()] * DAY as i64;
        self.store
            .record_view(&home, &yesterday_view, START - age)?;
        self.day(Setting::Moved, Memory::None, origin, s.clone(), None)?;
        self.day(
            Setting::Moved,
            Memory::Remembered,
            origin,
            s.clone(),
            Some((&home, START)),
        )?;
        self.store.record_view(&home, &view(&s.scene)?, START)?;
        let mut after = receptacles.to_vec();
        after[from].objects.remove(0);
        let Ok(scene) = NamedScene::new(after, vec![object]) else {
            return Ok(());
        };
        let back = Scenario {
            scene,
            answers: vec![vec![receptacles[from].name.clone()]],
            unseen_categories: Vec::new(),
            ..s.clone()
        };
        self.day(Setting::MovedBack, Memory::None, origin, back.clone(), None)?;
        self.day(
            Setting::MovedBack,
            Memory::Remembered,
            origin,
            back,
            Some((&home, START + age)),
        )
    }
}

/// Memories recalled into a receptacle although the object is in view today.
fn stale_in(today: &NamedScene, recall: &Recall) -> usize {
    let in_view: std::collections::HashSet<String> = today
        .receptacles()
        .iter()
        .flat_map(|r| r.objects.iter().map(|o| consor_scene::names::home_key(o)))
        .collect();
    recall
        .added
        .iter()
        .flatten()
        .filter(|m| in_view.contains(&consor_scene::names::home_key(&m.object)))
        .count()
}

/// A scene's receptacles as a view.
fn view(scene: &NamedScene) -> Result<Vec<(ReceptacleName, Vec<ObjectName>)>, HomeError> {
    consor_home::view_of_receptacles(scene.receptacles())
}

/// The scenario with only the table objects in `keep` on the table.
fn with_table(s: &Scenario, keep: std::ops::Range<usize>) -> Result<Scenario, ExperimentError> {
    let table = s.scene.table()[keep.clone()].to_vec();
    let receptacles: Vec<Receptacle> = s.scene.receptacles().to_vec();
    Ok(Scenario {
        scene: NamedScene::new(receptacles, table)?,
        answers: s.answers[keep].to_vec(),
        ..s.clone()
    })
}

/// One (setting, memory) row of a file.
#[derive(Debug, Clone, Serialize)]
pub struct SettingScores {
    /// The situation.
    pub setting: Setting,
    /// What it was placed with.
    pub memory: Memory,
    /// Accuracy overall and per tag.
    pub scores: household::HouseholdScores,
    /// Calibration of the probabilities.
    pub calibration: household::CalibrationScore,
    /// For [`Setting::MovedBack`]: placements where today's view put the object.
    pub todays_view_wins: Option<(usize, usize)>,
}

/// A file's rows.
#[derive(Debug, Clone, Serialize)]
pub struct MemoryScores {
    /// The file.
    pub file: String,
    /// Its rows, by setting then memory.
    pub rows: Vec<SettingScores>,
    /// Memories recalled against today's view (0 when today's view wins).
    pub stale_recalled: usize,
}

fn case(day: &Day, weights: &Weights) -> Vec<MemoryCase> {
    let receptacles = day.scenario.scene.receptacles();
    day.features
        .objects
        .iter()
        .zip(&day.remembered)
        .zip(&day.scenario.answers)
        .map(|((row, memory), answer)| MemoryCase {
            offset: row.iter().map(|f| weights.score(f)).collect(),
            features: memory.clone(),
            right: receptacles
                .iter()
                .map(|r| answer.contains(&r.name))
                .collect(),
        })
        .collect()
}

/// One group per (file, setting) of the remembering days `keep` takes.
fn groups(
    files: &[MemoryFile],
    weights: &Weights,
    keep: impl Fn(usize) -> bool,
) -> Vec<Group<MemoryCase>> {
    let mut out = Vec::new();
    for f in files {
        let mut settings: Vec<Setting> = f.days.iter().map(|d| d.setting).collect();
        settings.sort();
        settings.dedup();
        for s in settings {
            let items = f
                .days
                .iter()
                .filter(|d| d.setting == s && d.memory != Memory::None && keep(d.origin))
                .flat_map(|d| case(d, weights))
                .collect();
            out.push(Group { share: 1.0, items });
        }
    }
    out
}

/// The memory weights fitted on `groups`: the age terms may only lower a placement,
/// what a correction adds to a sighting only raise one.
fn fit_signed(groups: &[Group<MemoryCase>]) -> MemoryFeatures {
    let indices = |fs: &[MemoryFeature]| fs.iter().map(|f| f.index()).collect::<Vec<_>>();
    fit::fit_memory(
        groups,
        &indices(&MemoryFeature::OLDER_COUNTS_LESS),
        &indices(&MemoryFeature::CORRECTIONS_COUNT_MORE),
    )
    .0
}

/// The memory weights fitted on every simulated day.
pub fn fit_all(files: &[MemoryFile], weights: &Weights) -> MemoryFeatures {
    fit_signed(&groups(files, weights, |_| true))
}

/// The placements into the table object's own remembered receptacle, before
/// recalibration, of the remembering days `keep` takes: one group per file, each day
/// placed with the memory weights of its fold.
fn own_outcomes(
    files: &[MemoryFile],
    weights: &Weights,
    per_fold: &[MemoryFeatures],
    keep: impl Fn(usize) -> bool,
) -> Vec<Group<Outcome>> {
    files
        .iter()
        .map(|f| {
            let mut items = Vec::new();
            for d in f
                .days
                .iter()
                .filter(|d| d.memory != Memory::None && keep(d.origin))
            {
                let extra = memory_logits(&d.remembered, &per_fold[d.origin % FOLDS]);
                let raw = consor_evidence::raw_choices_with(weights, &d.features, Some(&extra));
                let places = consor_evidence::place_count(&d.features);
                let receptacles = d.scenario.scene.receptacles();
                for (t, (c, answer)) in raw.iter().zip(&d.scenario.answers).enumerate() {
                    if !is_own(&d.remembered[t][c.receptacle]) {
                        continue;
                    }
                    items.push(Outcome {
                        probability: c.score,
                        right: answer.contains(&receptacles[c.receptacle].name),
                        places,
                        empty: d.features.objects[0][c.receptacle][Feature::Holds] == 0.0,
                    });
                }
            }
            Group { share: 1.0, items }
        })
        .collect()
}

/// Every file's rows, each day placed with memory weights and the own-memory
/// recalibration fitted without its fold, and the recalibration fitted on every
/// out-of-fold placement (the one to ship).
pub fn cross_validate(
    files: &[MemoryFile],
    weights: &Weights,
) -> Result<(Vec<MemoryScores>, Calibration), ExperimentError> {
    let per_fold: Vec<MemoryFeatures> = (0..FOLDS)
        .map(|k| fit_signed(&groups(files, weights, |i| i % FOLDS != k)))
        .collect();
    let calibrations: Vec<Calibration> = (0..FOLDS)
        .map(|k| fit::fit_calibration(&own_outcomes(files, weights, &per_fold, |i| i % FOLDS != k)))
        .collect();
    let shipped = fit::fit_calibration(&own_outcomes(files, weights, &per_fold, |_| true));
    let scores = files
        .iter()
        .map(|f| {
            let mut keys: Vec<(Setting, Memory)> =
                f.days.iter().map(|d| (d.setting, d.memory)).collect();
            keys.sort();
            keys.dedup();
            let rows = keys
                .into_iter()
                .map(|(setting, memory)| {
                    let days: Vec<&Day> = f
                        .days
                        .iter()
                        .filter(|d| d.setting == setting && d.memory == memory)
                        .collect();
                    let choices: Vec<Vec<Choice>> = days
                        .iter()
                        .map(|d| {
                            remembering_choices(
                                weights,
                                &d.features,
                                &d.remembered,
                                &per_fold[d.origin % FOLDS],
                                Some(&calibrations[d.origin % FOLDS]),
                            )
                        })
                        .collect();
                    score(setting, memory, &days, &choices)
                })
                .collect::<Result<_, _>>()?;
            Ok(MemoryScores {
                file: f.name.clone(),
                rows,
                stale_recalled: f.stale_recalled,
            })
        })
        .collect::<Result<_, ExperimentError>>()?;
    Ok((scores, shipped))
}

fn score(
    setting: Setting,
    memory: Memory,
    days: &[&Day],
    choices: &[Vec<Choice>],
) -> Result<SettingScores, ExperimentError> {
    let scenarios: Vec<Scenario> = days.iter().map(|d| d.scenario.clone()).collect();
    let wins = (setting == Setting::MovedBack).then(|| {
        let won = days
            .iter()
            .zip(choices)
            .filter(|(d, c)| {
                let r = &d.scenario.scene.receptacles()[c[0].receptacle].name;
                d.scenario.answers[0].contains(r)
            })
            .count();
        (won, days.len())
    });
    let (scores, calibration) = crate::evidence::scored(&scenarios, choices)?;
    Ok(SettingScores {
        setting,
        memory,
        scores,
        calibration,
        todays_view_wins: wins,
    })
}

/// The memory weights and own-memory recalibration to ship, rounded to four decimals,
/// with their provenance.
pub fn to_ship(
    files: &[MemoryFile],
    fitted: &MemoryFeatures,
    calibration: &Calibration,
    weights: &Weights,
    command: String,
) -> MemoryWeights {
    let round = |x: f64| (x * 1e4).round() / 1e4;
    let rounded: MemoryFeatures = std::array::from_fn(|i| round(fitted[i]));
    let mut w = MemoryWeights::fitted(rounded, weights.embedding);
    w.calibration = Some(Calibration {
        slope: round(calibration.slope),
        offset: round(calibration.offset),
        per_log_places: round(calibration.per_log_places),
        if_empty: round(calibration.if_empty),
        slope_per_log_places: round(calibration.slope_per_log_places),
        most_places: calibration.most_places,
    });
    w.fitted_on = files.iter().map(|f| f.name.clone()).collect();
    w.command = command;
    w
}
