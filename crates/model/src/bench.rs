//! `consor bench`: training throughput, placement latency, evaluation throughput and
//! model FLOPs utilisation against a large matrix multiply on the same backend, all
//! measured in one run.

use crate::config::TrainConfig;
use crate::encoding::LabelledScene;
use crate::model::{Model, ModelMethod};
use crate::network::ConsorNet;
use crate::train::{bucketed_batches, encode_examples, train_step};
use crate::ModelError;
use burn::optim::AdamConfig;
use burn::prelude::*;
use consor_dataset::Example;
use consor_knowledge::Knowledge;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// What `consor bench --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Training scenes per second (batch 64, bucketed by length).
    pub train_scenes_per_s: f64,
    /// Median latency of arranging one scene (sequential placement, the default),
    /// milliseconds.
    pub place_p50_ms: f64,
    /// 99th percentile of that latency.
    pub place_p99_ms: f64,
    /// Scenes per second of batched evaluation (encoding, network, placement).
    pub eval_scenes_per_s: f64,
    /// GFLOP/s of 1024³ f32 matrix multiplies on the same backend, one per core at
    /// once (the machine's practical limit).
    pub matmul_gflops: f64,
    /// The same on one core.
    pub matmul_gflops_one_core: f64,
    /// Achieved training FLOP rate / `matmul_gflops` (both cores).
    pub mfu: f64,
    /// Training GFLOP/s achieved (FLOPs counted from the batch shapes).
    pub train_gflops: f64,
    /// The same with every object placed at once from the initial scene (the paper's
    /// procedure).
    pub one_shot_place_p50_ms: f64,
    /// 99th percentile of the one-shot latency.
    pub one_shot_place_p99_ms: f64,
    /// Batched one-shot evaluation, scenes per second.
    pub one_shot_eval_scenes_per_s: f64,
    /// Scenes in the latency measurement.
    pub place_scenes: usize,
    /// Threads the data-parallel parts ran on (one per core).
    pub cores: usize,
    /// Sequential placement of large scenes (two containers, everything else on the
    /// table: the most rounds), by object count.
    pub large_scenes: Vec<LargeScene>,
}

/// The time to arrange one large scene.
#[derive(Debug, Clone, Serialize)]
pub struct LargeScene {
    /// Objects in the scene.
    pub objects: usize,
    /// Of which on the table.
    pub table: usize,
    /// Milliseconds to arrange it (median of three).
    pub ms: f64,
    /// Network passes (rounds of sequential placement) it took.
    pub rounds: usize,
}

/// Object counts of the large-scene measurement (each twice the one before, so the
/// ratio of times shows the growth: 4 for quadratic, 8 for cubic).
pub const LARGE_SCENE_SIZES: [usize; 4] = [50, 100, 200, 400];

/// Arranges seeded scenes of `sizes` objects (two containers holding one object each,
/// the rest on the table), categories drawn from the known objects.
pub fn bench_large(
    model: &Model,
    knowledge: &Knowledge,
    sizes: &[usize],
) -> Result<Vec<LargeScene>, ModelError> {
    let mut rng = ChaCha8Rng::seed_from_u64(400);
    let pool = knowledge.split(consor_knowledge::Split::Seen);
    sizes
        .iter()
        .map(|&n| {
            let mut draw = || pool[rand::Rng::gen_range(&mut rng, 0..pool.len())];
            let containers = vec![vec![draw()], vec![draw()]];
            let table: Vec<_> = (2..n.max(3)).map(|_| draw()).collect();
            let scene = consor_scene::Scene::new(containers, table)?;
            let mut times = Vec::new();
            let mut rounds = 0;
            for _ in 0..3 {
                let t = Instant::now();
                rounds = model.arrange(knowledge, &scene)?.rounds;
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
            times.sort_by(f64::total_cmp);
            Ok(LargeScene {
                objects: scene.objects().len(),
                table: scene.table().len(),
                ms: times[1],
                rounds,
            })
        })
        .collect()
}

/// Forward FLOPs of the network on a `[b, n]` batch (multiply-adds count 2).
pub fn forward_flops(
    config: &crate::config::ModelConfig,
    token_dim: usize,
    b: usize,
    n: usize,
    k: usize,
) -> f64 {
    let (b, n, k) = (b as f64, n as f64, k as f64);
    let d = config.d_model as f64;
    let ff = config.d_ff as f64;
    let e = config.d_embedding as f64;
    let input = if config.d_model != token_dim {
        2.0 * b * n * token_dim as f64 * d
    } else {
        0.0
    };
    // Relational layers add the per-head bias of every token pair.
    let relation_bias = if config.relations {
        2.0 * b * n * n * crate::encoding::RELATION_DIM as f64 * config.n_heads as f64
    } else {
        0.0
    };
    let per_layer = 4.0 * 2.0 * b * n * d * d
        + 2.0 * 2.0 * b * n * n * d
        + 2.0 * 2.0 * b * n * d * ff
        + relation_bias;
    let head = 2.0 * b * n * d * e;
    let placement = 2.0 * 2.0 * b * n * k * e;
    input + config.n_layers as f64 * per_layer + head + placement
}

/// GFLOP/s of 1024³ f32 matrix multiplies on every core at once, the machine's rate
/// that `consor bench` measures.
pub fn matmul_rate() -> f64 {
    matmul_gflops(&crate::cpu_device(), rayon::current_num_threads())
}

/// GFLOP/s of 1024³ f32 matrix multiplies on `threads` threads at once (each its own
/// product, as the training shards run).
fn matmul_gflops(device: &Device, threads: usize) -> f64 {
    let n = 1024;
    let reps = 5;
    let one = || {
        let a = Tensor::<2>::random([n, n], burn::tensor::Distribution::Default, device);
        let b = Tensor::<2>::random([n, n], burn::tensor::Distribution::Default, device);
        let _ = a.clone().matmul(b.clone()).into_data(); // warm-up
        for _ in 0..reps {
            let _ = a.clone().matmul(b.clone()).into_data();
        }
    };
    let t = Instant::now();
    (0..threads).into_par_iter().for_each(|_| one());
    2.0 * (n as f64).powi(3) * ((reps + 1) * threads) as f64 / t.elapsed().as_secs_f64() / 1e9
}

/// Runs every measurement; `train_batches` batches of training, `place_scenes` single
/// scenes, and the test examples for evaluation throughput.
pub fn bench(
    knowledge: &Knowledge,
    config: &TrainConfig,
    train_set: &[Example],
    test_set: &[Example],
    train_batches: usize,
    place_scenes: usize,
    trained: Option<&Model>,
) -> Result<BenchReport, ModelError> {
    let cpu = crate::cpu_device();
    let matmul_one_core = matmul_gflops(&cpu, 1);
    let matmul = matmul_gflops(&cpu, rayon::current_num_threads());

    // Training: real scenes, batch 64, bucketed by length, the real loss and Adam.
    let device = cpu.clone().autodiff();
    device.seed(config.seed);
    let token_dim = crate::encoding::token_dim(knowledge, &config.model.input());
    let mut net = ConsorNet::new(&config.model, token_dim, &device);
    let mut optim = AdamConfig::new().init();
    let encoded = encode_examples(knowledge, train_set, config, true);
    let lengths: Vec<usize> = encoded.iter().map(|s| s.input.len()).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let batches = bucketed_batches(&lengths, config.batch_size, &mut rng);
    let warmup = 3.min(batches.len());
    let (mut scenes, mut flops) = (0usize, 0.0);
    let mut started = Instant::now();
    for (i, b) in batches
        .iter()
        .cycle()
        .take(train_batches + warmup)
        .enumerate()
    {
        if i == warmup {
            started = Instant::now();
            scenes = 0;
            flops = 0.0;
        }
        let refs: Vec<&LabelledScene> = b.iter().map(|&j| &encoded[j]).collect();
        let (stepped, step) = train_step(
            config,
            net,
            &mut optim,
            config.learning_rate,
            &refs,
            &device,
            config.seed ^ i as u64,
        );
        net = stepped;
        for [bb, n, k] in step.shapes {
            scenes += bb;
            // Backward costs about twice the forward pass.
            flops += 3.0 * forward_flops(&config.model, token_dim, bb, n, k);
        }
    }
    let train_s = started.elapsed().as_secs_f64();
    let train_scenes_per_s = scenes as f64 / train_s;
    let train_gflops = flops / train_s / 1e9;

    // Inference with a trained model when given: sequential placement places the sure
    // objects of a round together, so its cost depends on the weights. Otherwise the
    // trained-for-a-moment network (one-shot cost does not depend on them).
    let mut model = match trained {
        Some(m) => Model::new(
            m.config.clone(),
            m.net.clone(),
            m.device.clone(),
            m.provenance.clone(),
        ),
        None => Model::new(config.model.clone(), net.valid(), cpu, "bench".into()),
    };
    let mut measure = |sequential: bool| -> Result<(f64, f64, f64, usize), ModelError> {
        model.sequential = sequential;
        let mut latencies = Vec::with_capacity(place_scenes);
        for e in test_set.iter().cycle().take(place_scenes + 20) {
            let t = Instant::now();
            model.arrange(knowledge, &e.initial)?;
            latencies.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let mut latencies: Vec<f64> = latencies.split_off(20.min(latencies.len()));
        latencies.sort_by(f64::total_cmp);
        let pct = |p: f64| latencies[((latencies.len() as f64 - 1.0) * p).round() as usize];
        let method = ModelMethod {
            model: &model,
            knowledge,
            order: config.model.token_order,
            name: "consor-benchmark".into(),
        };
        method.predict(&test_set[..test_set.len().min(256)])?;
        let t = Instant::now();
        method.predict(test_set)?;
        let eval = test_set.len() as f64 / t.elapsed().as_secs_f64();
        Ok((pct(0.5), pct(0.99), eval, latencies.len()))
    };
    let (p50, p99, eval_scenes_per_s, n) = measure(true)?;
    let (one_p50, one_p99, one_eval, _) = measure(false)?;
    model.sequential = true;
    let large_scenes = bench_large(&model, knowledge, &LARGE_SCENE_SIZES)?;

    Ok(BenchReport {
        train_scenes_per_s,
        place_p50_ms: p50,
        place_p99_ms: p99,
        eval_scenes_per_s,
        one_shot_place_p50_ms: one_p50,
        one_shot_place_p99_ms: one_p99,
        one_shot_eval_scenes_per_s: one_eval,
        matmul_gflops: matmul,
        matmul_gflops_one_core: matmul_one_core,
        mfu: train_gflops / matmul,
        train_gflops,
        place_scenes: n,
        cores: rayon::current_num_threads(),
        large_scenes,
    })
}
