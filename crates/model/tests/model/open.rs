//! The open-vocabulary model: it learns on small broad-vocabulary data (loss falls,
//! beats chance), resumes, gives probability distributions, survives a checkpoint, and
//! its input never holds the answers.

use consor_knowledge::open::{EmbeddingModel, Vocabulary};
use consor_knowledge::receptacle_affinity::ReceptacleAffinity;
use consor_model::open::encoding::{OpenEncoder, PAIR_DIM};
use consor_model::open::network::{OpenNet, OpenNetConfig};
use consor_model::open::train::{train_open, training_scenes, OpenTrainConfig};
use consor_model::open::OpenModel;
use consor_model::ModelError;
use consor_scene::parse_named_scene;
use std::sync::OnceLock;

fn knowledge() -> &'static (Vocabulary, ReceptacleAffinity) {
    static K: OnceLock<(Vocabulary, ReceptacleAffinity)> = OnceLock::new();
    // all-MiniLM-L6-v2, whatever the process would select: what these tests check (the
    // network learns, resumes, gives distributions, never sees the answers) holds for
    // either embedding, and MiniLM embeds the training scenes' names in a fifth of
    // MPNet's time (the learning test took 53 s with MPNet, 17 s with MiniLM).
    K.get_or_init(|| {
        let v = Vocabulary::with_embedding(EmbeddingModel::MiniLm).unwrap();
        let a = ReceptacleAffinity::builtin(&v).unwrap();
        (v, a)
    })
}

fn encoder() -> OpenEncoder<'static> {
    let (vocabulary, affinity) = knowledge();
    OpenEncoder {
        vocabulary,
        affinity,
    }
}

const KITCHEN: &str = r#"{"scene": {"pantry": ["Folgers instant coffee", "rice"],
    "top drawer": ["fork", "soup spoon"], "fridge shelf": ["cheddar cheese"],
    "table": ["ground coffee", "teaspoon", "mozzarella"]}}"#;

#[test]
fn open_model_learns_beats_chance_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let config = OpenTrainConfig {
        seed: 3,
        scenes: 96,
        val_scenes: 48,
        epochs: 2,
        batch_size: 16,
        learning_rate: 3e-3,
        patience: 10,
        net: OpenNetConfig {
            d_model: 32,
            d_ff: 64,
            n_heads: 4,
            n_layers: 1,
            d_pair: 32,
            dropout: 0.0,
            embedding_dim: encoder().vocabulary.model().dim(),
        },
    };
    let first = train_open(&encoder(), &config, dir.path(), false, &mut |_| {}).unwrap();
    assert_eq!(first.run.log.len(), 2);
    // A second start in the same folder is refused; so is resuming with other data.
    let again = train_open(&encoder(), &config, dir.path(), false, &mut |_| {});
    assert!(matches!(again, Err(ModelError::Config(_))));
    let other = OpenTrainConfig {
        scenes: 97,
        ..config.clone()
    };
    let wrong = train_open(&encoder(), &other, dir.path(), true, &mut |_| {});
    assert!(matches!(wrong, Err(ModelError::Config(_))));

    let longer = OpenTrainConfig {
        epochs: 5,
        ..config.clone()
    };
    let summary = train_open(&encoder(), &longer, dir.path(), true, &mut |_| {}).unwrap();
    assert_eq!(summary.run.log.len(), 5, "resumed after epoch 2");
    assert_eq!(summary.run.log[1].train_loss, first.run.log[1].train_loss);
    assert!(
        summary.run.log[4].train_loss < summary.run.log[0].train_loss,
        "{:?}",
        summary.run.log
    );
    // Chance: a receptacle drawn uniformly, on the same validation scenes.
    let (_, val) = training_scenes(&encoder(), &config).unwrap();
    let chance = val
        .iter()
        .map(|s| {
            let k = s.scene.receptacles().len() as f64;
            s.answers.iter().map(|a| a.len() as f64 / k).sum::<f64>() / s.answers.len() as f64
        })
        .sum::<f64>()
        / val.len() as f64;
    assert!(
        summary.run.best.0 > chance + 0.15,
        "validation accuracy {} vs chance {chance}",
        summary.run.best.0
    );
    assert!(summary.temperature > 0.0);
    let model = OpenModel::load(&summary.run.best_checkpoint, &consor_model::cpu_device()).unwrap();
    assert_eq!(model.temperature, summary.temperature);
}

#[test]
fn probabilities_are_distributions_and_survive_a_checkpoint() {
    let device = consor_model::cpu_device();
    let config = OpenNetConfig::default().with_embedding_dim(encoder().vocabulary.model().dim());
    let model = OpenModel::new(
        config.clone(),
        OpenNet::new(&config, &device),
        1.3,
        "test".into(),
        device.clone(),
    );
    let scenes = [
        parse_named_scene(KITCHEN, "kitchen").unwrap(),
        parse_named_scene(
            r#"{"scene": {"red bin": ["red sock"], "blue bin": ["blue scarf", "blue mug"],
                "empty bin": [], "table": ["red mug", "blue sock"]}}"#,
            "colours",
        )
        .unwrap(),
    ];
    let encoded: Vec<_> = scenes
        .iter()
        .map(|s| encoder().encode(s, None).unwrap())
        .collect();
    let refs: Vec<_> = encoded.iter().collect();
    let probs = model.probabilities(&refs);
    for (scene, p) in scenes.iter().zip(&probs) {
        assert_eq!(p.len(), scene.table().len());
        for row in p {
            assert_eq!(row.len(), scene.receptacles().len());
            assert!(row.iter().all(|x| (0.0..=1.0).contains(x)), "{row:?}");
            assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-5, "{row:?}");
        }
    }
    // Batched and one at a time agree (padding changes nothing).
    let alone = model.probabilities(&refs[1..]);
    for (a, b) in alone[0].iter().flatten().zip(probs[1].iter().flatten()) {
        assert!((a - b).abs() < 1e-5);
    }
    let placed = model.place(&refs);
    for (row, p) in probs[0].iter().zip(&placed[0]) {
        let best = row.iter().copied().fold(0.0, f64::max);
        assert_eq!(p.score, best);
        assert!(p.runner_up.unwrap().1 <= best);
    }

    let bytes = model.to_bytes().unwrap();
    let back = OpenModel::from_bytes(&bytes, "mem", &device).unwrap();
    assert_eq!(back.temperature, 1.3);
    for (a, b) in back
        .probabilities(&refs)
        .iter()
        .flatten()
        .flatten()
        .zip(probs.iter().flatten().flatten())
    {
        assert!((a - b).abs() < 1e-6);
    }
    assert!(matches!(
        OpenModel::from_bytes(b"CONSORCK whatever", "x", &device),
        Err(ModelError::NotACheckpoint { .. })
    ));
    assert!(matches!(
        OpenModel::from_bytes(&bytes[..40], "x", &device),
        Err(ModelError::Corrupt { .. })
    ));
}

#[test]
fn encoding_holds_no_answers_and_follows_the_table_order() {
    let scene = parse_named_scene(KITCHEN, "kitchen").unwrap();
    let e = encoder();
    let plain = e.encode(&scene, None).unwrap();
    let labelled = e
        .encode(&scene, Some(vec![vec![0], vec![1], vec![2]]))
        .unwrap();
    assert_eq!(plain.features, labelled.features);
    assert_eq!(plain.relations, labelled.relations);
    assert_eq!(plain.pairs, labelled.pairs);
    assert_eq!(plain.receptacles(), 3);
    assert_eq!(plain.table_tokens.len(), 3);

    // The table read in another order: the same pair features, in that order.
    let swapped = parse_named_scene(
        &KITCHEN.replace(
            r#"["ground coffee", "teaspoon", "mozzarella"]"#,
            r#"["mozzarella", "teaspoon", "ground coffee"]"#,
        ),
        "kitchen",
    )
    .unwrap();
    let other = e.encode(&swapped, None).unwrap();
    let row = |x: &[f32], t: usize| x[t * 3 * PAIR_DIM..(t + 1) * 3 * PAIR_DIM].to_vec();
    assert_eq!(row(&plain.pairs, 0), row(&other.pairs, 2));
    assert_eq!(row(&plain.pairs, 1), row(&other.pairs, 1));
}

#[test]
fn an_ensemble_averages_its_members_and_survives_a_checkpoint() {
    let device = consor_model::cpu_device();
    let config = OpenNetConfig::default().with_embedding_dim(encoder().vocabulary.model().dim());
    let member = |seed: u64| {
        device.seed(seed);
        OpenModel::new(
            config.clone(),
            OpenNet::new(&config, &device),
            0.8,
            "m".into(),
            device.clone(),
        )
    };
    let (a, b) = (member(1), member(2));
    let scene = parse_named_scene(KITCHEN, "kitchen").unwrap();
    let encoded = encoder().encode(&scene, None).unwrap();
    let (pa, pb) = (a.probabilities(&[&encoded]), b.probabilities(&[&encoded]));
    let both = OpenModel::ensemble(vec![a, b], 0.8, "both".into()).unwrap();
    assert_eq!(both.members.len(), 2);
    let p = both.probabilities(&[&encoded]);
    for ((x, y), z) in pa[0]
        .iter()
        .flatten()
        .zip(pb[0].iter().flatten())
        .zip(p[0].iter().flatten())
    {
        assert!(((x + y) / 2.0 - z).abs() < 1e-6);
    }
    let back = OpenModel::from_bytes(&both.to_bytes().unwrap(), "mem", &device).unwrap();
    assert_eq!(back.members.len(), 2);
    for (x, y) in back.probabilities(&[&encoded])[0]
        .iter()
        .flatten()
        .zip(p[0].iter().flatten())
    {
        assert!((x - y).abs() < 1e-6);
    }
    // A truncated member is an error naming it.
    let bytes = both.to_bytes().unwrap();
    match OpenModel::from_bytes(&bytes[..bytes.len() - 10], "x", &device) {
        Err(ModelError::Corrupt { reason, .. }) => assert!(reason.contains("member 2"), "{reason}"),
        other => panic!("{other:?}"),
    }
}
