//! Knowledge for any name.

use consor_knowledge::open::{
    evaluate_inference, EmbeddingModel, InferenceSettings, Provenance, Thresholds, Vocabulary,
    AFFORDANCE_TARGET, RETAIL_TARGET,
};
use std::sync::OnceLock;

fn vocab() -> &'static Vocabulary {
    static V: OnceLock<Vocabulary> = OnceLock::new();
    V.get_or_init(|| Vocabulary::new().unwrap())
}

#[test]
fn inferred_labels_recover_held_out_known_objects() {
    for model in EmbeddingModel::ALL {
        labels_recover_held_out_known_objects(&Vocabulary::with_embedding(model).unwrap());
    }
}

fn labels_recover_held_out_known_objects(vocabulary: &Vocabulary) {
    let r = evaluate_inference(vocabulary, &InferenceSettings::default()).unwrap();
    eprintln!("{}: {r:#?}", vocabulary.model());
    assert_eq!(r.retail_objects, 67);
    assert_eq!(r.affordance_labels, 38 * 6);
    // The thresholds in the code are the ones this evaluation chooses.
    let thresholds = Thresholds::of(vocabulary.model());
    assert_eq!(r.chosen_retail_threshold, thresholds.retail);
    assert_eq!(r.chosen_affordance_threshold, thresholds.affordance);
    assert!(
        r.department_kept_accuracy >= RETAIL_TARGET && r.department_coverage > 0.3,
        "{r:?}"
    );
    assert!(
        r.department_accuracy > r.department_majority_baseline + 0.2,
        "{r:?}"
    );
    assert!(
        r.affordance_kept_accuracy >= AFFORDANCE_TARGET && r.affordance_coverage > 0.3,
        "{r:?}"
    );
    assert!(
        r.affordance_accuracy > r.affordance_majority_baseline,
        "{r:?}"
    );
}

#[test]
fn known_names_keep_their_exact_knowledge() {
    let d = &vocab().describe(&["soap dispenser"]).unwrap()[0];
    let k = vocab().knowledge();
    let id = k.lookup("SoapBottle").unwrap();
    assert_eq!(d.known, Some(id));
    assert_eq!(d.provenance, Provenance::Known);
    assert_eq!(
        d.retail.value.as_deref(),
        Some(&k.object(id).retail_paths[0][1..])
    );
    assert_eq!(d.nearest[0].0, id);
}

#[test]
fn free_text_names_get_a_sense_neighbours_and_labels() {
    let d = vocab()
        .describe(&["Folgers instant coffee", "dark purple socks", "qwxzzv"])
        .unwrap();
    let coffee = &d[0];
    assert_eq!(coffee.provenance, Provenance::Inferred);
    assert_eq!(coffee.sense.as_ref().unwrap().synset, "instant_coffee.n.01");
    assert_eq!(
        coffee.sense.as_ref().unwrap().hypernym_path.last().unwrap(),
        "entity.n.01"
    );
    assert_eq!(coffee.nearest.len(), 3);
    assert!(coffee.nearest[0].1 >= coffee.nearest[1].1);
    let nodes = retail_nodes();
    assert!(nodes.contains(&coffee.retail.best[..1].to_vec()));
    assert_eq!(coffee.retail_confidences.len(), coffee.retail.best.len());
    assert!(coffee.retail_confidences.windows(2).all(|w| w[1] <= w[0]));
    let socks = &d[1];
    assert_eq!(socks.sense.as_ref().unwrap().synset, "sock.n.01");
    assert!(nodes.contains(&socks.retail.best));
    assert!(d[2].sense.is_none());
    for x in &d {
        assert_eq!(x.affordances.len(), 6);
        for a in &x.affordances {
            assert!((0.5..=1.0).contains(&a.confidence));
            let threshold = Thresholds::of(vocab().model()).affordance;
            assert_eq!(a.value.is_some(), a.confidence >= threshold);
        }
    }
}

/// Every retail path prefix of the known objects, below the root.
fn retail_nodes() -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for p in vocab()
        .knowledge()
        .objects()
        .iter()
        .flat_map(|o| &o.retail_paths)
    {
        for d in 2..=p.len() {
            out.push(p[1..d].to_vec());
        }
    }
    out
}

#[test]
fn the_shipped_anchor_embeddings_are_current() {
    use consor_knowledge::open::{anchor_texts, shipped_embeddings};
    let texts = anchor_texts(vocab().knowledge());
    let shipped = shipped_embeddings(vocab().model(), &texts).unwrap_or_else(|| {
        panic!(
            "the shipped anchor embeddings of {} are stale: rerun tools/convert-minilm's embed-anchors",
            vocab().model()
        )
    });
    let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
    let fresh = vocab().embed(&refs).unwrap();
    for ((t, a), b) in texts.iter().zip(&shipped).zip(&fresh) {
        let c = consor_embed::cosine(a, b);
        assert!(c >= 0.9999, "{t}: cosine {c}");
    }
}
