//! A corpus of malformed scene files: each must be rejected with `SceneError::Json`
//! naming the source, a line and column that point at (or just after) the offending
//! token, and a message that says what is wrong. Plus the spellings and layouts that
//! must be accepted.
//!
//! Columns are serde_json's: 1-based, for a syntax or type error the column of the
//! last character read (the offending token's last character, or for a value of the
//! wrong type that serde_json only peeked at, the character just before it); for an
//! error found after a key or a list was read, the character just after it.

use consor_knowledge::{Knowledge, ObjectId};
use consor_scene::{parse_scene, Scene, SceneError};

const SOURCE: &str = "scene.json";

struct Case {
    name: &'static str,
    input: &'static str,
    /// 1-based line and serde_json's column of the error.
    line: usize,
    column: usize,
    /// A substring of the message.
    message: &'static str,
}

const fn case(
    name: &'static str,
    input: &'static str,
    line: usize,
    column: usize,
    message: &'static str,
) -> Case {
    Case {
        name,
        input,
        line,
        column,
        message,
    }
}

/// A published-style scene, pretty-printed with indent 4, with one bad container key on
/// line 7 (col 9–13 is `"abc"`).
const PRETTY_BAD_KEY: &str = r#"{
    "objects": [
        "Bowl",
        "Cup"
    ],
    "scene": {
        "abc": [
            "Bowl",
            "Cup"
        ],
        "table": []
    }
}"#;

/// Pretty-printed, a number where an object name belongs, on line 9 (col 13).
const PRETTY_NUMBER_NAME: &str = r#"{
    "scene": {
        "1": [
            "Bowl"
        ],
        "2": [
            "Cup",
            "Apple",
            7
        ],
        "table": []
    }
}"#;

/// Pretty-printed, a trailing comma after the last name on line 6; serde_json notices
/// it at the `]` on line 7, col 9.
const PRETTY_TRAILING_COMMA: &str = r#"{
    "scene": {
        "table": [],
        "1": [
            "Bowl",
            "Cup",
        ]
    }
}"#;

/// Pretty-printed, a missing colon after `"2"` on line 8 (the `[` at col 13).
const PRETTY_MISSING_COLON: &str = r#"{
    "objects": ["Bowl", "Cup"],
    "scene": {
        "1": [
            "Bowl"
        ],

        "2" [
            "Cup"
        ]
    }
}"#;

/// Pretty-printed, container 2 appears twice; the second `"2"` is on line 6, col 9–11.
const PRETTY_DUPLICATE: &str = r#"{
    "scene": {
        "2": ["Cup"],
        "1": ["Bowl"],
        "table": ["Apple"],
        "2": ["Apple"]
    }
}"#;

/// Pretty-printed, ids 1 and 3: found at the scene's closing `}` on line 5, col 5.
const PRETTY_GAP: &str = r#"{
    "scene": {
        "3": ["Cup"],
        "1": ["Bowl"]
    }
}"#;

const CASES: &[Case] = &[
    // --- not JSON, or not a whole JSON value ---
    case("not_json", "hello world", 1, 1, "expected value"),
    case(
        "single_quotes",
        "{'scene': {'1': ['Bowl']}}",
        1,
        2,
        "key must be a string",
    ),
    case(
        "nan_as_name",
        "{\"scene\": {\"1\": [NaN]}}",
        1,
        18,
        "expected value",
    ),
    // `{"scene": {"1": ["Bowl",` / ` "Cup"` and then the input ends: EOF after the 6th
    // character of line 2.
    case(
        "truncated",
        "{\"scene\": {\"1\": [\"Bowl\",\n \"Cup\"",
        2,
        6,
        "EOF while parsing a list",
    ),
    case(
        "truncated_after_key",
        "{\n  \"scene\": {\n    \"1\"",
        3,
        7,
        "EOF while parsing an object",
    ),
    case(
        "trailing_garbage",
        "{\"scene\": {\"1\": [\"Bowl\"]}}\n  xyz",
        2,
        3,
        "trailing characters",
    ),
    case(
        "two_documents",
        "{\"scene\": {\"1\": [\"Bowl\"]}}\n{\"scene\": {\"1\": [\"Bowl\"]}}",
        2,
        1,
        "trailing characters",
    ),
    // positions are 1-based: serde_json's column 0 (before a line's first character) is 1
    case("empty_input", "", 1, 1, "EOF while parsing a value"),
    // four lines; the input ends after the final newline, at line 4 column 1
    case(
        "whitespace_only",
        "  \n\n  \t\n",
        4,
        1,
        "EOF while parsing a value",
    ),
    // a UTF-8 byte order mark is not JSON whitespace: rejected at the first character
    case(
        "byte_order_mark",
        "\u{feff}{\"scene\": {\"1\": [\"Bowl\"]}}",
        1,
        1,
        "expected value",
    ),
    // U+0001 inside "Bo\u{1}wl" is the 21st character
    case(
        "control_char_in_name",
        "{\"scene\": {\"1\": [\"Bo\u{1}wl\"]}}",
        1,
        21,
        "control character",
    ),
    // U+0001 after the closing brace, 18th character of line 2
    case(
        "control_char_after",
        "{\"scene\":\n {\"1\": [\"Bowl\"]}}\u{1}",
        2,
        18,
        "trailing characters",
    ),
    case(
        "nul_byte",
        "{\"scene\": {\"1\": [\"Bowl\"]}}\u{0}",
        1,
        27,
        "trailing characters",
    ),
    // --- wrong top-level type ---
    case(
        "top_level_string",
        "\"hello\"",
        1,
        7,
        "invalid type: string \"hello\"",
    ),
    case("top_level_number", "42", 1, 2, "invalid type: integer `42`"),
    case("top_level_null", "null", 1, 4, "invalid type: null"),
    case(
        "top_level_bool",
        "true",
        1,
        4,
        "invalid type: boolean `true`",
    ),
    // --- the top-level object ---
    case(
        "missing_scene",
        "{\n  \"objects\": [\"Bowl\"]\n}",
        3,
        1,
        "missing field `scene`",
    ),
    case("empty_object", "{}", 1, 2, "missing field `scene`"),
    // `"scene": [` — the `[` is col 11, serde_json points one before it
    case(
        "scene_is_array",
        "{\"scene\": [[\"Bowl\"]]}",
        1,
        10,
        "invalid type: sequence, expected a map of container ids",
    ),
    case(
        "scene_is_string",
        "{\n  \"scene\": \"kitchen\"\n}",
        2,
        20,
        "invalid type: string \"kitchen\", expected a map of container ids",
    ),
    case(
        "scene_is_null",
        "{\"scene\": null}",
        1,
        14,
        "invalid type: null, expected a map of container ids",
    ),
    case(
        "typo_scnee",
        "{\n  \"scnee\": {\"1\": [\"Bowl\"]}\n}",
        2,
        9,
        "unknown field `scnee`, expected one of `objects`, `scene`",
    ),
    case(
        "duplicate_scene",
        "{\"scene\": {\"1\": [\"Bowl\"]}, \"scene\": {\"1\": [\"Bowl\"]}}",
        1,
        34,
        "duplicate field `scene`",
    ),
    case(
        "duplicate_objects",
        "{\"objects\": [\"Bowl\"],\n \"objects\": [\"Bowl\"], \"scene\": {\"1\": [\"Bowl\"]}}",
        2,
        10,
        "duplicate field `objects`",
    ),
    case(
        "objects_is_string",
        "{\"objects\": \"Bowl\", \"scene\": {\"1\": [\"Bowl\"]}}",
        1,
        18,
        "invalid type: string \"Bowl\", expected a sequence",
    ),
    // --- container keys ---
    case(
        "key_zero",
        "{\"scene\": {\n  \"0\": [\"Bowl\"]}}",
        2,
        5,
        "container id 0 is the table",
    ),
    case(
        "key_abc",
        "{\"scene\": {\"1\": [\"Bowl\"],\n  \"abc\": []}}",
        2,
        7,
        "\"abc\" is not a container id",
    ),
    case(
        "key_negative",
        "{\"scene\": {\"-1\": [\"Bowl\"]}}",
        1,
        15,
        "\"-1\" is not a container id",
    ),
    case(
        "key_fraction",
        "{\"scene\": {\"1.5\": [\"Bowl\"]}}",
        1,
        16,
        "\"1.5\" is not a container id",
    ),
    case(
        "key_empty",
        "{\"scene\": {\"\": [\"Bowl\"]}}",
        1,
        13,
        "\"\" is not a container id",
    ),
    case(
        "key_Table_capitalised",
        "{\"scene\": {\"1\": [\"Bowl\"], \"Table\": []}}",
        1,
        33,
        "\"Table\" is not a container id",
    ),
    case(
        "key_too_large",
        "{\"scene\": {\"99999\": [\"Bowl\"]}}",
        1,
        18,
        "container id 99999 is too large",
    ),
    case(
        "key_beyond_u64",
        "{\"scene\": {\"18446744073709551616\": [\"Bowl\"]}}",
        1,
        33,
        "is not a container id",
    ),
    case(
        "duplicate_container",
        "{\"scene\": {\"1\": [\"Bowl\"],\n  \"1\": [\"Cup\"]}}",
        2,
        5,
        "container 1 appears twice",
    ),
    case(
        "duplicate_table",
        "{\"scene\": {\"1\": [\"Bowl\"], \"table\": [],\n  \"table\": [\"Cup\"]}}",
        2,
        9,
        "\"table\" appears twice",
    ),
    // ids 1 and 3: found when the scene map closes, its `}` is line 3 col 1
    case(
        "gap_in_ids",
        "{\"scene\": {\"1\": [\"Bowl\"],\n  \"3\": [\"Cup\"]\n}}",
        3,
        1,
        "container 2 is missing: ids must run 1..3 without gaps",
    ),
    // "1000" alone is allowed as an id but leaves 1..999 missing; `}` is col 28
    case(
        "only_key_1000",
        "{\"scene\": {\"1000\": [\"Bowl\"]}}",
        1,
        28,
        "container 1 is missing: ids must run 1..1000",
    ),
    // --- container and table values ---
    case(
        "container_is_string",
        "{\"scene\": {\"1\": \"Bowl\"}}",
        1,
        22,
        "invalid type: string \"Bowl\", expected a sequence",
    ),
    case(
        "container_is_object",
        "{\"scene\": {\"1\": {\"Bowl\": 1}}}",
        1,
        16,
        "invalid type: map, expected a sequence",
    ),
    case(
        "container_is_null",
        "{\"scene\": {\"1\": null}}",
        1,
        20,
        "invalid type: null, expected a sequence",
    ),
    // one rule for null: refused wherever it appears, optional keys included
    case(
        "objects_is_null",
        "{\"objects\": null, \"scene\": {\"1\": [\"Bowl\"]}}",
        1,
        16,
        "null for an optional key: give a value, or leave the key out",
    ),
    case(
        "table_is_null",
        "{\"scene\": {\"1\": [\"Bowl\"], \"table\": null}}",
        1,
        39,
        "invalid type: null, expected a sequence (null is not a value here",
    ),
    case(
        "table_is_string",
        "{\"scene\": {\"1\": [\"Bowl\"], \"table\": \"Cup\"}}",
        1,
        40,
        "invalid type: string \"Cup\", expected a sequence",
    ),
    case(
        "table_is_number",
        "{\"scene\": {\"1\": [\"Bowl\"],\n  \"table\": 0}}",
        2,
        12,
        "invalid type: integer `0`, expected a sequence",
    ),
    // --- object names ---
    // reported at the closing quote of "Bowel" (col 24)
    case(
        "unknown_in_container",
        "{\"scene\": {\"1\": [\"Bowel\"]}}",
        1,
        24,
        "unknown object 'Bowel'; did you mean Bowl, Towel, Bottle?",
    ),
    case(
        "unknown_in_objects",
        "{\"objects\": [\"Cup\", \"Plat\"], \"scene\": {\"1\": [\"Cup\", \"Plate\"]}}",
        1,
        26,
        "unknown object 'Plat'; did you mean Plate",
    ),
    case(
        "unknown_on_table",
        "{\"scene\": {\"1\": [\"Cup\"], \"table\": [\"Spoonn\"]}}",
        1,
        43,
        "unknown object 'Spoonn'; did you mean Spoon",
    ),
    case(
        "unknown_empty_name",
        "{\"scene\": {\"1\": [\"\"]}}",
        1,
        19,
        "unknown object ''",
    ),
    case(
        "name_is_number",
        "{\"scene\": {\"1\": [3]}}",
        1,
        18,
        "invalid type: integer `3`, expected an object name",
    ),
    case(
        "name_is_null",
        "{\"scene\": {\"1\": [null]}}",
        1,
        21,
        "invalid type: null, expected an object name",
    ),
    // `[{` — serde_json points at the `[`, one before the `{` at col 18
    case(
        "name_is_object",
        "{\"scene\": {\"1\": [{}]}}",
        1,
        17,
        "invalid type: map, expected an object name",
    ),
    case(
        "name_is_list",
        "{\"scene\": {\"1\": [[\"Bowl\"]]}}",
        1,
        17,
        "invalid type: sequence, expected an object name",
    ),
    case(
        "name_in_objects_is_bool",
        "{\"objects\": [true], \"scene\": {\"1\": [\"Bowl\"]}}",
        1,
        17,
        "invalid type: boolean `true`, expected an object name",
    ),
    // --- pretty-printed, the error on line 5 or later ---
    case(
        "pretty_bad_key_line_7",
        PRETTY_BAD_KEY,
        7,
        13,
        "\"abc\" is not a container id",
    ),
    case(
        "pretty_number_name_line_9",
        PRETTY_NUMBER_NAME,
        9,
        13,
        "invalid type: integer `7`, expected an object name",
    ),
    case(
        "pretty_trailing_comma_line_7",
        PRETTY_TRAILING_COMMA,
        7,
        9,
        "trailing comma",
    ),
    case(
        "pretty_missing_colon_line_8",
        PRETTY_MISSING_COLON,
        8,
        13,
        "expected `:`",
    ),
    case(
        "pretty_duplicate_line_6",
        PRETTY_DUPLICATE,
        6,
        11,
        "container 2 appears twice",
    ),
    case(
        "pretty_gap_line_5",
        PRETTY_GAP,
        5,
        5,
        "container 2 is missing",
    ),
];

fn check(c: &Case, err: &SceneError) -> Result<(), String> {
    let SceneError::Json {
        source_name,
        line,
        column,
        message,
    } = err
    else {
        return Err(format!("not a Json error: {err:?}"));
    };
    let mut problems = Vec::new();
    if source_name != SOURCE {
        problems.push(format!("source_name {source_name:?}"));
    }
    if (*line, *column) != (c.line, c.column) {
        problems.push(format!(
            "at {line}:{column}, expected {}:{}",
            c.line, c.column
        ));
    }
    if !message.contains(c.message) {
        problems.push(format!("message {message:?} lacks {:?}", c.message));
    }
    let shown = err.to_string();
    if !shown.starts_with("scene.json:") {
        problems.push(format!("Display {shown:?} does not start with the source"));
    }
    if shown != format!("{SOURCE}:{line}:{column}: {message}") {
        problems.push(format!(
            "Display {shown:?} is not source:line:column: message"
        ));
    }
    if message.contains(" at line ") {
        problems.push(format!("message {message:?} repeats the position"));
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems.join("; "))
    }
}

#[test]
fn malformed_scenes_are_rejected_with_position_and_message() {
    assert!(CASES.len() >= 30, "{} cases", CASES.len());
    let mut names = std::collections::HashSet::new();
    let mut failures = Vec::new();
    for c in CASES {
        assert!(names.insert(c.name), "duplicate case name {}", c.name);
        match parse_scene(c.input, SOURCE) {
            Ok(s) => failures.push(format!("{}: accepted as {s:?}", c.name)),
            Err(e) => {
                if let Err(why) = check(c, &e) {
                    failures.push(format!("{}: {why} (error: {e})", c.name));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        CASES.len(),
        failures.join("\n")
    );
}

#[test]
fn the_source_name_is_passed_through_verbatim() {
    for source in ["<stdin>", "data/my scenes/a.json", "ü.json"] {
        let e = parse_scene("{\"scene\": {\"abc\": []}}", source).unwrap_err();
        assert!(e.to_string().starts_with(&format!("{source}:1:")), "{e}");
    }
}

/// Scene-level problems that are only found once the whole object has been read:
/// (name, input, message, line and column of the top-level object's closing `}`).
const SCENE_LEVEL_CASES: &[(&str, &str, &str, usize, usize)] = &[
    ("no_containers", "{\"scene\": {\"table\": [\"Bowl\"]}}", "scene has no containers (besides the table)", 1, 30),
    ("no_keys_at_all", "{\"scene\": {}}", "scene has no containers", 1, 13),
    ("empty_scene", "{\n  \"scene\": {\"1\": [], \"2\": [], \"table\": []}\n}", "scene is empty: it holds no objects", 3, 1),
    ("empty_scene_with_objects_list", "{\"objects\": [], \"scene\": {\"1\": []}}", "scene is empty", 1, 35),
    (
        "objects_list_extra_object",
        "{\"objects\": [\"Bowl\", \"Cup\", \"Apple\"],\n \"scene\": {\"1\": [\"Bowl\"], \"2\": [\"Cup\"]}}",
        "the scene's objects list has 1 × Apple but the containers and table hold 0",
        2,
        40,
    ),
    (
        "objects_list_missing_object",
        "{\"objects\": [\"Bowl\"],\n \"scene\": {\"1\": [\"Bowl\"], \"table\": [\"Cup\"]}}",
        "the scene's objects list has 0 × Cup but the containers and table hold 1",
        2,
        44,
    ),
    (
        "objects_list_different_counts",
        "{\n  \"objects\": [\"Cup\", \"Cup\"],\n  \"scene\": {\n    \"1\": [\"Cup\"]\n  }\n}",
        "the scene's objects list has 2 × Cup but the containers and table hold 1",
        6,
        1,
    ),
    (
        "objects_list_alias_counts_differ",
        "{\"objects\": [\"Soap Dispenser\"], \"scene\": {\"1\": [\"SoapBottle\", \"soap bottle\"]}}",
        "the scene's objects list has 1 × SoapBottle but the containers and table hold 2",
        1,
        78,
    ),
];

#[test]
fn scene_level_problems_are_rejected_with_a_message() {
    for &(name, input, message, _, _) in SCENE_LEVEL_CASES {
        let e = parse_scene(input, SOURCE).unwrap_err();
        let SceneError::Json {
            source_name,
            message: m,
            ..
        } = &e
        else {
            panic!("{name}: not a Json error: {e:?}");
        };
        assert_eq!(source_name, SOURCE, "{name}");
        assert!(m.contains(message), "{name}: {m:?} lacks {message:?}");
        assert!(e.to_string().starts_with("scene.json:"), "{name}: {e}");
        assert!(e.to_string().ends_with(m.as_str()), "{name}: {e}");
    }
}

#[test]

fn scene_level_problems_point_into_the_file() {
    let mut failures = Vec::new();
    for &(name, input, _, line, column) in SCENE_LEVEL_CASES {
        let e = parse_scene(input, SOURCE).unwrap_err();
        let SceneError::Json {
            line: l, column: c, ..
        } = e
        else {
            panic!("{name}: not a Json error: {e:?}");
        };
        // where serde_json reports scene-level errors of a nested scene: the closing
        // brace of the scene object
        if (l, c) != (line, column) {
            failures.push(format!(
                "{name}: at {l}:{c}, expected {line}:{column} ({e})"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Pretty-printed scenes (the published layout: one name per line) with an unknown
/// name: (case, input, line of the name, first and last column the error may name:
/// the name's opening quote .. one past its closing quote).
const PRETTY_UNKNOWN_NAMES: &[(&str, &str, usize, usize, usize)] = &[
    (
        "last_in_container",
        "{\n    \"scene\": {\n        \"1\": [\n            \"Cup\",\n            \"Bowel\"\n        ],\n        \"table\": []\n    }\n}",
        5,
        13,
        20,
    ),
    (
        "first_in_container",
        "{\n    \"scene\": {\n        \"1\": [\n            \"Bowel\",\n            \"Cup\"\n        ],\n        \"table\": []\n    }\n}",
        4,
        13,
        20,
    ),
    (
        "last_in_objects",
        "{\n    \"objects\": [\n        \"Cup\",\n        \"Bowl\",\n        \"Plat\"\n    ],\n    \"scene\": {\"1\": [\"Cup\"]}\n}",
        5,
        9,
        15,
    ),
];

#[test]
fn unknown_names_in_pretty_printed_scenes_are_rejected() {
    for &(name, input, _, _, _) in PRETTY_UNKNOWN_NAMES {
        let e = parse_scene(input, SOURCE).unwrap_err();
        assert!(e.to_string().contains("unknown object"), "{name}: {e}");
        assert!(e.to_string().contains("did you mean"), "{name}: {e}");
    }
}

#[test]
fn unknown_names_in_pretty_printed_scenes_name_their_line() {
    let mut failures = Vec::new();
    for &(name, input, line, first, last) in PRETTY_UNKNOWN_NAMES {
        let e = parse_scene(input, SOURCE).unwrap_err();
        let SceneError::Json {
            line: l, column: c, ..
        } = e
        else {
            panic!("{name}: not a Json error: {e:?}");
        };
        if l != line || c < first || c > last {
            failures.push(format!(
                "{name}: at {l}:{c}, expected {line}:{first}..={last}"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_scene_must_be_a_json_object() {
    let accepted = parse_scene("[null, {\"1\": [\"Bowl\"]}]", SOURCE);
    assert!(
        accepted.is_err(),
        "an array was accepted as a scene: {accepted:?}"
    );
    for input in ["[\"Bowl\"]", "[]", "\"hello\"", "42"] {
        let e = parse_scene(input, SOURCE).unwrap_err().to_string();
        assert!(
            !e.contains("RawScene"),
            "{input}: the message names an internal type: {e}"
        );
        assert!(e.contains("invalid type"), "{input}: {e}");
    }
}

#[test]

fn container_keys_are_plain_numbers() {
    for key in ["+1", " 1 ", "01"] {
        let input = format!("{{\"scene\": {{\"{key}\": [\"Bowl\"]}}}}");
        let r = parse_scene(&input, SOURCE);
        assert!(r.is_err(), "key {key:?} accepted: {r:?}");
    }
}

// ------------------------------------------------------------------ accepted inputs

fn id(name: &str) -> ObjectId {
    Knowledge::builtin().lookup(name).unwrap()
}

fn ids(names: &[&str]) -> Vec<ObjectId> {
    names.iter().map(|n| id(n)).collect()
}

fn parse_ok(input: &str) -> Scene {
    parse_scene(input, SOURCE).unwrap_or_else(|e| panic!("{input}: {e}"))
}

#[test]
fn aliases_and_any_case_are_accepted() {
    let spellings: &[(&str, &str)] = &[
        ("soap dispenser", "SoapBottle"),
        ("Soap Dispenser", "SoapBottle"),
        ("soap bottle", "SoapBottle"),
        ("SOAP_BOTTLE", "SoapBottle"),
        ("soap-bottle", "SoapBottle"),
        ("SoapBottle", "SoapBottle"),
        ("Basket Ball", "BasketBall"),
        ("basketball", "BasketBall"),
        ("bowl", "Bowl"),
        ("BOWL", "Bowl"),
        ("  Bowl", "Bowl"),
        ("paper towel roll", "PaperTowelRoll"),
        ("toiletpaper", "ToiletPaper"),
        ("cd", "CD"),
    ];
    for &(spelling, canonical) in spellings {
        let input =
            format!("{{\"scene\": {{\"1\": [\"{spelling}\"], \"table\": [\"{spelling}\"]}}}}");
        let s = parse_ok(&input);
        let k = Knowledge::builtin();
        assert_eq!(k.name(s.containers()[0][0]), canonical, "{spelling}");
        assert_eq!(k.name(s.table()[0]), canonical, "{spelling}");
    }
    // an alias in the objects list matches the canonical name in a container
    let s = parse_ok("{\"objects\": [\"soap dispenser\", \"basket ball\"], \"scene\": {\"1\": [\"SoapBottle\"], \"2\": [\"BasketBall\"]}}");
    assert_eq!(s.objects(), ids(&["SoapBottle", "BasketBall"]).as_slice());
    // JSON escapes in a name
    let s = parse_ok("{\"scene\": {\"1\": [\"B\\u006fwl\"]}}");
    assert_eq!(s.containers()[0], ids(&["Bowl"]));
}

#[test]
fn published_layouts_are_accepted() {
    let expected = Scene::with_objects(
        ids(&["Bowl", "Cup", "Apple"]),
        vec![ids(&["Bowl", "Cup"]), vec![]],
        ids(&["Apple"]),
    )
    .unwrap();
    let layouts = [
        // the README's example
        r#"{"objects": ["Bowl", "Cup", "Apple"], "scene": {"table": ["Apple"], "1": ["Bowl", "Cup"], "2": []}}"#,
        // keys in another order, scene before objects
        r#"{"scene": {"2": [], "table": ["Apple"], "1": ["Bowl", "Cup"]}, "objects": ["Bowl", "Cup", "Apple"]}"#,
        r#"{"scene": {"2": [], "1": ["Bowl", "Cup"], "table": ["Apple"]}, "objects": ["Apple", "Cup", "Bowl"]}"#,
        // objects omitted (null is refused: see objects_is_null)
        r#"{"scene": {"1": ["Bowl", "Cup"], "2": [], "table": ["Apple"]}}"#,
        r#"{"scene": {"table": ["Apple"], "2": [], "1": ["Bowl", "Cup"]}}"#,
        // pretty-printed with indent 4, as the published files
        "{\n    \"objects\": [\n        \"Bowl\",\n        \"Cup\",\n        \"Apple\"\n    ],\n    \"scene\": {\n        \"2\": [],\n        \"table\": [\n            \"Apple\"\n        ],\n        \"1\": [\n            \"Bowl\",\n            \"Cup\"\n        ]\n    }\n}\n",
        // CRLF line ends and surrounding whitespace
        "\r\n  {\"scene\":\r\n {\"1\": [\"Bowl\", \"Cup\"],\r\n \"2\": [], \"table\": [\"Apple\"]}}  \r\n",
    ];
    for input in layouts {
        let s = parse_ok(input);
        assert_eq!(s.containers(), expected.containers(), "{input}");
        assert_eq!(s.table(), expected.table(), "{input}");
        let mut objects = s.objects().to_vec();
        objects.sort();
        let mut want = expected.objects().to_vec();
        want.sort();
        assert_eq!(objects, want, "{input}");
    }
}

#[test]
fn table_may_be_omitted_and_containers_may_be_empty() {
    let s = parse_ok(r#"{"scene": {"3": ["Cup"], "1": [], "2": ["Bowl", "Bowl"]}}"#);
    assert_eq!(s.num_containers(), 3);
    assert_eq!(
        s.containers(),
        &[vec![], ids(&["Bowl", "Bowl"]), ids(&["Cup"])]
    );
    assert!(s.table().is_empty());
    // everything on the table is fine (an initial scene with nothing placed yet)
    let s = parse_ok(r#"{"scene": {"1": [], "table": ["Cup", "Bowl"]}}"#);
    assert_eq!(s.table(), ids(&["Cup", "Bowl"]).as_slice());
    // the largest id allowed
    let keys: Vec<String> = (1..=1000).map(|i| format!("\"{i}\": []")).collect();
    let s = parse_ok(&format!(
        "{{\"scene\": {{{}, \"table\": [\"Cup\"]}}}}",
        keys.join(", ")
    ));
    assert_eq!(s.num_containers(), 1000);
}

#[test]
fn written_scenes_read_back() {
    let inputs = [
        r#"{"scene": {"2": ["soap dispenser"], "table": ["Apple", "bowl"], "1": ["Cup", "Cup"]}}"#,
        r#"{"objects": ["Pen", "Book"], "scene": {"1": ["Book"], "2": [], "3": ["Pen"]}}"#,
    ];
    for input in inputs {
        let s = parse_ok(input);
        let text = serde_json::to_string(&s).unwrap();
        assert_eq!(parse_ok(&text), s, "{text}");
        let pretty = serde_json::to_string_pretty(&s).unwrap();
        assert_eq!(parse_ok(&pretty), s, "{pretty}");
    }
}
