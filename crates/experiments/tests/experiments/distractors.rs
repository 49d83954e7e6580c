//! Plain empty places added to household scenes (`consor_experiments::distractors`).

use consor_eval::household::Scenario;
use consor_experiments::distractors::*;

fn scenario(text: &str) -> Scenario {
    consor_eval::household::read_scenarios(text, "test")
        .unwrap()
        .remove(0)
}

#[test]
fn the_two_lists_share_no_name() {
    for f in FIT_NAMES {
        assert!(!EVALUATION_NAMES.contains(&f), "{f} is in both lists");
    }
}

#[test]
fn places_are_added_empty_with_the_table_and_answers_unchanged() {
    let s = scenario(
        r#"{"id": "k", "scene": {"scene": {"shelf": ["mug"], "sofa": ["pillow"], "table": ["cup"]}}, "answer": {"cup": "shelf"}}"#,
    );
    let out = added(std::slice::from_ref(&s), 2, &EVALUATION_NAMES).unwrap();
    let names: Vec<&str> = out[0]
        .scene
        .receptacles()
        .iter()
        .map(|r| r.name.as_str())
        .collect();
    // "sofa" is the scene's own already: the next two names are taken instead.
    assert_eq!(names, ["shelf", "sofa", "armchair", "floor"]);
    assert!(out[0].scene.receptacles()[2].objects.is_empty());
    assert_eq!(out[0].scene.table(), s.scene.table());
    assert_eq!(out[0].answers, s.answers);
}

#[test]
fn objects_sent_to_an_added_place_are_counted() {
    assert_eq!(sent_to_added(&[2, 3], &[vec![0, 2, 3], vec![1, 2]]), (2, 5));
}
