//! Scene edit distance: hand-computed cases and properties (docs/spec.md §5).

use consor_knowledge::{Knowledge, ObjectId};
use consor_scene::{parse_scene, scene_edit_distance, Scene};
use proptest::prelude::*;

fn scene(json: &str) -> Scene {
    parse_scene(json, "test").unwrap()
}

#[test]
fn hand_computed_distances() {
    let a = scene(r#"{"scene": {"1": ["Bowl", "Cup"], "2": ["Apple"], "table": []}}"#);
    let b = scene(r#"{"scene": {"1": ["Apple", "Cup"], "2": ["Bowl"], "table": []}}"#);
    assert_eq!(scene_edit_distance(&a, &b), Some(1));
    // Renaming containers costs nothing.
    let c = scene(r#"{"scene": {"2": ["Bowl", "Cup"], "1": ["Apple"], "table": []}}"#);
    assert_eq!(scene_edit_distance(&a, &c), Some(0));
    // Objects on the table count as misplaced.
    let d = scene(r#"{"scene": {"1": ["Bowl"], "2": ["Apple"], "table": ["Cup"]}}"#);
    assert_eq!(scene_edit_distance(&d, &a), Some(1));
    // Two of a kind: Bowl Bowl | Cup Cup  vs  Bowl Cup | Bowl Cup → 2 moves.
    let e = scene(r#"{"scene": {"1": ["Bowl", "Bowl"], "2": ["Cup", "Cup"]}}"#);
    let f = scene(r#"{"scene": {"1": ["Bowl", "Cup"], "2": ["Bowl", "Cup"]}}"#);
    assert_eq!(scene_edit_distance(&e, &f), Some(2));
    // Everything on the table: every object is misplaced.
    let g = scene(r#"{"scene": {"1": [], "2": [], "table": ["Bowl", "Cup", "Bowl", "Cup"]}}"#);
    assert_eq!(scene_edit_distance(&g, &f), Some(4));
    // A greedy matching would pair 1↔1 (2 shared) and lose; the assignment finds 4 kept.
    let h = scene(r#"{"scene": {"1": ["Apple", "Apple", "Bowl", "Bowl"], "2": ["Cup", "Cup"]}}"#);
    let i = scene(r#"{"scene": {"1": ["Apple", "Apple", "Cup", "Cup"], "2": ["Bowl", "Bowl"]}}"#);
    assert_eq!(scene_edit_distance(&h, &i), Some(2));
}

#[test]
fn mismatched_scenes_are_infinitely_far() {
    let a = scene(r#"{"scene": {"1": ["Bowl", "Cup"], "2": ["Apple"]}}"#);
    let three = scene(r#"{"scene": {"1": ["Bowl"], "2": ["Cup"], "3": ["Apple"]}}"#);
    let other = scene(r#"{"scene": {"1": ["Bowl", "Cup"], "2": ["Potato"]}}"#);
    let more = scene(r#"{"scene": {"1": ["Bowl", "Cup"], "2": ["Apple", "Apple"]}}"#);
    assert_eq!(scene_edit_distance(&a, &three), None);
    assert_eq!(scene_edit_distance(&a, &other), None);
    assert_eq!(scene_edit_distance(&a, &more), None);
}

const POOL: [&str; 6] = ["Bowl", "Cup", "Apple", "Potato", "Book", "Pen"];

fn pool_ids() -> Vec<ObjectId> {
    POOL.iter()
        .map(|n| Knowledge::builtin().lookup(n).unwrap())
        .collect()
}

/// A random scene: `objects[i]` goes to container `slots[i] % (k + 1)` (0 = table).
fn build(objects: &[usize], slots: &[usize], k: usize) -> Scene {
    let ids = pool_ids();
    let mut containers = vec![Vec::new(); k];
    let mut table = Vec::new();
    for (&o, &s) in objects.iter().zip(slots) {
        match s % (k + 1) {
            0 => table.push(ids[o]),
            c => containers[c - 1].push(ids[o]),
        }
    }
    Scene::new(containers, table).unwrap()
}

fn scene_pair() -> impl Strategy<Value = (Scene, Scene, usize)> {
    (1usize..5, 1usize..12).prop_flat_map(|(k, n)| {
        (
            proptest::collection::vec(0..POOL.len(), n),
            proptest::collection::vec(0..=k, n),
            proptest::collection::vec(0..=k, n),
            Just(k),
        )
            .prop_map(|(objects, sa, sb, k)| (build(&objects, &sa, k), build(&objects, &sb, k), k))
    })
}

fn renamed(s: &Scene, perm: &[usize]) -> Scene {
    let mut containers = vec![Vec::new(); s.num_containers()];
    for (i, c) in s.containers().iter().enumerate() {
        containers[perm[i]] = c.clone();
    }
    Scene::with_objects(s.objects().to_vec(), containers, s.table().to_vec()).unwrap()
}

proptest! {
    #[test]
    fn sed_of_a_scene_with_itself_is_zero((a, _, _) in scene_pair()) {
        prop_assert_eq!(scene_edit_distance(&a, &a), Some(0));
    }

    #[test]
    fn sed_is_symmetric((a, b, _) in scene_pair()) {
        prop_assert_eq!(scene_edit_distance(&a, &b), scene_edit_distance(&b, &a));
    }

    #[test]
    fn sed_ignores_container_names((a, b, k) in scene_pair(), seed in any::<u64>()) {
        let mut perm: Vec<usize> = (0..k).collect();
        // A seeded Fisher–Yates shuffle of the container ids.
        let mut x = seed | 1;
        for i in (1..k).rev() {
            x ^= x << 13; x ^= x >> 7; x ^= x << 17;
            perm.swap(i, (x % (i as u64 + 1)) as usize);
        }
        prop_assert_eq!(scene_edit_distance(&renamed(&a, &perm), &b), scene_edit_distance(&a, &b));
    }

    #[test]
    fn sed_is_at_most_the_objects_moved((a, b, _) in scene_pair()) {
        // b differs from a by moving each object whose slot changed: at most that many.
        let d = scene_edit_distance(&a, &b).unwrap();
        let n = a.objects().len();
        prop_assert!(d <= n);
        // Moving the differing objects one by one (a's container → b's) realises b.
        let moved = count_moved(&a, &b);
        prop_assert!(d <= moved, "sed {} > moved {}", d, moved);
    }

    #[test]
    fn sed_obeys_the_triangle_inequality((a, b, _) in scene_pair()) {
        let t = Scene::new(vec![Vec::new(); a.num_containers()], a.objects().to_vec()).unwrap();
        let ab = scene_edit_distance(&a, &b).unwrap();
        let at = scene_edit_distance(&a, &t).unwrap();
        let tb = scene_edit_distance(&t, &b).unwrap();
        prop_assert!(ab <= at + tb);
    }
}

/// Objects that must move to turn `a` into `b` with container ids kept as they are.
fn count_moved(a: &Scene, b: &Scene) -> usize {
    let n = a.objects().len();
    let mut kept = consor_scene::sed::intersection_size(a.table(), b.table());
    for c in 1..=a.num_containers() {
        kept += consor_scene::sed::intersection_size(a.container(c), b.container(c));
    }
    n - kept
}

#[test]
fn json_round_trip() {
    let text = r#"{"objects": ["Bowl", "Cup", "Apple"], "scene": {"table": ["Apple"], "2": [], "1": ["Bowl", "Cup"]}}"#;
    let s = scene(text);
    let written = serde_json::to_string(&s).unwrap();
    assert_eq!(
        written,
        r#"{"objects":["Bowl","Cup","Apple"],"scene":{"1":["Bowl","Cup"],"2":[],"table":["Apple"]}}"#
    );
    assert_eq!(scene(&written), s);
    assert_eq!(s.num_containers(), 2);
    assert_eq!(s.container(2), &[] as &[ObjectId]);
}

#[test]
fn placements_number_instances_per_category() {
    let s = scene(r#"{"scene": {"1": ["Bowl", "Cup"], "2": ["Bowl"], "table": ["Bowl", "Cup"]}}"#);
    let k = Knowledge::builtin();
    let p: Vec<(String, usize, usize)> = s
        .placements()
        .iter()
        .map(|p| {
            (
                k.name(p.object.category).to_string(),
                p.object.instance,
                p.container,
            )
        })
        .collect();
    let want = [
        ("Bowl", 0, 1),
        ("Cup", 0, 1),
        ("Bowl", 1, 2),
        ("Bowl", 2, 0),
        ("Cup", 1, 0),
    ];
    let want: Vec<(String, usize, usize)> = want
        .iter()
        .map(|(a, b, c)| (a.to_string(), *b, *c))
        .collect();
    assert_eq!(p, want);
    let placed = s.place_table_objects(&[2, 1]).unwrap();
    assert!(placed.is_arranged());
    assert_eq!(placed.container(2).len(), 2);
    assert!(s.place_table_objects(&[3, 1]).is_err());
    assert!(s.place_table_objects(&[1]).is_err());
}
