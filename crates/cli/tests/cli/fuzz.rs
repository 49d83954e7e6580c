//! Seeded mutation fuzzing of everything consor reads: published scenes, scenes of a
//! home (named receptacles), dataset lines and `--jsonl` batches. Each mutant of a
//! valid input (strings replaced by names, keys and hostile text; bytes flipped,
//! inserted, deleted, repeated; JSON tokens, nulls, huge
//! numbers, control and bidirectional characters, invalid UTF-8, byte-order marks,
//! megabyte strings, deep nesting put in) must be either accepted, and then round-trip
//! (written and read back equal), or rejected with exit code 2 and one bounded,
//! terminal-safe message; never a panic or another exit code. The library and the
//! binary must agree on which.
//!
//! CI runs `CONSOR_FUZZ_CASES` (default 100) cases of each of the three kinds;
//! `scripts/fuzz` runs 10,000 of each and prints the counts.

use consor_dataset::{load_examples, write_examples, FileFormat};
use consor_scene::{decode_text, parse_named_scene, parse_scene, SceneError};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::process::Output;

use crate::common;
use std::cell::Cell;

/// A valid scene in the published format.
const PUBLISHED: &str =
    r#"{"scene": {"1": ["Bowl", "Cup"], "2": ["Apple"], "3": [], "table": ["Potato", "Book"]}}"#;
/// A valid scene of a home.
const NAMED: &str = r#"{"scene": {"top drawer": ["Folgers instant coffee", "tea bags"], "fridge": ["oat milk"], "table": ["green tea", "butter"]}}"#;
/// A valid two-line dataset file.
const DATASET: &str = concat!(
    r#"{"key": "k1", "schema": "class", "aliased": false, "edit_distance": 1, "initial": {"objects": ["Bowl", "Cup", "Apple"], "scene": {"1": ["Bowl"], "2": ["Apple"], "table": ["Cup"]}}, "goal": {"scene": {"1": ["Bowl", "Cup"], "2": ["Apple"]}}}"#,
    "\n",
    r#"{"key": "k2", "schema": "utility", "aliased": true, "edit_distance": 0, "initial": {"scene": {"1": ["Bowl", "Cup"], "2": ["Apple"]}}, "goal": {"scene": {"1": ["Bowl", "Cup"], "2": ["Apple"]}}}"#,
    "\n"
);

/// The longest message a rejection may print (source, position and the 400-character
/// bounded message, with room for a file name).
const MESSAGE_BOUND: usize = 1_200;

/// Text put into inputs: JSON structure, the values that parsers mishandle, hidden
/// and invalid bytes, and sizes.
fn tokens() -> Vec<Vec<u8>> {
    let mut t: Vec<Vec<u8>> = [
        "null",
        "\"",
        "\\",
        "{",
        "}",
        "[",
        "]",
        ",",
        ":",
        "0",
        "-1",
        "1e999",
        "-0",
        "true",
        "\"table\"",
        "\"objects\"",
        "\"scene\"",
        "\"1\"",
        "\"0\"",
        "\"999999999999999999999\"",
        "\\u0000",
        "\\ud800",
        "\\u202e",
        "\\n",
        "\u{1b}[2J",
        "\u{202e}",
        "\u{200b}",
        "\u{0}",
        "\r\n",
        "\n",
        "\t",
        "\"\": []",
        "Table",
        " table ",
        "{}",
        "[]",
        "[null]",
    ]
    .iter()
    .map(|s| s.as_bytes().to_vec())
    .collect();
    t.push(vec![0xFF]);
    t.push(vec![0xC3]);
    t.push(vec![0xEF, 0xBB, 0xBF]);
    t.push(vec![0xFF, 0xFE]);
    t.push(vec![0xED, 0xA0, 0x80]);
    t.push(format!("\"{}\"", "a".repeat(100_000)).into_bytes());
    t.push("[".repeat(5_000).into_bytes());
    t
}

/// JSON string contents put in place of a string of the input: object and receptacle
/// names, keys, schema names, and hostile text (escapes for control and bidirectional
/// characters, empty and blank names, non-ASCII, a long name).
fn strings() -> Vec<String> {
    let mut s: Vec<String> = [
        "Bowl",
        "Cup",
        "Apple",
        "Potato",
        "Book",
        "table",
        "Table",
        "1",
        "2",
        "3",
        "0",
        "",
        "  ",
        "k1",
        "k2",
        "class",
        "utility",
        "affordance",
        "ooe",
        "objects",
        "scene",
        "a\\u001b[2Jb",
        "\\u202eevil",
        "x\\u0000y",
        "fridge",
        "top drawer",
        "Folgers instant coffee",
        "é",
        "日本茶",
        "line\\nbreak",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    s.push("a".repeat(500));
    s
}

/// The byte ranges of the contents of the input's JSON strings (between the quotes).
fn string_spans(b: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'"' {
            let start = i + 1;
            let mut j = start;
            while j < b.len() && b[j] != b'"' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            spans.push((start, j.min(b.len())));
            i = j + 1;
        } else {
            i += 1;
        }
    }
    spans
}

/// One change to an input's bytes; positions are fractions of its length.
#[derive(Debug, Clone)]
enum Mutation {
    /// The contents of one of the input's strings replaced by one of [`strings`].
    String(prop::sample::Index, prop::sample::Index),
    Flip(prop::sample::Index, u8),
    Insert(prop::sample::Index, prop::sample::Index),
    Delete(prop::sample::Index, usize),
    Repeat(prop::sample::Index, usize, usize),
    Replace(prop::sample::Index, usize, prop::sample::Index),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    use prop::sample::Index;
    prop_oneof![
        6 => (any::<Index>(), any::<Index>()).prop_map(|(i, t)| Mutation::String(i, t)),
        1 => (any::<Index>(), any::<u8>()).prop_map(|(i, b)| Mutation::Flip(i, b)),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(i, t)| Mutation::Insert(i, t)),
        1 => (any::<Index>(), 1..40usize).prop_map(|(i, n)| Mutation::Delete(i, n)),
        1 => (any::<Index>(), 1..60usize, 1..4usize).prop_map(|(i, n, k)| Mutation::Repeat(i, n, k)),
        1 => (any::<Index>(), 1..12usize, any::<Index>())
            .prop_map(|(i, n, t)| Mutation::Replace(i, n, t)),
    ]
}

fn apply(input: &[u8], mutations: &[Mutation], tokens: &[Vec<u8>], strings: &[String]) -> Vec<u8> {
    let mut b = input.to_vec();
    for m in mutations {
        let at = |i: &prop::sample::Index, b: &Vec<u8>| i.index(b.len() + 1);
        match m {
            Mutation::String(i, t) => {
                let spans = string_spans(&b);
                if !spans.is_empty() {
                    let (start, end) = spans[i.index(spans.len())];
                    let text = strings[t.index(strings.len())].bytes();
                    b.splice(start..end, text);
                }
            }
            Mutation::Flip(i, x) if !b.is_empty() => {
                let k = i.index(b.len());
                b[k] = *x;
            }
            Mutation::Flip(..) => {}
            Mutation::Insert(i, t) => {
                let k = at(i, &b);
                b.splice(k..k, tokens[t.index(tokens.len())].iter().copied());
            }
            Mutation::Delete(i, n) => {
                let k = at(i, &b).min(b.len());
                b.drain(k..(k + n).min(b.len()));
            }
            Mutation::Repeat(i, n, times) => {
                let k = at(i, &b).min(b.len());
                let piece = b[k..(k + n).min(b.len())].to_vec();
                for _ in 0..*times {
                    b.splice(k..k, piece.iter().copied());
                }
            }
            Mutation::Replace(i, n, t) => {
                let k = at(i, &b).min(b.len());
                let end = (k + n).min(b.len());
                b.splice(k..end, tokens[t.index(tokens.len())].iter().copied());
            }
        }
    }
    b
}

/// Runs `consor ARGS`.
fn consor(args: &[&str], stdin: &[u8]) -> Output {
    common::run(args, stdin, None)
}

/// Whether a message is safe to print: no control, invisible or bidirectional
/// characters but line breaks.
fn terminal_safe(message: &str) -> bool {
    consor_knowledge::terminal_safe(message) == message
}

/// Checks a library rejection's message.
fn check_message(what: &str, message: &str) -> Result<(), TestCaseError> {
    prop_assert!(!message.trim().is_empty(), "{what}: empty message");
    prop_assert!(
        message.len() <= MESSAGE_BOUND,
        "{what}: a message of {} bytes: {}…",
        message.len(),
        message.chars().take(200).collect::<String>()
    );
    prop_assert!(
        terminal_safe(message) && !message.contains('\n'),
        "{what}: {message:?}"
    );
    Ok(())
}

/// Checks the binary's answer to a mutant the library `accepted` (or not).
fn check_exit(what: &str, out: &Output, accepted: bool) -> Result<(), TestCaseError> {
    let stderr = String::from_utf8_lossy(&out.stderr);
    prop_assert!(!stderr.contains("panicked"), "{what}: {stderr}");
    let want = if accepted { 0 } else { 2 };
    prop_assert_eq!(out.status.code(), Some(want), "{}: {}", what, stderr);
    if !accepted {
        prop_assert!(stderr.starts_with("error: "), "{what}: {stderr:?}");
        check_message(what, stderr.trim_end())?;
    }
    Ok(())
}

/// The number of cases of each kind.
fn cases() -> u32 {
    std::env::var("CONSOR_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100)
}

/// Runs `check` on `cases()` seeded mutants of `input` (it says whether the library
/// accepted the mutant), and prints how many were accepted and rejected.
fn fuzz(kind: &str, seed: u8, input: &str, check: impl Fn(&[u8]) -> Result<bool, TestCaseError>) {
    let (tokens, strings) = (tokens(), strings());
    let config = Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    };
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &[seed; 32]);
    let mut runner = TestRunner::new_with_rng(config, rng);
    let started = std::time::Instant::now();
    let (accepted, rejected) = (Cell::new(0usize), Cell::new(0usize));
    let result = runner.run(&prop::collection::vec(mutation(), 1..5), |ms| {
        let counter = match check(&apply(input.as_bytes(), &ms, &tokens, &strings))? {
            true => &accepted,
            false => &rejected,
        };
        counter.set(counter.get() + 1);
        Ok(())
    });
    let (a, r) = (accepted.get(), rejected.get());
    eprintln!(
        "fuzz {kind}: {} cases (shrinking included) in {:.1} s: {a} accepted and round-tripped, {r} rejected with exit 2 and a bounded message",
        a + r,
        started.elapsed().as_secs_f64()
    );
    if let Err(e) = result {
        panic!("fuzz {kind}: {e}");
    }
}

/// Reads a scene mutant with the library's `parse`: accepted, it must round-trip
/// (written, read back equal, written again the same); refused, its message must be
/// bounded. Returns whether it was accepted.
fn check_scene<S: serde::Serialize + PartialEq + std::fmt::Debug>(
    bytes: &[u8],
    what: &str,
    parse: fn(&str, &str) -> Result<S, SceneError>,
) -> Result<bool, TestCaseError> {
    match decode_text(bytes.to_vec(), "mutant.json").and_then(|t| parse(&t, "mutant.json")) {
        Ok(scene) => {
            let json = serde_json::to_string(&scene).unwrap();
            let back = parse(&json, "written")
                .map_err(|e| TestCaseError::fail(format!("written scene refused: {e}: {json}")))?;
            prop_assert_eq!(&back, &scene);
            prop_assert_eq!(serde_json::to_string(&back).unwrap(), json);
            Ok(true)
        }
        Err(e) => {
            check_message(what, &e.to_string())?;
            Ok(false)
        }
    }
}

/// Published scenes: the library (`parse_scene`) and `consor sed MUTANT GOOD` agree.
#[test]
fn published_scene_mutants_are_accepted_and_round_trip_or_rejected_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.json");
    std::fs::write(&good, PUBLISHED).unwrap();
    let file = dir.path().join("mutant.json");
    fuzz("published scenes", 1, PUBLISHED, |bytes| {
        let accepted = check_scene(bytes, "parse_scene", parse_scene)?;
        std::fs::write(&file, bytes).unwrap();
        let args = ["sed", file.to_str().unwrap(), good.to_str().unwrap()];
        check_exit("consor sed", &consor(&args, b""), accepted)?;
        Ok(accepted)
    });
}

/// Scenes of a home: the library (`parse_named_scene`) and `consor draw` agree; then
/// every mutant, one a line, goes through `consor arrange --jsonl`, which must answer
/// each line.
#[test]
fn named_scene_mutants_are_accepted_and_round_trip_or_rejected_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("mutant.json");
    let svg = dir.path().join("mutant.svg");
    let batch = std::cell::RefCell::new(Vec::<u8>::new());
    fuzz("scenes of a home", 2, NAMED, |bytes| {
        let accepted = check_scene(bytes, "parse_named_scene", parse_named_scene)?;
        std::fs::write(&file, bytes).unwrap();
        let args = [
            "draw",
            file.to_str().unwrap(),
            "--out",
            svg.to_str().unwrap(),
        ];
        check_exit("consor draw", &consor(&args, b""), accepted)?;
        let mut line: Vec<u8> = bytes
            .iter()
            .map(|&b| if b == b'\n' { b' ' } else { b })
            .collect();
        line.push(b'\n');
        batch.borrow_mut().extend(line);
        Ok(accepted)
    });
    let batch = batch.into_inner();
    let lines = batch
        .split(|&b| b == b'\n')
        .filter(|l| !String::from_utf8_lossy(l).trim().is_empty())
        .count();
    let out = consor(&["arrange", "--jsonl"], &batch);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    let answers: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .expect("UTF-8 answers")
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON answer"))
        .collect();
    // A UTF-16 byte-order mark on the first line stops the batch at once, by contract.
    if consor_scene::foreign_encoding(&batch).is_some() {
        assert_eq!(out.status.code(), Some(2));
        assert!(answers.is_empty());
        return;
    }
    assert_eq!(answers.len(), lines, "one answer per non-blank line");
    let bad = answers.iter().filter(|a| a.get("error").is_some()).count();
    for a in &answers {
        match a["error"].as_str() {
            Some(e) => {
                assert!(!e.is_empty() && e.len() <= MESSAGE_BOUND, "{a}");
                assert!(a["line"].as_u64().is_some_and(|n| n >= 1), "{a}");
            }
            None => assert!(a["placements"].is_array(), "{a}"),
        }
    }
    let code = if bad > 0 { 2 } else { 0 };
    assert_eq!(out.status.code(), Some(code), "{stderr}");
    eprintln!(
        "fuzz arrange --jsonl: {lines} lines answered, {} placed, {bad} refused",
        lines - bad
    );
}

/// Dataset files: the library (`load_examples`) accepts and round-trips, or rejects;
/// `consor eval` exits 2 on every rejected file (accepted ones are not evaluated here:
/// the uniform-prior bound takes a second a file).
#[test]
fn dataset_mutants_are_accepted_and_round_trip_or_rejected_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("mutant.jsonl");
    let written = dir.path().join("written.jsonl");
    fuzz("dataset lines", 3, DATASET, |bytes| {
        std::fs::write(&file, bytes).unwrap();
        match load_examples(&file) {
            Ok(examples) => {
                write_examples(&written, &examples, FileFormat::Consor).unwrap();
                let back = load_examples(&written)
                    .map_err(|e| TestCaseError::fail(format!("written file refused: {e}")))?;
                prop_assert_eq!(back, examples);
                Ok(true)
            }
            Err(e) => {
                check_message("load_examples", &e.to_string())?;
                let args = [
                    "eval",
                    "--data",
                    file.to_str().unwrap(),
                    "--method",
                    "oracle",
                ];
                check_exit("consor eval", &consor(&args, b""), false)?;
                Ok(false)
            }
        }
    });
}
