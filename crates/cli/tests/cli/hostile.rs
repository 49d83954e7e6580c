//! A corpus of malformed and hostile inputs to the binary, each with the exit code it
//! must give and a fragment of the message it must print: encodings, terminal escapes
//! and megabyte names inside messages, nulls, broken JSON, limits, batch lines, dataset
//! files, and usage errors. Every message must also be terminal-safe, bounded and free
//! of panics. (The scene and dataset parsers have their own corpora, with positions, in
//! `crates/scene/tests/scene/malformed.rs` and `crates/dataset/tests/dataset/malformed.rs`.)

use crate::common;

/// What a case feeds consor: a file, whose path replaces `@` in the arguments (named
/// `input.json`, or `input.jsonl` when the argument is `@l`), or standard input.
enum Input {
    File(Vec<u8>),
    Stdin(Vec<u8>),
    Nothing,
}

struct Case {
    name: &'static str,
    args: &'static [&'static str],
    input: Input,
    code: i32,
    fragment: String,
}

fn case(name: &'static str, args: &'static [&'static str], input: Input, fragment: &str) -> Case {
    Case {
        name,
        args,
        input,
        code: 2,
        fragment: fragment.to_string(),
    }
}

fn file(name: &'static str, args: &'static [&'static str], bytes: &[u8], fragment: &str) -> Case {
    case(name, args, Input::File(bytes.to_vec()), fragment)
}

fn stdin(name: &'static str, args: &'static [&'static str], bytes: &[u8], fragment: &str) -> Case {
    case(name, args, Input::Stdin(bytes.to_vec()), fragment)
}

fn usage(name: &'static str, args: &'static [&'static str], fragment: &str) -> Case {
    case(name, args, Input::Nothing, fragment)
}

const ARRANGE: &[&str] = &["arrange", "@"];
const SED: &[&str] = &["sed", "@", "@"];
const EVAL: &[&str] = &["eval", "--data", "@l", "--method", "oracle"];

/// A good dataset line with key `key`.
fn example(key: &str) -> String {
    format!(
        r#"{{"key": "{key}", "schema": "class", "aliased": false, "edit_distance": 1, "initial": {{"scene": {{"1": ["Bowl"], "2": ["Apple"], "table": ["Cup"]}}}}, "goal": {{"scene": {{"1": ["Bowl", "Cup"], "2": ["Apple"]}}}}}}"#
    )
}

/// `s` encoded as UTF-16 (little-endian) with its byte-order mark.
fn utf16le(s: &str) -> Vec<u8> {
    [0xFF, 0xFE]
        .into_iter()
        .chain(s.encode_utf16().flat_map(u16::to_le_bytes))
        .collect()
}

fn corpus() -> Vec<Case> {
    let good = r#"{"scene": {"pantry": ["rice"], "table": ["pasta"]}}"#;
    let mib = "a".repeat(1 << 20);
    let many: Vec<String> = (0..501).map(|i| format!("\"thing {i}\"")).collect();
    let receptacles: Vec<String> = (0..129).map(|i| format!("\"bin {i}\": []")).collect();
    vec![
        // --- encodings ---
        file("utf16_le", ARRANGE, &utf16le(good), "input.json:1:1: the file is UTF-16 (little-endian); save it as UTF-8"),
        file("utf16_be", ARRANGE, b"\xFE\xFF\x00{\x00}", "the file is UTF-16 (big-endian); save it as UTF-8"),
        file("utf32_le", ARRANGE, b"\xFF\xFE\x00\x00{\x00\x00\x00", "the file is UTF-32 (little-endian); save it as UTF-8"),
        file("utf32_be", ARRANGE, b"\x00\x00\xFE\xFF\x00\x00\x00{", "the file is UTF-32 (big-endian); save it as UTF-8"),
        file("byte_ff_in_a_name", ARRANGE, b"{\"scene\": {\"pantry\": [\"ri\xFFce\"], \"table\": [\"pasta\"]}}", "input.json:1:26: invalid UTF-8 (byte 0xff at offset 25)"),
        file("truncated_sequence_at_the_end", ARRANGE, b"{\"scene\": {\"pantry\": [\"rice\"]}}\xC3", "input.json:1:32: invalid UTF-8 (byte 0xc3 at offset 31)"),
        file("overlong_slash", ARRANGE, b"{\"scene\": {\"pantry\": [\"\xC0\xAF\"]}}", "invalid UTF-8 (byte 0xc0 at offset 23)"),
        file("encoded_surrogate", ARRANGE, b"{\"scene\": {\"pantry\": [\"\xED\xA0\x80\"]}}", "invalid UTF-8 (byte 0xed at offset 23)"),
        file("latin1_cafe", ARRANGE, b"{\"scene\": {\"pantry\": [\"caf\xE9\"]}}", "invalid UTF-8 (byte 0xe9 at offset 26)"),
        file("bad_byte_on_line_2", ARRANGE, b"{\"scene\":\n {\"pantry\": [\"\xFF\"]}}", "input.json:2:15: invalid UTF-8 (byte 0xff at offset 24)"),
        stdin("stdin_bad_byte", &["arrange", "-"], b"{\"scene\": \xFF}", "<stdin>:1:11: invalid UTF-8 (byte 0xff at offset 10)"),
        stdin("stdin_utf16", &["arrange", "-"], &utf16le(good), "<stdin>:1:1: the file is UTF-16 (little-endian)"),
        file("bom_then_garbage", ARRANGE, b"\xEF\xBB\xBFxyz", "input.json:1:1: expected value"),
        file("lone_surrogate_escape", ARRANGE, br#"{"scene": {"pantry": ["\ud800"], "table": ["pasta"]}}"#, "input.json:1:30: unexpected end of hex escape"),
        file("raw_nul_outside_strings", ARRANGE, b"{\"scene\": \x00}", "input.json:1:11: expected value"),
        file("empty_file", ARRANGE, b"", "input.json:1:1: EOF while parsing a value"),
        file("whitespace_only", ARRANGE, b"  \n\n", "input.json:3:1: EOF while parsing a value"),
        file("bom_only", ARRANGE, b"\xEF\xBB\xBF", "input.json:1:1: EOF while parsing a value"),
        // --- what messages quote: escaped and bounded ---
        file("escape_in_a_receptacle", ARRANGE, br#"{"scene": {"bin\u001b[2J": ["cup"], "table": ["fork"]}}"#, r#"receptacle name "bin\u{1b}[2J" contains a control character"#),
        file("nul_in_an_object", ARRANGE, br#"{"scene": {"bin": ["a\u0000b"], "table": ["fork"]}}"#, r#"object name "a\u{0}b" contains a control character"#),
        file("newline_in_an_object", ARRANGE, br#"{"scene": {"bin": ["cup"], "table": ["fo\nrk"]}}"#, r#"object name "fo\u{a}rk" contains a control character"#),
        file("escapes_in_an_unknown_key", ARRANGE, br#"{"scene": {"bin": ["cup"], "table": ["fork"]}, "x\u001b\u202e": 1}"#, r"unknown field `x\u{1b}\u{202e}`"),
        file("megabyte_object_name", ARRANGE, format!(r#"{{"scene": {{"bin": ["cup"], "table": ["{mib}"]}}}}"#).as_bytes(), "(1,048,576 bytes) is 1048576 characters long"),
        file("megabyte_receptacle_name", ARRANGE, format!(r#"{{"scene": {{"{mib}": ["cup"], "table": ["fork"]}}}}"#).as_bytes(), "(1,048,576 bytes) is 1048576 characters long"),
        file("megabyte_unknown_key", ARRANGE, format!(r#"{{"scene": {{"bin": ["cup"], "table": ["fork"]}}, "{mib}": 1}}"#).as_bytes(), "bytes in all)"),
        usage("escape_in_a_schemas_name", &["schemas", "Bowl", "Cu\u{1b}p"], r"unknown object 'Cu\u{1b}p'"),
        usage("escape_in_a_file_name", &["arrange", "no\u{1b}[31m.json"], r"cannot read no\u{1b}[31m.json"),
        usage("escape_in_a_model_name", &["arrange", "--model", "m\u{1b}]0;x\u{7}", "x.json"], r"model m\u{1b}]0;x\u{7}"),
        usage("escape_in_a_knowledge_name", &["knowledge", "a\u{1b}[2Jb"], r#"object name "a\u{1b}[2Jb" contains a control character"#),
        // --- one rule for null ---
        file("objects_null", ARRANGE, br#"{"objects": null, "scene": {"pantry": ["rice"], "table": ["pasta"]}}"#, "input.json:1:16: null for an optional key: give a value, or leave the key out"),
        file("table_null", ARRANGE, br#"{"scene": {"pantry": ["rice"], "table": null}}"#, "invalid type: null, expected a sequence (null is not a value here: give one, or leave an optional key out)"),
        file("receptacle_null", ARRANGE, br#"{"scene": {"pantry": null, "table": ["pasta"]}}"#, "invalid type: null, expected a sequence (null is not a value here"),
        file("name_null", ARRANGE, br#"{"scene": {"pantry": [null], "table": ["pasta"]}}"#, r#"invalid type: null, expected an object name (a string such as "coffee mug") (null is not a value here"#),
        file("scene_null", ARRANGE, br#"{"scene": null}"#, "invalid type: null, expected a map of receptacle names (or ids \"1\", \"2\", …) and \"table\" to lists of object names (null is not a value here"),
        file("top_level_null", ARRANGE, b"null", "invalid type: null, expected a scene"),
        file("published_objects_null", SED, br#"{"objects": null, "scene": {"1": ["Bowl"]}}"#, "null for an optional key"),
        file("dataset_initial_null", EVAL, example("k1").replace(r#""initial": {"scene": {"1": ["Bowl"], "2": ["Apple"], "table": ["Cup"]}}"#, r#""initial": null"#).as_bytes(), "invalid type: null"),
        // --- JSON that is not a scene ---
        file("trailing_comma", ARRANGE, br#"{"scene": {"pantry": ["rice"],}}"#, "trailing comma"),
        file("empty_object", ARRANGE, b"{}", "missing field `scene`"),
        file("scene_is_a_list", ARRANGE, br#"{"scene": [["rice"]]}"#, "invalid type: sequence"),
        file("scene_twice", ARRANGE, br#"{"scene": {"a": ["x"], "table": ["y"]}, "scene": {"a": ["x"], "table": ["y"]}}"#, "duplicate field `scene`"),
        file("misspelt_key", ARRANGE, br#"{"scnee": {"a": ["x"], "table": ["y"]}}"#, "unknown field `scnee`"),
        file("nested_ten_thousand_deep_unclosed", ARRANGE, format!("{{\"placements\": {}", "[".repeat(10_000)).as_bytes(), "input.json:1:10015: EOF while parsing a list"),
        file("huge_number_as_a_name", ARRANGE, br#"{"scene": {"a": [1e999], "table": ["y"]}}"#, "number out of range"),
        file("truncated_in_a_string", ARRANGE, br#"{"scene": {"pantry": ["ri"#, "EOF while parsing a string"),
        file("trailing_characters", ARRANGE, format!("{good} x").as_bytes(), "trailing characters"),
        file("a_comment", ARRANGE, format!("// my kitchen\n{good}").as_bytes(), "input.json:1:1: expected value"),
        file("single_quotes", ARRANGE, b"{'scene': {}}", "key must be a string"),
        file("receptacle_named_table", ARRANGE, br#"{"scene": {"Table": ["x"], "table": ["y"]}}"#, r#"a receptacle may not be named "Table""#),
        file("receptacle_name_empty", ARRANGE, br#"{"scene": {"": ["x"], "table": ["y"]}}"#, r#"receptacle name "" is empty"#),
        file("object_name_blank", ARRANGE, br#"{"scene": {"a": ["  "], "table": ["y"]}}"#, r#"object name "  " is empty"#),
        file("nothing_on_the_table", ARRANGE, br#"{"scene": {"a": ["x"], "table": []}}"#, "nothing is on the table, so there is nothing to put away"),
        file("no_receptacles", ARRANGE, br#"{"scene": {"table": ["y"]}}"#, "no receptacles"),
        file("objects_list_disagrees", ARRANGE, br#"{"objects": ["rice"], "scene": {"pantry": ["rice"], "table": ["pasta"]}}"#, "objects list has 0 × pasta but the containers and table hold 1"),
        file("number_for_a_list", ARRANGE, br#"{"scene": {"pantry": 3, "table": ["y"]}}"#, "invalid type: integer `3`, expected a sequence"),
        file("object_for_a_name", ARRANGE, br#"{"scene": {"pantry": [{"a": 1}], "table": ["y"]}}"#, "invalid type: map, expected an object name"),
        // --- limits ---
        file("too_many_objects", ARRANGE, format!(r#"{{"scene": {{"bin": [], "table": [{}]}}}}"#, many.join(", ")).as_bytes(), "more than 500 objects; at most 500 are taken"),
        file("too_many_receptacles", ARRANGE, format!(r#"{{"scene": {{{}, "table": ["y"]}}}}"#, receptacles.join(", ")).as_bytes(), "more than 128 receptacles; at most 128 are taken"),
        // --- batch lines: every line answered, exit 2 at the end ---
        stdin("arrange_jsonl_bad_line", &["arrange", "--jsonl"], format!("{good}\nnot json\n").as_bytes(), r#"{"error":"line 2, column 2: expected ident","line":2}"#),
        stdin("schemas_jsonl_bad_byte", &["schemas", "--jsonl"], b"[\"Bo\xFFwl\"]\n", r#"{"error":"line 1, column 5: invalid UTF-8 (byte 0xff at offset 4); send UTF-8","line":1}"#),
        stdin("schemas_jsonl_null", &["schemas", "--jsonl"], b"[\"Bowl\", null]\n", "null is not a value here"),
        stdin("sed_jsonl_utf16", &["sed", "--jsonl"], &utf16le("{}\n"), "<stdin>:1:1: the input is UTF-16 (little-endian); send UTF-8"),
        stdin("arrange_jsonl_megabyte_name", &["arrange", "--jsonl"], format!(r#"{{"scene": {{"bin": ["cup"], "table": ["{mib}"]}}}}"#).as_bytes(), "(1,048,576 bytes)"),
        stdin("jsonl_count_on_stderr", &["sed", "--jsonl"], b"x\ny\n\nz\n", "3 of the input lines were bad"),
        // --- dataset files ---
        file("dataset_empty", EVAL, b"\n\n", "the file holds no examples"),
        file("dataset_garbage_line", EVAL, format!("{}\n\u{ff}\n", example("k1")).as_bytes(), "input.jsonl:2:1: expected value"),
        file("dataset_invalid_utf8", EVAL, &[example("k1").as_bytes(), b"\n\xFF\n"].concat(), "input.jsonl:2:1: invalid UTF-8 (byte 0xff at offset"),
        file("dataset_utf16", EVAL, &utf16le(&example("k1")), "the file is UTF-16 (little-endian); save it as UTF-8"),
        file("dataset_key_twice", EVAL, format!("{}\n{}\n", example("k1"), example("k1")).as_bytes(), r#"input.jsonl:2:1: example key "k1" appears twice"#),
        file("dataset_key_with_escape_twice", EVAL, format!("{}\n{}\n", example("k\\u001b"), example("k\\u001b")).as_bytes(), r#"example key "k\u{1b}" appears twice"#),
        file("dataset_missing_goal", EVAL, example("k1").replace(r#", "goal": {"scene": {"1": ["Bowl", "Cup"], "2": ["Apple"]}}"#, "").as_bytes(), "missing field `goal`"),
        file("dataset_unknown_schema", EVAL, example("k1").replace("\"class\"", "\"colour\"").as_bytes(), "unknown schema 'colour'"),
        // --- two scenes ---
        file("sed_unknown_object", SED, br#"{"scene": {"1": ["Bowel"]}}"#, "unknown object 'Bowel'; did you mean Bowl"),
        file("sed_named_receptacle", SED, good.as_bytes(), r#""pantry" is not a container id"#),
        usage("sed_missing_file", &["sed", "missing-a.json", "missing-b.json"], "cannot read missing-a.json"),
        // --- usage ---
        file("ask_below_out_of_range", &["arrange", "@", "--ask-below", "2"], good.as_bytes(), "ask_below must be a probability"),
        usage("ask_below_not_a_number", &["arrange", "x.json", "--ask-below", "x"], "invalid value 'x' for '--ask-below <P>'"),
        usage("unknown_method", &["eval", "--data", "x.jsonl", "--method", "nope"], "invalid value 'nope' for '--method"),
        usage("unknown_subcommand", &["frobnicate"], "unrecognized subcommand 'frobnicate'"),
        usage("arrange_without_a_scene", &["arrange"], "required arguments were not provided"),
        usage("a_folder_for_a_file", &["arrange", "/"], "cannot read /: Is a directory"),
    ]
}

/// Whether `s` holds characters a terminal would act on (controls but line breaks,
/// invisible and bidirectional-control code points).
fn hidden(s: &str) -> bool {
    consor_knowledge::terminal_safe(s) != s
}

#[test]
fn every_hostile_input_gets_its_exit_code_and_a_clear_bounded_message() {
    let cases = corpus();
    assert!(cases.len() >= 60, "{} cases", cases.len());
    let dir = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for case in cases {
        let mut stdin_bytes = Vec::new();
        let path = |ext: &str| dir.path().join(format!("input.{ext}"));
        match &case.input {
            Input::File(bytes) => {
                std::fs::write(path("json"), bytes).unwrap();
                std::fs::write(path("jsonl"), bytes).unwrap();
            }
            Input::Stdin(bytes) => stdin_bytes = bytes.clone(),
            Input::Nothing => {}
        }
        let args: Vec<String> = case
            .args
            .iter()
            .map(|a| match *a {
                "@" => path("json").display().to_string(),
                "@l" => path("jsonl").display().to_string(),
                a => a.to_string(),
            })
            .collect();
        let out = common::run(&args, &stdin_bytes, Some(dir.path()));
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        let mut wrong = Vec::new();
        if out.status.code() != Some(case.code) {
            wrong.push(format!(
                "exit {:?}, expected {}",
                out.status.code(),
                case.code
            ));
        }
        if stderr.contains("panicked") {
            wrong.push("a panic".to_string());
        }
        let said = format!("{stderr}{stdout}");
        if !said.contains(&case.fragment) {
            wrong.push(format!("no {:?}", case.fragment));
        }
        if stderr.trim().is_empty() {
            wrong.push("nothing on stderr".to_string());
        }
        if stderr.len() > 1_200 {
            wrong.push(format!("{} bytes on stderr", stderr.len()));
        }
        if hidden(&stderr) || hidden(&stdout) {
            wrong.push("hidden characters printed".to_string());
        }
        if !wrong.is_empty() {
            let shown: String = said.chars().take(400).collect();
            failures.push(format!(
                "{}: {}\n    got: {shown:?}",
                case.name,
                wrong.join("; ")
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
