use consor_scene::{parse_scene, SceneError};

const CASES: &[(&str, &str)] = &[
    ("not_json", "hello world"),
    ("empty", ""),
    ("ws", "  \n\n  \t\n"),
    ("bom", "\u{feff}{\"scene\": {\"1\": [\"Bowl\"]}}"),
    ("ctrl", "{\"scene\": {\"1\": [\"Bo\u{1}wl\"]}}"),
    ("ctrl2", "{\"scene\":\n {\"1\": [\"Bowl\"]}}\u{1}"),
    ("trunc", "{\"scene\": {\"1\": [\"Bowl\",\n \"Cup\""),
    ("trail", "{\"scene\": {\"1\": [\"Bowl\"]}}\n  xyz"),
    ("arr", "[\"Bowl\"]"),
    ("arr_empty", "[]"),
    ("arr_valid", "[null, {\"1\": [\"Bowl\"]}]"),
    ("str", "\"hello\""),
    ("num", "42"),
    ("missing_scene", "{\n  \"objects\": [\"Bowl\"]\n}"),
    ("scene_arr", "{\"scene\": [[\"Bowl\"]]}"),
    ("scnee", "{\n  \"scnee\": {\"1\": [\"Bowl\"]}\n}"),
    ("k0", "{\"scene\": {\n  \"0\": [\"Bowl\"]}}"),
    ("kabc", "{\"scene\": {\"1\": [\"Bowl\"],\n  \"abc\": []}}"),
    ("km1", "{\"scene\": {\"-1\": [\"Bowl\"]}}"),
    ("k15", "{\"scene\": {\"1.5\": [\"Bowl\"]}}"),
    ("dupk", "{\"scene\": {\"1\": [\"Bowl\"],\n  \"1\": [\"Cup\"]}}"),
    ("duptable", "{\"scene\": {\"1\": [\"Bowl\"], \"table\": [],\n  \"table\": [\"Cup\"]}}"),
    ("gap", "{\"scene\": {\"1\": [\"Bowl\"],\n  \"3\": [\"Cup\"]\n}}"),
    ("nocont", "{\"scene\": {\"table\": [\"Bowl\"]}}"),
    ("emptyscene", "{\"scene\": {\"1\": [], \"2\": [], \"table\": []}}"),
    ("extra", "{\"objects\": [\"Bowl\", \"Cup\", \"Apple\"],\n \"scene\": {\"1\": [\"Bowl\"], \"2\": [\"Cup\"]}}"),
    ("nested_nocont", "{\"a\": {\"scene\": {\"table\": [\"Bowl\"]}}}"),
    ("bowel", "{\"scene\": {\"1\": [\"Bowel\"]}}"),
    ("num_name", "{\"scene\": {\"1\": [3]}}"),
    ("null_name", "{\"scene\": {\"1\": [null]}}"),
    ("obj_name", "{\"scene\": {\"1\": [{}]}}"),
    ("cont_str", "{\"scene\": {\"1\": \"Bowl\"}}"),
    ("table_str", "{\"scene\": {\"1\": [\"Bowl\"], \"table\": \"Cup\"}}"),
    ("big", "{\"scene\": {\"99999\": [\"Bowl\"]}}"),
    ("k1000", "{\"scene\": {\"1000\": [\"Bowl\"]}}"),
    ("plus1", "{\"scene\": {\"+1\": [\"Bowl\"]}}"),
    ("sp1", "{\"scene\": {\" 1 \": [\"Bowl\"]}}"),
    ("k01", "{\"scene\": {\"01\": [\"Bowl\"]}}"),
    ("dupscene", "{\"scene\": {\"1\": [\"Bowl\"]}, \"scene\": {\"1\": [\"Bowl\"]}}"),
    ("objnull", "{\"objects\": null, \"scene\": {\"1\": [\"Bowl\"]}}"),
    ("huge", "{\"scene\": {\"18446744073709551616\": [\"Bowl\"]}}"),
    ("ml_last", "{\n    \"scene\": {\n        \"1\": [\n            \"Cup\",\n            \"Bowel\"\n        ],\n        \"table\": []\n    }\n}"),
    ("ml_mid", "{\n    \"scene\": {\n        \"1\": [\n            \"Bowel\",\n            \"Cup\"\n        ],\n        \"table\": []\n    }\n}"),
    ("ml_objs", "{\n    \"objects\": [\n        \"Cup\",\n        \"Bowl\",\n        \"Plat\"\n    ],\n    \"scene\": {\"1\": [\"Cup\"]}\n}"),
    ("ml_tab", "{\n  \"scene\": {\n    \"1\": [\"Cup\"],\n    \"table\": [\"Cup\",\n      \"Spoonn\"   ]\n  }\n}"),
    ("ml_mismatch", "{\n  \"objects\": [\"Cup\", \"Cup\"],\n  \"scene\": {\n    \"1\": [\"Cup\"]\n  }\n}"),
];

#[test]
fn probe() {
    for (n, t) in CASES {
        match parse_scene(t, "scene.json") {
            Ok(s) => println!("{n}: OK {s:?}"),
            Err(e) => println!("{n}: {e} || {e:?}"),
        }
    }
    let _ = SceneError::Empty;
}
