//! What the PostgreSQL store adds, against a real, throwaway PostgreSQL server: its
//! schema version, several stores (as several servers) writing one home at once
//! within its limits, URLs and their secrets, a server that cannot be reached or is
//! restarted, the round trips of an arrangement, and homes moved between backends.

use consor_home::testing::{TestPostgres, PASSWORD};
use consor_home::{
    view_of_names, HomeError, HomeName, HomeStore, MemoryLimits, ObjectName, ReceptacleName,
    StoreLocation, SCHEMA_VERSION,
};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn home(name: &str) -> HomeName {
    HomeName::new(name).unwrap()
}

fn rec(name: &str) -> ReceptacleName {
    ReceptacleName::new(name).unwrap()
}

fn obj(name: &str) -> ObjectName {
    ObjectName::new(name).unwrap()
}

fn pairs(items: &[(String, String)]) -> Vec<(ObjectName, ReceptacleName)> {
    items.iter().map(|(o, r)| (obj(o), rec(r))).collect()
}

fn placements(items: &[(String, String, f64)]) -> Vec<(ObjectName, ReceptacleName, f64)> {
    items.iter().map(|(o, r, p)| (obj(o), rec(r), *p)).collect()
}

fn open(url: &str) -> HomeStore {
    HomeStore::open_location(&StoreLocation::parse(url).unwrap()).unwrap()
}

/// A fresh database on the shared server; `None` when skipped outside CI.
fn database() -> Option<String> {
    Some(TestPostgres::shared()?.fresh_database().unwrap())
}

#[test]
fn the_schema_is_versioned_and_a_newer_one_is_refused() {
    let Some(url) = database() else { return };
    let store = open(&url);
    assert_eq!(store.backend(), "postgres");
    assert_eq!(store.schema_version().unwrap(), SCHEMA_VERSION);
    // Opening again migrates nothing and keeps what is there.
    store
        .record_view(&home("flat"), &[(rec("shelf"), vec![obj("mug")])], 1)
        .unwrap();
    let again = open(&url);
    assert_eq!(again.remembered(&home("flat")).unwrap().len(), 1);
    let mut client = postgres::Client::connect(&url, postgres::NoTls).unwrap();
    client
        .execute("INSERT INTO consor_schema (version) VALUES (99)", &[])
        .unwrap();
    match HomeStore::open_location(&StoreLocation::parse(&url).unwrap()) {
        Err(HomeError::NewerSchema {
            found: 99,
            supported,
        }) => {
            assert_eq!(supported, SCHEMA_VERSION)
        }
        other => panic!("expected NewerSchema, got {other:?}"),
    }
}

#[test]
fn a_unix_socket_folder_names_the_server_too() {
    let Some(server) = TestPostgres::shared() else {
        return;
    };
    let tcp = server.fresh_database().unwrap();
    let db = tcp.rsplit('/').next().unwrap();
    open(&tcp)
        .record_corrections(&home("flat"), &[(obj("mug"), rec("rack"))], 5)
        .unwrap();
    let socket = open(&server.socket_url(db));
    assert_eq!(
        socket.remembered(&home("flat")).unwrap()[0].receptacle,
        "rack"
    );
}

#[test]
fn an_unreachable_server_is_refused_at_once_without_the_password() {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = format!("postgres://consor:{PASSWORD}@127.0.0.1:{port}/homes");
    let started = Instant::now();
    let e = HomeStore::open_location(&StoreLocation::parse(&url).unwrap()).unwrap_err();
    assert!(started.elapsed() < Duration::from_secs(10));
    assert!(matches!(e, HomeError::Unavailable { .. }), "{e:?}");
    let shown = format!("{e} {e:?}");
    assert!(!shown.contains(PASSWORD), "{shown}");
    assert!(shown.contains(&format!("127.0.0.1:{port}")), "{shown}");
}

#[test]
fn a_wrong_password_is_an_error_that_shows_no_password() {
    let Some(url) = database() else { return };
    let wrong = url.replace(PASSWORD, "not-the-password-8d1");
    let e = HomeStore::open_location(&StoreLocation::parse(&wrong).unwrap()).unwrap_err();
    let shown = format!("{e} {e:?}");
    assert!(shown.contains("password"), "{shown}");
    assert!(!shown.contains("not-the-password-8d1"), "{shown}");
}

#[test]
fn bad_urls_are_refused_before_connecting() {
    for bad in [
        "postgres://u@h:notaport/db",
        "postgres://u@h/db?sslmode=sometimes",
    ] {
        let e = StoreLocation::parse(bad).unwrap_err();
        assert!(matches!(e, HomeError::Location(_)), "{bad}: {e:?}");
    }
}

/// Two stores on one database, as two servers: what one commits, the other reads.
#[test]
fn what_one_store_commits_the_other_reads() {
    let Some(url) = database() else { return };
    let (a, b) = (open(&url), open(&url));
    let h = home("flat");
    a.record_view(&h, &[(rec("shelf"), vec![obj("mug")])], 1)
        .unwrap();
    b.record_corrections(&h, &[(obj("mug"), rec("drawer"))], 2)
        .unwrap();
    let rows = a.remembered(&h).unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].receptacle, "drawer");
    // The last acknowledged of two corrections of one object wins, whichever store.
    a.record_corrections(&h, &[(obj("mug"), rec("rack"))], 3)
        .unwrap();
    assert_eq!(b.remembered(&h).unwrap()[0].receptacle, "rack");
}

/// Writers on two stores at once, one home: nothing acknowledged is lost, the counts
/// kept match the rows, and the limits hold (each write sees the other's rows).
#[test]
fn concurrent_writers_on_two_stores_lose_nothing_and_keep_the_limits() {
    let Some(url) = database() else { return };
    let limits = MemoryLimits {
        receptacles: 10,
        objects: 40,
        bytes: 1 << 20,
    };
    let stores = [
        Arc::new(open(&url).with_limits(limits)),
        Arc::new(open(&url).with_limits(limits)),
    ];
    let h = home("busy");
    let writers: Vec<_> = (0..6)
        .map(|t| {
            let store = stores[t % 2].clone();
            let h = h.clone();
            std::thread::spawn(move || {
                let mut done = Vec::new();
                for i in 0..15 {
                    let object = format!("thing {t} {i}");
                    store
                        .record_corrections(
                            &h,
                            &[(obj(&object), rec(&format!("box {}", t % 3)))],
                            i,
                        )
                        .unwrap();
                    done.push(object);
                }
                done
            })
        })
        .collect();
    let done: Vec<Vec<String>> = writers.into_iter().map(|w| w.join().unwrap()).collect();
    let rows = stores[0].remembered(&h).unwrap();
    let summary = stores[1].summary(&h).unwrap().unwrap();
    // 90 corrections, 40 kept: the limit held across both stores.
    assert_eq!(rows.len(), 40);
    assert_eq!(summary.evicted, 50);
    let bytes: usize = rows
        .iter()
        .map(|r| r.object.len() + r.receptacle.len())
        .sum();
    assert_eq!(summary.bytes, bytes);
    // The kept rows are the newest (by the time each write was given), and each
    // writer's last correction is among them.
    for objects in &done {
        let last = objects.last().unwrap();
        assert!(rows.iter().any(|r| &r.object == last), "{last} lost");
    }
    // Receptacles: 3 in use, never past the limit.
    assert_eq!(summary.receptacles.len(), 3);
}

/// Two stores racing to add one more row to a home one row short of its limit never
/// both keep theirs.
#[test]
fn two_stores_that_each_see_room_for_one_more_row_never_both_add_it() {
    let Some(url) = database() else { return };
    let limits = MemoryLimits {
        receptacles: 100,
        objects: 5,
        bytes: 1 << 20,
    };
    for round in 0..10 {
        let h = home(&format!("full-{round}"));
        let (a, b) = (
            Arc::new(open(&url).with_limits(limits)),
            Arc::new(open(&url).with_limits(limits)),
        );
        let seed: Vec<(String, String)> = (0..4)
            .map(|i| (format!("old {i}"), "shelf".to_string()))
            .collect();
        a.record_corrections(&h, &pairs(&seed), 1).unwrap();
        let barrier = Arc::new(std::sync::Barrier::new(2));
        let racers: Vec<_> = [a.clone(), b.clone()]
            .into_iter()
            .enumerate()
            .map(|(i, s)| {
                let (h, barrier) = (h.clone(), barrier.clone());
                std::thread::spawn(move || {
                    barrier.wait();
                    s.record_corrections(&h, &[(obj(&format!("new {i}")), rec("shelf"))], 2)
                        .unwrap()
                })
            })
            .collect();
        let evicted: usize = racers.into_iter().map(|r| r.join().unwrap().evicted).sum();
        let rows = a.remembered(&h).unwrap();
        assert_eq!(rows.len(), 5, "round {round}");
        assert_eq!(evicted, 1, "round {round}: one of the two writes evicted");
        assert_eq!(b.summary(&h).unwrap().unwrap().evicted, 1);
    }
}

#[test]
fn an_arrangement_takes_at_most_four_round_trips() {
    let Some(url) = database() else { return };
    let store = open(&url);
    let h = home("flat");
    let view: Vec<(String, Vec<String>)> = (0..100)
        .map(|r| (format!("shelf {r}"), vec![format!("thing {r}")]))
        .collect();
    let view = view_of_names(&view).unwrap();
    store.record_view(&h, &view, 1).unwrap();
    let arrange = |at: i64| {
        store
            .remembered_about(
                &h,
                &[rec("shelf 1"), rec("shelf 2"), rec("shelf 3")],
                &[obj("mug"), obj("thing 7")],
            )
            .unwrap();
        store
            .record_arrangement(&h, &view[1..4], &[(obj("mug"), rec("shelf 2"), 0.75)], at)
            .unwrap();
    };
    // The first prepares its statements (once per connection).
    arrange(2);
    let before = store.round_trips().unwrap();
    arrange(3);
    let trips = store.round_trips().unwrap() - before;
    assert!(trips <= 4, "{trips} round trips");
    assert_eq!(trips, 3, "a read, the home's rows, the write");
}

#[test]
fn while_the_server_is_down_the_store_is_unavailable_and_then_works_again() {
    let server = match TestPostgres::start() {
        Ok(s) => s,
        Err(why) if std::env::var_os("CI").is_none() => {
            eprintln!("skipping: no PostgreSQL server: {why}");
            return;
        }
        Err(why) => panic!("CI is set and PostgreSQL did not start: {why}"),
    };
    let url = server.fresh_database().unwrap();
    let store = open(&url);
    let h = home("flat");
    store
        .record_view(&h, &[(rec("shelf"), vec![obj("mug")])], 1)
        .unwrap();
    server.stop();
    for _ in 0..3 {
        let started = Instant::now();
        let e = store
            .record_corrections(&h, &[(obj("mug"), rec("rack"))], 2)
            .unwrap_err();
        assert!(matches!(e, HomeError::Unavailable { .. }), "{e:?}");
        assert!(!e.to_string().contains(PASSWORD));
        assert!(started.elapsed() < Duration::from_secs(6));
        assert!(matches!(
            store.remembered(&h),
            Err(HomeError::Unavailable { .. })
        ));
    }
    server.resume().unwrap();
    store
        .record_corrections(&h, &[(obj("mug"), rec("rack"))], 3)
        .unwrap();
    assert_eq!(store.remembered(&h).unwrap()[0].receptacle, "rack");
}

/// A store with a bit of everything: views, placements, corrections, renames,
/// evictions, forgetting, several homes.
fn fill(store: &HomeStore) {
    for (n, name) in ["b-home", "a-home", "C_home"].iter().enumerate() {
        let h = home(name);
        for day in 0..12i64 {
            let view: Vec<(String, Vec<String>)> = (0..3)
                .map(|r| {
                    let shelf = (day + r) % 5;
                    let objects = (0..day % 4)
                        .map(|o| format!("thing {}", (o * 3 + day) % 7))
                        .collect();
                    (format!("Shelf {shelf}"), objects)
                })
                .collect();
            store
                .record_view(&h, &view_of_names(&view).unwrap(), day * 10)
                .unwrap();
            let p = (
                format!("Tässe {}", day % 3),
                format!("box {n}"),
                0.1 * (day % 9) as f64,
            );
            store
                .record_placements(&h, &placements(&[p]), day * 10 + 1)
                .unwrap();
            if day % 3 == 0 {
                store
                    .record_corrections(
                        &h,
                        &[(obj(&format!("thing {day}")), rec("shelf 1"))],
                        day * 10 + 2,
                    )
                    .unwrap();
            }
        }
        store.forget_object(&h, &obj("thing 3")).unwrap();
    }
}

#[test]
fn homes_move_sqlite_to_postgres_to_sqlite_unchanged() {
    let Some(url) = database() else { return };
    let limits = MemoryLimits {
        receptacles: 4,
        objects: 9,
        bytes: 400,
    };
    let a = HomeStore::in_memory().unwrap().with_limits(limits);
    fill(&a);
    let mut first = Vec::new();
    assert_eq!(a.export(None, &mut first).unwrap(), 3);
    let text = String::from_utf8(first.clone()).unwrap();
    assert!(
        text.lines().all(|l| l.starts_with("{\"format\":1,")),
        "{text}"
    );
    let pg = open(&url).with_limits(limits);
    assert_eq!(pg.import(&mut first.as_slice()).unwrap(), 3);
    let mut second = Vec::new();
    pg.export(None, &mut second).unwrap();
    assert_eq!(String::from_utf8(second.clone()).unwrap(), text);
    let c = HomeStore::in_memory().unwrap().with_limits(limits);
    c.import(&mut second.as_slice()).unwrap();
    let mut third = Vec::new();
    c.export(None, &mut third).unwrap();
    assert_eq!(String::from_utf8(third).unwrap(), text);
    // The same answers from each, and the same next write.
    for name in ["a-home", "b-home", "C_home"] {
        let h = home(name);
        assert_eq!(a.summary(&h).unwrap(), pg.summary(&h).unwrap());
        assert_eq!(a.summary(&h).unwrap(), c.summary(&h).unwrap());
        let next = [("thing 5".to_string(), "Shelf 9".to_string())];
        let done: Vec<_> = [&a, &pg, &c]
            .iter()
            .map(|s| s.record_corrections(&h, &pairs(&next), 500).unwrap())
            .collect();
        assert_eq!(done[0], done[1]);
        assert_eq!(done[0], done[2]);
        assert_eq!(a.remembered(&h).unwrap(), pg.remembered(&h).unwrap());
    }
    // Named homes only; an unknown one is an error.
    let mut one = Vec::new();
    assert_eq!(pg.export(Some(&[home("a-home")]), &mut one).unwrap(), 1);
    assert!(pg.export(Some(&[home("nobody")]), &mut Vec::new()).is_err());
}

#[test]
fn a_damaged_line_is_refused_naming_it() {
    let a = HomeStore::in_memory().unwrap();
    fill(&a);
    let mut out = Vec::new();
    a.export(Some(&[home("a-home")]), &mut out).unwrap();
    let good = String::from_utf8(out).unwrap();
    let cases = [
        good.replace("\"format\":1", "\"format\":2"),
        good.replace("\"source\":\"seen\"", "\"source\":\"guessed\""),
        good.replace("\"rows\":", "\"rows\":1"),
        "{not json".to_string(),
    ];
    for bad in cases {
        let input = format!("{good}{bad}\n");
        let b = HomeStore::in_memory().unwrap();
        match b.import(&mut input.as_bytes()) {
            Err(HomeError::Import { line: 2, .. }) => {}
            other => panic!("{bad}: {other:?}"),
        }
        // the good line before it is in
        assert_eq!(b.home_count().unwrap(), 1);
    }
}

/// The same 400 writes, mixed and past every limit, on SQLite and on PostgreSQL (five
/// times, five seeds): the same answer to each, and the same home after each.
#[test]
fn both_backends_answer_every_write_the_same() {
    for seed in [
        0x2545_f491_4f6c_dd1d,
        7,
        0x9e37_79b9_7f4a_7c15,
        42,
        0xdead_beef,
    ] {
        let Some(url) = database() else { return };
        same_answers(&url, seed);
    }
}

/// [`both_backends_answer_every_write_the_same`] with one seed.
fn same_answers(url: &str, mut seed: u64) {
    let limits = MemoryLimits {
        receptacles: 6,
        objects: 25,
        bytes: 600,
    };
    let sqlite = HomeStore::in_memory().unwrap().with_limits(limits);
    let pg = open(url).with_limits(limits);
    let mut next = |n: u64| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed % n
    };
    let name = |kind: &str, i: u64, case: u64| match case {
        0 => format!("{kind} {i}"),
        1 => format!("{} {i}", kind.to_uppercase()),
        _ => format!("  {kind}   {i} "),
    };
    for step in 0..400i64 {
        let h = home(["a", "b"][next(2) as usize]);
        let at = step * 3 + next(3) as i64;
        let (s, p) = match next(10) {
            0..=3 => {
                let view: Vec<(String, Vec<String>)> = (0..next(4))
                    .map(|_| {
                        let objects = (0..next(5))
                            .map(|_| name("thing", next(15), next(3)))
                            .collect();
                        (name("shelf", next(9), next(3)), objects)
                    })
                    .collect();
                let view = view_of_names(&view).unwrap();
                (
                    sqlite.record_view(&h, &view, at),
                    pg.record_view(&h, &view, at),
                )
            }
            4..=5 => {
                let placed: Vec<(String, String, f64)> = (0..1 + next(3))
                    .map(|_| {
                        (
                            name("thing", next(15), next(3)),
                            name("box", next(5), next(3)),
                            next(101) as f64 / 100.0,
                        )
                    })
                    .collect();
                let view = [(name("shelf", next(9), 0), vec![name("thing", next(15), 0)])];
                let (view, placed) = (view_of_names(&view).unwrap(), placements(&placed));
                if next(2) == 0 {
                    (
                        sqlite.record_placements(&h, &placed, at),
                        pg.record_placements(&h, &placed, at),
                    )
                } else {
                    (
                        sqlite.record_arrangement(&h, &view, &placed, at),
                        pg.record_arrangement(&h, &view, &placed, at),
                    )
                }
            }
            6..=7 => {
                let corrected: Vec<(String, String)> = (0..1 + next(2))
                    .map(|_| {
                        (
                            name("thing", next(15), next(3)),
                            name("shelf", next(9), next(3)),
                        )
                    })
                    .collect();
                let corrected = pairs(&corrected);
                (
                    sqlite.record_corrections(&h, &corrected, at),
                    pg.record_corrections(&h, &corrected, at),
                )
            }
            8 => {
                let o = obj(&name("thing", next(15), 0));
                let (a, b) = (sqlite.forget_object(&h, &o), pg.forget_object(&h, &o));
                assert_eq!(a.unwrap(), b.unwrap(), "step {step}");
                continue;
            }
            _ => {
                let r = rec(&name("shelf", next(9), 0));
                let (a, b) = (
                    sqlite.forget_receptacle(&h, &r),
                    pg.forget_receptacle(&h, &r),
                );
                assert_eq!(a.unwrap(), b.unwrap(), "step {step}");
                continue;
            }
        };
        assert_eq!(s.unwrap(), p.unwrap(), "step {step}");
        let (mut one, mut two) = (Vec::new(), Vec::new());
        sqlite
            .export(Some(std::slice::from_ref(&h)), &mut one)
            .unwrap();
        pg.export(Some(std::slice::from_ref(&h)), &mut two).unwrap();
        assert_eq!(
            String::from_utf8(one).unwrap(),
            String::from_utf8(two).unwrap(),
            "step {step}"
        );
        assert_eq!(
            sqlite.summary(&h).unwrap(),
            pg.summary(&h).unwrap(),
            "step {step}"
        );
    }
    let (a, b) = (home("a"), home("b"));
    assert!(sqlite.summary(&a).unwrap().unwrap().evicted > 0);
    assert!(sqlite.summary(&b).unwrap().unwrap().evicted > 0);
    let mut one = Vec::new();
    let mut two = Vec::new();
    sqlite.export(None, &mut one).unwrap();
    pg.export(None, &mut two).unwrap();
    assert_eq!(
        String::from_utf8(one).unwrap(),
        String::from_utf8(two).unwrap()
    );
}

#[test]
fn tls_through_rustls_require_verify_ca_and_verify_full() {
    let server = match TestPostgres::start_tls() {
        Ok(s) => s,
        Err(why) if std::env::var_os("CI").is_none() => {
            eprintln!("skipping: no PostgreSQL with TLS: {why}");
            return;
        }
        Err(why) => panic!("CI is set and PostgreSQL with TLS did not start: {why}"),
    };
    let url = server.fresh_database().unwrap();
    let ca = server.ca_file().display().to_string();
    // The server takes TCP over TLS only: without it, no connection.
    let plain =
        HomeStore::open_location(&StoreLocation::parse(&format!("{url}?sslmode=disable")).unwrap());
    assert!(
        matches!(plain, Err(HomeError::Unavailable { .. })),
        "{plain:?}"
    );
    let h = home("flat");
    for (i, query) in [
        String::new(),
        "?sslmode=require".to_string(),
        format!("?sslmode=verify-ca&sslrootcert={ca}"),
        format!("?sslmode=verify-full&sslrootcert={ca}"),
    ]
    .iter()
    .enumerate()
    {
        let store = open(&format!("{url}{query}"));
        let object = format!("mug {i}");
        store
            .record_corrections(&h, &[(obj(&object), rec("rack"))], i as i64)
            .unwrap();
        assert!(
            store
                .remembered(&h)
                .unwrap()
                .iter()
                .any(|r| r.object == object),
            "{query}"
        );
    }
    // verify-full against roots that did not sign it (the Mozilla roots): refused,
    // naming the certificate, never the password.
    let e = HomeStore::open_location(
        &StoreLocation::parse(&format!("{url}?sslmode=verify-full")).unwrap(),
    )
    .unwrap_err();
    let shown = format!("{e} {e:?}");
    assert!(matches!(e, HomeError::Unavailable { .. }), "{shown}");
    assert!(shown.to_lowercase().contains("certificate"), "{shown}");
    assert!(!shown.contains(PASSWORD), "{shown}");
}
