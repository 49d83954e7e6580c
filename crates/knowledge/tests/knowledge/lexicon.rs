//! WordNet for any noun: the shipped extraction, morphy, head nouns and sense choice.

use consor_knowledge::{Knowledge, Lexicon};
use std::time::Instant;

fn lex() -> &'static Lexicon {
    Lexicon::builtin()
}

/// The synsets of the known objects, in the full noun graph.
fn household() -> Vec<usize> {
    let k = Knowledge::builtin();
    k.objects()
        .iter()
        .filter_map(|o| o.synset)
        .map(|s| lex().graph().index(k.wordnet().name(s)).unwrap())
        .collect()
}

fn sense(name: &str) -> String {
    let m = lex()
        .resolve(name, &household())
        .unwrap_or_else(|| panic!("{name}: no sense"));
    lex().graph().name(m.synset).to_string()
}

#[test]
fn the_extraction_holds_all_of_wordnet_3_nouns() {
    let t = Instant::now();
    let l = lex();
    eprintln!("loaded in {:?}", t.elapsed());
    assert_eq!(l.graph().len(), 82_115);
    assert_eq!(
        l.lexname(l.graph().index("hammer.n.02").unwrap()),
        "noun.artifact"
    );
    assert_eq!(
        l.lexname(l.graph().index("apple.n.01").unwrap()),
        "noun.food"
    );
    assert!(l.is_part(l.graph().index("hammer.n.01").unwrap()));
    assert_eq!(l.senses("coffee_mug").len(), 1);
}

#[test]
fn morphy_follows_nltk() {
    // Values from NLTK 3.x `wn.morphy(w, wn.NOUN)` (its _morphy returns the list).
    assert_eq!(lex().morphy("socks"), ["sock"]);
    assert_eq!(lex().morphy("dishes"), ["dish"]);
    assert_eq!(lex().morphy("knives"), ["knife"]);
    assert_eq!(lex().morphy("men"), ["men", "man"]);
    assert_eq!(lex().morphy("geese"), ["goose"]);
    assert_eq!(lex().morphy("glasses"), ["glasses", "glass"]);
    assert_eq!(lex().morphy("batteries"), ["battery"]);
    assert_eq!(lex().morphy("boxes"), ["box"]);
    assert_eq!(lex().morphy("mice"), ["mouse"]);
    assert_eq!(lex().morphy("coffee_mugs"), ["coffee_mug"]);
    assert!(lex().morphy("dark_purple_socks").is_empty());
    assert!(lex().morphy("xyzzyq").is_empty());
}

#[test]
fn multi_word_names_take_the_longest_lemma_then_the_head_noun() {
    let h = household();
    let m = lex().resolve("dark purple socks", &h).unwrap();
    assert_eq!(
        (lex().graph().name(m.synset), m.lemma.as_str(), m.head_noun),
        ("sock.n.01", "sock", true)
    );
    let m = lex().resolve("Folgers instant coffee", &h).unwrap();
    assert_eq!(
        (lex().graph().name(m.synset), m.head_noun),
        ("instant_coffee.n.01", true)
    );
    let m = lex().resolve("Coffee Mug", &h).unwrap();
    assert_eq!(
        (lex().graph().name(m.synset), m.head_noun),
        ("coffee_mug.n.01", false)
    );
    assert_eq!(sense("Lego brick"), "brick.n.01");
    assert_eq!(sense("T-shirt"), "jersey.n.03");
    assert_eq!(sense("baby's bottles"), "bottle.n.01");
    assert!(lex().resolve("Folgers", &h).is_none());
    assert!(lex().resolve("", &h).is_none());
}

#[test]
fn a_package_named_last_is_read_as_what_it_holds() {
    // WordNet 3.0: rice is grain.n.02's hyponym, soup a dish.n.02.
    assert_eq!(sense("jasmine rice bags"), "rice.n.01");
    assert_eq!(sense("tomato soup can"), "soup.n.01");
    assert_eq!(sense("sugar box"), "sugar.n.01");
    // Compounds of their own, and a package of something that is no food or
    // substance, stay packages.
    assert!(sense("tea bag").starts_with("tea_bag.n."));
    assert_eq!(sense("water bottle"), "water_bottle.n.01");
    assert_eq!(sense("shoe box"), "box.n.01");
    assert_eq!(sense("bag"), "bag.n.01");
}

#[test]
fn senses_prefer_physical_household_things() {
    assert_eq!(sense("hammer"), "hammer.n.02"); // the tool, not the gun part (n.01)
    assert_eq!(sense("glass"), "glass.n.02"); // the container, not the substance
    assert_eq!(sense("mouse"), "mouse.n.04"); // the computer mouse, not the animal
    assert_eq!(sense("apple"), "apple.n.01"); // the fruit, not the tree
    assert_eq!(sense("mug"), "mug.n.04"); // the vessel, not a mugful
    assert_eq!(sense("plate"), "plate.n.04"); // the dish, not home plate
    assert_eq!(sense("bat"), "bat.n.05"); // the club, not the animal
    assert_eq!(sense("drawer"), "drawer.n.01");
}

#[test]
fn wup_on_the_full_graph_equals_nltk_for_the_known_objects() {
    let k = Knowledge::builtin();
    let text = include_str!("../data/nltk_wup.json");
    let v: serde_json::Value = serde_json::from_str(text).unwrap();
    let g = lex().graph();
    let full = |name: &str| {
        let id = k.lookup(name).unwrap();
        g.index(k.wordnet().name(k.object(id).synset.unwrap()))
            .unwrap()
    };
    for p in v["pairs"].as_array().unwrap() {
        let (a, b, s) = (
            p[0].as_str().unwrap(),
            p[1].as_str().unwrap(),
            p[2].as_f64().unwrap(),
        );
        assert_eq!(g.wup_similarity(full(a), full(b)), Some(s), "{a}-{b}");
    }
}
