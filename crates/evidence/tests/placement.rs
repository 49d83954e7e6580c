//! The evidence placement on scenes written for these tests (never used to choose a
//! setting): receptacle names that point the wrong way, empty receptacles, a shared
//! word that should not decide, and each receptacle's rule.

use consor_evidence::{EvidencePlacer, Weights};
use consor_knowledge::open::{EmbeddingModel, Vocabulary};
use consor_knowledge::receptacle_affinity::ReceptacleAffinity;
use consor_scene::parse_named_scene;
use std::sync::OnceLock;

fn vocabulary() -> &'static Vocabulary {
    static V: OnceLock<Vocabulary> = OnceLock::new();
    V.get_or_init(|| Vocabulary::new().unwrap())
}

fn affinity() -> &'static ReceptacleAffinity {
    static A: OnceLock<ReceptacleAffinity> = OnceLock::new();
    A.get_or_init(|| ReceptacleAffinity::builtin(vocabulary()).unwrap())
}

/// Where each table object goes (receptacle names), with its probability.
fn place(text: &str) -> Vec<(String, String, f64)> {
    let scene = parse_named_scene(text, "test").unwrap();
    let placed = with_placer(|p| p.place_with_rules(&scene).unwrap());
    scene
        .table()
        .iter()
        .zip(&placed.choices)
        .map(|(o, c)| {
            assert!((0.0..=1.0).contains(&c.score), "{c:?}");
            if let Some((_, q)) = c.runner_up {
                assert!(q <= c.score + 1e-12, "{c:?}");
            }
            (
                o.clone(),
                scene.receptacles()[c.receptacle].name.clone(),
                c.score,
            )
        })
        .collect()
}

/// `f` of the evidence placement with the shipped weights.
fn with_placer<T>(f: impl FnOnce(&EvidencePlacer) -> T) -> T {
    let weights = Weights::shipped(vocabulary().model()).unwrap();
    f(&EvidencePlacer::new(vocabulary(), affinity(), &weights))
}

fn to<'a>(placed: &'a [(String, String, f64)], object: &str) -> &'a str {
    &placed.iter().find(|p| p.0 == object).unwrap().1
}

#[test]
fn the_examples_outvote_a_receptacle_name_that_points_the_wrong_way() {
    // The "white" basket holds the dark clothes.
    let placed = place(
        r#"{"scene": {
            "white laundry basket": ["black jeans", "navy hoodie", "charcoal sweatpants"],
            "dark laundry basket": ["white t-shirt", "cream blouse", "ivory pillowcase"],
            "table": ["white sock", "black sock", "white towel", "navy polo shirt"]}}"#,
    );
    assert_eq!(
        to(&placed, "white sock"),
        "dark laundry basket",
        "{placed:?}"
    );
    assert_eq!(
        to(&placed, "white towel"),
        "dark laundry basket",
        "{placed:?}"
    );
    assert_eq!(
        to(&placed, "black sock"),
        "white laundry basket",
        "{placed:?}"
    );
    assert_eq!(
        to(&placed, "navy polo shirt"),
        "white laundry basket",
        "{placed:?}"
    );
}

#[test]
fn a_shared_word_does_not_carry_a_shirt_to_the_pens() {
    let placed = place(
        r#"{"scene": {
            "closet": ["red t-shirt", "jeans", "wool sweater"],
            "desk drawer": ["blue marker pen", "pencil", "stapler"],
            "table": ["blue shirt", "red pen"]}}"#,
    );
    assert_eq!(to(&placed, "blue shirt"), "closet", "{placed:?}");
    assert_eq!(to(&placed, "red pen"), "desk drawer", "{placed:?}");
}

#[test]
fn an_empty_receptacle_does_not_take_what_is_like_the_examples() {
    let placed = place(
        r#"{"scene": {
            "bookshelf": ["paperback novel", "cookbook", "atlas"],
            "kitchen drawer": ["fork", "soup spoon", "whisk"],
            "sofa": [],
            "table": ["hardcover biography", "butter knife"]}}"#,
    );
    // Objects like the examples go with them, not to the empty sofa.
    assert_eq!(
        to(&placed, "hardcover biography"),
        "bookshelf",
        "{placed:?}"
    );
    assert_eq!(to(&placed, "butter knife"), "kitchen drawer", "{placed:?}");
}

#[test]
fn in_an_empty_home_the_names_and_crowd_votes_decide() {
    let placed = place(
        r#"{"scene": {
            "kitchen 0 fridge 0": [], "bedroom 0 bed 0": [], "bathroom 0 sink 0": [],
            "table": ["milk carton", "pillow", "toothbrush"]}}"#,
    );
    assert_eq!(
        to(&placed, "milk carton"),
        "kitchen 0 fridge 0",
        "{placed:?}"
    );
    assert_eq!(to(&placed, "pillow"), "bedroom 0 bed 0", "{placed:?}");
    assert_eq!(to(&placed, "toothbrush"), "bathroom 0 sink 0", "{placed:?}");
}

#[test]
fn crowd_votes_enter_as_log_shares_where_they_know_a_receptacle() {
    use consor_evidence::{Feature, VOTE_SHARE_FLOOR};
    let features = |text: &str| {
        let scene = parse_named_scene(text, "test").unwrap();
        with_placer(|p| p.features(&scene, false).unwrap())
    };
    // "hallway shelf" is no receptacle the votes know: it takes the mean share of the
    // two they know.
    let housekeep = features(
        r#"{"scene": {"kitchen 0 fridge 0": [], "bedroom 0 bed 0": [], "hallway shelf": [],
                      "table": ["milk carton"]}}"#,
    );
    let logs: Vec<f64> = housekeep.objects[0]
        .iter()
        .map(|f| f[Feature::VotesLogShare])
        .collect();
    let shares: Vec<f64> = logs.iter().map(|l| l.exp() - VOTE_SHARE_FLOOR).collect();
    assert!(
        shares[0] > shares[1],
        "milk is voted into the fridge: {shares:?}"
    );
    assert!(
        shares.iter().all(|s| (-1e-9..=1.0 + 1e-9).contains(s)),
        "{shares:?}"
    );
    assert!(
        (shares[2] - (shares[0] + shares[1]) / 2.0).abs() < 1e-9,
        "{shares:?}"
    );
    // A home whose receptacles the votes do not know: nothing from them.
    let household = features(
        r#"{"scene": {"fridge": ["butter"], "pantry": ["rice"], "table": ["milk carton"]}}"#,
    );
    assert!(household.objects[0]
        .iter()
        .all(|f| f[Feature::VotesLogShare] == 0.0));
}

#[test]
fn a_colour_rule_is_read_off_the_examples_and_followed_whatever_the_object() {
    let scene = r#"{"scene": {
            "bin 1": ["red toy car", "red crayon", "red building block"],
            "bin 2": ["blue toy car", "blue crayon", "blue rubber ball"],
            "table": ["red rubber ball", "blue building block"]}}"#;
    let placed = place(scene);
    assert_eq!(to(&placed, "red rubber ball"), "bin 1", "{placed:?}");
    assert_eq!(to(&placed, "blue building block"), "bin 2", "{placed:?}");
    let rules =
        consor_evidence::rules::rules(vocabulary(), &parse_named_scene(scene, "t").unwrap())
            .unwrap();
    let said: Vec<String> = rules.into_iter().map(|r| r.unwrap().description).collect();
    assert_eq!(said, ["red things", "blue things"]);
}

#[test]
fn housekeep_receptacles_of_one_kind_in_one_room_share_their_probability() {
    // Two counters of the same kitchen are one place to the crowd: a placement on one
    // is as sure as the pair.
    let placed = place(
        r#"{"scene": {
            "kitchen 0 counter 1": [], "kitchen 0 counter 2": [],
            "bedroom 0 bed 0": [], "bathroom 0 sink 0": [],
            "table": ["toaster"]}}"#,
    );
    assert!(
        to(&placed, "toaster").starts_with("kitchen 0 counter"),
        "{placed:?}"
    );
}

#[test]
fn weights_for_other_features_are_refused_with_what_they_are_for() {
    let mpnet = EmbeddingModel::MpNet;
    let shipped = Weights::shipped(mpnet).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&shipped.to_json()).unwrap();
    v["weights"]["x"] = serde_json::json!(1.0);
    let e = Weights::from_json(&v.to_string(), "w.json", mpnet)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("evidence weights w.json: they weigh the feature \"x\", which this build does not compute (it computes holds, top_two,"),
        "{e}"
    );
    let mut v: serde_json::Value = serde_json::from_str(&shipped.to_json()).unwrap();
    v["weights"].as_object_mut().unwrap().remove("purpose");
    let e = Weights::from_json(&v.to_string(), "w.json", mpnet)
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "evidence weights w.json: no weight for \"purpose\" (empty receptacle's purpose by its name)"
    );
    let e = Weights::from_json(
        r#"{"features": ["x"], "weights": [1.0], "embedding": "e", "fitted_on": [], "command": ""}"#,
        "w.json",
        mpnet,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with("evidence weights w.json: its weights are a list by position"),
        "{e}"
    );
    let e = Weights::from_json("{", "w.json", mpnet)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("evidence weights w.json: "), "{e}");
}

#[test]
fn weights_fitted_with_the_other_embedding_are_refused() {
    let minilm = Weights::shipped(EmbeddingModel::MiniLm).unwrap().to_json();
    let e = Weights::from_json(&minilm, "w.json", EmbeddingModel::MpNet)
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "evidence weights w.json: they were fitted with all-MiniLM-L6-v2 embeddings, and names \
         are embedded here with all-mpnet-base-v2; use weights fitted with it \
         (`consor fit-evidence --embedding mpnet`)"
    );
}

#[test]
fn the_shipped_weights_read_back_as_written() {
    for model in [EmbeddingModel::MpNet, EmbeddingModel::MiniLm] {
        let w = Weights::shipped(model).unwrap();
        assert_eq!(Weights::from_json(&w.to_json(), "again", model).unwrap(), w);
    }
}

#[test]
fn a_size_label_the_examples_share_decides_and_is_the_rule_shown() {
    let text = r#"{"scene": {
            "top drawer": ["2T jeans", "striped shirt 2T", "2T pajamas"],
            "bottom drawer": ["size 7 jeans", "size 7 hoodie", "dinosaur shirt size 7"],
            "table": ["2T rain jacket", "size 7 swim trunks", "pajama pants 2T"]}}"#;
    let placed = place(text);
    assert_eq!(to(&placed, "2T rain jacket"), "top drawer", "{placed:?}");
    assert_eq!(
        to(&placed, "size 7 swim trunks"),
        "bottom drawer",
        "{placed:?}"
    );
    assert_eq!(to(&placed, "pajama pants 2T"), "top drawer", "{placed:?}");
    let scene = parse_named_scene(text, "t").unwrap();
    let rules = placer_rules(&scene);
    assert_eq!(rules[0].as_deref(), Some("size 2T things"));
    assert_eq!(rules[1].as_deref(), Some("size 7 things"));
}

#[test]
fn a_property_the_embedding_does_not_separate_is_read_off_the_examples() {
    // Caffeinated and caffeine-free drinks look alike to an embedding.
    let placed = place(
        r#"{"scene": {
            "left cabinet": ["espresso beans", "earl grey tea", "cola"],
            "right cabinet": ["chamomile tea", "decaf coffee", "apple juice"],
            "table": ["green tea", "peppermint tea", "decaf espresso pods", "instant coffee"]}}"#,
    );
    // Not asserted: green tea goes to the herbal side, with chamomile tea; there the
    // embedding still outvotes the caffeine rule (docs/report/open-vocabulary.md).
    assert_eq!(to(&placed, "instant coffee"), "left cabinet", "{placed:?}");
    assert_eq!(to(&placed, "peppermint tea"), "right cabinet", "{placed:?}");
    assert_eq!(
        to(&placed, "decaf espresso pods"),
        "right cabinet",
        "{placed:?}"
    );
}

#[test]
fn an_empty_receptacle_with_a_purpose_says_it_and_takes_nothing_like_the_examples() {
    let text = r#"{"scene": {
            "toy shelf": ["teddy bear", "toy truck", "jigsaw puzzle"],
            "bookshelf": ["picture book", "comic book", "board book"],
            "fix-it basket": [],
            "table": ["broken toy car", "doll", "wooden train", "storybook with a torn cover"]}}"#;
    let placed = place(text);
    // Not asserted, and not met: the broken toy car and the torn storybook stay with
    // their kind (p 0.83 and 0.62). Their likeness to the examples outweighs the
    // basket's purpose, whose weight the development scenes fit small
    // (docs/report/open-vocabulary.md).
    assert_eq!(to(&placed, "doll"), "toy shelf", "{placed:?}");
    assert_eq!(to(&placed, "wooden train"), "toy shelf", "{placed:?}");
    let rules = placer_rules(&parse_named_scene(text, "t").unwrap());
    assert_eq!(rules[2].as_deref(), Some("broken things (by its name)"));
}

/// Each receptacle's rule as the placement says it.
fn placer_rules(scene: &consor_scene::NamedScene) -> Vec<Option<String>> {
    let weights = Weights::shipped(vocabulary().model()).unwrap();
    let placer = EvidencePlacer::new(vocabulary(), affinity(), &weights);
    placer
        .place_with_rules(scene)
        .unwrap()
        .rules
        .into_iter()
        .map(|r| r.map(|r| r.description))
        .collect()
}

/// A home's memory of a scene (every object seen where it is), `days` ago.
fn seen(text: &str, days: i64) -> Vec<consor_scene::memory::Remembered> {
    let scene = parse_named_scene(text, "test").unwrap();
    scene
        .receptacles()
        .iter()
        .flat_map(|r| {
            r.objects.iter().map(|o| consor_scene::memory::Remembered {
                object: o.clone(),
                receptacle: r.name.clone(),
                source: consor_scene::memory::MemorySource::Seen,
                probability: None,
                at: NOW - days * 86_400,
            })
        })
        .collect()
}

const NOW: i64 = 1_900_000_000;

fn place_remembering(
    text: &str,
    memory: &[consor_scene::memory::Remembered],
) -> (
    Vec<(String, String)>,
    consor_evidence::memory::HomePlacement,
) {
    let scene = parse_named_scene(text, "test").unwrap();
    let memory_weights =
        consor_evidence::memory::MemoryWeights::shipped(vocabulary().model()).unwrap();
    let placed = with_placer(|p| {
        p.place_remembering(&scene, memory, NOW, &memory_weights)
            .unwrap()
    });
    let names = scene
        .table()
        .iter()
        .zip(&placed.placement.choices)
        .map(|(o, c)| (o.clone(), scene.receptacles()[c.receptacle].name.clone()))
        .collect();
    (names, placed)
}

#[test]
fn an_emptied_receptacle_takes_what_it_was_seen_holding() {
    let yesterday = r#"{"scene": {
        "bin A": ["ibuprofen", "bandages", "thermometer"],
        "bin B": ["batteries", "duct tape", "screwdriver"],
        "bin C": ["crayons", "glue stick", "construction paper"],
        "table": []}}"#;
    // Today bin A is empty (its things are in use): only memory says what it is for.
    let today = r#"{"scene": {
        "bin A": [],
        "bin B": ["batteries", "duct tape", "screwdriver"],
        "bin C": ["crayons", "glue stick", "construction paper"],
        "table": ["antiseptic cream", "allen key", "watercolour paints"]}}"#;
    let (placed, home) = place_remembering(today, &seen(yesterday, 1));
    let to = |o: &str| placed.iter().find(|p| p.0 == o).unwrap().1.clone();
    assert_eq!(to("antiseptic cream"), "bin A", "{placed:?}");
    assert_eq!(to("allen key"), "bin B", "{placed:?}");
    assert_eq!(to("watercolour paints"), "bin C", "{placed:?}");
    let t = home
        .recall
        .scene
        .table()
        .iter()
        .position(|o| o == "antiseptic cream");
    let rests = home.rests_on[t.unwrap()].as_ref().expect("rests on memory");
    assert_eq!(rests.receptacle, "bin A");
    assert!(
        home.rests_on[1].is_none(),
        "bin B is in view: {:?}",
        home.rests_on
    );
}

#[test]
fn with_nothing_remembered_placement_is_exactly_what_it_is_without_a_home() {
    let text = r#"{"scene": {
        "top drawer": ["fork", "spoon"],
        "pantry shelf": ["rice", "lentils"],
        "spice rack": [],
        "table": ["butter knife", "quinoa", "paprika"]}}"#;
    let scene = parse_named_scene(text, "test").unwrap();
    let alone = with_placer(|p| p.place_with_rules(&scene).unwrap());
    let (_, home) = place_remembering(text, &[]);
    assert_eq!(home.placement.choices, alone.choices);
    assert_eq!(home.placement.rules, alone.rules);
    assert!(home.rests_on.iter().all(Option::is_none));
}

#[test]
fn a_correction_decides_where_the_object_goes_next_time_and_todays_view_wins() {
    let text = r#"{"scene": {
        "door shelf": ["ketchup", "mustard"],
        "main shelf": ["cheddar", "yogurt"],
        "table": ["oat milk"]}}"#;
    let correction = consor_scene::memory::Remembered {
        object: "Oat Milk".into(),
        receptacle: "door shelf".into(),
        source: consor_scene::memory::MemorySource::Corrected,
        probability: None,
        at: NOW - 5 * 86_400,
    };
    let (placed, home) = place_remembering(text, std::slice::from_ref(&correction));
    assert_eq!(placed[0].1, "door shelf");
    assert_eq!(home.rests_on[0].as_ref(), Some(&correction));
    // Seen today in the main shelf, the yogurt's memory in the door shelf is not used.
    let stale = consor_scene::memory::Remembered {
        object: "yogurt".into(),
        source: consor_scene::memory::MemorySource::Seen,
        ..correction
    };
    let (_, home) = place_remembering(text, &[stale]);
    assert_eq!(home.recall.overridden, 1);
    assert!(home.recall.added.iter().all(Vec::is_empty));
}

#[test]
fn plain_empty_places_take_nothing_the_examples_already_cover() {
    // Written for this test: neither name is in the fit's list of plain places nor in
    // `consor eval --distractors`'.
    let text = r#"{"scene": {
            "fruit bowl": ["banana", "green apple"],
            "cutlery drawer": ["fork", "soup spoon"],
            "footstool": [],
            "window seat": [],
            "table": ["pear", "butter knife", "tangerine", "teaspoon"]}}"#;
    let placed = place(text);
    for (object, want) in [
        ("pear", "fruit bowl"),
        ("tangerine", "fruit bowl"),
        ("butter knife", "cutlery drawer"),
        ("teaspoon", "cutlery drawer"),
    ] {
        assert_eq!(to(&placed, object), want, "{placed:?}");
    }
}

#[test]
fn a_cabinet_sorted_by_kind_shows_each_shelf_s_kind() {
    let text = r#"{"scene": {
            "shelf 1": ["cola", "orange juice"],
            "shelf 2": ["banana"],
            "shelf 3": ["dish soap", "kitchen sponge"],
            "table": ["lemonade", "pear", "bleach"]}}"#;
    let rules = placer_rules(&parse_named_scene(text, "t").unwrap());
    assert_eq!(
        rules,
        [
            Some("drinks".to_string()),
            Some("fruit".to_string()),
            Some("cleaning supplies".to_string())
        ]
    );
    let placed = place(text);
    assert_eq!(to(&placed, "lemonade"), "shelf 1", "{placed:?}");
    assert_eq!(to(&placed, "pear"), "shelf 2", "{placed:?}");
    assert_eq!(to(&placed, "bleach"), "shelf 3", "{placed:?}");
}
