//! Service routes: `GET /health`, `GET /openapi.json`, and the JSON 404 fallback.

use crate::error::ApiError;
use crate::state::AppState;
use axum::extract::State;
use axum::routing::get;
use axum::{Json, Router};
use serde_json::{Value, json};

pub fn router() -> Router<AppState> {
    Router::new().route("/health", get(health)).route("/openapi.json", get(openapi))
}

async fn health(State(state): State<AppState>) -> Result<Json<Value>, ApiError> {
    state.store.ping().await?;
    Ok(Json(json!({
        "status": "ok",
        "database": state.store.backend(),
        "version": env!("CARGO_PKG_VERSION"),
        "workers": state.config.workers,
    })))
}

async fn openapi() -> Json<Value> {
    Json(crate::openapi::document())
}

pub async fn not_found() -> ApiError {
    ApiError::not_found("route")
}
