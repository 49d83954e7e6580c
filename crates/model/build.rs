//! Embeds the shipped checkpoints (`models/consor.ckpt`, the ConSOR-benchmark model,
//! and `models/consor-open.ckpt` and `models/consor-open-mpnet.ckpt`, the
//! open-vocabulary model on each embedding) when the repository has them.

fn main() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
    for (file, cfg) in [
        ("consor.ckpt", "shipped_model"),
        ("consor-open.ckpt", "shipped_open_model"),
        ("consor-open-mpnet.ckpt", "shipped_open_mpnet_model"),
    ] {
        let path = dir.join(file);
        println!("cargo::rerun-if-changed={}", path.display());
        println!("cargo::rustc-check-cfg=cfg({cfg})");
        if path.exists() {
            println!("cargo::rustc-cfg={cfg}");
        }
    }
}
