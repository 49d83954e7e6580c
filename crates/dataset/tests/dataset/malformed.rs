//! A corpus of malformed dataset files in both formats: each must be rejected with
//! `DatasetError::Parse` naming the file, the line and column of the problem, and what
//! is wrong. Plus hand-written valid files in both formats that must read as expected.

use consor_dataset::{
    detect_format, load_examples, parse_examples, write_examples, DatasetError, Example, FileFormat,
};
use consor_knowledge::{Knowledge, ObjectId};
use consor_scene::{Scene, Schema};
use std::path::Path;

// ------------------------------------------------------------------ building blocks

/// Bowl in 1, Apple in 2, Cup on the table.
const INITIAL: &str = r#"{"objects": ["Bowl", "Cup", "Apple"], "scene": {"1": ["Bowl"], "2": ["Apple"], "table": ["Cup"]}}"#;
/// Cup put with the Bowl: one move from INITIAL.
const GOAL: &str = r#"{"scene": {"1": ["Bowl", "Cup"], "2": ["Apple"]}}"#;
/// The Cup still on the table.
const GOAL_WITH_TABLE: &str = r#"{"scene": {"1": ["Bowl"], "2": ["Apple"], "table": ["Cup"]}}"#;
/// A Pen instead of the Cup.
const GOAL_OTHER_OBJECTS: &str = r#"{"scene": {"1": ["Bowl", "Pen"], "2": ["Apple"]}}"#;
/// Three containers.
const GOAL_THREE_CONTAINERS: &str = r#"{"scene": {"1": ["Bowl"], "2": ["Apple"], "3": ["Cup"]}}"#;
/// Not a scene: no containers (found once the scene object is read).
const NO_CONTAINERS: &str = r#"{"scene": {"table": ["Bowl", "Cup", "Apple"]}}"#;

/// One consor-format record on one line.
fn record(key: &str, schema: &str, edit_distance: &str, initial: &str, goal: &str) -> String {
    format!(
        r#"{{"key": "{key}", "schema": "{schema}", "aliased": false, "edit_distance": {edit_distance}, "initial": {initial}, "goal": {goal}}}"#
    )
}

fn good(key: &str) -> String {
    record(key, "class", "1", INITIAL, GOAL)
}

/// 1-based column of the last character of the first `needle` in line `line` of `text`.
fn col_end(text: &str, line: usize, needle: &str) -> usize {
    let l = text
        .lines()
        .nth(line - 1)
        .unwrap_or_else(|| panic!("no line {line}"));
    let at = l
        .find(needle)
        .unwrap_or_else(|| panic!("{needle:?} not in line {line}: {l}"));
    l[..at + needle.len()].chars().count()
}

/// 1-based column of the first character of `needle` in line `line`.
fn col_start(text: &str, line: usize, needle: &str) -> usize {
    col_end(text, line, needle) - needle.chars().count() + 1
}

/// Number of the first line of `text` containing `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    1 + text
        .lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("{needle:?} not in the text"))
}

/// A hand-written file in the published layout (indent 4, container keys "2", "1",
/// "table" in that order, aliased as "True"/"False", a display name in one list).
const PUBLISHED: &str = r#"{
    "class-aliased-id7.dist1": {
        "objects": [
            "Bowl",
            "Cup",
            "Apple"
        ],
        "initial": {
            "objects": [
                "Bowl",
                "Cup",
                "Apple"
            ],
            "scene": {
                "2": [
                    "Apple"
                ],
                "1": [
                    "Bowl"
                ],
                "table": [
                    "Cup"
                ]
            }
        },
        "goal": {
            "objects": [
                "Bowl",
                "Cup",
                "Apple"
            ],
            "scene": {
                "2": [
                    "Apple"
                ],
                "1": [
                    "Bowl",
                    "Cup"
                ],
                "table": []
            }
        },
        "edit_distance": 1,
        "rule": "class",
        "aliased": "True"
    },
    "utility-unaliased-id3.dist2": {
        "objects": [
            "Soap Dispenser",
            "Towel",
            "Book",
            "Pen"
        ],
        "initial": {
            "objects": [
                "SoapBottle",
                "Towel",
                "Book",
                "Pen"
            ],
            "scene": {
                "table": [
                    "Towel",
                    "Pen"
                ],
                "2": [
                    "Book"
                ],
                "1": [
                    "SoapBottle"
                ]
            }
        },
        "goal": {
            "objects": [
                "SoapBottle",
                "Towel",
                "Book",
                "Pen"
            ],
            "scene": {
                "table": [],
                "2": [
                    "Book",
                    "Pen"
                ],
                "1": [
                    "SoapBottle",
                    "Towel"
                ]
            }
        },
        "edit_distance": 2,
        "rule": "utility",
        "aliased": "False"
    }
}
"#;

/// PUBLISHED with the first occurrence of `from` replaced.
fn published_with(from: &str, to: &str) -> String {
    assert!(PUBLISHED.contains(from), "{from:?} not in PUBLISHED");
    PUBLISHED.replacen(from, to, 1)
}

// ------------------------------------------------------------------ the corpus

struct Case {
    name: &'static str,
    text: String,
    format: FileFormat,
    line: usize,
    /// `None` where no column is meaningful yet (see the ignored tests below).
    column: Option<usize>,
    message: String,
}

fn jsonl(
    name: &'static str,
    text: String,
    line: usize,
    column: Option<usize>,
    message: &str,
) -> Case {
    Case {
        name,
        text,
        format: FileFormat::Consor,
        line,
        column,
        message: message.to_string(),
    }
}

fn published(
    name: &'static str,
    text: String,
    line: usize,
    column: Option<usize>,
    message: &str,
) -> Case {
    Case {
        name,
        text,
        format: FileFormat::Published,
        line,
        column,
        message: message.to_string(),
    }
}

fn cases() -> Vec<Case> {
    let mut v = Vec::new();

    // --- consor's JSON Lines ---
    let t = format!(
        "{}\n{}\n{{\"key\": \"c\", \"schema\": \n",
        good("a"),
        good("b")
    );
    let c = t.lines().nth(2).unwrap().len();
    v.push(jsonl(
        "jsonl_truncated_third_line",
        t,
        3,
        Some(c),
        "EOF while parsing a value",
    ));

    let t = format!(
        "{}\n{}\n{}\n",
        good("a"),
        good("b"),
        record("c", "class", "1", INITIAL, GOAL) + "x"
    );
    let c = t.lines().nth(2).unwrap().len();
    v.push(jsonl(
        "jsonl_trailing_garbage_third_line",
        t,
        3,
        Some(c),
        "trailing characters",
    ));

    let bad = record(
        "c",
        "class",
        "1",
        INITIAL,
        &GOAL.replace("\"Cup\"", "\"Cupp\""),
    );
    let t = format!("{}\n{}\n{bad}\n", good("a"), good("b"));
    // reported at the closing quote of "Cupp"
    let c = col_end(&t, 3, "\"Cupp\"");
    v.push(jsonl(
        "jsonl_unknown_object_third_line",
        t,
        3,
        Some(c),
        "unknown object 'Cupp'; did you mean Cup",
    ));

    // blank lines count: the bad record is on line 5
    let t = format!("{}\n\n   \n{}\n{{\"key\": 3}}\n", good("a"), good("b"));
    let c = col_end(&t, 5, "3");
    v.push(jsonl(
        "jsonl_blank_lines_are_counted",
        t,
        5,
        Some(c),
        "invalid type: integer `3`, expected a string",
    ));

    let t = format!(
        "{}\n{}\n",
        good("a"),
        good("b").replace("\"aliased\"", "\"colour\": 1, \"aliased\"")
    );
    let c = col_end(&t, 2, "\"colour\"");
    v.push(jsonl("jsonl_unknown_field", t, 2, Some(c), "unknown field `colour`, expected one of `key`, `schema`, `aliased`, `edit_distance`, `initial`, `goal`"));

    let t = format!("{}\n", record("a", "colour", "1", INITIAL, GOAL));
    let c = col_end(&t, 1, "\"colour\"");
    v.push(jsonl(
        "jsonl_unknown_schema_colour",
        t,
        1,
        Some(c),
        "unknown schema 'colour': expected class, utility, affordance or ooe",
    ));

    let t = format!(
        "{}\n",
        good("a").replace("\"aliased\": false", "\"aliased\": \"True\"")
    );
    let c = col_end(&t, 1, "\"True\"");
    v.push(jsonl(
        "jsonl_aliased_as_text",
        t,
        1,
        Some(c),
        "invalid type: string \"True\", expected a boolean",
    ));

    let t = format!("{}\n", record("a", "class", "-1", INITIAL, GOAL));
    let c = col_end(&t, 1, "-1");
    v.push(jsonl(
        "jsonl_negative_edit_distance",
        t,
        1,
        Some(c),
        "invalid value: integer `-1`",
    ));

    let t = format!(
        "{}\n",
        good("a").replace(&format!(", \"goal\": {GOAL}"), "")
    );
    let c = t.trim_end().len();
    v.push(jsonl(
        "jsonl_missing_goal",
        t,
        1,
        Some(c),
        "missing field `goal`",
    ));

    let t = format!("{}\n", record("a", "class", "1", NO_CONTAINERS, GOAL));
    // the initial scene ends just before `, "goal"`
    let c = col_start(&t, 1, ", \"goal\"") - 1;
    v.push(jsonl(
        "jsonl_initial_without_containers",
        t,
        1,
        Some(c),
        "scene has no containers",
    ));

    let t = format!("{}\n{}\n{}\n", good("a"), good("b"), good("a"));
    v.push(jsonl(
        "jsonl_duplicate_key",
        t,
        3,
        Some(1),
        r#"example key "a" appears twice"#,
    ));

    v.push(jsonl(
        "jsonl_empty_file",
        String::new(),
        1,
        Some(1),
        "the file holds no examples",
    ));
    v.push(jsonl(
        "jsonl_blank_file",
        "\n  \n\t\n".to_string(),
        1,
        Some(1),
        "the file holds no examples",
    ));
    v.push(jsonl(
        "jsonl_byte_order_mark",
        format!("\u{feff}{}\n", good("a")),
        1,
        Some(1),
        "expected value",
    ));

    // found after the whole record is read: no column yet (see
    // jsonl_record_level_errors_have_a_column)
    let t = format!(
        "{}\n{}\n",
        good("a"),
        record("b", "class", "0", INITIAL, GOAL_WITH_TABLE)
    );
    v.push(jsonl(
        "jsonl_goal_with_objects_on_the_table",
        t,
        2,
        None,
        "the goal scene has 1 object on the table",
    ));

    let t = format!(
        "{}\n",
        record("a", "class", "1", INITIAL, GOAL_OTHER_OBJECTS)
    );
    v.push(jsonl(
        "jsonl_initial_and_goal_hold_different_objects",
        t,
        1,
        None,
        "the initial and goal scenes hold different objects",
    ));

    let t = format!(
        "{}\n",
        record("a", "class", "1", INITIAL, GOAL_THREE_CONTAINERS)
    );
    v.push(jsonl(
        "jsonl_different_container_counts",
        t,
        1,
        None,
        "the initial scene has 2 containers, the goal 3",
    ));

    let t = format!(
        "{}\n{}\n{}\n",
        good("a"),
        good("b"),
        record("c", "class", "2", INITIAL, GOAL)
    );
    v.push(jsonl(
        "jsonl_wrong_edit_distance",
        t,
        3,
        None,
        "edit_distance is 2 but the scenes are 1 move apart",
    ));

    let t = format!("{}\n", record("a", "class", "0", INITIAL, INITIAL));
    v.push(jsonl(
        "jsonl_goal_is_the_initial_scene",
        t,
        1,
        None,
        "the goal scene has 1 object on the table",
    ));

    // --- the published format ---
    let t = published_with("\"aliased\": \"True\"", "\"aliased\": \"Maybe\"");
    // reported at the closing quote of the flag, on the flag's line (45)
    v.push(published(
        "published_aliased_maybe",
        t,
        45,
        Some(26),
        "aliased must be \"True\" or \"False\", not \"Maybe\"",
    ));

    // the example's objects list names a Pen instead of the Apple: reported just after
    // the example's closing brace (line 46, col 5)
    let t = published_with(
        "\"Cup\",\n            \"Apple\"",
        "\"Cup\",\n            \"Pen\"",
    );
    v.push(published(
        "published_objects_list_differs",
        t,
        46,
        Some(5),
        r#"example "class-aliased-id7.dist1": its objects list differs from the objects of its scenes"#,
    ));

    let t = published_with("\"Cup\",\n            \"Apple\"\n", "\"Cup\"\n");
    v.push(published(
        "published_objects_list_too_short",
        t,
        45,
        Some(5),
        "its objects list differs",
    ));

    let t = format!("[\n{PUBLISHED}]");
    // serde_json points one before the `[` (its column 0); positions are 1-based
    v.push(published(
        "published_top_level_array",
        t,
        1,
        Some(1),
        "invalid type: sequence, expected a JSON object mapping example keys to examples",
    ));

    v.push(published(
        "published_top_level_string",
        "\"examples\"".to_string(),
        1,
        Some(10),
        "invalid type: string \"examples\"",
    ));
    v.push(published(
        "published_empty_file",
        String::new(),
        1,
        Some(1),
        "EOF while parsing a value",
    ));

    let t = published_with("\"rule\": \"class\"", "\"rule\": \"colour\"");
    let c = col_end(&t, 44, "\"colour\"");
    v.push(published(
        "published_unknown_rule",
        t,
        44,
        Some(c),
        "unknown schema 'colour'",
    ));

    let t = published_with(
        "\"rule\": \"class\",",
        "\"rule\": \"class\",\n        \"colour\": 1,",
    );
    let c = col_end(&t, 45, "\"colour\"");
    v.push(published(
        "published_unknown_field",
        t,
        45,
        Some(c),
        "unknown field `colour`",
    ));

    let t = published_with("        \"rule\": \"class\",\n", "");
    // the example's closing brace, now on line 45
    v.push(published(
        "published_missing_rule",
        t,
        45,
        Some(5),
        "missing field `rule`",
    ));

    let t = published_with("utility-unaliased-id3.dist2", "class-aliased-id7.dist1");
    // found after the second example is read; serde_json has reached the file's
    // closing brace (line 97)
    v.push(published(
        "published_duplicate_key",
        t,
        97,
        Some(1),
        r#"example key "class-aliased-id7.dist1" appears twice"#,
    ));

    let t = published_with("\"edit_distance\": 1", "\"edit_distance\": 3");
    v.push(published(
        "published_wrong_edit_distance",
        t,
        46,
        Some(5),
        r#"example "class-aliased-id7.dist1": edit_distance is 3 but the scenes are 1 move apart"#,
    ));

    // the goal's "table": [] of the first example holds the Cup instead of container 1
    let t = published_with(
        "\"Bowl\",\n                    \"Cup\"\n                ],\n                \"table\": []",
        "\"Bowl\"\n                ],\n                \"table\": [\"Cup\"]",
    );
    v.push(published(
        "published_goal_with_objects_on_the_table",
        t,
        45,
        Some(5),
        r#"example "class-aliased-id7.dist1": the goal scene has 1 object on the table"#,
    ));

    // the first example's goal gets a third container
    let t = published_with(
        "                \"table\": []\n",
        "                \"3\": [],\n                \"table\": []\n",
    );
    v.push(published(
        "published_different_container_counts",
        t,
        47,
        Some(5),
        "the initial scene has 2 containers, the goal 3",
    ));

    // a scene-level error inside the file is placed just after the scene: the initial
    // scene's closing brace, line 25, moves up to line 23 (col 9)
    let t = published_with(
        "\"1\": [\n                    \"Bowl\"\n                ],",
        "\"1\": [],",
    );
    v.push(published(
        "published_initial_scene_objects_mismatch",
        t,
        23,
        Some(9),
        "the scene's objects list has 1 × Bowl but the containers and table hold 0",
    ));

    v.push(published(
        "published_trailing_comma",
        published_with(
            "\"aliased\": \"False\"\n    }\n",
            "\"aliased\": \"False\"\n    },\n",
        ),
        97,
        Some(1),
        "trailing comma",
    ));

    v
}

#[test]
fn malformed_dataset_files_are_rejected_with_position_and_message() {
    let cases = cases();
    let mut failures = Vec::new();
    let mut names = std::collections::HashSet::new();
    for c in &cases {
        assert!(names.insert(c.name), "duplicate case name {}", c.name);
        let source = match c.format {
            FileFormat::Consor => "data/train.jsonl",
            FileFormat::Published => "data/train.json",
        };
        let err = match parse_examples(&c.text, source, c.format) {
            Ok(v) => {
                failures.push(format!("{}: accepted, {} examples", c.name, v.len()));
                continue;
            }
            Err(e) => e,
        };
        let DatasetError::Parse {
            path,
            line,
            column,
            message,
        } = &err
        else {
            failures.push(format!("{}: not a Parse error: {err:?}", c.name));
            continue;
        };
        let mut problems = Vec::new();
        if path != source {
            problems.push(format!("path {path:?}"));
        }
        if *line != c.line {
            problems.push(format!("line {line}, expected {}", c.line));
        }
        if let Some(col) = c.column {
            if *column != col {
                problems.push(format!("column {column}, expected {col}"));
            }
        }
        if !message.contains(&c.message) {
            problems.push(format!("message lacks {:?}", c.message));
        }
        if message.contains(" at line ") {
            problems.push("the message repeats the position".to_string());
        }
        let shown = err.to_string();
        if shown != format!("{source}:{line}:{column}: {message}") {
            problems.push(format!("Display {shown:?}"));
        }
        if !problems.is_empty() {
            failures.push(format!(
                "{}: {} (error: {err})",
                c.name,
                problems.join("; ")
            ));
        }
    }
    let jsonl = cases
        .iter()
        .filter(|c| c.format == FileFormat::Consor)
        .count();
    assert!(
        jsonl >= 8 && cases.len() - jsonl >= 8,
        "{jsonl} + {} cases",
        cases.len() - jsonl
    );
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]

fn jsonl_record_level_errors_have_a_column() {
    let mut failures = Vec::new();
    for c in cases()
        .iter()
        .filter(|c| c.format == FileFormat::Consor && c.column.is_none())
    {
        let Err(DatasetError::Parse { line, column, .. }) =
            parse_examples(&c.text, "d.jsonl", c.format)
        else {
            panic!("{}: not a Parse error", c.name);
        };
        // the record's closing brace, where serde_json puts an error found at its end
        let end = c.text.lines().nth(line - 1).unwrap().trim_end().len();
        if column != end {
            failures.push(format!(
                "{}: {line}:{column}, expected {line}:{end}",
                c.name
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn published_errors_name_the_offending_line() {
    let cases = [
        (
            "aliased_maybe",
            published_with("\"aliased\": \"True\"", "\"aliased\": \"Maybe\""),
            "\"Maybe\"",
        ),
        (
            "aliased_maybe_last_example",
            published_with("\"aliased\": \"False\"", "\"aliased\": \"Maybe\""),
            "\"Maybe\"",
        ),
        (
            "unknown_object_in_objects",
            published_with(
                "\"Towel\",\n            \"Book\"",
                "\"Towel\",\n            \"Bok\"",
            ),
            "\"Bok\"",
        ),
        (
            "unknown_object_in_scene",
            published_with(
                "\"Bowl\",\n                    \"Cup\"",
                "\"Bowl\",\n                    \"Cupp\"",
            ),
            "\"Cupp\"",
        ),
    ];
    let mut failures = Vec::new();
    for (name, text, token) in cases {
        let Err(DatasetError::Parse {
            line,
            column,
            message,
            ..
        }) = parse_examples(&text, "d.json", FileFormat::Published)
        else {
            panic!("{name}: not a Parse error");
        };
        let want_line = line_of(&text, token);
        let (first, last) = (
            col_start(&text, want_line, token),
            col_end(&text, want_line, token) + 1,
        );
        if line != want_line || column < first || column > last {
            failures.push(format!(
                "{name}: at {line}:{column}, expected {want_line}:{first}..={last} ({message})"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]

fn published_aliased_of_the_wrong_type_is_explained() {
    for value in ["1", "null", "[]"] {
        let t = published_with("\"aliased\": \"True\"", &format!("\"aliased\": {value}"));
        let Err(DatasetError::Parse { line, message, .. }) =
            parse_examples(&t, "d.json", FileFormat::Published)
        else {
            panic!("{value}: not a Parse error");
        };
        assert!(!message.contains("untagged enum"), "{value}: {message}");
        assert!(
            message.contains("aliased") || message.contains("invalid type"),
            "{value}: {message}"
        );
        assert_eq!(line, 45, "{value}: {message}");
    }
}

#[test]

fn jsonl_records_must_be_objects() {
    let t = format!("[\"a.dist1\", \"class\", false, 1, {INITIAL}, {GOAL}]\n");
    let r = parse_examples(&t, "d.jsonl", FileFormat::Consor);
    assert!(r.is_err(), "an array was accepted as a record: {r:?}");
}

#[test]

fn an_empty_published_file_is_rejected_like_an_empty_jsonl_file() {
    let r = parse_examples("{}", "d.json", FileFormat::Published);
    assert!(r.is_err(), "{r:?}");
}

// ------------------------------------------------------------------ valid files

fn id(name: &str) -> ObjectId {
    Knowledge::builtin().lookup(name).unwrap()
}

fn ids(names: &[&str]) -> Vec<ObjectId> {
    names.iter().map(|n| id(n)).collect()
}

fn sorted(mut v: Vec<ObjectId>) -> Vec<ObjectId> {
    v.sort();
    v
}

/// The two examples of PUBLISHED, built by hand.
fn expected_published() -> Vec<Example> {
    let three = ids(&["Bowl", "Cup", "Apple"]);
    let four = ids(&["SoapBottle", "Towel", "Book", "Pen"]);
    vec![
        Example {
            key: "class-aliased-id7.dist1".to_string(),
            schema: Schema::Class,
            aliased: true,
            edit_distance: 1,
            initial: Scene::with_objects(
                three.clone(),
                vec![ids(&["Bowl"]), ids(&["Apple"])],
                ids(&["Cup"]),
            )
            .unwrap(),
            goal: Scene::with_objects(three, vec![ids(&["Bowl", "Cup"]), ids(&["Apple"])], vec![])
                .unwrap(),
        },
        Example {
            key: "utility-unaliased-id3.dist2".to_string(),
            schema: Schema::Utility,
            aliased: false,
            edit_distance: 2,
            initial: Scene::with_objects(
                four.clone(),
                vec![ids(&["SoapBottle"]), ids(&["Book"])],
                ids(&["Towel", "Pen"]),
            )
            .unwrap(),
            goal: Scene::with_objects(
                four,
                vec![ids(&["SoapBottle", "Towel"]), ids(&["Book", "Pen"])],
                vec![],
            )
            .unwrap(),
        },
    ]
}

#[test]
fn a_hand_written_published_file_reads_as_expected() {
    let got = parse_examples(PUBLISHED, "train.json", FileFormat::Published).unwrap();
    let want = expected_published();
    assert_eq!(got.len(), 2);
    // field by field first, for a readable failure
    for (g, w) in got.iter().zip(&want) {
        assert_eq!(g.key, w.key);
        assert_eq!(g.schema, w.schema, "{}", g.key);
        assert_eq!(g.aliased, w.aliased, "{}", g.key);
        assert_eq!(g.edit_distance, w.edit_distance, "{}", g.key);
        assert_eq!(g.initial.containers(), w.initial.containers(), "{}", g.key);
        assert_eq!(g.initial.table(), w.initial.table(), "{}", g.key);
        assert_eq!(g.goal.containers(), w.goal.containers(), "{}", g.key);
        assert!(g.goal.is_arranged(), "{}", g.key);
        assert_eq!(g.goal_key(), g.key.split('.').next().unwrap());
    }
    assert_eq!(got, want);
    assert_eq!(
        detect_format(Path::new("train.json"), PUBLISHED),
        FileFormat::Published
    );
}

#[test]
fn published_flags_may_be_json_booleans_or_lower_case() {
    for (flag, value) in [
        ("true", true),
        ("false", false),
        ("\"true\"", true),
        ("\"false\"", false),
        ("\"False\"", false),
    ] {
        let t = published_with("\"aliased\": \"True\"", &format!("\"aliased\": {flag}"));
        let got = parse_examples(&t, "d.json", FileFormat::Published).unwrap();
        assert_eq!(got[0].aliased, value, "{flag}");
    }
}

#[test]
fn hand_written_jsonl_reads_as_expected() {
    // CRLF line ends, blank lines, keys in any order inside a record
    let reordered = format!(
        r#"{{"goal": {GOAL}, "initial": {INITIAL}, "edit_distance": 1, "aliased": true, "schema": "ooe", "key": "ooe-aliased-id1.dist1"}}"#
    );
    let text = format!(
        "{}\r\n\r\n{reordered}\r\n",
        good("class-unaliased-id0.dist1")
    );
    let got = parse_examples(&text, "d.jsonl", FileFormat::Consor).unwrap();
    assert_eq!(got.len(), 2);
    assert_eq!(got[0].key, "class-unaliased-id0.dist1");
    assert_eq!(got[0].schema, Schema::Class);
    assert!(!got[0].aliased);
    assert_eq!(got[1].key, "ooe-aliased-id1.dist1");
    assert_eq!(got[1].schema, Schema::Ooe);
    assert!(got[1].aliased);
    for e in &got {
        assert_eq!(e.edit_distance, 1);
        assert_eq!(e.initial.containers(), &[ids(&["Bowl"]), ids(&["Apple"])]);
        assert_eq!(e.initial.table(), ids(&["Cup"]).as_slice());
        assert_eq!(
            e.goal.containers(),
            &[ids(&["Bowl", "Cup"]), ids(&["Apple"])]
        );
        assert_eq!(
            sorted(e.goal.objects().to_vec()),
            sorted(ids(&["Bowl", "Cup", "Apple"]))
        );
    }
    assert_eq!(detect_format(Path::new("x.txt"), &text), FileFormat::Consor);
}

#[test]
fn written_files_read_back_in_both_formats() {
    let dir = tempfile::tempdir().unwrap();
    let examples = expected_published();
    for format in [FileFormat::Consor, FileFormat::Published] {
        let path = dir.path().join(format!("d.{}", format.extension()));
        write_examples(&path, &examples, format).unwrap();
        let back = load_examples(&path).unwrap();
        assert_eq!(back, examples, "{format:?}");
        let text = std::fs::read_to_string(&path).unwrap();
        match format {
            FileFormat::Consor => assert_eq!(text.lines().count(), 2),
            FileFormat::Published => {
                assert!(
                    text.starts_with(
                        "{\n    \"class-aliased-id7.dist1\": {\n        \"objects\": ["
                    ),
                    "{text}"
                );
                assert!(text.contains("\"aliased\": \"True\""));
                assert!(text.contains("\"aliased\": \"False\""));
                assert!(text.contains("\"rule\": \"utility\""));
                // and the published reader takes it under any name
                let again = parse_examples(&text, "x", FileFormat::Published).unwrap();
                assert_eq!(again, examples);
            }
        }
    }
}

#[test]
fn loading_a_malformed_file_names_its_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.jsonl");
    std::fs::write(&path, format!("{}\n{{\"key\"\n", good("a"))).unwrap();
    let e = load_examples(&path).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}:2:", path.display())), "{e}");
    let missing = dir.path().join("missing.jsonl");
    let e = load_examples(&missing).unwrap_err();
    assert!(matches!(e, DatasetError::Io { .. }), "{e:?}");
    assert!(e.to_string().contains("missing.jsonl"), "{e}");
}
