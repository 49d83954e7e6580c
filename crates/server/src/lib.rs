//! `consor serve`: consor as an HTTP service for robot stacks and people.
//!
//! - [`api`]: the JSON routes (`/v1/arrange`, `/v1/knowledge`, `/v1/schemas`,
//!   `/v1/draw`, `/v1/health`, `/v1/openapi.json`), their errors (400 malformed JSON,
//!   413 body too large, 422 a scene consor cannot take, 408 too slow, 503 busy) and
//!   the web page's files at `/`;
//! - [`homes`]: homes that remember, `/v1/homes/{home}` (`GET`, `DELETE`),
//!   `/v1/homes/{home}/arrange`, `/v1/homes/{home}/corrections` and
//!   `DELETE /v1/homes/{home}/receptacles/{receptacle}` and `.../objects/{object}`,
//!   kept in a `consor_home::HomeStore` opened on the first home request; and who may
//!   see a home: with a token file ([`homes::Tokens`]) a bearer token of the home or
//!   `*` (401 without a known token, 403 with another home's), without one anyone but
//!   only while the server listens on a loopback address (403 bound elsewhere);
//! - [`metrics`]: `/metrics` in the Prometheus text format;
//! - [`serve`]: the accept loop (header timeout, graceful shutdown on SIGINT/SIGTERM);
//!
//! Every request is answered by `consor_service`, the library the CLI calls too.

pub mod api;
pub mod homes;
pub mod metrics;
pub mod openapi;
mod page;

use consor_service::{Limits, Placer};
use std::future::Future;
use std::sync::Arc;
use std::time::Duration;
use thiserror::Error;
use tokio::net::TcpListener;

pub use api::router;

/// What the server enforces.
#[derive(Debug, Clone)]
pub struct ServerConfig {
    /// Most objects and receptacles per scene.
    pub limits: Limits,
    /// Largest request body, in bytes (413 beyond).
    pub max_body_bytes: usize,
    /// Longest a request may take, reading its body included (408 beyond).
    pub request_timeout: Duration,
    /// Longest a client may take to send a request's headers (the connection is closed).
    pub header_timeout: Duration,
    /// Requests in flight at once; more are answered 503 at once.
    pub concurrency: usize,
    /// Scenes placed at once (CPU work); other requests wait their turn.
    pub workers: usize,
    /// Most tokens of names new to the server that one request may ask to embed
    /// (422 beyond, before any is embedded): what a request can cost, bounded before
    /// it is paid.
    pub max_new_tokens: usize,
    /// Homes that remember: the store, each home's limits, the tokens.
    pub homes: homes::HomesConfig,
}

impl Default for ServerConfig {
    fn default() -> Self {
        ServerConfig {
            limits: Limits::default(),
            max_body_bytes: 1 << 20,
            request_timeout: Duration::from_secs(5),
            header_timeout: Duration::from_secs(5),
            concurrency: 256,
            workers: std::thread::available_parallelism().map_or(2, |n| n.get()),
            max_new_tokens: 8192,
            homes: homes::HomesConfig::default(),
        }
    }
}

/// Why the server could not run.
#[derive(Debug, Error)]
pub enum ServerError {
    /// The address cannot be listened on.
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        /// The address asked for.
        addr: String,
        /// Why.
        source: std::io::Error,
    },
    /// A setting cannot work.
    #[error("{0}")]
    Config(String),
    /// The token file cannot be read or holds a line it cannot take.
    #[error("token file {}: {message}", path.display())]
    TokenFile {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong (with the line's number).
        message: String,
    },
}

/// What every request handler shares.
#[derive(Clone)]
pub struct AppState {
    /// The model and knowledge, loaded once.
    pub placer: Arc<Placer>,
    /// The limits and timeouts.
    pub config: Arc<ServerConfig>,
    /// Request counters and latency histograms.
    pub metrics: Arc<metrics::Metrics>,
    /// One permit per scene placed at once.
    pub workers: Arc<tokio::sync::Semaphore>,
    /// The homes' store, opened on the first home request.
    pub homes: Arc<homes::HomeSlot>,
    /// Whether the listener is bound to a loopback address (set by [`serve`]): without
    /// a token file the home routes answer only then.
    pub loopback: bool,
}

impl AppState {
    /// State around a loaded placer.
    ///
    /// The placer enforces the configuration's scene limits.
    pub fn new(mut placer: Placer, config: ServerConfig) -> Result<AppState, ServerError> {
        placer.set_limits(config.limits);
        if config.workers == 0 || config.concurrency == 0 {
            return Err(ServerError::Config(
                "workers and concurrency must be at least 1".into(),
            ));
        }
        if config.max_body_bytes == 0 {
            return Err(ServerError::Config(
                "the body limit must be at least 1 byte".into(),
            ));
        }
        let home_limits = config.homes.limits;
        if home_limits.receptacles == 0 || home_limits.objects == 0 || home_limits.bytes == 0 {
            return Err(ServerError::Config(
                "a home's limits (receptacles, objects, bytes) must be at least 1".into(),
            ));
        }
        let homes = Arc::new(homes::HomeSlot::new(&config.homes));
        let metrics = Arc::new(metrics::Metrics::new());
        let watched = homes.clone();
        metrics.watch_round_trips(Box::new(move || watched.round_trips()));
        Ok(AppState {
            placer: Arc::new(placer),
            homes,
            loopback: false,
            workers: Arc::new(tokio::sync::Semaphore::new(config.workers)),
            config: Arc::new(config),
            metrics,
        })
    }
}

/// Binds `addr` (e.g. `127.0.0.1:8080`; port 0 picks a free one).
pub async fn bind(addr: &str) -> Result<TcpListener, ServerError> {
    TcpListener::bind(addr)
        .await
        .map_err(|source| ServerError::Bind {
            addr: addr.to_string(),
            source,
        })
}

/// Serves `state` on `listener` until `shutdown` resolves, then stops accepting and
/// lets the requests in flight finish (at most 10 s). Whether the listener is bound to
/// a loopback address sets [`AppState::loopback`].
///
/// The accept loop is our own (hyper-util's connection builder and graceful shutdown)
/// rather than `axum::serve`, which sets no timeout for reading a request's headers:
/// a client sending them a byte at a time would hold its connection forever.
pub async fn serve(
    listener: TcpListener,
    mut state: AppState,
    shutdown: impl Future<Output = ()>,
) -> std::io::Result<()> {
    use hyper_util::rt::{TokioIo, TokioTimer};
    state.loopback = homes::is_loopback(listener.local_addr()?.ip());
    let header_timeout = state.config.header_timeout;
    let app = router(state);
    let graceful = hyper_util::server::graceful::GracefulShutdown::new();
    let mut shutdown = std::pin::pin!(shutdown);
    loop {
        tokio::select! {
            accepted = listener.accept() => {
                let stream = match accepted {
                    Ok((stream, _)) => stream,
                    // Out of file descriptors and the like: wait instead of spinning.
                    Err(_) => {
                        tokio::time::sleep(Duration::from_millis(20)).await;
                        continue;
                    }
                };
                let _ = stream.set_nodelay(true);
                let service = hyper_util::service::TowerToHyperService::new(app.clone());
                let conn = hyper::server::conn::http1::Builder::new()
                    .timer(TokioTimer::new())
                    .header_read_timeout(header_timeout)
                    .serve_connection(TokioIo::new(stream), service);
                let conn = graceful.watch(conn);
                tokio::spawn(async move {
                    let _ = conn.await;
                });
            }
            _ = &mut shutdown => break,
        }
    }
    drop(listener);
    tokio::select! {
        _ = graceful.shutdown() => {}
        _ = tokio::time::sleep(Duration::from_secs(10)) => {}
    }
    Ok(())
}

/// Resolves on SIGINT (Ctrl-C) or SIGTERM. The handlers are installed when this is
/// called, not when the future is first polled, so that a signal sent as soon as a
/// server says it listens is not lost (call it before saying so, inside the runtime).
pub fn shutdown_signal() -> impl std::future::Future<Output = ()> {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, Signal, SignalKind};
        let interrupt = signal(SignalKind::interrupt()).ok();
        let terminate = signal(SignalKind::terminate()).ok();
        async fn received(signal: Option<Signal>) {
            match signal {
                Some(mut s) => {
                    s.recv().await;
                }
                None => std::future::pending::<()>().await,
            }
        }
        async move {
            tokio::select! {
                _ = received(interrupt) => {}
                _ = received(terminate) => {}
            }
        }
    }
    #[cfg(not(unix))]
    async {
        let _ = tokio::signal::ctrl_c().await;
    }
}
