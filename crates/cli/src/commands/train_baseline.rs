//! `consor train-baseline`: fit a baseline on a dataset folder's training split.

use crate::{experiment_failure, Failure};
use consor_experiments::methods::fit_abdo;
use std::path::PathBuf;
use std::time::Instant;

/// Baselines that learn from the training set.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Baseline {
    /// Abdo et al. 2016: matrix factorisation of pairwise ratings.
    AbdoCf,
}

/// Arguments of `consor train-baseline`.
#[derive(clap::Args)]
pub struct Args {
    /// Which baseline.
    #[arg(value_enum)]
    baseline: Baseline,
    /// Dataset folder with a train file (`consor dataset --out DIR`).
    #[arg(long)]
    data: PathBuf,
    /// The model file to write (JSON).
    #[arg(long)]
    out: PathBuf,
    /// Seed of the initialisation and the clustering.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    match args.baseline {
        Baseline::AbdoCf => {
            let started = Instant::now();
            let model = fit_abdo(&args.data, args.seed).map_err(experiment_failure)?;
            model.save(&args.out)?;
            let f = &model.fit;
            println!(
                "abdo-cf: {} goal scenes, {} pairs × 4 schemas: {} known ratings ({} conflicting, {} never seen)",
                f.goal_scenes,
                model.pair_bias.len(),
                f.known_entries,
                f.conflicting_entries,
                f.missing_entries
            );
            println!(
                "fitted in {} Adam steps ({:.2} s): squared error {:.2} → {:.2}; wrote {}",
                f.steps,
                started.elapsed().as_secs_f64(),
                f.initial_squared_error,
                f.final_squared_error,
                args.out.display()
            );
        }
    }
    Ok(())
}
