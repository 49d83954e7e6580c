//! How likely the generator is to keep a given object multiset in a given split: the
//! prior that the Bayes bound (`consor_eval::bayes`) weighs schemas with.
//!
//! Every multiset with the same categories is equally likely to be drawn (uniform
//! category sets, independent uniform instance counts), so what tells two of them
//! apart is only what the generator does after the draw: it rejects some, balances the
//! aliased and unaliased classes 50/50, and caps pure-class sets in the seen pool. Two
//! shares are not known in closed form, each class's share of the accepted draws and
//! each class's share of pure-class sets; [`GeneratorPrior::estimate`] counts them by
//! Monte Carlo over the generator's own sampling steps. The rest is exact: where in
//! the kept list the cap stops admitting pure-class sets, and so how many of them reach
//! the train, val and test parts.

use crate::generate::{draw_categories, draw_instances, seen_split_ranges};
use crate::{DatasetConfig, DatasetError, SplitName};
use consor_knowledge::{Knowledge, ObjectId, Split};
use consor_scene::schema::{dataset_goals, is_aliased, is_pure_class};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// Counts of one pool's Monte Carlo draws.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoolCounts {
    /// Object sets drawn.
    pub drawn: usize,
    /// Draws the generator keeps as candidates (every schema has a goal).
    pub accepted: usize,
    /// Accepted draws per class: `[unaliased, aliased]`.
    pub by_class: [usize; 2],
    /// Pure-class draws per class: `[unaliased, aliased]`.
    pub pure: [usize; 2],
}

impl PoolCounts {
    fn class_share(&self, aliased: bool) -> f64 {
        self.by_class[usize::from(aliased)] as f64 / self.accepted.max(1) as f64
    }

    fn pure_share(&self, aliased: bool) -> f64 {
        let c = usize::from(aliased);
        self.pure[c] as f64 / self.by_class[c].max(1) as f64
    }
}

/// The generator's prior over kept object multisets, per split.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GeneratorPrior {
    /// The dataset's settings.
    pub config: DatasetConfig,
    /// Seed of the Monte Carlo draws (ChaCha8, streams 100 seen and 101 unseen).
    pub seed: u64,
    /// The seen pool's draws.
    pub seen: PoolCounts,
    /// The unseen pool's draws.
    pub unseen: PoolCounts,
}

/// What the generator makes of one object multiset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetClass {
    /// Aliased (its number of containers does not reveal the schema).
    pub aliased: bool,
    /// Pure class (some schema puts each category in its own container).
    pub pure: bool,
}

impl GeneratorPrior {
    /// Counts `draws` object sets from each pool with the generator's sampling steps.
    pub fn estimate(
        knowledge: &Knowledge,
        config: &DatasetConfig,
        draws: usize,
        seed: u64,
    ) -> Result<GeneratorPrior, DatasetError> {
        let pool = |split: Split, stream: u64| -> Result<PoolCounts, DatasetError> {
            let categories = knowledge.split(split);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(stream);
            let mut counts = PoolCounts {
                drawn: 0,
                accepted: 0,
                by_class: [0; 2],
                pure: [0; 2],
            };
            for _ in 0..draws {
                let set = draw_categories(&categories, config, &mut rng);
                let objects = draw_instances(&set, config, &mut rng);
                counts.drawn += 1;
                if let Some(c) = classify(knowledge, &objects)? {
                    counts.accepted += 1;
                    counts.by_class[usize::from(c.aliased)] += 1;
                    counts.pure[usize::from(c.aliased)] += usize::from(c.pure);
                }
            }
            Ok(counts)
        };
        let seen = pool(Split::Seen, 100)?;
        let unseen = pool(Split::Unseen, 101)?;
        Ok(GeneratorPrior {
            config: config.clone(),
            seed,
            seen,
            unseen,
        })
    }

    /// The probability that a set kept for `split` is this multiset, up to a factor
    /// shared by every multiset of the same categories (0 for one it rejects).
    pub fn weight(&self, split: SplitName, class: Option<SetClass>) -> f64 {
        let Some(c) = class else {
            return 0.0;
        };
        let counts = if split.unseen() {
            &self.unseen
        } else {
            &self.seen
        };
        let class_share = counts.class_share(c.aliased);
        if class_share == 0.0 {
            return 0.0;
        }
        // Each class fills half of the split, so a set's chance is its draw chance
        // divided by its class's share, times how its purity is over- or
        // under-represented among the kept sets.
        let natural = counts.pure_share(c.aliased);
        let kept = self.kept_pure_share(split, c.aliased);
        let purity = match (c.pure, natural) {
            (true, n) if n > 0.0 => kept / n,
            (false, n) if n < 1.0 => (1.0 - kept) / (1.0 - n),
            _ => 1.0,
        };
        0.5 * purity / class_share
    }

    /// The expected share of pure-class sets among a split's kept sets of one class.
    /// Seen pool: the generator keeps sets in sampling order and admits pure ones only
    /// while fewer than the cap are kept, so the share falls along the list (exact,
    /// given the natural share). Unseen pool: no cap, the natural share.
    pub fn kept_pure_share(&self, split: SplitName, aliased: bool) -> f64 {
        if split.unseen() {
            return self.unseen.pure_share(aliased);
        }
        let p = self.seen.pure_share(aliased);
        let t = self.config.goal_scenes_per_schema;
        let (needed, cap) = (t / 2, t * 5 / 200);
        let Some(&(_, start, end)) = seen_split_ranges(needed).iter().find(|r| r.0 == split) else {
            return p;
        };
        // below[j]: probability that j pure sets are kept so far (j < cap).
        let mut below = vec![0.0; cap.max(1)];
        below[0] = 1.0;
        let mut sum = 0.0;
        for i in 0..end {
            let open: f64 = if cap == 0 { 0.0 } else { below.iter().sum() };
            if i >= start {
                sum += p * open;
            }
            for j in (0..below.len()).rev() {
                let stay = below[j] * (1.0 - p);
                let up = below[j] * p;
                below[j] = stay;
                if j + 1 < below.len() {
                    below[j + 1] += up;
                }
            }
        }
        if end > start {
            sum / (end - start) as f64
        } else {
            p
        }
    }
}

/// The generator's verdict on a multiset: rejected (`None`), or its class and purity.
pub fn classify(
    knowledge: &Knowledge,
    objects: &[ObjectId],
) -> Result<Option<SetClass>, DatasetError> {
    let Some(aliased) = is_aliased(knowledge, objects)? else {
        return Ok(None);
    };
    let goals = dataset_goals(knowledge, objects)?.expect("accepted sets have every goal");
    Ok(Some(SetClass {
        aliased,
        pure: is_pure_class(&goals, objects),
    }))
}
