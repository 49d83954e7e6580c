//! The report's renderer: the stages' results as `REPORT.md`, its figures (SVG and PNG)
//! and `results.json`.

use super::stages::{ContextBreakdown, Curve, Leak, SchemaView, TestTable};
use super::{ReportInputs, ReportOptions, ReportOutcome, ReportResults};
use crate::ExperimentError;
use consor_eval::{published, Evaluation, GroupResult};
use consor_knowledge::Knowledge;
use consor_report::{save, BoxPlot, Figure, LineChart, Scatter, SceneDrawing, Series};
use consor_scene::Schema;
use serde_json::{json, Map, Value};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

/// The Markdown written so far and the folder its figures go to.
struct Document {
    dir: PathBuf,
    md: String,
}

impl Document {
    /// Saves a figure as `figures/NAME.svg` and `.png` and shows it with its caption.
    fn figure(
        &mut self,
        fig: &impl Figure,
        name: &str,
        caption: &str,
    ) -> Result<(), ExperimentError> {
        save(fig, &self.dir.join("figures").join(name))?;
        let _ = writeln!(
            self.md,
            "![{caption}](figures/{name}.png)\n\n*{caption}* ([SVG](figures/{name}.svg))\n"
        );
        Ok(())
    }

    fn line(&mut self, text: &str) {
        let _ = writeln!(self.md, "{text}");
    }
}

/// Writes `REPORT.md`, `figures/` and `results.json` under `options.out`.
pub(super) fn write(
    options: &ReportOptions,
    inputs: &ReportInputs,
    results: &ReportResults,
    started: Instant,
) -> Result<ReportOutcome, ExperimentError> {
    let knowledge = inputs.knowledge;
    let rendering = Instant::now();
    std::fs::create_dir_all(options.out.join("figures"))?;
    let mut doc = Document {
        dir: options.out.clone(),
        md: String::new(),
    };
    let mut json = Map::new();
    header(&mut doc, options, inputs, results);
    for table in &results.tables {
        tables_section(&mut doc, table);
        json.insert(table.split.name().to_string(), table_json(table)?);
    }
    let (by_table, by_aliasing) = context_section(&mut doc, &results.context)?;
    json.insert("by_objects_on_table".into(), by_table);
    json.insert("by_aliasing".into(), by_aliasing);
    json.insert(
        "leak".into(),
        leak_section(&mut doc, &inputs.models, results.leak.as_ref()),
    );
    if let Some(tsne) = tsne_section(&mut doc, knowledge, results.tsne.as_deref())? {
        json.insert("tsne".into(), tsne);
    }
    let llm = results.tables[0]
        .scored
        .iter()
        .find(|s| s.name == "llm")
        .map(|s| s.eval.overall.success_rate);
    json.insert(
        "training_size_curve".into(),
        curve_section(&mut doc, &results.curve, &inputs.curve.sizes, llm)?,
    );
    doc.line("## Run times\n\n| stage | seconds |\n|---|---|");
    for (stage, s) in &results.timings {
        doc.line(&format!("| {stage} | {s:.1} |"));
    }
    let drawn = rendering.elapsed().as_secs_f64();
    doc.line(&format!("| figures and Markdown | {drawn:.1} |"));
    let seconds = started.elapsed().as_secs_f64();
    doc.line(&format!("| total | {seconds:.1} |"));
    let markdown = options.out.join("REPORT.md");
    consor_dataset::write_atomic(&markdown, doc.md.as_bytes())?;
    let results_file = options.out.join("results.json");
    let text = serde_json::to_string_pretty(&Value::Object(json))? + "\n";
    consor_dataset::write_atomic(&results_file, text.as_bytes())?;
    Ok(ReportOutcome {
        markdown,
        results: results_file,
        seconds,
    })
}

fn header(doc: &mut Document, options: &ReportOptions, inputs: &ReportInputs, r: &ReportResults) {
    let p = &r.provenance;
    doc.line("# consor — results report\n");
    doc.line(&format!(
        "Made by `consor {}` from the dataset in `{}` and the models in `{}`, at commit {}, on {} cores ({}); run times at the end. \
         Model: `{}` ({}). Every number below is also in `results.json`; \
         `consor eval --json` on the same files gives the same figures.\n",
        p.command_line,
        options.data_dir.display(),
        options.models.display(),
        p.commit,
        p.cores,
        p.cpu,
        inputs.checkpoint.display(),
        inputs.model.provenance,
    ));
}

fn tables_section(doc: &mut Document, t: &TestTable) {
    let scored: Vec<(&str, &Evaluation)> = t
        .scored
        .iter()
        .map(|s| (s.name.as_str(), &s.eval))
        .collect();
    doc.md.push_str(&table_markdown(
        t.seen(),
        &t.file,
        t.examples.len(),
        &scored,
        &t.not_run,
    ));
}

/// One test set's table as `REPORT.md` has it: the methods that ran (name, evaluation
/// with the Bayes bound attached), those that did not (name, why), both bounds and the
/// paper's rows.
pub fn table_markdown(
    seen: bool,
    file: &Path,
    examples: usize,
    scored: &[(&str, &Evaluation)],
    not_run: &[(String, String)],
) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "## {}\n\nM_SR / M_NSED (SD) on `{}` ({} examples). The uniform-prior consistency bound (docs/spec.md §9's \"ceiling\") is the expected success rate of a method that knows the four schema rules and takes every schema that fits a scene as equally likely; it is not an upper bound (the generator makes the schemas unequally likely), the Bayes bound of `consor eval` is. The paper's ConSOR numbers come from an input order that encodes the answer (see below).\n",
        if seen { "Table I — seen objects, unseen arrangements" } else { "Table II — unseen objects" },
        file.display(),
        examples
    );
    let _ = writeln!(
        md,
        "| method | class | utility | ooe | affordance | overall |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for (name, eval) in scored {
        let _ = write!(md, "| {name} |");
        for sc in Schema::TABLE_ORDER {
            let c = eval
                .by_schema
                .get(&sc)
                .map_or("–".into(), GroupResult::cell);
            let _ = write!(md, " {c} |");
        }
        let _ = writeln!(md, " {} |", pct(eval.overall.success_rate));
    }
    for (name, why) in not_run {
        let _ = writeln!(md, "| {name} | not run: {why} | | | | |");
    }
    if let Some((_, eval)) = scored.first() {
        let _ = write!(md, "| *uniform-prior consistency bound* |");
        for sc in Schema::TABLE_ORDER {
            let c = eval
                .by_schema
                .get(&sc)
                .map_or("–".into(), |g| pct(g.ceiling));
            let _ = write!(md, " {c} |");
        }
        let _ = writeln!(md, " {} |", pct(eval.overall.ceiling));
        let bound = |g: &GroupResult| match (g.bayes_bound, g.bayes_bound_error) {
            (Some(b), Some(e)) => format!("{} ± {:.1}", pct(b), 100.0 * e),
            _ => "–".into(),
        };
        let _ = write!(md, "| ***Bayes bound*** (± 2 SE) |");
        for sc in Schema::TABLE_ORDER {
            let c = eval.by_schema.get(&sc).map_or("–".into(), bound);
            let _ = write!(md, " {c} |");
        }
        let _ = writeln!(md, " {} |", bound(&eval.overall));
    }
    for (name, v) in published::table(seen) {
        let cells: Vec<String> = v.iter().map(|x| x.cell()).collect();
        let _ = writeln!(md, "| {name} | {} | |", cells.join(" | "));
    }
    md.push('\n');
    md
}

fn table_json(t: &TestTable) -> Result<Value, ExperimentError> {
    let mut by_method = Map::new();
    for s in &t.scored {
        by_method.insert(s.name.clone(), serde_json::to_value(&s.eval)?);
    }
    Ok(Value::Object(by_method))
}

/// The context section; returns the by-table and by-aliasing results.
fn context_section(
    doc: &mut Document,
    c: &ContextBreakdown,
) -> Result<(Value, Value), ExperimentError> {
    doc.line("## Where the context runs out\n");
    let mut breakdown = Map::new();
    for b in &c.by_table {
        let mut rows = Map::new();
        let mut series = Vec::new();
        for (name, points) in &b.methods {
            rows.insert(name.clone(), json!(points));
            series.push(Series {
                name: name.clone(),
                points: points.clone(),
                dashed: false,
            });
        }
        rows.insert("ceiling".into(), json!(b.ceiling));
        series.push(Series {
            name: "uniform-prior bound".into(),
            points: b.ceiling.clone(),
            dashed: true,
        });
        let name = b.schema.name();
        breakdown.insert(name.into(), Value::Object(rows));
        let chart = LineChart {
            title: format!("{name}: success rate by objects on the table"),
            x_label: "objects on the table (SED of the initial scene to the goal)".into(),
            y_label: "success rate".into(),
            series,
            y_range: (0.0, 1.02),
            log_x: false,
        };
        doc.figure(
            &chart,
            &format!("by-table-{name}"),
            &format!(
                "Seen test set, {name} schema ({} examples): success rate of each method and the uniform-prior consistency bound (dashed) against the number of objects still on the table.",
                b.examples
            ),
        )?;
    }
    doc.line("Success rate on aliased (the number of containers does not reveal the schema) and unaliased object sets, seen test set:\n");
    doc.line("| method | schema | aliased | unaliased |\n|---|---|---|---|");
    let mut aliasing = Map::new();
    for row in &c.aliasing {
        let (a, u) = (row.aliased, row.unaliased);
        aliasing.insert(
            format!("{}/{}", row.method, row.schema.name()),
            json!({"aliased": a, "unaliased": u}),
        );
        let f = |x: Option<f64>| x.map_or("–".into(), pct);
        doc.line(&format!(
            "| {} | {} | {} | {} |",
            row.method,
            row.schema.name(),
            f(a),
            f(u)
        ));
    }
    doc.md.push('\n');
    Ok((Value::Object(breakdown), Value::Object(aliasing)))
}

fn leak_section(doc: &mut Document, models: &Path, leak: Option<&Leak>) -> Value {
    doc.line("## The published token order leaks the goal\n");
    let mut json = Map::new();
    match leak {
        Some(leak) => {
            doc.line(&format!("The published data loader puts each table object right after the objects of its goal container. A model trained that way (`{}`, placing all objects at once as the paper does) against consor's order-free model (sequential placement), each fed both orders:\n", leak.path.display()));
            doc.line("| model | input order | seen test | unseen test |\n|---|---|---|---|");
            for (name, order, row) in &leak.rows {
                json.insert(format!("{name}/{order:?}"), json!(row));
                doc.line(&format!(
                    "| {name} | {order:?} | {} | {} |",
                    pct(row[0]),
                    pct(row[1])
                ));
            }
            doc.md.push('\n');
        }
        None => doc.line(&format!("Not shown: {} does not exist (train one with `consor train --token-order published`).\n", models.join("published-order.ckpt").display())),
    }
    Value::Object(json)
}

fn tsne_section(
    doc: &mut Document,
    knowledge: &Knowledge,
    views: Option<&[SchemaView]>,
) -> Result<Option<Value>, ExperimentError> {
    doc.line("## What the model sees: one object set, four schemas\n");
    let Some(views) = views else {
        doc.line("Not shown: no test object set has four distinct schema goals.\n");
        return Ok(None);
    };
    doc.line("The objects of one seen test scene arranged by each schema; about half of each container's objects moved to the table. Left: the initial scene; middle: consor's prediction (green: where the goal has it, red: elsewhere); right: t-SNE (bhtsne, exact, perplexity 5, seed 1) of the model's token embeddings, coloured by goal container.\n");
    let mut json = Map::new();
    for v in views {
        let name = v.schema.name();
        let sed = v.sed;
        doc.figure(
            &SceneDrawing::of(knowledge, &v.initial, &format!("{name}: initial scene")),
            &format!("tsne-{name}-initial"),
            &format!("{name}: the initial scene"),
        )?;
        doc.figure(
            &SceneDrawing::prediction(
                knowledge,
                &v.initial,
                &v.arranged,
                &v.goal,
                &format!("{name}: consor's prediction (SED {sed})"),
            ),
            &format!("tsne-{name}-prediction"),
            &format!("{name}: consor's prediction, SED {sed} to the goal"),
        )?;
        let scatter = Scatter {
            title: format!("{name}: t-SNE of the token embeddings"),
            points: v.points.clone(),
            groups: (1..=v.containers)
                .map(|c| format!("goal container {c}"))
                .collect(),
        };
        doc.figure(
            &scatter,
            &format!("tsne-{name}"),
            &format!(
                "{name}: t-SNE of consor's embeddings of the {} tokens, coloured by goal container",
                v.points.len()
            ),
        )?;
        let points: Vec<(f64, f64)> = v.points.iter().map(|p| (p.0, p.1)).collect();
        json.insert(name.into(), json!({"sed": sed, "points": points}));
    }
    Ok(Some(Value::Object(json)))
}

fn curve_section(
    doc: &mut Document,
    curve: &Curve,
    sizes: &[usize],
    llm: Option<f64>,
) -> Result<Value, ExperimentError> {
    let points = &curve.points;
    let line = |name: &str, y: &dyn Fn(usize) -> f64, dashed: bool| Series {
        name: name.into(),
        points: points
            .iter()
            .enumerate()
            .map(|(i, p)| (p.size as f64, Some(y(i))))
            .collect(),
        dashed,
    };
    let mut series = vec![
        line(
            consor_service::methods::BENCHMARK,
            &|i| points[i].consor,
            false,
        ),
        line("abdo-cf", &|i| points[i].abdo_cf, false),
    ];
    if let Some(l) = llm {
        series.push(line("llm (few-shot)", &|_| l, true));
    }
    doc.line("## Success rate against the amount of training data\n");
    let epochs = curve.epochs;
    doc.line(&format!("For each size, consor (the shipped model's settings, {epochs} epoch{} per size, best validation checkpoint) and Abdo-CF were trained on the first N training goal scenes of each schema (all their partial scenes) and scored on {} seen test examples spread over the file{}.\n", if epochs == 1 { "" } else { "s" }, curve.test_examples, if llm.is_some() { "; the LLM, which needs no training, is the dashed line" } else { "" }));
    let chart = LineChart {
        title: "success rate against training goal scenes per schema".into(),
        x_label: "training goal scenes per schema".into(),
        y_label: "success rate (seen test)".into(),
        series,
        y_range: (0.0, 1.02),
        log_x: true,
    };
    let sizes = sizes
        .iter()
        .map(usize::to_string)
        .collect::<Vec<_>>()
        .join(", ");
    doc.figure(&chart, "curve-success", &format!("Success rate on {} seen test examples against the number of training goal scenes per schema ({sizes}), log scale.", curve.test_examples))?;
    let boxes = BoxPlot {
        title: "non-zero scene edit distance against training goal scenes".into(),
        x_label: "training goal scenes per schema".into(),
        y_label: "SED of failed predictions".into(),
        categories: points.iter().map(|p| p.size.to_string()).collect(),
        series: vec![
            (
                consor_service::methods::BENCHMARK.into(),
                points.iter().map(|p| p.consor_failures.clone()).collect(),
            ),
            (
                "abdo-cf".into(),
                points.iter().map(|p| p.abdo_cf_failures.clone()).collect(),
            ),
        ],
    };
    doc.figure(
        &boxes,
        "curve-sed",
        "Non-zero scene edit distances of the same predictions (box: quartiles, whiskers: fences).",
    )?;
    doc.line(
        "| goal scenes per schema | consor-benchmark | abdo-cf | consor-benchmark training time |\n|---|---|---|---|",
    );
    for p in points {
        doc.line(&format!(
            "| {} | {} | {} | {:.0} s{} |",
            p.size,
            pct(p.consor),
            pct(p.abdo_cf),
            p.train_seconds,
            if p.resumed {
                " (earlier run, resumed)"
            } else {
                ""
            }
        ));
    }
    doc.md.push('\n');
    Ok(json!(points.iter().map(|p| json!({"goal_scenes_per_schema": p.size, "goal_scenes": p.goal_scenes, "consor-benchmark": p.consor, "abdo_cf": p.abdo_cf})).collect::<Vec<_>>()))
}
