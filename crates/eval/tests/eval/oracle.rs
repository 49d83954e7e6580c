//! The schema oracle on a small generated dataset.

use consor_dataset::{generate, DatasetConfig, SplitName};
use consor_eval::{evaluate, example_ceiling, Oracle};
use consor_knowledge::Knowledge;
use consor_scene::scene_edit_distance;

#[test]
fn oracle_never_fails_where_the_context_decides_and_tracks_the_ceiling() {
    let k = Knowledge::builtin();
    let c = DatasetConfig {
        seed: 11,
        goal_scenes_per_schema: 60,
        unseen_goal_scenes_per_schema: 20,
        ..DatasetConfig::default()
    };
    let data = generate(k, &c, &mut |_| {}).unwrap();
    let oracle = Oracle::new(k);
    let mut decided = 0;
    for split in [SplitName::Train, SplitName::UnseenTest] {
        let examples = &data.splits[&split];
        let predictions = oracle.predict(examples).unwrap();
        for (e, p) in examples.iter().zip(&predictions) {
            assert!(p.is_arranged());
            // Objects already placed stay where they are.
            for c in 1..=e.initial.num_containers() {
                assert!(p.container(c).starts_with(e.initial.container(c)));
            }
            if example_ceiling(k, &e.initial) == 1.0 {
                decided += 1;
                assert_eq!(scene_edit_distance(p, &e.goal), Some(0), "{:?}", e.key);
            }
        }
        let ev = evaluate(
            k,
            &oracle.name(),
            examples,
            &oracle.predict(examples).unwrap(),
        )
        .unwrap();
        assert_eq!(ev.method, "oracle");
        let gap = (ev.overall.success_rate - ev.overall.ceiling).abs();
        assert!(
            gap < 0.03,
            "{split:?}: oracle {} vs ceiling {}",
            ev.overall.success_rate,
            ev.overall.ceiling
        );
    }
    assert!(decided > 100);
}
