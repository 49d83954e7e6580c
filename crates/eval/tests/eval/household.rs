//! Household scenarios: reading and scoring, against hand-computed figures.

use consor_eval::household::{
    calibration, expected_calibration_error, is_household, read_scenarios, score,
};

const TWO: &str = concat!(
    r#"{"id": "a", "tags": ["category"], "rule": "never read", "scene": {"scene": {"table": ["kiwi", "milk"], "fruit bowl": ["apple"], "fridge": ["butter"]}}, "answer": {"kiwi": "fruit bowl", "milk": "fridge"}}"#,
    "\n",
    r#"{"id": "b", "tags": ["category", "attribute"], "scene": {"scene": {"table": ["red cup", "blue cup", "red pen", "mug"], "bin 1": ["red ball"], "bin 2": ["blue ball"]}}, "answer": {"red cup": "bin 1", "blue cup": ["bin 2"], "red pen": ["bin 1", "bin 2"], "mug": "bin 2"}, "unseen_categories": ["mug"]}"#,
    "\n"
);

#[test]
fn scores_are_macro_and_micro_per_tag() {
    assert!(is_household(TWO));
    assert!(!is_household(r#"{"key": "x", "initial": {}}"#));
    let s = read_scenarios(TWO, "t.jsonl").unwrap();
    assert_eq!(s.len(), 2);
    assert_eq!(s[1].answers[2], ["bin 1", "bin 2"]);
    // a: both right (1.0); b: red cup right, blue cup wrong, red pen right (either),
    // mug wrong: 2 of 4.
    let r = score(&s, &[vec![0, 1], vec![0, 0, 1, 0]]).unwrap();
    assert_eq!(r.overall.scenes, 2);
    assert_eq!(r.overall.objects, 6);
    assert!((r.overall.macro_accuracy - 0.75).abs() < 1e-12);
    assert!((r.overall.micro_accuracy - 4.0 / 6.0).abs() < 1e-12);
    let attribute = &r.per_tag["attribute"];
    assert_eq!((attribute.scenes, attribute.objects), (1, 4));
    assert!((attribute.macro_accuracy - 0.5).abs() < 1e-12);
    assert_eq!(r.per_tag["category"].scenes, 2);
    let unseen = r.unseen_categories.unwrap();
    assert_eq!((unseen.objects, unseen.micro_accuracy), (1, 0.0));
    // Wrong shapes are errors, not panics.
    assert!(score(&s, &[vec![0, 1]]).is_err());
    assert!(score(&s, &[vec![0], vec![0, 0, 1, 0]]).is_err());
    assert!(score(&s, &[vec![0, 9], vec![0, 0, 1, 0]]).is_err());
}

#[test]
fn a_table_object_without_an_answer_is_an_error_with_its_line() {
    let text = r#"{"id": "x", "scene": {"scene": {"table": ["cup"], "bin": []}}, "answer": {}}"#;
    let e = read_scenarios(text, "t.jsonl").unwrap_err().to_string();
    assert!(
        e.starts_with("t.jsonl:1:") && e.contains("no answer for table object \"cup\""),
        "{e}"
    );
}

#[test]
fn calibration_error_and_confident_accuracy_by_hand() {
    // Bin 0.9: two placements, one right: |0.5 − 0.9| × 2/5 = 0.16.
    // Bin 0.3: three placements, one right: |1/3 − 0.3| × 3/5 = 0.02.
    let pairs = [
        (0.9, true),
        (0.9, false),
        (0.3, true),
        (0.3, false),
        (0.3, false),
    ];
    assert!((expected_calibration_error(&pairs, 10) - 0.18).abs() < 1e-12);
    // Perfectly calibrated: every bin's accuracy equals its confidence.
    let good = [(1.0, true), (0.5, true), (0.5, false)];
    assert!(expected_calibration_error(&good, 10).abs() < 1e-12);

    let s = read_scenarios(TWO, "t.jsonl").unwrap();
    // a: kiwi right at 0.95, milk wrong at 0.6; b: red cup right at 0.85, blue cup
    // wrong at 0.9, red pen right at 0.4, mug right at 0.7.
    let placed = [
        vec![(0, 0.95), (0, 0.6)],
        vec![(0, 0.85), (0, 0.9), (1, 0.4), (1, 0.7)],
    ];
    let c = calibration(&s, &placed, 0.8).unwrap();
    assert_eq!((c.objects, c.kept), (6, 3));
    assert!((c.kept_accuracy - 2.0 / 3.0).abs() < 1e-12);
    assert!(calibration(&s, &placed[..1], 0.8).is_err());
}
