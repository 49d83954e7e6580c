//! The `/v1/homes/{home}` routes: a scene arranged with what its home remembers, a
//! person's corrections, what a home remembers, and forgetting it; and who may see a
//! home.
//!
//! The answers are `consor_service::homes`'s (the CLI's `consor arrange --home` and
//! `consor home` give the same); the memory is a [`HomeStore`], opened on the first
//! home request. Every store read and write runs on the blocking pool.
//!
//! Who may see a home, checked before anything else of a request:
//! - with a token file ([`Tokens`]): `Authorization: Bearer <token>`; none or malformed
//!   is 401, a token the file does not hold 401, a token of other homes 403;
//! - without one: anyone, but only while the server listens on a loopback address;
//!   bound elsewhere the home routes answer 403.

use crate::api::{self, Answer, ApiError, ArrangeRequest, JsonBody, NamesToEmbed, RequestErrors};
use crate::{AppState, ServerError};
use axum::extract::{FromRequestParts, RawPathParams, State};
use axum::http::request::Parts;
use axum::http::{header, HeaderMap, StatusCode};
use axum::Json;
use consor_home::{HomeName, HomeStore, StoreLocation};
use consor_knowledge::user_text;
use consor_service::homes::{self, Corrections, Forget, Forgotten, HomeView, Updated};
use consor_service::{Arrangement, ServiceError};
use sha2::{Digest, Sha256};
use std::net::IpAddr;
use std::path::Path;
use std::sync::{Arc, Mutex, PoisonError};
use subtle::{Choice, ConstantTimeEq};

/// Shortest token a token file may hold, in characters.
pub const MIN_TOKEN_CHARS: usize = 16;

/// Where homes are remembered, how much each may remember, and who may see one.
#[derive(Debug, Clone, Default)]
pub struct HomesConfig {
    /// The store: a SQLite file or a PostgreSQL URL; `None`:
    /// [`HomeStore::open_default`].
    pub store: Option<StoreLocation>,
    /// How much one home may remember (the oldest memories go past them).
    pub limits: consor_home::MemoryLimits,
    /// The tokens that may see homes; `None`: anyone, on a loopback address only.
    pub tokens: Option<Tokens>,
}

/// Whether `ip` is a loopback address (127.0.0.0/8, `::1`, or `::ffff:127.x.y.z`).
pub fn is_loopback(ip: IpAddr) -> bool {
    ip.to_canonical().is_loopback()
}

/// The tokens of a token file: which homes each may see. Only their SHA-256 digests
/// are kept, and a presented token is compared with every one in constant time.
#[derive(Clone)]
pub struct Tokens {
    entries: Vec<TokenEntry>,
}

#[derive(Clone)]
struct TokenEntry {
    /// The home it may see; `None` for `*`, every home.
    home: Option<HomeName>,
    digest: [u8; 32],
}

impl std::fmt::Debug for Tokens {
    // Never the digests: a log of the configuration says how many, nothing more.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Tokens")
            .field("entries", &self.entries.len())
            .finish()
    }
}

/// What a presented token may do for one home.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Grant {
    /// The file holds no such token.
    Unknown,
    /// A token of other homes.
    OtherHomes,
    /// It may see the home (its own token, or `*`).
    Granted,
}

/// A token's characters: RFC 6750's `b64token` (letters, digits, `-._~+/`, then `=`s).
fn token68(token: &[u8]) -> bool {
    let body = token.iter().rposition(|&b| b != b'=').map_or(0, |i| i + 1);
    body > 0
        && token[..body]
            .iter()
            .all(|&b| b.is_ascii_alphanumeric() || b"-._~+/".contains(&b))
}

impl Tokens {
    /// Reads a token file: UTF-8 text, one `HOME TOKEN` pair per line (`*` as HOME:
    /// every home), blank lines and `#` comments ignored. A line it cannot take is
    /// refused with its number (the token itself is never shown).
    pub fn read(path: &Path) -> Result<Tokens, ServerError> {
        let fail = |message: String| ServerError::TokenFile {
            path: path.to_path_buf(),
            message,
        };
        let bytes = std::fs::read(path).map_err(|e| fail(e.to_string()))?;
        let text = consor_scene::utf8_text(&bytes).map_err(|fault| {
            let (line, _) = fault.position();
            fail(format!(
                "line {line}: {}",
                fault.message("the token file", "save it as UTF-8")
            ))
        })?;
        Tokens::parse(text).map_err(fail)
    }

    /// The tokens of a token file's text ([`Tokens::read`]); why not, with the line.
    pub fn parse(text: &str) -> Result<Tokens, String> {
        let mut entries = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let n = i + 1;
            let fields: Vec<&str> = line.split_whitespace().collect();
            let (home, token) = match fields.as_slice() {
                [] => continue,
                [first, ..] if first.starts_with('#') => continue,
                [home, token, rest @ ..] if rest.first().is_none_or(|r| r.starts_with('#')) => {
                    (*home, *token)
                }
                _ => {
                    return Err(format!(
                        "line {n}: expected `HOME TOKEN` (two fields, then an optional `# \
                         comment`), found {} field{}",
                        fields.len(),
                        if fields.len() == 1 { "" } else { "s" }
                    ))
                }
            };
            let home = if home == "*" {
                None
            } else {
                Some(HomeName::new(home).map_err(|e| format!("line {n}: {e}"))?)
            };
            let chars = token.chars().count();
            if chars < MIN_TOKEN_CHARS {
                return Err(format!(
                    "line {n}: the token is {chars} character{} long; at least \
                     {MIN_TOKEN_CHARS} are needed",
                    if chars == 1 { "" } else { "s" }
                ));
            }
            if !token68(token.as_bytes()) {
                return Err(format!(
                    "line {n}: a token may hold only ASCII letters, digits and `-._~+/`, \
                     then `=`s (as `openssl rand -hex 32` or `-base64 32` makes)"
                ));
            }
            entries.push(TokenEntry {
                home,
                digest: Sha256::digest(token.as_bytes()).into(),
            });
        }
        if entries.is_empty() {
            return Err("it holds no `HOME TOKEN` line".into());
        }
        Ok(Tokens { entries })
    }

    /// How many `HOME TOKEN` lines it holds.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether it holds none (never, once read).
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// What `token` may do for `home` (`None`: a home no token names, as a path that
    /// is not UTF-8). Every entry is compared, each in constant time.
    pub fn grant(&self, token: &[u8], home: Option<&str>) -> Grant {
        let digest: [u8; 32] = Sha256::digest(token).into();
        let mut known = Choice::from(0);
        let mut granted = Choice::from(0);
        for entry in &self.entries {
            let same = entry.digest.ct_eq(&digest);
            let covers = match &entry.home {
                None => true,
                Some(h) => home == Some(h.as_str()),
            };
            known |= same;
            granted |= same & Choice::from(u8::from(covers));
        }
        if bool::from(granted) {
            Grant::Granted
        } else if bool::from(known) {
            Grant::OtherHomes
        } else {
            Grant::Unknown
        }
    }
}

/// The store, opened on the first home request (on the blocking pool); an open that
/// failed is tried again on the next.
pub struct HomeSlot {
    location: Option<StoreLocation>,
    limits: consor_home::MemoryLimits,
    store: Mutex<Option<Arc<HomeStore>>>,
}

impl HomeSlot {
    /// A slot for the store `config` names.
    pub fn new(config: &HomesConfig) -> HomeSlot {
        HomeSlot {
            location: config.store.clone(),
            limits: config.limits,
            store: Mutex::new(None),
        }
    }

    /// The store's round trips to its database server so far; `None` while it is not
    /// open, or when it is SQLite. Does not block.
    pub fn round_trips(&self) -> Option<u64> {
        let slot = self.store.try_lock().ok()?;
        slot.as_ref()?.round_trips()
    }

    /// The store, opened if it is not yet. Blocks: call it on the blocking pool.
    pub fn store(&self) -> Result<Arc<HomeStore>, ServiceError> {
        let mut slot = self.store.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(store) = &*slot {
            return Ok(store.clone());
        }
        let opened = HomeStore::open_or_default(self.location.as_ref())?;
        let store = Arc::new(opened.with_limits(self.limits));
        *slot = Some(store.clone());
        Ok(store)
    }
}

/// The challenge of a 401 (RFC 6750).
fn unauthorized(message: &str, error: Option<&str>) -> ApiError {
    let challenge = match error {
        Some(e) => format!("Bearer realm=\"consor homes\", error=\"{e}\""),
        None => "Bearer realm=\"consor homes\"".to_string(),
    };
    ApiError::new(StatusCode::UNAUTHORIZED, message).with_challenge(challenge)
}

/// The token of an `Authorization: Bearer <token>` header; 401 when there is none or
/// it is malformed.
fn bearer(headers: &HeaderMap) -> Result<&[u8], ApiError> {
    let mut values = headers.get_all(header::AUTHORIZATION).iter();
    let (Some(value), None) = (values.next(), values.next()) else {
        return Err(unauthorized(
            "the home routes need `Authorization: Bearer <token>`, one header",
            None,
        ));
    };
    let malformed = || {
        unauthorized(
            "malformed Authorization header: send `Authorization: Bearer <token>`",
            Some("invalid_request"),
        )
    };
    let value = value.as_bytes();
    let space = value
        .iter()
        .position(|&b| b == b' ')
        .ok_or_else(malformed)?;
    let (scheme, rest) = value.split_at(space);
    if !scheme.eq_ignore_ascii_case(b"bearer") {
        return Err(malformed());
    }
    let token = rest.trim_ascii();
    if !token68(token) {
        return Err(malformed());
    }
    Ok(token)
}

/// Whether the request may see `home` (its path segment as given; `None` when it is
/// not UTF-8).
fn authorize(state: &AppState, headers: &HeaderMap, home: Option<&str>) -> Result<(), ApiError> {
    match &state.config.homes.tokens {
        Some(tokens) => match tokens.grant(bearer(headers)?, home) {
            Grant::Granted => Ok(()),
            Grant::OtherHomes => Err(ApiError::new(
                StatusCode::FORBIDDEN,
                format!(
                    "this token may not see home {}",
                    user_text(home.unwrap_or(""), '"')
                ),
            )),
            Grant::Unknown => Err(unauthorized(
                "the bearer token is not one of this server's (its --token-file)",
                Some("invalid_token"),
            )),
        },
        None if state.loopback => Ok(()),
        None => Err(ApiError::new(
            StatusCode::FORBIDDEN,
            "the home routes are off: this server listens beyond loopback without \
             --token-file; start it with `--token-file FILE` (lines of `HOME TOKEN`), or \
             on 127.0.0.1",
        )),
    }
}

/// A home route's path, once the request may see the home: the home and, for a
/// receptacle or object, its name (percent-decoded).
pub struct HomePath {
    /// The home.
    pub home: HomeName,
    /// The receptacle or object of the path, if it names one.
    pub item: Option<String>,
}

impl FromRequestParts<AppState> for HomePath {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> Result<Self, ApiError> {
        let params = RawPathParams::from_request_parts(parts, state).await;
        let param = |name: &str| {
            params.as_ref().ok().and_then(|p| {
                p.iter()
                    .find(|(key, _)| *key == name)
                    .map(|(_, v)| v.to_string())
            })
        };
        let home = param("home");
        // Who asks first: nothing of the request is read for a caller who may not.
        authorize(state, &parts.headers, home.as_deref())?;
        let Some(home) = home else {
            return Err(ApiError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                "a segment of the path is not UTF-8 once percent-decoded",
            ));
        };
        let home = HomeName::new(&home).map_err(ServiceError::from)?;
        let item = param("receptacle").or_else(|| param("object"));
        Ok(HomePath { home, item })
    }
}

/// The path parameter of a home (for the OpenAPI document).
#[derive(utoipa::IntoParams)]
#[into_params(parameter_in = Path)]
#[allow(dead_code)] // only the OpenAPI document is made from it
struct HomeParam {
    /// The home: 1 to 64 ASCII letters, digits, `-`, `_` and `.`, starting with a
    /// letter or digit.
    home: String,
}

/// The errors of every home route: who may see it, its name, its store.
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)] // only the OpenAPI document is made from it
enum HomeErrors {
    #[response(
        status = 401,
        description = "With a token file: no `Authorization: Bearer` header, a malformed one, or a token the file does not hold (`WWW-Authenticate: Bearer`)"
    )]
    Unauthorized(ApiError),
    #[response(
        status = 403,
        description = "A token of other homes; or, without a token file, a server bound beyond loopback"
    )]
    Forbidden(ApiError),
    #[response(
        status = 500,
        description = "The home store failed (the server keeps serving)"
    )]
    Store(ApiError),
}

/// The errors of a home route without a body.
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)] // only the OpenAPI document is made from it
enum BodylessErrors {
    #[response(status = 408, description = "The request took longer than the timeout")]
    Timeout(ApiError),
    #[response(status = 503, description = "Too many requests in flight")]
    Busy(ApiError),
}

impl NamesToEmbed for Corrections {
    fn names(&self) -> Vec<&str> {
        self.corrections
            .iter()
            .flat_map(|(o, r)| [o.trim(), r.trim()])
            .collect()
    }
}

/// Runs store work (and any embedding it needs) on the blocking pool within the
/// request's time.
async fn home_work<T: Send + 'static>(
    state: &AppState,
    f: impl FnOnce(&HomeStore) -> Result<T, ServiceError> + Send + 'static,
) -> Result<T, ApiError> {
    let deadline = std::time::Instant::now() + state.config.request_timeout;
    let slot = state.homes.clone();
    api::work(state, move || {
        consor_embed::within_deadline(deadline, || f(&*slot.store()?))
    })
    .await
}

fn no_home(home: &HomeName) -> ApiError {
    ApiError::new(
        StatusCode::NOT_FOUND,
        format!("no home is called {home} (nothing was ever remembered of it)"),
    )
}

/// Put away every object on the table of a scene with what its home remembers, and
/// remember today's view and the placements.
#[utoipa::path(post, path = "/v1/homes/{home}/arrange", tag = "homes",
    params(HomeParam),
    security(("bearer" = [])),
    request_body(content = ArrangeRequest, description = "As for `/v1/arrange`: a scene with named receptacles, `ask_below` optional",
        example = json!({"scene": {"fridge door": ["oat milk"], "pantry": ["rice"], "table": ["almond milk", "pasta"]}})),
    responses(
        (status = 200, description = "The arranged scene; `home` says what its memory added, each placement that rests on a memory says which in `remembered`", body = Arrangement),
        (status = 422, description = "A home name, scene or model consor cannot take (only consor-evidence reads a home's memory)", body = ApiError),
        HomeErrors,
        RequestErrors,
    ))]
pub async fn arrange(
    State(state): State<AppState>,
    path: HomePath,
    JsonBody(request): JsonBody<ArrangeRequest>,
) -> Answer<Arrangement> {
    let placer = state.placer.clone();
    let slot = state.homes.clone();
    let home = path.home;
    api::answer(&state, request, move |r| {
        let store = slot.store()?;
        placer.arrange_for_home(&r.scene, r.ask_below, &store, &home, homes::now())
    })
    .await
}

/// A person's corrections: each object goes in the receptacle given. They weigh most in
/// the home's next arrangements.
#[utoipa::path(post, path = "/v1/homes/{home}/corrections", tag = "homes",
    params(HomeParam),
    security(("bearer" = [])),
    request_body(content = Corrections, example = json!({"corrections": {"oat milk": "fridge door"}})),
    responses(
        (status = 200, description = "What the update did", body = Updated),
        (status = 422, description = "A home, object or receptacle name the store does not accept, no corrections, unknown keys", body = ApiError),
        HomeErrors,
        RequestErrors,
    ))]
pub async fn correct(
    State(state): State<AppState>,
    path: HomePath,
    JsonBody(request): JsonBody<Corrections>,
) -> Answer<Updated> {
    let placer = state.placer.clone();
    let slot = state.homes.clone();
    let home = path.home;
    api::answer(&state, request, move |c| {
        let updated = homes::correct(&*slot.store()?, &home, &c, homes::now())?;
        // The names are embedded now, within this request's budget, so that the home's
        // next arrangement or GET does not pay for names this request brought.
        placer.vocabulary().embed_by_name(&c.names())?;
        Ok(updated)
    })
    .await
}

/// What a home remembers, receptacle by receptacle, with each one's rule.
#[utoipa::path(get, path = "/v1/homes/{home}", tag = "homes",
    params(HomeParam),
    security(("bearer" = [])),
    responses(
        (status = 200, description = "The home's receptacles and what each is remembered to hold", body = HomeView),
        (status = 404, description = "No home of that name was ever written", body = ApiError),
        (status = 422, description = "Not a home name", body = ApiError),
        HomeErrors,
        BodylessErrors,
    ))]
pub async fn show(State(state): State<AppState>, path: HomePath) -> Answer<HomeView> {
    let placer = state.placer.clone();
    let home = path.home.clone();
    home_work(&state, move |store| placer.home_view(store, &home))
        .await?
        .map(Json)
        .ok_or_else(|| no_home(&path.home))
}

async fn forget(state: &AppState, home: HomeName, what: Forget) -> Answer<Forgotten> {
    let (h, w) = (home.clone(), what.clone());
    match home_work(state, move |store| homes::forget_remembered(store, &h, &w)).await? {
        Some(forgotten) => Ok(Json(forgotten)),
        None => Err(match what {
            Forget::Home => no_home(&home),
            Forget::Receptacle(r) => ApiError::new(
                StatusCode::NOT_FOUND,
                format!(
                    "home {home} remembers no receptacle {}",
                    user_text(r.as_str(), '"')
                ),
            ),
            Forget::Object(o) => ApiError::new(
                StatusCode::NOT_FOUND,
                format!(
                    "home {home} remembers no object {}",
                    user_text(o.as_str(), '"')
                ),
            ),
        }),
    }
}

/// Forget a home and everything it remembers.
#[utoipa::path(delete, path = "/v1/homes/{home}", tag = "homes",
    params(HomeParam),
    security(("bearer" = [])),
    responses(
        (status = 200, description = "What was forgotten", body = Forgotten),
        (status = 404, description = "No home of that name", body = ApiError),
        (status = 422, description = "Not a home name", body = ApiError),
        HomeErrors,
        BodylessErrors,
    ))]
pub async fn forget_home(State(state): State<AppState>, path: HomePath) -> Answer<Forgotten> {
    forget(&state, path.home, Forget::Home).await
}

/// Forget one receptacle of a home and what it is remembered to hold.
#[utoipa::path(delete, path = "/v1/homes/{home}/receptacles/{receptacle}", tag = "homes",
    params(HomeParam, ("receptacle" = String, Path, description = "The receptacle (percent-encoded; matched whatever its case and spacing)")),
    security(("bearer" = [])),
    responses(
        (status = 200, description = "What was forgotten", body = Forgotten),
        (status = 404, description = "No such home, or it remembers no such receptacle", body = ApiError),
        (status = 422, description = "Not a home or receptacle name", body = ApiError),
        HomeErrors,
        BodylessErrors,
    ))]
pub async fn forget_receptacle(State(state): State<AppState>, path: HomePath) -> Answer<Forgotten> {
    let what = Forget::receptacle(&path.item.unwrap_or_default())?;
    forget(&state, path.home, what).await
}

/// Forget one object of a home, wherever it is remembered (its receptacles stay).
#[utoipa::path(delete, path = "/v1/homes/{home}/objects/{object}", tag = "homes",
    params(HomeParam, ("object" = String, Path, description = "The object (percent-encoded; matched whatever its case and spacing)")),
    security(("bearer" = [])),
    responses(
        (status = 200, description = "What was forgotten", body = Forgotten),
        (status = 404, description = "No such home, or it remembers no such object", body = ApiError),
        (status = 422, description = "Not a home or object name", body = ApiError),
        HomeErrors,
        BodylessErrors,
    ))]
pub async fn forget_object(State(state): State<AppState>, path: HomePath) -> Answer<Forgotten> {
    let what = Forget::object(&path.item.unwrap_or_default())?;
    forget(&state, path.home, what).await
}
