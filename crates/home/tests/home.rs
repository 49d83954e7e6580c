//! The home store through its public interface: what a view, a placement and a
//! correction remember and forget, the limits, homes kept apart, the file's schema,
//! and a writer killed mid-write losing nothing it committed.
//!
//! Each test of what the store remembers runs twice: on SQLite (in memory) and, in
//! `mod postgres`, on a fresh database of a real, throwaway PostgreSQL server
//! (`consor_home::testing`): the same answers from both backends.

use consor_home::testing::TestPostgres;
use consor_home::{
    view_of_names, HomeError, HomeName, HomeStore, MemoryLimits, MemorySource, ObjectName,
    ReceptacleName, Recorded, Remembered, StoreLocation, SCHEMA_VERSION,
};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

thread_local! {
    /// The PostgreSQL server this thread's tests use; `None`: SQLite in memory.
    static POSTGRES: std::cell::Cell<Option<&'static TestPostgres>> =
        const { std::cell::Cell::new(None) };
}

/// A new, empty store of the backend this test runs on.
fn fresh() -> Result<HomeStore, HomeError> {
    match POSTGRES.with(|p| p.get()) {
        None => HomeStore::in_memory(),
        Some(server) => {
            let url = server.fresh_database().expect("a fresh database");
            HomeStore::open_location(&StoreLocation::parse(&url)?)
        }
    }
}

/// Runs `test` with [`fresh`] giving PostgreSQL stores (skipped, saying why, when no
/// server can start outside CI).
fn on_postgres(test: fn()) {
    let Some(server) = TestPostgres::shared() else {
        return;
    };
    POSTGRES.with(|p| p.set(Some(server)));
    test();
}

/// The same tests again, each on PostgreSQL.
macro_rules! on_postgres_too {
    ($($name:ident),* $(,)?) => {
        mod postgres {
            $(
                #[test]
                fn $name() {
                    super::on_postgres(super::$name)
                }
            )*
        }
    };
}

on_postgres_too!(
    a_view_remembers_what_is_seen_where_it_is_seen,
    todays_view_overrides_a_correction_elsewhere,
    a_correction_where_the_object_is_seen_stays_a_correction,
    empty_receptacles_and_objects_out_of_view_stay_remembered,
    a_scene_reads_only_the_rows_of_its_receptacles_and_objects,
    an_object_may_be_remembered_in_several_receptacles,
    a_placement_moves_what_consor_placed_or_saw_but_not_a_correction,
    placing_where_an_object_is_remembered_only_refreshes_the_time,
    a_correction_moves_the_object_from_everywhere,
    names_match_by_key_and_show_as_last_given,
    invalid_items_are_named_and_nothing_is_written,
    reads_of_an_unknown_home_make_nothing,
    homes_are_made_on_first_write_and_stamped_by_the_last,
    homes_never_share_memories,
    forgetting_a_home_a_receptacle_or_an_object,
    past_the_receptacle_limit_the_least_recently_seen_go_with_their_rows,
    past_the_row_limit_the_oldest_rows_go_and_are_counted,
    past_the_byte_limit_the_oldest_rows_go,
    the_summary_serializes_with_its_field_names,
);

fn home(name: &str) -> HomeName {
    HomeName::new(name).unwrap()
}

fn receptacle(name: &str) -> ReceptacleName {
    ReceptacleName::new(name).unwrap()
}

fn object(name: &str) -> ObjectName {
    ObjectName::new(name).unwrap()
}

fn view(receptacles: &[(&str, &[&str])]) -> Vec<(ReceptacleName, Vec<ObjectName>)> {
    receptacles
        .iter()
        .map(|(r, objects)| (receptacle(r), objects.iter().map(|o| object(o)).collect()))
        .collect()
}

fn pairs(items: &[(&str, &str)]) -> Vec<(ObjectName, ReceptacleName)> {
    items
        .iter()
        .map(|(o, r)| (object(o), receptacle(r)))
        .collect()
}

fn placements(items: &[(&str, &str, f64)]) -> Vec<(ObjectName, ReceptacleName, f64)> {
    items
        .iter()
        .map(|(o, r, p)| (object(o), receptacle(r), *p))
        .collect()
}

/// (object, receptacle, source) of every row, in the store's order.
fn rows(store: &HomeStore, name: &HomeName) -> Vec<(String, String, MemorySource)> {
    store
        .remembered(name)
        .unwrap()
        .into_iter()
        .map(|m| (m.object, m.receptacle, m.source))
        .collect()
}

/// A store in memory whose home "flat" has seen `receptacles` once, at time 100.
fn flat_seeing(receptacles: &[(&str, &[&str])]) -> (HomeStore, HomeName) {
    let store = fresh().unwrap();
    let h = home("flat");
    store.record_view(&h, &view(receptacles), 100).unwrap();
    (store, h)
}

/// (object, receptacle) of each remembered row, in order.
fn places(remembered: Vec<Remembered>) -> Vec<(String, String)> {
    remembered
        .into_iter()
        .map(|m| (m.object, m.receptacle))
        .collect()
}

fn row(object: &str, receptacle: &str, source: MemorySource) -> (String, String, MemorySource) {
    (object.to_string(), receptacle.to_string(), source)
}

fn invalid(r: Result<impl std::fmt::Debug, HomeError>) -> String {
    match r {
        Err(HomeError::Invalid(m)) => m,
        other => panic!("expected HomeError::Invalid, got {other:?}"),
    }
}

#[test]
fn a_view_remembers_what_is_seen_where_it_is_seen() {
    let store = fresh().unwrap();
    let h = home("flat");
    let done = store
        .record_view(
            &h,
            &view(&[("Pantry", &["rice", "Oat Milk"]), ("fridge", &["eggs"])]),
            100,
        )
        .unwrap();
    assert_eq!(
        done,
        Recorded {
            rows: 3,
            evicted: 0
        }
    );
    let remembered = store.remembered(&h).unwrap();
    assert_eq!(
        remembered,
        vec![
            Remembered {
                object: "eggs".into(),
                receptacle: "fridge".into(),
                source: MemorySource::Seen,
                probability: None,
                at: 100,
            },
            Remembered {
                object: "Oat Milk".into(),
                receptacle: "Pantry".into(),
                source: MemorySource::Seen,
                probability: None,
                at: 100,
            },
            Remembered {
                object: "rice".into(),
                receptacle: "Pantry".into(),
                source: MemorySource::Seen,
                probability: None,
                at: 100,
            },
        ]
    );
    // Seen somewhere else today: forgotten where it was.
    store
        .record_view(&h, &view(&[("fridge", &["rice"])]), 200)
        .unwrap();
    assert_eq!(
        rows(&store, &h),
        vec![
            row("eggs", "fridge", MemorySource::Seen),
            row("rice", "fridge", MemorySource::Seen),
            row("Oat Milk", "Pantry", MemorySource::Seen),
        ]
    );
}

#[test]
fn todays_view_overrides_a_correction_elsewhere() {
    let store = fresh().unwrap();
    let h = home("flat");
    store
        .record_corrections(&h, &pairs(&[("mug", "cupboard")]), 100)
        .unwrap();
    store
        .record_view(&h, &view(&[("sink", &["mug"])]), 200)
        .unwrap();
    assert_eq!(
        rows(&store, &h),
        vec![row("mug", "sink", MemorySource::Seen)]
    );
}

#[test]
fn a_correction_where_the_object_is_seen_stays_a_correction() {
    let store = fresh().unwrap();
    let h = home("flat");
    store
        .record_corrections(&h, &pairs(&[("mug", "cupboard")]), 100)
        .unwrap();
    store
        .record_view(&h, &view(&[("Cupboard", &["MUG"])]), 200)
        .unwrap();
    let remembered = store.remembered(&h).unwrap();
    assert_eq!(remembered.len(), 1);
    assert_eq!(remembered[0].source, MemorySource::Corrected);
    assert_eq!(remembered[0].at, 200);
    // Names as last given.
    assert_eq!(remembered[0].object, "MUG");
    assert_eq!(remembered[0].receptacle, "Cupboard");
}

#[test]
fn empty_receptacles_and_objects_out_of_view_stay_remembered() {
    let store = fresh().unwrap();
    let h = home("flat");
    store
        .record_view(
            &h,
            &view(&[("rack", &["plate", "bowl"]), ("shelf", &["book"])]),
            100,
        )
        .unwrap();
    // The dishes are in use: the rack is empty today, the shelf not in view.
    store
        .record_view(&h, &view(&[("rack", &[]), ("desk", &["pen"])]), 200)
        .unwrap();
    assert_eq!(
        rows(&store, &h),
        vec![
            row("pen", "desk", MemorySource::Seen),
            row("bowl", "rack", MemorySource::Seen),
            row("plate", "rack", MemorySource::Seen),
            row("book", "shelf", MemorySource::Seen),
        ]
    );
    let summary = store.summary(&h).unwrap().unwrap();
    let seen: Vec<(&str, Option<i64>)> = summary
        .receptacles
        .iter()
        .map(|r| (r.name.as_str(), r.last_seen))
        .collect();
    assert_eq!(
        seen,
        vec![
            ("desk", Some(200)),
            ("rack", Some(200)),
            ("shelf", Some(100))
        ]
    );
}

#[test]
fn a_scene_reads_only_the_rows_of_its_receptacles_and_objects() {
    let (store, h) = flat_seeing(&[
        ("rack", &["plate", "bowl"]),
        ("Top Shelf", &["book", "lamp"]),
        ("desk", &["pen"]),
    ]);
    store
        .record_view(&home("other"), &view(&[("rack", &["cup"])]), 100)
        .unwrap();
    let about = |receptacles: &[&str], objects: &[&str]| {
        let receptacles: Vec<ReceptacleName> = receptacles.iter().map(|r| receptacle(r)).collect();
        let objects: Vec<ObjectName> = objects.iter().map(|o| object(o)).collect();
        places(store.remembered_about(&h, &receptacles, &objects).unwrap())
    };
    let pair = |o: &str, r: &str| (o.to_string(), r.to_string());
    // by receptacle (matched by key), and by object wherever it is
    assert_eq!(
        about(&["top  shelf"], &["PEN"]),
        vec![
            pair("pen", "desk"),
            pair("book", "Top Shelf"),
            pair("lamp", "Top Shelf")
        ]
    );
    assert_eq!(
        about(&["rack"], &[]),
        vec![pair("bowl", "rack"), pair("plate", "rack")]
    );
    assert_eq!(about(&["garage"], &["hammer"]), vec![]);
    assert_eq!(about(&[], &[]), vec![]);
    assert!(store
        .remembered_about(&home("nobody"), &[receptacle("rack")], &[object("cup")])
        .unwrap()
        .is_empty());
    // the same rows as the whole home's, in its order
    let all = places(store.remembered(&h).unwrap());
    assert_eq!(about(&["rack", "desk", "top shelf"], &[]), all);
}

#[test]
fn an_object_may_be_remembered_in_several_receptacles() {
    let store = fresh().unwrap();
    let h = home("flat");
    store
        .record_view(
            &h,
            &view(&[("desk", &["mug"]), ("sink", &["mug"]), ("shelf", &["mug"])]),
            100,
        )
        .unwrap();
    // Two mugs today: the third place is forgotten, the other two stay.
    let done = store
        .record_view(
            &h,
            &view(&[("desk", &["mug"]), ("sink", &["Mug", "mug"])]),
            200,
        )
        .unwrap();
    assert_eq!(done.rows, 2);
    assert_eq!(
        rows(&store, &h),
        vec![
            row("mug", "desk", MemorySource::Seen),
            row("mug", "sink", MemorySource::Seen),
        ]
    );
}

#[test]
fn a_placement_moves_what_consor_placed_or_saw_but_not_a_correction() {
    let store = fresh().unwrap();
    let h = home("flat");
    store
        .record_view(&h, &view(&[("pantry", &["rice"])]), 100)
        .unwrap();
    store
        .record_corrections(&h, &pairs(&[("tea", "tin")]), 100)
        .unwrap();
    store
        .record_placements(&h, &placements(&[("flour", "bin", 0.5)]), 100)
        .unwrap();
    let done = store
        .record_placements(
            &h,
            &placements(&[
                ("rice", "cupboard", 0.8),
                ("flour", "cupboard", 0.6),
                ("tea", "cupboard", 0.9),
            ]),
            200,
        )
        .unwrap();
    assert_eq!(
        done,
        Recorded {
            rows: 3,
            evicted: 0
        }
    );
    let remembered = store.remembered(&h).unwrap();
    let found: Vec<(&str, &str, MemorySource, Option<f64>)> = remembered
        .iter()
        .map(|m| {
            (
                m.object.as_str(),
                m.receptacle.as_str(),
                m.source,
                m.probability,
            )
        })
        .collect();
    assert_eq!(
        found,
        vec![
            ("flour", "cupboard", MemorySource::Placed, Some(0.6)),
            ("rice", "cupboard", MemorySource::Placed, Some(0.8)),
            ("tea", "cupboard", MemorySource::Placed, Some(0.9)),
            ("tea", "tin", MemorySource::Corrected, None),
        ]
    );
    // A receptacle first named by a placement has never been seen.
    let summary = store.summary(&h).unwrap().unwrap();
    let cupboard = summary
        .receptacles
        .iter()
        .find(|r| r.name == "cupboard")
        .unwrap();
    assert_eq!(cupboard.last_seen, None);
    // The pantry was seen and stays, empty.
    let pantry = summary
        .receptacles
        .iter()
        .find(|r| r.name == "pantry")
        .unwrap();
    assert_eq!((pantry.last_seen, pantry.objects.len()), (Some(100), 0));
}

#[test]
fn placing_where_an_object_is_remembered_only_refreshes_the_time() {
    let store = fresh().unwrap();
    let h = home("flat");
    store
        .record_view(&h, &view(&[("fridge", &["milk"])]), 100)
        .unwrap();
    store
        .record_corrections(&h, &pairs(&[("tea", "tin")]), 100)
        .unwrap();
    store
        .record_placements(&h, &placements(&[("jam", "fridge", 0.3)]), 100)
        .unwrap();
    store
        .record_placements(
            &h,
            &placements(&[
                ("milk", "fridge", 0.9),
                ("tea", "tin", 0.2),
                ("jam", "fridge", 0.7),
            ]),
            300,
        )
        .unwrap();
    let found: Vec<(String, MemorySource, Option<f64>, i64)> = store
        .remembered(&h)
        .unwrap()
        .into_iter()
        .map(|m| (m.object, m.source, m.probability, m.at))
        .collect();
    assert_eq!(
        found,
        vec![
            ("jam".to_string(), MemorySource::Placed, Some(0.3), 300),
            ("milk".to_string(), MemorySource::Seen, None, 300),
            ("tea".to_string(), MemorySource::Corrected, None, 300),
        ]
    );
}

#[test]
fn a_correction_moves_the_object_from_everywhere() {
    let store = fresh().unwrap();
    let h = home("flat");
    store
        .record_view(&h, &view(&[("desk", &["mug"]), ("sink", &["mug"])]), 100)
        .unwrap();
    store
        .record_placements(&h, &placements(&[("mug", "rack", 0.4)]), 150)
        .unwrap();
    store
        .record_corrections(&h, &pairs(&[("mug", "tin")]), 160)
        .unwrap();
    let done = store
        .record_corrections(
            &h,
            &pairs(&[("Mug", "Cupboard"), ("plate", "cupboard")]),
            200,
        )
        .unwrap();
    assert_eq!(
        done,
        Recorded {
            rows: 2,
            evicted: 0
        }
    );
    let remembered = store.remembered(&h).unwrap();
    assert_eq!(
        remembered,
        vec![
            Remembered {
                object: "Mug".into(),
                // The receptacle as last given, in the second correction.
                receptacle: "cupboard".into(),
                source: MemorySource::Corrected,
                probability: None,
                at: 200,
            },
            Remembered {
                object: "plate".into(),
                receptacle: "cupboard".into(),
                source: MemorySource::Corrected,
                probability: None,
                at: 200,
            },
        ]
    );
    // A confirmation of a placement makes it a correction, without a probability.
    store
        .record_placements(&h, &placements(&[("jar", "shelf", 0.7)]), 300)
        .unwrap();
    store
        .record_corrections(&h, &pairs(&[("jar", "shelf")]), 310)
        .unwrap();
    let jar = store
        .remembered(&h)
        .unwrap()
        .into_iter()
        .find(|m| m.object == "jar")
        .unwrap();
    assert_eq!(
        (jar.source, jar.probability, jar.at),
        (MemorySource::Corrected, None, 310)
    );
}

#[test]
fn names_match_by_key_and_show_as_last_given() {
    let store = fresh().unwrap();
    let h = home("flat");
    store
        .record_view(&h, &view(&[("top drawer", &["oat milk"])]), 100)
        .unwrap();
    store
        .record_view(&h, &view(&[("  Top   Drawer ", &["Oat  MILK"])]), 200)
        .unwrap();
    assert_eq!(
        rows(&store, &h),
        vec![row("Oat  MILK", "Top   Drawer", MemorySource::Seen)]
    );
    // Renaming a receptacle renames it in the rows a view does not touch.
    store
        .record_corrections(&h, &pairs(&[("tea", "top drawer")]), 300)
        .unwrap();
    store
        .record_view(&h, &view(&[("Top Drawer", &[])]), 400)
        .unwrap();
    assert_eq!(
        rows(&store, &h),
        vec![
            row("Oat  MILK", "Top Drawer", MemorySource::Seen),
            row("tea", "Top Drawer", MemorySource::Corrected),
        ]
    );
    let summary = store.summary(&h).unwrap().unwrap();
    assert_eq!(summary.receptacles.len(), 1);
    assert_eq!(summary.receptacles[0].name, "Top Drawer");
    // One receptacle given twice in a view is one receptacle, named as given last.
    let done = store
        .record_view(
            &h,
            &view(&[("desk", &["pen"]), ("DESK", &["ink", "Pen"])]),
            500,
        )
        .unwrap();
    assert_eq!(done.rows, 2);
    let on_desk: Vec<_> = rows(&store, &h)
        .into_iter()
        .filter(|(_, r, _)| r == "DESK")
        .collect();
    assert_eq!(
        on_desk,
        vec![
            row("ink", "DESK", MemorySource::Seen),
            row("Pen", "DESK", MemorySource::Seen)
        ]
    );
    let bytes: usize = store
        .remembered(&h)
        .unwrap()
        .iter()
        .map(|m| m.object.len() + m.receptacle.len())
        .sum();
    assert_eq!(store.summary(&h).unwrap().unwrap().bytes, bytes);
}

#[test]
fn invalid_items_are_named_and_nothing_is_written() {
    let store = fresh().unwrap();
    let h = home("flat");
    // Names are checked as the store's types are made, with the scenes' messages.
    let bad_object = invalid(view_of_names(&[
        ("shelf", vec!["book"]),
        ("desk", vec!["pen", "ink\u{1b}[2J"]),
    ]));
    assert!(
        bad_object.starts_with("object name \"ink\\u{1b}[2J\" contains a control character"),
        "{bad_object}"
    );
    let empty = invalid(view_of_names::<_, &str>(&[(" \t ", vec![])]));
    assert!(empty.starts_with("receptacle name "), "{empty}");
    assert!(empty.ends_with("is empty"), "{empty}");
    // the scenes' limit: a receptacle name of at most 100 characters
    let long = "x".repeat(101);
    let too_long = invalid(ReceptacleName::new(&long).map_err(HomeError::from));
    assert!(
        too_long.contains("101 characters long; at most 100"),
        "{too_long}"
    );
    assert!(too_long.contains('…'), "a long name is cut: {too_long}");
    for p in [f64::NAN, f64::INFINITY, -0.1, 1.5] {
        let m = invalid(store.record_placements(
            &h,
            &placements(&[("mug", "rack", 0.5), ("cup", "rack", p)]),
            100,
        ));
        assert!(m.contains("\"cup\"") && m.contains("[0, 1]"), "{m}");
    }
    let empty_object = invalid(ObjectName::new("").map_err(HomeError::from));
    assert!(
        empty_object.starts_with("object name \"\""),
        "{empty_object}"
    );
    // Not even the home was made.
    assert_eq!(store.home_count().unwrap(), 0);
    assert!(store.remembered(&h).unwrap().is_empty());
    assert!(store.summary(&h).unwrap().is_none());
    // Probabilities at the ends are valid.
    store
        .record_placements(
            &h,
            &placements(&[("mug", "rack", 0.0), ("cup", "rack", 1.0)]),
            100,
        )
        .unwrap();
}

#[test]
fn reads_of_an_unknown_home_make_nothing() {
    let store = fresh().unwrap();
    let h = home("nobody");
    assert!(store.remembered(&h).unwrap().is_empty());
    assert!(store.summary(&h).unwrap().is_none());
    assert!(!store.forget_home(&h).unwrap());
    assert_eq!(
        store.forget_receptacle(&h, &receptacle("shelf")).unwrap(),
        0
    );
    assert_eq!(store.forget_object(&h, &object("mug")).unwrap(), 0);
    assert_eq!(store.home_count().unwrap(), 0);
}

#[test]
fn homes_are_made_on_first_write_and_stamped_by_the_last() {
    let store = fresh().unwrap();
    let h = home("flat");
    store.record_view(&h, &[], 100).unwrap();
    store
        .record_corrections(&h, &pairs(&[("mug", "rack")]), 250)
        .unwrap();
    let summary = store.summary(&h).unwrap().unwrap();
    assert_eq!((summary.created, summary.updated), (100, 250));
    assert_eq!(summary.name, "flat");
    assert_eq!(store.home_count().unwrap(), 1);
}

#[test]
fn homes_never_share_memories() {
    let store = fresh().unwrap();
    let (a, b) = (home("a"), home("b"));
    store
        .record_view(&a, &view(&[("shelf", &["mug", "book"])]), 100)
        .unwrap();
    store
        .record_view(&b, &view(&[("shelf", &["mug"]), ("desk", &["pen"])]), 100)
        .unwrap();
    // Seen, placed and corrected elsewhere in b: a's memory of the mug stays.
    store
        .record_view(&b, &view(&[("sink", &["mug"])]), 200)
        .unwrap();
    store
        .record_placements(&b, &placements(&[("book", "desk", 0.5)]), 200)
        .unwrap();
    store
        .record_corrections(&b, &pairs(&[("mug", "rack")]), 200)
        .unwrap();
    assert_eq!(
        rows(&store, &a),
        vec![
            row("book", "shelf", MemorySource::Seen),
            row("mug", "shelf", MemorySource::Seen)
        ]
    );
    assert_eq!(store.forget_object(&b, &object("book")).unwrap(), 1);
    assert_eq!(
        store.forget_receptacle(&b, &receptacle("shelf")).unwrap(),
        0
    );
    assert_eq!(rows(&store, &a).len(), 2);
    assert!(store.forget_home(&b).unwrap());
    assert_eq!(rows(&store, &a).len(), 2);
    assert_eq!(store.home_count().unwrap(), 1);
    // The limits are a home's own: b filling up evicts nothing of a's.
    let store = store.with_limits(MemoryLimits {
        receptacles: 2,
        objects: 3,
        bytes: 1 << 20,
    });
    let full = store
        .record_view(
            &b,
            &view(&[("x", &["1", "2"]), ("y", &["3", "4"]), ("z", &["5"])]),
            300,
        )
        .unwrap();
    assert_eq!(full.evicted, 2);
    assert_eq!(rows(&store, &a).len(), 2);
    assert_eq!(store.summary(&a).unwrap().unwrap().evicted, 0);
}

#[test]
fn forgetting_a_home_a_receptacle_or_an_object() {
    let (store, h) = flat_seeing(&[
        ("shelf", &["mug", "book"]),
        ("desk", &["mug", "pen"]),
        ("bin", &[]),
    ]);
    assert_eq!(store.forget_object(&h, &object(" MUG ")).unwrap(), 2);
    assert_eq!(
        rows(&store, &h),
        vec![
            row("pen", "desk", MemorySource::Seen),
            row("book", "shelf", MemorySource::Seen)
        ]
    );
    assert_eq!(
        store.forget_receptacle(&h, &receptacle("Shelf")).unwrap(),
        1
    );
    assert_eq!(store.forget_receptacle(&h, &receptacle("bin")).unwrap(), 0);
    let summary = store.summary(&h).unwrap().unwrap();
    let names: Vec<&str> = summary
        .receptacles
        .iter()
        .map(|r| r.name.as_str())
        .collect();
    assert_eq!(names, vec!["desk"]);
    assert!(invalid(ObjectName::new("").map_err(HomeError::from)).starts_with("object name"));
    assert!(store.forget_home(&h).unwrap());
    assert!(!store.forget_home(&h).unwrap());
    assert!(store.summary(&h).unwrap().is_none());
    assert_eq!(store.home_count().unwrap(), 0);
}

#[test]
fn past_the_receptacle_limit_the_least_recently_seen_go_with_their_rows() {
    let store = fresh().unwrap().with_limits(MemoryLimits {
        receptacles: 2,
        ..MemoryLimits::default()
    });
    let h = home("flat");
    store
        .record_view(&h, &view(&[("a", &["1", "2"]), ("b", &["3"])]), 100)
        .unwrap();
    store.record_view(&h, &view(&[("a", &[])]), 200).unwrap();
    // c is new at 300; b was last seen at 100, a at 200.
    let done = store
        .record_corrections(&h, &pairs(&[("4", "c")]), 300)
        .unwrap();
    assert_eq!(
        done,
        Recorded {
            rows: 1,
            evicted: 1
        }
    );
    assert_eq!(
        rows(&store, &h),
        vec![
            row("1", "a", MemorySource::Seen),
            row("2", "a", MemorySource::Seen),
            row("4", "c", MemorySource::Corrected),
        ]
    );
    let summary = store.summary(&h).unwrap().unwrap();
    assert_eq!(summary.receptacles.len(), 2);
    assert_eq!(summary.evicted, 1);
}

#[test]
fn past_the_row_limit_the_oldest_rows_go_and_are_counted() {
    let store = fresh().unwrap().with_limits(MemoryLimits {
        objects: 3,
        ..MemoryLimits::default()
    });
    let h = home("flat");
    store
        .record_view(&h, &view(&[("shelf", &["a", "b"])]), 100)
        .unwrap();
    store
        .record_view(&h, &view(&[("desk", &["c"])]), 200)
        .unwrap();
    let done = store
        .record_view(&h, &view(&[("bin", &["d", "e"])]), 300)
        .unwrap();
    assert_eq!(
        done,
        Recorded {
            rows: 2,
            evicted: 2
        }
    );
    assert_eq!(
        rows(&store, &h),
        vec![
            row("d", "bin", MemorySource::Seen),
            row("e", "bin", MemorySource::Seen),
            row("c", "desk", MemorySource::Seen),
        ]
    );
    // A write larger than the limit by itself: its last rows stay.
    let done = store
        .record_view(&h, &view(&[("box", &["f", "g", "h", "i", "j"])]), 400)
        .unwrap();
    assert_eq!(
        done,
        Recorded {
            rows: 5,
            evicted: 5
        }
    );
    assert_eq!(
        rows(&store, &h),
        vec![
            row("h", "box", MemorySource::Seen),
            row("i", "box", MemorySource::Seen),
            row("j", "box", MemorySource::Seen),
        ]
    );
    let summary = store.summary(&h).unwrap().unwrap();
    assert_eq!(summary.evicted, 7);
    assert_eq!(summary.limits.objects, 3);
}

#[test]
fn past_the_byte_limit_the_oldest_rows_go() {
    // Each row below is 10 bytes: a 5-byte object in a 5-byte receptacle.
    let store = fresh().unwrap().with_limits(MemoryLimits {
        bytes: 25,
        ..MemoryLimits::default()
    });
    let h = home("flat");
    store
        .record_corrections(&h, &pairs(&[("obj-1", "box-a"), ("obj-2", "box-a")]), 100)
        .unwrap();
    assert_eq!(store.summary(&h).unwrap().unwrap().bytes, 20);
    let done = store
        .record_corrections(&h, &pairs(&[("obj-3", "box-b")]), 200)
        .unwrap();
    assert_eq!(done.evicted, 1);
    assert_eq!(
        rows(&store, &h),
        vec![
            row("obj-2", "box-a", MemorySource::Corrected),
            row("obj-3", "box-b", MemorySource::Corrected),
        ]
    );
    // Bytes, not characters: "é" is two.
    store
        .record_corrections(&h, &pairs(&[("éé", "box-c")]), 300)
        .unwrap();
    let summary = store.summary(&h).unwrap().unwrap();
    assert_eq!(summary.bytes, 19);
    assert_eq!(summary.evicted, 2);
}

#[test]
fn the_summary_serializes_with_its_field_names() {
    let store = fresh().unwrap();
    let h = home("flat");
    store
        .record_view(&h, &view(&[("shelf", &["mug"])]), 100)
        .unwrap();
    store
        .record_placements(&h, &placements(&[("cup", "rack", 0.25)]), 110)
        .unwrap();
    let summary = store.summary(&h).unwrap().unwrap();
    let json = serde_json::to_value(&summary).unwrap();
    assert_eq!(
        json,
        serde_json::json!({
            "name": "flat",
            "created": 100,
            "updated": 110,
            "receptacles": [
                {"name": "rack", "last_seen": null, "objects": [
                    {"object": "cup", "receptacle": "rack", "source": "placed",
                     "probability": 0.25, "at": 110}
                ]},
                {"name": "shelf", "last_seen": 100, "objects": [
                    {"object": "mug", "receptacle": "shelf", "source": "seen",
                     "probability": null, "at": 100}
                ]}
            ],
            "evicted": 0,
            "limits": {"receptacles": 500, "objects": 5000, "bytes": 2097152},
            "bytes": 15
        })
    );
    assert_eq!(
        serde_json::to_value(Recorded {
            rows: 2,
            evicted: 1
        })
        .unwrap(),
        serde_json::json!({"rows": 2, "evicted": 1})
    );
}

fn user_version(path: &Path) -> i64 {
    let c = rusqlite::Connection::open(path).unwrap();
    c.pragma_query_value(None, "user_version", |r| r.get(0))
        .unwrap()
}

#[test]
fn a_fresh_file_is_made_and_reopening_keeps_what_it_holds() {
    let dir = tempfile::tempdir().unwrap();
    // Its folder is made too.
    let path = dir.path().join("data/consor/homes.sqlite");
    let h = home("flat");
    {
        let store = HomeStore::open(&path).unwrap();
        store
            .record_view(&h, &view(&[("shelf", &["mug"])]), 100)
            .unwrap();
        store
            .record_placements(&h, &placements(&[("cup", "rack", 0.5)]), 110)
            .unwrap();
    }
    assert_eq!(user_version(&path), SCHEMA_VERSION);
    let c = rusqlite::Connection::open(&path).unwrap();
    let mode: String = c
        .pragma_query_value(None, "journal_mode", |r| r.get(0))
        .unwrap();
    assert_eq!(mode, "wal");
    drop(c);
    let store = HomeStore::open(&path).unwrap();
    assert_eq!(
        rows(&store, &h),
        vec![
            row("cup", "rack", MemorySource::Placed),
            row("mug", "shelf", MemorySource::Seen)
        ]
    );
    assert_eq!(store.summary(&h).unwrap().unwrap().updated, 110);
}

#[test]
fn a_version_0_file_is_migrated() {
    let dir = tempfile::tempdir().unwrap();
    // An empty file, and a database with no tables yet: both at version 0.
    let empty = dir.path().join("empty.sqlite");
    std::fs::write(&empty, b"").unwrap();
    let blank = dir.path().join("blank.sqlite");
    rusqlite::Connection::open(&blank)
        .unwrap()
        .execute_batch("PRAGMA user_version = 0; VACUUM;")
        .unwrap();
    for path in [empty, blank] {
        assert_eq!(user_version(&path), 0);
        let store = HomeStore::open(&path).unwrap();
        store
            .record_corrections(&home("flat"), &pairs(&[("mug", "rack")]), 1)
            .unwrap();
        drop(store);
        assert_eq!(user_version(&path), SCHEMA_VERSION);
    }
}

#[test]
fn a_store_from_a_newer_consor_is_refused_and_left_alone() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("homes.sqlite");
    rusqlite::Connection::open(&path)
        .unwrap()
        .execute_batch("CREATE TABLE future (x); PRAGMA user_version = 99;")
        .unwrap();
    let before = std::fs::read(&path).unwrap();
    match HomeStore::open(&path) {
        Err(HomeError::NewerSchema { found, supported }) => {
            assert_eq!((found, supported), (99, SCHEMA_VERSION));
        }
        other => panic!("expected NewerSchema, got {other:?}"),
    }
    let message = HomeStore::open(&path).unwrap_err().to_string();
    assert!(message.contains("version 99"), "{message}");
    assert_eq!(
        std::fs::read(&path).unwrap(),
        before,
        "the file was changed"
    );
    assert!(!dir.path().join("homes.sqlite-wal").exists());
}

#[test]
fn a_file_that_is_not_a_store_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("homes.sqlite");
    std::fs::write(&path, vec![b'x'; 4096]).unwrap();
    let e = HomeStore::open(&path).unwrap_err();
    assert!(matches!(e, HomeError::Open { .. }), "{e:?}");
    assert!(e.to_string().contains("homes.sqlite"), "{e}");
}

#[test]
fn stores_open_on_one_file_in_several_threads_lose_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("homes.sqlite");
    HomeStore::open(&path).unwrap();
    let writers: Vec<_> = (0..4)
        .map(|t| {
            let path = path.clone();
            std::thread::spawn(move || {
                let store = HomeStore::open(&path).unwrap();
                let h = home(&format!("home-{t}"));
                for i in 0..25 {
                    let object = format!("thing {i}");
                    store
                        .record_view(
                            &h,
                            &view_of_names(&[(format!("shelf {i}"), vec![object])]).unwrap(),
                            i,
                        )
                        .unwrap();
                }
            })
        })
        .collect();
    for w in writers {
        w.join().unwrap();
    }
    let store = HomeStore::open(&path).unwrap();
    assert_eq!(store.home_count().unwrap(), 4);
    for t in 0..4 {
        assert_eq!(
            store.remembered(&home(&format!("home-{t}"))).unwrap().len(),
            25
        );
    }
}

const CHILD_STORE: &str = "CONSOR_HOME_CHILD_STORE";
const CHILD_FIRST: &str = "CONSOR_HOME_CHILD_FIRST";
const BATCH_RECEPTACLES: usize = 20;
const BATCH_OBJECTS: usize = 5;

/// Batch `batch`'s view: every name says which batch wrote it.
fn batch_view(batch: u64) -> Vec<(String, Vec<String>)> {
    (0..BATCH_RECEPTACLES)
        .map(|r| {
            let objects = (0..BATCH_OBJECTS)
                .map(|o| format!("batch {batch} shelf {r} thing {o}"))
                .collect();
            (format!("batch {batch} shelf {r}"), objects)
        })
        .collect()
}

/// The writer that `killed_writers_lose_no_committed_batch` runs as a child process
/// and kills; does nothing run any other way.
#[test]
#[ignore = "run as a child process by killed_writers_lose_no_committed_batch"]
fn child_writer() {
    let Some(path) = std::env::var_os(CHILD_STORE) else {
        return;
    };
    let first: u64 = std::env::var(CHILD_FIRST)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let location = StoreLocation::parse(path.to_str().unwrap()).unwrap();
    let store = HomeStore::open_location(&location)
        .unwrap()
        .with_limits(MemoryLimits {
            receptacles: usize::MAX,
            objects: usize::MAX,
            bytes: usize::MAX,
        });
    let h = home("killed");
    let mut out = std::io::stdout().lock();
    for batch in first.. {
        store
            .record_view(
                &h,
                &view_of_names(&batch_view(batch)).unwrap(),
                batch as i64,
            )
            .unwrap();
        // Once the parent is gone, the write fails and the writer stops.
        writeln!(out, "committed {batch}").unwrap();
        out.flush().unwrap();
    }
}

/// A child killed however the test ends.
struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn killed_writers_lose_no_committed_batch() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("homes.sqlite");
    killed_writers_on(path.to_str().unwrap(), || {
        let check = rusqlite::Connection::open(&path).unwrap();
        let integrity: String = check
            .query_row("PRAGMA integrity_check", [], |r| r.get(0))
            .unwrap();
        assert_eq!(integrity, "ok");
    });
}

#[test]
fn killed_writers_lose_no_committed_batch_on_postgres() {
    let Some(server) = TestPostgres::shared() else {
        return;
    };
    killed_writers_on(&server.fresh_database().unwrap(), || {});
}

/// Writers on the store at `location` killed three times at different points; every
/// batch they reported committed is there in full, `check` holds after each.
fn killed_writers_on(location: &str, check: impl Fn()) {
    let path = location;
    let exe = std::env::current_exe().unwrap();
    let mut first = 0u64;
    // One store, killed three times at different points, each time recovered.
    for (commits, pause_us) in [(30u64, 0u64), (37, 400), (45, 2_500)] {
        let mut child = Killed(
            Command::new(&exe)
                .args(["--exact", "child_writer", "--ignored", "--nocapture"])
                .env(CHILD_STORE, path)
                .env(CHILD_FIRST, first.to_string())
                .stdout(Stdio::piped())
                .stderr(Stdio::inherit())
                .spawn()
                .unwrap(),
        );
        let stdout = child.0.stdout.take().unwrap();
        let (send, committed) = mpsc::channel();
        let reader = std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                // The test harness prints its own lines too.
                if let Some(n) = line.strip_prefix("committed ") {
                    if send.send(n.trim().parse::<u64>().unwrap()).is_err() {
                        break;
                    }
                }
            }
        });
        let mut last = None;
        while last.is_none_or(|n| n < first + commits) {
            match committed.recv_timeout(Duration::from_secs(120)) {
                Ok(n) => last = Some(n),
                Err(e) => panic!("the writer stopped ({e}) after batch {last:?}"),
            }
        }
        std::thread::sleep(Duration::from_micros(pause_us));
        child.0.kill().unwrap();
        assert!(!child.0.wait().unwrap().success());
        // What it reported before it died, still in the pipe.
        last = committed.iter().last().or(last);
        reader.join().unwrap();
        let last = last.unwrap();

        let store = HomeStore::open_location(&StoreLocation::parse(path).unwrap()).unwrap();
        check();
        let mut batches: BTreeMap<u64, usize> = BTreeMap::new();
        for m in store.remembered(&home("killed")).unwrap() {
            let batch = m.object.split(' ').nth(1).unwrap().parse().unwrap();
            *batches.entry(batch).or_default() += 1;
        }
        let whole = BATCH_RECEPTACLES * BATCH_OBJECTS;
        for batch in 0..=last {
            assert_eq!(
                batches.get(&batch),
                Some(&whole),
                "batch {batch} (≤ {last})"
            );
        }
        // The batch being written when it died is all there or not at all.
        for (&batch, &n) in &batches {
            assert!(batch <= last + 1, "batch {batch} after {last}");
            assert_eq!(n, whole, "batch {batch} is partly there");
        }
        let summary = store.summary(&home("killed")).unwrap().unwrap();
        assert_eq!(summary.receptacles.len(), batches.len() * BATCH_RECEPTACLES);
        first = batches.keys().last().map_or(0, |b| b + 1);
    }
}
