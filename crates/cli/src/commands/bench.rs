//! `consor bench`: how fast training, placement and evaluation run on this machine,
//! against the machine's own matrix-multiply rate.

use crate::Failure;
use consor_dataset::{generate, DatasetConfig, SplitName};
use consor_knowledge::Knowledge;
use consor_load::HostileKind;
use consor_model::bench::bench;
use consor_model::config::{Preset, TrainConfig};

/// Arguments of `consor bench`.
#[derive(clap::Args)]
pub struct Args {
    /// Model settings to measure.
    #[arg(long, value_parser = super::choices::parser(super::choices::PRESETS), default_value = "consor")]
    preset: Preset,
    /// Training batches to time.
    #[arg(long, default_value_t = 60)]
    train_batches: usize,
    /// Single scenes to place for the latency percentiles.
    #[arg(long, default_value_t = 500)]
    place_scenes: usize,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Measure knowledge of any name instead: `consor knowledge` for new and known
    /// names (MiniLM embedding, WordNet sense, inferred labels).
    #[arg(long, conflicts_with = "scene")]
    names: bool,
    /// Measure arranging a free-text scene with the default method (placements,
    /// explanations and rules) instead
    /// (the first time, then with its names cached), e.g. examples/free-text-kitchen.json.
    #[arg(long)]
    scene: Option<std::path::PathBuf>,
    /// Load-test `consor serve` instead: starts it on a free loopback port (a child
    /// process, the default method), runs good clients alone and then beside hostile
    /// ones, and reports throughput, latency percentiles and the server's memory.
    #[arg(long, conflicts_with_all = ["scene", "names"])]
    serve: bool,
    /// With --serve: concurrent good clients.
    #[arg(long, default_value_t = 8, requires = "serve")]
    clients: usize,
    /// With --serve: arrange requests per phase.
    #[arg(long, default_value_t = 20_000, requires = "serve")]
    requests: usize,
    /// With --serve: skip the phase with hostile clients.
    #[arg(long, requires = "serve")]
    quiet_only: bool,
    /// With --serve: arrange in homes that remember instead, this many (`home-0000`…,
    /// 100 receptacles each, filled first in a fresh store in a temporary folder, a
    /// token each): the good clients post to `/v1/homes/{home}/arrange`, and four more
    /// hostile kinds aim at the home routes. 0: `/v1/arrange`, no homes.
    #[arg(long, default_value_t = 0, requires = "serve")]
    homes: usize,
    /// With --serve --homes: fill and serve the homes from this PostgreSQL store
    /// (`postgres://…`; its homes `home-0000`… are written over), then measure SQLite
    /// in the same run (one server, a fresh file, the same homes).
    #[arg(long, value_name = "URL", requires = "homes")]
    store: Option<String>,
    /// With --serve and a PostgreSQL --store: this many servers on it, the good
    /// clients spread over them, the hostile kinds too.
    #[arg(long, default_value_t = 1, requires = "serve")]
    servers: usize,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    if args.serve {
        return super::bench_serve::run(
            &consor_load::LoadConfig {
                clients: args.clients,
                requests: args.requests,
                hostile: if args.quiet_only {
                    Vec::new()
                } else if args.homes > 0 {
                    [HostileKind::ALL.as_slice(), &HostileKind::HOMES].concat()
                } else {
                    HostileKind::ALL.to_vec()
                },
                homes: args.homes,
                ..Default::default()
            },
            args.json,
            args.store.as_deref(),
            args.servers,
        );
    }
    if let Some(path) = &args.scene {
        return bench_scene(path, args.place_scenes, args.json);
    }
    if args.names {
        return bench_names(args.json);
    }
    bench_model(&args)
}

/// Training, placement and evaluation of the benchmark model on a generated dataset.
fn bench_model(args: &Args) -> Result<(), Failure> {
    let knowledge = Knowledge::builtin();
    let data = DatasetConfig {
        goal_scenes_per_schema: 200,
        unseen_goal_scenes_per_schema: 0,
        ..DatasetConfig::default()
    };
    let dataset = generate(knowledge, &data, &mut |_| {})?;
    let config = TrainConfig::preset(args.preset);
    let train = &dataset.splits[&SplitName::Train];
    let test: Vec<_> = train.iter().rev().take(2000).cloned().collect();
    // Placement is timed with the shipped checkpoint for the consor preset (its cost
    // depends on the weights), with the freshly trained network for the paper's.
    let shipped = match args.preset {
        Preset::Consor => super::models::load_model(None).ok(),
        Preset::Paper => None,
    };
    let r = bench(
        knowledge,
        &config,
        train,
        &test,
        args.train_batches,
        args.place_scenes,
        shipped.as_ref(),
    )?;
    if args.json {
        println!("{}", model_bench_json(&r));
    } else {
        print_model_bench(&r, args.preset, config.batch_size);
    }
    Ok(())
}

/// The benchmark's figures as one JSON object.
fn model_bench_json(r: &consor_model::bench::BenchReport) -> serde_json::Value {
    serde_json::json!({
        "train_scenes_per_s": r.train_scenes_per_s,
        "place_p50_ms": r.place_p50_ms,
        "place_p99_ms": r.place_p99_ms,
        "eval_scenes_per_s": r.eval_scenes_per_s,
        "matmul_gflops": r.matmul_gflops,
        "matmul_gflops_one_core": r.matmul_gflops_one_core,
        "train_gflops": r.train_gflops,
        "cores": r.cores,
        "mfu": r.mfu,
        "placement": "sequential",
        "one_shot_place_p50_ms": r.one_shot_place_p50_ms,
        "one_shot_place_p99_ms": r.one_shot_place_p99_ms,
        "one_shot_eval_scenes_per_s": r.one_shot_eval_scenes_per_s,
        "large_scenes": r.large_scenes,
    })
}

/// The benchmark's figures as text, each beside its goal.
fn print_model_bench(r: &consor_model::bench::BenchReport, preset: Preset, batch_size: usize) {
    println!(
        "consor bench ({:?} preset, real scenes of a generated dataset, burn NdArray on the CPU)\n",
        preset
    );
    println!(
        "  training           {:>9.0} scenes/s   (batch {}, goal ≥ 900)",
        r.train_scenes_per_s, batch_size
    );
    println!(
        "  placement p50      {:>9.3} ms         (one scene, sequential placement, goal ≤ 0.4 ms)",
        r.place_p50_ms
    );
    println!(
        "  placement p99      {:>9.3} ms         ({} scenes, goal ≤ 2 ms)",
        r.place_p99_ms, r.place_scenes
    );
    println!(
        "  evaluation         {:>9.0} scenes/s   (batched sequential placement, goal ≥ 3000)",
        r.eval_scenes_per_s
    );
    println!(
        "  one-shot placement {:>9.3} ms p50, {:.3} ms p99, evaluation {:.0} scenes/s (all objects at once, the paper's procedure)",
        r.one_shot_place_p50_ms, r.one_shot_place_p99_ms, r.one_shot_eval_scenes_per_s
    );
    let mut previous: Option<f64> = None;
    for l in &r.large_scenes {
        let growth = previous.map_or(String::new(), |p| {
            format!(", ×{:.1} the time of half as many", l.ms / p)
        });
        let goal = if l.objects == 400 {
            "; goal ≤ 300 ms"
        } else {
            ""
        };
        println!(
            "  large scene        {:>9.1} ms         ({} objects, {} on the table, 2 containers, {} rounds{growth}{goal})",
            l.ms, l.objects, l.table, l.rounds
        );
        previous = Some(l.ms);
    }
    println!(
        "  1024³ f32 matmul   {:>9.1} GFLOP/s    ({} cores at once; {:.1} on one)",
        r.matmul_gflops, r.cores, r.matmul_gflops_one_core
    );
    println!(
        "  training rate      {:>9.1} GFLOP/s    (counted from the batch shapes)",
        r.train_gflops
    );
    println!(
        "  MFU                {:>9.1} %          (training rate / matmul rate on every core)",
        100.0 * r.mfu
    );
    println!(
        "  training ceiling   {:>9.0} scenes/s   (these batches' FLOPs at the matmul rate)",
        r.train_scenes_per_s / r.mfu
    );
}

fn bench_scene(path: &std::path::Path, repeats: usize, json: bool) -> Result<(), Failure> {
    let source = super::source_name(path);
    let scene = consor_scene::parse_named_scene(&super::read_input(path)?, &source)
        .map_err(crate::bad_input)?;
    // The default of `consor arrange` and `consor serve`, whole: placements, their
    // explanations and the receptacles' rules.
    let placer = consor_service::Placer::load(
        &consor_service::ModelChoice::evidence(),
        true,
        consor_service::Limits::default(),
    )
    .map_err(super::models::service_failure)?;
    let time = || -> Result<f64, Failure> {
        let t = std::time::Instant::now();
        placer
            .arrange(&scene, None)
            .map_err(super::models::service_failure)?;
        Ok(t.elapsed().as_secs_f64() * 1e3)
    };
    let first_ms = time()?;
    let mut times = (0..repeats.max(1))
        .map(|_| time())
        .collect::<Result<Vec<_>, _>>()?;
    times.sort_by(f64::total_cmp);
    let pct = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
    let (p50_ms, p99_ms) = (pct(0.5), pct(0.99));
    let cold = from_process_start(path)?;
    let embedding = placer.vocabulary().model();
    if json {
        let v = serde_json::json!({
            "method": placer.method(),
            "embedding": embedding.name(),
            "objects": scene.objects().len(),
            "receptacles": scene.receptacles().len(),
            "first_ms": first_ms,
            "p50_ms": p50_ms,
            "p99_ms": p99_ms,
            "repeats": times.len(),
            "process_p50_ms": cold,
        });
        println!("{v}");
        return Ok(());
    }
    println!(
        "arranging {source} ({} objects, {} on the table, {} receptacles) with {}:",
        scene.objects().len(),
        scene.table().len(),
        scene.receptacles().len(),
        placer.method()
    );
    println!(
        "  from process start              {cold:8.1} ms   (a fresh `consor arrange`, \
         median of {COLD_RUNS}, names from the name cache when it holds them; goal ≤ 300 ms \
         for 15 objects whose names were seen before)"
    );
    println!("  first arrangement in-process    {first_ms:8.2} ms");
    println!("  arrangement p50 (names cached)  {p50_ms:8.2} ms");
    println!(
        "  arrangement p99 (names cached)  {p99_ms:8.2} ms   (goal ≤ 20 ms; {} arrangements)",
        times.len()
    );
    Ok(())
}

/// Fresh `consor arrange` processes timed by [`from_process_start`].
const COLD_RUNS: usize = 5;

/// The median wall time of a fresh `consor arrange SCENE` (this binary, the process's
/// embedding), from its start to its exit: what a person who runs it waits.
fn from_process_start(path: &std::path::Path) -> Result<f64, Failure> {
    let exe = std::env::current_exe()?;
    let mut times = Vec::with_capacity(COLD_RUNS);
    for _ in 0..COLD_RUNS {
        let t = std::time::Instant::now();
        let out = std::process::Command::new(&exe)
            .arg("arrange")
            .arg(path)
            .output()?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        if !out.status.success() {
            return Err(Failure::Other(anyhow::anyhow!(
                "consor arrange {}: {}",
                path.display(),
                String::from_utf8_lossy(&out.stderr).trim()
            )));
        }
    }
    times.sort_by(f64::total_cmp);
    Ok(times[COLD_RUNS / 2])
}

/// `consor bench --names`: each embedding's speed on new and known names, beside the
/// FLOP-bound limit at this machine's matmul rate and beside sentence-transformers on
/// the same names (when `CONSOR_BENCH_PYTHON`, default `python3`, has it).
fn bench_names(json: bool) -> Result<(), Failure> {
    use consor_knowledge::open::EmbeddingModel;
    const NAMES: usize = 200;
    let rate = consor_model::bench::matmul_rate();
    let mut rows = Vec::new();
    for model in EmbeddingModel::ALL {
        let r = match consor_knowledge::open::bench_names(model, NAMES) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("{model}: not timed: {e}");
                continue;
            }
        };
        let limit_ms = r.name_flops / (rate * 1e9) * 1e3;
        let torch = torch_names(model, NAMES);
        rows.push(serde_json::json!({
            "embedding": model.name(),
            "load_ms": r.load_ms,
            "new_name_p50_ms": r.new_name_p50_ms,
            "new_name_p99_ms": r.new_name_p99_ms,
            "known_name_p50_us": r.known_name_p50_us,
            "new_names": r.new_names,
            "name_tokens": r.name_tokens,
            "name_mflop": r.name_flops / 1e6,
            "flop_bound_ms": limit_ms,
            "sentence_transformers": torch.as_ref().ok(),
            "sentence_transformers_missing": torch.as_ref().err(),
        }));
        if json {
            continue;
        }
        println!(
            "{model}, {} new names one at a time ({} tokens, {:.0} MFLOP a pass):",
            r.new_names,
            r.name_tokens,
            r.name_flops / 1e6
        );
        println!(
            "  load (model, WordNet, known objects)  {:8.1} ms",
            r.load_ms
        );
        let goal = match model {
            EmbeddingModel::MpNet => "goal ≤ 30 ms",
            EmbeddingModel::MiniLm => "goal ≤ 5 ms",
        };
        println!(
            "  new name p50                          {:8.2} ms   ({goal}; FLOP-bound {limit_ms:.2} ms at {rate:.0} GFLOP/s)",
            r.new_name_p50_ms
        );
        println!(
            "  new name p99                          {:8.2} ms",
            r.new_name_p99_ms
        );
        println!(
            "  known name p50                        {:8.1} µs   (goal ≤ 10 µs)",
            r.known_name_p50_us
        );
        match &torch {
            Ok(t) => {
                let p50 = t["p50_ms"].as_f64().unwrap_or(f64::NAN);
                println!(
                    "  sentence-transformers p50             {p50:8.2} ms   (torch {}, {} threads; consor takes {:.2}× its time)",
                    t["torch"].as_str().unwrap_or("?"),
                    t["threads"],
                    r.new_name_p50_ms / p50
                );
            }
            Err(why) => println!("  sentence-transformers                 not timed: {why}"),
        }
    }
    if json {
        println!(
            "{}",
            serde_json::json!({"matmul_gflops": rate, "embeddings": rows})
        );
    }
    Ok(())
}

/// sentence-transformers' p50/p99 on the bench's names with `model`'s own files
/// (`scripts/bench_torch_names.py`), or why it was not timed.
fn torch_names(
    model: consor_knowledge::open::EmbeddingModel,
    names: usize,
) -> Result<serde_json::Value, String> {
    use consor_knowledge::open::EmbeddingModel;
    use std::io::Write;
    let dir = match model {
        EmbeddingModel::MiniLm => std::path::PathBuf::from("models/minilm"),
        EmbeddingModel::MpNet => consor_knowledge::open::mpnet_dir().ok_or("no cache folder")?,
    };
    let python = std::env::var("CONSOR_BENCH_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = std::path::Path::new("scripts/bench_torch_names.py");
    if !script.exists() {
        return Err("scripts/bench_torch_names.py is not here (run from the repository)".into());
    }
    let mut child = std::process::Command::new(&python)
        .arg(script)
        .arg(&dir)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .map_err(|e| format!("{python}: {e}"))?;
    let texts = consor_knowledge::open::bench_name_texts(names);
    if let Some(mut stdin) = child.stdin.take() {
        stdin
            .write_all(serde_json::to_string(&texts).unwrap_or_default().as_bytes())
            .map_err(|e| e.to_string())?;
    }
    let out = child.wait_with_output().map_err(|e| e.to_string())?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let last = err.lines().last().unwrap_or("failed").to_string();
        return Err(format!(
            "{python} scripts/bench_torch_names.py: {last} (set CONSOR_BENCH_PYTHON to a python with sentence-transformers)"
        ));
    }
    serde_json::from_slice(&out.stdout).map_err(|e| e.to_string())
}
