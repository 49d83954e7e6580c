//! A server on a free loopback port, and a client for it.

#![allow(dead_code)]

use consor_load::Connection;
use consor_server::{AppState, ServerConfig};
use consor_service::{Limits, ModelChoice, Placer};
use std::net::SocketAddr;

/// A running server: its address and the sender that stops it.
pub struct Running {
    pub addr: SocketAddr,
    pub stop: Option<tokio::sync::oneshot::Sender<()>>,
    pub done: tokio::task::JoinHandle<std::io::Result<()>>,
}

/// Starts the default method (consor-evidence) behind `config`.
pub async fn start(config: ServerConfig) -> Running {
    start_on(config, "127.0.0.1:0").await
}

/// [`start`] on `bind` (`0.0.0.0:0`: every address); the address returned is on
/// 127.0.0.1.
pub async fn start_on(config: ServerConfig, bind: &str) -> Running {
    let placer = tokio::task::spawn_blocking(move || {
        Placer::load(&ModelChoice::evidence(), true, Limits::default()).expect("the default method")
    })
    .await
    .unwrap();
    let state = AppState::new(placer, config).unwrap();
    let listener = consor_server::bind(bind).await.unwrap();
    let port = listener.local_addr().unwrap().port();
    let addr = SocketAddr::from(([127, 0, 0, 1], port));
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let done = tokio::spawn(consor_server::serve(listener, state, async {
        let _ = stopped.await;
    }));
    Running {
        addr,
        stop: Some(stop),
        done,
    }
}

/// One request on a fresh connection: status and body text.
pub async fn request(
    addr: SocketAddr,
    method: &str,
    path: &str,
    body: impl AsRef<[u8]>,
) -> (u16, String) {
    let mut connection = Connection::open(addr).await.unwrap();
    let (status, bytes) = connection.send(method, path, body).await.unwrap();
    (status, String::from_utf8_lossy(&bytes).into_owned())
}

/// One request with more headers on a fresh connection: status, headers and body
/// text.
pub async fn request_with(
    addr: SocketAddr,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: impl AsRef<[u8]>,
) -> (u16, hyper::HeaderMap, String) {
    let mut connection = Connection::open(addr).await.unwrap();
    let (status, headers, bytes) = connection
        .send_with_headers(method, path, headers, body)
        .await
        .unwrap();
    (
        status,
        headers,
        String::from_utf8_lossy(&bytes).into_owned(),
    )
}

/// The `error` field of an error answer (fails the test when it is not one).
pub fn error_of(body: &str) -> String {
    let v: serde_json::Value = serde_json::from_str(body).expect("a JSON error body");
    v["error"].as_str().expect("an error field").to_string()
}
