//! The load benchmark's clients: good clients that arrange 10-object scenes on
//! keep-alive connections, and hostile ones (10 MB bodies, 10,000-object scenes,
//! truncated JSON, a client that sends a byte a second), against a server on
//! loopback, with the server's resident memory sampled from `/proc`.

use http_body_util::{BodyExt, Full};
use hyper::body::Bytes;
use hyper_util::rt::TokioIo;
use serde::Serialize;
use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use thiserror::Error;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

/// What to run.
#[derive(Debug, Clone)]
pub struct LoadConfig {
    /// Good clients at once, one keep-alive connection each.
    pub clients: usize,
    /// Arrange requests per phase, shared among the clients.
    pub requests: usize,
    /// Longest a phase may run; the benchmark stops there and says so.
    pub phase_limit: Duration,
    /// The hostile clients of a second phase beside the good ones, one of each kind;
    /// none: no second phase.
    pub hostile: Vec<HostileKind>,
}

/// A kind of hostile client: what it sends, repeated, 50 ms apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HostileKind {
    /// A 10 MB body (past the body limit).
    TenMegabyteBody,
    /// A scene of 10,000 objects (past the object limit).
    TenThousandObjects,
    /// 1 MiB of empty receptacles (past the receptacle limit).
    EmptyReceptacles,
    /// JSON cut off in the middle.
    TruncatedJson,
    /// A body of 200 bytes sent one byte a second.
    OneByteASecond,
    /// 500 objects, every name new to the server and 200 characters long: the
    /// embedding cost.
    NewLongNames,
}

impl HostileKind {
    /// Every kind, in the order the report lists them.
    pub const ALL: [HostileKind; 6] = [
        HostileKind::TenMegabyteBody,
        HostileKind::TenThousandObjects,
        HostileKind::EmptyReceptacles,
        HostileKind::TruncatedJson,
        HostileKind::OneByteASecond,
        HostileKind::NewLongNames,
    ];

    /// What the report calls it.
    pub fn label(self) -> &'static str {
        match self {
            HostileKind::TenMegabyteBody => "10 MB body",
            HostileKind::TenThousandObjects => "10,000-object scene",
            HostileKind::EmptyReceptacles => "1 MiB of empty receptacles",
            HostileKind::TruncatedJson => "truncated JSON",
            HostileKind::OneByteASecond => "one byte a second",
            HostileKind::NewLongNames => "500 new 200-character names",
        }
    }
}

impl Default for LoadConfig {
    fn default() -> Self {
        LoadConfig {
            clients: 8,
            requests: 20_000,
            phase_limit: Duration::from_secs(180),
            hostile: HostileKind::ALL.to_vec(),
        }
    }
}

/// Why the benchmark could not run.
#[derive(Debug, Error)]
pub enum LoadError {
    /// The server does not answer.
    #[error("the server at {addr} does not answer: {reason}")]
    Unreachable {
        /// Where.
        addr: SocketAddr,
        /// Why.
        reason: String,
    },
    /// Only loopback is measured.
    #[error("the load benchmark runs against 127.0.0.1 only, not {0}")]
    NotLoopback(SocketAddr),
}

/// The good clients' figures for one phase.
#[derive(Debug, Clone, Serialize)]
pub struct Phase {
    /// Requests answered (any status) or failed.
    pub requests: usize,
    /// Requests not answered 200 (failed connections included).
    pub errors: usize,
    /// Wall time of the phase.
    pub seconds: f64,
    /// Requests per second.
    pub throughput: f64,
    /// Latency percentiles of the answered requests, milliseconds.
    pub p50_ms: f64,
    /// 99th percentile.
    pub p99_ms: f64,
    /// Slowest.
    pub max_ms: f64,
    /// Whether the phase stopped at its time limit before all requests were made.
    pub cut_short: bool,
}

/// What one kind of hostile client got.
#[derive(Debug, Clone, Serialize)]
pub struct Hostile {
    /// What it sends.
    pub kind: String,
    /// Attempts made.
    pub attempts: usize,
    /// Status codes answered, with counts.
    pub answered: BTreeMap<u16, usize>,
    /// Connections the server closed without an answer (timeouts, a body refused while
    /// being sent).
    pub cut: usize,
}

impl Hostile {
    /// Whether every attempt got a 4xx or was cut.
    pub fn refused_every_time(&self) -> bool {
        self.answered.keys().all(|s| (400..500).contains(s))
    }
}

/// The server's CPU time (from `/proc/PID/stat`), seconds.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Cpu {
    /// Per good request in the quiet phase.
    pub per_good_request_s: f64,
    /// Per hostile attempt beside the good clients: the phase's CPU less what its good
    /// requests cost at the quiet rate, over all hostile attempts.
    pub per_hostile_request_s: f64,
    /// In the phase with hostile clients, all told.
    pub under_attack_s: f64,
}

/// The server's resident memory, MiB (from `/proc/PID/status`).
#[derive(Debug, Clone, Default, Serialize)]
pub struct Memory {
    /// After the warm-up.
    pub after_warm_up_mib: f64,
    /// At the end of the quiet phase.
    pub after_quiet_mib: f64,
    /// At the end of the run.
    pub at_end_mib: f64,
    /// Highest seen.
    pub peak_mib: f64,
}

/// Everything measured.
#[derive(Debug, Clone, Serialize)]
pub struct LoadReport {
    /// Good clients alone.
    pub quiet: Phase,
    /// Good clients with the hostile ones running.
    pub under_attack: Option<Phase>,
    /// The hostile clients.
    pub hostile: Vec<Hostile>,
    /// The server's memory (absent without a process id).
    pub memory: Option<Memory>,
    /// The server's CPU time (absent without a process id or hostile clients).
    pub cpu: Option<Cpu>,
    /// Whether `/v1/health` still answered 200 at the end.
    pub healthy_after: bool,
    /// Objects per scene.
    pub objects_per_scene: usize,
}

const ROOMS: &[(&str, &[&str])] = &[
    (
        "pantry",
        &[
            "rice",
            "pasta",
            "flour",
            "sugar",
            "rolled oats",
            "lentils",
            "black tea",
            "ground coffee",
            "canned tomatoes",
            "honey",
        ],
    ),
    (
        "fridge shelf",
        &[
            "milk",
            "butter",
            "cheddar cheese",
            "Greek yogurt",
            "eggs",
            "ham",
            "orange juice",
            "mozzarella",
        ],
    ),
    (
        "top drawer",
        &[
            "fork",
            "soup spoon",
            "butter knife",
            "teaspoon",
            "ladle",
            "whisk",
            "spatula",
            "tongs",
        ],
    ),
    (
        "desk drawer",
        &[
            "pen",
            "pencil",
            "stapler",
            "eraser",
            "tape",
            "scissors",
            "paper clips",
            "highlighter",
        ],
    ),
    (
        "bookshelf",
        &[
            "novel",
            "cookbook",
            "atlas",
            "dictionary",
            "photo album",
            "magazine",
        ],
    ),
    (
        "bathroom cabinet",
        &[
            "toothpaste",
            "shampoo",
            "soap",
            "razor",
            "toothbrush",
            "dental floss",
            "sunscreen",
        ],
    ),
    (
        "toolbox",
        &[
            "hammer",
            "screwdriver",
            "pliers",
            "tape measure",
            "wrench",
            "nails",
        ],
    ),
];

/// `n` request bodies, each a scene of 3 receptacles holding 7 objects with 3 more on
/// the table (10 objects), drawn with a fixed seed.
pub fn scenes(n: usize) -> Vec<String> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5eed_c0de);
    let mut next = |m: usize| rng.gen_range(0..m);
    (0..n)
        .map(|_| {
            let mut rooms: Vec<usize> = Vec::new();
            while rooms.len() < 3 {
                let r = next(ROOMS.len());
                if !rooms.contains(&r) {
                    rooms.push(r);
                }
            }
            let mut picked: Vec<Vec<&str>> = vec![Vec::new(); 3];
            let mut table = Vec::new();
            for i in 0..10 {
                let which = i % 3;
                let items = ROOMS[rooms[which]].1;
                let mut o = items[next(items.len())];
                while picked[which].contains(&o) || table.contains(&o) {
                    o = items[next(items.len())];
                }
                if i < 7 {
                    picked[which].push(o);
                } else {
                    table.push(o);
                }
            }
            let mut scene = serde_json::Map::new();
            for (which, &r) in rooms.iter().enumerate() {
                scene.insert(ROOMS[r].0.to_string(), serde_json::json!(picked[which]));
            }
            scene.insert("table".to_string(), serde_json::json!(table));
            serde_json::json!({ "scene": scene }).to_string()
        })
        .collect()
}

/// A keep-alive HTTP/1.1 connection to the server (the good clients', and the tests').
pub struct Connection {
    addr: SocketAddr,
    sender: hyper::client::conn::http1::SendRequest<Full<Bytes>>,
}

impl Connection {
    /// Connects to `addr`.
    pub async fn open(addr: SocketAddr) -> Result<Connection, String> {
        let stream = TcpStream::connect(addr).await.map_err(|e| e.to_string())?;
        let _ = stream.set_nodelay(true);
        let (sender, conn) = hyper::client::conn::http1::handshake(TokioIo::new(stream))
            .await
            .map_err(|e| e.to_string())?;
        tokio::spawn(conn);
        Ok(Connection { addr, sender })
    }

    /// Sends one request with a JSON body (any bytes) and reads the whole answer:
    /// status and body.
    pub async fn send(
        &mut self,
        method: &str,
        path: &str,
        body: impl AsRef<[u8]>,
    ) -> Result<(u16, Bytes), String> {
        let (status, _, body) = self.send_with_headers(method, path, &[], body).await?;
        Ok((status, body))
    }

    /// [`Connection::send`] with more headers (`authorization`, …); the answer's
    /// headers too.
    pub async fn send_with_headers(
        &mut self,
        method: &str,
        path: &str,
        headers: &[(&str, &str)],
        body: impl AsRef<[u8]>,
    ) -> Result<(u16, hyper::HeaderMap, Bytes), String> {
        self.sender.ready().await.map_err(|e| e.to_string())?;
        let mut request = hyper::Request::builder()
            .method(method)
            .uri(path)
            .header("host", self.addr.to_string())
            .header("content-type", "application/json");
        for (name, value) in headers {
            request = request.header(*name, *value);
        }
        let request = request
            .body(Full::new(Bytes::copy_from_slice(body.as_ref())))
            .map_err(|e| e.to_string())?;
        let response = self
            .sender
            .send_request(request)
            .await
            .map_err(|e| e.to_string())?;
        let status = response.status().as_u16();
        let headers = response.headers().clone();
        let body = response
            .into_body()
            .collect()
            .await
            .map_err(|e| e.to_string())?
            .to_bytes();
        Ok((status, headers, body))
    }
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() as f64 - 1.0) * q).round() as usize;
    sorted[i]
}

/// `requests` arrange requests from `clients` connections; `done` counts them.
async fn phase(
    addr: SocketAddr,
    bodies: Arc<Vec<String>>,
    config: &LoadConfig,
    done: Arc<AtomicUsize>,
) -> Phase {
    let start = Instant::now();
    let deadline = start + config.phase_limit;
    let next = Arc::new(AtomicUsize::new(0));
    let mut tasks = Vec::new();
    for _ in 0..config.clients {
        let (bodies, next, done) = (bodies.clone(), next.clone(), done.clone());
        let total = config.requests;
        tasks.push(tokio::spawn(async move {
            let mut latencies = Vec::new();
            let mut errors = 0usize;
            let mut connection: Option<Connection> = None;
            loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= total || Instant::now() > deadline {
                    break;
                }
                if connection.is_none() {
                    connection = Connection::open(addr).await.ok();
                }
                let Some(c) = connection.as_mut() else {
                    errors += 1;
                    done.fetch_add(1, Ordering::Relaxed);
                    continue;
                };
                let t = Instant::now();
                match c
                    .send("POST", "/v1/arrange", &bodies[i % bodies.len()])
                    .await
                {
                    Ok((200, _)) => latencies.push(t.elapsed().as_secs_f64() * 1e3),
                    Ok(_) => errors += 1,
                    Err(_) => {
                        errors += 1;
                        connection = None;
                    }
                }
                done.fetch_add(1, Ordering::Relaxed);
            }
            (latencies, errors)
        }));
    }
    let mut latencies = Vec::new();
    let mut errors = 0;
    for t in tasks {
        if let Ok((l, e)) = t.await {
            latencies.extend(l);
            errors += e;
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    latencies.sort_by(f64::total_cmp);
    let requests = latencies.len() + errors;
    Phase {
        requests,
        errors,
        seconds,
        throughput: requests as f64 / seconds,
        p50_ms: percentile(&latencies, 0.5),
        p99_ms: percentile(&latencies, 0.99),
        max_ms: latencies.last().copied().unwrap_or(f64::NAN),
        cut_short: requests < config.requests,
    }
}

/// Sends `head` and `body` (written in the background, `pace` between chunks) and
/// reads the answer's status, or `None` when the connection ends without one.
async fn raw_attempt(
    addr: SocketAddr,
    head: String,
    body: Vec<u8>,
    chunk: usize,
    pace: Duration,
) -> Option<u16> {
    let stream = TcpStream::connect(addr).await.ok()?;
    let (mut read, mut write) = stream.into_split();
    let writer = tokio::spawn(async move {
        write.write_all(head.as_bytes()).await?;
        for part in body.chunks(chunk.max(1)) {
            write.write_all(part).await?;
            if !pace.is_zero() {
                tokio::time::sleep(pace).await;
            }
        }
        write.flush().await?;
        // Keeps the connection open until the server answers or closes it.
        tokio::time::sleep(Duration::from_secs(30)).await;
        Ok::<_, std::io::Error>(write)
    });
    let mut buf = vec![0u8; 1024];
    let mut got = Vec::new();
    let status = loop {
        match tokio::time::timeout(Duration::from_secs(30), read.read(&mut buf)).await {
            Ok(Ok(0)) | Ok(Err(_)) | Err(_) => break None,
            Ok(Ok(n)) => {
                got.extend_from_slice(&buf[..n]);
                if let Some(end) = got.windows(2).position(|w| w == b"\r\n") {
                    let line = String::from_utf8_lossy(&got[..end]).into_owned();
                    break line.split_whitespace().nth(1).and_then(|s| s.parse().ok());
                }
            }
        }
    };
    writer.abort();
    status
}

/// A request sent whole, 64 KiB at a time: its status, or `None` if cut.
async fn whole(addr: SocketAddr, head: String, body: &str) -> Option<u16> {
    raw_attempt(
        addr,
        head,
        body.as_bytes().to_vec(),
        64 << 10,
        Duration::ZERO,
    )
    .await
}

/// One hostile kind, repeated until `stop`.
fn hostile(
    addr: SocketAddr,
    kind: HostileKind,
    stop: Arc<AtomicBool>,
) -> tokio::task::JoinHandle<Hostile> {
    tokio::spawn(async move {
        let mut report = Hostile {
            kind: kind.label().to_string(),
            attempts: 0,
            answered: BTreeMap::new(),
            cut: 0,
        };
        // The one fixed body the kinds that repeat a body send, made once.
        let fixed: String = match kind {
            HostileKind::TenThousandObjects => {
                let names: Vec<String> = (0..10_000).map(|i| format!("object {i}")).collect();
                serde_json::json!({"scene": {"shelf": ["cup"], "table": names}}).to_string()
            }
            // 1 MiB of empty receptacles, and the scene's table.
            HostileKind::EmptyReceptacles => {
                let mut body = String::from("{\"scene\": {");
                let mut i = 0;
                while body.len() < (1 << 20) - 40 {
                    body.push_str(&format!("\"r{i}\": [], "));
                    i += 1;
                }
                body.push_str("\"table\": [\"cup\"]}}");
                body
            }
            _ => String::new(),
        };
        while !stop.load(Ordering::Relaxed) {
            let post = |len: usize| {
                format!("POST /v1/arrange HTTP/1.1\r\nhost: {addr}\r\ncontent-type: application/json\r\ncontent-length: {len}\r\nconnection: close\r\n\r\n")
            };
            let status = match kind {
                HostileKind::TenMegabyteBody => {
                    let body = vec![b' '; 10 << 20];
                    raw_attempt(addr, post(body.len()), body, 64 << 10, Duration::ZERO).await
                }
                HostileKind::TenThousandObjects | HostileKind::EmptyReceptacles => {
                    whole(addr, post(fixed.len()), &fixed).await
                }
                HostileKind::NewLongNames => {
                    // At the object limit, every name new to the server: the embedding
                    // cost, cut at the request timeout.
                    let name = |i: usize| {
                        let mut n = format!("attempt {} object {i}", report.attempts);
                        while n.len() < 200 {
                            n.push_str(" with a long description");
                        }
                        n.truncate(200); // the longest name taken
                        n
                    };
                    let shelf: Vec<String> = (0..250).map(name).collect();
                    let table: Vec<String> = (250..500).map(name).collect();
                    let body =
                        serde_json::json!({"scene": {"shelf": shelf, "table": table}}).to_string();
                    whole(addr, post(body.len()), &body).await
                }
                HostileKind::TruncatedJson => {
                    let body = br#"{"scene": {"shelf": ["cup", "plate"], "table": ["bo"#.to_vec();
                    raw_attempt(addr, post(body.len()), body, 1024, Duration::ZERO).await
                }
                // declares 200 bytes and sends one a second
                HostileKind::OneByteASecond => {
                    let body = vec![b' '; 200];
                    raw_attempt(addr, post(body.len()), body, 1, Duration::from_secs(1)).await
                }
            };
            report.attempts += 1;
            match status {
                Some(s) => *report.answered.entry(s).or_default() += 1,
                None => report.cut += 1,
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        report
    })
}

/// The resident set of process `pid`, from the `VmRSS` line of `/proc/PID/status`
/// (one line of one file: a process-information crate would bring far more than it).
fn rss_mib(pid: u32) -> Option<f64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// The CPU time process `pid` has used, user and system (`utime` and `stime` of
/// `/proc/PID/stat`, in clock ticks of 1/100 s, Linux's USER_HZ).
fn cpu_seconds(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command name, which is in parentheses and may hold spaces.
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Runs the benchmark against the server at `addr` (loopback only); `pid`, when
/// given, is the server process whose memory is sampled; `done` counts good requests.
pub async fn run(
    addr: SocketAddr,
    pid: Option<u32>,
    config: &LoadConfig,
    done: Arc<AtomicUsize>,
) -> Result<LoadReport, LoadError> {
    if !addr.ip().is_loopback() {
        return Err(LoadError::NotLoopback(addr));
    }
    let mut probe = Connection::open(addr)
        .await
        .map_err(|reason| LoadError::Unreachable { addr, reason })?;
    probe
        .send("GET", "/v1/health", "")
        .await
        .map_err(|reason| LoadError::Unreachable { addr, reason })?;
    let bodies = Arc::new(scenes(200));
    let peak = Arc::new(Mutex::new(0f64));
    let sampling = Arc::new(AtomicBool::new(true));
    if let Some(pid) = pid {
        let (peak, sampling) = (peak.clone(), sampling.clone());
        tokio::spawn(async move {
            while sampling.load(Ordering::Relaxed) {
                if let Some(m) = rss_mib(pid) {
                    let mut p = peak.lock().expect("no panics while held");
                    *p = p.max(m);
                }
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
        });
    }
    // Warm-up: every scene once (names described and cached), then a short run.
    let warm = LoadConfig {
        requests: bodies.len() + 1000,
        ..config.clone()
    };
    phase(addr, bodies.clone(), &warm, Arc::new(AtomicUsize::new(0))).await;
    let after_warm_up = pid.and_then(rss_mib);
    let cpu_before_quiet = pid.and_then(cpu_seconds);
    let quiet = phase(addr, bodies.clone(), config, done.clone()).await;
    let after_quiet = pid.and_then(rss_mib);
    let cpu_after_quiet = pid.and_then(cpu_seconds);
    let (under_attack, hostiles) = if !config.hostile.is_empty() {
        let stop = Arc::new(AtomicBool::new(false));
        let tasks: Vec<_> = config
            .hostile
            .iter()
            .map(|&k| hostile(addr, k, stop.clone()))
            .collect();
        let good = phase(addr, bodies.clone(), config, done).await;
        stop.store(true, Ordering::Relaxed);
        let mut reports = Vec::new();
        for t in tasks {
            if let Ok(r) = t.await {
                reports.push(r);
            }
        }
        (Some(good), reports)
    } else {
        (None, Vec::new())
    };
    // Hostile work still running after its 408 would count here, in the phase's CPU.
    let cpu_after_attack = pid.and_then(cpu_seconds);
    let cpu = match (
        cpu_before_quiet,
        cpu_after_quiet,
        cpu_after_attack,
        &under_attack,
    ) {
        (Some(a), Some(b), Some(c), Some(attack)) => {
            let per_good = (b - a) / quiet.requests.max(1) as f64;
            let attempts: usize = hostiles.iter().map(|h| h.attempts).sum();
            Some(Cpu {
                per_good_request_s: per_good,
                per_hostile_request_s: ((c - b) - per_good * attack.requests as f64).max(0.0)
                    / attempts.max(1) as f64,
                under_attack_s: c - b,
            })
        }
        _ => None,
    };
    let healthy_after = match Connection::open(addr).await {
        Ok(mut c) => matches!(c.send("GET", "/v1/health", "").await, Ok((200, _))),
        Err(_) => false,
    };
    sampling.store(false, Ordering::Relaxed);
    let memory = pid.map(|pid| Memory {
        after_warm_up_mib: after_warm_up.unwrap_or(f64::NAN),
        after_quiet_mib: after_quiet.unwrap_or(f64::NAN),
        at_end_mib: rss_mib(pid).unwrap_or(f64::NAN),
        peak_mib: *peak.lock().expect("no panics while held"),
    });
    Ok(LoadReport {
        quiet,
        under_attack,
        hostile: hostiles,
        memory,
        cpu,
        healthy_after,
        objects_per_scene: 10,
    })
}
