//! The dataset generator of docs/spec.md §4, seeded and reproducible.

pub use crate::config::DatasetConfig;
use crate::stats::DatasetStats;
use crate::{DatasetError, Example, SplitName};
use consor_knowledge::{Knowledge, ObjectId, Split};
use consor_scene::schema::{dataset_goals, is_aliased, is_pure_class, uniform};
use consor_scene::{Partition, Scene, Schema};
use rand::seq::{index, SliceRandom};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::{BTreeMap, HashSet};

/// Stream of the unseen-val object sets (streams 0 and 1 draw the seen and unseen-test
/// sets, `2 + split` each split's partial scenes).
const UNSEEN_VAL_STREAM: u64 = 2 + SplitName::ALL.len() as u64;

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

/// Generates the whole dataset: seen train/val/test, the unseen test set and the
/// unseen validation set.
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
    let cap = t * 5 / 200; // int(0.05 * target // 2) of the published generator
    let mut sampler = Sampler::new(knowledge, "seen", &seen, config)?;
    let classes = sampler.select(2 * t, t / 2, Some(cap), &mut rng, progress)?;
    stats.record_sampling("seen", sampler.drawn, sampler.rejected);
    let mut by_split: BTreeMap<SplitName, Vec<GoalScene>> = BTreeMap::new();
    for kept in classes {
        let ranges = seen_split_ranges(kept.len());
        for (i, goals) in kept.into_iter().enumerate() {
            let split = ranges
                .iter()
                .find(|(_, start, end)| (*start..*end).contains(&i))
                .map_or(SplitName::Test, |r| r.0);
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
        let mut sampler = Sampler::new(knowledge, "unseen", &unseen, config)?;
        let classes = sampler.select(u / 2, u / 2, None, &mut rng, progress)?;
        stats.record_sampling("unseen", sampler.drawn, sampler.rejected);
        by_split.insert(SplitName::UnseenTest, all_goal_scenes(classes, &mut rng)?);
        check_coverage(
            knowledge,
            &unseen,
            by_split.get(&SplitName::UnseenTest),
            "unseen-test",
        )?;

        // Unseen-object validation: its own stream, and no object multiset in common
        // with the unseen test set (neither a kept set nor its instance-equalized list).
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        rng.set_stream(UNSEEN_VAL_STREAM);
        // The unseen pool has too few category sets for a second set of this size, so
        // here only multisets must differ.
        let mut sampler = Sampler::new(knowledge, "unseen-val", &unseen, config)?.by_multiset();
        sampler.forbidden = by_split[&SplitName::UnseenTest]
            .iter()
            .map(|g| sorted(g.scene.objects()))
            .collect();
        let classes = sampler.select(u / 2, u / 2, None, &mut rng, progress)?;
        stats.record_sampling("unseen-val", sampler.drawn, sampler.rejected);
        by_split.insert(SplitName::UnseenVal, all_goal_scenes(classes, &mut rng)?);
    }

    let total_goals: u64 = by_split.values().map(|v| v.len() as u64).sum();
    let mut done = 0;
    for split in SplitName::ALL {
        let goals = by_split.remove(&split).unwrap_or_default();
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        rng.set_stream(2 + split as u64);
        let mut examples = Vec::new();
        for g in &goals {
            stats.record_goal(split, g.schema, g.aliased, &g.scene);
            let before = examples.len();
            partial_scenes(g, &mut rng, &mut examples)?;
            stats.record_examples(split, g.schema, g.aliased, examples.len() - before);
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
    if c.goal_scenes_per_schema < 20 || !c.goal_scenes_per_schema.is_multiple_of(2) {
        return bad("--goal-scenes-per-schema must be an even number of at least 20 (90/5/5 split of two aliasing classes)");
    }
    if !c.unseen_goal_scenes_per_schema.is_multiple_of(2) {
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

/// Draws object sets from one pool of categories (docs/spec.md §4 steps 1–4), remembering
/// which category sets were used.
struct Sampler<'a> {
    knowledge: &'a Knowledge,
    name: &'static str,
    categories: &'a [ObjectId],
    config: &'a DatasetConfig,
    used: HashSet<Vec<ObjectId>>,
    /// Sorted multisets that may not be kept, nor have their equalized list here.
    forbidden: HashSet<Vec<ObjectId>>,
    /// Whether `used` holds multisets (a category set may recur with other instance
    /// counts) instead of category sets.
    by_multiset: bool,
    sets: u64,
    drawn: usize,
    rejected: usize,
    aliased: Vec<Candidate>,
    unaliased: Vec<Candidate>,
}

impl<'a> Sampler<'a> {
    fn new(
        knowledge: &'a Knowledge,
        name: &'static str,
        categories: &'a [ObjectId],
        config: &'a DatasetConfig,
    ) -> Result<Self, DatasetError> {
        let n = categories.len();
        if n < config.max_categories {
            return Err(DatasetError::Config(format!(
                "{name} pool has {n} categories, fewer than {} per scene",
                config.max_categories
            )));
        }
        let sets = (config.min_categories..=config.max_categories)
            .map(|k| binomial(n as u64, k as u64))
            .sum();
        Ok(Sampler {
            knowledge,
            name,
            categories,
            config,
            used: HashSet::new(),
            forbidden: HashSet::new(),
            by_multiset: false,
            sets,
            drawn: 0,
            rejected: 0,
            aliased: Vec::new(),
            unaliased: Vec::new(),
        })
    }

    /// The same sampler, telling sets apart by multiset instead of category set (a
    /// category set may recur with other instance counts).
    fn by_multiset(mut self) -> Self {
        let n = self.categories.len() as u64;
        let per_category = self.config.max_instances as u64;
        self.sets = (self.config.min_categories..=self.config.max_categories)
            .map(|k| binomial(n, k as u64).saturating_mul(per_category.saturating_pow(k as u32)))
            .sum();
        self.by_multiset = true;
        self
    }

    /// Collects `candidates` object sets of each aliasing class, then keeps `needed` of
    /// each in sampling order under the pure-class `cap`. Where the candidates run
    /// short of non-pure sets (small targets: the published generator would fail),
    /// sampling goes on for that class until the quota is met or the pool is
    /// exhausted; at the default sizes the result is the published procedure's.
    fn select(
        &mut self,
        candidates: usize,
        needed: usize,
        cap: Option<usize>,
        rng: &mut ChaCha8Rng,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<[Vec<KeptSet>; 2], DatasetError> {
        let (mut want_aliased, mut want_unaliased) = (candidates, candidates);
        loop {
            self.fill(want_aliased, want_unaliased, rng, progress)?;
            let aliased = keep(self.knowledge, &self.aliased, needed, cap)?;
            let unaliased = keep(self.knowledge, &self.unaliased, needed, cap)?;
            match (aliased, unaliased) {
                (Ok(a), Ok(u)) => return Ok([a, u]),
                (a, u) => {
                    let more = needed.max(8);
                    if a.is_err() {
                        want_aliased += more;
                    }
                    if u.is_err() {
                        want_unaliased += more;
                    }
                }
            }
        }
    }

    /// Draws until the classes hold the wanted numbers of candidates.
    fn fill(
        &mut self,
        want_aliased: usize,
        want_unaliased: usize,
        rng: &mut ChaCha8Rng,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<(), DatasetError> {
        let stage = if self.name == "seen" {
            "sampling seen object sets"
        } else {
            "sampling unseen object sets"
        };
        let total = (want_aliased + want_unaliased) as u64;
        while self.aliased.len() < want_aliased || self.unaliased.len() < want_unaliased {
            if self.used.len() as u64 == self.sets {
                return Err(DatasetError::Exhausted {
                    pool: self.name,
                    sets: self.sets,
                    aliased: self.aliased.len(),
                    unaliased: self.unaliased.len(),
                    needed: want_aliased.max(want_unaliased),
                });
            }
            let set = draw_categories(self.categories, self.config, rng);
            if !self.by_multiset && !self.used.insert(set.clone()) {
                continue;
            }
            let objects = draw_instances(&set, self.config, rng);
            if self.by_multiset && !self.used.insert(sorted(&objects)) {
                continue;
            }
            self.drawn += 1;
            if !self.forbidden.is_empty()
                && (self.forbidden.contains(&sorted(&objects))
                    || self.forbidden.contains(&sorted(&uniform(&objects))))
            {
                self.rejected += 1;
                continue;
            }
            let Some(aliased) = is_aliased(self.knowledge, &objects)? else {
                self.rejected += 1;
                continue;
            };
            let (class, want) = if aliased {
                (&mut self.aliased, want_aliased)
            } else {
                (&mut self.unaliased, want_unaliased)
            };
            if class.len() < want {
                class.push(Candidate { objects, aliased });
                progress(Progress {
                    stage,
                    done: (self.aliased.len().min(want_aliased)
                        + self.unaliased.len().min(want_unaliased))
                        as u64,
                    total,
                });
            }
        }
        Ok(())
    }
}

fn sorted(objects: &[ObjectId]) -> Vec<ObjectId> {
    let mut v = objects.to_vec();
    v.sort_unstable();
    v
}

/// docs/spec.md §4 step 1: a sorted set of `min..=max` distinct categories from the pool.
pub(crate) fn draw_categories(
    categories: &[ObjectId],
    config: &DatasetConfig,
    rng: &mut ChaCha8Rng,
) -> Vec<ObjectId> {
    let k = rng.gen_range(config.min_categories..=config.max_categories);
    let mut set: Vec<ObjectId> = index::sample(rng, categories.len(), k)
        .into_iter()
        .map(|i| categories[i])
        .collect();
    set.sort_unstable();
    set
}

/// docs/spec.md §4 step 2: `1..=max_instances` instances of each category, shuffled.
pub(crate) fn draw_instances(
    set: &[ObjectId],
    config: &DatasetConfig,
    rng: &mut ChaCha8Rng,
) -> Vec<ObjectId> {
    let mut objects: Vec<ObjectId> = set
        .iter()
        .flat_map(|&c| std::iter::repeat_n(c, rng.gen_range(1..=config.max_instances)))
        .collect();
    objects.shuffle(rng);
    objects
}

/// Where each seen split's object sets lie in an aliasing class's kept list (docs/spec.md §4:
/// the first 90 % train, then 5 % val, the rest test): `(split, start, end)`.
pub(crate) fn seen_split_ranges(needed: usize) -> [(SplitName, usize, usize); 3] {
    let train = 9 * needed / 10;
    let val = (needed - train) / 2;
    [
        (SplitName::Train, 0, train),
        (SplitName::Val, train, train + val),
        (SplitName::Test, train + val, needed),
    ]
}

/// A kept object set with its four dataset goals.
struct KeptSet {
    objects: Vec<ObjectId>,
    aliased: bool,
    goals: [Partition; 4],
}

/// docs/spec.md §4 step 4: keeps candidates in sampling order until `needed`, admitting
/// pure-class sets only while fewer than `cap` have been kept; `Ok(Err(kept))` when
/// the candidates run out first.
#[allow(clippy::type_complexity)]
fn keep(
    knowledge: &Knowledge,
    candidates: &[Candidate],
    needed: usize,
    cap: Option<usize>,
) -> Result<Result<Vec<KeptSet>, usize>, DatasetError> {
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
        kept.push(KeptSet {
            objects: candidate.objects.clone(),
            aliased: candidate.aliased,
            goals,
        });
    }
    Ok(if kept.len() == needed {
        Ok(kept)
    } else {
        Err(kept.len())
    })
}

/// The goal scenes of every kept set of both classes, ids numbered within a class.
fn all_goal_scenes(
    classes: [Vec<KeptSet>; 2],
    rng: &mut ChaCha8Rng,
) -> Result<Vec<GoalScene>, DatasetError> {
    let mut out = Vec::new();
    for kept in classes {
        for (i, goals) in kept.into_iter().enumerate() {
            out.extend(goal_scenes(goals, i, rng)?);
        }
    }
    Ok(out)
}

/// One goal scene of the dataset.
pub(crate) struct GoalScene {
    pub(crate) key: String,
    pub(crate) schema: Schema,
    pub(crate) aliased: bool,
    pub(crate) scene: Scene,
}

/// The four goal scenes of one kept object set, container ids shuffled.
fn goal_scenes(
    set: KeptSet,
    id: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<GoalScene>, DatasetError> {
    let uniform_list = uniform(&set.objects);
    let class = if set.aliased { "aliased" } else { "unaliased" };
    let mut out = Vec::with_capacity(4);
    for (schema, partition) in Schema::ALL.into_iter().zip(&set.goals) {
        let objects = if schema == Schema::Ooe {
            &uniform_list
        } else {
            &set.objects
        };
        let mut ids: Vec<usize> = (1..=partition.len()).collect();
        ids.shuffle(rng);
        let scene = partition
            .to_scene(objects, &ids)
            .expect("a partition of the object list");
        out.push(GoalScene {
            key: format!("{schema}-{class}-id{id}"),
            schema,
            aliased: set.aliased,
            scene,
        });
    }
    Ok(out)
}

/// docs/spec.md §4 step 6: moves one random object at a time to the table until all are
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
        let pos = containers[from]
            .iter()
            .position(|&o| o == moved)
            .expect("held");
        containers[from].remove(pos);
        table.push(moved);
        let initial = Scene::with_objects(
            goal.scene.objects().to_vec(),
            containers.clone(),
            table.clone(),
        )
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
