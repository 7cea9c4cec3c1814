//! The HTTP API under `/api/v1`: one router per resource, merged. The routes decide what
//! is public (`/health`, `/openapi.json`, the dashboard); every other API route passes the
//! authentication layer. Around everything: the header and URI bounds, and a last layer
//! that answers every error in the JSON error format.

mod dashboard;
mod jobs;
mod meta;
mod results;
mod scenes;
mod stream;
mod sweeps;

use crate::error::ApiError;
use crate::state::AppState;
use axum::Router;
use axum::extract::rejection::QueryRejection;
use axum::extract::{DefaultBodyLimit, Request, State};
use axum::http::header;
use axum::middleware::{Next, from_fn, from_fn_with_state};
use axum::response::{IntoResponse, Response};
use tower_http::trace::TraceLayer;

/// The whole service router with its state.
pub fn app(state: AppState) -> Router {
    let protected = Router::new()
        .merge(jobs::router())
        .merge(stream::router())
        .merge(results::router())
        .merge(scenes::router())
        .merge(sweeps::router())
        .merge(crate::admin::router())
        .merge(dashboard::api_router())
        .route_layer(from_fn_with_state(state.clone(), crate::auth::authenticate));
    let api = meta::router().merge(protected).fallback(meta::not_found);
    Router::new()
        .nest(grainflow_api::API_PREFIX, api)
        .merge(dashboard::router())
        .fallback(meta::not_found)
        .layer(DefaultBodyLimit::max(state.config.max_body_bytes))
        .layer(from_fn_with_state(state.clone(), bound_head))
        .layer(from_fn(json_errors))
        .layer(TraceLayer::new_for_http())
        .with_state(state)
}

/// The router of a `--role worker` process: `/api/v1/health` only (for health checks).
pub fn health_only(state: AppState) -> Router {
    Router::new()
        .nest(grainflow_api::API_PREFIX, meta::router())
        .fallback(meta::not_found)
        .layer(from_fn(json_errors))
        .with_state(state)
}

/// A malformed query string (`?limit=-1`) as a JSON 400.
pub fn query_error(rejection: QueryRejection) -> ApiError {
    ApiError::bad_request(format!("invalid query string: {}", rejection.body_text()))
}

/// Refuses oversized URIs and headers before any handler runs.
async fn bound_head(State(state): State<AppState>, request: Request, next: Next) -> Response {
    if let Err(e) = crate::bounds::check_head(request.uri(), request.headers(), state.config.max_header_bytes) {
        return e.into_response();
    }
    next.run(request).await
}

/// Largest error body rewritten into the JSON format (axum's rejections are one line).
const MAX_PLAIN_ERROR_BYTES: usize = 16 * 1024;

/// Every error in the JSON format: a 4xx or 5xx without a JSON body (an extractor's
/// rejection, 405, a panic's 500) becomes `{"error": {"code", "message"}}`.
async fn json_errors(request: Request, next: Next) -> Response {
    let response = next.run(request).await;
    let status = response.status();
    let is_json = response
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("application/json"));
    if !(status.is_client_error() || status.is_server_error()) || is_json {
        return response;
    }
    let (parts, body) = response.into_parts();
    let text = match axum::body::to_bytes(body, MAX_PLAIN_ERROR_BYTES).await {
        Ok(bytes) => String::from_utf8_lossy(&bytes).trim().to_string(),
        Err(_) => String::new(),
    };
    let message = if text.is_empty() { status.canonical_reason().unwrap_or("error").to_string() } else { text };
    let code = match status.as_u16() {
        400 => "bad_request",
        404 => "not_found",
        405 => "method_not_allowed",
        408 => "request_timeout",
        413 => "payload_too_large",
        415 => "unsupported_media_type",
        422 => "unprocessable",
        431 => "header_too_large",
        s if s >= 500 => "internal",
        _ => "error",
    };
    let mut rewritten = ApiError::new(status, code, message).into_response();
    for (name, value) in parts.headers.iter() {
        if name != header::CONTENT_TYPE && name != header::CONTENT_LENGTH {
            rewritten.headers_mut().insert(name.clone(), value.clone());
        }
    }
    rewritten
}
