//! The dataset generator of SPEC §4, seeded and reproducible.

use crate::stats::DatasetStats;
use crate::{DatasetError, Example, SplitName};
use consor_knowledge::{Knowledge, ObjectId, Split};
use consor_scene::schema::{dataset_goals, is_aliased, is_pure_class, uniform};
use consor_scene::{Partition, Scene, Schema};
use rand::seq::{index, SliceRandom};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::collections::{BTreeMap, HashSet};

/// Settings of the generator; [`Default`] gives the published ones.
#[derive(Debug, Clone, Serialize)]
pub struct DatasetConfig {
    /// Seed of every random choice (default: the published generator's 843846553).
    pub seed: u64,
    /// Seen-object goal scenes per schema, split 90/5/5 (default 2200).
    pub goal_scenes_per_schema: usize,
    /// Unseen-object goal scenes per schema, all test (default 174).
    pub unseen_goal_scenes_per_schema: usize,
    /// Fewest categories in an object set (4).
    pub min_categories: usize,
    /// Most categories in an object set (6).
    pub max_categories: usize,
    /// Most instances of one category (4).
    pub max_instances: usize,
}

impl Default for DatasetConfig {
    fn default() -> Self {
        DatasetConfig {
            seed: 843_846_553,
            goal_scenes_per_schema: 2200,
            unseen_goal_scenes_per_schema: 174,
            min_categories: 4,
            max_categories: 6,
            max_instances: 4,
        }
    }
}

/// A progress report: `done` of `total` in the named stage.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    /// What is being done.
    pub stage: &'static str,
    /// Units done.
    pub done: u64,
    /// Units in all.
    pub total: u64,
}

/// A generated dataset: the examples of each split and their statistics.
#[derive(Debug, Clone)]
pub struct GeneratedDataset {
    /// Examples per split.
    pub splits: BTreeMap<SplitName, Vec<Example>>,
    /// Counts, for `stats.json` and the summary.
    pub stats: DatasetStats,
}

/// An object set with its shuffled object list and aliasing class.
struct Candidate {
    objects: Vec<ObjectId>,
    aliased: bool,
}

/// The per-class outcome of sampling one pool.
struct Pool {
    name: &'static str,
    aliased: Vec<Candidate>,
    unaliased: Vec<Candidate>,
    drawn: usize,
    rejected: usize,
}

/// Generates the whole dataset: seen train/val/test and the unseen test set.
pub fn generate(
    knowledge: &Knowledge,
    config: &DatasetConfig,
    progress: &mut dyn FnMut(Progress),
) -> Result<GeneratedDataset, DatasetError> {
    validate(config)?;
    let seen = knowledge.split(Split::Seen);
    let unseen = knowledge.split(Split::Unseen);
    let mut splits: BTreeMap<SplitName, Vec<Example>> = BTreeMap::new();
    let mut stats = DatasetStats::new(config.clone());

    // Separate streams, so the unseen set does not change when the seen size does.
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let t = config.goal_scenes_per_schema;
    let pool = sample_pool(knowledge, "seen", &seen, 2 * t, config, &mut rng, progress)?;
    stats.record_sampling(pool.name, pool.drawn, pool.rejected);
    let cap = t * 5 / 200; // int(0.05 * target // 2) of the published generator
    let mut by_split: BTreeMap<SplitName, Vec<GoalScene>> = BTreeMap::new();
    for (class, candidates) in [("aliased", pool.aliased), ("unaliased", pool.unaliased)] {
        let kept = keep(knowledge, candidates, t / 2, Some(cap), "seen", class)?;
        let n = kept.len();
        let train = 9 * n / 10;
        let val = (n - train) / 2;
        for (i, goals) in kept.into_iter().enumerate() {
            let split = if i < train {
                SplitName::Train
            } else if i < train + val {
                SplitName::Val
            } else {
                SplitName::Test
            };
            by_split
                .entry(split)
                .or_default()
                .extend(goal_scenes(goals, i, &mut rng)?);
        }
    }
    check_coverage(knowledge, &seen, by_split.get(&SplitName::Train), "train")?;

    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    rng.set_stream(1);
    let u = config.unseen_goal_scenes_per_schema;
    if u > 0 {
        let pool = sample_pool(knowledge, "unseen", &unseen, u / 2, config, &mut rng, progress)?;
        stats.record_sampling(pool.name, pool.drawn, pool.rejected);
        for (class, candidates) in [("aliased", pool.aliased), ("unaliased", pool.unaliased)] {
            let kept = keep(knowledge, candidates, u / 2, None, "unseen", class)?;
            for (i, goals) in kept.into_iter().enumerate() {
                by_split
                    .entry(SplitName::UnseenTest)
                    .or_default()
                    .extend(goal_scenes(goals, i, &mut rng)?);
            }
        }
        check_coverage(knowledge, &unseen, by_split.get(&SplitName::UnseenTest), "unseen-test")?;
    }

    let total_goals: u64 = by_split.values().map(|v| v.len() as u64).sum();
    let mut done = 0;
    for split in SplitName::ALL {
        let goals = by_split.remove(&split).unwrap_or_default();
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        rng.set_stream(2 + split as u64);
        let mut examples = Vec::new();
        for g in &goals {
            stats.record_goal(split, g);
            let before = examples.len();
            partial_scenes(g, &mut rng, &mut examples)?;
            stats.record_examples(split, g, examples.len() - before);
            done += 1;
            if done % 256 == 0 || done == total_goals {
                progress(Progress {
                    stage: "making partial scenes",
                    done,
                    total: total_goals,
                });
            }
        }
        splits.insert(split, examples);
    }
    Ok(GeneratedDataset { splits, stats })
}

fn validate(c: &DatasetConfig) -> Result<(), DatasetError> {
    let bad = |m: &str| Err(DatasetError::Config(m.to_string()));
    if c.goal_scenes_per_schema < 20 || c.goal_scenes_per_schema % 2 != 0 {
        return bad("--goal-scenes-per-schema must be an even number of at least 20 (90/5/5 split of two aliasing classes)");
    }
    if c.unseen_goal_scenes_per_schema % 2 != 0 {
        return bad("--unseen-goal-scenes-per-schema must be even (half aliased, half unaliased)");
    }
    if c.min_categories < 2 || c.min_categories > c.max_categories || c.max_instances < 1 {
        return bad("categories per scene must satisfy 2 <= min <= max, instances >= 1");
    }
    Ok(())
}

fn binomial(n: u64, k: u64) -> u64 {
    if k > n {
        return 0;
    }
    (0..k).fold(1u64, |acc, i| acc * (n - i) / (i + 1))
}

/// SPEC §4 steps 1–4: draws object sets until `per_class` aliased and unaliased ones
/// are collected, or every distinct category set has been drawn.
fn sample_pool(
    knowledge: &Knowledge,
    name: &'static str,
    categories: &[ObjectId],
    per_class: usize,
    config: &DatasetConfig,
    rng: &mut ChaCha8Rng,
    progress: &mut dyn FnMut(Progress),
) -> Result<Pool, DatasetError> {
    let n = categories.len();
    if n < config.max_categories {
        return Err(DatasetError::Config(format!(
            "{name} pool has {n} categories, fewer than {} per scene",
            config.max_categories
        )));
    }
    let sets: u64 = (config.min_categories..=config.max_categories)
        .map(|k| binomial(n as u64, k as u64))
        .sum();
    let mut used: HashSet<Vec<ObjectId>> = HashSet::new();
    let mut pool = Pool {
        name,
        aliased: Vec::new(),
        unaliased: Vec::new(),
        drawn: 0,
        rejected: 0,
    };
    let stage = if name == "seen" {
        "sampling seen object sets"
    } else {
        "sampling unseen object sets"
    };
    let total = 2 * per_class as u64;
    while pool.aliased.len() < per_class || pool.unaliased.len() < per_class {
        if used.len() as u64 == sets {
            return Err(DatasetError::Exhausted {
                pool: name,
                sets,
                aliased: pool.aliased.len(),
                unaliased: pool.unaliased.len(),
                needed: per_class,
            });
        }
        let k = rng.gen_range(config.min_categories..=config.max_categories);
        let mut set: Vec<ObjectId> = index::sample(rng, n, k).into_iter().map(|i| categories[i]).collect();
        set.sort_unstable();
        if !used.insert(set.clone()) {
            continue;
        }
        pool.drawn += 1;
        let mut objects: Vec<ObjectId> = set
            .iter()
            .flat_map(|&c| std::iter::repeat_n(c, rng.gen_range(1..=config.max_instances)))
            .collect();
        objects.shuffle(rng);
        let Some(aliased) = is_aliased(knowledge, &objects)? else {
            pool.rejected += 1;
            continue;
        };
        let class = if aliased {
            &mut pool.aliased
        } else {
            &mut pool.unaliased
        };
        if class.len() < per_class {
            class.push(Candidate { objects, aliased });
            progress(Progress {
                stage,
                done: (pool.aliased.len() + pool.unaliased.len()) as u64,
                total,
            });
        }
    }
    Ok(pool)
}

/// The kept object sets of one aliasing class, each with its four dataset goals.
struct KeptSet {
    candidate: Candidate,
    goals: [Partition; 4],
}

/// SPEC §4 step 4: keeps candidates in sampling order until `needed`, admitting
/// pure-class sets only while fewer than `cap` have been kept.
fn keep(
    knowledge: &Knowledge,
    candidates: Vec<Candidate>,
    needed: usize,
    cap: Option<usize>,
    pool: &'static str,
    class: &'static str,
) -> Result<Vec<KeptSet>, DatasetError> {
    let mut kept = Vec::with_capacity(needed);
    let mut pure = 0;
    for candidate in candidates {
        if kept.len() == needed {
            break;
        }
        let goals = dataset_goals(knowledge, &candidate.objects)?
            .expect("candidates passed the rejection check");
        if is_pure_class(&goals, &candidate.objects) {
            if cap.is_some_and(|c| pure >= c) {
                continue;
            }
            pure += 1;
        }
        kept.push(KeptSet { candidate, goals });
    }
    if kept.len() < needed {
        return Err(DatasetError::TooFewCandidates {
            pool,
            class,
            kept: kept.len(),
            needed,
            cap: cap.unwrap_or(usize::MAX),
        });
    }
    Ok(kept)
}

/// One goal scene of the dataset.
pub(crate) struct GoalScene {
    pub(crate) key: String,
    pub(crate) schema: Schema,
    pub(crate) aliased: bool,
    pub(crate) scene: Scene,
}

/// The four goal scenes of one kept object set, container ids shuffled.
fn goal_scenes(set: KeptSet, id: usize, rng: &mut ChaCha8Rng) -> Result<Vec<GoalScene>, DatasetError> {
    let uniform_list = uniform(&set.candidate.objects);
    let class = if set.candidate.aliased { "aliased" } else { "unaliased" };
    let mut out = Vec::with_capacity(4);
    for (schema, partition) in Schema::ALL.into_iter().zip(&set.goals) {
        let objects = if schema == Schema::Ooe {
            &uniform_list
        } else {
            &set.candidate.objects
        };
        let mut ids: Vec<usize> = (1..=partition.len()).collect();
        ids.shuffle(rng);
        let scene = partition
            .to_scene(objects, &ids)
            .expect("a partition of the object list");
        out.push(GoalScene {
            key: format!("{schema}-{class}-id{id}"),
            schema,
            aliased: set.candidate.aliased,
            scene,
        });
    }
    Ok(out)
}

/// SPEC §4 step 6: moves one random object at a time to the table until all are
/// there; each step is one example.
fn partial_scenes(
    goal: &GoalScene,
    rng: &mut ChaCha8Rng,
    out: &mut Vec<Example>,
) -> Result<(), DatasetError> {
    let mut containers: Vec<Vec<ObjectId>> = goal.scene.containers().to_vec();
    let mut table: Vec<ObjectId> = Vec::new();
    let n = goal.scene.objects().len();
    for d in 1..=n {
        let placed: Vec<ObjectId> = containers.iter().flatten().copied().collect();
        let moved = *placed.choose(rng).expect("objects left in containers");
        let holders: Vec<usize> = (0..containers.len())
            .filter(|&c| containers[c].contains(&moved))
            .collect();
        let from = *holders.choose(rng).expect("a container holds it");
        let pos = containers[from].iter().position(|&o| o == moved).expect("held");
        containers[from].remove(pos);
        table.push(moved);
        let initial = Scene::with_objects(goal.scene.objects().to_vec(), containers.clone(), table.clone())
            .expect("moving objects keeps the multiset");
        out.push(Example {
            key: format!("{}.dist{d}", goal.key),
            schema: goal.schema,
            aliased: goal.aliased,
            edit_distance: d,
            initial,
            goal: goal.scene.clone(),
        });
    }
    Ok(())
}

fn check_coverage(
    knowledge: &Knowledge,
    categories: &[ObjectId],
    goals: Option<&Vec<GoalScene>>,
    split: &'static str,
) -> Result<(), DatasetError> {
    let present: HashSet<ObjectId> = goals
        .into_iter()
        .flatten()
        .flat_map(|g| g.scene.objects().iter().copied())
        .collect();
    match categories.iter().find(|c| !present.contains(c)) {
        Some(&c) => Err(DatasetError::Coverage {
            category: knowledge.name(c).to_string(),
            split,
        }),
        None => Ok(()),
    }
}
