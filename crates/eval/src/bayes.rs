//! The Bayes bound: the best expected success rate of any method on examples made by
//! the generator, and the Bayes oracle that attains it.
//!
//! For an initial scene `x` with object multiset `M`, `d` objects on the table and `k`
//! containers, `P(schema | x) ∝ P(schema) · W(M | schema) · P(x | goal, d)`:
//! - every kept object set gets one goal per schema, so the prior is uniform;
//! - `W(M | class, utility, affordance)` is the chance that the kept set is `M` itself;
//!   `W(M | ooe)` sums that chance over every set whose instance-equalized list is `M`
//!   (one-of-everything goals are built on those lists), which is 0 unless `M` has as
//!   many instances of every category. The chances come from [`GeneratorPrior`]
//!   (rejections, the 50/50 aliasing balance, the pure-class cap);
//! - `P(x | goal, d)`: the generator moves a uniformly chosen instance to the table at
//!   each step and shuffles container ids, and every dataset goal keeps all instances
//!   of a category in one container or at most one per container, so the `d` moved
//!   instances are a uniform `d`-subset. Given a matching of containers to goal groups,
//!   a category-cluster goal (class, utility, affordance) reaches `x` in
//!   `e! · Π_c C(n_c, t_c)` of the `k! · C(n, d)` equally likely (labelling, subset)
//!   pairs (`e` empty containers, `t_c` of the `n_c` instances of `c` on the table),
//!   a one-of-everything goal in `k!` of them (one subset per labelling).
//!
//! Each goal yields one example per distance, so examples per goal need no factor.
//! The oracle completes `x` as the goal partition of largest posterior (summed over
//! schemas that give the same partition); its expected success on `x` is that
//! posterior, and the bound is its mean over the examples.

use consor_dataset::{classify, Example, GeneratorPrior, SplitName};
use consor_knowledge::{Knowledge, ObjectId};
use consor_scene::sed::matched_objects;
use consor_scene::{Partition, Scene, Schema};
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};
use std::sync::Mutex;

/// A schema's goal for the scene's objects and its posterior probability.
#[derive(Debug, Clone, PartialEq)]
pub struct SchemaPosterior {
    /// The schema.
    pub schema: Schema,
    /// Its goal partition of the scene's objects.
    pub goal: Partition,
    /// P(schema | scene).
    pub probability: f64,
}

/// The oracle's choice for one scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// The goal partition it completes the scene to.
    pub goal: Partition,
    /// Its posterior probability: the chance the completion is right.
    pub expected_success: f64,
}

/// The per-multiset part of the posterior: each schema's goal and `W(M | schema)`.
#[derive(Debug, Clone)]
struct SetPrior {
    goals: Vec<(Schema, Partition, f64)>,
}

/// The Bayes oracle for the examples of one split.
pub struct BayesOracle<'a> {
    knowledge: &'a Knowledge,
    prior: &'a GeneratorPrior,
    split: SplitName,
    cache: Mutex<HashMap<Vec<ObjectId>, SetPrior>>,
}

impl<'a> BayesOracle<'a> {
    /// The oracle of `split` under `prior`.
    pub fn new(knowledge: &'a Knowledge, prior: &'a GeneratorPrior, split: SplitName) -> Self {
        BayesOracle {
            knowledge,
            prior,
            split,
            cache: Mutex::new(HashMap::new()),
        }
    }

    fn weight(&self, objects: &[ObjectId]) -> f64 {
        match classify(self.knowledge, objects) {
            Ok(class) => self.prior.weight(self.split, class),
            Err(_) => 0.0,
        }
    }

    fn set_prior(&self, objects: &[ObjectId]) -> SetPrior {
        let mut key = objects.to_vec();
        key.sort_unstable();
        if let Some(p) = self.cache.lock().expect("cache lock").get(&key) {
            return p.clone();
        }
        let mut goals = Vec::with_capacity(4);
        let own = self.weight(&key);
        for s in Schema::ALL {
            let Some(goal) = s.goal(self.knowledge, &key).ok().flatten() else {
                continue;
            };
            let w = if s == Schema::Ooe {
                self.equalized_weight(&key, own)
            } else {
                own
            };
            goals.push((s, goal, w));
        }
        let p = SetPrior { goals };
        self.cache
            .lock()
            .expect("cache lock")
            .insert(key, p.clone());
        p
    }

    /// `W(M | schema)`: the chance that the generator keeps a set whose `schema` goal
    /// is on the list `objects`, up to a factor shared by sets of the same categories
    /// (0 where the schema has no goal for them).
    pub fn schema_weight(&self, objects: &[ObjectId], schema: Schema) -> f64 {
        self.set_prior(objects)
            .goals
            .iter()
            .find(|g| g.0 == schema)
            .map_or(0.0, |g| g.2)
    }

    /// `W(M | ooe)`: the summed chance of every set whose instance-equalized list is
    /// `M` (each of its `k` categories `1..=m` times, some `m` times: `m^k − (m−1)^k`
    /// sets). The generator treats them all alike: the clustering goals depend only on
    /// the categories, the one-of-everything goal only on `m`, and a pair of goals on
    /// different lists is never aliased, so each set has `M`'s class and purity and so
    /// its weight (the tests check this against the sets one by one).
    fn equalized_weight(&self, sorted: &[ObjectId], own: f64) -> f64 {
        let mut counts: Vec<usize> = Vec::new();
        for (i, &o) in sorted.iter().enumerate() {
            if i > 0 && sorted[i - 1] == o {
                *counts.last_mut().expect("a category counted") += 1;
            } else {
                counts.push(1);
            }
        }
        let m = counts.iter().copied().max().unwrap_or(0);
        if counts.iter().any(|&n| n != m) || m > self.prior.config.max_instances {
            return 0.0;
        }
        let k = counts.len() as i32;
        ((m as f64).powi(k) - ((m - 1) as f64).powi(k)) * own
    }

    /// P(schema | initial) for the schemas whose goal can have made `initial`, most
    /// probable first; empty when none can (not a scene of this generator). Where the
    /// prior gives every such schema weight 0, they are taken as equally likely.
    pub fn posterior(&self, initial: &Scene) -> Vec<SchemaPosterior> {
        let prior = self.set_prior(initial.objects());
        let k = initial.num_containers();
        let placed: usize = initial.containers().iter().map(Vec::len).sum();
        let empty = initial.containers().iter().filter(|c| c.is_empty()).count();
        let mut on_table: HashMap<ObjectId, usize> = HashMap::new();
        for &o in initial.table() {
            *on_table.entry(o).or_default() += 1;
        }
        let mut instances: HashMap<ObjectId, usize> = HashMap::new();
        for &o in initial.objects() {
            *instances.entry(o).or_default() += 1;
        }
        let mut kept: Vec<(Schema, Partition, f64)> = Vec::new();
        for (s, goal, w) in prior.goals {
            if goal.len() != k || matched_objects(initial.containers(), goal.groups()) != placed {
                continue;
            }
            // Ways per labelling-and-subset pair, relative to k!·C(n, d).
            let ways = if s == Schema::Ooe {
                factorial(k)
            } else {
                factorial(empty)
                    * on_table
                        .iter()
                        .map(|(o, &t)| binomial(instances[o], t))
                        .product::<f64>()
            };
            kept.push((s, goal, w * ways));
        }
        let total: f64 = kept.iter().map(|g| g.2).sum();
        let n = kept.len() as f64;
        let mut out: Vec<SchemaPosterior> = kept
            .into_iter()
            .map(|(schema, goal, w)| SchemaPosterior {
                schema,
                goal,
                probability: if total > 0.0 { w / total } else { 1.0 / n },
            })
            .collect();
        out.sort_by(|a, b| b.probability.total_cmp(&a.probability));
        out
    }

    /// The most probable goal partition (schemas giving the same partition pool their
    /// probability; ties: the first in [`Schema::ALL`] order); `None` when no schema
    /// can have made the scene.
    pub fn decide(&self, initial: &Scene) -> Option<Decision> {
        decide_from(self.posterior(initial))
    }

    /// `initial` with every table object placed by [`BayesOracle::decide`] (into
    /// container 1 when no schema fits).
    pub fn arrange(&self, initial: &Scene) -> Result<Scene, consor_scene::SceneError> {
        crate::oracle::complete(initial, self.decide(initial).map(|d| d.goal).as_ref())
    }
}

impl BayesOracle<'_> {
    /// The method's name in results and errors.
    pub fn name(&self) -> String {
        "bayes-oracle".into()
    }

    /// One predicted scene per example, with every table object placed.
    pub fn predict(&self, examples: &[Example]) -> Result<Vec<Scene>, crate::EvalError> {
        crate::oracle::predict_each("bayes-oracle", examples, |s| self.arrange(s))
    }
}

/// [`BayesOracle::decide`] on a computed posterior.
pub fn decide_from(mut posterior: Vec<SchemaPosterior>) -> Option<Decision> {
    posterior.sort_by_key(|p| Schema::ALL.iter().position(|&s| s == p.schema));
    let mut best: Option<Decision> = None;
    for p in &posterior {
        let mass: f64 = posterior
            .iter()
            .filter(|q| q.goal == p.goal)
            .map(|q| q.probability)
            .sum();
        if best.as_ref().is_none_or(|b| mass > b.expected_success) {
            best = Some(Decision {
                goal: p.goal.clone(),
                expected_success: mass,
            });
        }
    }
    best
}

/// A bound with its error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BoundValue {
    /// The expected success rate of the Bayes oracle.
    pub bound: f64,
    /// Two standard errors of a success rate measured on these examples: the Bayes
    /// oracle's own, clustered by object set (the examples of one set, and its four
    /// goals, are not independent).
    pub error: f64,
}

/// The Bayes bound of a set of examples, per schema (table order) and overall.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BayesBound {
    /// Per schema: the expected success on examples of that schema,
    /// `Σ P(s|x)·[oracle right if s] / Σ P(s|x)` over all examples.
    pub by_schema: BTreeMap<Schema, BoundValue>,
    /// Over all examples: the mean of the oracle's posterior chance of being right.
    pub overall: BoundValue,
}

/// Computes the bound of `examples`. The bound itself reads only the initial scenes;
/// the goals serve its error, the spread of the oracle's measured success.
pub fn bayes_bound(oracle: &BayesOracle, examples: &[Example]) -> BayesBound {
    struct Row<'e> {
        set: &'e str,
        schema: Schema,
        right: f64,
    }
    let mut rows = Vec::with_capacity(examples.len());
    let mut expected = 0.0;
    let mut per: BTreeMap<Schema, (f64, f64)> = BTreeMap::new();
    for e in examples {
        let posterior = oracle.posterior(&e.initial);
        let decision = decide_from(posterior.clone());
        expected += decision.as_ref().map_or(0.0, |d| d.expected_success);
        for p in &posterior {
            let cell = per.entry(p.schema).or_default();
            if decision.as_ref().is_some_and(|d| d.goal == p.goal) {
                cell.0 += p.probability;
            }
            cell.1 += p.probability;
        }
        let truth = Partition::new(e.goal.containers().to_vec());
        rows.push(Row {
            // The key without its schema: one object set's four goals together.
            set: e
                .goal_key()
                .split_once('-')
                .map_or(e.goal_key(), |(_, r)| r),
            schema: e.schema,
            right: f64::from(u8::from(decision.is_some_and(|d| d.goal == truth))),
        });
    }
    // Two cluster-robust standard errors of the mean of `right` over the rows kept.
    let error = |keep: &dyn Fn(&Row) -> bool| -> f64 {
        let kept: Vec<&Row> = rows.iter().filter(|r| keep(r)).collect();
        if kept.is_empty() {
            return 0.0;
        }
        let n = kept.len() as f64;
        let mean = kept.iter().map(|r| r.right).sum::<f64>() / n;
        // Ordered, so that the sum of squares is the same in every run.
        let mut by_set: BTreeMap<&str, f64> = BTreeMap::new();
        for r in &kept {
            *by_set.entry(r.set).or_default() += r.right - mean;
        }
        2.0 * by_set.values().map(|v| v * v).sum::<f64>().sqrt() / n
    };
    let by_schema = Schema::TABLE_ORDER
        .into_iter()
        .filter_map(|s| {
            let &(right, mass) = per.get(&s)?;
            (mass > 0.0).then(|| {
                (
                    s,
                    BoundValue {
                        bound: right / mass,
                        error: error(&|r| r.schema == s),
                    },
                )
            })
        })
        .collect();
    BayesBound {
        by_schema,
        overall: BoundValue {
            bound: expected / examples.len().max(1) as f64,
            error: error(&|_| true),
        },
    }
}

fn factorial(n: usize) -> f64 {
    (1..=n).map(|i| i as f64).product()
}

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).map(|i| (n - i) as f64 / (i + 1) as f64).product()
}
