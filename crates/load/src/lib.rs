//! The load benchmark's clients: good clients that arrange 10-object scenes on
//! keep-alive connections, and hostile ones (10 MB bodies, 10,000-object scenes,
//! truncated JSON, a client that sends a byte a second), against a server on
//! loopback, with the server's resident memory sampled from `/proc`.
//!
//! With homes ([`LoadConfig::homes`]), the good clients arrange in homes that
//! remember instead (`/v1/homes/{home}/arrange`, each home's bearer token): the homes
//! of [`fill_homes`] (100 receptacles each) and the tokens of [`token_file`]; and four
//! more hostile kinds aim at the home routes ([`HostileKind::HOMES`]).

use consor_home::{HomeError, HomeName, HomeStore};
use http_body_util::{BodyExt, Full};
use hyper::body::Bytes;
use hyper_util::rt::TokioIo;
use serde::Serialize;
use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::ops::Range;
use std::path::Path;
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
    /// Homes the good clients arrange in, `home-0000`… as [`fill_homes`] fills them
    /// and [`token_file`] gives their tokens (the server's `--token-file`); 0: they
    /// arrange with `/v1/arrange`, no home.
    pub homes: usize,
    /// Requests of the warm-up before the quiet phase; `None`: every scene once, then
    /// 1,000 more.
    pub warm_up: Option<usize>,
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
    /// A home arrangement with another home's token (403). With homes only.
    OtherHomesToken,
    /// A home arrangement without a token (401). With homes only.
    NoToken,
    /// A 2 MiB body to a home route, with the home's token (413). With homes only.
    OversizedHomeBody,
    /// Home names that are not ones (`../etc` percent-encoded, 300 characters, a
    /// space), in turn, with the `*` token so that the name is what is refused (422; a
    /// home's own token gets 403 for any other name). With homes only.
    MalformedHomeNames,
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

    /// The kinds aimed at the home routes, in the order the report lists them (after
    /// [`HostileKind::ALL`]); they need [`LoadConfig::homes`].
    pub const HOMES: [HostileKind; 4] = [
        HostileKind::OtherHomesToken,
        HostileKind::NoToken,
        HostileKind::OversizedHomeBody,
        HostileKind::MalformedHomeNames,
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
            HostileKind::OtherHomesToken => "home: another home's token",
            HostileKind::NoToken => "home: no token",
            HostileKind::OversizedHomeBody => "home: 2 MiB body",
            HostileKind::MalformedHomeNames => "home: malformed home names",
        }
    }

    /// Whether it aims at the home routes (and needs homes).
    pub fn is_home(self) -> bool {
        HostileKind::HOMES.contains(&self)
    }

    /// The status every attempt of a home kind should get; `None` for the others
    /// (several are right: a 4xx, or the connection cut).
    pub fn expected_status(self) -> Option<u16> {
        match self {
            HostileKind::OtherHomesToken => Some(403),
            HostileKind::NoToken => Some(401),
            HostileKind::OversizedHomeBody => Some(413),
            HostileKind::MalformedHomeNames => Some(422),
            _ => None,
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
            homes: 0,
            warm_up: None,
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
    /// No server was given to measure.
    #[error("the load benchmark was given no server")]
    NoServers,
    /// A hostile kind aimed at the home routes without homes.
    #[error("the hostile kind {0:?} aims at the home routes: it needs homes (LoadConfig::homes)")]
    NoHomes(&'static str),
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
    /// The one status every attempt should get, for the kinds that have one
    /// ([`HostileKind::expected_status`]).
    pub expected: Option<u16>,
}

impl Hostile {
    /// Whether every attempt got a 4xx or was cut.
    pub fn refused_every_time(&self) -> bool {
        self.answered.keys().all(|s| (400..500).contains(s))
    }

    /// Whether every attempt got [`Hostile::expected`] (true for a kind without one).
    pub fn got_expected_every_time(&self) -> bool {
        self.expected.is_none_or(|e| {
            self.cut == 0 && self.answered.keys().all(|&s| s == e) && self.attempts > 0
        })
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
    /// Servers measured together (on one store).
    pub servers: usize,
    /// The home store's database server, in the quiet phase: with PostgreSQL only.
    pub database: Option<Database>,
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
    /// The route the good clients post to: `/v1/arrange`, or
    /// `/v1/homes/{home}/arrange` with homes.
    pub good_route: String,
    /// Homes the good clients arrange in (0: none, `/v1/arrange`).
    pub homes: usize,
    /// Receptacles each home was filled with (0 without homes).
    pub receptacles_per_home: usize,
    /// With homes: the remembered objects recall added to a scene (the answers'
    /// `home.recalled`), the mean over [`RECALL_SAMPLE`] answers after the warm-up.
    pub recalled_per_request: Option<f64>,
}

/// Home answers read for [`LoadReport::recalled_per_request`], one at a time after the
/// warm-up (not timed).
pub const RECALL_SAMPLE: usize = 20;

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
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5eed_c0de);
    (0..n)
        .map(|_| scene_body(&mut rng, |_, r| ROOMS[r].0.to_string()))
        .collect()
}

/// One scene of [`scenes`]: 3 rooms, 7 of their objects in them and 3 on the table,
/// each receptacle named by `name` (its room) once every object is drawn.
fn scene_body(
    rng: &mut rand_chacha::ChaCha8Rng,
    mut name: impl FnMut(&mut rand_chacha::ChaCha8Rng, usize) -> String,
) -> String {
    use rand::Rng;
    let mut rooms: Vec<usize> = Vec::new();
    while rooms.len() < 3 {
        let r = rng.gen_range(0..ROOMS.len());
        if !rooms.contains(&r) {
            rooms.push(r);
        }
    }
    let mut picked: Vec<Vec<&str>> = vec![Vec::new(); 3];
    let mut table = Vec::new();
    for i in 0..10 {
        let which = i % 3;
        let items = ROOMS[rooms[which]].1;
        let mut o = items[rng.gen_range(0..items.len())];
        while picked[which].contains(&o) || table.contains(&o) {
            o = items[rng.gen_range(0..items.len())];
        }
        if i < 7 {
            picked[which].push(o);
        } else {
            table.push(o);
        }
    }
    let mut scene = serde_json::Map::new();
    for (which, &r) in rooms.iter().enumerate() {
        scene.insert(name(rng, r), serde_json::json!(picked[which]));
    }
    scene.insert("table".to_string(), serde_json::json!(table));
    serde_json::json!({ "scene": scene }).to_string()
}

/// Receptacles of each home [`fill_homes`] fills.
pub const RECEPTACLES_PER_HOME: usize = 100;

/// The time [`fill_homes`] records its views at (2025-01-01, Unix seconds).
pub const FILL_AT: i64 = 1_735_689_600;

/// How many of a home's receptacles are of room `r`: the 100 shared out over the
/// rooms, the first ones one more.
fn receptacles_of_room(r: usize) -> usize {
    RECEPTACLES_PER_HOME / ROOMS.len() + usize::from(r < RECEPTACLES_PER_HOME % ROOMS.len())
}

/// The receptacles every home has, with their rooms: `pantry 1` … `pantry 15`,
/// `fridge shelf 1` …, 100 names in all.
pub fn home_receptacles() -> Vec<(usize, String)> {
    (0..ROOMS.len())
        .flat_map(|r| (1..=receptacles_of_room(r)).map(move |k| (r, format!("{} {k}", ROOMS[r].0))))
        .collect()
}

/// Home `i` of `homes`: `home-0000` … (four digits, more past 10,000 homes).
pub fn home_name(i: usize, homes: usize) -> String {
    let width = homes.saturating_sub(1).max(1).to_string().len().max(4);
    format!("home-{i:0width$}")
}

/// 32 hexadecimal digits of SHA-256 of `seed`: a token.
fn token_of(seed: &str) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(seed.as_bytes())[..16]
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The bearer token of home `i` of `homes` in [`token_file`], derived from its name.
pub fn home_token(i: usize, homes: usize) -> String {
    token_of(&format!("consor bench token of {}", home_name(i, homes)))
}

/// The `*` token of [`token_file`] (every home): the malformed-name client's.
pub fn admin_token() -> String {
    token_of("consor bench token of every home")
}

/// The token file of `homes` homes: one `HOME TOKEN` line a home, then one `*` line.
pub fn token_file(homes: usize) -> String {
    let mut text = String::from("# consor bench --serve --homes: HOME TOKEN\n");
    for i in 0..homes {
        text.push_str(&format!(
            "{} {}\n",
            home_name(i, homes),
            home_token(i, homes)
        ));
    }
    text.push_str(&format!(
        "* {}   # the malformed-name client's\n",
        admin_token()
    ));
    text
}

/// What tells apart the copies of an item in one home, by the number of the
/// receptacle of its room that holds it (the first: none, the item's own name).
const COPIES: [&str; 15] = [
    "", "spare", "old", "new", "small", "large", "open", "sealed", "travel", "extra", "backup",
    "cheap", "fancy", "shared", "guest",
];

/// Home `i`'s view as [`fill_homes`] records it: each of [`home_receptacles`] holding
/// 5 to 10 distinct items of its room (as many as the room has, if fewer), one in
/// twenty empty; drawn with a seed of the home's number. An item is named for the
/// receptacle's number in its room (`rice` in `pantry 1`, `spare rice` in `pantry 2`,
/// …), so that no object of a home is in two receptacles: a view of some moves no
/// others.
pub fn home_view(i: usize) -> Vec<(String, Vec<String>)> {
    use rand::seq::SliceRandom;
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x40e5_f111 ^ i as u64);
    let mut number = [0usize; ROOMS.len()];
    home_receptacles()
        .into_iter()
        .map(|(r, name)| {
            let copy = COPIES[number[r] % COPIES.len()];
            number[r] += 1;
            let items = ROOMS[r].1;
            let held = if rng.gen_range(0..20) == 0 {
                Vec::new()
            } else {
                let k = rng.gen_range(5..=10).min(items.len());
                items
                    .choose_multiple(&mut rng, k)
                    .map(|o| match copy {
                        "" => o.to_string(),
                        c => format!("{c} {o}"),
                    })
                    .collect()
            };
            (name, held)
        })
        .collect()
}

/// Records the views of homes `which` (of `homes`) in `store`, one
/// [`HomeStore::record_view`] a home at [`FILL_AT`]; the objects recorded.
pub fn fill_homes(
    store: &HomeStore,
    which: Range<usize>,
    homes: usize,
) -> Result<usize, HomeError> {
    let mut rows = 0;
    for i in which {
        let name = HomeName::new(&home_name(i, homes))?;
        let view = consor_home::view_of_names(&home_view(i))?;
        rows += store.record_view(&name, &view, FILL_AT)?.rows;
    }
    Ok(rows)
}

/// The bytes a SQLite store takes on disk: its file, its write-ahead log and its
/// shared-memory file.
pub fn store_bytes(path: &Path) -> u64 {
    ["", "-wal", "-shm"]
        .iter()
        .filter_map(|suffix| {
            let mut p = path.as_os_str().to_os_string();
            p.push(suffix);
            std::fs::metadata(p).ok().map(|m| m.len())
        })
        .sum()
}

/// `n` request bodies for the home clients: scenes as [`scenes`] draws them (another
/// seed), each receptacle one of the homes' receptacles of its room.
pub fn home_scenes(n: usize) -> Vec<String> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x40e5_c0de);
    (0..n)
        .map(|_| {
            scene_body(&mut rng, |rng, r| {
                format!(
                    "{} {}",
                    ROOMS[r].0,
                    1 + rng.gen_range(0..receptacles_of_room(r))
                )
            })
        })
        .collect()
}

/// What the good clients send: request `i`'s route, `Authorization` and body.
enum Good {
    /// `/v1/arrange`, the scenes in turn.
    Arrange(Vec<String>),
    /// `/v1/homes/{home}/arrange`: the homes in turn, each with its token, each time
    /// the next scene of the home's last.
    Homes {
        paths: Vec<String>,
        authorization: Vec<String>,
        bodies: Vec<String>,
    },
}

impl Good {
    fn new(homes: usize) -> Good {
        if homes == 0 {
            return Good::Arrange(scenes(200));
        }
        Good::Homes {
            paths: (0..homes)
                .map(|i| format!("/v1/homes/{}/arrange", home_name(i, homes)))
                .collect(),
            authorization: (0..homes)
                .map(|i| format!("Bearer {}", home_token(i, homes)))
                .collect(),
            bodies: home_scenes(200),
        }
    }

    /// The scenes it sends.
    fn scenes(&self) -> usize {
        match self {
            Good::Arrange(bodies) => bodies.len(),
            Good::Homes { bodies, .. } => bodies.len(),
        }
    }

    fn request(&self, i: usize) -> (&str, Option<&str>, &str) {
        match self {
            Good::Arrange(bodies) => ("/v1/arrange", None, &bodies[i % bodies.len()]),
            Good::Homes {
                paths,
                authorization,
                bodies,
            } => {
                let home = i % paths.len();
                let body = &bodies[(i + i / paths.len()) % bodies.len()];
                (&paths[home], Some(&authorization[home]), body)
            }
        }
    }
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

/// `requests` arrange requests from `clients` connections, requests `first`… of
/// `good`; `done` counts them.
async fn phase(
    addrs: &[SocketAddr],
    good: Arc<Good>,
    config: &LoadConfig,
    first: usize,
    done: Arc<AtomicUsize>,
) -> Phase {
    let start = Instant::now();
    let deadline = start + config.phase_limit;
    let next = Arc::new(AtomicUsize::new(0));
    let mut tasks = Vec::new();
    for client in 0..config.clients {
        // Good clients spread over the servers, one in turn.
        let addr = addrs[client % addrs.len()];
        let (good, next, done) = (good.clone(), next.clone(), done.clone());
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
                let (path, authorization, body) = good.request(first + i);
                let header;
                let headers: &[(&str, &str)] = match authorization {
                    Some(a) => {
                        header = [("authorization", a)];
                        &header
                    }
                    None => &[],
                };
                let t = Instant::now();
                match c.send_with_headers("POST", path, headers, body).await {
                    Ok((200, _, _)) => latencies.push(t.elapsed().as_secs_f64() * 1e3),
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

/// The head of a `POST` to `path` with a body of `len` bytes (and a bearer token),
/// the connection closed after it.
fn post_head(addr: SocketAddr, path: &str, token: Option<&str>, len: usize) -> String {
    let authorization = token.map_or(String::new(), |t| format!("authorization: Bearer {t}\r\n"));
    format!("POST {path} HTTP/1.1\r\nhost: {addr}\r\ncontent-type: application/json\r\ncontent-length: {len}\r\n{authorization}connection: close\r\n\r\n")
}

/// The path segments of [`HostileKind::MalformedHomeNames`], in turn: `../etc`
/// percent-encoded, 300 characters, a space.
fn malformed_home_names() -> [String; 3] {
    [
        "%2E%2E%2Fetc".to_string(),
        "h".repeat(300),
        "my%20home".to_string(),
    ]
}

/// One hostile kind, repeated until `stop`; a home kind among `homes` homes.
fn hostile(
    addr: SocketAddr,
    kind: HostileKind,
    stop: Arc<AtomicBool>,
    homes: usize,
) -> tokio::task::JoinHandle<Hostile> {
    tokio::spawn(async move {
        let mut report = Hostile {
            kind: kind.label().to_string(),
            attempts: 0,
            answered: BTreeMap::new(),
            cut: 0,
            expected: kind.expected_status(),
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
            // A scene a home would take: only who asks, or the home's name, is wrong.
            HostileKind::OtherHomesToken
            | HostileKind::NoToken
            | HostileKind::MalformedHomeNames => home_scenes(1).remove(0),
            _ => String::new(),
        };
        let home_path = |i: usize| format!("/v1/homes/{}/arrange", home_name(i, homes));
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
                // home a's token at the next home (past the last: a home no token names)
                HostileKind::OtherHomesToken => {
                    let a = report.attempts % homes.max(1);
                    let token = home_token(a, homes);
                    let head = post_head(addr, &home_path(a + 1), Some(&token), fixed.len());
                    whole(addr, head, &fixed).await
                }
                HostileKind::NoToken => {
                    let path = home_path(report.attempts % homes.max(1));
                    whole(addr, post_head(addr, &path, None, fixed.len()), &fixed).await
                }
                HostileKind::OversizedHomeBody => {
                    let a = report.attempts % homes.max(1);
                    let body = vec![b' '; 2 << 20];
                    let token = home_token(a, homes);
                    let head = post_head(addr, &home_path(a), Some(&token), body.len());
                    raw_attempt(addr, head, body, 64 << 10, Duration::ZERO).await
                }
                HostileKind::MalformedHomeNames => {
                    let names = malformed_home_names();
                    let name = &names[report.attempts % names.len()];
                    let path = format!("/v1/homes/{name}/arrange");
                    let head = post_head(addr, &path, Some(&admin_token()), fixed.len());
                    whole(addr, head, &fixed).await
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

/// The summed resident memory of `pids` in MiB; `None` if one cannot be read or none.
fn rss_sum(pids: &[u32]) -> Option<f64> {
    if pids.is_empty() {
        return None;
    }
    pids.iter().map(|&p| rss_mib(p)).sum()
}

/// The summed CPU seconds of `pids`; `None` if one cannot be read or none.
fn cpu_sum(pids: &[u32]) -> Option<f64> {
    if pids.is_empty() {
        return None;
    }
    pids.iter().map(|&p| cpu_seconds(p)).sum()
}

/// Runs the benchmark against the server at `addr` (loopback only); `pid`, when
/// given, is the server process whose memory is sampled; `done` counts good requests.
pub async fn run(
    addr: SocketAddr,
    pid: Option<u32>,
    config: &LoadConfig,
    done: Arc<AtomicUsize>,
) -> Result<LoadReport, LoadError> {
    run_on(&[addr], pid.as_slice(), config, done).await
}

/// Samples the summed resident memory of `pids` every 50 ms into the returned peak,
/// until the returned flag is cleared.
fn sample_peak_memory(pids: &[u32]) -> (Arc<Mutex<f64>>, Arc<AtomicBool>) {
    let peak = Arc::new(Mutex::new(0f64));
    let sampling = Arc::new(AtomicBool::new(true));
    if !pids.is_empty() {
        let (peak, sampling, pids) = (peak.clone(), sampling.clone(), pids.to_vec());
        tokio::spawn(async move {
            while sampling.load(Ordering::Relaxed) {
                if let Some(m) = rss_sum(&pids) {
                    let mut p = peak.lock().expect("no panics while held");
                    *p = p.max(m);
                }
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
        });
    }
    (peak, sampling)
}

/// The servers' CPU per good and per hostile request, from their CPU seconds before
/// the quiet phase, after it and after the hostile phase.
fn cpu_of(
    seconds: [Option<f64>; 3],
    quiet: &Phase,
    attack: Option<&Phase>,
    hostiles: &[Hostile],
) -> Option<Cpu> {
    let [Some(a), Some(b), Some(c)] = seconds else {
        return None;
    };
    let attack = attack?;
    let per_good = (b - a) / quiet.requests.max(1) as f64;
    let attempts: usize = hostiles.iter().map(|h| h.attempts).sum();
    Some(Cpu {
        per_good_request_s: per_good,
        per_hostile_request_s: ((c - b) - per_good * attack.requests as f64).max(0.0)
            / attempts.max(1) as f64,
        under_attack_s: c - b,
    })
}

/// [`run`] against several servers of one store (loopback only): the good clients
/// spread over them in turn, the hostile kinds too; `pids` are the servers' processes,
/// their memory and CPU summed.
pub async fn run_on(
    addrs: &[SocketAddr],
    pids: &[u32],
    config: &LoadConfig,
    done: Arc<AtomicUsize>,
) -> Result<LoadReport, LoadError> {
    let addr = probe(addrs).await?;
    let pids = pids.to_vec();
    if config.homes == 0 {
        if let Some(k) = config.hostile.iter().find(|k| k.is_home()) {
            return Err(LoadError::NoHomes(k.label()));
        }
    }
    let good = Arc::new(Good::new(config.homes));
    let (peak, sampling) = sample_peak_memory(&pids);
    // Warm-up: every scene once (names described and cached), then a short run.
    let warm = LoadConfig {
        requests: config.warm_up.unwrap_or(good.scenes() + 1000),
        ..config.clone()
    };
    phase(addrs, good.clone(), &warm, 0, Arc::new(AtomicUsize::new(0))).await;
    // With homes, each phase goes on from the requests before it (the arrange scenes
    // start again at the first, as they always did).
    let mut first = match *good {
        Good::Arrange(_) => 0,
        Good::Homes { .. } => warm.requests,
    };
    let recalled_per_request = match *good {
        Good::Arrange(_) => None,
        Good::Homes { .. } => {
            let r = recalled(addr, &good, first).await;
            first += RECALL_SAMPLE;
            r
        }
    };
    let after_warm_up = rss_sum(&pids);
    let cpu_before_quiet = cpu_sum(&pids);
    let trips_before_quiet = store_round_trips(addrs).await;
    let database_before_quiet = database_cpu_seconds();
    let quiet = phase(addrs, good.clone(), config, first, done.clone()).await;
    if let Good::Homes { .. } = *good {
        first += config.requests;
    }
    let after_quiet = rss_sum(&pids);
    let cpu_after_quiet = cpu_sum(&pids);
    let database = database_per_request(
        (trips_before_quiet, store_round_trips(addrs).await),
        (database_before_quiet, database_cpu_seconds()),
        quiet.requests,
    );
    let (under_attack, hostiles) = if !config.hostile.is_empty() {
        let (phase, reports) = attacked(addrs, good.clone(), config, first, done).await;
        (Some(phase), reports)
    } else {
        (None, Vec::new())
    };
    // Hostile work still running after its 408 would count here, in the phase's CPU.
    let cpu_after_attack = cpu_sum(&pids);
    let cpu = cpu_of(
        [cpu_before_quiet, cpu_after_quiet, cpu_after_attack],
        &quiet,
        under_attack.as_ref(),
        &hostiles,
    );
    let healthy_after = all_healthy(addrs).await;
    sampling.store(false, Ordering::Relaxed);
    let memory = (!pids.is_empty()).then(|| Memory {
        after_warm_up_mib: after_warm_up.unwrap_or(f64::NAN),
        after_quiet_mib: after_quiet.unwrap_or(f64::NAN),
        at_end_mib: rss_sum(&pids).unwrap_or(f64::NAN),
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
        good_route: match *good {
            Good::Arrange(_) => "/v1/arrange",
            Good::Homes { .. } => "/v1/homes/{home}/arrange",
        }
        .to_string(),
        homes: config.homes,
        receptacles_per_home: if config.homes > 0 {
            RECEPTACLES_PER_HOME
        } else {
            0
        },
        recalled_per_request,
        database,
        servers: addrs.len(),
    })
}

/// The good clients' phase beside one hostile client of each kind, the kinds spread
/// over `addrs`; the phase and what each hostile client got.
async fn attacked(
    addrs: &[SocketAddr],
    good: Arc<Good>,
    config: &LoadConfig,
    first: usize,
    done: Arc<AtomicUsize>,
) -> (Phase, Vec<Hostile>) {
    let stop = Arc::new(AtomicBool::new(false));
    let tasks: Vec<_> = config
        .hostile
        .iter()
        .enumerate()
        .map(|(i, &k)| hostile(addrs[i % addrs.len()], k, stop.clone(), config.homes))
        .collect();
    let good = phase(addrs, good, config, first, done).await;
    stop.store(true, Ordering::Relaxed);
    let mut reports = Vec::new();
    for t in tasks {
        if let Ok(r) = t.await {
            reports.push(r);
        }
    }
    (good, reports)
}

/// The first of `addrs` once each is on loopback and answers `/v1/health`.
async fn probe(addrs: &[SocketAddr]) -> Result<SocketAddr, LoadError> {
    for &addr in addrs {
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
    }
    addrs.first().copied().ok_or(LoadError::NoServers)
}

/// Whether every one of `addrs` answers `/v1/health` with 200.
async fn all_healthy(addrs: &[SocketAddr]) -> bool {
    for &addr in addrs {
        let healthy = match Connection::open(addr).await {
            Ok(mut c) => matches!(c.send("GET", "/v1/health", "").await, Ok((200, _))),
            Err(_) => false,
        };
        if !healthy {
            return false;
        }
    }
    true
}

/// The database's round trips and CPU per request over a phase of `requests`, from
/// their values before and after; `None` without a database server (no round trip
/// at all: SQLite).
fn database_per_request(
    trips: (Option<u64>, Option<u64>),
    cpu: (Option<f64>, Option<f64>),
    requests: usize,
) -> Option<Database> {
    let (Some(a), Some(b)) = trips else {
        return None;
    };
    if a == 0 && b == 0 {
        return None;
    }
    let n = requests.max(1) as f64;
    Some(Database {
        round_trips_per_request: b.saturating_sub(a) as f64 / n,
        cpu_per_request_s: match cpu {
            (Some(a), Some(b)) => Some((b - a) / n),
            _ => None,
        },
    })
}

/// The sum over `addrs` of `/metrics`' `consor_http_home_store_round_trips`; `None`
/// when a server does not show it (its store is SQLite, or not open).
async fn store_round_trips(addrs: &[SocketAddr]) -> Option<u64> {
    let mut sum = 0;
    for &addr in addrs {
        let mut c = Connection::open(addr).await.ok()?;
        let (status, text) = c.send("GET", "/metrics", "").await.ok()?;
        if status != 200 {
            return None;
        }
        sum += String::from_utf8_lossy(&text).lines().find_map(|l| {
            l.strip_prefix("consor_http_home_store_round_trips ")?
                .trim()
                .parse::<u64>()
                .ok()
        })?;
    }
    Some(sum)
}

/// CPU seconds of every process called `postgres` on this machine: the database
/// server's, when it runs here; `None` when there is none.
fn database_cpu_seconds() -> Option<f64> {
    let mut sum = None;
    for entry in std::fs::read_dir("/proc").ok()?.flatten() {
        let Some(pid) = entry
            .file_name()
            .to_str()
            .and_then(|n| n.parse::<u32>().ok())
        else {
            continue;
        };
        let comm = std::fs::read_to_string(format!("/proc/{pid}/comm")).unwrap_or_default();
        if comm.trim() == "postgres" {
            if let Some(c) = cpu_seconds(pid) {
                *sum.get_or_insert(0.0) += c;
            }
        }
    }
    sum
}

/// What the home store's database server did per good request of the quiet phase.
#[derive(Debug, Clone, Serialize)]
pub struct Database {
    /// Statements sent to it (each one round trip), over all servers.
    pub round_trips_per_request: f64,
    /// CPU seconds of its processes (`postgres`, when they run on this machine).
    pub cpu_per_request_s: Option<f64>,
}

/// The mean `home.recalled` of [`RECALL_SAMPLE`] home answers, requests `first`… of
/// `good` one at a time; `None` if one was not a 200 with it.
async fn recalled(addr: SocketAddr, good: &Good, first: usize) -> Option<f64> {
    let mut connection = Connection::open(addr).await.ok()?;
    let mut sum = 0.0;
    for i in first..first + RECALL_SAMPLE {
        let (path, authorization, body) = good.request(i);
        let headers: Vec<(&str, &str)> = authorization
            .map(|a| ("authorization", a))
            .into_iter()
            .collect();
        let (status, _, answer) = connection
            .send_with_headers("POST", path, &headers, body)
            .await
            .ok()?;
        if status != 200 {
            return None;
        }
        let v: serde_json::Value = serde_json::from_slice(&answer).ok()?;
        sum += v["home"]["recalled"].as_f64()?;
    }
    Some(sum / RECALL_SAMPLE as f64)
}
