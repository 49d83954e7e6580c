//! The reasons given with placements, on hand-made scenes whose answers a person knows.

use consor_knowledge::open::Vocabulary;
use consor_scene::parse_named_scene;
use consor_service::explain::{principle, question, Evidence};
use consor_service::{Limits, ModelChoice, Placer};

fn explain(scene: &str, receptacle: usize) -> (Vec<String>, String) {
    let vocabulary = Vocabulary::new().unwrap();
    let scene = parse_named_scene(scene, "test").unwrap();
    let evidence = Evidence::new(&vocabulary, &scene).unwrap();
    let because = evidence.because(0, receptacle);
    let why = principle(&vocabulary, &evidence, 0, &because).unwrap();
    (because, why)
}

#[test]
fn a_shared_word_is_the_principle() {
    let (because, why) = explain(
        r#"{"scene": {"red": ["red scarf", "red pen"], "blue": ["blue hat"], "table": ["red mug"]}}"#,
        0,
    );
    assert!(because.iter().all(|b| b.starts_with("red ")), "{because:?}");
    assert_eq!(why, "things that say \u{201c}red\u{201d}");
}

#[test]
fn a_common_wordnet_hypernym_is_the_principle() {
    let (because, why) = explain(
        r#"{"scene": {"fridge": ["mozzarella"], "drawer": ["fork"], "table": ["cheddar cheese"]}}"#,
        0,
    );
    assert_eq!(because, ["mozzarella"]);
    assert_eq!(why, "kinds of cheese (WordNet)");
}

#[test]
fn an_empty_receptacle_names_nothing_and_questions_say_so() {
    let vocabulary = Vocabulary::new().unwrap();
    let scene = parse_named_scene(
        r#"{"scene": {"pantry": ["rice"], "box": [], "table": ["stapler"]}}"#,
        "test",
    )
    .unwrap();
    let evidence = Evidence::new(&vocabulary, &scene).unwrap();
    assert!(evidence.because(0, 1).is_empty());
    assert_eq!(
        principle(&vocabulary, &evidence, 0, &[]).unwrap(),
        "starts a group of its own: nothing placed is like it"
    );
    assert_eq!(
        question(&evidence, 0, &[0, 1]),
        "Should the stapler go with the rice (pantry) or in the empty box?"
    );
}

#[test]
fn placements_and_questions_partition_the_table() {
    let placer = Placer::load(&ModelChoice::open(None), true, Limits::default()).unwrap();
    let scene = parse_named_scene(
        r#"{"scene": {"pantry": ["rice", "pasta"], "top drawer": ["fork"], "table": ["flour", "spoon", "lentils", "stapler"]}}"#,
        "test",
    )
    .unwrap();
    let all = placer.arrange(&scene, None).unwrap();
    assert_eq!(all.placements.len(), 4);
    let threshold = {
        let mut p: Vec<f64> = all
            .placements
            .iter()
            .map(|p| p.probability.unwrap())
            .collect();
        p.sort_by(f64::total_cmp);
        (p[1] + p[2]) / 2.0
    };
    let some = placer.arrange(&scene, Some(threshold)).unwrap();
    assert_eq!(some.placements.len(), 2);
    assert_eq!(some.ask.len(), 2);
    for q in &some.ask {
        assert!(q.probability < threshold);
        assert!(some.scene.table().contains(&q.object));
    }
    for p in &some.placements {
        assert!(p.probability.unwrap() >= threshold);
        // The same placement as without questions.
        assert!(all.placements.contains(p));
    }
    assert_eq!(some.scene.objects(), scene.objects());
    // Over the limits: refused, naming the limit.
    let tight = Placer::load(
        &ModelChoice::open(None),
        true,
        Limits {
            max_objects: 6,
            max_receptacles: 2,
        },
    )
    .unwrap();
    let e = tight.arrange(&scene, None).unwrap_err();
    assert!(e.is_input() && e.to_string().contains("7 objects"), "{e}");
}
