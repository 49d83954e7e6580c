//! The routes, their request and answer types, and their errors.

use crate::{homes, metrics, openapi, page, AppState};
use axum::error_handling::HandleErrorLayer;
use axum::extract::{FromRequest, Request, State};
use axum::http::{header, HeaderMap, Method, StatusCode, Uri};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::{Json, Router};
use consor_knowledge::{user_text, Knowledge};
use consor_scene::map::NotNull;
use consor_scene::{NamedScene, SceneOptions, SceneWith};
use consor_service::{answers, Arrangement, Limits, ServiceError};
use http_body_util::BodyExt;
use serde::de::MapAccess;
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::Value;
use tower::ServiceBuilder;
use utoipa::{OpenApi, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// An error answer: `{"error": "…"}`, with the line and column of malformed JSON.
#[derive(Debug, Serialize, ToSchema)]
pub struct ApiError {
    /// What is wrong, in words.
    pub error: String,
    /// Line of malformed JSON (400 only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub line: Option<usize>,
    /// Column of malformed JSON (400 only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub column: Option<usize>,
    #[serde(skip)]
    status: StatusCode,
    /// A 401's `WWW-Authenticate` challenge.
    #[serde(skip)]
    challenge: Option<String>,
    /// A 503's `Retry-After`, in seconds.
    #[serde(skip)]
    retry_after: Option<u64>,
}

impl ApiError {
    /// An error with a status and a message.
    pub fn new(status: StatusCode, error: impl Into<String>) -> ApiError {
        ApiError {
            error: error.into(),
            line: None,
            column: None,
            status,
            challenge: None,
            retry_after: None,
        }
    }

    /// With a `Retry-After` of `seconds` (a 503).
    pub fn with_retry_after(self, seconds: u64) -> ApiError {
        ApiError {
            retry_after: Some(seconds),
            ..self
        }
    }

    /// With a `WWW-Authenticate` challenge (a 401).
    pub fn with_challenge(self, challenge: String) -> ApiError {
        ApiError {
            challenge: Some(challenge),
            ..self
        }
    }

    fn internal(e: impl std::fmt::Display) -> ApiError {
        ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, e.to_string())
    }
}

/// The `Retry-After` (seconds) of a home route whose store cannot be reached.
pub const STORE_RETRY_AFTER_S: u64 = 1;

impl From<ServiceError> for ApiError {
    fn from(e: ServiceError) -> Self {
        if e.is_input() {
            ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, e.to_string())
        } else if e.is_unavailable() {
            // The one place a store that cannot be reached becomes an answer.
            ApiError::new(StatusCode::SERVICE_UNAVAILABLE, e.to_string())
                .with_retry_after(STORE_RETRY_AFTER_S)
        } else {
            ApiError::internal(e)
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let challenge = self
            .challenge
            .as_deref()
            .and_then(|c| header::HeaderValue::from_str(c).ok());
        let retry_after = self.retry_after;
        let mut response = (self.status, Json(self)).into_response();
        if let Some(challenge) = challenge {
            response
                .headers_mut()
                .insert(header::WWW_AUTHENTICATE, challenge);
        }
        if let Some(seconds) = retry_after {
            response
                .headers_mut()
                .insert(header::RETRY_AFTER, header::HeaderValue::from(seconds));
        }
        response
    }
}

/// `POST /v1/arrange`: a scene (either key style), and optionally `ask_below`.
//
// Read as a `SceneWith` in one pass (the scene's read limits stop it where it passes
// one); the serde attributes only describe its JSON for the OpenAPI document.
#[derive(Debug, ToSchema)]
pub struct ArrangeRequest {
    /// Leave objects whose probability is under this on the table and ask about them.
    #[serde(default)]
    pub ask_below: Option<f64>,
    /// The scene: `{"objects"?: [...], "scene": {"pantry": [...], "table": [...]}}`.
    #[serde(flatten)]
    #[schema(value_type = consor_service::SceneJson)]
    pub scene: NamedScene,
}

/// The one optional key a request adds beside a scene's keys.
trait OptionKey {
    /// Its name.
    const KEY: &'static str;
    /// Its value.
    type Value;
}

/// The value of `K`, read in the scene's pass ([`SceneWith`]).
struct Beside<K: OptionKey>(Option<K::Value>);

impl<K: OptionKey> Default for Beside<K> {
    fn default() -> Self {
        Beside(None)
    }
}

impl<'de, K: OptionKey> SceneOptions<'de> for Beside<K>
where
    K::Value: Deserialize<'de>,
{
    const KEYS: &'static [&'static str] = &[K::KEY];
    fn read_value<A: MapAccess<'de>>(&mut self, _: &str, map: &mut A) -> Result<(), A::Error> {
        if self.0.is_some() {
            return Err(serde::de::Error::duplicate_field(K::KEY));
        }
        self.0 = Some(map.next_value::<NotNull<K::Value>>()?.0);
        Ok(())
    }
}

/// A scene and the value of `K` beside it.
fn scene_beside<'de, K: OptionKey, D: Deserializer<'de>>(
    d: D,
) -> Result<(NamedScene, Option<K::Value>), D::Error>
where
    K::Value: Deserialize<'de>,
{
    let SceneWith { scene, options } = SceneWith::<Beside<K>>::deserialize(d)?;
    Ok((scene, options.0))
}

struct AskBelow;

impl OptionKey for AskBelow {
    const KEY: &'static str = "ask_below";
    type Value = f64;
}

impl<'de> Deserialize<'de> for ArrangeRequest {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let (scene, ask_below) = scene_beside::<AskBelow, D>(d)?;
        Ok(ArrangeRequest { ask_below, scene })
    }
}

/// `POST /v1/knowledge`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct KnowledgeRequest {
    /// Object names, any text (at most 200).
    pub names: Vec<String>,
}

/// `POST /v1/schemas`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SchemasRequest {
    /// Names of known ConSOR objects (a multiset: repeat a name for two of it).
    pub objects: Vec<String>,
}

/// `POST /v1/draw`: a scene, and optionally a title.
// Read as `ArrangeRequest` is.
#[derive(Debug, ToSchema)]
pub struct DrawRequest {
    /// The picture's title.
    #[serde(default)]
    pub title: Option<String>,
    /// The scene, as for `/v1/arrange`.
    #[serde(flatten)]
    #[schema(value_type = consor_service::SceneJson)]
    pub scene: NamedScene,
}

struct Title;

impl OptionKey for Title {
    const KEY: &'static str = "title";
    type Value = String;
}

impl<'de> Deserialize<'de> for DrawRequest {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let (scene, title) = scene_beside::<Title, D>(d)?;
        Ok(DrawRequest { title, scene })
    }
}

/// `GET /v1/health`.
#[derive(Debug, Serialize, ToSchema)]
pub struct Health {
    /// `ok` while the server answers.
    pub status: String,
    /// Which model places scenes.
    pub model: String,
    /// The sentence embedding of every name: `all-mpnet-base-v2` or `all-MiniLM-L6-v2`.
    pub embedding: String,
    /// Why the server is not on all-mpnet-base-v2, when it fell back to MiniLM.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub embedding_fallback: Option<String>,
    /// Whether placements carry probabilities (so `ask_below` works).
    pub probabilities: bool,
    /// Scene limits.
    pub limits: Limits,
    /// Largest request body in bytes.
    pub max_body_bytes: usize,
    /// Longest a request may take, in milliseconds.
    pub request_timeout_ms: u64,
    /// Most tokens of names new to the server one request may ask to embed.
    pub max_new_tokens: usize,
    /// consor's version.
    pub version: String,
}

/// The API's routes, each declared once, with its handler's OpenAPI annotation: the
/// router ([`router`]) and the OpenAPI document ([`crate::openapi::openapi`]) are both
/// made from this one list. A new route is its handler and one line here.
pub fn routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::with_openapi(openapi::Document::openapi())
        .routes(routes!(arrange))
        .routes(routes!(knowledge))
        .routes(routes!(schemas))
        .routes(routes!(draw))
        .routes(routes!(health))
        .routes(routes!(homes::show, homes::forget_home))
        .routes(routes!(homes::arrange))
        .routes(routes!(homes::correct))
        .routes(routes!(homes::forget_receptacle))
        .routes(routes!(homes::forget_object))
}

/// All routes with their limits: the API ([`routes`]), its OpenAPI document,
/// `/metrics` and the page.
pub fn router(state: AppState) -> Router {
    let config = state.config.clone();
    let limits = ServiceBuilder::new()
        .layer(HandleErrorLayer::new(overload_or_timeout))
        .load_shed()
        .layer(tower::limit::GlobalConcurrencyLimitLayer::new(
            config.concurrency,
        ))
        .timeout(config.request_timeout);
    let (api, document) = routes().split_for_parts();
    let document = Json(document);
    let api = api
        .route("/v1/openapi.json", get(move || async move { document }))
        .route("/", get(page::index))
        .route("/app.js", get(page::script))
        .route("/style.css", get(page::style))
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(limits)
        .with_state(state.clone());
    let metrics_route = Router::new()
        .route("/metrics", get(metrics::exposition))
        .with_state(state.metrics.clone());
    api.merge(metrics_route)
        .layer(axum::middleware::from_fn_with_state(
            state.metrics.clone(),
            metrics::track,
        ))
}

async fn overload_or_timeout(e: tower::BoxError) -> ApiError {
    if e.is::<tower::timeout::error::Elapsed>() {
        ApiError::new(
            StatusCode::REQUEST_TIMEOUT,
            "the request took too long (the server's request timeout)",
        )
    } else if e.is::<tower::load_shed::error::Overloaded>() {
        ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "too many requests in flight; try again shortly",
        )
    } else {
        ApiError::internal(e)
    }
}

async fn not_found(method: Method, uri: Uri) -> ApiError {
    ApiError::new(
        StatusCode::NOT_FOUND,
        format!(
            "no route {method} {}; the API is described at /v1/openapi.json",
            user_text(&uri.to_string(), '\'')
        ),
    )
}

async fn method_not_allowed(method: Method, uri: Uri) -> ApiError {
    ApiError::new(
        StatusCode::METHOD_NOT_ALLOWED,
        format!(
            "{} does not take {method}; the API is described at /v1/openapi.json",
            user_text(uri.path(), '\'')
        ),
    )
}

/// The body, refused with 413 beyond the limit.
async fn read_body(state: &AppState, request: Request) -> Result<axum::body::Bytes, ApiError> {
    let max = state.config.max_body_bytes;
    let too_large = || {
        ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!("the request body is over the limit of {max} bytes"),
        )
    };
    let declared = request
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    if declared.is_some_and(|n| n > max as u64) {
        return Err(too_large());
    }
    let limited = http_body_util::Limited::new(request.into_body(), max);
    match limited.collect().await {
        Ok(body) => Ok(body.to_bytes()),
        Err(e) if e.is::<http_body_util::LengthLimitError>() => Err(too_large()),
        Err(e) => Err(ApiError::new(
            StatusCode::BAD_REQUEST,
            format!("cannot read the request body: {e}"),
        )),
    }
}

/// Parses JSON: malformed is 400 (with line and column), valid but unusable 422.
/// A body that is not UTF-8 is 400, at its first bad byte; a UTF-8 byte-order mark is
/// skipped.
fn parse<T: serde::de::DeserializeOwned>(body: &[u8], limits: Limits) -> Result<T, ApiError> {
    let text = consor_scene::utf8_text(body).map_err(|fault| {
        let (line, column) = fault.position();
        ApiError {
            error: fault.message("the request body", "send UTF-8"),
            line: Some(line),
            column: Some(column),
            status: StatusCode::BAD_REQUEST,
            challenge: None,
            retry_after: None,
        }
    })?;
    // A scene inside the request stops being read where it passes a limit (422).
    let (read, _) = consor_scene::within_limits(limits.reading(), || serde_json::from_str(text));
    read.map_err(|e| {
        let message = consor_scene::json_message(&e);
        match e.classify() {
            serde_json::error::Category::Syntax | serde_json::error::Category::Eof => ApiError {
                error: format!(
                    "malformed JSON at line {}, column {}: {message}",
                    e.line(),
                    e.column().max(1)
                ),
                line: Some(e.line()),
                column: Some(e.column().max(1)),
                status: StatusCode::BAD_REQUEST,
                challenge: None,
                retry_after: None,
            },
            _ => ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, message),
        }
    })
}

/// A JSON request body, read under the server's limits: over the body limit 413,
/// malformed JSON 400 (with line and column), valid JSON consor cannot take 422
/// ([`read_body`], then [`parse`]). The one extractor of every JSON route.
pub struct JsonBody<T>(pub T);

impl<T: serde::de::DeserializeOwned> FromRequest<AppState> for JsonBody<T> {
    type Rejection = ApiError;

    async fn from_request(request: Request, state: &AppState) -> Result<Self, ApiError> {
        let body = read_body(state, request).await?;
        Ok(JsonBody(parse(&body, state.placer.limits())?))
    }
}

/// The names a request may bring that the server has not embedded yet: what its token
/// budget ([`crate::ServerConfig::max_new_tokens`]) is checked against, in [`answer`].
pub(crate) trait NamesToEmbed {
    /// The names it asks to embed (none for a request that embeds nothing).
    fn names(&self) -> Vec<&str>;
}

impl NamesToEmbed for ArrangeRequest {
    fn names(&self) -> Vec<&str> {
        let scene = &self.scene;
        let receptacles = scene.receptacles().iter().map(|r| r.name.as_str());
        scene
            .objects()
            .iter()
            .map(String::as_str)
            .chain(receptacles)
            .collect()
    }
}

impl NamesToEmbed for KnowledgeRequest {
    fn names(&self) -> Vec<&str> {
        // Past the most names one request may ask about, the answer is that limit's.
        if self.names.len() > answers::MAX_NAMES {
            return Vec::new();
        }
        self.names.iter().map(String::as_str).collect()
    }
}

impl NamesToEmbed for SchemasRequest {
    // Known ConSOR objects only: nothing is embedded.
    fn names(&self) -> Vec<&str> {
        Vec::new()
    }
}

/// A JSON route's answer.
pub(crate) type Answer<T> = Result<Json<T>, ApiError>;

/// Answers a request with `f` on the blocking pool ([`work`]), once its new names are
/// within the token budget.
pub(crate) async fn answer<R, T>(
    state: &AppState,
    request: R,
    f: impl FnOnce(R) -> Result<T, ServiceError> + Send + 'static,
) -> Answer<T>
where
    R: NamesToEmbed + Send + 'static,
    T: Send + 'static,
{
    // The request's time runs from here: once it has run out (the client got 408),
    // embedding new names stops within one pass.
    let deadline = std::time::Instant::now() + state.config.request_timeout;
    let placer = state.placer.clone();
    let max = state.config.max_new_tokens;
    Ok(Json(
        work(state, move || {
            within_embedding_budget(&placer, &request.names(), max)?;
            consor_embed::within_deadline(deadline, || f(request))
        })
        .await?,
    ))
}

/// Runs CPU work on the blocking pool, one permit per scene placed at once.
pub(crate) async fn work<T: Send + 'static>(
    state: &AppState,
    f: impl FnOnce() -> Result<T, ServiceError> + Send + 'static,
) -> Result<T, ApiError> {
    let permit = state
        .workers
        .clone()
        .acquire_owned()
        .await
        .map_err(ApiError::internal)?;
    tokio::task::spawn_blocking(move || {
        let _permit = permit;
        f()
    })
    .await
    .map_err(ApiError::internal)?
    .map_err(ApiError::from)
}

/// The errors of every JSON route besides its own 422: the OpenAPI document lists
/// them once.
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)] // only the OpenAPI document is made from it
pub(crate) enum RequestErrors {
    #[response(status = 400, description = "Malformed JSON (line and column given)")]
    Malformed(ApiError),
    #[response(status = 408, description = "The request took longer than the timeout")]
    Timeout(ApiError),
    #[response(status = 413, description = "The body is over the limit")]
    TooLarge(ApiError),
    #[response(status = 503, description = "Too many requests in flight")]
    Busy(ApiError),
}

/// Put away every object on the table of a scene.
#[utoipa::path(post, path = "/v1/arrange", tag = "consor",
    request_body(content = ArrangeRequest, description = "A scene: named receptacles or the published keys \"1\"..\"k\"; `ask_below` optional",
        example = json!({"scene": {"pantry": ["rice", "Folgers instant coffee"], "top drawer": ["fork"], "table": ["ground coffee", "teaspoon"]}, "ask_below": 0.5})),
    responses(
        (status = 200, description = "The arranged scene, its placements and questions", body = Arrangement),
        (status = 422, description = "Valid JSON that consor cannot take (not a scene, too many objects, …)", body = ApiError),
        RequestErrors,
    ))]
pub async fn arrange(
    State(state): State<AppState>,
    JsonBody(request): JsonBody<ArrangeRequest>,
) -> Answer<Arrangement> {
    let placer = state.placer.clone();
    answer(&state, request, move |r| {
        placer.arrange(&r.scene, r.ask_below)
    })
    .await
}

/// Refuses a request whose names new to the server would take more than `max` tokens
/// to embed, before embedding any (embedding 500 new names of 200 characters took both
/// cores for seconds): a lower bound first, then tokenizing only until `max` is passed.
fn within_embedding_budget(
    placer: &consor_service::Placer,
    names: &[&str],
    max: usize,
) -> Result<(), ServiceError> {
    if names.is_empty() {
        return Ok(());
    }
    let names: Vec<&str> = names.iter().map(|n| n.trim()).collect();
    if placer.vocabulary().uncached_tokens_exceed(&names, max)? {
        return Err(ServiceError::Limit(format!(
            "the names new to this server would take more than {max} tokens to embed, the \
             most taken in one request (send fewer new names at once)"
        )));
    }
    Ok(())
}

/// What consor knows or infers about names (the `consor knowledge --json` entries).
#[utoipa::path(post, path = "/v1/knowledge", tag = "consor",
    request_body(content = KnowledgeRequest, example = json!({"names": ["Folgers instant coffee", "dark purple socks"]})),
    responses(
        (status = 200, description = "One entry per name, in order", body = [Object]),
        (status = 422, description = "A name consor cannot take (empty, too long, control characters), or too many", body = ApiError),
        RequestErrors,
    ))]
pub async fn knowledge(
    State(state): State<AppState>,
    JsonBody(request): JsonBody<KnowledgeRequest>,
) -> Answer<Vec<Value>> {
    let placer = state.placer.clone();
    answer(&state, request, move |r| {
        let v = placer.vocabulary();
        let described = answers::describe(v, &r.names)?;
        Ok(described
            .iter()
            .map(|d| answers::description_json(v, d))
            .collect())
    })
    .await
}

/// The goal arrangement of a multiset of known ConSOR objects under each schema (the
/// `consor schemas --json` object).
#[utoipa::path(post, path = "/v1/schemas", tag = "consor",
    request_body(content = SchemasRequest, example = json!({"objects": ["Bowl", "Cup", "Apple", "Book"]})),
    responses(
        (status = 200, description = "`class`, `utility`, `affordance`, `ooe` (lists of groups, or null where a schema rejects the multiset) and `aliased`", body = Object),
        (status = 422, description = "An unknown object (with the closest known names)", body = ApiError),
        RequestErrors,
    ))]
pub async fn schemas(
    State(state): State<AppState>,
    JsonBody(request): JsonBody<SchemasRequest>,
) -> Answer<Value> {
    answer(&state, request, |r| {
        let knowledge = Knowledge::builtin();
        let objects = answers::resolve(knowledge, &r.objects)?;
        let goals = answers::schema_goals(knowledge, &objects)?;
        Ok(answers::schema_goals_json(knowledge, &goals))
    })
    .await
}

/// The scene as a picture (what `consor draw` draws).
#[utoipa::path(post, path = "/v1/draw", tag = "consor",
    request_body(content = DrawRequest),
    responses(
        (status = 200, description = "SVG", content_type = "image/svg+xml", body = String),
        (status = 422, description = "Not a scene consor can take", body = ApiError),
        RequestErrors,
    ))]
pub async fn draw(
    State(state): State<AppState>,
    JsonBody(request): JsonBody<DrawRequest>,
) -> Result<Response, ApiError> {
    state.placer.limits().check(&request.scene)?;
    let title = request.title.unwrap_or_else(|| "scene".to_string());
    let drawing = consor_report::SceneDrawing::of_named(&request.scene, &title);
    let svg = consor_report::svg_string(&drawing).map_err(ApiError::internal)?;
    let mut headers = HeaderMap::new();
    headers.insert(
        header::CONTENT_TYPE,
        "image/svg+xml".parse().expect("a header value"),
    );
    Ok((headers, svg).into_response())
}

/// Whether the server answers, with its model and limits.
#[utoipa::path(get, path = "/v1/health", tag = "consor",
    responses((status = 200, description = "Serving", body = Health)))]
pub async fn health(State(state): State<AppState>) -> Json<Health> {
    Json(Health {
        status: "ok".to_string(),
        model: state.placer.method().to_string(),
        embedding: state.placer.vocabulary().model().name().to_string(),
        embedding_fallback: consor_knowledge::open::selected_embedding()
            .ok()
            .and_then(|s| s.fallback.clone()),
        probabilities: state.placer.gives_probabilities(),
        limits: state.placer.limits(),
        max_body_bytes: state.config.max_body_bytes,
        max_new_tokens: state.config.max_new_tokens,
        request_timeout_ms: u64::try_from(state.config.request_timeout.as_millis())
            .unwrap_or(u64::MAX),
        version: env!("CARGO_PKG_VERSION").to_string(),
    })
}
