//! Every method on the seen and the unseen test sets: the paper's Table I and Table II
//! with the uniform-prior consistency bound, the Bayes bound and the published numbers
//! beside ours.

use crate::methods::{
    evaluate_abdo, evaluate_llm, evaluate_named, fit_abdo, generator_prior, LlmOptions, MethodName,
    Setup,
};
use crate::{load, split_file, ExperimentError, Observer};
use consor_baselines::abdo_cf::AbdoCf;
use consor_dataset::{Example, SplitName};
use consor_eval::published::{self, PublishedResult};
use consor_eval::{bayes_bound, BayesOracle};
use consor_eval::{Evaluation, GroupResult};
use consor_knowledge::Knowledge;
use consor_scene::Schema;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What to compare, and where the models and logs are.
#[derive(Debug, Clone)]
pub struct CompareOptions {
    /// Dataset folder with test and unseen-test files.
    pub data_dir: PathBuf,
    /// Methods, in the order of the tables' rows.
    pub methods: Vec<MethodName>,
    /// ConSOR checkpoint (the shipped one when `None`).
    pub model: Option<PathBuf>,
    /// Open-vocabulary checkpoint (the shipped one when `None`).
    pub open_model: Option<PathBuf>,
    /// Fitted Abdo-CF model (fitted on the folder's train split, seed 1, when `None`).
    pub abdo_cf: Option<PathBuf>,
    /// LLM endpoint; without it the LLM row is replayed from `llm_log_dir` if its logs
    /// exist, else marked as not run.
    pub endpoint: Option<String>,
    /// LLM model name.
    pub llm_model: Option<String>,
    /// Environment variable holding the LLM API key.
    pub api_key_env: String,
    /// Folder of the LLM logs (`test.jsonl`, `unseen-test.jsonl`).
    pub llm_log_dir: PathBuf,
    /// Use only the first N examples of each test set.
    pub limit: Option<usize>,
}

/// One method's row: its evaluation, or why it was not run.
#[derive(Serialize)]
#[serde(untagged)]
pub enum Row {
    /// The method's scores.
    Ran(Evaluation),
    /// Why it was not run.
    NotRun {
        /// The reason.
        not_run: String,
    },
}

/// One table.
#[derive(Serialize)]
pub struct Table {
    /// The test file.
    pub data: String,
    /// Examples scored.
    pub examples: usize,
    /// The uniform-prior consistency bound (named `ceiling` since the first release).
    pub ceiling: BTreeMap<String, f64>,
    /// The Bayes bound, with its error.
    pub bayes_bound: BTreeMap<String, consor_eval::BoundValue>,
    #[serde(serialize_with = "in_order")]
    /// Each method's row, in the order asked for.
    pub methods: Vec<(String, Row)>,
}

/// The methods as a JSON object, in the order they were asked for.
fn in_order<S: serde::Serializer>(rows: &[(String, Row)], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let mut map = s.serialize_map(Some(rows.len()))?;
    for (name, row) in rows {
        map.serialize_entry(name, row)?;
    }
    map.end()
}

/// Both tables.
pub struct Comparison {
    /// Table I: seen objects, unseen arrangements.
    pub seen: Table,
    /// Table II: unseen objects.
    pub unseen: Table,
}

impl Comparison {
    /// Both tables and the published numbers as one JSON object.
    pub fn to_json(&self) -> serde_json::Value {
        let published: BTreeMap<&str, BTreeMap<&str, BTreeMap<&str, PublishedResult>>> =
            [true, false]
                .into_iter()
                .map(|seen| {
                    let rows = published::table(seen)
                        .iter()
                        .map(|(name, v)| {
                            let by: BTreeMap<&str, PublishedResult> = Schema::TABLE_ORDER
                                .iter()
                                .zip(v)
                                .map(|(s, x)| (s.name(), *x))
                                .collect();
                            (*name, by)
                        })
                        .collect();
                    (if seen { "seen" } else { "unseen" }, rows)
                })
                .collect();
        serde_json::json!({ "seen": self.seen, "unseen": self.unseen, "published": published })
    }

    /// Both tables in the paper's layout, as text.
    pub fn render(&self) -> String {
        let mut s = render(
            &self.seen,
            "Table I: seen objects, unseen arrangements",
            true,
        );
        s.push('\n');
        s.push_str(&render(&self.unseen, "Table II: unseen objects", false));
        s
    }
}

/// Runs every method of `options` on both test sets.
pub fn compare(
    options: &CompareOptions,
    observer: &dyn Observer,
) -> Result<Comparison, ExperimentError> {
    let abdo = abdo_if_asked(options, observer)?;
    Ok(Comparison {
        seen: compare_split(options, abdo.as_ref(), SplitName::Test, observer)?,
        unseen: compare_split(options, abdo.as_ref(), SplitName::UnseenTest, observer)?,
    })
}

/// Abdo-CF, loaded or fitted, when `options` asks for it.
fn abdo_if_asked(
    options: &CompareOptions,
    observer: &dyn Observer,
) -> Result<Option<AbdoCf>, ExperimentError> {
    let asked = options
        .methods
        .iter()
        .any(|m| matches!(m, MethodName::AbdoCf | MethodName::AbdoCfContext));
    if !asked {
        return Ok(None);
    }
    Ok(Some(match &options.abdo_cf {
        Some(path) => AbdoCf::load(Knowledge::builtin(), path)?,
        None => {
            observer.note(&format!(
                "fitting Abdo-CF on {} (seed 1) …",
                options.data_dir.display()
            ));
            fit_abdo(&options.data_dir, 1)?
        }
    }))
}

/// One test set's table: every method with the Bayes bound and the ceiling.
fn compare_split(
    options: &CompareOptions,
    abdo: Option<&AbdoCf>,
    split_name: SplitName,
    observer: &dyn Observer,
) -> Result<Table, ExperimentError> {
    let knowledge = Knowledge::builtin();
    let split = split_name.name();
    let file = split_file(&options.data_dir, split)?;
    let mut examples = load(&file)?;
    if let Some(n) = options.limit {
        examples.truncate(n);
    }
    let (prior, _) = generator_prior(&file)?;
    let bound = bayes_bound(&BayesOracle::new(knowledge, &prior, split_name), &examples);
    let mut bayes = BTreeMap::new();
    for (s, b) in &bound.by_schema {
        bayes.insert(s.name().to_string(), *b);
    }
    bayes.insert("overall".to_string(), bound.overall);
    let mut methods = Vec::new();
    let mut ceiling = BTreeMap::new();
    let test = TestSet {
        split_name,
        file: &file,
        examples: &examples,
    };
    for &m in &options.methods {
        observer.note(&format!(
            "{}: {} on {} examples …",
            split,
            m.name(),
            examples.len()
        ));
        let mut row = method_row(options, abdo, m, &test, observer)?;
        if let Row::Ran(ev) = &mut row {
            ev.attach_bayes_bound(&bound);
            for (s, g) in &ev.by_schema {
                ceiling.insert(s.name().to_string(), g.ceiling);
            }
            ceiling.insert("overall".to_string(), ev.overall.ceiling);
        }
        methods.push((m.name().to_string(), row));
    }
    if ceiling.is_empty() {
        let c = consor_eval::ceiling(knowledge, examples.iter().map(|e| &e.initial));
        ceiling.insert("overall".to_string(), c);
    }
    Ok(Table {
        data: file.display().to_string(),
        examples: examples.len(),
        ceiling,
        bayes_bound: bayes,
        methods,
    })
}

/// A test set being compared on.
struct TestSet<'a> {
    split_name: SplitName,
    file: &'a Path,
    examples: &'a [Example],
}

/// One method's row on a test set (or why it was not run).
fn method_row(
    options: &CompareOptions,
    abdo: Option<&AbdoCf>,
    m: MethodName,
    test: &TestSet,
    observer: &dyn Observer,
) -> Result<Row, ExperimentError> {
    let seen = test.split_name == SplitName::Test;
    Ok(match m {
        MethodName::AbdoCf | MethodName::AbdoCfContext if !seen => Row::NotRun {
            not_run: "Abdo-CF has no ratings for unseen objects (as in the paper)".into(),
        },
        MethodName::AbdoCf | MethodName::AbdoCfContext => Row::Ran(evaluate_abdo(
            abdo.expect("fitted when asked for"),
            m,
            test.examples,
        )?),
        MethodName::Llm => llm_row(options, test, observer)?,
        _ => {
            let model = options.model.as_ref().map(|p| p.display().to_string());
            let open_model = options.open_model.as_ref().map(|p| p.display().to_string());
            let none = LlmOptions::default();
            let setup = Setup {
                model: if m == MethodName::ConsorOpen {
                    open_model.as_deref()
                } else {
                    model.as_deref()
                },
                token_order: None,
                sequential: None,
                confident_margin: None,
                llm: &none,
                data: test.file,
            };
            Row::Ran(evaluate_named(m, &setup, test.examples, observer)?)
        }
    })
}

/// The LLM's row: asked at `--endpoint`, or replayed from the split's log.
fn llm_row(
    options: &CompareOptions,
    test: &TestSet,
    observer: &dyn Observer,
) -> Result<Row, ExperimentError> {
    let log = options
        .llm_log_dir
        .join(format!("{}.jsonl", test.split_name.name()));
    let llm = LlmOptions {
        endpoint: options.endpoint.clone(),
        api_key_env: options.api_key_env.clone(),
        replay: (options.endpoint.is_none() && log.exists()).then(|| log.clone()),
        log: Some(log.clone()),
        shots_from: Some(split_file(&options.data_dir, "train")?),
        ..LlmOptions::default()
    };
    if llm.endpoint.is_none() && llm.replay.is_none() {
        return Ok(Row::NotRun {
            not_run: format!(
                "no LLM endpoint given (--endpoint) and no log at {}",
                log.display()
            ),
        });
    }
    if llm.endpoint.is_some() {
        std::fs::create_dir_all(&options.llm_log_dir)?;
    }
    let setup = Setup {
        model: options.llm_model.as_deref(),
        token_order: None,
        sequential: None,
        confident_margin: None,
        llm: &llm,
        data: test.file,
    };
    Ok(Row::Ran(evaluate_llm(&setup, test.examples, observer)?.0))
}

/// The paper's layout: one row per method, M_SR / M_NSED (SD) per schema.
fn render(t: &Table, title: &str, seen: bool) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{title} ({}, {} examples)", t.data, t.examples);
    let _ = writeln!(s, "M_SR / M_NSED (SD)");
    let w = 24;
    let _ = write!(s, "{:<34}", "method");
    for sc in Schema::TABLE_ORDER {
        let _ = write!(s, " {:>w$}", sc.name());
    }
    let _ = writeln!(s, " {:>9}", "overall");
    for (name, row) in &t.methods {
        let _ = write!(s, "{name:<34}");
        match row {
            Row::Ran(ev) => {
                for sc in Schema::TABLE_ORDER {
                    let c = ev
                        .by_schema
                        .get(&sc)
                        .map_or("–".to_string(), GroupResult::cell);
                    let _ = write!(s, " {c:>w$}");
                }
                let _ = writeln!(s, " {:>8.1} %", 100.0 * ev.overall.success_rate);
            }
            Row::NotRun { not_run } => {
                let _ = writeln!(s, " not run: {not_run}");
            }
        }
    }
    let _ = write!(s, "{:<34}", "uniform-prior consistency bound");
    for sc in Schema::TABLE_ORDER {
        let c = t
            .ceiling
            .get(sc.name())
            .map_or("–".to_string(), |c| format!("{:.1} %", 100.0 * c));
        let _ = write!(s, " {c:>w$}");
    }
    let o = t
        .ceiling
        .get("overall")
        .map_or("–".to_string(), |c| format!("{:.1} %", 100.0 * c));
    let _ = writeln!(s, " {o:>9}");
    let _ = write!(s, "{:<34}", "Bayes bound (± 2 SE)");
    let bound = |b: Option<&consor_eval::BoundValue>| {
        b.map_or("–".to_string(), |b| {
            format!("{:.1} ± {:.1} %", 100.0 * b.bound, 100.0 * b.error)
        })
    };
    for sc in Schema::TABLE_ORDER {
        let _ = write!(s, " {:>w$}", bound(t.bayes_bound.get(sc.name())));
    }
    let _ = writeln!(s, " {:>9}", bound(t.bayes_bound.get("overall")));
    for (name, v) in published::table(seen) {
        let _ = write!(s, "{name:<34}");
        for x in v {
            let _ = write!(s, " {:>w$}", x.cell());
        }
        let _ = writeln!(s);
    }
    s
}
