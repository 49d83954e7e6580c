//! `consor serve`: the JSON API and the web page (`consor_server`).

use super::models::service_failure;
use crate::{bad_input, Failure};
use consor_server::homes::{HomesConfig, Tokens};
use consor_server::{AppState, ServerConfig};
use consor_service::{Limits, ModelChoice, Placer};
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

/// Arguments of `consor serve`.
#[derive(clap::Args)]
pub struct Args {
    /// Address to listen on (port 0 picks a free port; the address is printed).
    #[arg(long, default_value = "127.0.0.1:8080")]
    addr: String,
    /// `consor-evidence` (default: any names, the placed objects' evidence first),
    /// `consor-open` (the open-vocabulary network), `consor-benchmark` (the 67 ConSOR
    /// objects), the no-learning `nearest`, `context` or `affinity`, or a checkpoint
    /// file of either network.
    #[arg(long, default_value = "consor-evidence")]
    model: String,
    /// Most objects per scene (placed and on the table).
    #[arg(long, default_value_t = Limits::default().max_objects)]
    max_objects: usize,
    /// Most receptacles per scene.
    #[arg(long, default_value_t = Limits::default().max_receptacles)]
    max_receptacles: usize,
    /// Largest request body in bytes (413 beyond).
    #[arg(long, default_value_t = ServerConfig::default().max_body_bytes)]
    max_body_bytes: usize,
    /// Longest a request may take in milliseconds, reading its body included (408).
    #[arg(long, default_value_t = 5000)]
    timeout_ms: u64,
    /// Requests in flight at once; more are answered 503.
    #[arg(long, default_value_t = ServerConfig::default().concurrency)]
    concurrency: usize,
    /// Scenes placed at once (default: one per core).
    #[arg(long, default_value_t = ServerConfig::default().workers)]
    workers: usize,
    /// Most tokens of names new to the server one request may ask to embed (422
    /// beyond, refused before embedding any).
    #[arg(long, default_value_t = ServerConfig::default().max_new_tokens)]
    max_new_tokens: usize,
    /// The home store of the `/v1/homes` routes: a SQLite file (opened on the first
    /// home request), or a PostgreSQL URL shared by several servers
    /// (`postgres://USER@HOST:PORT/DB?sslmode=…`, connected to at start; a password is
    /// best given in `PGPASSWORD`). Default: `$CONSOR_STORE`, else
    /// `$CONSOR_DATA/homes.sqlite`, else the XDG data folder's `consor/homes.sqlite`.
    #[arg(long, value_name = "PATH|URL")]
    store: Option<String>,
    /// Who may see which home: lines of `HOME TOKEN` (`*` as HOME: every home; `#`
    /// comments), tokens of at least 16 characters; home requests then need
    /// `Authorization: Bearer TOKEN`. Without it the home routes answer only on a
    /// loopback address.
    #[arg(long, value_name = "FILE")]
    token_file: Option<PathBuf>,
    /// Most receptacles one home remembers (the least recently seen go first).
    #[arg(long, default_value_t = consor_home::MemoryLimits::default().receptacles)]
    home_max_receptacles: usize,
    /// Most objects one home remembers, over all its receptacles (the oldest go first).
    #[arg(long, default_value_t = consor_home::MemoryLimits::default().objects)]
    home_max_objects: usize,
    /// Most bytes of names one home keeps (the oldest memories go first).
    #[arg(long, default_value_t = consor_home::MemoryLimits::default().bytes)]
    home_max_bytes: usize,
}

/// Runs the command until SIGINT or SIGTERM.
pub fn run(args: Args) -> Result<(), Failure> {
    let limits = Limits {
        max_objects: args.max_objects,
        max_receptacles: args.max_receptacles,
    };
    let tokens = match &args.token_file {
        Some(path) => Some(Tokens::read(path).map_err(bad_input)?),
        None => None,
    };
    let store = super::home::StoreArg {
        store: args.store.clone(),
    }
    .location()?;
    let homes = HomesConfig {
        store: store.clone(),
        limits: consor_home::MemoryLimits {
            receptacles: args.home_max_receptacles,
            objects: args.home_max_objects,
            bytes: args.home_max_bytes,
        },
        tokens,
    };
    let config = ServerConfig {
        limits,
        max_body_bytes: args.max_body_bytes,
        request_timeout: Duration::from_millis(args.timeout_ms),
        concurrency: args.concurrency,
        workers: args.workers,
        max_new_tokens: args.max_new_tokens,
        homes,
        ..ServerConfig::default()
    };
    let choice = ModelChoice::parse(&args.model).map_err(service_failure)?;
    let placer = Placer::load(&choice, true, limits).map_err(service_failure)?;
    crate::progress::note_embedding();
    placer.warm_up().map_err(service_failure)?;
    let state = AppState::new(placer, config).map_err(bad_input)?;
    // A PostgreSQL store is reached (and migrated) now: one that cannot be is refused
    // at start, not at the first home request.
    if let Some(consor_home::StoreLocation::Postgres(url)) = &store {
        state
            .homes
            .store()
            .map_err(|e| bad_input(anyhow::anyhow!("{e}")))?;
        eprintln!("consor serve: homes are kept in PostgreSQL at {url}");
    }
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(async {
        let listener = consor_server::bind(&args.addr).await.map_err(bad_input)?;
        let addr = listener.local_addr()?;
        let stop = consor_server::shutdown_signal();
        println!(
            "consor serve: listening on http://{addr} ({}); Ctrl-C stops",
            state.placer.method()
        );
        let tokens = state.config.homes.tokens.as_ref();
        if let (Some(tokens), Some(path)) = (tokens, &args.token_file) {
            println!(
                "consor serve: the /v1/homes routes need a bearer token ({} lines of {})",
                tokens.len(),
                path.display()
            );
        } else if !consor_server::homes::is_loopback(addr.ip()) {
            eprintln!(
                "consor serve: note: {addr} is not a loopback address and there is no \
                 --token-file, so the /v1/homes routes answer 403; give `--token-file FILE` \
                 (lines of `HOME TOKEN`) to serve homes here"
            );
        }
        std::io::stdout().flush()?;
        consor_server::serve(listener, state, stop).await?;
        eprintln!("consor serve: stopped");
        Ok(())
    })
}
