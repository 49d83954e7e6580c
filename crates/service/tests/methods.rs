//! The method registry: every name loads the method it names, and a method loaded by
//! name places as the method itself does.

use consor_baselines::context::context_placement;
use consor_baselines::nearest_placed::nearest_placed;
use consor_knowledge::open::Vocabulary;
use consor_scene::parse_named_scene;
use consor_service::methods::{ModelChoice, METHODS};
use consor_service::{ContainerKey, Limits, Placer};

const SCENE: &str = r#"{"scene": {"drawer": ["spoon", "fork"], "shelf": ["mug", "plate"],
    "pantry": ["rice"], "table": ["knife", "bowl", "pasta"]}}"#;

#[test]
fn every_listed_name_is_the_name_of_the_method_it_loads() {
    for method in &METHODS {
        let choice = ModelChoice::parse(method.name).unwrap();
        assert_eq!(choice.name(), method.name);
        assert!(
            !method.help.is_empty(),
            "{} has no line of help",
            method.name
        );
    }
    let unknown = ModelChoice::parse("no-such-method")
        .unwrap_err()
        .to_string();
    for method in &METHODS {
        assert!(
            unknown.contains(method.name),
            "{unknown} does not list {}",
            method.name
        );
    }
}

/// The receptacle each placement of `model` chose, in table order.
fn placed_by(model: &str) -> Vec<String> {
    let placer =
        Placer::load(&ModelChoice::parse(model).unwrap(), true, Limits::default()).unwrap();
    let scene = parse_named_scene(SCENE, "test").unwrap();
    let arranged = placer.arrange(&scene, None).unwrap();
    assert!(arranged.method.starts_with(model), "{}", arranged.method);
    arranged
        .placements
        .iter()
        .map(|p| match &p.container {
            ContainerKey::Name(n) => n.clone(),
            ContainerKey::Id(i) => i.to_string(),
        })
        .collect()
}

#[test]
fn a_baseline_loaded_by_name_places_as_the_baseline_does() {
    let vocabulary = Vocabulary::new().unwrap();
    let scene = parse_named_scene(SCENE, "test").unwrap();
    let name_of = |i: usize| scene.receptacles()[i].name.clone();
    let nearest: Vec<String> = nearest_placed(&vocabulary, &scene)
        .unwrap()
        .into_iter()
        .map(|c| name_of(c.receptacle))
        .collect();
    assert_eq!(placed_by("nearest"), nearest);
    let context: Vec<String> = context_placement(&vocabulary, &scene)
        .unwrap()
        .choices
        .into_iter()
        .map(|c| name_of(c.receptacle))
        .collect();
    assert_eq!(placed_by("context"), context);
}

#[test]
fn baselines_give_no_probabilities_and_the_default_does() {
    for (model, probabilities) in [("consor-evidence", true), ("affinity", false)] {
        let placer =
            Placer::load(&ModelChoice::parse(model).unwrap(), true, Limits::default()).unwrap();
        assert_eq!(placer.gives_probabilities(), probabilities, "{model}");
        let scene = parse_named_scene(SCENE, "test").unwrap();
        let arranged = placer.arrange(&scene, None).unwrap();
        for p in &arranged.placements {
            assert_eq!(p.probability.is_some(), probabilities, "{model}: {p:?}");
        }
    }
}

#[test]
fn the_default_puts_the_kitchen_away_as_a_person_would() {
    // A person's answer, written by hand: cutlery to the drawer, dishes to the shelf,
    // pasta to the pantry.
    assert_eq!(placed_by("consor-evidence"), ["drawer", "shelf", "pantry"]);
}
