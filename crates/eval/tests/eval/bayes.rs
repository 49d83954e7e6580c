//! The Bayes bound: its prior against hand computation and brute force, its
//! likelihood against a simulation of the generator, and that it bounds.

use consor_dataset::{
    classify, generate, DatasetConfig, GeneratedDataset, GeneratorPrior, PoolCounts, SplitName,
};
use consor_eval::{bayes_bound, evaluate, BayesOracle, Oracle};
use consor_knowledge::{Knowledge, ObjectId};
use consor_scene::{Scene, Schema};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::OnceLock;

fn config() -> DatasetConfig {
    DatasetConfig {
        seed: 5,
        goal_scenes_per_schema: 80,
        unseen_goal_scenes_per_schema: 40,
        ..DatasetConfig::default()
    }
}

fn data() -> &'static GeneratedDataset {
    static D: OnceLock<GeneratedDataset> = OnceLock::new();
    D.get_or_init(|| generate(Knowledge::builtin(), &config(), &mut |_| {}).unwrap())
}

fn prior() -> &'static GeneratorPrior {
    static P: OnceLock<GeneratorPrior> = OnceLock::new();
    P.get_or_init(|| GeneratorPrior::estimate(Knowledge::builtin(), &config(), 4000, 9).unwrap())
}

fn counts(pure: usize) -> PoolCounts {
    PoolCounts {
        drawn: 120,
        accepted: 100,
        by_class: [40, 60],
        pure: [pure, pure],
    }
}

#[test]
fn pure_class_cap_thins_pure_sets_along_the_kept_list() {
    // 40 goal scenes per schema: 20 kept per class, cap 1; train holds positions
    // 0..18, val 18, test 19. With half the draws pure, position i is pure only if no
    // earlier one was: 0.5 · 0.5^i.
    let prior = GeneratorPrior {
        config: DatasetConfig {
            goal_scenes_per_schema: 40,
            ..DatasetConfig::default()
        },
        seed: 0,
        seen: counts(20),
        unseen: counts(20),
    };
    // Unaliased class: 20 pure of 40.
    let val = prior.kept_pure_share(SplitName::Val, false);
    assert!((val - 0.5f64.powi(19)).abs() < 1e-15, "{val}");
    let train = prior.kept_pure_share(SplitName::Train, false);
    let by_hand: f64 = (0..18).map(|i| 0.5f64.powi(i + 1)).sum::<f64>() / 18.0;
    assert!((train - by_hand).abs() < 1e-12, "{train} vs {by_hand}");
    // No cap on the unseen pool: the natural share.
    assert_eq!(prior.kept_pure_share(SplitName::UnseenTest, false), 0.5);
    // Weights: each class fills half of a split, so a class of 40 % of the draws is
    // over-represented by 0.5 / 0.4; an unseen pure set is as frequent as drawn.
    let w = |split, aliased, pure| {
        prior.weight(split, Some(consor_dataset::SetClass { aliased, pure }))
    };
    assert!((w(SplitName::UnseenVal, false, true) - 0.5 / 0.4).abs() < 1e-12);
    assert!((w(SplitName::UnseenVal, true, false) - 0.5 / 0.6).abs() < 1e-12);
    // Aliased class: 20 pure of 60 (p = 1/3); at val's position 18 a pure set is kept
    // with chance p · (1 − p)^18, against p among the draws, in a class of 60 %.
    let p: f64 = 1.0 / 3.0;
    let kept = p * (1.0 - p).powi(18);
    assert!((prior.kept_pure_share(SplitName::Val, true) - kept).abs() < 1e-15);
    let val_pure = w(SplitName::Val, true, true);
    assert!((val_pure - 0.5 * (kept / p) / 0.6).abs() < 1e-12);
    let val_mixed = w(SplitName::Val, true, false);
    assert!((val_mixed - 0.5 * ((1.0 - kept) / (1.0 - p)) / 0.6).abs() < 1e-12);
    assert_eq!(prior.weight(SplitName::Val, None), 0.0);
}

#[test]
fn one_of_everything_weight_sums_every_set_with_that_equalized_list() {
    let k = Knowledge::builtin();
    let oracle = BayesOracle::new(k, prior(), SplitName::Train);
    let mut checked = 0;
    for e in data().splits[&SplitName::Train].iter() {
        if e.schema != Schema::Ooe || e.edit_distance != 1 {
            continue;
        }
        let mut cats: Vec<ObjectId> = e.initial.objects().to_vec();
        cats.sort_unstable();
        cats.dedup();
        let m = e.initial.objects().len() / cats.len();
        if m < 2 || checked == 6 {
            continue;
        }
        // Every count vector in 1..=m with some m, one by one.
        let mut total = 0.0;
        let mut c = vec![1usize; cats.len()];
        loop {
            if c.contains(&m) {
                let set: Vec<ObjectId> = cats
                    .iter()
                    .zip(&c)
                    .flat_map(|(&o, &n)| std::iter::repeat_n(o, n))
                    .collect();
                total += prior().weight(SplitName::Train, classify(k, &set).unwrap());
            }
            let Some(i) = c.iter().position(|&n| n < m) else {
                break;
            };
            c[..i].iter_mut().for_each(|n| *n = 1);
            c[i] += 1;
        }
        let w = oracle.schema_weight(e.initial.objects(), Schema::Ooe);
        assert!(total > 0.0);
        assert!(
            (w - total).abs() < 1e-9 * total,
            "{}: {w} vs {total}",
            e.key
        );
        checked += 1;
    }
    assert_eq!(checked, 6);
}

/// The generator's steps for one goal, written out here: container ids shuffled, then
/// `d` times a uniformly chosen placed instance to the table (from a uniformly chosen
/// container holding its category).
fn simulate(
    goal: &consor_scene::Partition,
    objects: &[ObjectId],
    d: usize,
    rng: &mut ChaCha8Rng,
) -> Scene {
    let mut ids: Vec<usize> = (1..=goal.len()).collect();
    ids.shuffle(rng);
    let scene = goal.to_scene(objects, &ids).unwrap();
    let mut containers = scene.containers().to_vec();
    let mut table = Vec::new();
    for _ in 0..d {
        let placed: Vec<ObjectId> = containers.iter().flatten().copied().collect();
        let o = *placed.choose(rng).unwrap();
        let holders: Vec<usize> = (0..containers.len())
            .filter(|&c| containers[c].contains(&o))
            .collect();
        let c = *holders.choose(rng).unwrap();
        let at = containers[c].iter().position(|&x| x == o).unwrap();
        containers[c].remove(at);
        table.push(o);
    }
    Scene::with_objects(objects.to_vec(), containers, table).unwrap()
}

/// A scene up to container labels: the posterior ratio of two schemas is the same for
/// the labelled scene and for its class of relabellings (each labelling of the scene
/// is equally likely under every schema, the generator shuffling ids uniformly).
fn canonical(s: &Scene) -> (Vec<Vec<ObjectId>>, Vec<ObjectId>) {
    let mut c = s.containers().to_vec();
    c.iter_mut().for_each(|v| v.sort_unstable());
    c.sort();
    let mut t = s.table().to_vec();
    t.sort_unstable();
    (c, t)
}

#[test]
fn likelihood_matches_a_simulation_of_the_generator() {
    // Scenes that one-of-everything and a clustering schema can both explain with
    // different goals (where their likelihood factors differ), drawn from the
    // clustering goals of small generated one-of-everything object lists: for each,
    // how often each goal's simulated removals reach the scene must be in the ratio of
    // the oracle's P(schema | scene) / W(M | schema). Two scenes with several empty
    // containers (the e! of a clustering goal), two without.
    let k = Knowledge::builtin();
    let oracle = BayesOracle::new(k, prior(), SplitName::Train);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let empty = |s: &Scene| s.containers().iter().filter(|c| c.is_empty()).count();
    let (mut with_empty, mut without) = (0, 0);
    'sets: for g in data().splits[&SplitName::Train].iter().filter(|e| {
        e.schema == Schema::Ooe && e.edit_distance == 1 && e.initial.objects().len() <= 16
    }) {
        let objects = g.initial.objects();
        let Some(ooe) = Schema::Ooe.goal(k, objects).unwrap() else {
            continue;
        };
        for s in [Schema::Class, Schema::Utility, Schema::Affordance] {
            let Some(goal) = s.goal(k, objects).unwrap() else {
                continue;
            };
            if goal.len() != ooe.len() || goal == ooe {
                continue;
            }
            for d in 2..objects.len() {
                let x = simulate(&goal, objects, d, &mut rng);
                let several = empty(&x) >= 2;
                if (several && with_empty == 2) || (!several && without == 2) {
                    continue;
                }
                let posterior = oracle.posterior(&x);
                let explained = |t: Schema| posterior.iter().find(|q| q.schema == t);
                let (Some(a), Some(b)) = (explained(Schema::Ooe), explained(s)) else {
                    continue;
                };
                let target = canonical(&x);
                let runs = 40_000;
                let hits = |goal: &consor_scene::Partition, rng: &mut ChaCha8Rng| {
                    (0..runs)
                        .filter(|_| canonical(&simulate(goal, objects, d, rng)) == target)
                        .count() as f64
                };
                let (ha, hb) = (hits(&a.goal, &mut rng), hits(&b.goal, &mut rng));
                if ha < 200.0 || hb < 200.0 {
                    continue;
                }
                let likelihood = |p: &consor_eval::bayes::SchemaPosterior| {
                    p.probability / oracle.schema_weight(objects, p.schema)
                };
                let predicted = (likelihood(a) / likelihood(b)).ln();
                let simulated = (ha / hb).ln();
                // Four standard errors of a log ratio of two counts.
                let tolerance = 4.0 * (1.0 / ha + 1.0 / hb).sqrt();
                assert!(
                    (predicted - simulated).abs() < tolerance,
                    "{target:?}: ooe/{s} likelihood ratio {:.3}, simulated {:.3} ({ha} and {hb} hits)",
                    predicted.exp(),
                    simulated.exp()
                );
                if several {
                    with_empty += 1;
                } else {
                    without += 1;
                }
                if with_empty == 2 && without == 2 {
                    break 'sets;
                }
            }
        }
    }
    assert_eq!(
        (with_empty, without),
        (2, 2),
        "enough scenes both schemas explain"
    );
}

#[test]
fn bayes_oracle_scores_its_bound_and_no_worse_than_the_uniform_prior_oracle() {
    let k = Knowledge::builtin();
    for split in [
        SplitName::Train,
        SplitName::UnseenTest,
        SplitName::UnseenVal,
    ] {
        let examples = &data().splits[&split];
        let oracle = BayesOracle::new(k, prior(), split);
        let bound = bayes_bound(&oracle, examples);
        let bayes = evaluate(
            k,
            &oracle.name(),
            examples,
            &oracle.predict(examples).unwrap(),
        )
        .unwrap();
        let uniform_oracle = Oracle::new(k);
        let uniform = evaluate(
            k,
            &uniform_oracle.name(),
            examples,
            &uniform_oracle.predict(examples).unwrap(),
        )
        .unwrap();
        let o = bound.overall;
        assert!(
            o.error > 0.0 && o.error < 0.05,
            "{split:?}: error {}",
            o.error
        );
        assert!(
            (bayes.overall.success_rate - o.bound).abs() <= o.error,
            "{split:?}: measured {} vs bound {} ± {}",
            bayes.overall.success_rate,
            o.bound,
            o.error
        );
        assert!(
            uniform.overall.success_rate <= o.bound + o.error,
            "{split:?}: uniform-prior oracle {} above the bound {} ± {}",
            uniform.overall.success_rate,
            o.bound,
            o.error
        );
        for (s, b) in &bound.by_schema {
            let measured = bayes.by_schema[s].success_rate;
            assert!(
                (measured - b.bound).abs() <= b.error.max(0.01),
                "{split:?} {s}: measured {measured} vs bound {} ± {}",
                b.bound,
                b.error
            );
        }
    }
}

#[test]
fn unseen_val_shares_no_object_multiset_with_unseen_test() {
    let multisets = |split| -> std::collections::HashSet<Vec<ObjectId>> {
        data().splits[&split]
            .iter()
            .map(|e| {
                let mut c = e.initial.objects().to_vec();
                c.sort_unstable();
                c
            })
            .collect()
    };
    let (val, test) = (
        multisets(SplitName::UnseenVal),
        multisets(SplitName::UnseenTest),
    );
    // 20 goal scenes per schema and split, ooe lists included.
    assert!(
        val.len() >= 60 && test.len() >= 60,
        "{} {}",
        val.len(),
        test.len()
    );
    assert!(val.is_disjoint(&test));
    let unseen = Knowledge::builtin().split(consor_knowledge::Split::Unseen);
    assert!(val.iter().flatten().all(|o| unseen.contains(o)));
}
