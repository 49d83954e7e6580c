//! `/metrics`: requests, errors and latency per route, in the Prometheus text format
//! (prometheus-client's OpenMetrics encoder).

use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{exponential_buckets, Histogram};
use prometheus_client::registry::Registry;
use std::sync::Arc;
use std::time::Instant;

/// A route and the status it answered.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct Answered {
    /// The route's pattern (`/v1/arrange`), or `unmatched`.
    pub route: String,
    /// HTTP status code.
    pub status: u16,
}

/// A route.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct Route {
    /// The route's pattern, or `unmatched`.
    pub route: String,
}

fn latency_histogram() -> Histogram {
    // 0.25 ms … 4 s.
    Histogram::new(exponential_buckets(0.000_25, 2.0, 15))
}

/// The server's metrics.
pub struct Metrics {
    registry: Registry,
    requests: Family<Answered, Counter>,
    errors: Family<Answered, Counter>,
    latency: Family<Route, Histogram, fn() -> Histogram>,
    in_flight: Gauge,
    store_round_trips: Gauge,
    round_trips: std::sync::OnceLock<RoundTrips>,
}

/// Reads the home store's round trips so far (`None`: no database server, or not open).
pub type RoundTrips = Box<dyn Fn() -> Option<u64> + Send + Sync>;

impl Default for Metrics {
    fn default() -> Self {
        Self::new()
    }
}

impl Metrics {
    /// Empty counters, registered.
    pub fn new() -> Metrics {
        let mut registry = Registry::with_prefix("consor_http");
        let requests = Family::<Answered, Counter>::default();
        let errors = Family::<Answered, Counter>::default();
        let latency = Family::<Route, Histogram, fn() -> Histogram>::new_with_constructor(
            latency_histogram as fn() -> Histogram,
        );
        let in_flight = Gauge::default();
        registry.register("requests", "Requests answered", requests.clone());
        registry.register(
            "errors",
            "Requests answered with a 4xx or 5xx status",
            errors.clone(),
        );
        registry.register(
            "request_duration_seconds",
            "Time from the request's arrival to its answer",
            latency.clone(),
        );
        registry.register("in_flight", "Requests being answered", in_flight.clone());
        let store_round_trips = Gauge::default();
        registry.register(
            "home_store_round_trips",
            "Statements the home store sent to its database server (PostgreSQL) since the start, each one round trip",
            store_round_trips.clone(),
        );
        Metrics {
            registry,
            requests,
            errors,
            latency,
            in_flight,
            store_round_trips,
            round_trips: std::sync::OnceLock::new(),
        }
    }

    /// Counts one answered request.
    pub fn record(&self, route: &str, status: u16, seconds: f64) {
        let answered = Answered {
            route: route.to_string(),
            status,
        };
        self.requests.get_or_create(&answered).inc();
        if status >= 400 {
            self.errors.get_or_create(&answered).inc();
        }
        self.latency
            .get_or_create(&Route {
                route: route.to_string(),
            })
            .observe(seconds);
    }

    /// Where the home store's round trips are read from, at each exposition.
    pub fn watch_round_trips(&self, read: RoundTrips) {
        let _ = self.round_trips.set(read);
    }

    /// The text exposition.
    pub fn encode(&self) -> String {
        if let Some(n) = self.round_trips.get().and_then(|read| read()) {
            self.store_round_trips
                .set(i64::try_from(n).unwrap_or(i64::MAX));
        }
        let mut out = String::new();
        // Writing into a String cannot fail.
        let _ = prometheus_client::encoding::text::encode(&mut out, &self.registry);
        out
    }
}

/// Middleware: times and counts every request.
pub async fn track(State(metrics): State<Arc<Metrics>>, request: Request, next: Next) -> Response {
    let route = request
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_string(), |p| p.as_str().to_string());
    let start = Instant::now();
    metrics.in_flight.inc();
    let response = next.run(request).await;
    metrics.in_flight.dec();
    metrics.record(
        &route,
        response.status().as_u16(),
        start.elapsed().as_secs_f64(),
    );
    response
}

/// `GET /metrics`.
pub async fn exposition(State(metrics): State<Arc<Metrics>>) -> impl IntoResponse {
    (
        [(
            axum::http::header::CONTENT_TYPE,
            "application/openmetrics-text; version=1.0.0; charset=utf-8",
        )],
        metrics.encode(),
    )
}
