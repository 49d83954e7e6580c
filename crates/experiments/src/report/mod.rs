//! The paper's evaluation as one Markdown file with figures, made from a dataset folder
//! and a models folder by the project's own code.
//!
//! The models folder holds `consor.ckpt` (required), and optionally
//! `published-order.ckpt` (the leak comparison), `abdo-cf.json` (else Abdo-CF is fitted
//! on the training split) and `llm/test.jsonl`, `llm/unseen-test.jsonl` (LLM logs to
//! replay). Everything the report states is also written to `results.json`.
//!
//! [`run`] loads the inputs, runs the [`stages`] in order (each returns its results as
//! data) and hands them to the renderer, which writes `REPORT.md`, `figures/` and
//! `results.json` (atomically).

mod render;
pub use render::table_markdown;
pub mod stages;

use crate::methods::fit_abdo;
use crate::{load, split_file, ExperimentError, Observer};
use consor_baselines::abdo_cf::AbdoCf;
use consor_dataset::{Example, SplitName};
use consor_knowledge::Knowledge;
use consor_model::{Device, Model};
use std::path::PathBuf;
use std::time::Instant;

/// What `consor report` was asked for.
#[derive(Debug, Clone)]
pub struct ReportOptions {
    /// Dataset folder (`consor dataset --out DIR`).
    pub data_dir: PathBuf,
    /// Models folder: `consor.ckpt`, and optionally `published-order.ckpt`,
    /// `abdo-cf.json`, `llm/test.jsonl`, `llm/unseen-test.jsonl`.
    pub models: PathBuf,
    /// Report folder (`REPORT.md`, `figures/`, `results.json`).
    pub out: PathBuf,
    /// A small version in minutes: at most 300 test examples per set, 200 validation
    /// examples, a short training-size curve.
    pub quick: bool,
    /// Training goal scenes per schema of the curve (default 62, 124, 248, 496, 990,
    /// 1980; quick: 10, 20).
    pub curve_sizes: Option<Vec<usize>>,
    /// Epochs of each curve model (default 4; quick: 1).
    pub curve_epochs: Option<usize>,
    /// Where the curve's training runs go (resumable; not part of the report).
    pub runs: PathBuf,
    /// Test examples the curve's models are scored on (default 2000; quick: 200).
    pub curve_examples: Option<usize>,
    /// The command line that made the report, as the report states it.
    pub command_line: String,
}

/// The training-size curve's settings, defaults filled in.
#[derive(Debug, Clone)]
pub struct CurveSettings {
    /// Training goal scenes per schema.
    pub sizes: Vec<usize>,
    /// Epochs of each consor model.
    pub epochs: usize,
    /// Seen test examples scored.
    pub examples: usize,
}

impl CurveSettings {
    fn of(options: &ReportOptions) -> CurveSettings {
        let quick = options.quick;
        CurveSettings {
            sizes: options.curve_sizes.clone().unwrap_or_else(|| {
                if quick {
                    vec![10, 20]
                } else {
                    vec![62, 124, 248, 496, 990, 1980]
                }
            }),
            epochs: options.curve_epochs.unwrap_or(if quick { 1 } else { 4 }),
            examples: options
                .curve_examples
                .unwrap_or(if quick { 200 } else { 2000 }),
        }
    }
}

/// Everything the stages read: the data, the models, the settings.
pub struct ReportInputs {
    /// The benchmark's object knowledge.
    pub knowledge: &'static Knowledge,
    /// The device models run on.
    pub device: Device,
    /// The models folder.
    pub models: PathBuf,
    /// Its `consor.ckpt`.
    pub checkpoint: PathBuf,
    /// The ConSOR model.
    pub model: Model,
    /// Abdo-CF, loaded or fitted on the training split.
    pub abdo: AbdoCf,
    /// The seen and unseen test sets: split, file, examples.
    pub test_sets: Vec<(SplitName, PathBuf, Vec<Example>)>,
    /// The training split (the curve's models learn from parts of it).
    pub train_set: Vec<Example>,
    /// The validation split (the curve's models pick their best epoch on it).
    pub val_set: Vec<Example>,
    /// The curve's settings.
    pub curve: CurveSettings,
    /// Where the curve's runs go.
    pub runs: PathBuf,
}

impl ReportInputs {
    /// Loads the data and models `options` name.
    pub fn load(options: &ReportOptions) -> Result<ReportInputs, ExperimentError> {
        let knowledge = Knowledge::builtin();
        let checkpoint = options.models.join("consor.ckpt");
        if !checkpoint.exists() {
            return Err(ExperimentError::MissingCheckpoint {
                dir: options.models.clone(),
            });
        }
        let device = consor_model::cpu_device();
        let model =
            Model::load(&checkpoint, &device).map_err(|source| ExperimentError::LoadModel {
                path: checkpoint.clone(),
                source,
            })?;
        let limit = options.quick.then_some(300);
        let mut test_sets = Vec::new();
        for split in [SplitName::Test, SplitName::UnseenTest] {
            let file = split_file(&options.data_dir, split.name())?;
            let mut examples = load(&file)?;
            if let Some(n) = limit {
                examples.truncate(n);
            }
            test_sets.push((split, file, examples));
        }
        let train_set = load(&split_file(&options.data_dir, "train")?)?;
        let mut val_set = load(&split_file(&options.data_dir, "val")?)?;
        if options.quick {
            val_set.truncate(200);
        }
        let abdo_path = options.models.join("abdo-cf.json");
        let abdo = if abdo_path.exists() {
            AbdoCf::load(knowledge, &abdo_path)?
        } else {
            fit_abdo(&options.data_dir, 1)?
        };
        Ok(ReportInputs {
            knowledge,
            device,
            models: options.models.clone(),
            checkpoint,
            model,
            abdo,
            test_sets,
            train_set,
            val_set,
            curve: CurveSettings::of(options),
            runs: options.runs.clone(),
        })
    }
}

/// Where and how the report was made.
pub struct Provenance {
    /// The command line.
    pub command_line: String,
    /// The git commit (`unknown` outside a checkout), marked when the tree has
    /// uncommitted changes.
    pub commit: String,
    /// Cores available.
    pub cores: usize,
    /// The CPU's model name.
    pub cpu: String,
}

impl Provenance {
    /// This process's commit and machine.
    fn here(command_line: &str) -> Provenance {
        let git = |args: &[&str]| {
            std::process::Command::new("git")
                .args(args)
                .output()
                .ok()
                .filter(|o| o.status.success())
        };
        let commit = git(&["rev-parse", "--short", "HEAD"])
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
            .unwrap_or_else(|| "unknown".into());
        let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
            .is_some_and(|o| !o.stdout.is_empty());
        let commit = if dirty {
            format!("{commit} with uncommitted changes")
        } else {
            commit
        };
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split(':').nth(1))
                    .map(|s| s.trim().to_string())
            })
            .unwrap_or_else(|| "unknown CPU".into());
        Provenance {
            command_line: command_line.to_string(),
            commit,
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            cpu,
        }
    }
}

/// Every stage's results.
pub struct ReportResults {
    /// Where and how.
    pub provenance: Provenance,
    /// Stage 1: Tables I and II.
    pub tables: Vec<stages::TestTable>,
    /// Stage 2: where the context runs out.
    pub context: stages::ContextBreakdown,
    /// Stage 3: the order leak (`None`: no published-order checkpoint).
    pub leak: Option<stages::Leak>,
    /// Stage 4: one object set under four schemas (`None`: no such test object set).
    pub tsne: Option<Vec<stages::SchemaView>>,
    /// Stage 5: the training-size curve.
    pub curve: stages::Curve,
    /// Seconds per stage.
    pub timings: Vec<(String, f64)>,
}

/// What the report wrote.
pub struct ReportOutcome {
    /// `REPORT.md`.
    pub markdown: PathBuf,
    /// `results.json`.
    pub results: PathBuf,
    /// Seconds in all.
    pub seconds: f64,
}

/// Makes the report: loads the inputs, runs every stage, writes the files.
pub fn run(
    options: &ReportOptions,
    observer: &dyn Observer,
) -> Result<ReportOutcome, ExperimentError> {
    let started = Instant::now();
    let inputs = ReportInputs::load(options)?;
    let mut timings = Vec::new();
    let mut timed = |name: &str, seconds: f64| timings.push((name.to_string(), seconds));

    let t = Instant::now();
    observer.stage("tables I and II: running every method");
    let tables = stages::tables(&inputs)?;
    observer.stage_done();
    timed("tables I and II", t.elapsed().as_secs_f64());

    let t = Instant::now();
    observer.stage("success rate by objects on the table");
    let context = stages::context_breakdown(inputs.knowledge, &tables[0]);
    observer.stage_done();
    timed("context breakdown", t.elapsed().as_secs_f64());

    let t = Instant::now();
    observer.stage("the published-order leak");
    let leak = stages::leak(&inputs, &tables)?;
    observer.stage_done();
    timed("leak", t.elapsed().as_secs_f64());

    let t = Instant::now();
    observer.stage("t-SNE of learned embeddings");
    let tsne = stages::tsne_views(&inputs, &tables)?;
    observer.stage_done();
    timed("t-SNE", t.elapsed().as_secs_f64());

    let t = Instant::now();
    let curve = stages::curve(&inputs, &tables, observer)?;
    timed("training-size curve", t.elapsed().as_secs_f64());

    let results = ReportResults {
        provenance: Provenance::here(&options.command_line),
        tables,
        context,
        leak,
        tsne,
        curve,
        timings,
    };
    render::write(options, &inputs, &results, started)
}
