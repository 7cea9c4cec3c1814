//! The HTTP API under `/api/v1`: one router per resource, merged.

mod dashboard;
mod jobs;
mod meta;
mod results;
mod scenes;
mod stream;
mod sweeps;

use crate::state::AppState;
use axum::Router;
use axum::extract::DefaultBodyLimit;
use tower_http::trace::TraceLayer;

/// The whole service router with its state.
pub fn app(state: AppState) -> Router {
    let api = Router::new()
        .merge(jobs::router())
        .merge(stream::router())
        .merge(results::router())
        .merge(scenes::router())
        .merge(sweeps::router())
        .merge(crate::admin::router())
        .merge(meta::router())
        .merge(dashboard::api_router());
    Router::new()
        .nest(
            grainflow_api::API_PREFIX,
            api.layer(axum::middleware::from_fn_with_state(state.clone(), crate::auth::authenticate)),
        )
        .merge(dashboard::router())
        .fallback(meta::not_found)
        .layer(DefaultBodyLimit::max(state.config.max_body_bytes))
        .layer(TraceLayer::new_for_http())
        .with_state(state)
}

/// The router of a `--role worker` process: `/api/v1/health` only (for health checks).
pub fn health_only(state: AppState) -> Router {
    Router::new().nest(grainflow_api::API_PREFIX, meta::router()).fallback(meta::not_found).with_state(state)
}
