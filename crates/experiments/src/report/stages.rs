//! The report's stages: each computes its results from the inputs and returns them as
//! data; [`super::render`] turns them into Markdown, figures and JSON.

use super::ReportInputs;
use crate::methods::generator_prior;
use crate::{ExperimentError, Observer};
use consor_baselines::abdo_cf::{AbdoCf, AbdoCfMethod, FitConfig, Variant};
use consor_baselines::llm;
use consor_dataset::{Example, SplitName};
use consor_eval::{
    bayes_bound, evaluate, example_ceiling, BayesOracle, EvalError, Evaluation, Oracle,
};
use consor_knowledge::Knowledge;
use consor_model::config::{Preset, TrainConfig};
use consor_model::encoding::TokenOrder;
use consor_model::train::train;
use consor_model::{Model, ModelMethod};
use consor_scene::{scene_edit_distance, Partition, Scene, Schema};
use rand::SeedableRng;
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

/// A method's predictions and scores on one test set.
pub struct Scored {
    /// The method's name.
    pub name: String,
    /// One predicted scene per example.
    pub predictions: Vec<Scene>,
    /// Its scores.
    pub eval: Evaluation,
}

impl Scored {
    /// Whether the prediction of example `i` is its goal.
    fn solved(&self, examples: &[Example], i: usize) -> bool {
        scene_edit_distance(&self.predictions[i], &examples[i].goal) == Some(0)
    }
}

/// `predictions` of the method `name` scored against `examples`.
fn score(
    knowledge: &Knowledge,
    name: String,
    examples: &[Example],
    predictions: Vec<Scene>,
) -> Result<Scored, EvalError> {
    let eval = evaluate(knowledge, &name, examples, &predictions)?;
    Ok(Scored {
        name,
        predictions,
        eval,
    })
}

/// One test set and every method's results on it (Table I or II).
pub struct TestTable {
    /// Which test set.
    pub split: SplitName,
    /// Its file.
    pub file: PathBuf,
    /// Its examples (at most 300 in a quick report).
    pub examples: Vec<Example>,
    /// The methods that ran, with the Bayes bound attached.
    pub scored: Vec<Scored>,
    /// Methods that were not run, with the reason.
    pub not_run: Vec<(String, String)>,
}

impl TestTable {
    /// Whether this is the seen-objects table.
    pub fn seen(&self) -> bool {
        self.split == SplitName::Test
    }
}

/// Stage 1: consor, Abdo-CF (seen objects only), the oracles and the LLM (replayed
/// from its log, when there is one) on both test sets.
pub fn tables(inputs: &ReportInputs) -> Result<Vec<TestTable>, ExperimentError> {
    let knowledge = inputs.knowledge;
    let consor_method = ModelMethod {
        model: &inputs.model,
        knowledge,
        order: inputs.model.config.token_order,
        name: consor_service::methods::BENCHMARK.into(),
    };
    let mut tables = Vec::new();
    for (split, file, examples) in &inputs.test_sets {
        let seen = *split == SplitName::Test;
        let mut scored = vec![score(
            knowledge,
            consor_method.name(),
            examples,
            consor_method.predict(examples)?,
        )?];
        let mut not_run = Vec::new();
        if seen {
            for variant in [Variant::Published, Variant::Context] {
                let m = AbdoCfMethod {
                    model: &inputs.abdo,
                    variant,
                };
                scored.push(score(knowledge, m.name(), examples, m.predict(examples)?)?);
            }
        } else {
            for name in ["abdo-cf", "abdo-cf-context"] {
                not_run.push((
                    name.to_string(),
                    "no ratings for unseen objects (as in the paper)".to_string(),
                ));
            }
        }
        scored.push({
            let oracle = Oracle::new(knowledge);
            score(
                knowledge,
                oracle.name(),
                examples,
                oracle.predict(examples)?,
            )?
        });
        let log = inputs
            .models
            .join("llm")
            .join(format!("{}.jsonl", split.name()));
        if log.exists() {
            let (predictions, _) = llm::replay(knowledge, &log, examples)?;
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
        scored.push(score(
            knowledge,
            bayes.name(),
            examples,
            bayes.predict(examples)?,
        )?);
        let bound = bayes_bound(&bayes, examples);
        for s in &mut scored {
            s.eval.attach_bayes_bound(&bound);
        }
        tables.push(TestTable {
            split: *split,
            file: file.clone(),
            examples: examples.clone(),
            scored,
            not_run,
        });
    }
    Ok(tables)
}

/// A line over the number of objects on the table: `(objects, success rate)`, `None`
/// where no example has that many.
pub type ByTable = Vec<(f64, Option<f64>)>;

/// One schema's success rate by objects on the table.
pub struct SchemaBreakdown {
    /// The schema.
    pub schema: Schema,
    /// Its examples in the seen test set.
    pub examples: usize,
    /// Per method (in the table's order), its line.
    pub methods: Vec<(String, ByTable)>,
    /// The uniform-prior consistency bound's line.
    pub ceiling: ByTable,
}

/// Success rate on aliased and unaliased object sets of one schema.
pub struct AliasingRow {
    /// The method's name, or `ceiling` for the uniform-prior consistency bound.
    pub method: String,
    /// The schema.
    pub schema: Schema,
    /// On object sets whose number of containers does not reveal the schema.
    pub aliased: Option<f64>,
    /// On the others.
    pub unaliased: Option<f64>,
}

/// Stage 2: where the context runs out, on the seen test set.
pub struct ContextBreakdown {
    /// Per schema, success rate by objects on the table.
    pub by_table: Vec<SchemaBreakdown>,
    /// Per method and schema, aliased against unaliased object sets.
    pub aliasing: Vec<AliasingRow>,
}

/// Stage 2: success rate by objects on the table and by aliasing, seen test set.
pub fn context_breakdown(knowledge: &Knowledge, table: &TestTable) -> ContextBreakdown {
    let examples = &table.examples;
    let scored = &table.scored;
    let ceilings: Vec<f64> = examples
        .iter()
        .map(|e| example_ceiling(knowledge, &e.initial))
        .collect();
    let max_d = examples.iter().map(|e| e.edit_distance).max().unwrap_or(1);
    let mut by_table = Vec::new();
    for (schema, idx) in consor_eval::examples_by_schema(examples) {
        let by_d = |f: &dyn Fn(usize) -> f64| -> ByTable {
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
        let methods = scored
            .iter()
            .map(|s| {
                let line = by_d(&|i| f64::from(u8::from(s.solved(examples, i))));
                (s.name.clone(), line)
            })
            .collect();
        by_table.push(SchemaBreakdown {
            schema,
            examples: idx.len(),
            methods,
            ceiling: by_d(&|i| ceilings[i]),
        });
    }
    let mut aliasing = Vec::new();
    let rows = scored
        .iter()
        .map(|s| (s.name.clone(), Some(s)))
        .chain(std::iter::once(("ceiling".to_string(), None)));
    for (method, s) in rows {
        for schema in Schema::TABLE_ORDER {
            let rate = |aliased: bool| -> Option<f64> {
                let sel: Vec<usize> = (0..examples.len())
                    .filter(|&i| examples[i].schema == schema && examples[i].aliased == aliased)
                    .collect();
                (!sel.is_empty()).then(|| {
                    sel.iter()
                        .map(|&i| match s {
                            Some(s) => f64::from(u8::from(s.solved(examples, i))),
                            None => ceilings[i],
                        })
                        .sum::<f64>()
                        / sel.len() as f64
                })
            };
            aliasing.push(AliasingRow {
                method: method.clone(),
                schema,
                aliased: rate(true),
                unaliased: rate(false),
            });
        }
    }
    ContextBreakdown { by_table, aliasing }
}

/// Stage 3: the published-order model and the order-free model, each fed both orders.
pub struct Leak {
    /// The published-order checkpoint.
    pub path: PathBuf,
    /// `(model, input order, [seen, unseen] success rate)`.
    pub rows: Vec<(&'static str, TokenOrder, Vec<f64>)>,
}

/// Stage 3: the leak, when the models folder has `published-order.ckpt`.
pub fn leak(inputs: &ReportInputs, tables: &[TestTable]) -> Result<Option<Leak>, ExperimentError> {
    let path = inputs.models.join("published-order.ckpt");
    if !path.exists() {
        return Ok(None);
    }
    let mut leaky =
        Model::load(&path, &inputs.device).map_err(|source| ExperimentError::LoadModel {
            path: path.clone(),
            source,
        })?;
    // The published procedure: all objects at once.
    leaky.sequential = false;
    let mut rows = Vec::new();
    for (name, m) in [
        ("published-order model", &leaky),
        ("consor-benchmark (order-free)", &inputs.model),
    ] {
        for order in [TokenOrder::Published, TokenOrder::Shuffled] {
            let mut row = Vec::new();
            for table in tables {
                let method = ModelMethod {
                    model: m,
                    knowledge: inputs.knowledge,
                    order,
                    name: name.into(),
                };
                row.push(
                    score(
                        inputs.knowledge,
                        method.name(),
                        &table.examples,
                        method.predict(&table.examples)?,
                    )?
                    .eval
                    .overall
                    .success_rate,
                );
            }
            rows.push((name, order, row));
        }
    }
    Ok(Some(Leak { path, rows }))
}

/// One schema's scene of the t-SNE stage.
pub struct SchemaView {
    /// The schema.
    pub schema: Schema,
    /// The objects with about half of each goal container on the table.
    pub initial: Scene,
    /// The schema's goal.
    pub goal: Scene,
    /// consor's prediction.
    pub arranged: Scene,
    /// Its scene edit distance to the goal (`usize::MAX`: unreachable).
    pub sed: usize,
    /// Per token: t-SNE point, goal container (0-based) and the object's name.
    pub points: Vec<(f64, f64, usize, String)>,
    /// Containers of the goal.
    pub containers: usize,
}

/// Stage 4: one seen test object set arranged by each schema, consor's predictions and
/// a t-SNE of its token embeddings; `None` when no object set has four distinct goals.
pub fn tsne_views(
    inputs: &ReportInputs,
    tables: &[TestTable],
) -> Result<Option<Vec<SchemaView>>, ExperimentError> {
    let knowledge = inputs.knowledge;
    let model = &inputs.model;
    let Some(scenes) = four_schema_scenes(knowledge, &tables[0].examples) else {
        return Ok(None);
    };
    // bhtsne sums its gradients on rayon's pool, whose float sums depend on how the
    // work was split, so the layout changed from run to run: one thread keeps it fixed.
    let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let mut views = Vec::new();
    for (schema, initial, goal) in scenes {
        let arranged = model.arrange(knowledge, &initial)?.scene;
        let sed = scene_edit_distance(&arranged, &goal).unwrap_or(usize::MAX);
        let labelled = model.encode_labelled(knowledge, &initial, &goal);
        let encoded = &labelled.input;
        let emb = model.embed(&[encoded]).remove(0);
        let layout = one_thread.install(|| tsne(&emb, model.config.d_embedding, 1));
        let points = layout
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| {
                let label = encoded.words[i]
                    .map_or("(empty)".to_string(), |o| knowledge.name(o).to_string());
                let container = labelled.goal.get(i).copied().unwrap_or(1).saturating_sub(1);
                (x, y, container, label)
            })
            .collect();
        views.push(SchemaView {
            schema,
            containers: goal.num_containers(),
            initial,
            goal,
            arranged,
            sed,
            points,
        });
    }
    Ok(Some(views))
}

/// One size of the training-size curve.
pub struct CurvePoint {
    /// Training goal scenes per schema.
    pub size: usize,
    /// Distinct training goal scenes in all.
    pub goal_scenes: usize,
    /// consor's success rate.
    pub consor: f64,
    /// Abdo-CF's success rate.
    pub abdo_cf: f64,
    /// consor's non-zero scene edit distances.
    pub consor_failures: Vec<f64>,
    /// Abdo-CF's non-zero scene edit distances.
    pub abdo_cf_failures: Vec<f64>,
    /// Seconds of consor's training, all sessions.
    pub train_seconds: f64,
    /// Whether this run resumed an earlier one.
    pub resumed: bool,
}

/// Stage 5: consor and Abdo-CF trained on growing parts of the training split.
pub struct Curve {
    /// Epochs of each consor model.
    pub epochs: usize,
    /// Seen test examples scored.
    pub test_examples: usize,
    /// One point per size.
    pub points: Vec<CurvePoint>,
}

/// Stage 5: for each size, consor (the shipped model's settings, best validation
/// checkpoint; resumable runs under `runs`) and Abdo-CF trained on the first N
/// training goal scenes of each schema and scored on test examples spread over the
/// seen test file.
pub fn curve(
    inputs: &ReportInputs,
    tables: &[TestTable],
    observer: &dyn Observer,
) -> Result<Curve, ExperimentError> {
    let knowledge = inputs.knowledge;
    let settings = &inputs.curve;
    let curve_test: Vec<Example> = spread(&tables[0].examples, settings.examples);
    let base = TrainConfig {
        model: inputs.model.config.clone(),
        epochs: settings.epochs,
        ..TrainConfig::preset(Preset::Consor)
    };
    let mut points = Vec::new();
    for &size in &settings.sizes {
        let subset = first_goal_scenes(&inputs.train_set, size);
        let goal_scenes = subset
            .iter()
            .map(Example::goal_key)
            .collect::<BTreeSet<_>>()
            .len();
        let run_dir = inputs.runs.join(format!("curve-{size}"));
        let resumed = run_dir.join("state.json").exists();
        let summary = train(
            knowledge,
            &subset,
            &inputs.val_set,
            &base,
            &run_dir,
            resumed,
            &mut |e| observer.training(size, &e),
        )
        .map_err(|source| ExperimentError::Training { size, source })?;
        observer.training_done();
        let m = Model::load(&summary.best_checkpoint, &inputs.device)
            .map_err(|source| ExperimentError::Training { size, source })?;
        let cm = ModelMethod {
            model: &m,
            knowledge,
            order: m.config.token_order,
            name: consor_service::methods::BENCHMARK.into(),
        };
        let c = score(knowledge, cm.name(), &curve_test, cm.predict(&curve_test)?)?;
        let a = AbdoCf::fit(knowledge, &subset, &FitConfig::default())?;
        let am = AbdoCfMethod {
            model: &a,
            variant: Variant::Published,
        };
        let ab = score(knowledge, am.name(), &curve_test, am.predict(&curve_test)?)?;
        let failures = |s: &Scored| -> Vec<f64> {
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
        points.push(CurvePoint {
            size,
            goal_scenes,
            consor: c.eval.overall.success_rate,
            abdo_cf: ab.eval.overall.success_rate,
            consor_failures: failures(&c),
            abdo_cf_failures: failures(&ab),
            train_seconds: summary.log.iter().map(|r| r.seconds).sum::<f64>(),
            resumed,
        });
    }
    Ok(Curve {
        epochs: settings.epochs,
        test_examples: curve_test.len(),
        points,
    })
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
