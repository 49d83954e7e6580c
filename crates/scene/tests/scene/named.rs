//! Scenes with free-text names and named receptacles.

use consor_knowledge::Knowledge;
use consor_scene::{parse_named_scene, parse_scene, KeyStyle, NamedScene};

fn parse(text: &str) -> Result<NamedScene, String> {
    parse_named_scene(text, "s.json").map_err(|e| e.to_string())
}

#[test]
fn named_receptacles_keep_the_input_order_and_round_trip() {
    let text = r#"{"scene": {"top drawer": ["fork"], "pantry": ["Folgers instant coffee", "rice"],
                   "table": ["Lego brick", "fork"], "blue bin": []}}"#;
    let s = parse(text).unwrap();
    assert_eq!(s.key_style(), KeyStyle::Named);
    let names: Vec<&str> = s.receptacles().iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["top drawer", "pantry", "blue bin"]);
    assert_eq!(s.table(), ["Lego brick", "fork"]);
    assert_eq!(s.objects().len(), 5);
    let out = serde_json::to_string(&s).unwrap();
    assert_eq!(
        out,
        r#"{"objects":["fork","Folgers instant coffee","rice","Lego brick","fork"],"scene":{"top drawer":["fork"],"pantry":["Folgers instant coffee","rice"],"blue bin":[],"table":["Lego brick","fork"]}}"#
    );
    assert_eq!(parse(&out).unwrap(), s);
    let placed = s.place_table_objects(&[2, 0]).unwrap();
    assert_eq!(placed.receptacles()[2].objects, ["Lego brick"]);
    assert_eq!(placed.receptacles()[0].objects, ["fork", "fork"]);
    assert!(placed.table().is_empty());
    assert_eq!(
        parse(&serde_json::to_string(&placed).unwrap()).unwrap(),
        placed
    );
    assert!(s.place_table_objects(&[3, 0]).is_err());
    assert!(s.place_table_objects(&[0]).is_err());
}

#[test]
fn published_keys_work_as_before() {
    let text = r#"{"scene": {"2": ["Cup"], "table": ["Tomato"], "1": ["Apple", "Potato"]}}"#;
    let s = parse(text).unwrap();
    assert_eq!(s.key_style(), KeyStyle::Numbered);
    let names: Vec<&str> = s.receptacles().iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["1", "2"]);
    // The benchmark scene of the same input is the one the published reader gives.
    let k = Knowledge::builtin();
    assert_eq!(s.to_known(k).unwrap(), parse_scene(text, "s.json").unwrap());
    assert_eq!(
        serde_json::to_string(&s).unwrap(),
        r#"{"objects":["Apple","Potato","Cup","Tomato"],"scene":{"1":["Apple","Potato"],"2":["Cup"],"table":["Tomato"]}}"#
    );
    // Free-text names in the published key style are fine, just not known.
    let s = parse(r#"{"scene": {"1": ["coffee mug"], "table": ["tea cup"]}}"#).unwrap();
    assert!(s.to_known(k).is_none());
    for (bad, want) in [
        (
            r#"{"scene": {"1": [], "3": [], "table": ["Cup"]}}"#,
            "ids must run 1..2",
        ),
        (
            r#"{"scene": {"0": [], "table": ["Cup"]}}"#,
            "ids must run 1..1",
        ),
    ] {
        assert!(parse(bad).unwrap_err().contains(want), "{bad}");
    }
}

#[test]
fn bad_names_and_receptacles_are_refused_with_their_position() {
    let long_object = format!(r#"{{"scene": {{"bin": ["{}"]}}}}"#, "x".repeat(201));
    let long_bin = format!(r#"{{"scene": {{"{}": ["cup"]}}}}"#, "b".repeat(101));
    let cases: [(&str, &str); 10] = [
        (r#"{"scene": {"bin": [""]}}"#, "object name \"\" is empty"),
        (
            r#"{"scene": {"bin": ["   "]}}"#,
            "object name \"   \" is empty",
        ),
        (&long_object, "201 characters long; at most 200"),
        (r#"{"scene": {"bin": ["cup\u0007"]}}"#, "control character"),
        (&long_bin, "101 characters long; at most 100"),
        (
            r#"{"scene": {"bin": ["cup"], " bin ": []}}"#,
            "\"bin\" appears twice",
        ),
        (
            r#"{"scene": {"Table": ["cup"]}}"#,
            "may not be named \"Table\"",
        ),
        (
            r#"{"scene": {" table": ["cup"], "bin": []}}"#,
            "may not be named \"table\"",
        ),
        (
            r#"{"scene": {"table": ["cup"]}}"#,
            "no receptacles besides the table",
        ),
        (
            r#"{"scene": {"  ": ["cup"]}}"#,
            "receptacle name \"\" is empty",
        ),
    ];
    for (text, want) in cases {
        let e = parse(text).unwrap_err();
        assert!(e.contains(want), "{text}: {e}");
        assert!(e.starts_with("s.json:1:"), "{text}: no position in {e}");
    }
    let e = parse(r#"{"objects": ["cup"], "scene": {"bin": ["mug"]}}"#).unwrap_err();
    assert!(e.contains("objects list"), "{e}");
}

// ------------------------------------------------------- limits, read as they pass

const LIMITS: consor_scene::ReadLimits = consor_scene::ReadLimits {
    max_objects: 500,
    max_receptacles: 128,
};

fn within(text: &str) -> consor_scene::SceneError {
    consor_scene::parse_named_scene_within(text, "big.json", LIMITS).unwrap_err()
}

#[test]
fn many_empty_receptacles_are_refused_at_the_first_one_too_many() {
    let receptacles: Vec<String> = (0..100_000).map(|i| format!("\"r{i}\": []")).collect();
    let text = format!(
        "{{\"scene\": {{{}, \"table\": [\"cup\"]}}}}",
        receptacles.join(", ")
    );
    let e = within(&text);
    let consor_scene::SceneError::Limit {
        line,
        column,
        message,
        ..
    } = &e
    else {
        panic!("{e:?}");
    };
    assert_eq!(
        message,
        "the scene has more than 128 receptacles; at most 128 are taken"
    );
    // at the 129th receptacle's key, not at the end of the 1.3 MB
    let through_129th_key = format!("{{\"scene\": {{{}, \"r128\"", receptacles[..128].join(", "));
    assert_eq!((*line, *column), (1, through_129th_key.len()), "{e}");
    // without limits the same scene reads (no check is quadratic: see scripts/bench-inputs)
    assert_eq!(parse(&text).unwrap().receptacles().len(), 100_000);
}

#[test]
fn many_objects_are_refused_at_the_first_one_too_many() {
    let names = vec!["\"a\""; 100_000].join(",");
    let text = format!("{{\"scene\": {{\"shelf\": [\"cup\"], \"table\": [{names}]}}}}");
    let e = within(&text);
    let consor_scene::SceneError::Limit {
        column, message, ..
    } = &e
    else {
        panic!("{e:?}");
    };
    assert_eq!(
        message,
        "the scene holds more than 500 objects; at most 500 are taken"
    );
    // just past the 501st object, the table's 500th
    let prefix = "{\"scene\": {\"shelf\": [\"cup\"], \"table\": [";
    assert_eq!(*column, prefix.len() + 500 * "\"a\",".len(), "{e}");
    // the objects list is held to the same limit
    let listed = format!("{{\"objects\": [{names}], \"scene\": {{\"shelf\": [\"cup\"]}}}}");
    assert!(matches!(
        within(&listed),
        consor_scene::SceneError::Limit { .. }
    ));
}

#[test]
fn at_the_limits_a_scene_reads() {
    let receptacles: Vec<String> = (0..128).map(|i| format!("\"r{i}\": [\"o{i}\"]")).collect();
    let table = vec!["\"t\""; 500 - 128].join(",");
    let text = format!(
        "{{\"scene\": {{{}, \"table\": [{table}]}}}}",
        receptacles.join(", ")
    );
    let scene = consor_scene::parse_named_scene_within(&text, "edge.json", LIMITS).unwrap();
    assert_eq!(
        (scene.receptacles().len(), scene.objects().len()),
        (128, 500)
    );
}

#[test]
fn other_hostile_shapes_are_refused_as_they_are_met() {
    // a receptacle repeated: refused at its second appearance
    let dupes = vec!["\"shelf\": []"; 50_000].join(", ");
    let e = within(&format!("{{\"scene\": {{{dupes}}}}}"));
    assert!(
        e.to_string().contains("receptacle \"shelf\" appears twice"),
        "{e}"
    );
    // at the second key
    let second = "{\"scene\": {\"shelf\": [], \"shelf\"";
    assert_eq!(e.position(), Some((1, second.len())), "{e}");
    // deep nesting: where a name belongs, at the first bracket; in a key consor
    // ignores, skipped without recursion to where the text ends
    let deep = format!("{{\"scene\": {{\"shelf\": {}}}}}", "[".repeat(500_000));
    let e = within(&deep);
    assert!(
        e.to_string()
            .contains("invalid type: sequence, expected an object name"),
        "{e}"
    );
    // at once: within the first two brackets, not after reading the megabyte
    let (line, column) = e.position().unwrap();
    assert!(
        line == 1 && column <= "{\"scene\": {\"shelf\": [[".len(),
        "{e}"
    );
    let deep = format!("{{\"placements\": {}}}", "[".repeat(500_000));
    let e = within(&deep);
    assert!(e.to_string().ends_with(":1:500016: expected value"), "{e}");
    // one name of a megabyte
    let long = format!(
        "{{\"scene\": {{\"shelf\": [\"{}\"]}}}}",
        "a".repeat(1 << 20)
    );
    let e = within(&long);
    assert!(
        e.to_string().contains("characters long; at most 200"),
        "{e}"
    );
    assert!(
        e.to_string().len() < 300,
        "the message quotes the name bounded: {e}"
    );
}

/// A request's added key for the tests: `"note"`, any text.
#[derive(Debug, Default, PartialEq)]
struct Note(Option<String>);

impl<'de> consor_scene::SceneOptions<'de> for Note {
    const KEYS: &'static [&'static str] = &["note"];
    fn read_value<A: serde::de::MapAccess<'de>>(
        &mut self,
        _: &str,
        map: &mut A,
    ) -> Result<(), A::Error> {
        self.0 = Some(map.next_value::<consor_scene::map::NotNull<String>>()?.0);
        Ok(())
    }
}

fn with_note(text: &str) -> Result<consor_scene::SceneWith<Note>, String> {
    let (read, _) = consor_scene::within_limits(LIMITS, || {
        serde_json::from_str::<consor_scene::SceneWith<Note>>(text)
    });
    read.map_err(|e| e.to_string())
}

#[test]
fn a_requests_own_keys_are_read_beside_the_scene_in_one_pass() {
    let read =
        with_note(r#"{"note": "hall", "scene": {"hook": ["coat"], "table": ["scarf"]}}"#).unwrap();
    assert_eq!(read.options, Note(Some("hall".to_string())));
    assert_eq!(read.scene.receptacles()[0].name, "hook");
    assert_eq!(read.scene.table(), ["scarf"]);
    let read = with_note(r#"{"scene": {"hook": ["coat"], "table": []}}"#).unwrap();
    assert_eq!(read.options, Note(None));
    assert_eq!(
        with_note(r#"{"note": null, "scene": {"hook": ["coat"]}}"#).unwrap_err(),
        "null for an optional key: give a value, or leave the key out at line 1 column 13"
    );
    assert_eq!(
        with_note(r#"{"scene": {"hook": ["coat"]}, "colour": 1}"#).unwrap_err(),
        "unknown field `colour`, expected one of `objects`, `scene`, `note`, `placements`, \
         `method`, `ask`, `rules` at line 1 column 38"
    );
    // the scene's limits hold where the scene passes one, with the added key after it
    // (nothing of the megabyte is copied first)
    let receptacles: Vec<String> = (0..100_000).map(|i| format!("\"r{i}\": []")).collect();
    let text = format!(
        "{{\"scene\": {{{}, \"table\": [\"cup\"]}}, \"note\": \"x\"}}",
        receptacles.join(", ")
    );
    let through_129th_key = format!("{{\"scene\": {{{}, \"r128\"", receptacles[..128].join(", "));
    assert_eq!(
        with_note(&text).unwrap_err(),
        format!(
            "the scene has more than 128 receptacles; at most 128 are taken at line 1 column {}",
            through_129th_key.len()
        )
    );
}
