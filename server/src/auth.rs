//! Bearer-token authentication, the caller identity handlers see, and the per-token
//! submission rate limit, as one axum middleware over the API.

use crate::error::ApiError;
use crate::state::AppState;
use crate::store::JobRow;
use axum::extract::{ConnectInfo, Request, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::Mutex;
use std::time::Instant;

/// Who is calling: a user with a valid token, or the open local caller (no users, loopback),
/// who sees everything like an admin.
#[derive(Debug, Clone)]
pub struct Caller {
    pub name: String,
    pub admin: bool,
    pub authenticated: bool,
    /// The submission rate-limit bucket: the token's hash (`open` on the open server).
    pub bucket: String,
}

impl Caller {
    pub fn open() -> Self {
        Caller { name: "anonymous".to_string(), admin: true, authenticated: false, bucket: "open".to_string() }
    }

    /// Whether this caller may see jobs of `owner`.
    pub fn can_see(&self, owner: &str) -> bool {
        self.admin || self.name == owner
    }

    /// A job another user owns reads as missing (404), never as forbidden.
    pub fn check(&self, row: &JobRow) -> Result<(), ApiError> {
        if self.can_see(&row.owner) { Ok(()) } else { Err(ApiError::not_found("job")) }
    }

    /// The owner filter for listings: `None` for admins (everyone).
    pub fn owner_filter(&self) -> Option<&str> {
        (!self.admin).then_some(self.name.as_str())
    }
}

/// A new random token (256 bits from the OS, hex, `gf_` prefix) and its SHA-256 hash.
pub fn new_token() -> (String, String) {
    let mut bytes = [0u8; 32];
    getrandom::fill(&mut bytes).expect("operating system random source");
    let token = format!("gf_{}", hex(&bytes));
    let hash = token_hash(&token);
    (token, hash)
}

/// The printed, non-secret prefix of a token that names it in listings and revocations.
pub fn token_prefix(token: &str) -> String {
    token.chars().take(11).collect()
}

pub fn token_hash(token: &str) -> String {
    hex(&Sha256::digest(token.as_bytes()))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The token of a request: `Authorization: Bearer …`, or `?token=` (browsers' websockets).
fn request_token(request: &Request) -> Option<String> {
    if let Some(value) = request.headers().get(header::AUTHORIZATION).and_then(|v| v.to_str().ok()) {
        let value = value.trim();
        if let Some(rest) = value.strip_prefix("Bearer ").or_else(|| value.strip_prefix("bearer ")) {
            return Some(rest.trim().to_string());
        }
    }
    request
        .uri()
        .query()?
        .split('&')
        .find_map(|pair| pair.strip_prefix("token="))
        .filter(|t| !t.is_empty())
        .map(str::to_string)
}

fn unauthorized(message: &str) -> Response {
    let mut response = ApiError::new(StatusCode::UNAUTHORIZED, "unauthorized", message).into_response();
    response.headers_mut().insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
    response
}

/// Whether this server demands tokens: a non-loopback listen address, any user, or
/// `--require-auth`.
pub async fn auth_required(state: &AppState) -> Result<bool, ApiError> {
    if state.config.require_auth || !state.config.listen.ip().is_loopback() {
        return Ok(true);
    }
    Ok(state.store.user_count().await? > 0)
}

/// The middleware over every API route but the public ones (the routes decide, see
/// `routes::app`): resolves the caller (401 without a valid token where one is required)
/// and stores it as a request extension. The open local caller (no users, loopback
/// listen address) must also connect from a loopback address.
pub async fn authenticate(State(state): State<AppState>, mut request: Request, next: Next) -> Response {
    let token = request_token(&request);
    if token.as_ref().is_some_and(|t| t.len() > 256) {
        return unauthorized("the token is invalid or has been revoked");
    }
    let caller = match token {
        Some(token) => {
            let hash = token_hash(&token);
            match state.store.user_by_token(&hash).await {
                Ok(Some(user)) => Caller { name: user.name, admin: user.is_admin, authenticated: true, bucket: hash },
                Ok(None) => return unauthorized("the token is invalid or has been revoked"),
                Err(e) => return ApiError::from(e).into_response(),
            }
        }
        None => match auth_required(&state).await {
            Ok(true) => {
                return unauthorized(
                    "this server requires `Authorization: Bearer TOKEN` (or `?token=` on a websocket); \
                     ask an admin for a token (`grainflow-server admin user add NAME`)",
                );
            }
            Ok(false) => {
                let peer = request.extensions().get::<ConnectInfo<SocketAddr>>().map(|c| c.0.ip());
                if peer.is_some_and(|ip| !ip.is_loopback()) {
                    return unauthorized("a server without users answers only loopback clients");
                }
                Caller::open()
            }
            Err(e) => return e.into_response(),
        },
    };
    request.extensions_mut().insert(caller);
    next.run(request).await
}

/// The admin routes' layer: only an authenticated admin passes (403). The open local
/// caller is not one: the first admin is made with `grainflow-server admin user add NAME
/// --admin`.
pub async fn require_admin(request: Request, next: Next) -> Response {
    match request.extensions().get::<Caller>() {
        Some(caller) if caller.admin && caller.authenticated => next.run(request).await,
        Some(caller) if !caller.authenticated => ApiError::new(
            StatusCode::FORBIDDEN,
            "forbidden",
            "user administration needs an admin token; make the first admin with \
             `grainflow-server admin user add NAME --admin`",
        )
        .into_response(),
        _ => ApiError::new(StatusCode::FORBIDDEN, "forbidden", "this endpoint is for admins").into_response(),
    }
}

/// Takes one submission from the caller's bucket (one per token; the open local server
/// shares one), or the 429 with `Retry-After`.
pub fn rate_limit(state: &AppState, caller: &Caller) -> Result<(), ApiError> {
    let limiter = &state.limiter;
    limiter.check(&caller.bucket).map_err(|retry_after_s| {
        let mut error = ApiError::new(
            StatusCode::TOO_MANY_REQUESTS,
            "rate_limited",
            format!(
                "too many submissions: at most {} in a burst and {}/s sustained per token; retry in {:.1} s",
                limiter.burst, limiter.rate_per_s, retry_after_s
            ),
        )
        .with_details(serde_json::json!({"burst": limiter.burst, "rate_per_s": limiter.rate_per_s,
            "retry_after_s": retry_after_s}));
        error.retry_after_s = Some(retry_after_s.ceil().clamp(1.0, 86_400.0) as u64);
        error
    })
}

/// A token bucket per API token: `burst` submissions at once, refilled at `rate_per_s`.
#[derive(Debug)]
pub struct RateLimiter {
    pub rate_per_s: f64,
    pub burst: u32,
    buckets: Mutex<HashMap<String, (f64, Instant)>>,
}

impl RateLimiter {
    pub fn new(rate_per_s: f64, burst: u32) -> Self {
        RateLimiter { rate_per_s: rate_per_s.max(0.0), burst: burst.max(1), buckets: Mutex::new(HashMap::new()) }
    }

    /// Takes one submission from `key`'s bucket, or says how many seconds until one is free.
    pub fn check(&self, key: &str) -> Result<(), f64> {
        let now = Instant::now();
        let mut buckets = self.buckets.lock().expect("rate limiter lock");
        let burst = f64::from(self.burst);
        let (tokens, last) = buckets.entry(key.to_string()).or_insert((burst, now));
        *tokens = (*tokens + now.duration_since(*last).as_secs_f64() * self.rate_per_s).min(burst);
        *last = now;
        if *tokens >= 1.0 {
            *tokens -= 1.0;
            Ok(())
        } else if self.rate_per_s > 0.0 {
            Err((1.0 - *tokens) / self.rate_per_s)
        } else {
            Err(f64::INFINITY)
        }
    }
}
