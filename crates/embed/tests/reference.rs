//! Both models against the originals run by sentence-transformers (f32), from the
//! fixtures that `tools/embedding_reference.py` wrote.
//! The MPNet tests need its files in consor's cache (`scripts/fetch-mpnet`, which
//! `scripts/test` runs first).

use consor_embed::{cosine, CachedEmbedder, Embedder, EmbeddingModel};
use serde_json::Value;

fn reference(text: &str) -> Vec<(String, Vec<f32>)> {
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

fn model(m: EmbeddingModel) -> &'static Embedder {
    match consor_embed::shared_model(m) {
        Ok(e) => e,
        Err(e) => panic!("{m}: {e}"),
    }
}

fn matches_the_original(m: EmbeddingModel, fixture: &str) {
    let reference = reference(fixture);
    assert!(reference.len() >= 20);
    let embedder = model(m);
    let texts: Vec<&str> = reference.iter().map(|(t, _)| t.as_str()).collect();
    // One batch and one phrase at a time must agree, and both with the original.
    let batch = embedder.embed(&texts).unwrap();
    let mut lowest = f32::INFINITY;
    for ((text, want), got) in reference.iter().zip(&batch) {
        assert_eq!(got.len(), m.dim());
        assert_eq!(want.len(), m.dim());
        let c = cosine(want, got);
        lowest = lowest.min(c);
        assert!(c >= 0.999, "{m} {text:?}: cosine {c} to the original model");
        let alone = &embedder.embed(&[text]).unwrap()[0];
        let c = cosine(want, alone);
        assert!(
            c >= 0.999,
            "{m} {text:?} alone: cosine {c} to the original model"
        );
        let c = cosine(alone, got);
        assert!(c >= 0.9999, "{m} {text:?}: alone vs in a batch, cosine {c}");
        let norm: f32 = got.iter().map(|x| x * x).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-4, "{m} {text:?}: norm {norm}");
    }
    eprintln!(
        "{m}: lowest cosine to the original {lowest:.6} over {} phrases",
        texts.len()
    );
}

#[test]
fn every_phrase_matches_the_original_minilm() {
    matches_the_original(
        EmbeddingModel::MiniLm,
        include_str!("fixtures/minilm-reference.json"),
    );
}

#[test]
fn every_phrase_matches_the_original_mpnet() {
    matches_the_original(
        EmbeddingModel::MpNet,
        include_str!("fixtures/mpnet-reference.json"),
    );
}

#[test]
fn related_names_are_closer_than_unrelated_ones() {
    for m in EmbeddingModel::ALL {
        let v = model(m)
            .embed(&["coffee mug", "tea cup", "lawn mower"])
            .unwrap();
        assert!(cosine(&v[0], &v[1]) > cosine(&v[0], &v[2]) + 0.2, "{m}");
    }
}

#[test]
fn the_cache_embeds_each_text_once_and_keeps_order() {
    let cached = CachedEmbedder::over(model(EmbeddingModel::MiniLm), 100);
    let a = cached.embed(&["pantry", "blue bin", "pantry"]).unwrap();
    assert_eq!(cached.len(), 2);
    assert_eq!(a[0], a[2]);
    let b = cached.embed(&["blue bin", "top drawer"]).unwrap();
    assert_eq!(cached.len(), 3);
    assert_eq!(a[1], b[0]);
    assert!(cached.embed(&[]).unwrap().is_empty());
}

#[test]
fn the_token_budget_counts_each_new_text_once_and_cached_ones_not_at_all() {
    // all-MiniLM-L6-v2's WordPiece: [CLS] cup [SEP] is 3 tokens, [CLS] coffee mug
    // [SEP] is 4 (in memory only: the name cache on disk may know them already)
    let cached = CachedEmbedder::in_memory(model(EmbeddingModel::MiniLm), 100);
    let texts = ["cup", "coffee mug", "cup"];
    assert!(!cached.uncached_tokens_exceed(&texts, 7).unwrap());
    assert!(cached.uncached_tokens_exceed(&texts, 6).unwrap());
    cached.embed(&["cup"]).unwrap();
    assert!(!cached.uncached_tokens_exceed(&texts, 4).unwrap());
    assert!(cached.uncached_tokens_exceed(&texts, 3).unwrap());
    assert!(!cached.uncached_tokens_exceed(&["cup"], 0).unwrap());
}

#[test]
fn the_cache_stays_within_its_capacity_and_still_answers() {
    let minilm = model(EmbeddingModel::MiniLm);
    let plain = CachedEmbedder::over(minilm, 100);
    let small = CachedEmbedder::over(minilm, 2);
    let texts = ["fork", "spoon", "knife", "fork", "ladle"];
    let got = small.embed(&texts).unwrap();
    assert_eq!(got.len(), texts.len());
    assert!(small.len() <= 2);
    // Every answer is the text's own embedding, evicted or not.
    let want = plain.embed(&texts).unwrap();
    for (g, w) in got.iter().zip(&want) {
        assert!(cosine(g, w) > 0.9999);
    }
    let again = small.embed(&["spoon", "fork"]).unwrap();
    assert!(cosine(&again[0], &want[1]) > 0.9999);
    assert!(small.len() <= 2);
}

/// A copy of the MPNet files in a cache of its own, with `change` applied to the
/// weights, loaded in a child process (the cache folder is read once per process).
fn load_altered(change: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let from = consor_embed::mpnet_dir().unwrap();
    let to = dir.path().join("all-mpnet-base-v2");
    std::fs::create_dir_all(&to).unwrap();
    for (name, ..) in consor_embed::MPNET_FILES {
        std::fs::copy(from.join(name), to.join(name)).unwrap();
    }
    let weights = to.join(consor_embed::MPNET_FILES[0].0);
    let mut bytes = std::fs::read(&weights).unwrap();
    match change {
        "truncate" => bytes.truncate(bytes.len() / 2),
        "flip" => {
            let i = bytes.len() - 1000;
            bytes[i] ^= 0x40;
        }
        _ => unreachable!(),
    }
    std::fs::write(&weights, bytes).unwrap();
    load_in_child(dir.path())
}

/// What [`child_loads_mpnet`] prints (stdout, then stderr), run in a child process
/// with `cache` as consor's cache (the cache folder is read once per process).
fn load_in_child(cache: &std::path::Path) -> String {
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "child_loads_mpnet",
            "--nocapture",
            "--include-ignored",
        ])
        .env("CONSOR_CACHE", cache)
        .output()
        .unwrap();
    String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr)
}

/// Run by [`load_altered`] in a child process: prints what loading MPNet gives.
#[test]
#[ignore = "run as a child of altered_weights_are_refused_with_path_and_hash"]
fn child_loads_mpnet() {
    match Embedder::load(EmbeddingModel::MpNet) {
        Ok(_) => println!("LOADED"),
        Err(e) => println!("REFUSED: {e}"),
    }
}

#[test]
fn altered_weights_are_refused_with_path_and_hash() {
    let expected = consor_embed::MPNET_FILES[0].2;
    for change in ["truncate", "flip"] {
        let out = load_altered(change);
        assert!(out.contains("REFUSED: "), "{change}: {out}");
        assert!(
            out.contains("model.f16.safetensors is refused"),
            "{change}: {out}"
        );
        assert!(
            out.contains(&format!("expected sha256 {expected}")),
            "{change}: {out}"
        );
        assert!(!out.contains("panicked"), "{change}: {out}");
    }
}

#[test]
fn a_missing_cache_says_how_to_fetch() {
    let dir = tempfile::tempdir().unwrap();
    let out = load_in_child(dir.path());
    assert!(
        out.contains("REFUSED: all-mpnet-base-v2 is not on this machine"),
        "{out}"
    );
    assert!(out.contains("run scripts/fetch-mpnet"), "{out}");
}

#[test]
fn a_passed_deadline_stops_embedding_and_a_future_one_does_not() {
    let embedder = model(EmbeddingModel::MiniLm);
    let names: Vec<String> = (0..40)
        .map(|i| format!("deadline test object {i}"))
        .collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let passed = std::time::Instant::now();
    let stopped = consor_embed::within_deadline(passed, || embedder.embed(&names));
    assert!(
        matches!(stopped, Err(consor_embed::EmbedError::DeadlinePassed)),
        "{stopped:?}"
    );
    // outside the call the thread has no deadline again
    let later = std::time::Instant::now() + std::time::Duration::from_secs(600);
    let within = consor_embed::within_deadline(later, || embedder.embed(&names)).unwrap();
    assert_eq!(within.len(), 40);
    // passes of at most DEADLINE_BATCH texts: each as the text alone gives it
    for (name, v) in names.iter().zip(&within) {
        let alone = &embedder.embed(&[name]).unwrap()[0];
        assert!(cosine(v, alone) > 0.99999, "{name}");
    }
}

#[test]
fn the_token_lower_bound_counts_words_and_punctuation_only() {
    for m in [EmbeddingModel::MiniLm, EmbeddingModel::MpNet] {
        let e = model(m);
        // (text, words and punctuation marks counted by hand)
        for (text, words) in [
            ("cup", 1),
            ("coffee mug", 2),
            ("Folgers instant coffee", 3),
            ("a.b", 3),
            ("don't", 3),
            ("  spaced\tout\nwords\r ", 3),
            ("café au lait", 3),
            // one word whatever is inside it that is not ASCII
            ("aéb", 1),
            // accents and zero-width marks alone may vanish: nothing counted
            ("\u{301}\u{301} \u{200b}", 0),
            // a form feed is dropped as a control character, not a space
            ("a\u{c}b", 1),
            ("", 0),
        ] {
            assert_eq!(e.token_lower_bound(text), words, "{m}: {text:?}");
            assert!(words <= e.token_count(text).unwrap(), "{m}: {text:?}");
        }
        // never more than the truncation keeps
        let long = "a ".repeat(1000);
        let kept = e.token_count(&long).unwrap();
        assert_eq!(e.token_lower_bound(&long), kept.min(1000));
        assert!(kept < 1000);
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(400))]
    #[test]
    fn the_token_lower_bound_never_passes_the_token_count(
        text in "[a-zA-Z0-9 .,'!\\-_()\\t\\n\u{c}\u{0}éÉ\u{301}\u{200b}\u{a0}\u{37e}\u{212a}İß中文日本語한국어😀]{0,80}"
    ) {
        for m in [EmbeddingModel::MiniLm, EmbeddingModel::MpNet] {
            let e = model(m);
            let bound = e.token_lower_bound(&text);
            let count = e.token_count(&text).unwrap();
            proptest::prop_assert!(bound <= count, "{}: {:?}: {} > {}", m, text, bound, count);
        }
    }
}

#[test]
fn cosine_is_the_dot_product_over_the_shorter_vector() {
    // Lengths around the eight running sums: none, fewer, a multiple, a remainder.
    for n in [0usize, 1, 7, 8, 9, 384, 385, 768] {
        let a: Vec<f32> = (0..n)
            .map(|i| ((i * 7919) % 101) as f32 / 50.0 - 1.0)
            .collect();
        let b: Vec<f32> = (0..n)
            .map(|i| ((i * 104_729) % 89) as f32 / 44.0 - 1.0)
            .collect();
        let exact: f64 = a
            .iter()
            .zip(&b)
            .map(|(x, y)| f64::from(*x) * f64::from(*y))
            .sum();
        let got = f64::from(cosine(&a, &b));
        assert!(
            (got - exact).abs() <= 1e-4 * (1.0 + exact.abs()),
            "{n}: {got} against {exact}"
        );
        // a longer second vector counts only as far as the first
        let mut longer = b.clone();
        longer.extend([5.0, -3.0]);
        assert_eq!(cosine(&a, &longer), cosine(&a, &b), "{n}");
        assert_eq!(cosine(&longer, &a), cosine(&a, &b), "{n}");
    }
    assert_eq!(cosine(&[0.6, 0.8], &[0.6, 0.8]), 1.0);
}
