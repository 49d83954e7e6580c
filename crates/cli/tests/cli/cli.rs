//! The `consor` binary's contracts: output formats, exit codes and messages.

use consor_knowledge::{Knowledge, ObjectId};
use consor_scene::schema::is_aliased;
use serde_json::{json, Value};
use std::io::Write;
use std::path::Path;
use std::process::{Command, Output, Stdio};

use crate::common;

// ------------------------------------------------------------------ running it

/// Runs `consor ARGS` with `stdin` (empty when `None`).
fn consor(args: &[&str], stdin: Option<&str>) -> Output {
    consor_bytes(args, stdin.unwrap_or("").as_bytes())
}

/// Runs `consor ARGS` with `stdin` given as bytes (not necessarily UTF-8).
fn consor_bytes(args: &[&str], stdin: &[u8]) -> Output {
    let out = common::run(args, stdin, None);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains("panicked"),
        "consor {args:?} panicked: {stderr}"
    );
    out
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).expect("UTF-8 stdout")
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).expect("UTF-8 stderr")
}

/// Asserts success and returns stdout.
fn ok(args: &[&str], stdin: Option<&str>) -> String {
    let o = consor(args, stdin);
    assert_eq!(
        o.status.code(),
        Some(0),
        "consor {args:?} failed: {}",
        stderr(&o)
    );
    stdout(&o)
}

/// Asserts exit code 2 and returns stderr.
fn bad_input(args: &[&str], stdin: Option<&str>) -> String {
    let o = consor(args, stdin);
    assert_eq!(
        o.status.code(),
        Some(2),
        "consor {args:?}: stdout {:?} stderr {:?}",
        stdout(&o),
        stderr(&o)
    );
    let e = stderr(&o);
    assert!(
        !e.trim().is_empty(),
        "consor {args:?}: exit 2 without a message"
    );
    e
}

// ------------------------------------------------------------------ an independent model of the schemas

fn id(name: &str) -> ObjectId {
    Knowledge::builtin()
        .lookup(name)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn canonical(name: &str) -> String {
    Knowledge::builtin().name(id(name)).to_string()
}

/// Groups as the contract writes them: each sorted by canonical name, the groups sorted.
fn canonical_groups(mut groups: Vec<Vec<String>>) -> Value {
    groups.iter_mut().for_each(|g| g.sort());
    groups.sort();
    json!(groups)
}

/// Single-linkage clustering of the categories, cut at `threshold` (strictly below
/// links), written per docs/spec.md §3 from the knowledge's similarity functions; null when
/// everything ends up in one container.
fn clustering(
    names: &[&str],
    distance: impl Fn(ObjectId, ObjectId) -> f64,
    threshold: f64,
) -> Value {
    let mut cats: Vec<ObjectId> = Vec::new();
    let mut counts: Vec<usize> = Vec::new();
    for n in names {
        let i = id(n);
        match cats.iter().position(|&c| c == i) {
            Some(p) => counts[p] += 1,
            None => {
                cats.push(i);
                counts.push(1);
            }
        }
    }
    // union-find
    let mut parent: Vec<usize> = (0..cats.len()).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            i = p[i];
        }
        i
    }
    for a in 0..cats.len() {
        for b in a + 1..cats.len() {
            if distance(cats[a], cats[b]) < threshold {
                let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                parent[ra] = rb;
            }
        }
    }
    let mut groups: Vec<(usize, Vec<String>)> = Vec::new();
    for i in 0..cats.len() {
        let r = root(&mut parent, i);
        let names = std::iter::repeat_n(Knowledge::builtin().name(cats[i]).to_string(), counts[i]);
        match groups.iter_mut().find(|(g, _)| *g == r) {
            Some((_, g)) => g.extend(names),
            None => groups.push((r, names.collect())),
        }
    }
    if groups.len() < 2 {
        return Value::Null;
    }
    canonical_groups(groups.into_iter().map(|(_, g)| g).collect())
}

/// One-of-everything on the list as given: instance j of each category in container j.
fn ooe(names: &[&str]) -> Value {
    let mut groups: Vec<Vec<String>> = Vec::new();
    let mut seen: Vec<(String, usize)> = Vec::new();
    for n in names {
        let c = canonical(n);
        let j = match seen.iter_mut().find(|(s, _)| *s == c) {
            Some((_, k)) => {
                *k += 1;
                *k - 1
            }
            None => {
                seen.push((c.clone(), 1));
                0
            }
        };
        if groups.len() <= j {
            groups.push(Vec::new());
        }
        groups[j].push(c);
    }
    canonical_groups(groups)
}

/// The `--json` object for `names`, from the model above (aliased from the library).
fn expected_schemas(names: &[&str]) -> Value {
    let k = Knowledge::builtin();
    let ids: Vec<ObjectId> = names.iter().map(|n| id(n)).collect();
    json!({
        "class": clustering(names, |a, b| 1.0 - k.wup_similarity(a, b).unwrap(), 0.3),
        "utility": clustering(names, |a, b| 1.0 - k.retail_similarity(a, b).unwrap(), 0.59),
        "affordance": clustering(names, |a, b| k.affordance_distance(a, b).unwrap(), 0.4),
        "ooe": ooe(names),
        "aliased": is_aliased(k, &ids).unwrap(),
    })
}

/// The shape of the contract: exactly the five keys; each G null or a list of sorted
/// lists of canonical names, sorted, holding the input's objects.
fn assert_schemas_shape(v: &Value, names: &[&str]) {
    let obj = v
        .as_object()
        .unwrap_or_else(|| panic!("not an object: {v}"));
    let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
    keys.sort();
    assert_eq!(
        keys,
        ["affordance", "aliased", "class", "ooe", "utility"],
        "{v}"
    );
    let mut want: Vec<String> = names.iter().map(|n| canonical(n)).collect();
    want.sort();
    for s in ["class", "utility", "affordance", "ooe"] {
        let g = &obj[s];
        if g.is_null() {
            assert_ne!(s, "ooe", "ooe is never rejected: {v}");
            continue;
        }
        let groups: Vec<Vec<String>> =
            serde_json::from_value(g.clone()).unwrap_or_else(|e| panic!("{s}: {e}: {g}"));
        for grp in &groups {
            assert!(!grp.is_empty(), "{s}: empty container: {v}");
            assert!(
                grp.windows(2).all(|w| w[0] <= w[1]),
                "{s}: container not sorted: {v}"
            );
        }
        assert!(
            groups.windows(2).all(|w| w[0] <= w[1]),
            "{s}: containers not sorted: {v}"
        );
        if s != "ooe" {
            assert!(
                groups.len() >= 2,
                "{s}: a single container is rejected (null): {v}"
            );
        }
        let mut all: Vec<String> = groups.concat();
        all.sort();
        assert_eq!(all, want, "{s}: objects differ: {v}");
    }
    assert!(
        obj["aliased"].is_boolean() || obj["aliased"].is_null(),
        "{v}"
    );
    let any_rejected = ["class", "utility", "affordance"]
        .iter()
        .any(|s| obj[*s].is_null());
    if any_rejected {
        assert!(
            obj["aliased"].is_null(),
            "aliased must be null when a schema rejects: {v}"
        );
    }
}

// ------------------------------------------------------------------ consor schemas

const README_LIST: &[&str] = &[
    "Bowl",
    "Cup",
    "Apple",
    "Potato",
    "Book",
    "Newspaper",
    "Bowl",
];

#[test]
fn schemas_hand_verified_cases() {
    let k = Knowledge::builtin();
    let sim = |a: &str, b: &str| {
        (
            k.wup_similarity(id(a), id(b)).unwrap(),
            k.retail_similarity(id(a), id(b)).unwrap(),
            k.affordance_distance(id(a), id(b)).unwrap(),
        )
    };
    // Apple–Potato and Bowl–Cup are linked under every clustering schema, no cross pair
    // is: class 1 − WuP (0.294, 0.176 < 0.3), utility 1 − retail (0.5 < 0.59),
    // affordance Jaccard (0 < 0.4); the cross pairs are ≥ 0.579, ≥ 0.81, 0.5.
    let (w, r, a) = sim("Apple", "Potato");
    assert!((w - 0.706).abs() < 1e-3 && 1.0 - w < 0.3 && 1.0 - r < 0.59 && a < 0.4);
    let (w, r, a) = sim("Bowl", "Cup");
    assert!((w - 0.824).abs() < 1e-3 && 1.0 - w < 0.3 && 1.0 - r < 0.59 && a < 0.4);
    for (x, y) in [
        ("Apple", "Cup"),
        ("Apple", "Bowl"),
        ("Potato", "Cup"),
        ("Potato", "Bowl"),
    ] {
        let (w, r, a) = sim(x, y);
        assert!(1.0 - w >= 0.3 && 1.0 - r >= 0.59 && a >= 0.4, "{x}-{y}");
    }
    let two = json!([["Apple", "Potato"], ["Bowl", "Cup"]]);
    let want = json!({
        "class": two, "utility": two, "affordance": two,
        "ooe": [["Apple", "Bowl", "Cup", "Potato"]],
        // three schemas agree, ooe has one container: nothing to confuse
        "aliased": false,
    });
    let out = ok(
        &["schemas", "--jsonl"],
        Some("[\"Apple\",\"Potato\",\"Cup\",\"Bowl\"]\n"),
    );
    assert_eq!(serde_json::from_str::<Value>(out.trim()).unwrap(), want);

    // Bowl and Cup are linked under every clustering schema: one container, rejected;
    // ooe on the list as given: the second Bowl alone
    let out = ok(
        &["schemas", "--jsonl"],
        Some("[\"Bowl\", \"Bowl\", \"Cup\"]\n"),
    );
    let want = json!({"class": null, "utility": null, "affordance": null, "ooe": [["Bowl"], ["Bowl", "Cup"]], "aliased": null});
    assert_eq!(serde_json::from_str::<Value>(out.trim()).unwrap(), want);
}

#[test]
fn schemas_jsonl_one_object_per_line() {
    let lists: &[&[&str]] = &[
        &["Apple", "Potato", "Cup", "Bowl"],
        &["Bowl", "Bowl", "Cup"],
        // aliased: class and affordance both give 3 containers, differently
        &["AluminumFoil", "BasketBall", "Bread", "Egg"],
        // other spellings
        &[
            "bowl",
            "Soap Dispenser",
            "basket ball",
            "Cup",
            "Candle",
            "toilet paper",
            "Book",
        ],
        README_LIST,
        &["Cup"],
        &["Book", "Newspaper", "Pen", "Pencil", "Pen"],
        &[
            "Apple", "Tomato", "Potato", "Bowl", "Plate", "Egg", "Bread", "Lettuce",
        ],
    ];
    // a blank line is skipped
    let mut input = String::new();
    for (i, l) in lists.iter().enumerate() {
        input.push_str(&serde_json::to_string(l).unwrap());
        input.push('\n');
        if i == 2 {
            input.push_str("   \n");
        }
    }
    let out = ok(&["schemas", "--jsonl"], Some(&input));
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), lists.len(), "{out}");
    for (line, names) in lines.iter().zip(lists) {
        let v: Value = serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}"));
        assert_schemas_shape(&v, names);
        assert_eq!(v, expected_schemas(names), "{names:?}");
    }
    let aliased: Vec<Value> = lines
        .iter()
        .map(|l| serde_json::from_str::<Value>(l).unwrap()["aliased"].clone())
        .collect();
    assert_eq!(aliased[..3], [json!(false), Value::Null, json!(true)]);
    // the aliased example, by hand: same container count, different goals
    let v: Value = serde_json::from_str(lines[2]).unwrap();
    assert_eq!(
        v["class"].as_array().unwrap().len(),
        v["affordance"].as_array().unwrap().len()
    );
    assert_ne!(v["class"], v["affordance"]);
    // the spellings came out canonical and sorted
    let v: Value = serde_json::from_str(lines[3]).unwrap();
    assert_eq!(
        v["ooe"],
        json!([[
            "BasketBall",
            "Book",
            "Bowl",
            "Candle",
            "Cup",
            "SoapBottle",
            "ToiletPaper"
        ]])
    );
    // empty input: no output
    assert_eq!(ok(&["schemas", "--jsonl"], Some("")), "");
}

/// Runs a `--jsonl` command that must exit 2, and returns its answers, one per line.
fn jsonl_answers(args: &[&str], input: &str) -> Vec<Value> {
    let o = consor(args, Some(input));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("of the input lines were bad"),
        "{}",
        stderr(&o)
    );
    stdout(&o)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l}: {e}")))
        .collect()
}

#[test]
fn schemas_jsonl_answers_every_line_naming_the_bad_ones() {
    let good = "[\"Bowl\", \"Apple\"]\n";
    let input = [
        good,
        "[\"Bowl\", \"Bowel\"]\n",
        "[\"Bowl\", \n",
        "\n",
        "{\"objects\": [\"Bowl\"]}\n",
        "[\"Bowl\", 3]\n",
        "[]\n",
        // CD has no WordNet synset: the class schema cannot be applied
        "[\"CD\", \"Bowl\"]\n",
        good,
    ]
    .concat();
    let answers = jsonl_answers(&["schemas", "--jsonl"], &input);
    let error = |v: &Value| v["error"].as_str().map(str::to_string);
    let expected: [(Option<usize>, &str); 8] = [
        (None, ""),
        (Some(2), "line 2: unknown object 'Bowel'; did you mean Bowl"),
        (
            Some(3),
            "line 3, column 9: expected a JSON array of object names: EOF",
        ),
        (
            Some(5),
            "line 5, column 1: expected a JSON array of object names: invalid type: map",
        ),
        (
            Some(6),
            "line 6, column 10: expected a JSON array of object names: invalid type: integer `3`",
        ),
        (Some(7), "line 7: no objects"),
        (
            Some(8),
            "line 8: the class schema needs knowledge that CD does not have",
        ),
        (None, ""),
    ];
    assert_eq!(answers.len(), expected.len(), "{answers:?}");
    for (v, (line, fragment)) in answers.iter().zip(expected) {
        match line {
            None => {
                assert!(error(v).is_none(), "{v}");
                assert_eq!(v["ooe"], json!([["Apple", "Bowl"]]), "{v}");
            }
            Some(n) => {
                assert_eq!(v["line"], n, "{v}");
                assert_eq!(v.as_object().unwrap().len(), 2, "{v}");
                let e = error(v).unwrap();
                assert!(e.starts_with(fragment), "line {n}: {e}");
            }
        }
    }
}

#[test]
fn schemas_json_and_table() {
    let names = ["Bowl", "Cup", "Apple", "Potato"];
    let out = ok(
        &["schemas", "--json", "Bowl", "Cup", "Apple", "Potato"],
        None,
    );
    assert_eq!(out.lines().count(), 1, "{out}");
    let v: Value = serde_json::from_str(out.trim()).unwrap();
    assert_schemas_shape(&v, &names);
    assert_eq!(v, expected_schemas(&names));
    let via_jsonl = ok(
        &["schemas", "--jsonl"],
        Some("[\"Bowl\", \"Cup\", \"Apple\", \"Potato\"]\n"),
    );
    assert_eq!(v, serde_json::from_str::<Value>(via_jsonl.trim()).unwrap());

    let table = ok(&["schemas", "Bowl", "Cup", "Apple", "Potato"], None);
    assert!(
        table.starts_with("4 objects of 4 categories: Bowl, Cup, Apple, Potato"),
        "{table}"
    );
    for word in ["class", "utility", "affordance", "ooe", "aliased: no"] {
        assert!(table.contains(word), "{word}: {table}");
    }
    assert!(
        table.contains("1: Apple, Potato") && table.contains("2: Bowl, Cup"),
        "{table}"
    );
    let table = ok(
        &["schemas"]
            .iter()
            .copied()
            .chain(README_LIST.iter().copied())
            .collect::<Vec<_>>(),
        None,
    );
    assert!(
        table
            .starts_with("7 objects of 6 categories: Bowl ×2, Cup, Apple, Potato, Book, Newspaper"),
        "{table}"
    );
    assert!(table.contains("3: Bowl, Bowl, Cup"), "{table}");
    let rejected = ok(&["schemas", "Bowl", "Cup"], None);
    assert!(rejected.contains("rejected"), "{rejected}");
    assert!(rejected.contains("aliased: undefined"), "{rejected}");
}

#[test]
fn schemas_unknown_name_suggests() {
    let e = bad_input(&["schemas", "Bowel"], None);
    assert!(e.contains("unknown object 'Bowel'"), "{e}");
    assert!(e.contains("did you mean Bowl"), "{e}");
    let e = bad_input(&["schemas", "--json", "Cup", "Spoonn"], None);
    assert!(e.contains("did you mean Spoon"), "{e}");
}

#[test]
fn usage_errors_exit_2() {
    for args in [
        &["schemas", "--bogus", "Bowl"][..],
        &["schemas"][..],
        &["schemas", "--json", "--jsonl"][..],
        &["sed", "only-one.json"][..],
        &["frobnicate"][..],
        &["dataset"][..],
        &["dataset", "--out", "x", "--seed", "minus-one"][..],
        &["dataset", "--out", "x", "--format", "csv"][..],
    ] {
        let o = consor(args, None);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stdout(&o).is_empty(), "{args:?}");
        assert!(!stderr(&o).is_empty(), "{args:?}");
    }
}

// ------------------------------------------------------------------ consor sed

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn sed_of_two_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: &[(&str, &str, &str)] = &[
        // Cup stays in 1 or (better) containers swap: Bowl and Apple stay, Cup moves
        (
            r#"{"scene": {"1": ["Bowl", "Cup"], "2": ["Apple"]}}"#,
            r#"{"scene": {"1": ["Apple", "Cup"], "2": ["Bowl"]}}"#,
            "1",
        ),
        // the same arrangement with the containers renamed
        (
            r#"{"scene": {"1": ["Bowl", "Cup"], "2": ["Apple"]}}"#,
            r#"{"scene": {"2": ["Bowl", "Cup"], "1": ["Apple"]}}"#,
            "0",
        ),
        // a table object to put away
        (
            r#"{"scene": {"1": ["Bowl"], "2": ["Apple"], "table": ["Cup"]}}"#,
            r#"{"scene": {"1": ["Apple"], "2": ["Cup", "Bowl"]}}"#,
            "1",
        ),
        // 6 objects; the best matchings keep 3 (A1→B2 keeps Bowl+Cup, A2→B1 or B3 one)
        (
            r#"{"scene": {"1": ["Bowl", "Bowl", "Cup"], "2": ["Apple", "Potato"], "3": ["Book"]}}"#,
            r#"{"objects": ["Bowl", "Apple", "Bowl", "Cup", "Book", "Potato"], "scene": {"1": ["Bowl", "Apple"], "2": ["Bowl", "Cup", "Book"], "3": ["Potato"]}}"#,
            "3",
        ),
        // different numbers of containers
        (
            r#"{"scene": {"1": ["Bowl", "Cup"], "2": ["Apple"]}}"#,
            r#"{"scene": {"1": ["Bowl", "Cup", "Apple"], "2": [], "3": []}}"#,
            "inf",
        ),
        // different objects
        (
            r#"{"scene": {"1": ["Bowl", "Cup"], "2": ["Apple"]}}"#,
            r#"{"scene": {"1": ["Bowl", "Cup"], "2": ["Potato"]}}"#,
            "inf",
        ),
        (
            r#"{"scene": {"1": ["Bowl", "Cup"], "2": ["Apple"]}}"#,
            r#"{"scene": {"1": ["Bowl", "Cup"], "2": ["Apple", "Apple"]}}"#,
            "inf",
        ),
    ];
    for (i, (a, b, want)) in cases.iter().enumerate() {
        let pa = write(d, &format!("a{i}.json"), a);
        let pb = write(d, &format!("b{i}.json"), b);
        assert_eq!(
            ok(&["sed", &pa, &pb], None),
            format!("{want}\n"),
            "{a} vs {b}"
        );
        assert_eq!(
            ok(&["sed", &pb, &pa], None),
            format!("{want}\n"),
            "symmetric: {b} vs {a}"
        );
        // `-` reads the first scene from stdin
        assert_eq!(
            ok(&["sed", "-", &pb], Some(a)),
            format!("{want}\n"),
            "stdin: {a} vs {b}"
        );
    }
}

#[test]
fn sed_malformed_file_exit_2_with_position() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = write(d, "good.json", r#"{"scene": {"1": ["Bowl"]}}"#);
    let bad = write(
        d,
        "bad.json",
        "{\"scene\": {\n  \"1\": [\"Bowl\", \"Cup\"],\n  \"x\": [\"Apple\"]}}\n",
    );
    let e = bad_input(&["sed", &good, &bad], None);
    assert!(
        e.contains(&format!("{bad}:3:5: \"x\" is not a container id")),
        "{e}"
    );
    let e = bad_input(&["sed", &bad, &good], None);
    assert!(e.contains(&format!("{bad}:3:5:")), "{e}");
    let truncated = write(d, "truncated.json", "{\"scene\": {\"1\": [\"Bowl\"");
    let e = bad_input(&["sed", &good, &truncated], None);
    assert!(
        e.contains(&format!("{truncated}:1:")) && e.contains("EOF"),
        "{e}"
    );
    let unknown = write(d, "unknown.json", "{\"scene\": {\"1\": [\"Bowel\"]}}");
    let e = bad_input(&["sed", &unknown, &good], None);
    assert!(
        e.contains(&format!("{unknown}:1:24:")) && e.contains("did you mean Bowl"),
        "{e}"
    );
    let e = bad_input(&["sed", "-", &good], Some("[1, 2"));
    assert!(e.contains("<stdin>:1:"), "{e}");
    let missing = d.join("missing.json").display().to_string();
    let e = bad_input(&["sed", &good, &missing], None);
    assert!(e.contains("missing.json"), "{e}");
}

#[test]
fn sed_jsonl() {
    let pair = |a: &str, b: &str| format!("{{\"a\": {a}, \"b\": {b}}}\n");
    let x = r#"{"scene": {"1": ["Bowl", "Cup"], "2": ["Apple"]}}"#;
    let y = r#"{"scene": {"1": ["Apple", "Cup"], "2": ["Bowl"]}}"#;
    let z = r#"{"scene": {"2": ["Bowl", "Cup"], "1": ["Apple"]}}"#;
    let w = r#"{"scene": {"1": ["Bowl", "Cup", "Apple"], "2": [], "3": []}}"#;
    let input = [
        pair(x, y),
        pair(x, z),
        "\n".to_string(),
        pair(x, w),
        pair(y, x),
    ]
    .concat();
    let out = ok(&["sed", "--jsonl"], Some(&input));
    let got: Vec<Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(
        got,
        [
            json!({"sed": 1}),
            json!({"sed": 0}),
            json!({"sed": null}),
            json!({"sed": 1})
        ],
        "{out}"
    );
    for v in &got {
        assert_eq!(v.as_object().unwrap().len(), 1, "{v}");
    }
    // bad lines are answered with their line and column, the others still answered
    let input = [
        pair(x, y),
        pair(x, r#"{"scene": {"1": ["Bowel"]}}"#),
        format!("{{\"a\": {x}}}\n"),
        "xyz\n".to_string(),
        pair(x, z),
    ]
    .concat();
    let answers = jsonl_answers(&["sed", "--jsonl"], &input);
    assert_eq!(answers.len(), 5, "{answers:?}");
    assert_eq!(answers[0], json!({"sed": 1}));
    assert_eq!(answers[4], json!({"sed": 0}));
    for (i, fragment) in [
        (1, "did you mean Bowl"),
        (2, "missing field `b`"),
        (3, "line 4, column 1: expected value"),
    ] {
        assert_eq!(answers[i]["line"], i + 1, "{}", answers[i]);
        let e = answers[i]["error"].as_str().unwrap();
        assert!(e.starts_with(&format!("line {}, column ", i + 1)), "{e}");
        assert!(e.contains(fragment), "{e}");
    }
}

// ------------------------------------------------------------------ consor dataset

const SPLITS: [&str; 5] = ["train", "val", "test", "unseen-test", "unseen-val"];

fn dataset(out: &Path, seed: &str, extra: &[&str]) -> Output {
    let out = out.display().to_string();
    let mut args = vec![
        "dataset",
        "--out",
        &out,
        "--goal-scenes-per-schema",
        "40",
        "--unseen-goal-scenes-per-schema",
        "8",
        "--seed",
        seed,
    ];
    args.extend_from_slice(extra);
    consor(&args, None)
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn dataset_is_reproducible_and_both_formats_agree() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b, c, p) = (
        tmp.path().join("a"),
        tmp.path().join("b"),
        tmp.path().join("c"),
        tmp.path().join("p"),
    );
    for dir in [&a, &b] {
        let o = dataset(dir, "7", &[]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert!(stdout(&o).contains("train"), "{}", stdout(&o));
    }
    let mut names: Vec<String> = SPLITS.iter().map(|s| format!("{s}.jsonl")).collect();
    names.push("stats.json".to_string());
    for n in &names {
        let (x, y) = (read(&a.join(n)), read(&b.join(n)));
        assert!(!x.is_empty(), "{n} is empty");
        assert!(x == y, "{n} differs between two runs with seed 7");
    }
    let mut listed: Vec<String> = std::fs::read_dir(&a)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    listed.sort();
    let mut want = names.clone();
    want.sort();
    assert_eq!(listed, want, "files in the output folder");
    let stats: Value =
        serde_json::from_slice(&read(&a.join("stats.json"))).expect("stats.json is JSON");
    assert!(stats.is_object(), "{stats}");

    let o = dataset(&c, "8", &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        read(&c.join("train.jsonl")) != read(&a.join("train.jsonl")),
        "seed 8 gave seed 7's train.jsonl"
    );

    let o = dataset(&p, "7", &["--format", "published"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for s in SPLITS {
        assert!(
            !p.join(format!("{s}.jsonl")).exists(),
            "{s}.jsonl in the published folder"
        );
        let published = consor_dataset::load_examples(&p.join(format!("{s}.json"))).unwrap();
        let jsonl = consor_dataset::load_examples(&a.join(format!("{s}.jsonl"))).unwrap();
        assert!(!jsonl.is_empty(), "{s}");
        assert_eq!(published.len(), jsonl.len(), "{s}");
        for (x, y) in published.iter().zip(&jsonl) {
            assert_eq!(x.key, y.key, "{s}");
            assert_eq!(x.schema, y.schema, "{s} {}", x.key);
            assert_eq!(x.aliased, y.aliased, "{s} {}", x.key);
            assert_eq!(x.edit_distance, y.edit_distance, "{s} {}", x.key);
            assert_eq!(x.initial, y.initial, "{s} {}", x.key);
            assert_eq!(x.goal, y.goal, "{s} {}", x.key);
        }
        let text = String::from_utf8(read(&p.join(format!("{s}.json")))).unwrap();
        assert!(
            text.starts_with("{\n    \""),
            "{s}.json is not indented by 4"
        );
    }
    assert!(
        read(&p.join("stats.json")) == read(&a.join("stats.json")),
        "stats.json depends on the format"
    );
}

#[test]
fn dataset_bad_configuration_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("y").display().to_string();
    let e = bad_input(
        &[
            "dataset",
            "--out",
            &out,
            "--goal-scenes-per-schema",
            "3",
            "--unseen-goal-scenes-per-schema",
            "8",
        ],
        None,
    );
    assert!(e.contains("--goal-scenes-per-schema"), "{e}");
    let e = bad_input(&["dataset", "--out", &out, "--unknown-flag"], None);
    assert!(e.contains("--unknown-flag"), "{e}");
    assert!(!tmp.path().join("y").join("train.jsonl").exists());
}

#[test]

fn sed_scene_level_errors_name_a_real_position() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = write(d, "good.json", r#"{"scene": {"1": ["Bowl"]}}"#);
    for (name, text) in [
        (
            "no-containers.json",
            "{\"scene\": {\n  \"table\": [\"Bowl\"]\n}}\n",
        ),
        (
            "mismatch.json",
            "{\"objects\": [\"Cup\"],\n \"scene\": {\"1\": [\"Bowl\"]}}\n",
        ),
    ] {
        let p = write(d, name, text);
        let e = bad_input(&["sed", &good, &p], None);
        assert!(e.contains(&format!("{p}:")), "{e}");
        assert!(!e.contains(&format!("{p}:0:0:")), "no position: {e}");
    }
}

// ------------------------------------------------- free-text names and named receptacles

const KITCHEN: &str = r#"{"scene": {"pantry": ["Folgers instant coffee", "rice"],
    "top drawer": ["fork", "soup spoon"], "fridge shelf": ["cheddar cheese"],
    "table": ["ground coffee", "teaspoon", "mozzarella"]}}"#;

#[test]
fn arrange_places_free_text_into_named_receptacles() {
    let o = consor(&["arrange", "-", "--json"], Some(KITCHEN));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let keys: Vec<&str> = v["scene"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    assert_eq!(keys, ["pantry", "top drawer", "fridge shelf", "table"]);
    assert_eq!(v["scene"]["table"], serde_json::json!([]));
    assert!(v["method"].as_str().unwrap().starts_with("consor-evidence"));
    // A rule for every receptacle that holds something, keyed by its name.
    let rules = v["rules"].as_object().unwrap();
    let ruled: Vec<&str> = rules.keys().map(String::as_str).collect();
    assert_eq!(ruled, ["pantry", "top drawer", "fridge shelf"]);
    assert!(
        rules.values().all(|r| !r.as_str().unwrap().is_empty()),
        "{rules:?}"
    );
    let placements = v["placements"].as_array().unwrap();
    for p in placements {
        let prob = p["probability"].as_f64().unwrap();
        let next = p["runner_up"]["probability"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&prob) && next <= prob, "{p}");
        assert!(p["runner_up"]["container"].is_string(), "{p}");
        assert_ne!(p["runner_up"]["container"], p["container"], "{p}");
        assert!(!p["principle"].as_str().unwrap().is_empty(), "{p}");
    }
    assert_eq!(v["ask"], serde_json::json!([]));
    let to = |o: &str| {
        placements.iter().find(|p| p["object"] == o).unwrap()["container"]
            .as_str()
            .unwrap()
            .to_string()
    };
    // Hand-made: each has one obvious home among the placed objects.
    assert_eq!(to("ground coffee"), "pantry");
    assert_eq!(to("teaspoon"), "top drawer");
    assert_eq!(to("mozzarella"), "fridge shelf");
    assert_eq!(placements[0]["because"][0], "Folgers instant coffee");
    // The output reads back as a scene with nothing left to place.
    let again = consor(&["arrange", "-"], Some(&v.to_string()));
    assert_eq!(again.status.code(), Some(2));
    assert!(stderr(&again).contains("nothing is on the table"));

    let o = consor(&["arrange", "-"], Some(KITCHEN));
    let out = stdout(&o);
    assert!(
        out.contains("consor-evidence")
            && out.contains("+mozzarella")
            && out.contains("probability"),
        "{out}"
    );
    assert!(out.contains("pantry:"), "{out}");
    assert!(out.contains("what each container holds"), "{out}");
    assert!(out.contains(rules["pantry"].as_str().unwrap()), "{out}");
}

#[test]
fn arrange_ask_below_prints_the_questions() {
    let o = consor(&["arrange", "-", "--ask-below", "1"], Some(KITCHEN));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("left on the table, to ask:"), "{out}");
    for object in ["ground coffee", "teaspoon", "mozzarella"] {
        assert!(
            out.contains(&format!("Should the {object} go with the ")),
            "{out}"
        );
    }
    let o = consor(
        &["arrange", "-", "--ask-below", "1", "--json"],
        Some(KITCHEN),
    );
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["ask"].as_array().unwrap().len(), 3);
    assert_eq!(v["scene"]["table"].as_array().unwrap().len(), 3);
    assert_eq!(v["placements"], serde_json::json!([]));
    let o = consor(&["arrange", "-", "--ask-below", "2"], Some(KITCHEN));
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("ask_below must be a probability"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn arrange_jsonl_answers_every_line() {
    let input = format!(
        "{}\n{{\"scene\": {{\"table\": [\"cup\"], \"Table\": []}}}}\nnot json\n{}\n",
        KITCHEN.replace('\n', " "),
        r#"{"scene": {"1": ["Apple"], "2": ["Book"], "table": ["Potato"]}}"#
    );
    let o = consor(&["arrange", "--jsonl"], Some(&input));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let lines: Vec<Value> = stdout(&o)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 4);
    assert_eq!(lines[0]["placements"].as_array().unwrap().len(), 3);
    assert!(
        lines[1]["error"]
            .as_str()
            .unwrap()
            .contains("may not be named \"Table\""),
        "{}",
        lines[1]
    );
    assert_eq!(lines[1]["line"], 2);
    assert!(
        lines[2]["error"]
            .as_str()
            .unwrap()
            .starts_with("line 3, column 2: expected ident"),
        "{}",
        lines[2]
    );
    // Published keys keep numbers as receptacle ids.
    assert!(lines[3]["method"]
        .as_str()
        .unwrap()
        .starts_with("consor-evidence"));
    assert!(lines[3]["placements"][0]["container"].is_u64());
    let rules: Vec<&String> = lines[3]["rules"].as_object().unwrap().keys().collect();
    assert_eq!(rules, ["1", "2"]);
    assert!(stderr(&o).contains("2 of the input lines were bad"));
    // All good: exit 0.
    let o = consor(
        &["arrange", "--jsonl"],
        Some(&format!("{}\n", KITCHEN.replace('\n', " "))),
    );
    assert_eq!(o.status.code(), Some(0));
}

#[test]
fn arrange_keeps_the_benchmark_model_by_name() {
    let known = r#"{"scene": {"1": ["Apple"], "2": ["Book"], "table": ["Potato"]}}"#;
    let o = consor(
        &["arrange", "-", "--model", "consor-benchmark", "--json"],
        Some(known),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(v["method"]
        .as_str()
        .unwrap()
        .starts_with("consor-benchmark"));
    assert!(v["placements"][0]["similarity"].is_f64());
    assert!(v["placements"][0]["probability"].is_null());
    assert_eq!(v["placements"][0]["container"], 1);
    assert_eq!(v["placements"][0]["runner_up"]["container"], 2);
    assert!(v["placements"][0]["runner_up"]["similarity"].is_f64());
    // Similarities are no probabilities to ask below.
    let o = consor(
        &[
            "arrange",
            "-",
            "--model",
            "consor-benchmark",
            "--ask-below",
            "0.5",
        ],
        Some(known),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not probabilities"), "{}", stderr(&o));
    // It knows only the benchmark's objects, and says so.
    let o = consor(
        &["arrange", "-", "--model", "consor-benchmark"],
        Some(KITCHEN),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("67 ConSOR objects"), "{}", stderr(&o));
    let o = consor(&["arrange", "-", "--model", "no/such.ckpt"], Some(KITCHEN));
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no/such.ckpt"), "{}", stderr(&o));
}

#[test]
fn arrange_refuses_bad_scenes_with_exit_2() {
    for (scene, want) in [
        (
            r#"{"scene": {"bin": [""], "table": ["cup"]}}"#,
            "object name \"\" is empty",
        ),
        (r#"{"scene": {"table": ["cup"]}}"#, "no receptacles"),
        (
            r#"{"scene": {"bin": [], " bin": [], "table": ["cup"]}}"#,
            "appears twice",
        ),
        (
            r#"{"scene": {"table ": [], "bin": [], "table": ["cup"]}}"#,
            "may not be named",
        ),
    ] {
        let o = consor(&["arrange", "-"], Some(scene));
        assert_eq!(o.status.code(), Some(2), "{scene}");
        assert!(stderr(&o).contains(want), "{scene}: {}", stderr(&o));
    }
}

#[test]
fn knowledge_describes_known_and_unknown_names_in_order() {
    let o = consor(
        &[
            "knowledge",
            "--json",
            "Folgers instant coffee",
            "bowl",
            "dark purple socks",
        ],
        None,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let v = v.as_array().unwrap();
    assert_eq!(v.len(), 3);
    assert_eq!(v[0]["name"], "Folgers instant coffee");
    assert_eq!(v[0]["known"], false);
    assert_eq!(v[0]["synset"]["name"], "instant_coffee.n.01");
    assert_eq!(v[1]["known"], true);
    assert_eq!(v[1]["known_object"], "Bowl");
    assert_eq!(v[2]["synset"]["name"], "sock.n.01");
    for e in v {
        assert_eq!(e["nearest_known"].as_array().unwrap().len(), 3);
        assert_eq!(e["affordances"].as_array().unwrap().len(), 6);
        assert!(e["retail"]["confidence"].as_f64().unwrap() <= 1.0);
    }
    let out = stdout(&consor(&["knowledge", "hammer"], None));
    assert!(
        out.contains("hammer.n.02") && out.contains("hand_tool.n.01"),
        "{out}"
    );
    let o = consor(&["knowledge", ""], None);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn knowledge_takes_any_number_of_names_from_the_command_line_or_stdin() {
    // 250 names: past the server's cap of 200 a request, which the command line batches.
    let names: Vec<String> = (1..=250).map(|i| format!("spare widget {i}")).collect();
    let mut args = vec!["knowledge", "--json"];
    args.extend(names.iter().map(String::as_str));
    // Which names are answered does not depend on the embedding, and MiniLM embeds the
    // 500 new names in a fifth of MPNet's time (the test took 20 s with MPNet).
    let consor = |args: &[&str], stdin: Option<&str>| {
        common::run_with(
            args,
            stdin.unwrap_or("").as_bytes(),
            None,
            &[("CONSOR_EMBEDDING", "minilm")],
        )
    };
    let names_answered = |o: &Output| -> Vec<String> {
        assert_eq!(o.status.code(), Some(0), "{}", stderr(o));
        let v: Value = serde_json::from_str(&stdout(o)).unwrap();
        v.as_array()
            .unwrap()
            .iter()
            .map(|e| e["name"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(names_answered(&consor(&args, None)), names);
    // The same from stdin, one a line, CRLF and blank lines taken.
    let text = names.join("\r\n") + "\n\n";
    assert_eq!(
        names_answered(&consor(&["knowledge", "--json", "-"], Some(&text))),
        names
    );
    let o = consor(&["knowledge", "-"], Some("\n  \n"));
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("stdin holds no names"),
        "{}",
        stderr(&o)
    );
}

// ------------------------------------------------------------------ consor serve

#[test]
fn serve_prints_its_address_answers_and_stops_on_sigterm() {
    use std::io::{BufRead, BufReader, Read};
    let mut child = Command::new(env!("CARGO_BIN_EXE_consor"))
        .args(["serve", "--addr", "127.0.0.1:0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start consor serve");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert!(
        line.starts_with("consor serve: listening on http://127.0.0.1:"),
        "{line}"
    );
    assert!(line.contains("consor-evidence"), "{line}");
    let addr = line
        .split("http://")
        .nth(1)
        .unwrap()
        .split_whitespace()
        .next()
        .unwrap()
        .to_string();
    let mut stream = std::net::TcpStream::connect(&addr).unwrap();
    stream
        .write_all(b"GET /v1/health HTTP/1.1\r\nhost: x\r\nconnection: close\r\n\r\n")
        .unwrap();
    let mut answer = String::new();
    stream.read_to_string(&mut answer).unwrap();
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");
    assert!(answer.contains("\"status\":\"ok\""), "{answer}");
    unsafe {
        libc::kill(child.id() as i32, libc::SIGTERM);
    }
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0));
}

#[test]
fn serve_refuses_bad_settings_with_exit_2() {
    for (args, says) in [
        (
            vec!["serve", "--addr", "not an address"],
            "cannot listen on not an address",
        ),
        (
            vec!["serve", "--addr", "127.0.0.1:0", "--model", "no/such.ckpt"],
            "no/such.ckpt",
        ),
        (
            vec!["serve", "--addr", "127.0.0.1:0", "--workers", "0"],
            "at least 1",
        ),
    ] {
        let o = consor(&args, None);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn messages_escape_and_bound_the_input_they_quote() {
    let hidden = |e: &str| {
        e.chars()
            .any(|c| c.is_control() && c != '\n' || c == '\u{202e}')
    };
    // A receptacle name with a terminal escape and a right-to-left override.
    let e = bad_input(
        &["arrange", "-"],
        Some("{\"scene\": {\"bin\\u001b[2J\\u202e\": [\"cup\"], \"table\": [\"fork\"]}}"),
    );
    assert!(!hidden(&e) && e.contains(r"\u{1b}[2J\u{202e}"), "{e:?}");
    // A megabyte-long object name comes back as about 80 characters and its size.
    let long = "a".repeat(1 << 20);
    let scene = format!("{{\"scene\": {{\"bin\": [\"cup\"], \"table\": [\"{long}\"]}}}}");
    let e = bad_input(&["arrange", "-"], Some(&scene));
    assert!(e.len() < 1_000 && e.contains("(1,048,576 bytes)"), "{e}");
    // An unknown key of a megabyte (serde's own message quotes it).
    let scene =
        format!("{{\"scene\": {{\"bin\": [\"cup\"], \"table\": [\"fork\"]}}, \"{long}\": 1}}");
    let e = bad_input(&["arrange", "-"], Some(&scene));
    assert!(e.len() < 1_000 && e.contains("bytes in all"), "{e}");
    // An unknown ConSOR object with a newline and an escape in its name.
    let e = bad_input(&["schemas", "Bowl", "Cu\np\u{1b}"], None);
    assert!(
        !hidden(e.trim_end()) && e.contains(r"\u{a}p\u{1b}"),
        "{e:?}"
    );
    // File names, model names and usage errors quote what was typed.
    for args in [
        &["arrange", "scene\u{1b}[31m\u{202e}.json"][..],
        &["arrange", "--model", "m\u{1b}[2J", "x.json"],
        &["sed", "a\u{7}.json", "b.json"],
        &["eval", "--data", "d\u{1b}]0;title\u{7}.jsonl"],
        &["arrange", "--ask-below", "\u{1b}[2J", "x.json"],
    ] {
        let e = bad_input(args, None);
        assert!(!hidden(e.trim_end()), "{args:?}: {e:?}");
    }
    // Names are printed in text output through the same guard; JSON keeps them exact.
    let scene = r#"{"scene": {"bin\u202e": ["cup"], "table": ["fork"]}}"#;
    let text = ok(&["arrange", "-"], Some(scene));
    assert!(!hidden(&text) && text.contains(r"bin\u{202e}:"), "{text}");
    let json: Value = serde_json::from_str(&ok(&["arrange", "-", "--json"], Some(scene))).unwrap();
    assert!(json["scene"]["bin\u{202e}"].is_array(), "{json}");
}

#[test]
fn input_files_are_utf8_a_byte_order_mark_is_skipped_and_others_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let scene = r#"{"scene": {"pantry": ["rice"], "table": ["pasta"]}}"#;
    let file = |name: &str, bytes: Vec<u8>| {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p.display().to_string()
    };
    let bom = file(
        "bom.json",
        [&b"\xEF\xBB\xBF"[..], scene.as_bytes()].concat(),
    );
    assert!(ok(&["arrange", &bom, "--json"], None).contains("pasta"));
    let utf16: Vec<u8> = [0xFF, 0xFE]
        .into_iter()
        .chain(scene.encode_utf16().flat_map(u16::to_le_bytes))
        .collect();
    let utf16 = file("utf16.json", utf16);
    let e = bad_input(&["arrange", &utf16], None);
    assert!(
        e.contains("the file is UTF-16 (little-endian); save it as UTF-8"),
        "{e}"
    );
    let bad = file(
        "bad.json",
        b"{\"scene\": {\"pantry\": [\"ri\xFFce\"]}}".to_vec(),
    );
    let e = bad_input(&["arrange", &bad], None);
    assert!(
        e.contains(":1:26: invalid UTF-8 (byte 0xff at offset 25)"),
        "{e}"
    );
}

#[test]
fn jsonl_lines_are_utf8_each_bad_byte_answered_at_its_line() {
    let scene = r#"{"scene": {"pantry": ["rice"], "table": ["pasta"]}}"#;
    let published = r#"{"scene": {"1": ["Bowl"], "table": ["Cup"]}}"#;
    let pair = format!(r#"{{"a": {published}, "b": {published}}}"#);
    for (args, good) in [
        (&["arrange", "--jsonl"][..], scene),
        (&["sed", "--jsonl"][..], pair.as_str()),
        (&["schemas", "--jsonl"][..], r#"["Bowl", "Apple"]"#),
    ] {
        // a byte-order mark on the first line is skipped; line 2 holds a bad byte
        let i = good.find('e').unwrap();
        let bad = [&good.as_bytes()[..i], b"\xFF", &good.as_bytes()[i..]].concat();
        let input = [
            &b"\xEF\xBB\xBF"[..],
            good.as_bytes(),
            b"\r\n",
            &bad,
            b"\n",
            good.as_bytes(),
            b"\n",
        ]
        .concat();
        let o = consor_bytes(args, &input);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let answers: Vec<Value> = stdout(&o)
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(answers.len(), 3, "{args:?}: {answers:?}");
        assert!(
            answers[0].get("error").is_none(),
            "{args:?}: {}",
            answers[0]
        );
        assert!(
            answers[2].get("error").is_none(),
            "{args:?}: {}",
            answers[2]
        );
        assert_eq!(answers[1]["line"], 2, "{args:?}");
        let e = answers[1]["error"].as_str().unwrap();
        assert!(e.starts_with("line 2, column "), "{args:?}: {e}");
        assert!(
            e.contains("invalid UTF-8 (byte 0xff at offset"),
            "{args:?}: {e}"
        );
        // UTF-16 has no lines to answer: refused at once, naming the encoding
        let utf16: Vec<u8> = [0xFF, 0xFE]
            .into_iter()
            .chain(good.encode_utf16().flat_map(u16::to_le_bytes))
            .collect();
        let o = consor_bytes(args, &utf16);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(
            stderr(&o).contains("the input is UTF-16 (little-endian); send UTF-8"),
            "{args:?}: {}",
            stderr(&o)
        );
    }
}

#[test]
fn positions_are_one_based_at_the_start_of_a_line() {
    // serde_json puts the end of this input at column 0 of line 2.
    let e = bad_input(
        &["arrange", "-"],
        Some("{\"scene\": {\"bin\": [\"cup\"],\n"),
    );
    assert!(e.contains("<stdin>:2:1: "), "{e}");
}

#[test]
fn without_the_mpnet_weights_consor_says_so_in_one_line_and_places_with_minilm() {
    let empty = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_consor"))
        .args(["arrange", "--json"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/free-text-kitchen.json"))
        .env("CONSOR_CACHE", empty.path())
        .env_remove("CONSOR_EMBEDDING")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let err = stderr(&o);
    let notes: Vec<&str> = err.lines().filter(|l| l.starts_with("note: ")).collect();
    assert_eq!(notes.len(), 1, "{err}");
    assert!(
        notes[0].contains("all-mpnet-base-v2 is not on this machine")
            && notes[0].contains("run scripts/fetch-mpnet")
            && notes[0].contains("placing with all-MiniLM-L6-v2"),
        "{err}"
    );
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(
        v["method"]
            .as_str()
            .unwrap()
            .contains("all-MiniLM-L6-v2 embedding"),
        "{v}"
    );
}

#[test]
fn a_checkpoint_of_the_other_embedding_is_refused_with_exit_2() {
    // The MiniLM checkpoint (384-wide) with names embedded by MiniLM is taken; with the
    // embedding forced to MPNet (768) it must be refused, naming both widths.
    let kitchen =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/free-text-kitchen.json");
    let minilm = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/consor-open.ckpt");
    let run = |embedding: &str| {
        Command::new(env!("CARGO_BIN_EXE_consor"))
            .arg("arrange")
            .arg("--model")
            .arg(&minilm)
            .arg(&kitchen)
            .env("CONSOR_EMBEDDING", embedding)
            .output()
            .unwrap()
    };
    let o = run("minilm");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = run("mpnet");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("reads 384-dimensional") && err.contains("all-mpnet-base-v2 (768)"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn eval_on_household_scenarios_defaults_to_the_shipped_default() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("homes.jsonl");
    // Hand-made: each table object has one obvious home among the placed objects.
    std::fs::write(
        &file,
        r#"{"id": "k1", "tags": ["category"], "scene": {"scene": {"pantry": ["rice", "Folgers instant coffee"], "top drawer": ["fork", "soup spoon"], "table": ["ground coffee", "teaspoon"]}}, "answer": {"ground coffee": "pantry", "teaspoon": "top drawer"}}
"#,
    )
    .unwrap();
    let o = consor(&["eval", "--data", file.to_str().unwrap()], None);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.starts_with("consor-evidence ("), "{out}");
    assert!(out.contains("100.0 %"), "{out}");
}

// ------------------------------------------------------------------ homes that remember

#[test]
fn a_home_remembers_an_emptied_shelf_a_correction_and_forgets_on_request() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("homes.sqlite");
    let store = store.to_str().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let monday = format!("{root}/../../examples/home-fridge-monday.json");
    let tuesday = format!("{root}/../../examples/home-fridge-tuesday.json");
    let home = ["--home", "fridge-robot", "--store", store, "--json"];
    let first: Value = serde_json::from_str(&ok(
        &[&["arrange", monday.as_str()], &home[..]].concat(),
        None,
    ))
    .unwrap();
    assert_eq!(first["home"]["name"], "fridge-robot");
    assert_eq!(first["home"]["recalled"], 0, "a new home remembers nothing");
    ok(
        &[
            "home",
            "correct",
            "fridge-robot",
            "oat milk",
            "door shelf",
            "--store",
            store,
        ],
        None,
    );
    // The door shelf is empty on Tuesday: without the home the oat milk goes elsewhere.
    let alone: Value =
        serde_json::from_str(&ok(&["arrange", tuesday.as_str(), "--json"], None)).unwrap();
    assert!(alone.get("home").is_none());
    let goes = |v: &Value, object: &str| {
        v["placements"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["object"] == object)
            .unwrap()
            .clone()
    };
    assert_ne!(goes(&alone, "oat milk")["container"], "door shelf");
    let second: Value = serde_json::from_str(&ok(
        &[&["arrange", tuesday.as_str()], &home[..]].concat(),
        None,
    ))
    .unwrap();
    let oat = goes(&second, "oat milk");
    assert_eq!(oat["container"], "door shelf");
    let remembered = oat["remembered"].as_str().unwrap();
    assert!(
        remembered.starts_with("remembered: a person said the oat milk goes in the door shelf on "),
        "{remembered}"
    );
    assert!(second["home"]["recalled"].as_u64().unwrap() > 0);
    // What the home shows agrees.
    let shown: Value = serde_json::from_str(&ok(
        &["home", "show", "fridge-robot", "--json", "--store", store],
        None,
    ))
    .unwrap();
    let door = shown["receptacles"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["name"] == "door shelf")
        .unwrap();
    let sources: Vec<(&str, &str)> = door["objects"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| (o["object"].as_str().unwrap(), o["source"].as_str().unwrap()))
        .collect();
    assert!(sources.contains(&("oat milk", "corrected")), "{sources:?}");
    assert!(sources.contains(&("ketchup", "seen")), "{sources:?}");
    // Forgetting: an object, then the whole home.
    let text = ok(
        &[
            "home",
            "forget",
            "fridge-robot",
            "--object",
            "oat milk",
            "--store",
            store,
        ],
        None,
    );
    assert!(text.contains("forgot object oat milk"), "{text}");
    ok(&["home", "forget", "fridge-robot", "--store", store], None);
    let e = bad_input(&["home", "show", "fridge-robot", "--store", store], None);
    assert!(e.contains("no home is called fridge-robot"), "{e}");
    // A bad home name is refused before anything is written.
    let e = bad_input(
        &[
            "arrange",
            monday.as_str(),
            "--home",
            "my kitchen",
            "--store",
            store,
        ],
        None,
    );
    assert!(e.contains("my kitchen"), "{e}");
}

#[test]
fn bench_serve_names_its_store_as_every_command_does() {
    // Several servers need one shared store: a PostgreSQL URL, never a SQLite file.
    let e = bad_input(
        &["bench", "--serve", "--homes", "5", "--servers", "2"],
        None,
    );
    assert!(e.contains("needs a PostgreSQL --store"), "{e}");
    for (store, want) in [
        ("mysql://u:SECRET-3@h/d", "scheme"),
        ("homes.sqlite", "takes a PostgreSQL URL"),
    ] {
        let args = ["bench", "--serve", "--homes", "5", "--store", store];
        let e = bad_input(&args, None);
        assert!(e.contains(want) && !e.contains("SECRET-3"), "{store}: {e}");
    }
    // --store needs --homes (clap says so, exit 2)
    bad_input(
        &["bench", "--serve", "--store", "postgres://u@127.0.0.1:1/d"],
        None,
    );
    let dead = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = format!("postgres://u:SECRET-3@127.0.0.1:{dead}/d");
    let e = bad_input(&["bench", "--serve", "--homes", "5", "--store", &url], None);
    assert!(
        e.contains("unavailable") && e.contains("***") && !e.contains("SECRET-3"),
        "{e}"
    );
}
