//! Embeds the shipped checkpoint (`models/consor.ckpt`) when the repository has one.

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/consor.ckpt");
    println!("cargo::rerun-if-changed={}", path.display());
    println!("cargo::rustc-check-cfg=cfg(shipped_model)");
    if path.exists() {
        println!("cargo::rustc-cfg=shipped_model");
    }
}
