//! Scene parsing from request bodies, and `POST /scenes/validate`.

use crate::error::ApiError;
use crate::state::AppState;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::http::{HeaderMap, StatusCode, header};
use axum::routing::post;
use axum::{Json, Router};
use grainflow_api::ValidateResponse;
use grainflow_solver::scene::{LoadedScene, SceneFormat, load_scene_str};

pub fn router() -> Router<AppState> {
    Router::new().route("/scenes/validate", post(validate))
}

/// Header carrying `key=value` scene overrides, one per header line.
pub const OVERRIDE_HEADER: &str = "x-grainflow-override";

/// Header carrying overrides as one JSON array of `key=value` strings.
pub const OVERRIDES_JSON_HEADER: &str = "x-grainflow-overrides";

/// Reads a scene from a body: TOML by default or for `*/toml` (and curl's default form
/// type), JSON for `*/json`.
/// Invalid scenes give 422 with every error in `details`; oversized bodies 413.
pub fn parse_scene(headers: &HeaderMap, body: Result<Bytes, BytesRejection>) -> Result<LoadedScene, ApiError> {
    let body = body.map_err(|rejection| {
        let status = rejection.status();
        if status == StatusCode::PAYLOAD_TOO_LARGE {
            ApiError::new(status, "payload_too_large", "request body exceeds the size limit")
        } else {
            ApiError::new(status, "bad_request", rejection.body_text())
        }
    })?;
    let content_type = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("application/toml")
        .to_ascii_lowercase();
    let format = if content_type.contains("json") {
        SceneFormat::Json
    } else if content_type.contains("toml")
        || content_type.starts_with("text/plain")
        // What `curl --data-binary` sends when no type is given.
        || content_type.starts_with("application/x-www-form-urlencoded")
    {
        SceneFormat::Toml
    } else {
        return Err(ApiError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
            format!("scene must be application/toml or application/json, not `{content_type}`"),
        ));
    };
    let text = std::str::from_utf8(&body).map_err(|_| ApiError::bad_request("scene body is not UTF-8"))?;
    let mut overrides: Vec<String> =
        headers.get_all(OVERRIDE_HEADER).iter().filter_map(|v| v.to_str().ok()).map(str::to_string).collect();
    // Browsers join repeated headers with ", ", so the dashboard sends a JSON array instead.
    for value in headers.get_all(OVERRIDES_JSON_HEADER).iter() {
        let list: Vec<String> = serde_json::from_slice(value.as_bytes()).map_err(|e| {
            ApiError::bad_request(format!("{OVERRIDES_JSON_HEADER} must be a JSON array of strings: {e}"))
        })?;
        overrides.extend(list);
    }
    load_scene_str(text, format, "request body", &overrides).map_err(|errors| {
        let count = errors.0.len();
        ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_scene", format!("the scene has {count} error(s)"))
            .with_details(serde_json::to_value(&errors.0).unwrap_or_default())
    })
}

async fn validate(headers: HeaderMap, body: Result<Bytes, BytesRejection>) -> Result<Json<ValidateResponse>, ApiError> {
    let loaded = parse_scene(&headers, body)?;
    let scene = loaded.scene;
    // Without a calibrated throughput the estimate carries counts and steps, no wall time.
    let for_estimate = scene.clone();
    let estimate = tokio::task::spawn_blocking(move || grainflow_solver::estimate::estimate(&for_estimate, None))
        .await
        .map_err(ApiError::internal)?;
    Ok(Json(ValidateResponse {
        valid: true,
        scene_name: scene.name.clone(),
        scene_sha256: scene.sha256(),
        canonical_scene: serde_json::to_value(&scene).map_err(ApiError::internal)?,
        estimate: Some(serde_json::to_value(&estimate).map_err(ApiError::internal)?),
    }))
}
