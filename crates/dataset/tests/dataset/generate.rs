//! The generator on a small configuration: counts, the properties docs/spec.md §4 promises,
//! reproducibility, exhaustion and both file formats.

use consor_dataset::{
    generate, load_examples, write_examples, DatasetConfig, DatasetError, Example, FileFormat,
    SplitName,
};
use consor_knowledge::{Knowledge, ObjectId, Split};
use consor_scene::schema::{dataset_goals, is_aliased, is_pure_class, uniform};
use consor_scene::{scene_edit_distance, Schema};
use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};
use std::sync::OnceLock;

fn small() -> DatasetConfig {
    DatasetConfig {
        seed: 11,
        goal_scenes_per_schema: 40,
        unseen_goal_scenes_per_schema: 8,
        ..DatasetConfig::default()
    }
}

fn dataset() -> &'static consor_dataset::GeneratedDataset {
    static D: OnceLock<consor_dataset::GeneratedDataset> = OnceLock::new();
    D.get_or_init(|| generate(Knowledge::builtin(), &small(), &mut |_| {}).unwrap())
}

fn split(s: SplitName) -> &'static [Example] {
    &dataset().splits[&s]
}

/// Goal scenes of a split: key → (schema, aliased, goal).
fn goals(s: SplitName) -> BTreeMap<String, &'static Example> {
    split(s)
        .iter()
        .map(|e| (e.goal_key().to_string(), e))
        .collect()
}

#[test]
fn counts_per_split_schema_and_class() {
    // 40 goal scenes per schema = 20 object sets per aliasing class, split 18/1/1;
    // 8 unseen = 4 per class.
    let want = [
        (SplitName::Train, 18),
        (SplitName::Val, 1),
        (SplitName::Test, 1),
        (SplitName::UnseenTest, 4),
    ];
    for (s, per_class) in want {
        let g = goals(s);
        for schema in Schema::ALL {
            for aliased in [true, false] {
                let n = g
                    .values()
                    .filter(|e| e.schema == schema && e.aliased == aliased)
                    .count();
                assert_eq!(n, per_class, "{s:?} {schema} aliased={aliased}");
            }
        }
        // Each goal scene of n objects yields exactly n examples, depth 1..=n.
        let mut per_goal: HashMap<&str, Vec<usize>> = HashMap::new();
        for e in split(s) {
            per_goal
                .entry(e.goal_key())
                .or_default()
                .push(e.edit_distance);
        }
        for (key, mut depths) in per_goal {
            let n = g[key].goal.objects().len();
            depths.sort_unstable();
            assert_eq!(depths, (1..=n).collect::<Vec<_>>(), "{key}");
        }
        let stats = &dataset().stats.splits[s.name()];
        assert_eq!(stats.total.goal_scenes, 8 * per_class);
        assert_eq!(stats.total.examples, split(s).len());
    }
}

#[test]
fn every_example_is_its_goal_with_objects_moved_to_the_table() {
    for s in SplitName::ALL {
        let mut keys = HashSet::new();
        for e in split(s) {
            assert!(keys.insert(e.key.clone()), "duplicate key {}", e.key);
            assert!(e.goal.is_arranged());
            assert_eq!(e.initial.table().len(), e.edit_distance);
            assert_eq!(
                scene_edit_distance(&e.initial, &e.goal),
                Some(e.edit_distance),
                "{}",
                e.key
            );
            // Each container of the initial scene is a sub-multiset of its goal container.
            for c in 1..=e.goal.num_containers() {
                let mut rest = e.goal.container(c).to_vec();
                for o in e.initial.container(c) {
                    let i = rest.iter().position(|x| x == o).expect("only goal objects");
                    rest.remove(i);
                }
            }
            if e.edit_distance == e.goal.objects().len() {
                assert!(e.initial.containers().iter().all(Vec::is_empty));
            }
        }
    }
}

#[test]
fn goals_follow_their_schema_and_aliasing_class() {
    let k = Knowledge::builtin();
    for s in SplitName::ALL {
        let g = goals(s);
        // The four schema scenes of one object set share its id and split.
        let mut by_set: BTreeMap<(bool, String), BTreeSet<Schema>> = BTreeMap::new();
        for (key, e) in &g {
            let id = key.rsplit('-').next().unwrap().to_string();
            by_set.entry((e.aliased, id)).or_default().insert(e.schema);
            let objects = e.goal.objects();
            let containers = e.goal.containers();
            match e.schema.threshold() {
                // Checked from the definition, not with the function that made it: the
                // containers are the connected components of "distance under the
                // threshold" (no link across containers, every container connected).
                Some(t) => {
                    let linked = |x, y| e.schema.distance(k, x, y).is_ok_and(|d: f64| d < t);
                    for (a, ca) in containers.iter().enumerate() {
                        for cb in &containers[a + 1..] {
                            for (&x, &y) in ca.iter().flat_map(|x| cb.iter().map(move |y| (x, y))) {
                                assert!(!linked(x, y), "{key}: linked across containers");
                            }
                        }
                        let mut reached = vec![false; ca.len()];
                        let mut stack = vec![0];
                        while let Some(i) = stack.pop() {
                            if std::mem::replace(&mut reached[i], true) {
                                continue;
                            }
                            stack.extend(
                                (0..ca.len()).filter(|&j| !reached[j] && linked(ca[i], ca[j])),
                            );
                        }
                        assert!(
                            reached.iter().all(|r| *r),
                            "{key}: a container is not connected"
                        );
                    }
                }
                // One of everything: every container holds each category once.
                None => {
                    let categories: BTreeSet<_> = objects.iter().collect();
                    for c in containers {
                        let here: BTreeSet<_> = c.iter().collect();
                        assert_eq!(here.len(), c.len(), "{key}: a category twice");
                        assert_eq!(here, categories, "{key}: a category missing");
                    }
                }
            }
            if e.schema == Schema::Ooe {
                assert_eq!(
                    uniform(objects).len(),
                    objects.len(),
                    "ooe lists are uniform"
                );
            } else {
                assert_eq!(is_aliased(k, objects).unwrap(), Some(e.aliased), "{key}");
            }
        }
        assert!(by_set.values().all(|schemas| schemas.len() == 4));
    }
}

#[test]
fn splits_share_no_object_set_and_cover_their_categories() {
    let k = Knowledge::builtin();
    let sets = |s: SplitName| -> HashSet<Vec<ObjectId>> {
        goals(s)
            .values()
            .map(|e| {
                let mut v = e.goal.objects().to_vec();
                v.sort_unstable();
                v.dedup();
                v
            })
            .collect()
    };
    let train = sets(SplitName::Train);
    for other in [SplitName::Val, SplitName::Test, SplitName::UnseenTest] {
        assert!(
            sets(other).is_disjoint(&train),
            "{other:?} shares an object set with train"
        );
    }
    let in_split = |s: SplitName| -> HashSet<ObjectId> { sets(s).into_iter().flatten().collect() };
    let seen: HashSet<ObjectId> = k.split(Split::Seen).into_iter().collect();
    let unseen: HashSet<ObjectId> = k.split(Split::Unseen).into_iter().collect();
    assert_eq!(
        in_split(SplitName::Train),
        seen,
        "train covers exactly the seen categories"
    );
    assert!(in_split(SplitName::Test).is_subset(&seen));
    assert_eq!(in_split(SplitName::UnseenTest), unseen);
}

#[test]
fn object_sets_have_the_published_shape() {
    for s in SplitName::ALL {
        for e in goals(s).values().filter(|e| e.schema == Schema::Class) {
            let objects = e.goal.objects();
            let mut counts: HashMap<ObjectId, usize> = HashMap::new();
            for &o in objects {
                *counts.entry(o).or_default() += 1;
            }
            assert!((4..=6).contains(&counts.len()));
            assert!(counts.values().all(|&c| (1..=4).contains(&c)));
        }
    }
    assert!(dataset().stats.max_objects <= 24);
}

#[test]
fn pure_class_sets_are_capped() {
    // Cap = int(0.05 · 40 // 2) = 1 per aliasing class for seen objects.
    let k = Knowledge::builtin();
    for aliased in [true, false] {
        let mut pure = 0;
        for s in [SplitName::Train, SplitName::Val, SplitName::Test] {
            for e in goals(s)
                .values()
                .filter(|e| e.schema == Schema::Class && e.aliased == aliased)
            {
                let goals = dataset_goals(k, e.goal.objects()).unwrap().unwrap();
                pure += usize::from(is_pure_class(&goals, e.goal.objects()));
            }
        }
        assert!(pure <= 1, "aliased={aliased}: {pure} pure-class sets");
    }
}

#[test]
fn same_seed_same_dataset_other_seed_other_dataset() {
    let again = generate(Knowledge::builtin(), &small(), &mut |_| {}).unwrap();
    assert_eq!(again.splits, dataset().splits);
    let other = DatasetConfig {
        seed: 12,
        ..small()
    };
    let other = generate(Knowledge::builtin(), &other, &mut |_| {}).unwrap();
    assert_ne!(
        other.splits[&SplitName::Train],
        dataset().splits[&SplitName::Train]
    );
}

#[test]
fn both_file_formats_round_trip_and_are_byte_reproducible() {
    let dir = tempfile::tempdir().unwrap();
    let examples = split(SplitName::Test);
    for format in [FileFormat::Consor, FileFormat::Published] {
        let a = dir.path().join(format!("a.{}", format.extension()));
        let b = dir.path().join(format!("b.{}", format.extension()));
        write_examples(&a, examples, format).unwrap();
        write_examples(&b, examples, format).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        assert_eq!(load_examples(&a).unwrap(), examples, "{format:?}");
    }
    let published = std::fs::read_to_string(dir.path().join("a.json")).unwrap();
    assert!(published.starts_with("{\n    \""), "indent 4");
    assert!(
        published.contains("\"aliased\": \"True\"") || published.contains("\"aliased\": \"False\"")
    );
}

#[test]
fn exhausted_unseen_objects_are_reported() {
    // C(10,4) + C(10,5) + C(10,6) = 672 category sets cannot give 350 of each class.
    let config = DatasetConfig {
        unseen_goal_scenes_per_schema: 700,
        ..small()
    };
    match generate(Knowledge::builtin(), &config, &mut |_| {}) {
        Err(DatasetError::Exhausted {
            pool: "unseen",
            sets: 672,
            needed: 350,
            ..
        }) => {}
        other => panic!("expected exhaustion, got {:?}", other.map(|_| ())),
    }
}

#[test]
fn bad_configurations_are_rejected() {
    for t in [0, 3, 19] {
        let config = DatasetConfig {
            goal_scenes_per_schema: t,
            ..small()
        };
        assert!(matches!(
            generate(Knowledge::builtin(), &config, &mut |_| {}),
            Err(DatasetError::Config(_))
        ));
    }
}
