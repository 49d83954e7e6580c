//! Training (docs/spec.md §6): batches bucketed by length, Adam, validation success rate after
//! every epoch, the best checkpoint kept, early stopping, and resumption from the last
//! finished epoch with the optimizer state.
//!
//! A run folder holds `config.json`, `last.ckpt`, `best.ckpt`, `optimizer.bpk`,
//! `state.json` and `log.csv` (one row per epoch). Every file is written atomically
//! after each epoch, so an interruption loses at most the epoch in progress.

use crate::batch::{collate, goal_one_hot};
use crate::config::TrainConfig;
use crate::encoding::{encode_labelled, token_dim, Draws, EncodedScene, LabelledScene};
use crate::loss::objective;
use crate::model::Model;
use crate::network::{ConsorNet, DropoutMasks};
use crate::run::{epoch_generators, io, EpochLog, RunFiles, RunningLoss};
use crate::ModelError;
use burn::optim::{AdamConfig, GradientsAccumulator, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use consor_dataset::Example;
use consor_knowledge::Knowledge;
use consor_scene::{scene_edit_distance, Schema};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::path::Path;
use std::time::Instant;

/// Progress of training, for a progress bar.
#[derive(Debug, Clone, Copy)]
pub enum TrainEvent {
    /// A batch finished.
    Batch {
        /// Epoch (1-based).
        epoch: usize,
        /// Batches done in this epoch.
        done: usize,
        /// Batches in the epoch.
        total: usize,
        /// Mean loss so far in this epoch.
        loss: f64,
        /// Training scenes per second so far in this epoch.
        scenes_per_s: f64,
    },
    /// Validation is running.
    Validating {
        /// Epoch (1-based).
        epoch: usize,
    },
    /// An epoch finished.
    Epoch(EpochRecord),
}

/// One row of `log.csv`.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct EpochRecord {
    /// Epoch (1-based).
    pub epoch: usize,
    /// Mean training loss.
    pub train_loss: f64,
    /// Validation success rate.
    pub val_success_rate: f64,
    /// Learning rate used.
    pub learning_rate: f64,
    /// Training scenes per second.
    pub scenes_per_s: f64,
    /// Seconds for the epoch, validation included.
    pub seconds: f64,
}

type RunState = crate::run::RunState<EpochRecord>;

/// How a run ended.
pub type TrainSummary = crate::run::RunSummary<EpochRecord>;

/// Encodes examples with goal labels; `training` draws random identity codes (see
/// [`crate::encoding::InputSpec`]), else the fixed ones inference uses.
pub fn encode_examples(
    knowledge: &Knowledge,
    examples: &[Example],
    config: &TrainConfig,
    training: bool,
) -> Vec<LabelledScene> {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut code_rng = ChaCha8Rng::seed_from_u64(config.seed ^ 0xC0DE);
    examples
        .iter()
        .map(|e| {
            let draws = if training {
                Draws::Training {
                    shuffle: &mut rng,
                    codes: &mut code_rng,
                }
            } else {
                Draws::Shuffle(&mut rng)
            };
            encode_labelled(knowledge, &e.initial, &e.goal, config.model.input(), draws)
        })
        .collect()
}

/// A fresh partial scene of the same goal: `e.edit_distance` random objects on the
/// table, container ids permuted at random (the goal relabelled alike).
pub fn augmented(e: &Example, rng: &mut ChaCha8Rng) -> Example {
    use consor_scene::Scene;
    let k = e.goal.num_containers();
    let mut perm: Vec<usize> = (0..k).collect();
    perm.shuffle(rng);
    let mut goal_containers = vec![Vec::new(); k];
    for (i, c) in e.goal.containers().iter().enumerate() {
        goal_containers[perm[i]] = c.clone();
    }
    // Draw the moved objects as (container, position) slots.
    let mut slots: Vec<(usize, usize)> = goal_containers
        .iter()
        .enumerate()
        .flat_map(|(c, objs)| (0..objs.len()).map(move |i| (c, i)))
        .collect();
    slots.shuffle(rng);
    let mut moved = slots[..e.edit_distance.min(slots.len())].to_vec();
    moved.sort_unstable_by(|a, b| b.cmp(a));
    let mut containers = goal_containers.clone();
    let mut table = Vec::with_capacity(moved.len());
    for (c, i) in moved {
        table.push(containers[c].remove(i));
    }
    table.shuffle(rng);
    let objects = e.goal.objects().to_vec();
    let goal =
        Scene::with_objects(objects.clone(), goal_containers, Vec::new()).expect("relabelled goal");
    let initial =
        Scene::with_objects(objects, containers, table).expect("objects moved to the table");
    Example {
        initial,
        goal,
        ..e.clone()
    }
}

/// Success rate of `model` on encoded examples (placements vs goals).
pub fn success_rate(model: &Model, encoded: &[LabelledScene], examples: &[Example]) -> f64 {
    // The labels only ordered the published order's tokens; the model reads the input.
    let refs: Vec<&EncodedScene> = encoded.iter().map(|s| &s.input).collect();
    let choices = model.choose(&refs, crate::model::INFERENCE_BATCH);
    let ok = examples
        .iter()
        .zip(&choices)
        .filter(|(e, c)| {
            let targets: Vec<usize> = c.iter().map(|c| c.container).collect();
            e.initial
                .place_table_objects(&targets)
                .ok()
                .and_then(|p| scene_edit_distance(&p, &e.goal))
                == Some(0)
        })
        .count();
    ok as f64 / examples.len().max(1) as f64
}

/// Batches of example indices of similar length, in a seeded random order.
pub fn bucketed_batches(lengths: &[usize], batch: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<usize>> {
    let mut idx: Vec<usize> = (0..lengths.len()).collect();
    idx.shuffle(rng);
    for window in idx.chunks_mut(batch * 32) {
        window.sort_by_key(|&i| lengths[i]);
    }
    let mut batches: Vec<Vec<usize>> = idx.chunks(batch).map(<[usize]>::to_vec).collect();
    batches.shuffle(rng);
    batches
}

fn lr_at(config: &TrainConfig, epoch: usize) -> f64 {
    if !config.cosine_decay || config.epochs <= 1 {
        return config.learning_rate;
    }
    let t = (epoch - 1) as f64 / (config.epochs - 1) as f64;
    let floor = 0.05;
    config.learning_rate * (floor + (1.0 - floor) * 0.5 * (1.0 + (std::f64::consts::PI * t).cos()))
}

/// The examples of the schemas `config` trains (all of them, borrowed, when it trains
/// every schema).
fn of_trained_schemas<'e>(set: &'e [Example], config: &TrainConfig) -> Cow<'e, [Example]> {
    if Schema::ALL.iter().all(|s| config.schemas.contains(s)) {
        Cow::Borrowed(set)
    } else {
        Cow::Owned(
            set.iter()
                .filter(|e| config.schemas.contains(&e.schema))
                .cloned()
                .collect(),
        )
    }
}

/// Trains a model into `run_dir`; with `resume`, continues the run found there.
pub fn train(
    knowledge: &Knowledge,
    train_set: &[Example],
    val_set: &[Example],
    config: &TrainConfig,
    run_dir: &Path,
    resume: bool,
    progress: &mut dyn FnMut(TrainEvent),
) -> Result<TrainSummary, ModelError> {
    config.model.validate()?;
    let (train_set, val_set) = (
        of_trained_schemas(train_set, config),
        of_trained_schemas(val_set, config),
    );
    let (train_set, val_set) = (&train_set[..], &val_set[..]);
    if train_set.is_empty() || val_set.is_empty() {
        return Err(ModelError::NoExamples {
            schemas: config
                .schemas
                .iter()
                .map(|s| s.name())
                .collect::<Vec<_>>()
                .join(","),
        });
    }
    std::fs::create_dir_all(run_dir).map_err(io(run_dir))?;
    let files = RunFiles::new(run_dir);
    let device = crate::cpu_device().autodiff();
    let infer_device = crate::cpu_device();

    // Patience only decides when to stop, so a resumed run may change it.
    let unchanged = |stored| {
        let saved = TrainConfig::from_stored(stored)?;
        Ok(TrainConfig {
            patience: config.patience,
            ..saved
        } == *config)
    };
    let (mut net, mut optim, mut state) =
        match files.open(run_dir, resume, config, unchanged, "--patience")? {
            Some((state, optim)) => (Model::load(&files.last, &device)?.net, optim, state),
            None => {
                device.seed(config.seed);
                let net = ConsorNet::new(
                    &config.model,
                    token_dim(knowledge, &config.model.input()),
                    &device,
                );
                (net, AdamConfig::new().init(), RunState::new())
            }
        };

    let encoded = encode_examples(knowledge, train_set, config, true);
    let val_encoded = encode_examples(knowledge, val_set, config, false);
    let provenance = |epoch: usize| {
        format!(
            "consor train: {} train / {} val examples, loss {:?}, epoch {epoch}, seed {}",
            train_set.len(),
            val_set.len(),
            config.loss,
            config.seed
        )
    };
    while let Some(epoch) = state.next_epoch(config.epochs, config.patience) {
        let started = Instant::now();
        let (mut rng, mut arng) = epoch_generators(config.seed, epoch, &device);
        let fresh;
        let encoded: &[LabelledScene] = if config.augment && epoch > 1 {
            let examples: Vec<Example> =
                train_set.iter().map(|e| augmented(e, &mut arng)).collect();
            fresh = encode_examples(knowledge, &examples, config, true);
            &fresh
        } else {
            &encoded
        };
        let lengths: Vec<usize> = encoded.iter().map(|s| s.input.len()).collect();
        let batches = bucketed_batches(&lengths, config.batch_size, &mut rng);
        let lr = lr_at(config, epoch);
        let mut running = RunningLoss::default();
        for (i, b) in batches.iter().enumerate() {
            let scenes_b: Vec<&LabelledScene> = b.iter().map(|&j| &encoded[j]).collect();
            let mask_seed = config.seed ^ ((epoch as u64) << 40) ^ ((i as u64) << 8);
            let (stepped, step) =
                train_step(config, net, &mut optim, lr, &scenes_b, &device, mask_seed);
            net = stepped;
            running.add(step.loss, b.len());
            progress(TrainEvent::Batch {
                epoch,
                done: i + 1,
                total: batches.len(),
                loss: running.mean(),
                scenes_per_s: running.scenes as f64 / started.elapsed().as_secs_f64(),
            });
        }
        let train_seconds = started.elapsed().as_secs_f64();
        progress(TrainEvent::Validating { epoch });
        let model = Model::new(
            config.model.clone(),
            net.valid(),
            infer_device.clone(),
            provenance(epoch),
        );
        let val = success_rate(&model, &val_encoded, val_set);
        let record = EpochRecord {
            epoch,
            train_loss: running.mean(),
            val_success_rate: val,
            learning_rate: lr,
            scenes_per_s: running.scenes as f64 / train_seconds,
            seconds: started.elapsed().as_secs_f64(),
        };
        files.finish_epoch(&mut state, epoch, val, record, &optim, |p| model.save(p))?;
        progress(TrainEvent::Epoch(record));
    }
    Ok(files.summary(state, config.epochs, config.patience))
}

/// Each training batch is split into this many shards, run on threads at once, their
/// gradients summed into one step. Fixed, so a run repeats on any number of cores.
pub const TRAIN_SHARDS: usize = 2;

/// What one optimizer step did.
#[derive(Debug, Clone)]
pub struct StepReport {
    /// The batch's loss (the shards' losses weighted by their share).
    pub loss: f64,
    /// `[scenes, tokens, containers]` of each shard's padded batch.
    pub shapes: Vec<[usize; 3]>,
}

/// One optimizer step on `scenes`: [`TRAIN_SHARDS`] shards, each forward and backward
/// on its own thread (relational networks; the plain encoder's dropout is burn's, whose
/// generator the threads would race for, so its shards run one after the other), each
/// shard's loss weighted by its share of the batch (table objects for the prototype
/// loss, scenes otherwise) so that the summed gradient is the whole batch's.
#[allow(clippy::too_many_arguments)]
pub fn train_step(
    config: &TrainConfig,
    net: ConsorNet,
    optim: &mut ModuleOptimizer,
    learning_rate: f64,
    scenes: &[&LabelledScene],
    device: &Device,
    mask_seed: u64,
) -> (ConsorNet, StepReport) {
    let per_shard = scenes.len().div_ceil(TRAIN_SHARDS).max(1);
    let shards: Vec<&[&LabelledScene]> = scenes.chunks(per_shard).collect();
    let share = |shard: &[&LabelledScene]| -> f64 {
        let count = |s: &[&LabelledScene]| -> usize {
            match config.loss {
                crate::config::LossKind::Prototype => {
                    s.iter().map(|e| e.input.table_tokens.len()).sum()
                }
                _ => s.len(),
            }
        };
        count(shard) as f64 / count(scenes).max(1) as f64
    };
    let run = |(s, shard): (usize, &&[&LabelledScene])| {
        // Each shard differentiates its own leaves of the same parameters (same ids):
        // burn's autodiff graphs deadlock when two threads run backward and forward
        // passes through shared leaves.
        let net = net.clone().fork(device);
        let inputs: Vec<&EncodedScene> = shard.iter().map(|s| &s.input).collect();
        let batch = collate(&inputs, device);
        let [_, n, _] = batch.features.dims();
        let goal = goal_one_hot(shard, n, batch.container_valid.dims()[1], device);
        let mut masks = DropoutMasks::new(config.model.dropout, mask_seed ^ s as u64);
        let emb = net.forward(
            batch.features.clone(),
            batch.pad.clone(),
            batch.relations.clone(),
            Some(&mut masks),
        );
        let loss = objective(config, &emb, &batch, goal) * share(shard);
        let value = f64::from(loss.clone().into_scalar::<f32>());
        let [b, n, _] = batch.features.dims();
        let k = batch.container_valid.dims()[1];
        let grads = GradientsParams::from_grads(loss.backward(), &net);
        (value, [b, n, k], grads)
    };
    let results: Vec<(f64, [usize; 3], GradientsParams)> = if config.model.relations {
        shards.par_iter().enumerate().map(run).collect()
    } else {
        shards.iter().enumerate().map(run).collect()
    };
    let mut accumulator = GradientsAccumulator::<ConsorNet>::new();
    let mut report = StepReport {
        loss: 0.0,
        shapes: Vec::new(),
    };
    for (value, shape, grads) in results {
        report.loss += value;
        report.shapes.push(shape);
        accumulator.accumulate(&net, grads);
    }
    let net = optim.step(learning_rate, net, accumulator.grads());
    (net, report)
}

impl std::fmt::Display for EpochRecord {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(
            f,
            "epoch {:>3}: loss {:.4}, val success {:.2} %, lr {:.1e}, {:.0} scenes/s, {:.0} s",
            self.epoch,
            self.train_loss,
            100.0 * self.val_success_rate,
            self.learning_rate,
            self.scenes_per_s,
            self.seconds
        )
    }
}

impl EpochLog for EpochRecord {
    const CSV_HEADER: &'static str =
        "epoch,train_loss,val_success_rate,learning_rate,scenes_per_s,seconds";

    fn csv_row(&self) -> String {
        format!(
            "{},{:.6},{:.6},{:.6e},{:.1},{:.1}",
            self.epoch,
            self.train_loss,
            self.val_success_rate,
            self.learning_rate,
            self.scenes_per_s,
            self.seconds
        )
    }
}
