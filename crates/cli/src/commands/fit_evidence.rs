//! `consor fit-evidence`: fit the evidence placement's weights on development scenes,
//! with every feature measured by cross-validation on every file
//! (`consor_experiments::evidence`).

use crate::progress::{note_embedding, Progress};
use crate::{bad_input, experiment_failure, Failure};
use consor_evidence::{Feature, FeatureMask};
use consor_experiments::evidence::{self, FileScores, Variant};
use consor_experiments::household::read_household;
use consor_experiments::rule_agreement::RuleAgreement;
use consor_knowledge::open::{choose_embedding, EmbeddingModel, Vocabulary};
use consor_knowledge::receptacle_affinity::ReceptacleAffinity;
use std::path::PathBuf;

/// Arguments of `consor fit-evidence`.
#[derive(clap::Args)]
pub struct Args {
    /// Household scenario files to fit on (give each with its own --data).
    #[arg(long, required = true)]
    data: Vec<PathBuf>,
    /// Where the fitted weights are written (atomically), e.g.
    /// data/evidence-weights-mpnet.json to ship them.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also measure every feature by leaving it out (cross-validated).
    #[arg(long)]
    ablation: bool,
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
    let files = read_dev_files(&args.data)?;
    let agreement = rule_agreement(&vocabulary, &files)?;
    let prepared = evidence::prepare(&vocabulary, &affinity, files, &Progress::new("scenes"))
        .map_err(experiment_failure)?;
    let all = FeatureMask::ALL;
    let (cross, calibration) =
        evidence::cross_validate(&prepared, &all).map_err(experiment_failure)?;
    let transfer = evidence::leave_one_file_out(&prepared, &all).map_err(experiment_failure)?;
    let ablation = if args.ablation {
        evidence::ablation(&prepared, &Progress::new("variants")).map_err(experiment_failure)?
    } else {
        Vec::new()
    };
    let fitted = evidence::fit_all(&prepared, &all);
    let command = format!(
        "consor fit-evidence --embedding {} {}",
        vocabulary.model().key(),
        args.data
            .iter()
            .map(|p| format!("--data {}", p.display()))
            .collect::<Vec<_>>()
            .join(" ")
    );
    let weights = evidence::to_ship(&prepared, &fitted, &calibration, command);
    if let Some(out) = &args.out {
        consor_dataset::write_atomic(out, weights.to_json().as_bytes())?;
    }
    if args.json {
        let v = serde_json::json!({
            "weights": weights,
            "cross_validated": cross,
            "leave_one_file_out": transfer,
            "ablation": ablation,
            "rule_agreement": agreement,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!(
        "weights fitted on every scene ({} Newton steps):",
        fitted.steps
    );
    for f in Feature::ALL {
        println!("  {:>9.3}  {f}", weights.weights[f]);
    }
    println!("  recalibration: {}", weights.calibration);
    println!(
        "\ncross-validated ({} folds of every file):",
        evidence::FOLDS
    );
    print_scores(&cross);
    println!(
        "\nfitted on the other files only (weights, and the recalibration on their out-of-fold \
         placements):"
    );
    print_scores(&transfer);
    print_agreement(&agreement);
    if !ablation.is_empty() {
        print_ablation(&ablation);
    }
    if let Some(out) = &args.out {
        println!("\nwrote {}", out.display());
    }
    Ok(())
}

/// Household scenario files, each with its name in tables (its file name).
pub fn read_dev_files(
    paths: &[PathBuf],
) -> Result<Vec<(String, Vec<consor_eval::household::Scenario>)>, Failure> {
    let mut files = Vec::new();
    for path in paths {
        let scenarios = read_household(path)
            .map_err(experiment_failure)?
            .ok_or_else(|| {
                bad_input(anyhow::anyhow!(
                    "{} holds no household scenarios (JSON Lines records with an \"answer\")",
                    path.display()
                ))
            })?;
        let name = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        files.push((name, scenarios));
    }
    Ok(files)
}

/// How the rules shown agree with each file's people's rules
/// (`consor_experiments::rule_agreement`).
fn rule_agreement(
    vocabulary: &Vocabulary,
    files: &[(String, Vec<consor_eval::household::Scenario>)],
) -> Result<Vec<RuleAgreement>, Failure> {
    files
        .iter()
        .map(|(name, scenarios)| {
            consor_experiments::rule_agreement::agreement(vocabulary, name, scenarios)
                .map_err(experiment_failure)
        })
        .collect()
}

fn print_agreement(files: &[RuleAgreement]) {
    println!("\nthe rules shown against the people's rules (receptacles a clause names):");
    println!(
        "  {:<28} {:>7} {:>9} {:>14} {:>9} {:>9}",
        "file", "scored", "concept", "examples only", "other", "unnamed"
    );
    for a in files {
        println!(
            "  {:<28} {:>7} {:>8.1}% {:>13.1}% {:>8.1}% {:>9}",
            a.file,
            a.scored,
            100.0 * a.concept_share(),
            100.0 * a.examples_only as f64 / a.scored.max(1) as f64,
            100.0 * a.other as f64 / a.scored.max(1) as f64,
            a.unnamed
        );
    }
}

fn print_scores(files: &[FileScores]) {
    println!(
        "  {:<28} {:>7} {:>7} {:>6} {:>16} {:>16} {:>16}",
        "file", "macro", "micro", "ECE", ">0.8 right", ">0.9 right", ">0.97 right"
    );
    for f in files {
        let bin = |c: &consor_eval::household::CalibrationScore| {
            format!("{:.1}% of {}", 100.0 * c.kept_accuracy, c.kept)
        };
        println!(
            "  {:<28} {:>6.1}% {:>6.1}% {:>6.3} {:>16} {:>16} {:>16}",
            f.file,
            100.0 * f.scores.overall.macro_accuracy,
            100.0 * f.scores.overall.micro_accuracy,
            f.calibration.expected_calibration_error,
            bin(&f.calibration),
            f.confident.first().map(bin).unwrap_or_default(),
            f.confident.get(1).map(bin).unwrap_or_default(),
        );
        for (tag, a) in &f.scores.per_tag {
            println!(
                "      {:<24} {:>6.1}% {:>6.1}%  ({} scenes)",
                tag,
                100.0 * a.macro_accuracy,
                100.0 * a.micro_accuracy,
                a.scenes
            );
        }
    }
}

fn print_ablation(variants: &[Variant]) {
    println!("\nablation, cross-validated macro accuracy:");
    print!("  {:<72}", "variant");
    for f in &variants[0].files {
        print!(" {:>14}", truncate(&f.file, 14));
    }
    println!();
    for v in variants {
        print!("  {:<72}", truncate(&v.name, 72));
        for f in &v.files {
            print!(" {:>13.1}%", 100.0 * f.scores.overall.macro_accuracy);
        }
        println!();
    }
}

fn truncate(s: &str, n: usize) -> String {
    s.chars().take(n).collect()
}
