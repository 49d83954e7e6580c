//! `consor bench --serve`: starts `consor serve` as a child process on a free loopback
//! port, drives it with `consor_server::load` and prints what was measured.

use crate::{bad_input, Failure};
use consor_server::load::{LoadConfig, LoadReport, Phase};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::{BufRead, BufReader, IsTerminal};
use std::net::SocketAddr;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The goal the issue sets for the good clients' p99 without hostile ones.
const P99_GOAL_MS: f64 = 25.0;

/// Runs the benchmark.
pub fn run(config: &LoadConfig, json: bool) -> Result<(), Failure> {
    if config.clients == 0 || config.requests == 0 {
        return Err(bad_input(anyhow::anyhow!(
            "--clients and --requests must be at least 1"
        )));
    }
    let exe = std::env::current_exe()?;
    let mut child = Command::new(exe)
        .args(["serve", "--addr", "127.0.0.1:0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()?;
    let pid = child.id();
    let mut line = String::new();
    BufReader::new(child.stdout.take().expect("piped"))
        .read_line(&mut line)
        .map_err(|e| anyhow::anyhow!("consor serve did not start: {e}"))?;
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
        println!("{v}");
    } else {
        print_report(&report, config, stop_ms, exit.code());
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

fn print_report(r: &LoadReport, config: &LoadConfig, stop_ms: f64, exit: Option<i32>) {
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    println!(
        "consor serve on 127.0.0.1 ({cores} cores), {} good clients, {}-object scenes:\n",
        config.clients, r.objects_per_scene
    );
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
    if !r.hostile.is_empty() {
        println!("\n  hostile clients (each must get a 4xx or be cut):");
        for h in &r.hostile {
            let answered: Vec<String> = h
                .answered
                .iter()
                .map(|(s, n)| format!("{n}× {s}"))
                .collect();
            println!(
                "    {:<28} {:>4} attempts: {}{} cut — {}",
                h.kind,
                h.attempts,
                if answered.is_empty() {
                    String::new()
                } else {
                    format!("{}, ", answered.join(", "))
                },
                h.cut,
                if h.refused_every_time() {
                    "refused every time"
                } else {
                    "SOME ANSWERED NOT 4xx"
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
