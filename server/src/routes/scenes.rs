//! Scene parsing from request bodies, and `POST /scenes/validate`.

use crate::auth::Caller;
use crate::error::ApiError;
use crate::state::AppState;
use crate::validation::{SceneInput, Submission, load_all};
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Extension, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::routing::post;
use axum::{Json, Router};
use grainflow_api::ValidateResponse;
use grainflow_solver::scene::{Scene, SceneFormat};

pub fn router() -> Router<AppState> {
    Router::new().route("/scenes/validate", post(validate))
}

/// Header carrying `key=value` scene overrides, one per header line.
pub const OVERRIDE_HEADER: &str = "x-grainflow-override";

/// Header carrying overrides as one JSON array of `key=value` strings.
pub const OVERRIDES_JSON_HEADER: &str = "x-grainflow-overrides";

/// A scene as a request carries it: text, format and overrides, bounded but not parsed.
#[derive(Debug, Clone)]
pub struct SceneText {
    pub text: String,
    pub format: SceneFormat,
    pub overrides: Vec<String>,
}

/// Reads a scene from a body: TOML by default or for `*/toml` (and curl's default form
/// type), JSON for `*/json`; overrides from the headers. Checks the bounds of
/// [`crate::bounds`] on the text and the overrides; oversized bodies are 413.
pub fn read_scene(headers: &HeaderMap, body: Result<Bytes, BytesRejection>) -> Result<SceneText, ApiError> {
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
    let mut overrides: Vec<String> = Vec::new();
    for value in headers.get_all(OVERRIDE_HEADER).iter() {
        let value =
            value.to_str().map_err(|_| ApiError::bad_request(format!("{OVERRIDE_HEADER} is not ASCII text")))?;
        overrides.push(value.to_string());
        crate::bounds::check_overrides(&overrides)?;
    }
    // Browsers join repeated headers with ", ", so the dashboard sends a JSON array instead.
    for value in headers.get_all(OVERRIDES_JSON_HEADER).iter() {
        let text = value.to_str().unwrap_or("");
        if crate::bounds::nesting(text, SceneFormat::Json) > 1 {
            return Err(ApiError::bad_request(format!("{OVERRIDES_JSON_HEADER} must be a JSON array of strings")));
        }
        let list: Vec<String> = serde_json::from_slice(value.as_bytes()).map_err(|e| {
            ApiError::bad_request(format!("{OVERRIDES_JSON_HEADER} must be a JSON array of strings: {e}"))
        })?;
        overrides.extend(list);
    }
    crate::bounds::check_overrides(&overrides)?;
    crate::bounds::check_scene_text(text, format)?;
    Ok(SceneText { text: text.to_string(), format, overrides })
}

/// Loads, validates and estimates one scene of a request off the async runtime (see
/// [`crate::validation`]), within the caller's limits.
pub async fn load_scene(
    state: &AppState,
    caller: &Caller,
    scene: SceneText,
) -> Result<(Scene, grainflow_solver::estimate::Estimate), ApiError> {
    let limits = crate::admission::scene_limits(state, caller).await?;
    let submission = Submission {
        text: scene.text.into(),
        format: scene.format,
        inputs: vec![SceneInput { overrides: scene.overrides, point: None }],
        limits,
    };
    let mut loaded = load_all(state, submission).await?;
    loaded.pop().ok_or_else(|| ApiError::internal("no scene loaded"))
}

async fn validate(
    State(state): State<AppState>,
    Extension(caller): Extension<Caller>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Json<ValidateResponse>, ApiError> {
    let (scene, estimate) = load_scene(&state, &caller, read_scene(&headers, body)?).await?;
    // Without a calibrated throughput the estimate carries counts and steps, no wall time.
    Ok(Json(ValidateResponse {
        valid: true,
        scene_name: scene.name.clone(),
        scene_sha256: scene.sha256(),
        canonical_scene: serde_json::to_value(&scene).map_err(ApiError::internal)?,
        estimate: Some(serde_json::to_value(&estimate).map_err(ApiError::internal)?),
    }))
}
