//! The broad-vocabulary generator: deterministic, every rule present, answers that
//! point at real receptacles and follow the rule, Housekeep's validation categories
//! never drawn.

use consor_dataset::{generate_open, OpenConfig, OpenRule, OpenScene};
use consor_knowledge::{Knowledge, Lexicon};
use std::collections::HashSet;

fn scenes(seed: u64, n: usize) -> Vec<OpenScene> {
    generate_open(
        Knowledge::builtin(),
        Lexicon::builtin(),
        &OpenConfig { seed, scenes: n },
    )
    .unwrap()
}

#[test]
fn open_scenes_are_reproducible_varied_and_well_formed() {
    let a = scenes(11, 240);
    let b = scenes(11, 240);
    assert_eq!(a.len(), 240);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.scene, y.scene);
        assert_eq!(x.answers, y.answers);
    }
    let c = scenes(12, 240);
    assert!(a.iter().zip(&c).any(|(x, y)| x.scene != y.scene));

    let rules: HashSet<OpenRule> = a.iter().map(|s| s.rule).collect();
    assert_eq!(rules.len(), OpenRule::ALL.len(), "{rules:?}");
    let mut names = HashSet::new();
    for s in &a {
        assert!(!s.scene.table().is_empty(), "{}", s.id);
        assert_eq!(s.answers.len(), s.scene.table().len(), "{}", s.id);
        let k = s.scene.receptacles().len();
        assert!(k >= 2, "{}", s.id);
        for answer in &s.answers {
            assert!(
                !answer.is_empty() && answer.iter().all(|&r| r < k),
                "{}",
                s.id
            );
        }
        names.extend(s.scene.objects().iter().cloned());
    }
    // A broad vocabulary, not the benchmark's 67 names.
    assert!(names.len() > 800, "{} distinct names", names.len());
}

#[test]
fn attribute_scenes_follow_their_modifier() {
    for s in scenes(5, 300)
        .iter()
        .filter(|s| s.rule == OpenRule::Attribute)
    {
        for (object, answer) in s.scene.table().iter().zip(&s.answers) {
            let word = object.split(' ').next().unwrap();
            let home = &s.scene.receptacles()[answer[0]];
            assert!(
                home.objects
                    .iter()
                    .all(|o| o.starts_with(&format!("{word} "))),
                "{}: {object} → {home:?}",
                s.id
            );
        }
    }
}

#[test]
fn housekeep_scenes_never_draw_validation_categories() {
    let held_out: HashSet<&str> = include_str!("../../../../data/housekeep-val-categories.txt")
        .lines()
        .collect();
    assert_eq!(held_out.len(), 124);
    let hk: Vec<OpenScene> = scenes(3, 300)
        .into_iter()
        .filter(|s| s.rule == OpenRule::Housekeep)
        .collect();
    assert!(!hk.is_empty());
    for s in &hk {
        for o in s.scene.objects() {
            assert!(!held_out.contains(o.as_str()), "{}: {o}", s.id);
        }
    }
}
