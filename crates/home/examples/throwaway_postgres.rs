//! A throwaway PostgreSQL server (`consor_home::testing`) for trying consor by hand
//! and for benchmarks: prints the URL of a fresh database, then runs until its
//! standard input ends (Ctrl-D, or the pipe from a script closes); its folder goes
//! with it.
//!
//! `cargo run -p consor-home --example throwaway_postgres [-- --durable]`
//! (`--durable`: with PostgreSQL's default `fsync`, as for measurements)

use consor_home::testing::TestPostgres;
use std::io::Read;

fn main() {
    let durable = std::env::args().any(|a| a == "--durable");
    let server = match TestPostgres::start_with(durable) {
        Ok(s) => s,
        Err(why) => {
            eprintln!("throwaway_postgres: {why}");
            std::process::exit(1);
        }
    };
    match server.fresh_database() {
        Ok(url) => println!("{url}"),
        Err(why) => {
            eprintln!("throwaway_postgres: {why}");
            std::process::exit(1);
        }
    }
    let _ = std::io::stdin().read_to_end(&mut Vec::new());
    drop(server);
}
