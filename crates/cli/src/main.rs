//! `consor`: put new objects away the way a household already organizes its things.
//!
//! Exit codes: 0 success, 2 bad usage or bad input (message on stderr), 1 other failures.

mod commands;
mod progress;

use clap::{Parser, Subcommand};
use consor_knowledge::terminal_safe;
use std::process::ExitCode;

// The network's tensors are fresh allocations of up to megabytes each; glibc's malloc
// maps and unmaps those from the kernel every time (page faults were a sixth of a
// 400-object placement), mimalloc keeps reusing them.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Context-aware semantic object rearrangement (ConSOR, IROS 2023).
#[derive(Parser)]
#[command(name = "consor", version, about, long_about = None)]
#[cfg_attr(not(feature = "networks"), command(after_help = without_networks()))]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The goal arrangement of an object multiset under each of the four schemas.
    Schemas(commands::schemas::Args),
    /// Scene edit distance between two scenes (`inf` when no moves can turn one into the other).
    Sed(commands::sed::Args),
    #[cfg(feature = "networks")]
    /// Generate the ConSOR dataset (seen train/val/test and unseen test) into a folder.
    Dataset(commands::dataset::Args),
    #[cfg(feature = "networks")]
    /// Train a ConSOR model on a generated dataset.
    Train(Box<commands::train::Args>),
    #[cfg(feature = "networks")]
    /// Train the open-vocabulary model (`arrange --model consor-open`) on
    /// broad-vocabulary synthetic scenes.
    TrainOpen(commands::train_open::Args),
    #[cfg(feature = "networks")]
    /// Fit the evidence placement's weights on household scenario files, each feature
    /// measured by cross-validation on every file.
    FitEvidence(commands::fit_evidence::Args),
    #[cfg(feature = "networks")]
    /// What a home's memory is worth on simulated days of household scenario files
    /// (emptied receptacles, corrections, moved things), and the memory weights' fit.
    EvalMemory(commands::eval_memory::Args),
    #[cfg(feature = "networks")]
    /// Fit a baseline (Abdo-CF) on a generated dataset's training split.
    TrainBaseline(commands::train_baseline::Args),
    #[cfg(feature = "networks")]
    /// Evaluate a method on a dataset file: M_SR, M_NSED, the uniform-prior consistency
    /// bound and the Bayes bound.
    Eval(Box<commands::eval::Args>),
    #[cfg(feature = "networks")]
    /// Every method on the seen and unseen test sets: the paper's Tables I and II.
    Compare(Box<commands::compare::Args>),
    /// Put away every object on the table of a partially arranged scene.
    Arrange(commands::arrange::Args),
    /// What a home remembers (`show`), a person's correction (`correct`), forgetting
    /// (`forget`); `consor arrange --home` places with the memory and adds to it.
    Home(commands::home::Args),
    /// Serve the JSON API and the web page (arrange, knowledge, schemas, health, metrics).
    Serve(commands::serve::Args),
    /// What consor knows or infers about any object name.
    Knowledge(commands::knowledge::Args),
    #[cfg(feature = "networks")]
    /// The paper's evaluation as REPORT.md with figures: tables, context breakdown,
    /// the order leak, t-SNE, the training-size curve.
    Report(Box<commands::report::Args>),
    /// Draw a scene (or a prediction against its goal) as SVG or PNG.
    Draw(commands::draw::Args),
    #[cfg(feature = "networks")]
    /// Measure training, placement and evaluation speed on this machine.
    Bench(commands::bench::Args),
    /// A command of the whole tool in a build without it.
    #[cfg(not(feature = "networks"))]
    #[command(external_subcommand)]
    Missing(Vec<String>),
}

/// The commands that need the networks' build (the `networks` feature, the default).
#[cfg(not(feature = "networks"))]
const NETWORK_COMMANDS: [&str; 9] = [
    "dataset",
    "train",
    "train-open",
    "fit-evidence",
    "train-baseline",
    "eval",
    "compare",
    "report",
    "bench",
];

/// What `--help` adds in a build without the networks.
#[cfg(not(feature = "networks"))]
fn without_networks() -> String {
    format!(
        "This build has no networks (built with --no-default-features): it places with \
         consor-evidence, and has no {}. The whole tool: cargo build --release -p consor-cli",
        NETWORK_COMMANDS.join(", ")
    )
}

/// Says why a command is missing: not in this build, or not a command at all.
#[cfg(not(feature = "networks"))]
fn missing(args: &[String]) -> Result<(), Failure> {
    let name = args.first().map_or("", String::as_str);
    if NETWORK_COMMANDS.contains(&name) {
        return Err(bad_input(anyhow::anyhow!(
            "`consor {name}` is not in this build: it was built without the networks \
             (`--no-default-features`); build the whole tool with \
             `cargo build --release -p consor-cli`"
        )));
    }
    Err(bad_input(anyhow::anyhow!(
        "unrecognized subcommand '{name}'; `consor --help` lists the commands"
    )))
}

/// An error and whether it was the input's fault (exit 2) or not (exit 1).
pub enum Failure {
    /// Bad input: malformed JSON, unknown objects, impossible scenes.
    Input(anyhow::Error),
    /// Anything else.
    Other(anyhow::Error),
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure::Other(e.into())
    }
}

/// Marks an error as the input's fault.
pub fn bad_input(e: impl Into<anyhow::Error>) -> Failure {
    Failure::Input(e.into())
}

/// An experiment's error, exit 2 when the input is at fault.
#[cfg(feature = "networks")]
pub fn experiment_failure(e: consor_experiments::ExperimentError) -> Failure {
    if e.is_input() {
        Failure::Input(e.into())
    } else {
        Failure::Other(e.into())
    }
}

/// The error and its causes, each cause left out when the message before already says
/// it (most library errors print their cause in their own message).
fn describe(e: &anyhow::Error) -> String {
    let mut out = e.to_string();
    for cause in e.chain().skip(1) {
        let cause = cause.to_string();
        if !out.contains(&cause) {
            out.push_str(": ");
            out.push_str(&cause);
        }
    }
    out
}

fn main() -> ExitCode {
    // Die quietly on a closed pipe (`consor … | head`) like other Unix tools, instead of
    // panicking in println!.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // --help and --version print as clap prints them; a usage error quotes the
        // argument given, so it goes through the terminal guard like every message.
        Err(e) if !e.use_stderr() => e.exit(),
        Err(e) => {
            eprint!("{}", terminal_safe(&e.render().to_string()));
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Schemas(a) => commands::schemas::run(a),
        Command::Sed(a) => commands::sed::run(a),
        Command::Serve(a) => commands::serve::run(a),
        Command::Home(a) => commands::home::run(a),
        #[cfg(feature = "networks")]
        Command::Dataset(a) => commands::dataset::run(a),
        #[cfg(feature = "networks")]
        Command::Train(a) => commands::train::run(*a),
        #[cfg(feature = "networks")]
        Command::TrainOpen(a) => commands::train_open::run(a),
        #[cfg(feature = "networks")]
        Command::FitEvidence(a) => commands::fit_evidence::run(a),
        #[cfg(feature = "networks")]
        Command::EvalMemory(a) => commands::eval_memory::run(a),
        #[cfg(feature = "networks")]
        Command::TrainBaseline(a) => commands::train_baseline::run(a),
        #[cfg(feature = "networks")]
        Command::Eval(a) => commands::eval::run(*a),
        #[cfg(feature = "networks")]
        Command::Compare(a) => commands::compare::run(*a),
        Command::Arrange(a) => commands::arrange::run(a),
        Command::Knowledge(a) => commands::knowledge::run(a),
        #[cfg(feature = "networks")]
        Command::Report(a) => commands::report::run(*a),
        Command::Draw(a) => commands::draw::run(a),
        #[cfg(feature = "networks")]
        Command::Bench(a) => commands::bench::run(a),
        #[cfg(not(feature = "networks"))]
        Command::Missing(args) => missing(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(e)) => {
            eprintln!("error: {}", terminal_safe(&describe(&e)));
            ExitCode::from(2)
        }
        Err(Failure::Other(e)) => {
            eprintln!("error: {}", terminal_safe(&describe(&e)));
            ExitCode::from(1)
        }
    }
}
