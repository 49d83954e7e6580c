//! The no-learning placements on hand-made scenes.

use consor_baselines::context::{context_placement, Similarity};
use consor_baselines::nearest_placed::nearest_placed;
use consor_knowledge::open::Vocabulary;
use consor_scene::parse_named_scene;

#[test]
fn nearest_placed_object_decides() {
    let v = Vocabulary::new().unwrap();
    let s = parse_named_scene(
        r#"{"scene": {"table": ["teaspoon", "cheddar"], "drawer": ["soup spoon"], "fridge": ["cheese slices"], "pantry": []}}"#,
        "s",
    )
    .unwrap();
    let c = nearest_placed(&v, &s).unwrap();
    assert_eq!(
        (c[0].receptacle, c[0].because.as_deref()),
        (0, Some("soup spoon"))
    );
    assert_eq!(
        (c[1].receptacle, c[1].because.as_deref()),
        (1, Some("cheese slices"))
    );
    assert!(c
        .iter()
        .all(|x| x.runner_up.is_some_and(|(_, s)| s <= x.score)));
}

#[test]
fn an_empty_named_receptacle_competes_by_its_name() {
    let v = Vocabulary::new().unwrap();
    let s = parse_named_scene(
        r#"{"scene": {"table": ["socks"], "sock drawer": [], "spice rack": []}}"#,
        "s",
    )
    .unwrap();
    let c = nearest_placed(&v, &s).unwrap();
    assert_eq!((c[0].receptacle, c[0].because.as_deref()), (0, None));
}

#[test]
fn the_context_baseline_follows_a_colour_rule_when_the_placed_objects_show_it() {
    let v = Vocabulary::new().unwrap();
    // Placed by colour, against the kind of thing: words, not meaning, explain the bins.
    let s = parse_named_scene(
        r#"{"scene": {"table": ["red ladle", "green platter"],
                       "left bin": ["red mug", "red plate", "red bowl"],
                       "right bin": ["green spoon", "green fork", "green knife"]}}"#,
        "s",
    )
    .unwrap();
    let c = context_placement(&v, &s).unwrap();
    assert_ne!(c.similarity, Similarity::Embedding);
    let receptacles: Vec<usize> = c.choices.iter().map(|x| x.receptacle).collect();
    assert_eq!(receptacles, [0, 1]);
    assert_eq!(c.coherence.1, 6);
}

#[test]
fn receptacle_names_carry_the_crowd_votes() {
    use consor_baselines::receptacle_affinity::{affinity_placement, ReceptacleAffinity};
    let v = Vocabulary::new().unwrap();
    let a = ReceptacleAffinity::builtin(&v).unwrap();
    assert_eq!(
        a.parse_receptacle("kitchen 0 counter 3"),
        Some((Some("kitchen".to_string()), "counter".to_string()))
    );
    assert_eq!(
        a.parse_receptacle("None counter"),
        Some((None, "counter".to_string()))
    );
    assert_eq!(
        a.parse_receptacle("living room 0 sofa chair 2"),
        Some((Some("living room".to_string()), "sofa chair".to_string()))
    );
    assert_eq!(a.parse_receptacle("top drawer"), None);
    assert_eq!(a.parse_receptacle("kitchen 0 spaceship"), None);
    // The crowd put chocolate milk pods in the kitchen fridge (4 of 10) more than on a
    // bed (2 of 10; data/housekeep-votes.json), and so do its food-like neighbours.
    let e = v.embed(&["chocolate milk pods"]).unwrap();
    let fridge = a.affinity(&e[0], "kitchen 0 fridge", None).unwrap();
    let bed = a.affinity(&e[0], "bedroom 2 bed", None).unwrap();
    assert!((0.0..=1.0).contains(&fridge) && (0.0..=1.0).contains(&bed));
    assert!(fridge > bed, "fridge {fridge}, bed {bed}");
    let s = parse_named_scene(
        r#"{"scene": {"table": ["chocolate milk pods"], "bedroom 2 bed": [], "kitchen 0 fridge": []}}"#,
        "s",
    )
    .unwrap();
    assert_eq!(affinity_placement(&v, &a, &s, 1.0, false).unwrap(), [1]);
    // Left out, its category no longer votes and the answer comes from its neighbours.
    let without = a
        .affinity(&e[0], "kitchen 0 fridge", Some("chocolate milk pods"))
        .unwrap();
    assert!((0.0..=1.0).contains(&without));
}

#[test]
fn the_housekeep_categories_ship_with_their_embeddings() {
    use consor_baselines::receptacle_affinity::housekeep_categories;
    let categories = housekeep_categories().unwrap();
    assert_eq!(categories.len(), 137);
    let vocabulary = Vocabulary::new().unwrap();
    let shipped = consor_knowledge::open::shipped_embeddings(vocabulary.model(), &categories)
        .expect(
            "the shipped anchor embeddings lack the Housekeep categories: rerun \
             tools/convert-minilm's embed-anchors",
        );
    let refs: Vec<&str> = categories.iter().map(String::as_str).collect();
    let fresh = vocabulary.embed(&refs).unwrap();
    for ((c, a), b) in categories.iter().zip(&shipped).zip(&fresh) {
        let cos = consor_embed::cosine(a, b);
        assert!(cos >= 0.9999, "{c}: cosine {cos}");
    }
}
