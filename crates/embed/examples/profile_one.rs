//! One model, one name at a time, many times (for a profiler):
//! `cargo run --release -p consor-embed --example profile_one -- mpnet 300`.
use consor_embed::{Embedder, EmbeddingModel};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let model = EmbeddingModel::from_key(args.get(1).map_or("mpnet", String::as_str)).unwrap();
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(300);
    let e = Embedder::load(model).unwrap();
    let t = std::time::Instant::now();
    for i in 0..n {
        e.embed(&[&format!("blue travel mug {i}")]).unwrap();
    }
    println!(
        "{:.2} ms a name",
        t.elapsed().as_secs_f64() * 1e3 / n as f64
    );
}
