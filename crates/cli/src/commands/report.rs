//! `consor report`: the paper's evaluation as one Markdown file with figures
//! (`consor_experiments::report`), made from a dataset folder and a models folder.

use crate::progress::Progress;
use crate::{experiment_failure, Failure};
use consor_experiments::report::{self, ReportOptions};
use std::path::PathBuf;

/// Arguments of `consor report`.
#[derive(clap::Args)]
pub struct Args {
    /// Dataset folder (`consor dataset --out DIR`).
    #[arg(long)]
    data_dir: PathBuf,
    /// Models folder: consor.ckpt, and optionally published-order.ckpt, abdo-cf.json,
    /// llm/test.jsonl, llm/unseen-test.jsonl.
    #[arg(long)]
    models: PathBuf,
    /// Report folder (REPORT.md, figures/, results.json).
    #[arg(long)]
    out: PathBuf,
    /// A small version in minutes: at most 300 test examples per set, a short
    /// training-size curve.
    #[arg(long)]
    quick: bool,
    /// Training goal scenes per schema for the training-size curve (comma-separated;
    /// default 62,124,248,496,990,1980, with --quick 10,20).
    #[arg(long, value_delimiter = ',')]
    curve_sizes: Option<Vec<usize>>,
    /// Epochs of each ConSOR model of the curve (default 4, with --quick 1).
    #[arg(long)]
    curve_epochs: Option<usize>,
    /// Where the curve's training runs go (resumable; not part of the report).
    #[arg(long, default_value = "out/report-runs")]
    runs: PathBuf,
    /// Test examples the curve's models are scored on (default 2000, with --quick 200).
    #[arg(long)]
    curve_examples: Option<usize>,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let options = ReportOptions {
        data_dir: args.data_dir,
        models: args.models,
        out: args.out,
        quick: args.quick,
        curve_sizes: args.curve_sizes,
        curve_epochs: args.curve_epochs,
        runs: args.runs,
        curve_examples: args.curve_examples,
        command_line: std::env::args().skip(1).collect::<Vec<_>>().join(" "),
    };
    let outcome = report::run(&options, &Progress::new("llm")).map_err(experiment_failure)?;
    eprintln!(
        "wrote {} ({:.0} s)",
        outcome.markdown.display(),
        outcome.seconds
    );
    Ok(())
}
