//! The HTTP API under `/api/v1`: one router per resource, merged.

mod dashboard;
mod jobs;
mod meta;
mod results;
mod scenes;
mod stream;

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
        .merge(meta::router())
        .merge(dashboard::api_router());
    Router::new()
        .nest(grainflow_api::API_PREFIX, api)
        .merge(dashboard::router())
        .fallback(meta::not_found)
        .layer(DefaultBodyLimit::max(state.config.max_body_bytes))
        .layer(TraceLayer::new_for_http())
        .with_state(state)
}
