//! Purpose receptacles added to household scenes (`consor_experiments::purposes`).

use consor_eval::household::Scenario;
use consor_experiments::purposes::added;
use consor_knowledge::open::{EmbeddingModel, Vocabulary};

/// One scenario from a JSON record (its lines joined: the file format is JSON lines).
fn scenario(text: &str) -> Scenario {
    let line: Vec<&str> = text.lines().map(str::trim).collect();
    consor_eval::household::read_scenarios(&line.join(" "), "test")
        .unwrap()
        .remove(0)
}

fn vocabulary() -> Vocabulary {
    Vocabulary::with_embedding(EmbeddingModel::MiniLm).unwrap()
}

#[test]
fn food_gets_a_compost_pail_and_its_rotten_twins_go_there() {
    let s = scenario(
        r#"{"id": "k", "scene": {"scene": {"fruit bowl": ["apple"], "bread box": ["bagel"], "table": ["pear", "banana", "roll"]}},
            "answer": {"pear": "fruit bowl", "banana": "fruit bowl", "roll": "bread box"}}"#,
    );
    let (copies, origins) = added(&vocabulary(), std::slice::from_ref(&s)).unwrap();
    assert_eq!(origins, [0]);
    let c = &copies[0];
    let names: Vec<&str> = c
        .scene
        .receptacles()
        .iter()
        .map(|r| r.name.as_str())
        .collect();
    assert_eq!(names, ["fruit bowl", "bread box", "compost pail"]);
    assert!(c.scene.receptacles()[2].objects.is_empty());
    assert_eq!(
        c.scene.table(),
        ["pear", "banana", "roll", "rotten pear", "rotten banana"]
    );
    // The first three answers are the scene's own; the rotten twins go to compost.
    assert_eq!(&c.answers[..3], &s.answers[..]);
    assert_eq!(
        &c.answers[3..],
        [
            vec!["compost pail".to_string()],
            vec!["compost pail".to_string()]
        ]
    );
}

#[test]
fn other_things_are_broken_or_dirty_by_turns() {
    let text = |id: &str| {
        format!(
            r#"{{"id": "{id}", "scene": {{"scene": {{"shelf": ["mug"], "drawer": ["fork"], "table": ["bowl", "spoon"]}}}},
                "answer": {{"bowl": "shelf", "spoon": "drawer"}}}}"#
        )
    };
    let scenes = [scenario(&text("a")), scenario(&text("b"))];
    let (copies, _) = added(&vocabulary(), &scenes).unwrap();
    let added_place = |c: &Scenario| c.scene.receptacles().last().unwrap().name.clone();
    assert_eq!(added_place(&copies[0]), "repair box");
    assert_eq!(copies[0].scene.table()[2], "broken bowl");
    assert_eq!(added_place(&copies[1]), "laundry bag");
    assert_eq!(copies[1].scene.table()[3], "dirty spoon");
}

#[test]
fn a_scene_that_has_the_place_already_gets_no_copy() {
    let s = scenario(
        r#"{"id": "k", "scene": {"scene": {"shelf": ["mug"], "repair box": ["broken lamp"], "table": ["bowl"]}},
            "answer": {"bowl": "shelf"}}"#,
    );
    let (copies, origins) = added(&vocabulary(), std::slice::from_ref(&s)).unwrap();
    assert!(copies.is_empty());
    assert!(origins.is_empty());
}
