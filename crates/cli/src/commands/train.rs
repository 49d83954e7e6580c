//! `consor train`: train a model on a dataset folder.

use super::{load, split_file};
use crate::progress;
use crate::{bad_input, Failure};
use consor_knowledge::Knowledge;
use consor_model::config::{LossKind, PlacementRule, Preset, TrainConfig};
use consor_model::encoding::TokenOrder;
use consor_model::train::{train, TrainEvent};
use consor_model::ModelError;
use consor_scene::Schema;
use std::path::PathBuf;

/// Arguments of `consor train`.
#[derive(clap::Args)]
pub struct Args {
    /// Dataset folder with train and val files (`consor dataset --out DIR`).
    #[arg(long)]
    data: PathBuf,
    /// Run folder: checkpoints, optimizer state, log.
    #[arg(long)]
    out: PathBuf,
    /// Starting point of the settings.
    #[arg(long, value_parser = super::choices::parser(super::choices::PRESETS), default_value = "consor")]
    preset: Preset,
    /// Epochs at most.
    #[arg(long)]
    epochs: Option<usize>,
    /// Seed of initialisation and batch order.
    #[arg(long)]
    seed: Option<u64>,
    /// Continue the run in --out from its last finished epoch.
    #[arg(long)]
    resume: bool,
    /// Token order of the input (`published` leaks the goal: for comparison only).
    #[arg(long, value_parser = super::choices::parser(super::choices::TOKEN_ORDERS))]
    token_order: Option<TokenOrder>,
    /// Training objective.
    #[arg(long, value_parser = super::choices::parser(super::choices::LOSSES))]
    loss: Option<LossKind>,
    /// Placement rule.
    #[arg(long, value_parser = super::choices::parser(super::choices::PLACEMENTS))]
    placement: Option<PlacementRule>,
    /// Encoder dropout.
    #[arg(long)]
    dropout: Option<f64>,
    /// Learning rate.
    #[arg(long)]
    lr: Option<f64>,
    /// Scenes per batch.
    #[arg(long)]
    batch_size: Option<usize>,
    /// Epochs without a better validation success rate before stopping.
    #[arg(long)]
    patience: Option<usize>,
    /// Encoder width.
    #[arg(long)]
    d_model: Option<usize>,
    /// Encoder layers.
    #[arg(long)]
    layers: Option<usize>,
    /// Attention heads.
    #[arg(long)]
    heads: Option<usize>,
    /// Feed-forward width.
    #[arg(long)]
    d_ff: Option<usize>,
    /// Width of the per-scene category identity code (0: the paper's tokens).
    #[arg(long)]
    identity_dim: Option<usize>,
    /// Give the encoder each token pair's relation (same category, same container,
    /// the three schema similarities) as an attention bias: true or false.
    #[arg(long)]
    relations: Option<bool>,
    /// Put the Numberbatch word vectors into the tokens: true or false (default: the
    /// preset's).
    #[arg(long)]
    word_vectors: Option<bool>,
    /// With --relations, also give each pair whether its similarity passes the
    /// schema's threshold (the generator's rule: "rule-informed"); false gives the
    /// continuous similarities only (generic relations): true or false.
    #[arg(long)]
    threshold_bits: Option<bool>,
    /// Train and validate only on these schemas' examples, e.g.
    /// `class,utility,affordance` (leave-one-schema-out); default all four.
    #[arg(long, value_delimiter = ',')]
    schemas: Option<Vec<Schema>>,
    /// Redraw each example's table objects and container labels every epoch: true or
    /// false (default: the preset's).
    #[arg(long)]
    augment: Option<bool>,
    /// Use at most this many training examples (quick experiments).
    #[arg(long)]
    limit: Option<usize>,
}

impl Args {
    fn config(&self) -> TrainConfig {
        let mut c = TrainConfig::preset(self.preset);
        let set = |slot: &mut usize, v: Option<usize>| {
            if let Some(v) = v {
                *slot = v;
            }
        };
        set(&mut c.epochs, self.epochs);
        set(&mut c.batch_size, self.batch_size);
        set(&mut c.patience, self.patience);
        set(&mut c.model.d_model, self.d_model);
        set(&mut c.model.n_layers, self.layers);
        set(&mut c.model.n_heads, self.heads);
        set(&mut c.model.d_ff, self.d_ff);
        c.seed = self.seed.unwrap_or(c.seed);
        c.model.token_order = self.token_order.unwrap_or(c.model.token_order);
        c.loss = self.loss.unwrap_or(c.loss);
        c.model.placement = self.placement.unwrap_or(c.model.placement);
        c.model.dropout = self.dropout.unwrap_or(c.model.dropout);
        c.learning_rate = self.lr.unwrap_or(c.learning_rate);
        set(&mut c.model.identity_dim, self.identity_dim);
        c.model.relations = self.relations.unwrap_or(c.model.relations);
        c.model.word_vectors = self.word_vectors.unwrap_or(c.model.word_vectors);
        c.model.threshold_bits = self.threshold_bits.unwrap_or(c.model.threshold_bits);
        if let Some(s) = &self.schemas {
            c.schemas = s.clone();
        }
        c.augment = self.augment.unwrap_or(c.augment);
        c
    }
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let config = args.config();
    config.model.validate().map_err(bad_input)?;
    let mut train_set = load(&split_file(&args.data, "train")?)?;
    if let Some(n) = args.limit {
        train_set.truncate(n);
    }
    let val_set = load(&split_file(&args.data, "val")?)?;
    let kept = |set: &[consor_dataset::Example]| {
        set.iter()
            .filter(|e| config.schemas.contains(&e.schema))
            .count()
    };
    eprintln!(
        "training on {} examples, validating on {} (schemas {}; {:?} preset, {:?} loss, d_model {}, {} epochs at most)",
        kept(&train_set),
        kept(&val_set),
        config
            .schemas
            .iter()
            .map(|s| s.name())
            .collect::<Vec<_>>()
            .join(","),
        args.preset,
        config.loss,
        config.model.d_model,
        config.epochs
    );
    let bar = progress::bar("epoch {prefix:>3} [{bar:30}] {pos}/{len} {msg} ({elapsed})");
    let mut on_event = |e: TrainEvent| match e {
        TrainEvent::Batch {
            epoch,
            done,
            total,
            loss,
            scenes_per_s,
        } => {
            if done == 1 {
                bar.reset();
                bar.set_length(total as u64);
                bar.set_prefix(epoch.to_string());
            }
            bar.set_position(done as u64);
            bar.set_message(format!("loss {loss:.4}, {scenes_per_s:.0} scenes/s"));
        }
        TrainEvent::Validating { .. } => bar.set_message("validating"),
        TrainEvent::Epoch(r) => progress::say(&bar, r.to_string()),
    };
    let summary = train(
        Knowledge::builtin(),
        &train_set,
        &val_set,
        &config,
        &args.out,
        args.resume,
        &mut on_event,
    )
    .map_err(|e| match e {
        ModelError::Config(_) | ModelError::NoExamples { .. } | ModelError::RunFile { .. } => {
            bad_input(e)
        }
        other => Failure::Other(other.into()),
    })?;
    bar.finish_and_clear();
    println!(
        "best validation success rate {:.2} % at epoch {} of {}{}; checkpoint {}",
        100.0 * summary.best.0,
        summary.best.1,
        summary.log.len(),
        if summary.stopped_early {
            " (stopped early)"
        } else {
            ""
        },
        summary.best_checkpoint.display()
    );
    Ok(())
}
