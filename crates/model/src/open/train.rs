//! Training of the open model on broad-vocabulary synthetic scenes: Adam, validation
//! accuracy on held-apart synthetic scenes after every epoch, the best checkpoint kept,
//! early stopping, resumption from the last finished epoch with the optimizer state,
//! and a softmax temperature fitted on the validation scenes at the end.
//!
//! A run folder holds `config.json`, `last.ckpt`, `best.ckpt`, `optimizer.bpk`,
//! `state.json` and `log.csv`, each written atomically after every epoch.
//!
//! Augmentation as in the benchmark training: from the second epoch on, each scene's
//! objects are split anew between receptacles and table (the rule unchanged).

use super::encoding::{OpenEncoded, OpenEncoder};
use super::network::{collate, loss, OpenNet, OpenNetConfig};
use super::OpenModel;
use crate::run::{epoch_generators, io, EpochLog, RunFiles, RunSummary, RunningLoss};
use crate::ModelError;
use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use consor_dataset::{generate_open, OpenConfig, OpenScene};
use consor_knowledge::Lexicon;
use consor_scene::{NamedScene, Receptacle};
use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Settings of a training run. The defaults are the shipped model's: scenes and epochs
/// were chosen on household-dev (the development set): 4,000 scenes for 8 epochs
/// scored 81.9 % macro (seed 7) and 82.8 % (seed 8); 8,000 scenes for 12 epochs 77.0 %
/// (seed 7): longer training on synthetic scenes fits them better (validation 85.5 %
/// vs 83.1 %) and real homes worse.
#[derive(Config, Debug, PartialEq)]
pub struct OpenTrainConfig {
    /// Seed of the scenes, the initialisation and the batches.
    #[config(default = 7)]
    pub seed: u64,
    /// Training scenes.
    #[config(default = 4000)]
    pub scenes: usize,
    /// Validation scenes (generated with the training ones, kept apart).
    #[config(default = 400)]
    pub val_scenes: usize,
    /// Most epochs.
    #[config(default = 8)]
    pub epochs: usize,
    /// Scenes per batch.
    #[config(default = 32)]
    pub batch_size: usize,
    /// Adam learning rate.
    #[config(default = 1e-3)]
    pub learning_rate: f64,
    /// Stop after this many epochs without a better validation accuracy.
    #[config(default = 4)]
    pub patience: usize,
    /// The network.
    #[config(default = "OpenNetConfig::new()")]
    pub net: OpenNetConfig,
}

impl Default for OpenTrainConfig {
    fn default() -> Self {
        OpenTrainConfig::new()
    }
}

/// One row of `log.csv`.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct OpenEpochRecord {
    /// Epoch (1-based).
    pub epoch: usize,
    /// Mean training loss.
    pub train_loss: f64,
    /// Validation accuracy (macro over scenes).
    pub val_accuracy: f64,
    /// Seconds for the epoch, encoding and validation included.
    pub seconds: f64,
}

/// Progress of training.
#[derive(Debug, Clone, Copy)]
pub enum OpenTrainEvent {
    /// Preparing the data: `done` of `total` in the named stage.
    Preparing {
        /// What is being done.
        stage: &'static str,
        /// Units done.
        done: usize,
        /// Units in all.
        total: usize,
    },
    /// A batch finished.
    Batch {
        /// Epoch (1-based).
        epoch: usize,
        /// Batches done.
        done: usize,
        /// Batches in the epoch.
        total: usize,
        /// Mean loss so far.
        loss: f64,
    },
    /// An epoch finished.
    Epoch(OpenEpochRecord),
}

type RunState = crate::run::RunState<OpenEpochRecord>;

/// How a run ended.
#[derive(Debug, Clone)]
pub struct OpenTrainSummary {
    /// The epochs, the best validation accuracy and its calibrated checkpoint.
    pub run: RunSummary<OpenEpochRecord>,
    /// The fitted temperature.
    pub temperature: f64,
    /// Validation accuracy of the best checkpoint per rule.
    pub per_rule: Vec<(&'static str, f64)>,
}

/// The scene's objects split anew between receptacles and table; scenes with several
/// right receptacles for an object (Housekeep) stay as they are.
pub fn resplit(s: &OpenScene, rng: &mut ChaCha8Rng) -> OpenScene {
    if s.answers.iter().any(|a| a.len() != 1) {
        return s.clone();
    }
    let receptacles = s.scene.receptacles();
    let mut members: Vec<Vec<String>> = receptacles.iter().map(|r| r.objects.clone()).collect();
    let had_placed: Vec<bool> = members.iter().map(|m| !m.is_empty()).collect();
    for (o, a) in s.scene.table().iter().zip(&s.answers) {
        members[a[0]].push(o.clone());
    }
    let placed = receptacles.iter().map(|r| r.objects.len()).sum::<usize>();
    let share_on_table = s.answers.len() as f64 / (placed + s.answers.len()).max(1) as f64;
    let mut new_receptacles = Vec::with_capacity(members.len());
    let mut table: Vec<(String, usize)> = Vec::new();
    for (r, mut objs) in members.into_iter().enumerate() {
        objs.shuffle(rng);
        let mut kept = Vec::new();
        for (i, o) in objs.into_iter().enumerate() {
            let must_keep = had_placed[r] && i == 0;
            if !must_keep && (!had_placed[r] || rng.gen_bool(share_on_table)) {
                table.push((o, r));
            } else {
                kept.push(o);
            }
        }
        new_receptacles.push(Receptacle {
            name: receptacles[r].name.clone(),
            objects: kept,
        });
    }
    if table.is_empty() {
        if let Some(r) = new_receptacles.iter().position(|r| r.objects.len() >= 2) {
            let o = new_receptacles[r].objects.pop().unwrap_or_default();
            table.push((o, r));
        } else {
            return s.clone();
        }
    }
    table.shuffle(rng);
    let answers = table.iter().map(|(_, r)| vec![*r]).collect();
    match NamedScene::new(new_receptacles, table.into_iter().map(|(o, _)| o).collect()) {
        Ok(scene) => OpenScene {
            scene,
            answers,
            ..s.clone()
        },
        Err(_) => s.clone(),
    }
}

/// Share of table objects put into a right receptacle, averaged over scenes.
pub fn macro_accuracy(model: &OpenModel, encoded: &[OpenEncoded]) -> f64 {
    let refs: Vec<&OpenEncoded> = encoded.iter().collect();
    let placed = model.place(&refs);
    let per: Vec<f64> = encoded
        .iter()
        .zip(&placed)
        .map(|(e, p)| {
            let answers = e.answers.as_ref().expect("validation scenes carry answers");
            let right = p
                .iter()
                .zip(answers)
                .filter(|(p, a)| a.contains(&p.receptacle))
                .count();
            right as f64 / p.len().max(1) as f64
        })
        .collect();
    per.iter().sum::<f64>() / per.len().max(1) as f64
}

/// The run's training and validation scenes (generated together from its seed).
pub fn training_scenes(
    encoder: &OpenEncoder<'_>,
    config: &OpenTrainConfig,
) -> Result<(Vec<OpenScene>, Vec<OpenScene>), ModelError> {
    let mut scenes = generate_open(
        encoder.vocabulary.knowledge(),
        Lexicon::builtin(),
        &OpenConfig {
            seed: config.seed,
            scenes: config.scenes + config.val_scenes,
        },
    )?;
    let val = scenes.split_off(config.scenes);
    Ok((scenes, val))
}

/// Accuracy per rule of the scenes (with their encodings).
fn per_rule(
    model: &OpenModel,
    scenes: &[OpenScene],
    encoded: &[OpenEncoded],
) -> Vec<(&'static str, f64)> {
    consor_dataset::OpenRule::ALL
        .iter()
        .filter_map(|rule| {
            let of: Vec<OpenEncoded> = scenes
                .iter()
                .zip(encoded)
                .filter(|(s, _)| s.rule == *rule)
                .map(|(_, e)| e.clone())
                .collect();
            (!of.is_empty()).then(|| (rule.name(), macro_accuracy(model, &of)))
        })
        .collect()
}

fn encode_all(
    encoder: &OpenEncoder<'_>,
    scenes: &[OpenScene],
    stage: &'static str,
    progress: &mut dyn FnMut(OpenTrainEvent),
) -> Result<Vec<OpenEncoded>, ModelError> {
    let mut out = Vec::with_capacity(scenes.len());
    for (i, s) in scenes.iter().enumerate() {
        out.push(encoder.encode(&s.scene, Some(s.answers.clone()))?);
        if i % 200 == 199 || i + 1 == scenes.len() {
            progress(OpenTrainEvent::Preparing {
                stage,
                done: i + 1,
                total: scenes.len(),
            });
        }
    }
    Ok(out)
}

/// Fits the softmax temperature minimising the validation negative log-likelihood
/// (a grid, then a finer grid around the best).
pub fn fit_temperature(model: &OpenModel, encoded: &[OpenEncoded]) -> f64 {
    let refs: Vec<&OpenEncoded> = encoded.iter().collect();
    let nll = |t: f64| -> f64 {
        let probs = model.probabilities_at(&refs, t);
        let mut sum = 0.0;
        let mut n = 0usize;
        for (e, scene) in encoded.iter().zip(&probs) {
            let answers = e.answers.as_ref().expect("validation scenes carry answers");
            for (row, a) in scene.iter().zip(answers) {
                let p: f64 = a.iter().map(|&r| row[r]).sum();
                sum -= p.max(1e-12).ln();
                n += 1;
            }
        }
        sum / n.max(1) as f64
    };
    let coarse = [0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0];
    let best = coarse
        .iter()
        .copied()
        .min_by(|a, b| nll(*a).total_cmp(&nll(*b)))
        .unwrap_or(1.0);
    (-4..=4)
        .map(|i| best * (1.0 + 0.05 * f64::from(i)))
        .min_by(|a, b| nll(*a).total_cmp(&nll(*b)))
        .unwrap_or(best)
}

/// Refuses settings that cannot train: an invalid network, an embedding of another
/// width than the network reads, no scenes or an empty batch.
fn check_config(encoder: &OpenEncoder<'_>, config: &OpenTrainConfig) -> Result<(), ModelError> {
    config.net.validate()?;
    let embedding = encoder.vocabulary.model();
    if embedding.dim() != config.net.embedding_dim {
        return Err(ModelError::EmbeddingMismatch {
            model_dim: config.net.embedding_dim,
            trained_on: "the network's setting".into(),
            embedding: embedding.name().into(),
            dim: embedding.dim(),
        });
    }
    if config.scenes == 0 || config.val_scenes == 0 || config.batch_size == 0 {
        return Err(crate::ConfigError::NotPositive(
            "the training and validation scenes and the batch size",
        )
        .into());
    }
    Ok(())
}

/// Embeds every name of the scenes once, in large batches (the slow part: one pass of
/// the embedding each).
fn embed_names(
    encoder: &OpenEncoder<'_>,
    train_set: &[OpenScene],
    val_set: &[OpenScene],
    progress: &mut dyn FnMut(OpenTrainEvent),
) -> Result<(), ModelError> {
    let mut names: Vec<&str> = train_set
        .iter()
        .chain(val_set)
        .flat_map(|s| s.scene.objects().iter().map(String::as_str))
        .collect();
    names.sort_unstable();
    names.dedup();
    for (i, chunk) in names.chunks(128).enumerate() {
        encoder.vocabulary.embed(chunk)?;
        progress(OpenTrainEvent::Preparing {
            stage: "embedding names",
            done: ((i + 1) * 128).min(names.len()),
            total: names.len(),
        });
    }
    Ok(())
}

/// Trains into `run_dir`; with `resume`, continues the run found there.
pub fn train_open(
    encoder: &OpenEncoder<'_>,
    config: &OpenTrainConfig,
    run_dir: &Path,
    resume: bool,
    progress: &mut dyn FnMut(OpenTrainEvent),
) -> Result<OpenTrainSummary, ModelError> {
    check_config(encoder, config)?;
    std::fs::create_dir_all(run_dir).map_err(io(run_dir))?;
    let files = RunFiles::new(run_dir);
    let device = crate::cpu_device().autodiff();
    let infer_device = crate::cpu_device();

    let unchanged = |stored| {
        let saved: OpenTrainConfig = serde_json::from_value(stored)?;
        Ok(OpenTrainConfig {
            patience: config.patience,
            epochs: config.epochs,
            ..saved
        } == *config)
    };
    let (mut net, mut optim, mut state) = match files.open(
        run_dir,
        resume,
        config,
        unchanged,
        "--epochs and --patience",
    )? {
        Some((state, optim)) => {
            let last = OpenModel::load(&files.last, &device)?;
            let net = last
                .members
                .into_iter()
                .next()
                .expect("a model has a member");
            (net, optim, state)
        }
        None => {
            device.seed(config.seed);
            let net = OpenNet::new(&config.net, &device);
            (net, AdamConfig::new().init(), RunState::new())
        }
    };

    progress(OpenTrainEvent::Preparing {
        stage: "generating scenes",
        done: 0,
        total: 1,
    });
    let (train_set, val_set) = training_scenes(encoder, config)?;
    embed_names(encoder, &train_set, &val_set, progress)?;
    let val_encoded = encode_all(encoder, &val_set, "encoding validation scenes", progress)?;
    let provenance = |epoch: usize| {
        format!(
            "consor train-open: {} broad-vocabulary training scenes, {} validation, epoch \
             {epoch}, seed {}",
            config.scenes, config.val_scenes, config.seed
        )
    };
    while let Some(epoch) = state.next_epoch(config.epochs, config.patience) {
        let started = Instant::now();
        let (mut rng, mut arng) = epoch_generators(config.seed, epoch, &device);
        let epoch_scenes: Vec<OpenScene> = if epoch > 1 {
            train_set.iter().map(|s| resplit(s, &mut arng)).collect()
        } else {
            train_set.clone()
        };
        let encoded = encode_all(encoder, &epoch_scenes, "encoding training scenes", progress)?;
        let mut order: Vec<usize> = (0..encoded.len()).collect();
        order.shuffle(&mut rng);
        let batches: Vec<&[usize]> = order.chunks(config.batch_size).collect();
        let mut running = RunningLoss::default();
        for (i, b) in batches.iter().enumerate() {
            let refs: Vec<&OpenEncoded> = b.iter().map(|&j| &encoded[j]).collect();
            let batch = collate(&refs, &device);
            let l = loss(net.forward(&batch), &batch);
            let value = f64::from(l.clone().into_scalar::<f32>());
            let grads = GradientsParams::from_grads(l.backward(), &net);
            net = optim.step(config.learning_rate, net, grads);
            running.add(value, b.len());
            progress(OpenTrainEvent::Batch {
                epoch,
                done: i + 1,
                total: batches.len(),
                loss: running.mean(),
            });
        }
        let model = OpenModel::new(
            config.net.clone(),
            net.valid(),
            1.0,
            provenance(epoch),
            infer_device.clone(),
        );
        let val = macro_accuracy(&model, &val_encoded);
        let record = OpenEpochRecord {
            epoch,
            train_loss: running.mean(),
            val_accuracy: val,
            seconds: started.elapsed().as_secs_f64(),
        };
        files.finish_epoch(&mut state, epoch, val, record, &optim, |p| model.save(p))?;
        progress(OpenTrainEvent::Epoch(record));
    }
    let mut best = OpenModel::load(&files.best, &infer_device)?;
    best.temperature = fit_temperature(&best, &val_encoded);
    best.save(&files.best)?;
    let per_rule = per_rule(&best, &val_set, &val_encoded);
    Ok(OpenTrainSummary {
        run: files.summary(state, config.epochs, config.patience),
        temperature: best.temperature,
        per_rule,
    })
}

impl std::fmt::Display for OpenEpochRecord {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(
            f,
            "epoch {:>2}: loss {:.4}, validation accuracy {:.1} %, {:.0} s",
            self.epoch,
            self.train_loss,
            100.0 * self.val_accuracy,
            self.seconds
        )
    }
}

impl EpochLog for OpenEpochRecord {
    const CSV_HEADER: &'static str = "epoch,train_loss,val_accuracy,seconds";

    fn csv_row(&self) -> String {
        format!(
            "{},{:.6},{:.6},{:.1}",
            self.epoch, self.train_loss, self.val_accuracy, self.seconds
        )
    }
}

/// How an ensemble run ended.
#[derive(Debug, Clone)]
pub struct EnsembleSummary {
    /// Each member's run (member `i` trained with seed `seed + i`).
    pub members: Vec<OpenTrainSummary>,
    /// The ensemble's accuracy on the first member's validation scenes.
    pub val_accuracy: f64,
    /// Its accuracy there per rule.
    pub per_rule: Vec<(&'static str, f64)>,
    /// The temperature fitted on those scenes.
    pub temperature: f64,
    /// `RUN_DIR/best.ckpt`: the calibrated ensemble.
    pub checkpoint: PathBuf,
}

/// Trains `members` models (seeds `config.seed`, `config.seed + 1`, …) into
/// `run_dir/member-N`, each resumable, then writes their ensemble, its temperature
/// fitted on the first member's validation scenes, to `run_dir/best.ckpt`.
pub fn train_open_ensemble(
    encoder: &OpenEncoder<'_>,
    config: &OpenTrainConfig,
    members: usize,
    run_dir: &Path,
    resume: bool,
    progress: &mut dyn FnMut(OpenTrainEvent),
) -> Result<EnsembleSummary, ModelError> {
    if members == 0 {
        return Err(crate::ConfigError::EmptyEnsemble.into());
    }
    let mut summaries = Vec::with_capacity(members);
    let mut models = Vec::with_capacity(members);
    for i in 0..members {
        let member = OpenTrainConfig {
            seed: config.seed.wrapping_add(i as u64),
            ..config.clone()
        };
        let dir = run_dir.join(format!("member-{}", i + 1));
        let done = resume && dir.join("state.json").exists();
        let summary = train_open(encoder, &member, &dir, done, progress)?;
        models.push(OpenModel::load(
            &summary.run.best_checkpoint,
            &crate::cpu_device(),
        )?);
        summaries.push(summary);
    }
    let (_, val_set) = training_scenes(encoder, config)?;
    let val_encoded = encode_all(encoder, &val_set, "encoding validation scenes", progress)?;
    let mut ensemble = OpenModel::ensemble(
        models,
        1.0,
        format!(
            "consor train-open: ensemble of {members} models (seeds {} to {}), each on {} \
             broad-vocabulary scenes for at most {} epochs",
            config.seed,
            config.seed.wrapping_add(members as u64 - 1),
            config.scenes,
            config.epochs
        ),
    )?;
    ensemble.temperature = fit_temperature(&ensemble, &val_encoded);
    let checkpoint = run_dir.join("best.ckpt");
    ensemble.save(&checkpoint)?;
    let per_rule = per_rule(&ensemble, &val_set, &val_encoded);
    Ok(EnsembleSummary {
        val_accuracy: macro_accuracy(&ensemble, &val_encoded),
        members: summaries,
        per_rule,
        temperature: ensemble.temperature,
        checkpoint,
    })
}
