//! Fills a store with many homes and times the reads and writes a home makes:
//! `cargo run --release -p consor-home --example fill -- [homes] [path]`
//! (1,000 homes of 100 receptacles, 10 objects each, in a temporary file by default).

use consor_home::{HomeName, HomeStore};
use std::time::{Duration, Instant};

/// A home's view on `day`: the same 1,000 objects, each a receptacle further on than
/// the day before.
fn view(home: usize, day: usize) -> Vec<(String, Vec<String>)> {
    (0..100)
        .map(|r| {
            let objects = (0..10)
                .map(|o| format!("home {home} object {o} set {}", (r + 100 - day % 100) % 100))
                .collect();
            (format!("receptacle {r}"), objects)
        })
        .collect()
}

fn per_call(total: Duration, calls: usize) -> String {
    format!("{:.3} ms", total.as_secs_f64() * 1e3 / calls.max(1) as f64)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let homes: usize = args.next().map_or(Ok(1_000), |a| a.parse())?;
    let dir = tempfile::tempdir()?;
    let path = args
        .next()
        .map_or_else(|| dir.path().join("homes.sqlite"), Into::into);
    let store = HomeStore::open(&path)?;
    let names = (0..homes)
        .map(|h| HomeName::new(&format!("home-{h}")))
        .collect::<Result<Vec<_>, _>>()?;

    let started = Instant::now();
    for (h, name) in names.iter().enumerate() {
        store.record_view(name, &consor_home::view_of_names(&view(h, 0))?, 0)?;
    }
    let fill = started.elapsed();
    println!(
        "filled {homes} homes × 100 receptacles × 10 objects in {:.1} s ({} a 1,000-row view)",
        fill.as_secs_f64(),
        per_call(fill, homes)
    );

    let sample: Vec<usize> = (0..homes).step_by((homes / 100).max(1)).collect();
    let started = Instant::now();
    let mut rows = 0;
    for &h in &sample {
        rows += store.remembered(&names[h])?.len();
    }
    println!(
        "remembered(): {} a home ({rows} rows over {} homes)",
        per_call(started.elapsed(), sample.len()),
        sample.len()
    );

    let started = Instant::now();
    for &h in &sample {
        store.summary(&names[h])?;
    }
    println!(
        "summary(): {} a home",
        per_call(started.elapsed(), sample.len())
    );

    // Every object seen somewhere new: each view forgets 1,000 rows and writes 1,000.
    let started = Instant::now();
    for &h in &sample {
        store.record_view(&names[h], &consor_home::view_of_names(&view(h, 1))?, 1)?;
    }
    println!(
        "record_view() of a changed 100-receptacle view: {} a home",
        per_call(started.elapsed(), sample.len())
    );
    println!("{} homes in {}", store.home_count()?, path.display());
    Ok(())
}
