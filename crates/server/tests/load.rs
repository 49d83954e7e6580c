//! The load benchmark's own pieces: its scenes, and a small run with hostile clients
//! against an in-process server.

mod common;

use common::start;
use consor_server::load::{run, scenes, HostileKind, LoadConfig};
use consor_server::ServerConfig;
use std::sync::atomic::AtomicUsize;
use std::sync::Arc;
use std::time::Duration;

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
