//! Several `consor serve` processes on one PostgreSQL home store (a real, throwaway
//! server from `consor_home::testing`), and the `--store` values every command takes:
//! what one server acknowledges decides the other's next arrangement; writers on
//! both lose nothing acknowledged; a home's limits hold across servers; a server
//! killed with SIGKILL mid-write loses nothing acknowledged; while PostgreSQL is
//! restarted the home routes answer 503 with `Retry-After` and then work again;
//! bearer tokens hold on every server; the password is never shown.
//!
//! Needs no networks: `cargo test -p consor-cli --no-default-features --test servers`.

use consor_home::testing::{TestPostgres, PASSWORD};
use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const CONSOR: &str = env!("CARGO_BIN_EXE_consor");

/// The shared server, or `None` (the test skipped, saying why) outside CI.
fn postgres() -> Option<&'static TestPostgres> {
    TestPostgres::shared()
}

/// A `consor serve` on a free loopback port; killed when dropped. What it prints
/// is kept, to be searched for secrets.
struct Serve {
    child: Child,
    addr: SocketAddr,
    printed: Arc<Mutex<String>>,
}

impl Serve {
    fn start(store: &str, extra: &[&str]) -> Serve {
        let mut child = Command::new(CONSOR)
            .args(["serve", "--addr", "127.0.0.1:0", "--store", store])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let printed = Arc::new(Mutex::new(String::new()));
        let stderr = child.stderr.take().unwrap();
        let keep = printed.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                let mut p = keep.lock().unwrap();
                p.push_str(&line);
                p.push('\n');
            }
        });
        let mut stdout = BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        stdout.read_line(&mut line).unwrap();
        printed.lock().unwrap().push_str(&line);
        let keep = printed.clone();
        std::thread::spawn(move || {
            for line in stdout.lines().map_while(Result::ok) {
                keep.lock().unwrap().push_str(&line);
            }
        });
        let addr = line
            .split("http://")
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .and_then(|a| a.parse().ok())
            .unwrap_or_else(|| {
                panic!(
                    "consor serve did not start: {line:?} {}",
                    printed.lock().unwrap()
                )
            });
        Serve {
            child,
            addr,
            printed,
        }
    }

    fn request(
        &self,
        method: &str,
        path: &str,
        body: Option<&Value>,
        token: Option<&str>,
    ) -> Answer {
        request(self.addr, method, path, body, token)
    }

    fn correct(&self, home: &str, object: &str, receptacle: &str) -> Answer {
        self.request(
            "POST",
            &format!("/v1/homes/{home}/corrections"),
            Some(&json!({"corrections": {object: receptacle}})),
            None,
        )
    }
}

impl Drop for Serve {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[derive(Debug)]
struct Answer {
    status: u16,
    headers: String,
    body: Value,
    text: String,
}

/// One HTTP/1.1 request on its own connection; an answer of status 0 when the
/// server cannot be reached or does not answer in 20 s.
fn request(
    addr: SocketAddr,
    method: &str,
    path: &str,
    body: Option<&Value>,
    token: Option<&str>,
) -> Answer {
    let failed = |why: String| Answer {
        status: 0,
        headers: String::new(),
        body: Value::Null,
        text: why,
    };
    let Ok(mut stream) = TcpStream::connect_timeout(&addr, Duration::from_secs(5)) else {
        return failed("connect".into());
    };
    stream
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let body = body.map(|b| b.to_string()).unwrap_or_default();
    let auth = token.map_or(String::new(), |t| format!("Authorization: Bearer {t}\r\n"));
    let head = format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\n\
         {auth}Content-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    );
    if stream
        .write_all(head.as_bytes())
        .and_then(|_| stream.write_all(body.as_bytes()))
        .is_err()
    {
        return failed("write".into());
    }
    let mut raw = Vec::new();
    if let Err(e) = stream.read_to_end(&mut raw) {
        return failed(format!("read: {e}"));
    }
    let raw = String::from_utf8_lossy(&raw).to_string();
    let Some((headers, text)) = raw.split_once("\r\n\r\n") else {
        return failed(format!("no answer: {raw:?}"));
    };
    let status = headers
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    Answer {
        status,
        headers: headers.to_ascii_lowercase(),
        body: serde_json::from_str(text).unwrap_or(Value::Null),
        text: text.to_string(),
    }
}

/// The receptacle each placement of an answer puts its object in.
fn placed(answer: &Answer, object: &str) -> String {
    answer.body["placements"]
        .as_array()
        .unwrap_or_else(|| panic!("{answer:?}"))
        .iter()
        .find(|p| p["object"] == object)
        .map(|p| p["container"].as_str().unwrap().to_string())
        .unwrap_or_default()
}

/// What server `s` says home `home` holds: (object, receptacle), from `GET`.
fn holds(s: &Serve, home: &str) -> Vec<(String, String)> {
    let a = s.request("GET", &format!("/v1/homes/{home}"), None, None);
    assert_eq!(a.status, 200, "{a:?}");
    let mut out = Vec::new();
    for r in a.body["receptacles"].as_array().unwrap() {
        for o in r["objects"].as_array().unwrap() {
            out.push((
                o["object"].as_str().unwrap().to_string(),
                r["name"].as_str().unwrap().to_string(),
            ));
        }
    }
    out
}

fn scene() -> Value {
    json!({"scene": {"fridge door": ["eggs"], "pantry": ["rice"], "freezer": ["peas"],
                     "table": ["oat milk"]}})
}

#[test]
fn a_correction_on_one_server_decides_the_next_arrangement_on_the_other() {
    let Some(pg) = postgres() else { return };
    let url = pg.fresh_database().unwrap();
    let (a, b) = (Serve::start(&url, &[]), Serve::start(&url, &[]));
    for (to, on, from) in [
        ("freezer", &a, &b),
        ("pantry", &b, &a),
        ("fridge door", &a, &b),
    ] {
        let ack = on.correct("flat", "oat milk", to);
        assert_eq!(ack.status, 200, "{ack:?}");
        let arranged = from.request("POST", "/v1/homes/flat/arrange", Some(&scene()), None);
        assert_eq!(arranged.status, 200, "{arranged:?}");
        assert_eq!(placed(&arranged, "oat milk"), to, "{}", arranged.text);
    }
}

#[test]
fn writers_on_both_servers_lose_nothing_acknowledged() {
    let Some(pg) = postgres() else { return };
    let url = pg.fresh_database().unwrap();
    let servers = [
        Arc::new(Serve::start(&url, &[])),
        Arc::new(Serve::start(&url, &[])),
    ];
    let writers: Vec<_> = (0..6)
        .map(|t| {
            let s = servers[t % 2].clone();
            std::thread::spawn(move || {
                let mut acked = Vec::new();
                for i in 0..20 {
                    let object = format!("thing {t} {i}");
                    let a = s.correct("busy", &object, &format!("box {}", i % 4));
                    assert_eq!(a.status, 200, "{a:?}");
                    acked.push((object, format!("box {}", i % 4)));
                }
                // Two corrections of one object race: the one acknowledged last wins.
                for to in ["shelf a", "shelf b", &format!("shelf {t}")] {
                    assert_eq!(s.correct("busy", "shared mug", to).status, 200);
                }
                acked
            })
        })
        .collect();
    let acked: Vec<(String, String)> = writers
        .into_iter()
        .flat_map(|w| w.join().unwrap())
        .collect();
    for s in &servers {
        let held = holds(s, "busy");
        for pair in &acked {
            assert!(held.contains(pair), "{pair:?} lost");
        }
        let mugs: Vec<_> = held.iter().filter(|(o, _)| o == "shared mug").collect();
        assert_eq!(mugs.len(), 1, "{mugs:?}");
    }
    // Now strictly one after the other, across servers: the last acknowledged wins.
    for (i, to) in ["shelf x", "shelf y", "shelf z"].iter().enumerate() {
        assert_eq!(servers[i % 2].correct("busy", "shared mug", to).status, 200);
    }
    let held = holds(&servers[0], "busy");
    assert!(held.contains(&("shared mug".into(), "shelf z".into())));
}

#[test]
fn a_homes_limits_hold_across_servers() {
    let Some(pg) = postgres() else { return };
    let url = pg.fresh_database().unwrap();
    let limit = ["--home-max-objects", "10"];
    let servers = [
        Arc::new(Serve::start(&url, &limit)),
        Arc::new(Serve::start(&url, &limit)),
    ];
    for round in 0..5 {
        let home = format!("small-{round}");
        for i in 0..9 {
            assert_eq!(
                servers[0]
                    .correct(&home, &format!("old {i}"), "shelf")
                    .status,
                200
            );
        }
        // Both see room for one more; only one may keep it without evicting.
        let racers: Vec<_> = servers
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let (s, home) = (s.clone(), home.clone());
                std::thread::spawn(move || s.correct(&home, &format!("new {i}"), "shelf"))
            })
            .collect();
        let evicted: u64 = racers
            .into_iter()
            .map(|r| {
                let a = r.join().unwrap();
                assert_eq!(a.status, 200, "{a:?}");
                a.body["evicted"].as_u64().unwrap()
            })
            .sum();
        assert_eq!(evicted, 1, "round {round}");
        for s in &servers {
            assert_eq!(holds(s, &home).len(), 10, "round {round}");
        }
    }
}

#[test]
fn a_server_killed_mid_write_loses_nothing_acknowledged_and_the_other_serves() {
    let Some(pg) = postgres() else { return };
    let url = pg.fresh_database().unwrap();
    let mut a = Serve::start(&url, &[]);
    let b = Serve::start(&url, &[]);
    let addr = a.addr;
    let count = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let writers: Vec<_> = (0..4)
        .map(|t| {
            let count = count.clone();
            std::thread::spawn(move || {
                let mut acked = Vec::new();
                for i in 0.. {
                    let object = format!("thing {t} {i}");
                    let body = json!({"corrections": {object.clone(): "drawer"}});
                    let answer = request(
                        addr,
                        "POST",
                        "/v1/homes/killed/corrections",
                        Some(&body),
                        None,
                    );
                    if answer.status != 200 {
                        break;
                    }
                    acked.push(object);
                    count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                }
                acked
            })
        })
        .collect();
    let started = Instant::now();
    while count.load(std::sync::atomic::Ordering::Relaxed) < 40 {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the writers stalled"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    // SIGKILL, mid-writes
    a.child.kill().unwrap();
    a.child.wait().unwrap();
    let acked: Vec<String> = writers
        .into_iter()
        .flat_map(|w| w.join().unwrap())
        .collect();
    assert!(
        acked.len() > 20,
        "only {} writes before the kill",
        acked.len()
    );
    let held = holds(&b, "killed");
    for object in &acked {
        assert!(
            held.contains(&(object.clone(), "drawer".into())),
            "{object} lost"
        );
    }
    // The other keeps serving, reads and writes.
    assert_eq!(b.correct("killed", "last one", "drawer").status, 200);
    let arranged = b.request("POST", "/v1/homes/killed/arrange", Some(&scene()), None);
    assert_eq!(arranged.status, 200);
}

#[test]
fn while_postgres_restarts_home_routes_answer_503_and_then_work_again() {
    let pg = match TestPostgres::start() {
        Ok(pg) => pg,
        Err(why) if std::env::var_os("CI").is_none() => {
            eprintln!("skipping: no PostgreSQL: {why}");
            return;
        }
        Err(why) => panic!("CI is set and PostgreSQL did not start: {why}"),
    };
    let url = pg.fresh_database().unwrap();
    let s = Serve::start(&url, &[]);
    assert_eq!(s.correct("flat", "oat milk", "pantry").status, 200);
    pg.stop();
    for _ in 0..3 {
        let started = Instant::now();
        for answer in [
            s.correct("flat", "oat milk", "freezer"),
            s.request("GET", "/v1/homes/flat", None, None),
            s.request("POST", "/v1/homes/flat/arrange", Some(&scene()), None),
        ] {
            assert_eq!(answer.status, 503, "{answer:?}");
            assert!(
                answer.headers.contains("retry-after: 1"),
                "{}",
                answer.headers
            );
            assert!(!answer.text.contains(PASSWORD));
        }
        assert!(
            started.elapsed() < Duration::from_secs(10),
            "{:?}",
            started.elapsed()
        );
        // Without a home, arranging needs no store.
        let plain = s.request("POST", "/v1/arrange", Some(&scene()), None);
        assert_eq!(plain.status, 200, "{plain:?}");
    }
    pg.resume().unwrap();
    assert_eq!(s.correct("flat", "oat milk", "freezer").status, 200);
    let arranged = s.request("POST", "/v1/homes/flat/arrange", Some(&scene()), None);
    assert_eq!(placed(&arranged, "oat milk"), "freezer");
}

#[test]
fn bearer_tokens_per_home_hold_on_every_server() {
    let Some(pg) = postgres() else { return };
    let url = pg.fresh_database().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let tokens = dir.path().join("tokens");
    std::fs::write(
        &tokens,
        "flat token-of-the-flat-0001\nbarn token-of-the-barn-0002\n",
    )
    .unwrap();
    let t = ["--token-file", tokens.to_str().unwrap()];
    let servers = [Serve::start(&url, &t), Serve::start(&url, &t)];
    let body = json!({"corrections": {"mug": "rack"}});
    for s in &servers {
        let path = "/v1/homes/flat/corrections";
        assert_eq!(s.request("POST", path, Some(&body), None).status, 401);
        assert_eq!(
            s.request("POST", path, Some(&body), Some("no-such-token-at-all"))
                .status,
            401
        );
        assert_eq!(
            s.request("POST", path, Some(&body), Some("token-of-the-barn-0002"))
                .status,
            403
        );
        assert_eq!(
            s.request("POST", path, Some(&body), Some("token-of-the-flat-0001"))
                .status,
            200
        );
        let read = s.request(
            "GET",
            "/v1/homes/flat",
            None,
            Some("token-of-the-barn-0002"),
        );
        assert_eq!(read.status, 403);
    }
}

#[test]
fn the_password_is_never_shown() {
    let Some(pg) = postgres() else { return };
    let url = pg.fresh_database().unwrap();
    assert!(url.contains(PASSWORD));
    let s = Serve::start(&url, &[]);
    assert_eq!(s.correct("flat", "mug", "rack").status, 200);
    for path in [
        "/v1/health",
        "/metrics",
        "/v1/homes/flat",
        "/v1/openapi.json",
    ] {
        let a = s.request("GET", path, None, None);
        assert!(!a.text.contains(PASSWORD), "{path}");
    }
    std::thread::sleep(Duration::from_millis(200));
    let printed = s.printed.lock().unwrap().clone();
    assert!(printed.contains("postgres://consor:***@"), "{printed}");
    assert!(!printed.contains(PASSWORD), "{printed}");
    // Refused values, and help: never the password.
    let dir = tempfile::tempdir().unwrap();
    let port = pg.port();
    let dead = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    for (args, code) in [
        (vec!["serve", "--store", "mysql://root:SECRET-1@h/db"], 2),
        (
            vec![
                "serve",
                "--store",
                &format!("postgres://consor:SECRET-1@127.0.0.1:{dead}/db"),
            ],
            2,
        ),
        (
            vec![
                "home",
                "show",
                "flat",
                "--store",
                &format!("postgres://consor:SECRET-1@127.0.0.1:{port}/db"),
            ],
            2,
        ),
        (
            vec![
                "arrange",
                "--home",
                "flat",
                "--store",
                "mysql://u:SECRET-1@h/d",
                "-",
            ],
            2,
        ),
        (vec!["serve", "--help"], 0),
    ] {
        let out = Command::new(CONSOR)
            .args(&args)
            .current_dir(dir.path())
            .env("CONSOR_STORE", "postgres://consor:SECRET-1@127.0.0.1:1/x")
            .stdin(Stdio::null())
            .output()
            .unwrap();
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(out.status.code(), Some(code), "{args:?}: {text}");
        assert!(!text.contains("SECRET-1"), "{args:?}: {text}");
        if code == 2 {
            assert!(
                text.contains("***") || text.contains("scheme"),
                "{args:?}: {text}"
            );
        }
    }
    // No file or folder is ever made from a URL.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn homes_move_between_stores_with_the_cli() {
    let Some(pg) = postgres() else { return };
    let url = pg.fresh_database().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let sqlite = dir.path().join("a.sqlite");
    let run = |args: &[&str]| {
        let out = Command::new(CONSOR).args(args).output().unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        out.stdout
    };
    let a = sqlite.to_str().unwrap();
    for (home, object, to) in [
        ("flat", "mug", "rack"),
        ("flat", "oat milk", "pantry"),
        ("barn", "rake", "shed"),
    ] {
        run(&["home", "correct", home, object, to, "--store", a]);
    }
    let first = run(&["home", "export", "--store", a]);
    let file = dir.path().join("homes.jsonl");
    std::fs::write(&file, &first).unwrap();
    run(&["home", "import", file.to_str().unwrap(), "--store", &url]);
    let second = run(&["home", "export", "--store", &url]);
    assert_eq!(
        String::from_utf8_lossy(&second),
        String::from_utf8_lossy(&first)
    );
    let back = dir.path().join("c.sqlite");
    std::fs::write(&file, &second).unwrap();
    run(&[
        "home",
        "import",
        file.to_str().unwrap(),
        "--store",
        back.to_str().unwrap(),
    ]);
    let third = run(&["home", "export", "--store", back.to_str().unwrap()]);
    assert_eq!(third, first);
    let one = run(&["home", "export", "barn", "--store", &url]);
    assert_eq!(String::from_utf8_lossy(&one).lines().count(), 1);
    assert!(Path::new(&back).exists());
}

#[test]
fn a_server_on_postgres_stops_cleanly_on_sigterm() {
    let Some(pg) = postgres() else { return };
    let url = pg.fresh_database().unwrap();
    let mut s = Serve::start(&url, &[]);
    assert_eq!(s.correct("flat", "mug", "rack").status, 200);
    // SAFETY: a plain signal to the child this test started.
    unsafe {
        libc::kill(s.child.id() as i32, libc::SIGTERM);
    }
    let status = s.child.wait().unwrap();
    assert_eq!(status.code(), Some(0), "{}", s.printed.lock().unwrap());
}
