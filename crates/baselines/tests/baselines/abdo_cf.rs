//! Abdo-CF on a small generated dataset.

use consor_baselines::abdo_cf::{spectral_clustering, AbdoCf, AbdoCfMethod, FitConfig, Variant};
use consor_baselines::BaselineError;
use consor_dataset::{generate, DatasetConfig, GeneratedDataset, SplitName};
use consor_eval::evaluate;
use consor_knowledge::Knowledge;
use consor_scene::Schema;
use nalgebra::DMatrix;
use std::sync::OnceLock;

fn k() -> &'static Knowledge {
    Knowledge::builtin()
}

fn data() -> &'static GeneratedDataset {
    static D: OnceLock<GeneratedDataset> = OnceLock::new();
    D.get_or_init(|| {
        let c = DatasetConfig {
            seed: 5,
            goal_scenes_per_schema: 80,
            unseen_goal_scenes_per_schema: 10,
            ..DatasetConfig::default()
        };
        generate(k(), &c, &mut |_| {}).unwrap()
    })
}

fn model() -> &'static AbdoCf {
    static M: OnceLock<AbdoCf> = OnceLock::new();
    M.get_or_init(|| {
        AbdoCf::fit(
            k(),
            &data().splits[&SplitName::Train],
            &FitConfig::default(),
        )
        .unwrap()
    })
}

#[test]
fn the_fit_learns_the_known_ratings() {
    let m = model();
    assert_eq!(m.categories.len(), 28);
    assert_eq!(m.pair_bias.len(), 406);
    let f = &m.fit;
    assert!(f.known_entries > 200, "{f:?}");
    assert!(
        f.steps > 10 && f.steps < FitConfig::default().max_steps,
        "{f:?}"
    );
    assert!(
        f.final_squared_error < 0.1 * f.initial_squared_error,
        "{f:?}"
    );
    // Two bowls always share a container under class; under ooe they never do.
    let bowl = k().lookup("Bowl").unwrap();
    let class = m.rating(bowl, bowl, Schema::Class).unwrap();
    let ooe = m.rating(bowl, bowl, Schema::Ooe).unwrap();
    assert!(class > 0.7 && ooe < 0.3, "class {class}, ooe {ooe}");
}

#[test]
fn abdo_cf_solves_the_similarity_schemas_and_not_one_of_everything() {
    let test = &data().splits[&SplitName::Test];
    let method = AbdoCfMethod {
        model: model(),
        variant: Variant::Published,
    };
    let ev = evaluate(k(), &method.name(), test, &method.predict(test).unwrap()).unwrap();
    assert_eq!(ev.method, "abdo-cf");
    let sr = |s: Schema| ev.by_schema[&s].success_rate;
    for s in [Schema::Class, Schema::Utility, Schema::Affordance] {
        assert!(sr(s) > 0.6, "{s:?}: {}", sr(s));
    }
    assert!(sr(Schema::Ooe) < 0.1, "ooe {}", sr(Schema::Ooe));
    // The context variant keeps every object already placed.
    let context = AbdoCfMethod {
        model: model(),
        variant: Variant::Context,
    };
    for (e, p) in test.iter().zip(context.predict(test).unwrap()) {
        assert!(p.is_arranged());
        for c in 1..=e.initial.num_containers() {
            assert!(p.container(c).starts_with(e.initial.container(c)));
        }
    }
}

#[test]
fn model_files_round_trip_and_bad_ones_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("abdo.json");
    model().save(&path).unwrap();
    let loaded = AbdoCf::load(k(), &path).unwrap();
    assert_eq!(&loaded, model());
    let test = &data().splits[&SplitName::Test][..50];
    let a = AbdoCfMethod {
        model: model(),
        variant: Variant::Published,
    };
    let b = AbdoCfMethod {
        model: &loaded,
        variant: Variant::Published,
    };
    assert_eq!(a.predict(test).unwrap(), b.predict(test).unwrap());

    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, &text[..text.len() / 2]).unwrap();
    match AbdoCf::load(k(), &path) {
        Err(BaselineError::Json { line, .. }) => assert!(line > 1),
        other => panic!("expected a JSON error, got {other:?}"),
    }
    std::fs::write(&path, text.replace("consor-abdo-cf", "something-else")).unwrap();
    let e = AbdoCf::load(k(), &path).unwrap_err().to_string();
    assert!(e.contains("not an Abdo-CF model"), "{e}");
}

#[test]
fn unseen_objects_are_refused_by_name() {
    let unseen = &data().splits[&SplitName::UnseenTest];
    let e = model().check(k(), unseen).unwrap_err();
    assert!(matches!(e, BaselineError::UnknownCategory { .. }));
    assert!(e.to_string().contains("not run on unseen objects"));
}

#[test]
fn spectral_clustering_separates_two_blocks() {
    // Objects 0, 2, 4 like each other, 1, 3, 5 like each other.
    let a = DMatrix::from_fn(6, 6, |i, j| if i % 2 == j % 2 { 10.0 } else { 0.1 });
    let labels = spectral_clustering(&a, 2, 3);
    assert_eq!(labels.len(), 6);
    assert_eq!(labels[0], labels[2]);
    assert_eq!(labels[2], labels[4]);
    assert_eq!(labels[1], labels[3]);
    assert_eq!(labels[3], labels[5]);
    assert_ne!(labels[0], labels[1]);
}
