//! `consor report`: the paper's evaluation as one Markdown file with figures, made from
//! a dataset folder and a models folder by the project's own code.
//!
//! The models folder holds `consor.ckpt` (required), and optionally
//! `published-order.ckpt` (the leak comparison), `abdo-cf.json` (else Abdo-CF is fitted
//! on the training split) and `llm/test.jsonl`, `llm/unseen-test.jsonl` (LLM logs to
//! replay). Everything the report states is also written to `results.json`.

use super::methods::{fit_abdo, generator_prior};
use super::{load, split_file};
use crate::{bad_input, Failure};
use consor_baselines::abdo_cf::{AbdoCf, AbdoCfMethod, FitConfig, Variant};
use consor_baselines::llm;
use consor_dataset::{Example, SplitName};
use consor_eval::published;
use consor_eval::{
    bayes_bound, evaluate, example_ceiling, BayesOracle, EvalError, Evaluation, GroupResult,
    Method, Oracle,
};
use consor_knowledge::Knowledge;
use consor_model::config::TrainConfig;
use consor_model::encoding::TokenOrder;
use consor_model::train::{train, TrainEvent};
use consor_model::{Model, ModelMethod};
use consor_report::{save, BoxPlot, LineChart, Scatter, SceneDrawing, Series};
use consor_scene::{scene_edit_distance, Partition, Scene, Schema};
use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use serde_json::{json, Value};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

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

fn spinner(msg: &str) -> ProgressBar {
    let bar = ProgressBar::new_spinner();
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg} ({elapsed})").expect("valid template"),
    );
    bar.set_message(msg.to_string());
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    bar
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

/// Methods that were not run, with the reason.
type NotRun = Vec<(String, String)>;

/// A method's predictions and scores on one test set.
struct Scored {
    name: String,
    predictions: Vec<Scene>,
    eval: Evaluation,
}

fn score(
    knowledge: &Knowledge,
    method: &dyn Method,
    examples: &[Example],
) -> Result<Scored, EvalError> {
    let predictions = method.predict(examples)?;
    let eval = evaluate(knowledge, &method.name(), examples, &predictions)?;
    Ok(Scored {
        name: method.name(),
        predictions,
        eval,
    })
}

fn results_table(md: &mut String, scored: &[Scored], not_run: &[(String, String)], seen: bool) {
    let _ = writeln!(
        md,
        "| method | class | utility | ooe | affordance | overall |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for s in scored {
        let _ = write!(md, "| {} |", s.name);
        for sc in Schema::TABLE_ORDER {
            let c = s
                .eval
                .by_schema
                .get(&sc)
                .map_or("–".into(), GroupResult::cell);
            let _ = write!(md, " {c} |");
        }
        let _ = writeln!(md, " {} |", pct(s.eval.overall.success_rate));
    }
    for (name, why) in not_run {
        let _ = writeln!(md, "| {name} | not run: {why} | | | | |");
    }
    if let Some(s) = scored.first() {
        let _ = write!(md, "| *uniform-prior consistency bound* |");
        for sc in Schema::TABLE_ORDER {
            let c = s
                .eval
                .by_schema
                .get(&sc)
                .map_or("–".into(), |g| pct(g.ceiling));
            let _ = write!(md, " {c} |");
        }
        let _ = writeln!(md, " {} |", pct(s.eval.overall.ceiling));
        let bound = |g: &GroupResult| match (g.bayes_bound, g.bayes_bound_error) {
            (Some(b), Some(e)) => format!("{} ± {:.1}", pct(b), 100.0 * e),
            _ => "–".into(),
        };
        let _ = write!(md, "| ***Bayes bound*** (± 2 SE) |");
        for sc in Schema::TABLE_ORDER {
            let c = s.eval.by_schema.get(&sc).map_or("–".into(), bound);
            let _ = write!(md, " {c} |");
        }
        let _ = writeln!(md, " {} |", bound(&s.eval.overall));
    }
    for (name, v) in published::table(seen) {
        let cells: Vec<String> = v.iter().map(|x| x.cell()).collect();
        let _ = writeln!(md, "| {name} | {} | |", cells.join(" | "));
    }
}

/// Figures written so far, to check the Markdown against.
struct Report {
    dir: PathBuf,
    md: String,
    results: serde_json::Map<String, Value>,
    timings: Vec<(String, f64)>,
}

impl Report {
    fn figure(
        &mut self,
        fig: &impl consor_report::Figure,
        name: &str,
        caption: &str,
    ) -> Result<(), Failure> {
        let stem = self.dir.join("figures").join(name);
        save(fig, &stem)?;
        let _ = writeln!(
            self.md,
            "![{caption}](figures/{name}.png)\n\n*{caption}* ([SVG](figures/{name}.svg))\n"
        );
        Ok(())
    }
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let knowledge = Knowledge::builtin();
    let started = Instant::now();
    let limit = if args.quick { Some(300) } else { None };
    let ckpt = args.models.join("consor.ckpt");
    if !ckpt.exists() {
        return Err(bad_input(anyhow::anyhow!(
            "{} has no consor.ckpt (train one with `consor train`, then copy its best.ckpt there)",
            args.models.display()
        )));
    }
    let device = consor_model::cpu_device();
    let model = Model::load(&ckpt, &device).map_err(bad_input)?;
    std::fs::create_dir_all(args.out.join("figures"))?;
    let mut rep = Report {
        dir: args.out.clone(),
        md: String::new(),
        results: serde_json::Map::new(),
        timings: Vec::new(),
    };
    let mut sets: Vec<(SplitName, PathBuf, Vec<Example>)> = Vec::new();
    for split in [SplitName::Test, SplitName::UnseenTest] {
        let file = split_file(&args.data_dir, split.name())?;
        let mut examples = load(&file)?;
        if let Some(n) = limit {
            examples.truncate(n);
        }
        sets.push((split, file, examples));
    }
    let train_file = split_file(&args.data_dir, "train")?;
    let train_set = load(&train_file)?;
    let val_file = split_file(&args.data_dir, "val")?;
    let mut val_set = load(&val_file)?;
    if args.quick {
        val_set.truncate(200);
    }

    // ---- Stage 1: every method on both test sets.
    let t = Instant::now();
    let bar = spinner("tables I and II: running every method");
    let abdo_path = args.models.join("abdo-cf.json");
    let abdo = if abdo_path.exists() {
        AbdoCf::load(knowledge, &abdo_path).map_err(bad_input)?
    } else {
        fit_abdo(&args.data_dir, 1)?
    };
    let consor_method = ModelMethod {
        model: &model,
        knowledge,
        order: model.config.token_order,
        name: "consor".into(),
    };
    let mut tables: Vec<(Vec<Scored>, NotRun)> = Vec::new();
    for (split, file, examples) in &sets {
        let seen = *split == SplitName::Test;
        let mut scored = vec![score(knowledge, &consor_method, examples)?];
        let mut not_run = Vec::new();
        if seen {
            for variant in [Variant::Published, Variant::Context] {
                let m = AbdoCfMethod {
                    model: &abdo,
                    variant,
                };
                scored.push(score(knowledge, &m, examples)?);
            }
        } else {
            for name in ["abdo-cf", "abdo-cf-context"] {
                not_run.push((
                    name.to_string(),
                    "no ratings for unseen objects (as in the paper)".to_string(),
                ));
            }
        }
        scored.push(score(knowledge, &Oracle::new(knowledge), examples)?);
        let log = args
            .models
            .join("llm")
            .join(format!("{}.jsonl", split.name()));
        if log.exists() {
            let (predictions, _) = llm::replay(knowledge, &log, examples).map_err(bad_input)?;
            let eval = evaluate(knowledge, "llm", examples, &predictions)?;
            scored.push(Scored {
                name: "llm".into(),
                predictions,
                eval,
            });
        } else {
            not_run.push(("llm".to_string(), format!("no log at {}", log.display())));
        }
        let (prior, _) = generator_prior(file)?;
        let bayes = BayesOracle::new(knowledge, &prior, *split);
        scored.push(score(knowledge, &bayes, examples)?);
        let bound = bayes_bound(&bayes, examples);
        for s in &mut scored {
            s.eval.attach_bayes_bound(&bound);
        }
        let mut by_method = serde_json::Map::new();
        for s in &scored {
            by_method.insert(s.name.clone(), serde_json::to_value(&s.eval)?);
        }
        rep.results
            .insert(split.name().to_string(), Value::Object(by_method));
        tables.push((scored, not_run));
    }
    bar.finish_and_clear();
    rep.timings
        .push(("tables I and II".into(), t.elapsed().as_secs_f64()));

    let commit = std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    let dirty = std::process::Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .output()
        .ok()
        .is_some_and(|o| o.status.success() && !o.stdout.is_empty());
    let commit = if dirty {
        format!("{commit} with uncommitted changes")
    } else {
        commit
    };
    let command_line = std::env::args().skip(1).collect::<Vec<_>>().join(" ");
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let provenance = &model.provenance;
    let md = &mut rep.md;
    let _ = writeln!(md, "# consor — results report\n");
    let _ = writeln!(
        md,
        "Made by `consor {command_line}` from the dataset in `{}` and the models in `{}`, at commit {commit}, on {cores} cores ({cpu}); run times at the end. \
         Model: `{}` ({provenance}). Every number below is also in `results.json`; \
         `consor eval --json` on the same files gives the same figures.\n",
        args.data_dir.display(),
        args.models.display(),
        ckpt.display(),
    );
    for ((split, file, examples), (scored, not_run)) in sets.iter().zip(&tables) {
        let seen = *split == SplitName::Test;
        let _ = writeln!(
            rep.md,
            "## {}\n\nM_SR / M_NSED (SD) on `{}` ({} examples). The uniform-prior consistency bound (SPEC §9's \"ceiling\") is the expected success rate of a method that knows the four schema rules and takes every schema that fits a scene as equally likely; it is not an upper bound (the generator makes the schemas unequally likely), the Bayes bound of `consor eval` is. The paper's ConSOR numbers come from an input order that encodes the answer (see below).\n",
            if seen { "Table I — seen objects, unseen arrangements" } else { "Table II — unseen objects" },
            file.display(),
            examples.len()
        );
        results_table(&mut rep.md, scored, not_run, seen);
        rep.md.push('\n');
    }

    // ---- Stage 2: where the context runs out.
    let t = Instant::now();
    let bar = spinner("success rate by objects on the table");
    let _ = writeln!(rep.md, "## Where the context runs out\n");
    let (scored, _) = &tables[0];
    let examples = &sets[0].2;
    let ceilings: Vec<f64> = examples
        .iter()
        .map(|e| example_ceiling(knowledge, &e.initial))
        .collect();
    let max_d = examples.iter().map(|e| e.edit_distance).max().unwrap_or(1);
    let mut breakdown = serde_json::Map::new();
    for sc in Schema::TABLE_ORDER {
        let idx: Vec<usize> = (0..examples.len())
            .filter(|&i| examples[i].schema == sc)
            .collect();
        if idx.is_empty() {
            continue;
        }
        let mut series = Vec::new();
        let mut rows = serde_json::Map::new();
        let by_d = |f: &dyn Fn(usize) -> f64| -> Vec<(f64, Option<f64>)> {
            (1..=max_d)
                .map(|d| {
                    let sel: Vec<usize> = idx
                        .iter()
                        .copied()
                        .filter(|&i| examples[i].edit_distance == d)
                        .collect();
                    let v = (!sel.is_empty())
                        .then(|| sel.iter().map(|&i| f(i)).sum::<f64>() / sel.len() as f64);
                    (d as f64, v)
                })
                .collect()
        };
        for s in scored {
            let pts = by_d(&|i| {
                f64::from(u8::from(
                    scene_edit_distance(&s.predictions[i], &examples[i].goal) == Some(0),
                ))
            });
            rows.insert(s.name.clone(), json!(pts));
            series.push(Series {
                name: s.name.clone(),
                points: pts,
                dashed: false,
            });
        }
        let pts = by_d(&|i| ceilings[i]);
        rows.insert("ceiling".into(), json!(pts));
        series.push(Series {
            name: "uniform-prior bound".into(),
            points: pts,
            dashed: true,
        });
        breakdown.insert(sc.name().into(), Value::Object(rows));
        let chart = LineChart {
            title: format!("{}: success rate by objects on the table", sc.name()),
            x_label: "objects on the table (SED of the initial scene to the goal)".into(),
            y_label: "success rate".into(),
            series,
            y_range: (0.0, 1.02),
            log_x: false,
        };
        rep.figure(
            &chart,
            &format!("by-table-{}", sc.name()),
            &format!(
                "Seen test set, {} schema ({} examples): success rate of each method and the uniform-prior consistency bound (dashed) against the number of objects still on the table.",
                sc.name(),
                idx.len()
            ),
        )?;
    }
    let _ = writeln!(rep.md, "Success rate on aliased (the number of containers does not reveal the schema) and unaliased object sets, seen test set:\n");
    let _ = writeln!(
        rep.md,
        "| method | schema | aliased | unaliased |\n|---|---|---|---|"
    );
    let mut aliasing = serde_json::Map::new();
    for s in scored
        .iter()
        .map(|s| (s.name.clone(), Some(&s.predictions)))
        .chain(std::iter::once(("ceiling".to_string(), None)))
    {
        for sc in Schema::TABLE_ORDER {
            let rate = |aliased: bool| -> Option<f64> {
                let sel: Vec<usize> = (0..examples.len())
                    .filter(|&i| examples[i].schema == sc && examples[i].aliased == aliased)
                    .collect();
                (!sel.is_empty()).then(|| {
                    sel.iter()
                        .map(|&i| match s.1 {
                            Some(p) => f64::from(u8::from(
                                scene_edit_distance(&p[i], &examples[i].goal) == Some(0),
                            )),
                            None => ceilings[i],
                        })
                        .sum::<f64>()
                        / sel.len() as f64
                })
            };
            let (a, u) = (rate(true), rate(false));
            aliasing.insert(
                format!("{}/{}", s.0, sc.name()),
                json!({"aliased": a, "unaliased": u}),
            );
            let f = |x: Option<f64>| x.map_or("–".into(), pct);
            let _ = writeln!(rep.md, "| {} | {} | {} | {} |", s.0, sc.name(), f(a), f(u));
        }
    }
    rep.md.push('\n');
    rep.results
        .insert("by_objects_on_table".into(), Value::Object(breakdown));
    rep.results
        .insert("by_aliasing".into(), Value::Object(aliasing));
    bar.finish_and_clear();
    rep.timings
        .push(("context breakdown".into(), t.elapsed().as_secs_f64()));

    // ---- Stage 3: the published-order leak.
    let t = Instant::now();
    let bar = spinner("the published-order leak");
    let _ = writeln!(rep.md, "## The published token order leaks the goal\n");
    let leaky_path = args.models.join("published-order.ckpt");
    let mut leak = serde_json::Map::new();
    if leaky_path.exists() {
        let mut leaky = Model::load(&leaky_path, &device).map_err(bad_input)?;
        // The published procedure: all objects at once.
        leaky.sequential = false;
        let _ = writeln!(rep.md, "The published data loader puts each table object right after the objects of its goal container. A model trained that way (`{}`, placing all objects at once as the paper does) against consor's order-free model (sequential placement), each fed both orders:\n", leaky_path.display());
        let _ = writeln!(
            rep.md,
            "| model | input order | seen test | unseen test |\n|---|---|---|---|"
        );
        for (name, m) in [
            ("published-order model", &leaky),
            ("consor (order-free)", &model),
        ] {
            for order in [TokenOrder::Published, TokenOrder::Shuffled] {
                let mut row = Vec::new();
                for (_, _, examples) in &sets {
                    let method = ModelMethod {
                        model: m,
                        knowledge,
                        order,
                        name: name.into(),
                    };
                    row.push(
                        score(knowledge, &method, examples)?
                            .eval
                            .overall
                            .success_rate,
                    );
                }
                leak.insert(format!("{name}/{order:?}"), json!(row));
                let _ = writeln!(
                    rep.md,
                    "| {name} | {order:?} | {} | {} |",
                    pct(row[0]),
                    pct(row[1])
                );
            }
        }
        rep.md.push('\n');
    } else {
        let _ = writeln!(rep.md, "Not shown: {} does not exist (train one with `consor train --token-order published`).\n", leaky_path.display());
    }
    rep.results.insert("leak".into(), Value::Object(leak));
    bar.finish_and_clear();
    rep.timings.push(("leak".into(), t.elapsed().as_secs_f64()));

    // ---- Stage 4: t-SNE of four scenes with one object set and four schemas.
    let t = Instant::now();
    let bar = spinner("t-SNE of learned embeddings");
    let _ = writeln!(
        rep.md,
        "## What the model sees: one object set, four schemas\n"
    );
    match four_schema_scenes(knowledge, &sets[0].2) {
        None => {
            let _ = writeln!(
                rep.md,
                "Not shown: no test object set has four distinct schema goals.\n"
            );
        }
        Some(scenes) => {
            let _ = writeln!(rep.md, "The objects of one seen test scene arranged by each schema; about half of each container's objects moved to the table. Left: the initial scene; middle: consor's prediction (green: where the goal has it, red: elsewhere); right: t-SNE (bhtsne, exact, perplexity 5, seed 1) of the model's token embeddings, coloured by goal container.\n");
            let mut tsne_results = serde_json::Map::new();
            for (schema, initial, goal) in scenes {
                let name = schema.name();
                rep.figure(
                    &SceneDrawing::of(knowledge, &initial, &format!("{name}: initial scene")),
                    &format!("tsne-{name}-initial"),
                    &format!("{name}: the initial scene"),
                )?;
                let arranged = model.arrange(knowledge, &initial).map_err(bad_input)?;
                let sed = scene_edit_distance(&arranged.scene, &goal).unwrap_or(usize::MAX);
                rep.figure(
                    &SceneDrawing::prediction(
                        knowledge,
                        &initial,
                        &arranged.scene,
                        &goal,
                        &format!("{name}: consor's prediction (SED {sed})"),
                    ),
                    &format!("tsne-{name}-prediction"),
                    &format!("{name}: consor's prediction, SED {sed} to the goal"),
                )?;
                let labelled = model.encode_labelled(knowledge, &initial, &goal);
                let encoded = &labelled.input;
                let emb = model.embed(&[encoded]).remove(0);
                let d = model.config.d_embedding;
                let points = tsne(&emb, d, 1);
                let goals = &labelled.goal;
                let k = goal.num_containers();
                let scatter = Scatter {
                    title: format!("{name}: t-SNE of the token embeddings"),
                    points: points
                        .iter()
                        .enumerate()
                        .map(|(i, &(x, y))| {
                            let label = encoded.words[i]
                                .map_or("(empty)".to_string(), |o| knowledge.name(o).to_string());
                            (
                                x,
                                y,
                                goals.get(i).copied().unwrap_or(1).saturating_sub(1),
                                label,
                            )
                        })
                        .collect(),
                    groups: (1..=k).map(|c| format!("goal container {c}")).collect(),
                };
                rep.figure(&scatter, &format!("tsne-{name}"), &format!("{name}: t-SNE of consor's embeddings of the {} tokens, coloured by goal container", points.len()))?;
                tsne_results.insert(name.into(), json!({"sed": sed, "points": points}));
            }
            rep.results
                .insert("tsne".into(), Value::Object(tsne_results));
        }
    }
    bar.finish_and_clear();
    rep.timings
        .push(("t-SNE".into(), t.elapsed().as_secs_f64()));

    // ---- Stage 5: the training-size curve.
    let t = Instant::now();
    let sizes = args.curve_sizes.clone().unwrap_or_else(|| {
        if args.quick {
            vec![10, 20]
        } else {
            vec![62, 124, 248, 496, 990, 1980]
        }
    });
    let epochs = args.curve_epochs.unwrap_or(if args.quick { 1 } else { 4 });
    let n_eval = args
        .curve_examples
        .unwrap_or(if args.quick { 200 } else { 2000 });
    let curve_test: Vec<Example> = spread(&sets[0].2, n_eval);
    let mut curve = Vec::new();
    // Per size: seconds of training (all sessions) and whether this run resumed it.
    let mut train_seconds: Vec<(f64, bool)> = Vec::new();
    let base: TrainConfig = TrainConfig {
        model: model.config.clone(),
        epochs,
        ..TrainConfig::preset(consor_model::config::Preset::Consor)
    };
    for &size in &sizes {
        let subset = first_goal_scenes(&train_set, size);
        let goal_scenes = subset
            .iter()
            .map(Example::goal_key)
            .collect::<BTreeSet<_>>()
            .len();
        let run_dir = args.runs.join(format!("curve-{size}"));
        let resume = run_dir.join("state.json").exists();
        let bar = ProgressBar::new(0);
        bar.set_style(
            ProgressStyle::with_template(&format!("curve {size:>4} goal scenes/schema, epoch {{prefix}} [{{bar:25}}] {{pos}}/{{len}} {{msg}} ({{elapsed}})"))
                .expect("valid template")
                .progress_chars("=> "),
        );
        let summary = train(
            knowledge,
            &subset,
            &val_set,
            &base,
            &run_dir,
            resume,
            &mut |e| match e {
                TrainEvent::Batch {
                    epoch,
                    done,
                    total,
                    loss,
                    ..
                } => {
                    bar.set_prefix(epoch.to_string());
                    bar.set_length(total as u64);
                    bar.set_position(done as u64);
                    bar.set_message(format!("loss {loss:.3}"));
                }
                TrainEvent::Validating { .. } => bar.set_message("validating"),
                TrainEvent::Epoch(_) => {}
            },
        )
        .map_err(|e| Failure::Other(e.into()))?;
        bar.finish_and_clear();
        train_seconds.push((summary.log.iter().map(|r| r.seconds).sum::<f64>(), resume));
        let m =
            Model::load(&summary.best_checkpoint, &device).map_err(|e| Failure::Other(e.into()))?;
        let cm = ModelMethod {
            model: &m,
            knowledge,
            order: m.config.token_order,
            name: "consor".into(),
        };
        let c = score(knowledge, &cm, &curve_test)?;
        let a = AbdoCf::fit(knowledge, &subset, &FitConfig::default()).map_err(bad_input)?;
        let am = AbdoCfMethod {
            model: &a,
            variant: Variant::Published,
        };
        let ab = score(knowledge, &am, &curve_test)?;
        let nonzero = |s: &Scored| -> Vec<f64> {
            s.predictions
                .iter()
                .zip(&curve_test)
                .filter_map(|(p, e)| {
                    scene_edit_distance(p, &e.goal)
                        .filter(|&d| d > 0)
                        .map(|d| d as f64)
                })
                .collect()
        };
        curve.push((
            size,
            goal_scenes,
            c.eval.overall.success_rate,
            ab.eval.overall.success_rate,
            nonzero(&c),
            nonzero(&ab),
        ));
    }
    let llm_line = tables[0]
        .0
        .iter()
        .find(|s| s.name == "llm")
        .map(|s| s.eval.overall.success_rate);
    let mut series = vec![
        Series {
            name: "consor".into(),
            points: curve.iter().map(|c| (c.0 as f64, Some(c.2))).collect(),
            dashed: false,
        },
        Series {
            name: "abdo-cf".into(),
            points: curve.iter().map(|c| (c.0 as f64, Some(c.3))).collect(),
            dashed: false,
        },
    ];
    if let Some(l) = llm_line {
        series.push(Series {
            name: "llm (few-shot)".into(),
            points: curve.iter().map(|c| (c.0 as f64, Some(l))).collect(),
            dashed: true,
        });
    }
    let _ = writeln!(
        rep.md,
        "## Success rate against the amount of training data\n"
    );
    let _ = writeln!(rep.md, "For each size, consor (the shipped model's settings, {epochs} epoch{} per size, best validation checkpoint) and Abdo-CF were trained on the first N training goal scenes of each schema (all their partial scenes) and scored on {} seen test examples spread over the file{}.\n", if epochs == 1 { "" } else { "s" }, curve_test.len(), if llm_line.is_some() { "; the LLM, which needs no training, is the dashed line" } else { "" });
    let chart = LineChart {
        title: "success rate against training goal scenes per schema".into(),
        x_label: "training goal scenes per schema".into(),
        y_label: "success rate (seen test)".into(),
        series,
        y_range: (0.0, 1.02),
        log_x: true,
    };
    rep.figure(&chart, "curve-success", &format!("Success rate on {} seen test examples against the number of training goal scenes per schema ({}), log scale.", curve_test.len(), sizes.iter().map(usize::to_string).collect::<Vec<_>>().join(", ")))?;
    let boxes = BoxPlot {
        title: "non-zero scene edit distance against training goal scenes".into(),
        x_label: "training goal scenes per schema".into(),
        y_label: "SED of failed predictions".into(),
        categories: curve.iter().map(|c| c.0.to_string()).collect(),
        series: vec![
            ("consor".into(), curve.iter().map(|c| c.4.clone()).collect()),
            (
                "abdo-cf".into(),
                curve.iter().map(|c| c.5.clone()).collect(),
            ),
        ],
    };
    rep.figure(
        &boxes,
        "curve-sed",
        "Non-zero scene edit distances of the same predictions (box: quartiles, whiskers: fences).",
    )?;
    let _ = writeln!(
        rep.md,
        "| goal scenes per schema | consor | abdo-cf | consor training time |\n|---|---|---|---|"
    );
    for (c, (secs, resumed)) in curve.iter().zip(&train_seconds) {
        let _ = writeln!(
            rep.md,
            "| {} | {} | {} | {:.0} s{} |",
            c.0,
            pct(c.2),
            pct(c.3),
            secs,
            if *resumed {
                " (earlier run, resumed)"
            } else {
                ""
            }
        );
    }
    rep.md.push('\n');
    rep.results.insert(
        "training_size_curve".into(),
        json!(curve.iter().map(|c| json!({"goal_scenes_per_schema": c.0, "goal_scenes": c.1, "consor": c.2, "abdo_cf": c.3})).collect::<Vec<_>>()),
    );
    rep.timings
        .push(("training-size curve".into(), t.elapsed().as_secs_f64()));

    let _ = writeln!(rep.md, "## Run times\n\n| stage | seconds |\n|---|---|");
    for (stage, s) in &rep.timings {
        let _ = writeln!(rep.md, "| {stage} | {s:.1} |");
    }
    let _ = writeln!(rep.md, "| total | {:.1} |", started.elapsed().as_secs_f64());
    consor_dataset::write_atomic(&args.out.join("REPORT.md"), rep.md.as_bytes())?;
    let results = serde_json::to_string_pretty(&Value::Object(rep.results))? + "\n";
    consor_dataset::write_atomic(&args.out.join("results.json"), results.as_bytes())?;
    eprintln!(
        "wrote {} ({:.0} s)",
        args.out.join("REPORT.md").display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// About `n` examples spread evenly over `examples` (all schemas represented).
fn spread(examples: &[Example], n: usize) -> Vec<Example> {
    if examples.len() <= n {
        return examples.to_vec();
    }
    let step = examples.len() as f64 / n as f64;
    (0..n)
        .map(|i| examples[(i as f64 * step) as usize].clone())
        .collect()
}

/// Every example of the first `n` goal scenes of each schema, in file order.
fn first_goal_scenes(train: &[Example], n: usize) -> Vec<Example> {
    let mut kept: BTreeMap<Schema, BTreeSet<&str>> = BTreeMap::new();
    let mut out = Vec::new();
    for e in train {
        let set = kept.entry(e.schema).or_default();
        if set.contains(e.goal_key()) || set.len() < n {
            set.insert(e.goal_key());
            out.push(e.clone());
        }
    }
    out
}

/// Four scenes of one test object set, one per schema: the schema's goal with about
/// half of each container's objects on the table. `None` when no object set has four
/// distinct goals.
fn four_schema_scenes(
    knowledge: &Knowledge,
    examples: &[Example],
) -> Option<Vec<(Schema, Scene, Scene)>> {
    // One-of-everything needs several instances per category: start from its scenes.
    let ooe_first = examples
        .iter()
        .filter(|e| e.schema == Schema::Ooe)
        .chain(examples.iter().filter(|e| e.schema != Schema::Ooe));
    for e in ooe_first {
        let objects = consor_scene::schema::uniform(e.goal.objects());
        let goals: Vec<(Schema, Partition)> = Schema::TABLE_ORDER
            .iter()
            .filter_map(|&s| s.goal(knowledge, &objects).ok().flatten().map(|p| (s, p)))
            .collect();
        let distinct: BTreeSet<&Partition> = goals.iter().map(|g| &g.1).collect();
        if goals.len() < 4 || distinct.len() < 4 || objects.len() > 24 {
            continue;
        }
        let mut out = Vec::new();
        for (s, p) in goals {
            let k = p.len();
            let goal = p.to_scene(&objects, &(1..=k).collect::<Vec<_>>()).ok()?;
            let mut containers = Vec::new();
            let mut table = Vec::new();
            for g in p.groups() {
                let keep = g.len().div_ceil(2);
                containers.push(g[..keep].to_vec());
                table.extend_from_slice(&g[keep..]);
            }
            let initial = Scene::with_objects(objects.clone(), containers, table).ok()?;
            out.push((s, initial, goal));
        }
        return Some(out);
    }
    None
}

/// 2-D t-SNE (exact) of `n × d` row-major points, from a seeded initial layout.
fn tsne(points: &[f32], d: usize, seed: u64) -> Vec<(f64, f64)> {
    let n = points.len() / d.max(1);
    if n < 3 {
        return (0..n).map(|i| (i as f64, 0.0)).collect();
    }
    let rows: Vec<&[f32]> = points.chunks(d).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let init: Vec<f32> = (0..2 * n)
        .map(|_| rand::Rng::gen_range(&mut rng, -1e-2f32..1e-2))
        .collect();
    let perplexity = ((n as f32 - 1.0) / 3.0).clamp(1.0, 5.0);
    let mut t = bhtsne::tSNE::<f32, &[f32], 2>::new(&rows);
    t.perplexity(perplexity)
        .epochs(1000)
        .initial_embedding(init)
        .exact(|a, b| {
            a.iter()
                .zip(b.iter())
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<f32>()
        });
    t.embedding()
        .chunks(2)
        .map(|p| (f64::from(p[0]), f64::from(p[1])))
        .collect()
}
