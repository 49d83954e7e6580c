//! Success rate and M_NSED on hand-computed outcomes.

use consor_eval::{Metrics, Outcome, Report};
use consor_scene::Schema;

fn o(schema: Schema, sed: Option<usize>) -> Outcome {
    Outcome { schema, sed }
}

#[test]
fn success_rate_and_nsed() {
    let outcomes = [
        o(Schema::Class, Some(0)),
        o(Schema::Class, Some(0)),
        o(Schema::Class, Some(1)),
        o(Schema::Class, Some(3)),
        o(Schema::Ooe, Some(0)),
        o(Schema::Ooe, None),
    ];
    let r = Report::of(&outcomes);
    let class = &r.by_schema[&Schema::Class];
    assert_eq!(class.n, 4);
    assert_eq!(class.success_rate, 0.5);
    assert_eq!(class.nsed_mean, Some(2.0));
    assert_eq!(class.nsed_sd, Some(1.0)); // population SD of {1, 3}
    let ooe = &r.by_schema[&Schema::Ooe];
    assert_eq!(
        (ooe.n, ooe.success_rate, ooe.nsed_mean, ooe.infinite),
        (2, 0.5, None, 1)
    );
    assert!(!r.by_schema.contains_key(&Schema::Utility));
    assert_eq!(r.overall.n, 6);
    assert_eq!(r.overall.success_rate, 0.5);
    assert_eq!(r.overall.nsed_mean, Some(2.0));
}

#[test]
fn empty_and_perfect_groups() {
    let empty = Metrics::of(&[]);
    assert_eq!(
        (empty.n, empty.success_rate, empty.nsed_mean),
        (0, 0.0, None)
    );
    let perfect = Metrics::of(&[o(Schema::Utility, Some(0))]);
    assert_eq!((perfect.success_rate, perfect.nsed_sd), (1.0, None));
}

#[test]
fn report_serialises_by_schema_name() {
    let r = Report::of(&[o(Schema::Affordance, Some(2))]);
    let v = serde_json::to_value(&r).unwrap();
    assert_eq!(v["by_schema"]["affordance"]["n"], 1);
    assert_eq!(v["by_schema"]["affordance"]["nsed_mean"], 2.0);
    assert_eq!(v["overall"]["success_rate"], 0.0);
}

mod ceiling {
    use consor_eval::{ceiling, consistent_schemas, example_ceiling};
    use consor_knowledge::Knowledge;
    use consor_scene::{parse_scene, Schema};

    fn k() -> &'static Knowledge {
        Knowledge::builtin()
    }

    #[test]
    fn all_containers_empty_leaves_the_schemas_apart() {
        // Book Newspaper Cloth Towel Pen: class, utility and affordance give 4, 4 and 3
        // containers (see `consor schemas`), ooe 1. With 4 empty containers, class and
        // utility are both consistent and differ: the ceiling is 1/2.
        let s = parse_scene(
            r#"{"scene": {"1": [], "2": [], "3": [], "4": [],
                "table": ["Book", "Newspaper", "Cloth", "Towel", "Pen"]}}"#,
            "t",
        )
        .unwrap();
        let kept: Vec<Schema> = consistent_schemas(k(), &s)
            .into_iter()
            .map(|(s, _)| s)
            .collect();
        assert_eq!(kept, [Schema::Class, Schema::Utility]);
        assert_eq!(example_ceiling(k(), &s), 0.5);
    }

    #[test]
    fn placed_objects_decide() {
        // Book with Newspaper is utility only (class keeps them apart).
        let s = parse_scene(
            r#"{"scene": {"1": ["Book", "Newspaper"], "2": [], "3": [], "4": [],
                "table": ["Cloth", "Towel", "Pen"]}}"#,
            "t",
        )
        .unwrap();
        let kept: Vec<Schema> = consistent_schemas(k(), &s)
            .into_iter()
            .map(|(s, _)| s)
            .collect();
        assert_eq!(kept, [Schema::Utility]);
        assert_eq!(example_ceiling(k(), &s), 1.0);
        // Schemas that agree count as one answer.
        let agree = parse_scene(
            r#"{"scene": {"1": [], "2": [], "table": ["Apple", "Potato", "Cup", "Bowl"]}}"#,
            "t",
        )
        .unwrap();
        assert_eq!(consistent_schemas(k(), &agree).len(), 3);
        assert_eq!(example_ceiling(k(), &agree), 1.0);
        assert_eq!(ceiling(k(), [&s, &agree, &agree]), 1.0);
    }
}
