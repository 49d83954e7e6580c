//! Times one-name embeddings of each model and their growth with length, and a batch
//! of a scene's names (`cargo run --release -p consor-embed --example timing`).
use consor_embed::{Embedder, EmbeddingModel};
use std::time::Instant;

fn p50(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    for model in EmbeddingModel::ALL {
        let t = Instant::now();
        let e = match Embedder::load(model) {
            Ok(e) => e,
            Err(err) => {
                println!("{model}: {err}");
                continue;
            }
        };
        println!("{model}: load {:?}", t.elapsed());
        let times = (0..100)
            .map(|i| {
                let name = format!("blue travel mug {i}");
                let t = Instant::now();
                e.embed(&[&name]).unwrap();
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        println!("  one name p50 {:.2} ms", p50(times));
        for words in [1usize, 3, 10, 30] {
            let times = (0..30)
                .map(|i| {
                    let name: Vec<String> = (0..words).map(|w| format!("w{w}x{i}")).collect();
                    let name = name.join(" ");
                    let t = Instant::now();
                    e.embed(&[&name]).unwrap();
                    t.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            println!("  {words} words p50 {:.2} ms", p50(times));
        }
        let scene: Vec<String> = (0..20)
            .map(|i| format!("kitchen thing number {i}"))
            .collect();
        let refs: Vec<&str> = scene.iter().map(String::as_str).collect();
        let t = Instant::now();
        e.embed(&refs).unwrap();
        println!(
            "  20 names at once {:.1} ms",
            t.elapsed().as_secs_f64() * 1e3
        );
    }
}
