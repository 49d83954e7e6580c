//! The model on tiny generated data: it learns, padding and token order do not leak
//! into the outputs, checkpoints round-trip, runs resume, bad checkpoints are refused.

use consor_dataset::{generate, DatasetConfig, Example, SplitName};
use consor_knowledge::Knowledge;
use consor_model::batch::{collate, goal_one_hot};
use consor_model::config::{Preset, TrainConfig};
use consor_model::encoding::{encode, encode_labelled, token_dim, Draws, InputSpec, TokenOrder};
use consor_model::network::ConsorNet;
use consor_model::train::{encode_examples, success_rate, train};
use consor_model::{cpu_device, Model, ModelError};
use consor_scene::Schema;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::OnceLock;

fn k() -> &'static Knowledge {
    Knowledge::builtin()
}

fn data() -> &'static consor_dataset::GeneratedDataset {
    static D: OnceLock<consor_dataset::GeneratedDataset> = OnceLock::new();
    D.get_or_init(|| {
        let c = DatasetConfig {
            seed: 5,
            goal_scenes_per_schema: 40,
            unseen_goal_scenes_per_schema: 0,
            ..DatasetConfig::default()
        };
        generate(k(), &c, &mut |_| {}).unwrap()
    })
}

fn split(s: SplitName) -> &'static [Example] {
    &data().splits[&s]
}

fn tiny() -> TrainConfig {
    let mut c = TrainConfig::preset(Preset::Consor);
    c.model.d_model = 32;
    c.model.n_layers = 1;
    c.model.n_heads = 2;
    c.model.d_ff = 64;
    c.model.dropout = 0.0;
    c.model.identity_dim = 0; // the tests below build the paper's tokens by hand
    c.model.relations = false;
    c.model.word_vectors = true;
    c.epochs = 3;
    c.batch_size = 32;
    c.learning_rate = 3e-3;
    c.cosine_decay = false;
    c
}

fn spec(order: TokenOrder) -> InputSpec {
    InputSpec {
        order,
        identity_dim: 0,
        positional_instance: false,
        relations: false,
        word_vectors: true,
        threshold_bits: true,
    }
}

fn fresh_model(config: &TrainConfig) -> Model {
    let device = cpu_device();
    device.seed(3);
    let net = ConsorNet::new(
        &config.model,
        token_dim(k(), &config.model.input()),
        &device,
    );
    Model::new(config.model.clone(), net, device, "test".into())
}

/// Success rate of placing every table object into a uniformly random container.
fn chance(examples: &[Example]) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let ok = examples
        .iter()
        .filter(|e| {
            let t: Vec<usize> = e
                .initial
                .table()
                .iter()
                .map(|_| rng.gen_range(1..=e.initial.num_containers()))
                .collect();
            consor_scene::scene_edit_distance(&e.initial.place_table_objects(&t).unwrap(), &e.goal)
                == Some(0)
        })
        .count();
    ok as f64 / examples.len() as f64
}

#[test]
fn training_reduces_the_loss_beats_chance_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let train_set = split(SplitName::Train);
    let val_set = split(SplitName::Val);
    let mut config = tiny();
    config.epochs = 2;
    let first = train(k(), train_set, val_set, &config, &run, false, &mut |_| {}).unwrap();
    assert_eq!(first.log.len(), 2);
    // A second plain run into the same folder is refused; --resume continues it.
    let again = train(k(), train_set, val_set, &config, &run, false, &mut |_| {});
    assert!(matches!(again, Err(ModelError::Config(_))));
    let other = TrainConfig {
        epochs: 3,
        ..config.clone()
    };
    let mismatch = train(k(), train_set, val_set, &other, &run, true, &mut |_| {});
    assert!(
        matches!(mismatch, Err(ModelError::Config(_))),
        "settings must match to resume"
    );
    // Resuming with epochs raised needs the same settings: store them as the run's.
    std::fs::write(run.join("config.json"), serde_json::to_vec(&other).unwrap()).unwrap();
    let mut epochs_seen = Vec::new();
    let resumed = train(k(), train_set, val_set, &other, &run, true, &mut |e| {
        if let consor_model::train::TrainEvent::Epoch(r) = e {
            epochs_seen.push(r.epoch);
        }
    })
    .unwrap();
    assert_eq!(epochs_seen, [3], "only the missing epoch runs");
    assert_eq!(resumed.log.len(), 3);
    assert_eq!(
        resumed.log[..2]
            .iter()
            .map(|r| r.train_loss)
            .collect::<Vec<_>>(),
        first.log.iter().map(|r| r.train_loss).collect::<Vec<_>>()
    );
    // Patience alone may change on resume; nothing is left to train here.
    let patient = TrainConfig {
        patience: 99,
        ..other.clone()
    };
    let done = train(k(), train_set, val_set, &patient, &run, true, &mut |_| {}).unwrap();
    assert_eq!(done.log.len(), 3);
    let losses: Vec<f64> = resumed.log.iter().map(|r| r.train_loss).collect();
    assert!(losses[2] < losses[0], "loss falls: {losses:?}");
    let best = Model::load(&resumed.best_checkpoint, &cpu_device()).unwrap();
    let enc = encode_examples(k(), val_set, &config, false);
    let sr = success_rate(&best, &enc, val_set);
    let c = chance(val_set);
    assert!(sr > c + 0.1, "success {sr} vs chance {c}");
}

#[test]
fn the_shipped_relational_architecture_learns() {
    // The consor preset's input and layers (relations, no word vectors, identity codes),
    // narrower and shallower so that the test stays short.
    let dir = tempfile::tempdir().unwrap();
    let mut config = TrainConfig::preset(Preset::Consor);
    assert!(config.model.relations && !config.model.word_vectors);
    config.model.d_model = 32;
    config.model.n_layers = 1;
    config.model.n_heads = 2;
    config.model.d_ff = 64;
    // At 3 epochs the best of the 111 validation scenes sat one scene either side of
    // the bar, as training batches were split into shards or not; 5 leave no doubt.
    config.epochs = 5;
    config.learning_rate = 3e-3;
    let (train_set, val_set) = (split(SplitName::Train), split(SplitName::Val));
    let summary = train(
        k(),
        train_set,
        val_set,
        &config,
        dir.path(),
        false,
        &mut |_| {},
    )
    .unwrap();
    let losses: Vec<f64> = summary.log.iter().map(|r| r.train_loss).collect();
    assert!(losses[2] < losses[0], "loss falls: {losses:?}");
    let best = Model::load(&summary.best_checkpoint, &cpu_device()).unwrap();
    let enc = encode_examples(k(), val_set, &config, false);
    let sr = success_rate(&best, &enc, val_set);
    let c = chance(val_set);
    assert!(sr > c + 0.1, "success {sr} vs chance {c}");
}

#[test]
fn padding_does_not_change_the_real_tokens() {
    for relational in [false, true] {
        let mut config = tiny();
        config.model.relations = relational;
        config.model.word_vectors = !relational;
        let model = fresh_model(&config);
        let e = &split(SplitName::Test)[0];
        let long = split(SplitName::Test)
            .iter()
            .max_by_key(|e| e.initial.objects().len())
            .unwrap();
        let a = encode(
            k(),
            &e.initial,
            config.model.input_in(TokenOrder::Canonical),
            Draws::Fixed,
        )
        .unwrap();
        let b = encode(
            k(),
            &long.initial,
            config.model.input_in(TokenOrder::Canonical),
            Draws::Fixed,
        )
        .unwrap();
        assert!(b.len() > a.len());
        let alone = model.embed(&[&a]).remove(0);
        let padded = model.embed(&[&a, &b]).remove(0);
        assert_eq!(alone.len(), padded.len());
        for (x, y) in alone.iter().zip(&padded) {
            assert!((x - y).abs() < 1e-5, "{x} vs {y}");
        }
    }
}

#[test]
fn evaluation_is_deterministic_and_order_free() {
    for relational in [false, true] {
        let mut config = tiny();
        config.model.relations = relational;
        config.model.word_vectors = !relational;
        config.model.dropout = 0.5; // dropout must be off at inference
        let model = fresh_model(&config);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for e in split(SplitName::Test).iter().take(40) {
            let canonical = encode(
                k(),
                &e.initial,
                config.model.input_in(TokenOrder::Canonical),
                Draws::Fixed,
            )
            .unwrap();
            let c1 = model.choose(&[&canonical], 1).remove(0);
            let c2 = model.choose(&[&canonical], 1).remove(0);
            assert_eq!(c1, c2, "deterministic");
            let shuffled = encode(
                k(),
                &e.initial,
                config.model.input_in(TokenOrder::Shuffled),
                Draws::Shuffle(&mut rng),
            )
            .unwrap();
            let c3 = model.choose(&[&shuffled], 1).remove(0);
            let containers = |c: &[consor_model::placement::Choice]| {
                c.iter().map(|x| x.container).collect::<Vec<_>>()
            };
            assert_eq!(
                containers(&c1),
                containers(&c3),
                "a permutation of the tokens places the same"
            );
        }
    }
}

#[test]
fn checkpoints_round_trip_and_bad_ones_are_refused() {
    let config = tiny();
    let model = fresh_model(&config);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.ckpt");
    model.save(&path).unwrap();
    let loaded = Model::load(&path, &cpu_device()).unwrap();
    assert_eq!(loaded.config, model.config);
    let e = &split(SplitName::Test)[3];
    let s = encode(k(), &e.initial, spec(TokenOrder::Canonical), Draws::Fixed).unwrap();
    assert_eq!(model.embed(&[&s]), loaded.embed(&[&s]));

    let bytes = std::fs::read(&path).unwrap();
    let name = "m.ckpt";
    let dev = cpu_device();
    assert!(matches!(
        Model::from_bytes(b"hello", name, &dev),
        Err(ModelError::NotACheckpoint { .. })
    ));
    let mut v = bytes.clone();
    v[8] = 9;
    assert!(matches!(
        Model::from_bytes(&v, name, &dev),
        Err(ModelError::FormatVersion { found: 9, .. })
    ));
    let truncated = &bytes[..bytes.len() / 2];
    let e = Model::from_bytes(truncated, name, &dev).unwrap_err();
    assert!(matches!(e, ModelError::Corrupt { .. }), "{e}");
    assert!(
        e.to_string().starts_with("m.ckpt: corrupt checkpoint"),
        "{e}"
    );
    let mut garbled = bytes.clone();
    let h = 24;
    garbled[h] = b'#';
    assert!(matches!(
        Model::from_bytes(&garbled, name, &dev),
        Err(ModelError::Corrupt { .. })
    ));
    // A checkpoint whose header describes another network does not load its weights.
    let mut other = tiny();
    other.model.d_model = 48;
    let wrong = fresh_model(&other).to_bytes().unwrap();
    let header_len = u64::from_le_bytes(wrong[12..20].try_into().unwrap()) as usize;
    let mut mixed = wrong[..20 + header_len].to_vec();
    let own_header_len = u64::from_le_bytes(bytes[12..20].try_into().unwrap()) as usize;
    mixed.extend_from_slice(&bytes[20 + own_header_len..]);
    assert!(matches!(
        Model::from_bytes(&mixed, name, &dev),
        Err(ModelError::Corrupt { .. })
    ));
}

#[test]
fn the_published_order_needs_the_goal_and_leaks_it() {
    let config = tiny();
    let mut leaky = config.model.clone();
    leaky.token_order = TokenOrder::Published;
    let model = fresh_model(&config);
    let m = Model::new(leaky, model.net.clone(), cpu_device(), "t".into());
    let e = &split(SplitName::Test)[5];
    assert!(matches!(
        m.arrange(k(), &e.initial),
        Err(ModelError::PublishedOrderNeedsGoal)
    ));
    // In the published order each table object follows the objects of its goal
    // container: "the container of the nearest preceding placed token" reads the goal
    // off the order without any model (docs/spec.md §9).
    let labelled = encode_labelled(
        k(),
        &e.initial,
        &e.goal,
        spec(TokenOrder::Published),
        Draws::Fixed,
    );
    let (enc, goals) = (&labelled.input, labelled.goal.clone());
    let mut last_container = 0;
    for (t, &c) in enc.container.iter().enumerate() {
        if c != 0 {
            last_container = c;
        } else {
            assert_eq!(goals[t], last_container);
        }
    }
    assert!(enc.container.contains(&0));
    // The batch carries that goal as a one-hot row per token, nothing on padding.
    let batch = collate(&[enc], &cpu_device());
    let containers = e.initial.num_containers();
    assert_eq!(batch.features.dims(), [1, enc.len(), enc.dim]);
    let goal = goal_one_hot(&[&labelled], enc.len(), containers, &cpu_device()).into_data();
    let goal: &[f32] = goal.as_slice().unwrap();
    for (t, &g) in goals.iter().enumerate() {
        let row = &goal[t * containers..(t + 1) * containers];
        assert_eq!(row.iter().sum::<f32>(), 1.0);
        assert_eq!(row[g - 1], 1.0);
    }
}

#[test]
fn augmented_examples_keep_goal_and_depth() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for e in split(SplitName::Train).iter().take(200) {
        let a = consor_model::train::augmented(e, &mut rng);
        assert_eq!(a.edit_distance, e.edit_distance);
        assert_eq!(a.initial.table().len(), e.edit_distance);
        assert_eq!(
            consor_scene::scene_edit_distance(&a.initial, &a.goal),
            Some(e.edit_distance)
        );
        assert_eq!(
            consor_scene::scene_edit_distance(&a.goal, &e.goal),
            Some(0),
            "same goal up to labels"
        );
    }
}

#[test]
fn identity_codes_mark_categories_and_nothing_else() {
    let spec = InputSpec {
        order: TokenOrder::Canonical,
        identity_dim: 8,
        positional_instance: false,
        relations: false,
        word_vectors: true,
        threshold_bits: true,
    };
    let e = split(SplitName::Test)
        .iter()
        .find(|e| e.schema == consor_scene::Schema::Ooe && e.edit_distance > 2)
        .unwrap();
    let a = encode(k(), &e.initial, spec, Draws::Fixed).unwrap();
    let b = encode(k(), &e.initial, spec, Draws::Fixed).unwrap();
    assert_eq!(a.features, b.features, "fixed codes at inference");
    let code = |s: &consor_model::encoding::EncodedScene, t: usize| {
        s.features[(t + 1) * s.dim - 8..(t + 1) * s.dim].to_vec()
    };
    // Tokens of one category share a code; different categories differ.
    let placements = e.initial.placements();
    let mut by_token = Vec::new();
    for c in (1..=e.initial.num_containers()).chain([0]) {
        for p in placements.iter().filter(|p| p.container == c) {
            by_token.push(p.object.category);
        }
        if c != 0 && e.initial.container(c).is_empty() {
            by_token.push(consor_knowledge::ObjectId(u16::MAX));
        }
    }
    assert_eq!(by_token.len(), a.len());
    for i in 0..a.len() {
        for j in 0..a.len() {
            if by_token[i].0 == u16::MAX || by_token[j].0 == u16::MAX {
                continue;
            }
            assert_eq!(by_token[i] == by_token[j], code(&a, i) == code(&a, j));
        }
    }
    // Training draws fresh codes.
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut shuffle = ChaCha8Rng::seed_from_u64(0);
    let c = encode(
        k(),
        &e.initial,
        spec,
        Draws::Training {
            shuffle: &mut shuffle,
            codes: &mut rng,
        },
    )
    .unwrap();
    assert_ne!(code(&a, 0), code(&c, 0));
}

#[test]
fn relations_say_how_objects_relate_and_nothing_about_the_goal() {
    use consor_model::encoding::RELATION_DIM;
    let id = |n: &str| k().lookup(n).unwrap();
    let initial = consor_scene::Scene::new(
        vec![vec![id("Apple"), id("Cup")], vec![]],
        vec![id("Potato"), id("Apple")],
    )
    .unwrap();
    let goal = consor_scene::Scene::new(
        vec![
            vec![id("Apple"), id("Potato"), id("Apple")],
            vec![id("Cup")],
        ],
        vec![],
    )
    .unwrap();
    let mut spec = spec(TokenOrder::Canonical);
    spec.relations = true;
    let with_goal = encode_labelled(k(), &initial, &goal, spec, Draws::Fixed).input;
    let without = encode(k(), &initial, spec, Draws::Fixed).unwrap();
    assert_eq!(with_goal.relations, without.relations);
    let n = without.len();
    let r = without.relations.clone().unwrap();
    assert_eq!(n, 5); // 4 objects + the empty container's placeholder
    assert_eq!(r.len(), n * n * RELATION_DIM);
    let cell = |i: usize, j: usize| &r[(i * n + j) * RELATION_DIM..(i * n + j + 1) * RELATION_DIM];
    // Canonical order: Apple, Cup (container 1), placeholder (2), Potato, Apple (table).
    assert_eq!(cell(0, 4)[0], 1.0, "same category");
    assert_eq!(cell(0, 1)[1], 1.0, "same container");
    assert_eq!(cell(0, 4)[1], 0.0, "the table is not a container");
    // Apple–Potato: WuP 0.7059 links them under class, equal affordances link them too.
    let ap = cell(0, 3);
    assert!((ap[2] - 0.705_882_4).abs() < 1e-6, "{ap:?}");
    assert_eq!((ap[5], ap[7]), (1.0, 1.0));
    // Cup–Potato are not linked under class.
    assert_eq!(cell(1, 3)[5], 0.0);
    // The placeholder relates to nothing but its own container.
    assert!(cell(2, 0).iter().all(|&x| x == 0.0));
    assert_eq!(cell(2, 2)[1], 1.0);
    // Generic relations: the same similarities, no threshold bits.
    let generic = encode(
        k(),
        &initial,
        InputSpec {
            threshold_bits: false,
            ..spec
        },
        Draws::Fixed,
    )
    .unwrap();
    let g = generic.relations.unwrap();
    let gcell = |i: usize, j: usize| &g[(i * n + j) * RELATION_DIM..(i * n + j + 1) * RELATION_DIM];
    assert_eq!(&gcell(0, 3)[..5], &ap[..5]);
    assert_eq!(&gcell(0, 3)[5..], &[0.0, 0.0, 0.0]);
    assert!((0..n).all(|i| (0..n).all(|j| gcell(i, j)[5..].iter().all(|&x| x == 0.0))));

    // In every token order (the published one reads the goal to order the tokens) the
    // relations are the canonical ones, permuted with the tokens; here a token is
    // told apart by its category and initial container.
    let token = |e: &consor_model::encoding::EncodedScene, i: usize| (e.words[i], e.container[i]);
    let mut shuffle_rng = ChaCha8Rng::seed_from_u64(9);
    for (order, goal) in [
        (TokenOrder::Published, Some(&goal)),
        (TokenOrder::Shuffled, None),
    ] {
        let mut s = spec;
        s.order = order;
        let draws = Draws::Shuffle(&mut shuffle_rng);
        let other = match goal {
            Some(g) => encode_labelled(k(), &initial, g, s, draws).input,
            None => encode(k(), &initial, s, draws).unwrap(),
        };
        let rel = other.relations.as_ref().unwrap();
        let at = |i: usize| {
            (0..n)
                .find(|&c| token(&without, c) == token(&other, i))
                .unwrap()
        };
        assert!(
            (0..n).any(|i| at(i) != i),
            "{order:?} kept the canonical order"
        );
        for i in 0..n {
            for j in 0..n {
                assert_eq!(
                    &rel[(i * n + j) * RELATION_DIM..(i * n + j + 1) * RELATION_DIM],
                    cell(at(i), at(j)),
                    "{order:?}: tokens {i}, {j}"
                );
            }
        }
    }
}

#[test]
fn sequential_placement_places_everything_and_ignores_token_order() {
    let mut config = tiny();
    config.model.relations = true;
    config.model.word_vectors = false;
    let model = fresh_model(&config);
    assert!(model.sequential, "sequential placement is the default");
    let examples: Vec<Example> = split(SplitName::Test).iter().take(30).cloned().collect();
    let initials: Vec<consor_scene::Scene> = examples.iter().map(|e| e.initial.clone()).collect();
    let canonical = model.place_scenes(k(), &initials, &[], TokenOrder::Canonical);
    let shuffled = model.place_scenes(k(), &initials, &[], TokenOrder::Shuffled);
    for ((a, b), e) in canonical.iter().zip(&shuffled).zip(&examples) {
        assert!(a.0.is_arranged());
        assert_eq!(
            a.1.len(),
            e.initial.table().len(),
            "one choice per table object"
        );
        for c in 1..=e.initial.num_containers() {
            assert!(a.0.container(c).starts_with(e.initial.container(c)));
        }
        assert_eq!(consor_scene::scene_edit_distance(&a.0, &b.0), Some(0));
    }
    // One scene alone is placed as in a batch.
    let alone = model.place_scenes(k(), &initials[3..4], &[], TokenOrder::Canonical);
    assert_eq!(alone[0].0, canonical[3].0);
}

#[test]
fn held_out_schemas_are_left_out_of_training_and_validation() {
    let dir = tempfile::tempdir().unwrap();
    let class_only: Vec<Example> = split(SplitName::Val)
        .iter()
        .filter(|e| e.schema == Schema::Class)
        .cloned()
        .collect();
    assert!(!class_only.is_empty());
    // Training on ooe alone with a validation set of class examples leaves nothing to
    // validate on: the schemas filter both sets.
    let config = TrainConfig {
        schemas: vec![Schema::Ooe],
        ..tiny()
    };
    let r = train(
        k(),
        split(SplitName::Train),
        &class_only,
        &config,
        &dir.path().join("run"),
        false,
        &mut |_| {},
    );
    match r {
        Err(e @ ModelError::NoExamples { .. }) => {
            let m = e.to_string();
            assert!(m.contains("schemas ooe"), "{m}")
        }
        other => panic!("expected a data error, got {:?}", other.map(|s| s.best)),
    }
    // The same sets with class kept train.
    let config = TrainConfig {
        schemas: vec![Schema::Class, Schema::Ooe],
        epochs: 1,
        ..tiny()
    };
    let r = train(
        k(),
        &split(SplitName::Train)[..200],
        &class_only,
        &config,
        &dir.path().join("run2"),
        false,
        &mut |_| {},
    );
    assert!(r.is_ok(), "{:?}", r.err());
}

#[test]
fn stored_settings_of_removed_options_are_read_only_when_off() {
    use consor_model::config::ModelConfig;
    let mut json = serde_json::to_value(ModelConfig::consor()).unwrap();
    let map = json.as_object_mut().unwrap();
    assert!(!map.contains_key("no_word_vectors") && map.contains_key("word_vectors"));
    // What format 1 wrote: the negative name and the options not kept, all off.
    map.remove("word_vectors");
    map.insert("no_word_vectors".into(), true.into());
    map.insert("norm_first".into(), false.into());
    map.insert("container_code_dim".into(), 0.into());
    map.insert("knowledge_features".into(), false.into());
    let read = ModelConfig::from_stored(json.clone()).unwrap();
    assert_eq!(read, ModelConfig::consor());
    for (option, on) in [
        ("norm_first", serde_json::json!(true)),
        ("container_code_dim", serde_json::json!(8)),
        ("knowledge_features", serde_json::json!(true)),
    ] {
        let mut with = json.clone();
        with[option] = on;
        let e = ModelConfig::from_stored(with).unwrap_err().to_string();
        assert!(e.contains(option) && e.contains("no longer has"), "{e}");
    }
}

#[test]
fn the_presets_hold_the_papers_and_the_shipped_settings() {
    use consor_model::config::{LossKind, ModelConfig, PlacementRule};
    // docs/spec.md §6: the paper's network and objective.
    let paper = TrainConfig::preset(Preset::Paper);
    let m = &paper.model;
    assert_eq!(
        (m.d_model, m.n_layers, m.n_heads, m.d_ff, m.d_embedding),
        (312, 3, 2, 256, 64)
    );
    assert_eq!(m.dropout, 0.5);
    assert_eq!(m.placement, PlacementRule::Cosine);
    assert!(m.word_vectors && !m.relations && !m.threshold_bits && m.identity_dim == 0);
    assert_eq!(paper.loss, LossKind::Triplet);
    assert_eq!((paper.margin, paper.learning_rate), (0.75, 1e-3));
    assert_eq!((paper.batch_size, paper.epochs), (64, 30));
    assert!(!paper.cosine_decay && !paper.augment);
    // The defaults are the settings the shipped checkpoint was trained with.
    let device = consor_model::cpu_device();
    let shipped = Model::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/consor.ckpt"),
        &device,
    )
    .unwrap();
    assert_eq!(shipped.config, ModelConfig::new());
    assert_eq!(TrainConfig::preset(Preset::Consor), TrainConfig::new());
    let stored: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../models/consor-train-config.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let trained = TrainConfig::from_stored(stored).unwrap();
    assert_eq!(trained.model, ModelConfig::new());
    assert_eq!(
        (
            trained.loss,
            trained.patience,
            trained.cosine_decay,
            trained.augment
        ),
        (LossKind::Prototype, 6, true, true)
    );
}

/// The cliff near 495 objects (issue 14): sequential placement used to place one object
/// per round whenever no remaining object's margin reached `confident_margin`, and on
/// scenes of hundreds of table objects (the model was trained on at most 24) the margins
/// of the last objects often stay below it, so a scene needed a network pass per object
/// — n passes of n² each — and whether it did changed erratically with n (494: a few
/// dozen passes, 500: about five hundred). Each round now places at least a
/// `MAX_ROUNDS`-th of the table. At the size limit, with margins that never suffice
/// (the worst case, forced by an infinite threshold), the pass count must stay at
/// `MAX_ROUNDS` on both sides of the old cliff.
#[test]
fn sequential_placement_at_the_size_limit_needs_at_most_max_rounds_passes() {
    let device = consor_model::cpu_device();
    let mut model = Model::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/consor.ckpt"),
        &device,
    )
    .unwrap();
    let id = |n: &str| k().lookup(n).unwrap();
    let names = [
        "Apple", "Bowl", "Cup", "Book", "Potato", "Pen", "Plate", "Mug",
    ];
    for table_objects in [494, 496] {
        let table = (0..table_objects)
            .map(|i| id(names[i % names.len()]))
            .collect();
        let scene = consor_scene::Scene::new(
            vec![vec![id("Apple"), id("Tomato")], vec![id("Book"), id("Pen")]],
            table,
        )
        .unwrap();
        for margin in [f32::INFINITY, model.confident_margin] {
            let default = model.confident_margin;
            model.confident_margin = margin;
            let arranged = model.arrange(k(), &scene).unwrap();
            model.confident_margin = default;
            assert_eq!(arranged.placed.len(), table_objects);
            assert!(arranged.scene.table().is_empty());
            let rounds = arranged.rounds;
            // The documented bound, 24 rounds (README "Large scenes"); when no margin
            // ever suffices each round takes ⌈n / 24⌉ = 21 objects, so 494 and 496 objects
            // need ⌈n / 21⌉ = 24 rounds (23 rounds hold only 483).
            assert!(
                rounds <= 24,
                "{table_objects} objects, margin {margin}: {rounds} rounds"
            );
            if margin.is_infinite() {
                assert_eq!(rounds, 24, "{table_objects} objects");
            }
        }
    }
}
