//! `consor dataset`: generate the dataset of docs/spec.md §4 into a folder.

use crate::{bad_input, Failure};
use consor_dataset::{
    generate, write_atomic, write_examples, DatasetConfig, DatasetError, FileFormat, Progress,
    SplitName,
};
use consor_knowledge::Knowledge;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `consor dataset`.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Seed of every random choice; the same seed gives byte-identical files.
    #[arg(long, default_value_t = DatasetConfig::default().seed)]
    seed: u64,
    /// Seen-object goal scenes per schema (split 90/5/5 into train/val/test).
    #[arg(long, default_value_t = 2200)]
    goal_scenes_per_schema: usize,
    /// Unseen-object goal scenes per schema (the zero-shot test set; 0 for none).
    #[arg(long, default_value_t = 174)]
    unseen_goal_scenes_per_schema: usize,
    /// File format: consor (JSON Lines) or published (the authors' JSON).
    #[arg(long, value_enum, default_value_t = Format::Consor)]
    format: Format,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Format {
    Consor,
    Published,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let start = Instant::now();
    let config = DatasetConfig {
        seed: args.seed,
        goal_scenes_per_schema: args.goal_scenes_per_schema,
        unseen_goal_scenes_per_schema: args.unseen_goal_scenes_per_schema,
        ..DatasetConfig::default()
    };
    let format = match args.format {
        Format::Consor => FileFormat::Consor,
        Format::Published => FileFormat::Published,
    };
    std::fs::create_dir_all(&args.out)
        .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", args.out.display()))?;

    let bar = crate::progress::bar("{msg:28} [{bar:30}] {pos}/{len} ({elapsed})");
    let mut stage = "";
    let mut on_progress = |p: Progress| {
        if p.stage != stage {
            stage = p.stage;
            bar.set_message(p.stage);
            bar.reset();
            bar.set_length(p.total);
        }
        bar.set_position(p.done);
    };
    let dataset =
        generate(Knowledge::builtin(), &config, &mut on_progress).map_err(|e| match e {
            DatasetError::Config(_)
            | DatasetError::Exhausted { .. }
            | DatasetError::Coverage { .. } => bad_input(e),
            other => Failure::Other(other.into()),
        })?;
    let generated = start.elapsed();

    bar.set_message("writing files");
    bar.reset();
    bar.set_length(SplitName::ALL.len() as u64);
    for split in SplitName::ALL {
        let Some(examples) = dataset.splits.get(&split) else {
            continue;
        };
        if examples.is_empty() {
            continue;
        }
        let path = args
            .out
            .join(format!("{}.{}", split.name(), format.extension()));
        write_examples(&path, examples, format)?;
        bar.inc(1);
    }
    let stats = serde_json::to_vec_pretty(&dataset.stats)?;
    write_atomic(&args.out.join("stats.json"), &stats)?;
    bar.finish_and_clear();

    println!("{}", dataset.stats.summary());
    println!(
        "wrote {} in {:.1} s (generation {:.1} s, seed {})",
        args.out.display(),
        start.elapsed().as_secs_f64(),
        generated.as_secs_f64(),
        config.seed
    );
    Ok(())
}
