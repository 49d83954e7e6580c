//! The shipped f16 model against the original f32 model run by sentence-transformers.

use consor_embed::{cosine, CachedEmbedder, Embedder, DIM};
use serde_json::Value;

fn reference() -> Vec<(String, Vec<f32>)> {
    let text = include_str!("fixtures/minilm-reference.json");
    let v: Value = serde_json::from_str(text).unwrap();
    v["phrases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let e = p["embedding"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap() as f32)
                .collect();
            (p["text"].as_str().unwrap().to_string(), e)
        })
        .collect()
}

#[test]
fn every_phrase_matches_the_original_model() {
    let reference = reference();
    assert!(reference.len() >= 20);
    let embedder = Embedder::shared().unwrap();
    let texts: Vec<&str> = reference.iter().map(|(t, _)| t.as_str()).collect();
    // One batch (padded to the longest phrase) and one phrase at a time must agree.
    let batch = embedder.embed(&texts).unwrap();
    for ((text, want), got) in reference.iter().zip(&batch) {
        assert_eq!(got.len(), DIM);
        let c = cosine(want, got);
        assert!(c >= 0.999, "{text:?}: cosine {c} to the original model");
        let alone = &embedder.embed(&[text]).unwrap()[0];
        let c = cosine(alone, got);
        assert!(c >= 0.9999, "{text:?}: alone vs in a batch, cosine {c}");
        let norm: f32 = got.iter().map(|x| x * x).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-4, "{text:?}: norm {norm}");
    }
}

#[test]
fn related_names_are_closer_than_unrelated_ones() {
    let e = Embedder::shared().unwrap();
    let v = e.embed(&["coffee mug", "tea cup", "lawn mower"]).unwrap();
    assert!(cosine(&v[0], &v[1]) > cosine(&v[0], &v[2]) + 0.2);
}

#[test]
fn the_cache_embeds_each_text_once_and_keeps_order() {
    let cached = CachedEmbedder::new().unwrap();
    let a = cached.embed(&["pantry", "blue bin", "pantry"]).unwrap();
    assert_eq!(cached.len(), 2);
    assert_eq!(a[0], a[2]);
    let b = cached.embed(&["blue bin", "top drawer"]).unwrap();
    assert_eq!(cached.len(), 3);
    assert_eq!(a[1], b[0]);
    assert!(cached.embed(&[]).unwrap().is_empty());
}

#[test]
fn the_cache_stays_within_its_capacity_and_still_answers() {
    let plain = CachedEmbedder::new().unwrap();
    let small = CachedEmbedder::with_capacity(2).unwrap();
    let texts = ["fork", "spoon", "knife", "fork", "ladle"];
    let got = small.embed(&texts).unwrap();
    assert_eq!(got.len(), texts.len());
    assert!(small.len() <= 2);
    // Every answer is the text's own embedding, evicted or not.
    let want = plain.embed(&texts).unwrap();
    for (g, w) in got.iter().zip(&want) {
        assert!(consor_embed::cosine(g, w) > 0.9999);
    }
    let again = small.embed(&["spoon", "fork"]).unwrap();
    assert!(consor_embed::cosine(&again[0], &want[1]) > 0.9999);
    assert!(small.len() <= 2);
}
