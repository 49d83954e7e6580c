//! `consor arrange`: put every table object of a partially arranged scene away.
//!
//! `--model` picks the method, and the output says which placed the scene:
//! - `consor-open` (the default): the open-vocabulary model
//!   (`consor_model::open`), for any names and receptacles, with a probability for
//!   each placement;
//! - `consor-benchmark`: the ConSOR-benchmark checkpoint, for scenes of the 67 known
//!   ConSOR objects in the published key style (it was trained on the benchmark's
//!   rules and knows no other name);
//! - a checkpoint file of either kind (told apart by its magic bytes).

use super::models::{load_model, load_open_model, model_name};
use super::{read_input, source_name};
use crate::{bad_input, Failure};
use consor_baselines::receptacle_affinity::ReceptacleAffinity;
use consor_knowledge::open::Vocabulary;
use consor_knowledge::Knowledge;
use consor_model::config::PlacementRule;
use consor_model::open::encoding::OpenEncoder;
use consor_model::open::OpenModel;
use consor_model::Model;
use consor_scene::{parse_named_scene, KeyStyle, NamedScene};
use serde_json::{json, Value};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

/// The open model's name in the output.
const OPEN: &str = "consor-open (open-vocabulary model";

/// Arguments of `consor arrange`.
#[derive(clap::Args)]
pub struct Args {
    /// The scene (JSON: published keys "1".."k" or named receptacles; `-` for stdin).
    #[arg(required_unless_present = "jsonl")]
    scene: Option<PathBuf>,
    /// `consor-open` (default: any names), `consor-benchmark` (the 67 ConSOR objects),
    /// or a checkpoint file of either kind.
    #[arg(long, default_value = "consor-open")]
    model: String,
    /// consor-benchmark: place one object at a time, most confident first, re-encoding
    /// after each (true, the default) or all at once as the paper does (false).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    sequential: bool,
    /// Print the arranged scene as JSON, with the placements and the method.
    #[arg(long)]
    json: bool,
    /// One scene per line on stdin, one arranged scene per line on stdout (the `--json`
    /// shape, or `{"error": …, "line": N}`); exit 2 at the end if any line was bad.
    #[arg(long, conflicts_with_all = ["scene", "json"])]
    jsonl: bool,
}

/// How a placement's score reads.
#[derive(Clone, Copy, PartialEq)]
enum Score {
    /// The open model's probability.
    Probability,
    /// The benchmark model's similarity to the container centroid.
    Similarity,
}

/// One placement, whichever method made it.
struct Placed {
    object: String,
    receptacle: usize,
    score: f32,
    runner_up: Option<(Option<usize>, f32)>,
    because: Option<String>,
}

/// Which model `--model` names.
enum Choice {
    Open(Option<PathBuf>),
    Benchmark(Option<PathBuf>),
}

impl Choice {
    fn parse(model: &str) -> Result<Choice, Failure> {
        match model {
            "consor-open" => Ok(Choice::Open(None)),
            "consor-benchmark" => Ok(Choice::Benchmark(None)),
            path => {
                let path = PathBuf::from(path);
                let mut magic = [0u8; 8];
                let read = std::fs::File::open(&path).and_then(|mut f| {
                    use std::io::Read;
                    f.read(&mut magic)
                });
                match read {
                    Err(e) => Err(bad_input(anyhow::anyhow!(
                        "--model {}: {e} (give consor-open, consor-benchmark or a checkpoint file)",
                        path.display()
                    ))),
                    Ok(_) if &magic == b"CONSOROV" => Ok(Choice::Open(Some(path))),
                    Ok(_) => Ok(Choice::Benchmark(Some(path))),
                }
            }
        }
    }
}

/// Loads the chosen model and the vocabulary only when a scene needs them.
struct Placer {
    choice: Choice,
    sequential: bool,
    model: Option<Model>,
    open: Option<(OpenModel, Vocabulary, ReceptacleAffinity)>,
}

impl Placer {
    fn model(&mut self, path: Option<&Path>) -> Result<&Model, Failure> {
        if self.model.is_none() {
            let mut model = load_model(path)?;
            model.sequential = self.sequential;
            model
                .check_knowledge(Knowledge::builtin())
                .map_err(|e| Failure::Other(e.into()))?;
            self.model = Some(model);
        }
        Ok(self.model.as_ref().expect("just loaded"))
    }

    fn open(
        &mut self,
        path: Option<&Path>,
    ) -> Result<&(OpenModel, Vocabulary, ReceptacleAffinity), Failure> {
        if self.open.is_none() {
            let model = load_open_model(path)?;
            let vocabulary = Vocabulary::new().map_err(|e| Failure::Other(e.into()))?;
            let affinity =
                ReceptacleAffinity::builtin(&vocabulary).map_err(|e| Failure::Other(e.into()))?;
            self.open = Some((model, vocabulary, affinity));
        }
        Ok(self.open.as_ref().expect("just loaded"))
    }

    /// The arranged scene, its placements (table order), how scores read and the
    /// method's name.
    fn arrange(
        &mut self,
        initial: &NamedScene,
    ) -> Result<(NamedScene, Vec<Placed>, Score, String), Failure> {
        let knowledge = Knowledge::builtin();
        let (path, open) = match &self.choice {
            Choice::Open(p) => (p.clone(), true),
            Choice::Benchmark(p) => (p.clone(), false),
        };
        if !open {
            let known = match initial.key_style() {
                KeyStyle::Numbered => initial.to_known(knowledge),
                KeyStyle::Named => None,
            };
            let scene = known.ok_or_else(|| {
                bad_input(anyhow::anyhow!(
                    "the ConSOR-benchmark model places only scenes of the 67 ConSOR objects \
                     with receptacles keyed \"1\"..\"k\"; leave --model out for any other scene"
                ))
            })?;
            let name = model_name(path.as_deref());
            let model = self.model(path.as_deref())?;
            let measure = match model.config.placement {
                PlacementRule::Cosine => "cosine similarity",
                PlacementRule::Dot => "dot product",
            };
            let arranged = model.arrange(knowledge, &scene).map_err(bad_input)?;
            let placed = arranged
                .placed
                .iter()
                .map(|p| Placed {
                    object: knowledge.name(p.object).to_string(),
                    receptacle: p.choice.container - 1,
                    score: p.choice.score,
                    runner_up: p.choice.runner_up.map(|s| (None, s)),
                    because: None,
                })
                .collect();
            let method = format!("consor-benchmark, {name} ({measure} to the container centroids)");
            // Written with canonical object names, as `arrange` always wrote them.
            let scene = NamedScene::from_known(&arranged.scene, knowledge);
            return Ok((scene, placed, Score::Similarity, method));
        }
        let name = path
            .as_deref()
            .map_or_else(|| "shipped".to_string(), |p| p.display().to_string());
        let (model, vocabulary, affinity) = self.open(path.as_deref())?;
        let encoder = OpenEncoder {
            vocabulary,
            affinity,
        };
        let choices = model
            .place_scene(&encoder, initial)
            .map_err(|e| Failure::Other(e.into()))?;
        let because = consor_model::open::most_similar_placed(vocabulary, initial, &choices)
            .map_err(|e| Failure::Other(e.into()))?;
        let placed: Vec<Placed> = choices
            .iter()
            .zip(initial.table())
            .zip(because)
            .map(|((c, object), because)| Placed {
                object: object.clone(),
                receptacle: c.receptacle,
                score: c.probability as f32,
                runner_up: c.runner_up.map(|(r, p)| (Some(r), p as f32)),
                because,
            })
            .collect();
        let targets: Vec<usize> = placed.iter().map(|p| p.receptacle).collect();
        let scene = initial.place_table_objects(&targets).map_err(bad_input)?;
        Ok((
            scene,
            placed,
            Score::Probability,
            format!("{OPEN}, {name} checkpoint)"),
        ))
    }
}

/// The `--json` shape: the scene, its placements and the method.
fn to_json(
    scene: &NamedScene,
    placed: &[Placed],
    score: Score,
    method: &str,
) -> Result<Value, Failure> {
    let numbered = scene.key_style() == KeyStyle::Numbered;
    let key = |r: usize| -> Value {
        if numbered {
            json!(r + 1)
        } else {
            json!(scene.receptacles()[r].name)
        }
    };
    let mut v = serde_json::to_value(scene)?;
    v["placements"] = placed
        .iter()
        .map(|p| {
            let field = match score {
                Score::Probability => "probability",
                Score::Similarity => "similarity",
            };
            let mut o = json!({
                "object": p.object,
                "container": key(p.receptacle),
                field: p.score,
                "runner_up": p.runner_up.map(|(_, s)| s),
            });
            if let Some((Some(r), _)) = p.runner_up {
                o["runner_up_container"] = key(r);
            }
            if let Some(b) = &p.because {
                o["because"] = json!([b]);
            }
            o
        })
        .collect();
    v["method"] = json!(method);
    Ok(v)
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let mut placer = Placer {
        choice: Choice::parse(&args.model)?,
        sequential: args.sequential,
        model: None,
        open: None,
    };
    if args.jsonl {
        return run_jsonl(&mut placer);
    }
    let path = args
        .scene
        .as_deref()
        .expect("clap requires a scene without --jsonl");
    let source = source_name(path);
    let initial = parse_named_scene(&read_input(path)?, &source).map_err(bad_input)?;
    if initial.table().is_empty() {
        return Err(bad_input(anyhow::anyhow!(
            "{source}: nothing is on the table, so there is nothing to put away"
        )));
    }
    let (arranged, placed, score, method) = placer.arrange(&initial)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&to_json(&arranged, &placed, score, &method)?)?
        );
        return Ok(());
    }
    print_text(&initial, &placed, score, &method);
    Ok(())
}

fn run_jsonl(placer: &mut Placer) -> Result<(), Failure> {
    let stdin = std::io::stdin();
    let mut out = std::io::stdout().lock();
    let mut bad = 0usize;
    for (i, line) in stdin.lock().lines().enumerate() {
        let n = i + 1;
        let line = line.map_err(|e| bad_input(anyhow::anyhow!("line {n}: cannot read: {e}")))?;
        if line.trim().is_empty() {
            continue;
        }
        let answer = parse_named_scene(&line, &format!("line {n}"))
            .map_err(|e| e.to_string())
            .and_then(|initial| match placer.arrange(&initial) {
                Ok((arranged, placed, score, method)) => {
                    to_json(&arranged, &placed, score, &method).map_err(|e| failure_text(&e))
                }
                Err(Failure::Input(e)) => Err(format!("line {n}: {e:#}")),
                Err(e) => Err(failure_text(&e)),
            });
        let v = answer.unwrap_or_else(|error| {
            bad += 1;
            json!({"error": error, "line": n})
        });
        writeln!(out, "{v}")?;
    }
    out.flush()?;
    if bad > 0 {
        return Err(bad_input(anyhow::anyhow!(
            "{bad} of the input lines were bad"
        )));
    }
    Ok(())
}

fn failure_text(f: &Failure) -> String {
    match f {
        Failure::Input(e) | Failure::Other(e) => format!("{e:#}"),
    }
}

fn print_text(initial: &NamedScene, placed: &[Placed], score: Score, method: &str) {
    let numbered = initial.key_style() == KeyStyle::Numbered;
    let label = |r: usize| {
        if numbered {
            format!("container {}", r + 1)
        } else {
            initial.receptacles()[r].name.clone()
        }
    };
    println!("{} objects put away by {method}:\n", placed.len());
    let width = (0..initial.receptacles().len())
        .map(|r| label(r).chars().count())
        .max()
        .unwrap_or(0);
    for (r, rec) in initial.receptacles().iter().enumerate() {
        let mut items: Vec<String> = rec.objects.clone();
        items.extend(
            placed
                .iter()
                .filter(|p| p.receptacle == r)
                .map(|p| format!("+{}", p.object)),
        );
        let shown = if items.is_empty() {
            "(empty)".to_string()
        } else {
            items.join(", ")
        };
        println!(
            "  {:<width$}  {shown}",
            format!("{}:", label(r)),
            width = width + 1
        );
    }
    println!("\n  + newly placed\n");
    let width = placed
        .iter()
        .map(|p| p.object.chars().count())
        .max()
        .unwrap_or(0);
    let lwidth = placed
        .iter()
        .map(|p| label(p.receptacle).chars().count())
        .max()
        .unwrap_or(0);
    let what = match score {
        Score::Probability => "probability",
        Score::Similarity => "similarity",
    };
    println!("  {what} of the chosen container (and of the next best):\n");
    for p in placed {
        let runner = match p.runner_up {
            None => "no other container".to_string(),
            Some((Some(r), s)) => format!("next best {s:.3}, {}", label(r)),
            Some((None, s)) => format!("next best {s:.3}"),
        };
        let because = p
            .because
            .as_ref()
            .map_or(String::new(), |b| format!("; like {b}"));
        println!(
            "  {:<width$} → {:<lwidth$}   {:.3} ({runner}){because}",
            p.object,
            label(p.receptacle),
            p.score
        );
    }
}
