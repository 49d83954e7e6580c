//! Writes `data/anchor-embeddings.safetensors` (MiniLM) or
//! `data/anchor-embeddings-mpnet.safetensors` (MPNet): the embeddings of the texts that
//! every description compares with (`consor_knowledge::open::anchor_texts`: the known
//! objects' display names and the retail category names), and the Housekeep
//! categories the receptacle affinity compares with, so that `consor knowledge` and
//! `consor arrange` do not embed them at every start.
//!
//! ```sh
//! cargo run -p consor-convert-minilm --release --bin embed-anchors -- --embedding minilm
//! cargo run -p consor-convert-minilm --release --bin embed-anchors -- --embedding mpnet
//! ```
//!
//! Rerun after the shipped model or `data/knowledge.json` changes; a test in
//! `crates/knowledge` fails while the file is stale (consor then embeds the texts at
//! run time, correct but slower).

use anyhow::{Context, Result};
use clap::Parser;
use consor_knowledge::open::{anchor_texts, Vocabulary};
use consor_knowledge::Knowledge;
use std::collections::HashMap;
use std::path::PathBuf;

#[derive(Parser)]
#[command(about = "Embed the known objects' and retail categories' names for consor")]
struct Args {
    /// The embedding: `minilm` or `mpnet`.
    #[arg(long)]
    embedding: String,
    /// Output file (written atomically; default: the shipped file of that embedding).
    #[arg(long)]
    out: Option<PathBuf>,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let Some(model) = consor_embed::EmbeddingModel::from_key(&args.embedding) else {
        anyhow::bail!("--embedding {:?}: give minilm or mpnet", args.embedding);
    };
    consor_embed::choose(Some(model));
    let out = args
        .out
        .unwrap_or_else(|| PathBuf::from(consor_knowledge::open::anchor_embeddings_file(model).0));
    let mut texts = anchor_texts(Knowledge::builtin());
    for c in consor_knowledge::receptacle_affinity::housekeep_categories()? {
        if !texts.contains(&c) {
            texts.push(c);
        }
    }
    let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
    let vocabulary = Vocabulary::new()?;
    let vectors = vocabulary.embed(&refs)?;
    let mut bytes = Vec::with_capacity(texts.len() * model.dim() * 4);
    for v in &vectors {
        for x in v.iter() {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
    }
    let view = safetensors::tensor::TensorView::new(
        safetensors::Dtype::F32,
        vec![texts.len(), model.dim()],
        &bytes,
    )?;
    let metadata = HashMap::from([
        ("texts".to_string(), serde_json::to_string(&texts)?),
        ("model".to_string(), model.name().to_string()),
    ]);
    let data = safetensors::serialize([("embeddings", view)], Some(metadata))?;
    let tmp = out.with_extension("tmp");
    std::fs::write(&tmp, &data).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &out)?;
    println!("{} texts embedded → {}", texts.len(), out.display());
    Ok(())
}
