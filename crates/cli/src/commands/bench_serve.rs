//! `consor bench --serve`: starts `consor serve` as a child process on a free loopback
//! port, drives it with `consor_load` and prints what was measured. With
//! `--homes N`, first fills a fresh store with N homes in a temporary folder and
//! writes their token file, and the child serves them.

use crate::{bad_input, Failure};
use consor_home::{PostgresUrl, StoreLocation};
use consor_load::{LoadConfig, LoadReport, Phase};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::{BufRead, BufReader, IsTerminal};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The goal the issue sets for the good clients' p99 without hostile ones.
const P99_GOAL_MS: f64 = 25.0;

/// Homes filled for the child server.
struct Filled {
    /// The temporary folder of the store and the token file, removed when dropped.
    _dir: tempfile::TempDir,
    /// The `--store` of the servers: the SQLite file, or the PostgreSQL URL.
    store: String,
    /// The SQLite file, whose size is reported.
    path: Option<PathBuf>,
    /// The PostgreSQL store, shown without its password.
    shown: Option<String>,
    tokens: PathBuf,
    /// Objects recorded.
    objects: usize,
    seconds: f64,
    /// The store on disk once filled (closed).
    bytes: u64,
}

/// Homes filled in a batch, between updates of the progress bar.
const FILL_BATCH: usize = 25;

/// Fills a fresh store with `homes` homes ([`consor_load::fill_homes`]) and
/// writes their token file, in a new temporary folder.
fn fill(homes: usize, progress: bool, url: Option<&PostgresUrl>) -> Result<Filled, Failure> {
    let dir = tempfile::Builder::new()
        .prefix("consor-bench-homes")
        .tempdir()?;
    let store_path = dir.path().join("homes.sqlite");
    let tokens = dir.path().join("tokens");
    std::fs::write(&tokens, consor_load::token_file(homes))?;
    let bar = progress.then(|| {
        let bar = ProgressBar::new(homes as u64);
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} homes filled ({eta} left)")
                .expect("a valid template"),
        );
        bar
    });
    let started = Instant::now();
    let store = match url {
        Some(url) => consor_home::HomeStore::open_location(&StoreLocation::Postgres(url.clone()))
            .map_err(super::home::store_failure)?,
        None => consor_home::HomeStore::open(&store_path).map_err(|e| anyhow::anyhow!(e))?,
    };
    let mut objects = 0;
    for first in (0..homes).step_by(FILL_BATCH) {
        let batch = first..(first + FILL_BATCH).min(homes);
        objects += consor_load::fill_homes(&store, batch.clone(), homes)
            .map_err(|e| anyhow::anyhow!(e))?;
        if let Some(b) = &bar {
            b.set_position(batch.end as u64);
        }
    }
    // Closed, the write-ahead log checkpointed into the file.
    drop(store);
    let seconds = started.elapsed().as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(Filled {
        bytes: if url.is_some() {
            0
        } else {
            consor_load::store_bytes(&store_path)
        },
        _dir: dir,
        store: match url {
            Some(u) => u.secret().to_string(),
            None => store_path.display().to_string(),
        },
        path: url.is_none().then_some(store_path),
        shown: url.map(|u| u.redacted()),
        tokens,
        objects,
        seconds,
    })
}

/// Runs the benchmark. `store`: a PostgreSQL URL to fill and serve the homes from,
/// with `servers` servers on it, and then SQLite in the same run (one server, the
/// same homes); `None`: SQLite only, one server.
pub fn run(
    config: &LoadConfig,
    json: bool,
    store: Option<&str>,
    servers: usize,
) -> Result<(), Failure> {
    if config.clients == 0 || config.requests == 0 || servers == 0 {
        return Err(bad_input(anyhow::anyhow!(
            "--clients, --requests and --servers must be at least 1"
        )));
    }
    let url = match store
        .map(StoreLocation::parse)
        .transpose()
        .map_err(bad_input)?
    {
        Some(StoreLocation::Postgres(url)) => Some(url),
        Some(StoreLocation::Path(_)) => {
            return Err(bad_input(anyhow::anyhow!(
                "--store takes a PostgreSQL URL (postgres://…); SQLite is measured in a \
                 fresh file of its own"
            )))
        }
        None => None,
    };
    if url.is_some() && config.homes == 0 {
        return Err(bad_input(anyhow::anyhow!("--store needs --homes")));
    }
    if url.is_none() && servers > 1 {
        return Err(bad_input(anyhow::anyhow!(
            "--servers beyond 1 needs a PostgreSQL --store: a SQLite file is one machine's"
        )));
    }
    if let Some(url) = &url {
        measure(config, json, Some(url), servers)?;
        if !json {
            println!("\nand SQLite, in the same run: one server, the same homes\n");
        }
    }
    measure(config, json, None, 1)
}

/// `consor serve` (`servers` of them), started on a free loopback port each, serving
/// `filled`'s homes; their processes and addresses.
fn spawn_servers(
    filled: Option<&Filled>,
    servers: usize,
) -> Result<Vec<(std::process::Child, SocketAddr)>, Failure> {
    let exe = std::env::current_exe()?;
    let mut started = Vec::new();
    for _ in 0..servers {
        let mut command = Command::new(&exe);
        command.args(["serve", "--addr", "127.0.0.1:0"]);
        if let Some(f) = filled {
            command
                .arg("--store")
                .arg(&f.store)
                .arg("--token-file")
                .arg(&f.tokens);
        }
        let mut child = command
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()?;
        let mut line = String::new();
        let mut stdout = BufReader::new(child.stdout.take().expect("piped"));
        stdout
            .read_line(&mut line)
            .map_err(|e| anyhow::anyhow!("consor serve did not start: {e}"))?;
        // What else it prints (with a token file, a second line) is read and dropped: a
        // closed pipe would end it with SIGPIPE.
        std::thread::spawn(move || std::io::copy(&mut stdout, &mut std::io::sink()));
        let addr: SocketAddr = line
            .split("http://")
            .nth(1)
            .and_then(|rest| rest.split_whitespace().next())
            .and_then(|a| a.parse().ok())
            .ok_or_else(|| anyhow::anyhow!("consor serve did not print its address: {line:?}"))?;
        started.push((child, addr));
    }
    Ok(started)
}

/// One measurement: homes filled (in PostgreSQL at `url`, else a fresh SQLite file),
/// `servers` servers on them, the load, the report.
fn measure(
    config: &LoadConfig,
    json: bool,
    url: Option<&PostgresUrl>,
    servers: usize,
) -> Result<(), Failure> {
    let progress = std::io::stderr().is_terminal() && !json;
    let filled = match config.homes {
        0 => None,
        n => Some(fill(n, progress, url)?),
    };
    if let (Some(f), false) = (&filled, json) {
        let kept = match &f.shown {
            Some(shown) => format!("the store is PostgreSQL at {shown}"),
            None => format!("the store is {:.1} MiB on disk", mib(f.bytes)),
        };
        println!(
            "filled {} homes × {} receptacles ({} objects) in {:.1} s: {kept}",
            config.homes,
            consor_load::RECEPTACLES_PER_HOME,
            f.objects,
            f.seconds,
        );
    }
    let mut children = spawn_servers(filled.as_ref(), servers)?;
    let addrs: Vec<SocketAddr> = children.iter().map(|(_, a)| *a).collect();
    let pids: Vec<u32> = children.iter().map(|(c, _)| c.id()).collect();
    let done = Arc::new(AtomicUsize::new(0));
    let phases = if config.hostile.is_empty() { 1 } else { 2 };
    let bar = if std::io::stderr().is_terminal() && !json {
        let bar = ProgressBar::new((config.requests * phases) as u64);
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} requests ({per_sec}, {eta} left)")
                .expect("a valid template"),
        );
        Some(bar)
    } else {
        None
    };
    let runtime = tokio::runtime::Runtime::new()?;
    let report = runtime.block_on(async {
        let watcher = {
            let (done, bar) = (done.clone(), bar.clone());
            tokio::spawn(async move {
                loop {
                    if let Some(b) = &bar {
                        b.set_position(done.load(Ordering::Relaxed) as u64);
                    }
                    tokio::time::sleep(Duration::from_millis(200)).await;
                }
            })
        };
        let report = consor_load::run_on(&addrs, &pids, config, done.clone()).await;
        watcher.abort();
        report
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    // Graceful shutdown on SIGTERM, timed.
    let stop = Instant::now();
    let mut exit = None;
    for (child, _) in &mut children {
        #[cfg(unix)]
        unsafe {
            libc::kill(child.id() as i32, libc::SIGTERM);
        }
        #[cfg(not(unix))]
        let _ = child.kill();
        // The first server's exit, or the first that is not 0.
        let code = child.wait()?.code();
        if exit.is_none() || code != Some(0) {
            exit = Some(code);
        }
    }
    let exit = exit.flatten();
    let stop_ms = stop.elapsed().as_secs_f64() * 1e3;
    let report = report.map_err(|e| anyhow::anyhow!(e))?;
    let on_disk = |f: &Filled| f.path.as_ref().map_or(0, |p| consor_load::store_bytes(p));
    if json {
        let mut v = serde_json::to_value(&report)?;
        v["store"] = serde_json::json!(if url.is_some() { "postgres" } else { "sqlite" });
        v["shutdown_ms"] = serde_json::json!(stop_ms);
        v["shutdown_exit_code"] = serde_json::json!(exit);
        v["cores"] = serde_json::json!(std::thread::available_parallelism().map_or(0, |n| n.get()));
        if let Some(f) = &filled {
            v["fill_seconds"] = serde_json::json!(f.seconds);
            v["fill_objects"] = serde_json::json!(f.objects);
            v["store_bytes"] = serde_json::json!(f.bytes);
            v["store_bytes_at_end"] = serde_json::json!(on_disk(f));
        }
        println!("{v}");
    } else {
        let store = filled
            .as_ref()
            .filter(|f| f.path.is_some())
            .map(|f| (f.bytes, on_disk(f)));
        print_report(&report, config, stop_ms, exit, store);
    }
    Ok(())
}

/// The hostile clients' lines of the report.
fn print_hostile(r: &LoadReport) {
    if !r.hostile.is_empty() {
        println!("\n  hostile clients (each must get a 4xx or be cut):");
        let width = r
            .hostile
            .iter()
            .map(|h| h.kind.chars().count())
            .max()
            .unwrap_or(0)
            .max(28);
        for h in &r.hostile {
            let answered: Vec<String> = h
                .answered
                .iter()
                .map(|(s, n)| format!("{n}× {s}"))
                .collect();
            println!(
                "    {:<width$} {:>4} attempts: {}{} cut — {}",
                h.kind,
                h.attempts,
                if answered.is_empty() {
                    String::new()
                } else {
                    format!("{}, ", answered.join(", "))
                },
                h.cut,
                match h.expected {
                    _ if !h.refused_every_time() => "SOME ANSWERED NOT 4xx".to_string(),
                    Some(e) if h.got_expected_every_time() => {
                        format!("refused every time, each with the {e} expected")
                    }
                    Some(e) => format!("refused every time, but NOT ALWAYS the {e} expected"),
                    None => "refused every time".to_string(),
                }
            );
        }
    }
}

fn phase_line(name: &str, p: &Phase) -> String {
    format!(
        "  {name:<22} {:>6} requests, {:>3} errors, {:>7.0} req/s, p50 {:>6.2} ms, p99 {:>6.2} ms, max {:>7.2} ms{}",
        p.requests,
        p.errors,
        p.throughput,
        p.p50_ms,
        p.p99_ms,
        p.max_ms,
        if p.cut_short { " (stopped at the time limit)" } else { "" }
    )
}

/// `bytes` in MiB.
fn mib(bytes: u64) -> f64 {
    bytes as f64 / (1 << 20) as f64
}

/// The report; `store`: with homes, the store's bytes on disk once filled and at the
/// end.
fn print_report(
    r: &LoadReport,
    config: &LoadConfig,
    stop_ms: f64,
    exit: Option<i32>,
    store: Option<(u64, u64)>,
) {
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    if r.servers > 1 {
        println!(
            "{} consor serve processes on one PostgreSQL store, the good clients spread over them, their CPU and memory summed:",
            r.servers
        );
    }
    if r.homes == 0 {
        println!(
            "consor serve on 127.0.0.1 ({cores} cores), {} good clients, {}-object scenes:\n",
            config.clients, r.objects_per_scene
        );
    } else {
        println!(
            "consor serve on 127.0.0.1 ({cores} cores), {} good clients, {}-object scenes, \
             home requests: POST {} with the home's bearer token, {} homes × {} receptacles \
             ({}):\n",
            config.clients,
            r.objects_per_scene,
            r.good_route,
            r.homes,
            r.receptacles_per_home,
            store.map_or("store in PostgreSQL".to_string(), |(filled, _)| format!(
                "store {:.1} MiB on disk",
                mib(filled)
            ))
        );
    }
    print_goals(r);
    print_hostile(r);
    print_costs(r, stop_ms, exit, store);
}

/// The phases' latencies against the goals, and with homes what recall added.
fn print_goals(r: &LoadReport) {
    println!("{}", phase_line("quiet", &r.quiet));
    let verdict = |ok: bool| if ok { "met" } else { "NOT met" };
    if let Some(a) = &r.under_attack {
        println!("{}", phase_line("beside hostile clients", a));
        println!(
            "\n  p99 beside hostile clients / quiet: {:.2}× (goal ≤ 2×: {})",
            a.p99_ms / r.quiet.p99_ms,
            verdict(a.p99_ms <= 2.0 * r.quiet.p99_ms)
        );
    }
    println!(
        "  quiet p99 {:.2} ms (goal ≤ {P99_GOAL_MS} ms: {}); errors {} (goal 0: {})",
        r.quiet.p99_ms,
        verdict(r.quiet.p99_ms <= P99_GOAL_MS),
        r.quiet.errors + r.under_attack.as_ref().map_or(0, |a| a.errors),
        verdict(r.quiet.errors + r.under_attack.as_ref().map_or(0, |a| a.errors) == 0)
    );
    if r.homes > 0 {
        println!(
            "  home arrange p99 {:.2} ms with {} homes × {} receptacles (goal ≤ {P99_GOAL_MS} ms: {})",
            r.quiet.p99_ms,
            r.homes,
            r.receptacles_per_home,
            verdict(r.quiet.p99_ms <= P99_GOAL_MS)
        );
        if let Some(a) = &r.under_attack {
            println!(
                "  home arrange p99 beside hostile clients {:.2} ms against 2 × quiet {:.2} ms = {:.2} ms (goal ≤ 2×: {})",
                a.p99_ms,
                r.quiet.p99_ms,
                2.0 * r.quiet.p99_ms,
                verdict(a.p99_ms <= 2.0 * r.quiet.p99_ms)
            );
        }
        match r.recalled_per_request {
            Some(n) => println!(
                "  recall added {n:.1} remembered objects to a scene (mean of {} answers after the warm-up)",
                consor_load::RECALL_SAMPLE
            ),
            None => println!("  recall: NOT read (a sampled answer was not a 200 with `home.recalled`)"),
        }
    }
}

/// What the run cost: database round trips and CPU, server CPU and memory, the store's
/// size, and how the servers answered and stopped.
fn print_costs(r: &LoadReport, stop_ms: f64, exit: Option<i32>, store: Option<(u64, u64)>) {
    if let Some(d) = &r.database {
        println!(
            "\n  PostgreSQL: {:.2} round trips per good request (quiet, all servers){}",
            d.round_trips_per_request,
            d.cpu_per_request_s.map_or(String::new(), |c| format!(
                "; its CPU {:.2} ms per good request (every `postgres` process here)",
                c * 1e3
            ))
        );
    }
    if let Some(c) = &r.cpu {
        println!(
            "\n  server CPU: {:.2} ms per good request (quiet); beside hostile clients {:.1} s in all, {:.3} s per hostile attempt beyond the good requests' share",
            c.per_good_request_s * 1e3,
            c.under_attack_s,
            c.per_hostile_request_s
        );
    }
    if let Some(m) = &r.memory {
        println!(
            "\n  server memory (RSS): {:.1} MiB after warm-up, {:.1} MiB after the quiet phase ({:+.1} %), {:.1} MiB at the end, peak {:.1} MiB",
            m.after_warm_up_mib,
            m.after_quiet_mib,
            100.0 * (m.after_quiet_mib / m.after_warm_up_mib - 1.0),
            m.at_end_mib,
            m.peak_mib
        );
    }
    if let Some((filled, at_end)) = store {
        println!(
            "  home store on disk: {:.1} MiB once filled, {:.1} MiB at the end",
            mib(filled),
            mib(at_end)
        );
    }
    println!(
        "  /v1/health after the run: {}; SIGTERM → exit {} in {stop_ms:.0} ms",
        if r.healthy_after {
            "200"
        } else {
            "NOT answering"
        },
        exit.map_or("by signal".to_string(), |c| c.to_string())
    );
}
