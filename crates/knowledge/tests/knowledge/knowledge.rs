//! The shipped knowledge file: its content, the schema similarities of docs/spec.md §3, name
//! resolution and validation errors.

use consor_knowledge::{Knowledge, KnowledgeError, Split, BUILTIN_KNOWLEDGE_JSON};

fn k() -> &'static Knowledge {
    Knowledge::builtin()
}

fn id(name: &str) -> consor_knowledge::ObjectId {
    k().lookup(name).unwrap()
}

#[test]
fn shipped_file_has_the_papers_categories() {
    let seen = k().split(Split::Seen);
    let unseen = k().split(Split::Unseen);
    assert_eq!(seen.len(), 28);
    assert_eq!(unseen.len(), 10);
    assert_eq!(k().objects().len(), 67);
    for o in seen.iter().chain(&unseen) {
        let info = k().object(*o);
        assert!(info.synset.is_some(), "{} has a synset", info.name);
        assert!(
            !info.retail_paths.is_empty(),
            "{} has retail paths",
            info.name
        );
        assert!(info.affordances.is_some(), "{} has affordances", info.name);
        assert_eq!(info.vector.len(), 300);
        let norm: f64 = info
            .vector
            .iter()
            .map(|&v| f64::from(v).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            (norm - 1.0).abs() < 1e-3,
            "{} vector norm {norm}",
            info.name
        );
    }
    let names: Vec<&str> = unseen.iter().map(|&o| k().name(o)).collect();
    assert_eq!(
        names,
        [
            "Apple",
            "Box",
            "Ladle",
            "Mug",
            "Pan",
            "PaperTowelRoll",
            "Pencil",
            "SprayBottle",
            "Vase",
            "WateringCan"
        ]
    );
    assert_eq!(
        k().wordnet().name(k().object(id("Cloth")).synset.unwrap()),
        "fabric.n.01"
    );
    assert_eq!(
        k().wordnet()
            .name(k().object(id("SprayBottle")).synset.unwrap()),
        "atomizer.n.01"
    );
}

/// docs/spec.md §3's check values from the reference implementation.
#[test]
fn spec_check_values() {
    let rows: [(&str, &str, f64, f64, f64); 6] = [
        ("Apple", "Potato", 0.7058823529411765, 0.5, 0.0),
        ("Cup", "Bowl", 0.8235294117647058, 0.5, 0.0),
        ("Book", "Newspaper", 0.5, 1.0, 0.5),
        (
            "Cloth",
            "Towel",
            0.8571428571428571,
            0.3333333333333333,
            0.0,
        ),
        ("SoapBottle", "DishSponge", 0.23529411764705882, 0.5, 1.0),
        (
            "WineBottle",
            "Bottle",
            0.9473684210526315,
            0.6153846153846154,
            0.0,
        ),
    ];
    for (a, b, wup, retail, jaccard) in rows {
        for (x, y) in [(id(a), id(b)), (id(b), id(a))] {
            assert_eq!(k().wup_similarity(x, y), Some(wup), "class {a}-{b}");
            assert_eq!(k().retail_similarity(x, y), Some(retail), "utility {a}-{b}");
            assert_eq!(
                k().affordance_distance(x, y),
                Some(jaccard),
                "affordance {a}-{b}"
            );
        }
    }
}

/// Every pair of the 38 categories against NLTK 3.x's `wup_similarity`
/// (`tools/nltk_wup_reference.py` wrote the fixture).
#[test]
fn wup_equals_nltk_for_every_pair() {
    let text = include_str!("../data/nltk_wup.json");
    let v: serde_json::Value = serde_json::from_str(text).unwrap();
    let pairs = v["pairs"].as_array().unwrap();
    assert!(
        pairs.len() >= 38 * 39 / 2,
        "fixture has {} pairs",
        pairs.len()
    );
    for p in pairs {
        let (a, b, s) = (
            p[0].as_str().unwrap(),
            p[1].as_str().unwrap(),
            p[2].as_f64().unwrap(),
        );
        assert_eq!(k().wup_similarity(id(a), id(b)), Some(s), "{a}-{b}");
    }
}

#[test]
fn names_resolve_case_insensitively_and_by_display_name() {
    assert_eq!(id("soapbottle"), id("SoapBottle"));
    assert_eq!(id("Soap Dispenser"), id("SoapBottle"));
    assert_eq!(id("Basket Ball"), id("BasketBall"));
    assert_eq!(id("basket_ball"), id("BasketBall"));
    assert_eq!(id("PAPER TOWEL ROLL"), id("PaperTowelRoll"));
    assert_eq!(k().name(id("paper towel roll")), "PaperTowelRoll");
}

#[test]
fn unknown_names_list_close_matches() {
    match k().lookup("Bowel") {
        Err(KnowledgeError::UnknownObject { name, suggestions }) => {
            assert_eq!(name, "Bowel");
            assert_eq!(suggestions[0], "Bowl");
        }
        other => panic!("expected UnknownObject, got {other:?}"),
    }
    let msg = k().lookup("Tomatoe").unwrap_err().to_string();
    assert!(
        msg.starts_with("unknown object 'Tomatoe'; did you mean Tomato"),
        "{msg}"
    );
}

fn edited(from: &str, to: &str) -> String {
    assert!(BUILTIN_KNOWLEDGE_JSON.contains(from), "{from}");
    BUILTIN_KNOWLEDGE_JSON.replacen(from, to, 1)
}

#[test]
fn invalid_files_are_rejected_with_reasons() {
    let bad_version = edited("\"format_version\": 1", "\"format_version\": 7");
    assert_eq!(
        Knowledge::from_json(&bad_version).unwrap_err(),
        KnowledgeError::FormatVersion {
            found: 7,
            expected: 1
        }
    );
    let unknown_synset = edited("\"synset\": \"bowl.n.01\"", "\"synset\": \"bowl.n.99\"");
    let e = Knowledge::from_json(&unknown_synset)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("Bowl") && e.contains("unknown synset 'bowl.n.99'"),
        "{e}"
    );
    let short_vector = edited("\"vector\": [", "\"vector\": [0.5, ");
    let e = Knowledge::from_json(&short_vector).unwrap_err().to_string();
    assert!(e.contains("vector has 301 values, expected 300"), "{e}");
    let truncated = &BUILTIN_KNOWLEDGE_JSON[..1000];
    match Knowledge::from_json(truncated).unwrap_err() {
        KnowledgeError::Json { line, .. } => assert!(line > 1),
        other => panic!("{other:?}"),
    }
}
