//! `consor bench --serve`: starts `consor serve` as a child process on a free loopback
//! port, drives it with `consor_server::load` and prints what was measured. With
//! `--homes N`, first fills a fresh store with N homes in a temporary folder and
//! writes their token file, and the child serves them.

use crate::{bad_input, Failure};
use consor_server::load::{LoadConfig, LoadReport, Phase};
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
    store: PathBuf,
    tokens: PathBuf,
    /// Objects recorded.
    objects: usize,
    seconds: f64,
    /// The store on disk once filled (closed).
    bytes: u64,
}

/// Homes filled in a batch, between updates of the progress bar.
const FILL_BATCH: usize = 25;

/// Fills a fresh store with `homes` homes ([`consor_server::load::fill_homes`]) and
/// writes their token file, in a new temporary folder.
fn fill(homes: usize, progress: bool) -> Result<Filled, Failure> {
    use consor_server::load;
    let dir = tempfile::Builder::new()
        .prefix("consor-bench-homes")
        .tempdir()?;
    let store_path = dir.path().join("homes.sqlite");
    let tokens = dir.path().join("tokens");
    std::fs::write(&tokens, load::token_file(homes))?;
    let bar = progress.then(|| {
        let bar = ProgressBar::new(homes as u64);
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} homes filled ({eta} left)")
                .expect("a valid template"),
        );
        bar
    });
    let started = Instant::now();
    let store = consor_home::HomeStore::open(&store_path).map_err(|e| anyhow::anyhow!(e))?;
    let mut objects = 0;
    for first in (0..homes).step_by(FILL_BATCH) {
        let batch = first..(first + FILL_BATCH).min(homes);
        objects +=
            load::fill_homes(&store, batch.clone(), homes).map_err(|e| anyhow::anyhow!(e))?;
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
        bytes: load::store_bytes(&store_path),
        _dir: dir,
        store: store_path,
        tokens,
        objects,
        seconds,
    })
}

/// Runs the benchmark.
pub fn run(config: &LoadConfig, json: bool) -> Result<(), Failure> {
    if config.clients == 0 || config.requests == 0 {
        return Err(bad_input(anyhow::anyhow!(
            "--clients and --requests must be at least 1"
        )));
    }
    let progress = std::io::stderr().is_terminal() && !json;
    let filled = match config.homes {
        0 => None,
        n => Some(fill(n, progress)?),
    };
    if let (Some(f), false) = (&filled, json) {
        println!(
            "filled {} homes × {} receptacles ({} objects) in {:.1} s: the store is {:.1} MiB on disk",
            config.homes,
            consor_server::load::RECEPTACLES_PER_HOME,
            f.objects,
            f.seconds,
            f.bytes as f64 / (1 << 20) as f64
        );
    }
    let exe = std::env::current_exe()?;
    let mut command = Command::new(exe);
    command.args(["serve", "--addr", "127.0.0.1:0"]);
    if let Some(f) = &filled {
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
    let pid = child.id();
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
        let report = consor_server::load::run(addr, Some(pid), config, done.clone()).await;
        watcher.abort();
        report
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    // Graceful shutdown on SIGTERM, timed.
    let stop = Instant::now();
    #[cfg(unix)]
    unsafe {
        libc::kill(pid as i32, libc::SIGTERM);
    }
    #[cfg(not(unix))]
    let _ = child.kill();
    let exit = child.wait()?;
    let stop_ms = stop.elapsed().as_secs_f64() * 1e3;
    let report = report.map_err(|e| anyhow::anyhow!(e))?;
    if json {
        let mut v = serde_json::to_value(&report)?;
        v["shutdown_ms"] = serde_json::json!(stop_ms);
        v["shutdown_exit_code"] = serde_json::json!(exit.code());
        v["cores"] = serde_json::json!(std::thread::available_parallelism().map_or(0, |n| n.get()));
        if let Some(f) = &filled {
            v["fill_seconds"] = serde_json::json!(f.seconds);
            v["fill_objects"] = serde_json::json!(f.objects);
            v["store_bytes"] = serde_json::json!(f.bytes);
            v["store_bytes_at_end"] = serde_json::json!(consor_server::load::store_bytes(&f.store));
        }
        println!("{v}");
    } else {
        let store = filled
            .as_ref()
            .map(|f| (f.bytes, consor_server::load::store_bytes(&f.store)));
        print_report(&report, config, stop_ms, exit.code(), store);
    }
    Ok(())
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
    if r.homes == 0 {
        println!(
            "consor serve on 127.0.0.1 ({cores} cores), {} good clients, {}-object scenes:\n",
            config.clients, r.objects_per_scene
        );
    } else {
        println!(
            "consor serve on 127.0.0.1 ({cores} cores), {} good clients, {}-object scenes, \
             home requests: POST {} with the home's bearer token, {} homes × {} receptacles \
             (store {:.1} MiB on disk):\n",
            config.clients,
            r.objects_per_scene,
            r.good_route,
            r.homes,
            r.receptacles_per_home,
            store.map_or(f64::NAN, |(filled, _)| mib(filled))
        );
    }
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
                consor_server::load::RECALL_SAMPLE
            ),
            None => println!("  recall: NOT read (a sampled answer was not a 200 with `home.recalled`)"),
        }
    }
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
