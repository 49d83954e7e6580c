//! The load benchmark's own pieces: its scenes, and a small run with hostile clients
//! against an in-process server; its homes, and a small run of home clients.

mod common;

use common::start;
use consor_home::HomeStore;
use consor_load::{
    fill_homes, home_name, home_receptacles, home_scenes, home_token, home_view, run, scenes,
    token_file, HostileKind, LoadConfig, FILL_AT, RECEPTACLES_PER_HOME,
};
use consor_server::homes::{HomesConfig, Tokens};
use consor_server::ServerConfig;
use std::sync::atomic::AtomicUsize;
use std::sync::Arc;
use std::time::Duration;

/// Held by the tests that load a server: one at a time, each has the machine's cores
/// to itself, as its timings (a 1 s request timeout) assume.
static ONE_AT_A_TIME: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

#[test]
fn scenes_are_ten_object_scenes_and_reproducible() {
    let a = scenes(50);
    assert_eq!(a, scenes(50));
    for body in &a {
        let scene = consor_scene::parse_named_scene(body, "load scene").unwrap();
        assert_eq!(scene.objects().len(), 10);
        assert_eq!(scene.table().len(), 3);
        assert_eq!(scene.receptacles().len(), 3);
    }
    assert!(a.iter().collect::<std::collections::HashSet<_>>().len() > 40);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_small_run_counts_every_request_and_refuses_every_hostile_one() {
    let _alone = ONE_AT_A_TIME.lock().await;
    let server = start(ServerConfig {
        request_timeout: Duration::from_millis(1000),
        ..ServerConfig::default()
    })
    .await;
    let done = Arc::new(AtomicUsize::new(0));
    let config = LoadConfig {
        clients: 2,
        requests: 300,
        phase_limit: Duration::from_secs(60),
        hostile: HostileKind::ALL.to_vec(),
        ..LoadConfig::default()
    };
    let report = run(server.addr, None, &config, done.clone()).await.unwrap();
    assert_eq!(report.quiet.requests, 300);
    assert_eq!(report.quiet.errors, 0);
    assert!(
        report.quiet.p50_ms <= report.quiet.p99_ms && report.quiet.p99_ms <= report.quiet.max_ms
    );
    let attack = report.under_attack.unwrap();
    assert_eq!(attack.requests, 300);
    assert_eq!(attack.errors, 0);
    assert_eq!(done.load(std::sync::atomic::Ordering::Relaxed), 600);
    assert_eq!(report.hostile.len(), 6);
    for h in &report.hostile {
        assert!(h.attempts >= 1, "{h:?}");
        assert!(h.refused_every_time(), "{h:?}");
    }
    let codes = |kind: &str| {
        report
            .hostile
            .iter()
            .find(|h| h.kind == kind)
            .unwrap()
            .answered
            .clone()
    };
    assert!(codes("truncated JSON").contains_key(&400));
    assert!(codes("10,000-object scene").contains_key(&422));
    assert!(codes("1 MiB of empty receptacles").contains_key(&422));
    // over the new-token budget: refused before any is embedded
    assert!(codes("500 new 200-character names").contains_key(&422));
    assert!(report.healthy_after);
    assert!(report.memory.is_none());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn new_names_past_the_timeout_get_408_and_the_server_keeps_serving() {
    let _alone = ONE_AT_A_TIME.lock().await;
    // without the new-token budget, the timeout and the embedding deadline bound them
    let server = start(ServerConfig {
        request_timeout: Duration::from_millis(1000),
        max_new_tokens: usize::MAX,
        ..ServerConfig::default()
    })
    .await;
    let config = LoadConfig {
        clients: 1,
        requests: 50,
        phase_limit: Duration::from_secs(60),
        hostile: vec![HostileKind::NewLongNames],
        ..LoadConfig::default()
    };
    let report = run(server.addr, None, &config, Arc::new(AtomicUsize::new(0)))
        .await
        .unwrap();
    let names = &report.hostile[0];
    // 500 names new to the server cannot be embedded within the 1 s timeout
    assert!(names.attempts >= 1);
    assert_eq!(
        names.answered.keys().collect::<Vec<_>>(),
        [&408],
        "{names:?}"
    );
    assert!(report.healthy_after);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn only_loopback_is_measured() {
    let addr: std::net::SocketAddr = "192.0.2.1:80".parse().unwrap();
    let e = run(
        addr,
        None,
        &LoadConfig::default(),
        Arc::new(AtomicUsize::new(0)),
    )
    .await
    .unwrap_err();
    assert!(e.to_string().contains("127.0.0.1 only"));
}

#[test]
fn homes_have_100_receptacles_of_the_rooms_and_a_token_each() {
    let receptacles = home_receptacles();
    assert_eq!(receptacles.len(), RECEPTACLES_PER_HOME);
    let names: std::collections::HashSet<_> = receptacles.iter().map(|(_, n)| n).collect();
    assert_eq!(names.len(), RECEPTACLES_PER_HOME);
    assert!(names.contains(&"pantry 7".to_string()));
    assert!(names.contains(&"fridge shelf 3".to_string()));
    let mut empty = 0;
    for h in 0..20 {
        let view = home_view(h);
        assert_eq!(view, home_view(h));
        assert_eq!(view.len(), RECEPTACLES_PER_HOME);
        let mut objects = std::collections::HashSet::new();
        for (_, held) in &view {
            assert!(
                held.is_empty() || (5..=10).contains(&held.len()),
                "{held:?}"
            );
            empty += usize::from(held.is_empty());
            // no object of a home in two receptacles
            for o in held {
                assert!(objects.insert(o.clone()), "{o}");
            }
        }
    }
    let view = home_view(0);
    assert_eq!(view[0].0, "pantry 1");
    assert!(
        view[1].1.iter().all(|o| o.starts_with("spare ")),
        "{view:?}"
    );
    // a few empty receptacles, not many
    assert!((20..=200).contains(&empty), "{empty}");
    assert_ne!(home_view(0), home_view(1));
    let store = HomeStore::in_memory().unwrap();
    let objects = fill_homes(&store, 0..2, 2).unwrap();
    let expected: usize = (0..2).flat_map(home_view).map(|(_, held)| held.len()).sum();
    assert_eq!(objects, expected);
    let home = consor_home::HomeName::new("home-0001").unwrap();
    let remembered = store.remembered(&home).unwrap();
    assert_eq!(
        remembered.len(),
        home_view(1).iter().map(|(_, h)| h.len()).sum::<usize>()
    );
    assert!(remembered.iter().all(|m| m.at == FILL_AT));
    assert_eq!(home_name(0, 1000), "home-0000");
    assert_eq!(home_name(999, 1000), "home-0999");
    assert_eq!(home_name(12_345, 20_000), "home-12345");
    let tokens = Tokens::parse(&token_file(1000)).unwrap();
    // one a home, and `*`
    assert_eq!(tokens.len(), 1001);
    assert!(home_token(0, 1000).len() >= 16);
    assert_ne!(home_token(0, 1000), home_token(1, 1000));
    for body in home_scenes(50) {
        let scene = consor_scene::parse_named_scene(&body, "home scene").unwrap();
        assert_eq!(scene.objects().len(), 10);
        assert_eq!(scene.table().len(), 3);
        assert_eq!(scene.receptacles().len(), 3);
        for r in scene.receptacles() {
            assert!(names.contains(&r.name), "{}", r.name);
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn home_clients_arrange_in_their_homes_and_each_hostile_home_kind_gets_its_code() {
    let _alone = ONE_AT_A_TIME.lock().await;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("homes.sqlite");
    // The homes of the benchmark, but only the first receptacle of each room holds
    // anything (the room's items, names the server knows): the other receptacles'
    // objects (`spare rice`) would be new names to embed, for minutes on a cold name
    // cache.
    let store = HomeStore::open(&path).unwrap();
    for i in 0..3 {
        let view: Vec<(String, Vec<String>)> = home_view(i)
            .into_iter()
            .map(|(r, held)| match r.ends_with(" 1") {
                true => (r, held),
                false => (r, Vec::new()),
            })
            .collect();
        let home = consor_home::HomeName::new(&home_name(i, 3)).unwrap();
        let view = consor_home::view_of_names(&view).unwrap();
        store.record_view(&home, &view, FILL_AT).unwrap();
    }
    drop(store);
    // The receptacles' names (`pantry 7`) may be new to the name cache: the first
    // requests may load the embedding and embed them, so no short timeout here.
    let server = start(ServerConfig {
        request_timeout: Duration::from_secs(60),
        homes: HomesConfig {
            store: Some(path.clone().into()),
            tokens: Some(Tokens::parse(&token_file(3)).unwrap()),
            ..HomesConfig::default()
        },
        ..ServerConfig::default()
    })
    .await;
    let config = LoadConfig {
        clients: 2,
        requests: 30,
        phase_limit: Duration::from_secs(60),
        hostile: HostileKind::HOMES.to_vec(),
        homes: 3,
        warm_up: Some(20),
    };
    let report = run(server.addr, None, &config, Arc::new(AtomicUsize::new(0)))
        .await
        .unwrap();
    assert_eq!(report.good_route, "/v1/homes/{home}/arrange");
    assert_eq!((report.homes, report.receptacles_per_home), (3, 100));
    assert_eq!((report.quiet.requests, report.quiet.errors), (30, 0));
    let attack = report.under_attack.unwrap();
    assert_eq!((attack.requests, attack.errors), (30, 0));
    // recall added what the homes remember of the scenes' receptacles
    let recalled = report.recalled_per_request.unwrap();
    assert!(recalled > 0.0, "{recalled}");
    let expected = [403, 401, 413, 422];
    assert_eq!(report.hostile.len(), expected.len());
    for (h, code) in report.hostile.iter().zip(expected) {
        assert!(h.attempts >= 1, "{h:?}");
        assert_eq!(h.expected, Some(code));
        assert_eq!(h.answered.keys().collect::<Vec<_>>(), [&code], "{h:?}");
        assert_eq!(h.cut, 0, "{h:?}");
        assert!(h.got_expected_every_time());
    }
    assert!(report.healthy_after);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hostile_home_kinds_need_homes() {
    let server = start(ServerConfig::default()).await;
    let config = LoadConfig {
        hostile: vec![HostileKind::NoToken],
        ..LoadConfig::default()
    };
    let e = run(server.addr, None, &config, Arc::new(AtomicUsize::new(0)))
        .await
        .unwrap_err();
    assert!(e.to_string().contains("needs homes"), "{e}");
}
