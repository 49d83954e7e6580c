//! `consor eval-memory`: what a home's memory is worth on simulated days of household
//! scenario files, and the memory weights' fit (`consor_experiments::memory`).

use crate::progress::{note_embedding, Progress};
use crate::{experiment_failure, Failure};
use consor_evidence::memory::MemoryFeature;
use consor_evidence::Weights;
use consor_experiments::memory::{self, Memory, MemoryScores};
use consor_knowledge::open::{choose_embedding, EmbeddingModel, Vocabulary};
use consor_knowledge::receptacle_affinity::ReceptacleAffinity;
use std::path::PathBuf;

/// Arguments of `consor eval-memory`.
#[derive(clap::Args)]
pub struct Args {
    /// Household scenario files to simulate days of (give each with its own --data).
    #[arg(long, required = true)]
    data: Vec<PathBuf>,
    /// Where the memory weights fitted on every simulated day are written (atomically),
    /// e.g. data/memory-weights-mpnet.json to ship them.
    #[arg(long)]
    out: Option<PathBuf>,
    /// The sentence embedding: `mpnet` or `minilm` (default: mpnet when present).
    #[arg(long, value_parser = super::choices::embeddings())]
    embedding: Option<EmbeddingModel>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    choose_embedding(args.embedding);
    note_embedding();
    let vocabulary = Vocabulary::new()?;
    let affinity = ReceptacleAffinity::builtin(&vocabulary)?;
    let weights = Weights::shipped(vocabulary.model())?;
    let files = super::fit_evidence::read_dev_files(&args.data)?;
    let days = memory::simulate(
        &vocabulary,
        &affinity,
        &weights,
        files,
        &Progress::new("scenes"),
    )
    .map_err(experiment_failure)?;
    let (scores, calibration) =
        memory::cross_validate(&days, &weights).map_err(experiment_failure)?;
    let fitted = memory::fit_all(&days, &weights);
    let command = format!(
        "consor eval-memory --embedding {} {}",
        vocabulary.model().key(),
        args.data
            .iter()
            .map(|p| format!("--data {}", p.display()))
            .collect::<Vec<_>>()
            .join(" ")
    );
    let shipped = memory::to_ship(&days, &fitted, &calibration, &weights, command);
    if let Some(out) = &args.out {
        consor_dataset::write_atomic(out, shipped.to_json().as_bytes())?;
    }
    if args.json {
        let v = serde_json::json!({ "weights": shipped, "cross_validated": scores });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("memory weights fitted on every simulated day (evidence weights held fixed):");
    for (f, w) in MemoryFeature::ALL.iter().zip(shipped.weights) {
        println!("  {w:>9.3}  {}", f.id());
    }
    println!("  own-memory recalibration: {calibration}");
    println!(
        "\ncross-validated ({} folds of every file's scenes):",
        consor_experiments::evidence::FOLDS
    );
    print_scores(&scores);
    if let Some(out) = &args.out {
        println!("\nwrote {}", out.display());
    }
    Ok(())
}

fn print_scores(files: &[MemoryScores]) {
    for f in files {
        println!(
            "\n  {} (memories recalled against today's view: {})",
            f.file, f.stale_recalled
        );
        println!(
            "    {:<32} {:<20} {:>7} {:>6} {:>8} {:>12}",
            "setting", "memory", "macro", "ECE", "objects", "view wins"
        );
        for r in &f.rows {
            let memory = match r.memory {
                Memory::None => "none",
                Memory::Uncorrected => "placements, uncorrected",
                Memory::Remembered => "remembered",
            };
            let wins = r
                .todays_view_wins
                .map_or(String::new(), |(w, n)| format!("{w} of {n}"));
            println!(
                "    {:<32} {:<20} {:>6.1}% {:>6.3} {:>8} {:>12}",
                r.setting.describe(),
                memory,
                100.0 * r.scores.overall.macro_accuracy,
                r.calibration.expected_calibration_error,
                r.scores.overall.objects,
                wins
            );
        }
    }
}
