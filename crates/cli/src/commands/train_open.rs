//! `consor train-open`: train the open-vocabulary model on broad-vocabulary synthetic
//! scenes (made on the fly from the shipped WordNet, knowledge and Housekeep votes).

use crate::progress;
use crate::{bad_input, Failure};
use consor_knowledge::open::{choose_embedding, EmbeddingModel, Vocabulary};
use consor_knowledge::receptacle_affinity::ReceptacleAffinity;
use consor_model::open::encoding::OpenEncoder;
use consor_model::open::train::{train_open_ensemble, OpenTrainConfig, OpenTrainEvent};
use consor_model::ModelError;
use std::path::PathBuf;

/// Arguments of `consor train-open`.
#[derive(clap::Args)]
pub struct Args {
    /// Run folder: one folder per member (checkpoints, optimizer state, log) and the
    /// ensemble's best.ckpt; copy that to models/consor-open.ckpt (MiniLM) or
    /// models/consor-open-mpnet.ckpt (MPNet) to ship it.
    #[arg(long)]
    out: PathBuf,
    /// Continue the run in --out from its last finished epoch.
    #[arg(long)]
    resume: bool,
    /// Training scenes.
    #[arg(long, default_value_t = OpenTrainConfig::default().scenes)]
    scenes: usize,
    /// Validation scenes.
    #[arg(long, default_value_t = OpenTrainConfig::default().val_scenes)]
    val_scenes: usize,
    /// Epochs at most.
    #[arg(long, default_value_t = OpenTrainConfig::default().epochs)]
    epochs: usize,
    /// Epochs without a better validation accuracy before stopping.
    #[arg(long, default_value_t = OpenTrainConfig::default().patience)]
    patience: usize,
    /// Models in the ensemble (member N is trained with seed + N − 1 in RUN_DIR/member-N;
    /// their probabilities are averaged). The shipped model has 2.
    #[arg(long, default_value_t = 2)]
    members: usize,
    /// The name embedding the network reads: `mpnet` or `minilm` (default: mpnet when
    /// present, else minilm); the shipped checkpoints are models/consor-open-mpnet.ckpt
    /// and models/consor-open.ckpt.
    #[arg(long, value_parser = super::choices::embeddings())]
    embedding: Option<EmbeddingModel>,
    /// Seed of the scenes, initialisation and batch order.
    #[arg(long, default_value_t = OpenTrainConfig::default().seed)]
    seed: u64,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    choose_embedding(args.embedding);
    let vocabulary = Vocabulary::new()?;
    let config = OpenTrainConfig {
        seed: args.seed,
        scenes: args.scenes,
        val_scenes: args.val_scenes,
        epochs: args.epochs,
        patience: args.patience,
        net: OpenTrainConfig::default()
            .net
            .with_embedding_dim(vocabulary.model().dim()),
        ..OpenTrainConfig::default()
    };
    let affinity = ReceptacleAffinity::builtin(&vocabulary)?;
    let encoder = OpenEncoder {
        vocabulary: &vocabulary,
        affinity: &affinity,
    };
    let bar = progress::bar("{msg:<34} [{bar:30}] {pos}/{len} {elapsed_precise}");
    let started = std::time::Instant::now();
    let summary = train_open_ensemble(
        &encoder,
        &config,
        args.members,
        &args.out,
        args.resume,
        &mut |e| match e {
            OpenTrainEvent::Preparing { stage, done, total } => {
                bar.set_length(total as u64);
                bar.set_position(done as u64);
                bar.set_message(stage);
            }
            OpenTrainEvent::Batch {
                epoch,
                done,
                total,
                loss,
            } => {
                bar.set_length(total as u64);
                bar.set_position(done as u64);
                bar.set_message(format!("epoch {epoch} loss {loss:.4}"));
            }
            OpenTrainEvent::Epoch(r) => progress::say(&bar, r.to_string()),
        },
    )
    .map_err(|e| match e {
        ModelError::Config(_) => bad_input(e),
        other => Failure::Other(other.into()),
    })?;
    bar.finish_and_clear();
    for (i, m) in summary.members.iter().enumerate() {
        println!(
            "member {}: best validation accuracy {:.1} % (epoch {})",
            i + 1,
            100.0 * m.run.best.0,
            m.run.best.1
        );
    }
    println!(
        "ensemble: validation accuracy {:.1} % (member 1's validation scenes), temperature \
         {:.3}, {:.0} s in this session",
        100.0 * summary.val_accuracy,
        summary.temperature,
        started.elapsed().as_secs_f64()
    );
    for (rule, acc) in &summary.per_rule {
        println!("  {rule:<22} {:.1} %", 100.0 * acc);
    }
    println!("checkpoint: {}", summary.checkpoint.display());
    Ok(())
}
