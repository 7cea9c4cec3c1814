//! Job resources: submit, list, show, cancel, delete.

use super::scenes::parse_scene;
use crate::auth::Caller;
use crate::error::ApiError;
use crate::state::{AppState, job_view};
use crate::time::now_ms;
use crate::worker::job_dir;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Extension, Path, Query, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::IntoResponse;
use axum::routing::{get, post};
use axum::{Json, Router};
use grainflow_api::{JobList, JobState, JobView};
use serde::Deserialize;

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/jobs", post(submit).get(list))
        .route("/jobs/{id}", get(show).delete(delete))
        .route("/jobs/{id}/cancel", post(cancel))
}

/// Header naming who submitted a job (also accepted as `?owner=`).
pub const OWNER_HEADER: &str = "x-grainflow-owner";

#[derive(Debug, Deserialize)]
struct SubmitQuery {
    owner: Option<String>,
    /// Reuse an identical earlier result (also header `x-grainflow-reuse: true`).
    reuse: Option<bool>,
    /// Priority within the owner's queue, higher first (also header `x-grainflow-priority`).
    priority: Option<i64>,
}

async fn submit(
    State(state): State<AppState>,
    Extension(caller): Extension<Caller>,
    Query(query): Query<SubmitQuery>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<impl IntoResponse, ApiError> {
    let loaded = parse_scene(&headers, body)?;
    let scene = loaded.scene;
    // An authenticated job belongs to its user; the open local server keeps the owner header.
    let owner = if caller.authenticated {
        caller.name.clone()
    } else {
        headers
            .get(OWNER_HEADER)
            .and_then(|v| v.to_str().ok())
            .map(str::to_string)
            .or(query.owner)
            .unwrap_or_else(|| "anonymous".to_string())
    };
    let header_value = |name: &str| headers.get(name).and_then(|v| v.to_str().ok()).map(str::trim);
    let reuse = query.reuse.unwrap_or(false) || matches!(header_value("x-grainflow-reuse"), Some("true" | "1"));
    let priority = match (query.priority, header_value("x-grainflow-priority")) {
        (Some(p), _) => p,
        (None, Some(text)) => {
            text.parse().map_err(|_| ApiError::bad_request("x-grainflow-priority must be an integer"))?
        }
        (None, None) => 0,
    };
    let estimate = crate::admission::estimate(&scene).await?;
    crate::admission::check_job(&state, &caller, &estimate).await?;
    crate::admission::check_usage(&state, &caller, 1).await?;
    let options = crate::admission::JobOptions { owner, priority, reuse, ..Default::default() };
    let row = crate::admission::create_job(&state, &scene, &estimate, options).await?;
    let view = job_view(&row);
    let location = view.links.self_.clone();
    Ok((StatusCode::CREATED, [(header::LOCATION, location)], Json(view)))
}

#[derive(Debug, Deserialize)]
struct ListQuery {
    state: Option<String>,
    limit: Option<u32>,
    offset: Option<u64>,
}

async fn list(
    State(state): State<AppState>,
    Extension(caller): Extension<Caller>,
    Query(query): Query<ListQuery>,
) -> Result<Json<JobList>, ApiError> {
    let filter = match query.state.as_deref() {
        None | Some("") => None,
        Some(s) => Some(s.parse::<JobState>().map_err(ApiError::bad_request)?),
    };
    let limit = query.limit.unwrap_or(50).clamp(1, 500);
    let offset = query.offset.unwrap_or(0);
    let filter = filter.map(JobState::as_str);
    let (rows, total) = state
        .store
        .list_owned(caller.owner_filter(), filter, i64::from(limit), offset.min(i64::MAX as u64) as i64)
        .await?;
    let total = total.max(0) as u64;
    let next = offset + rows.len() as u64;
    Ok(Json(JobList {
        jobs: rows.iter().map(job_view).collect(),
        total,
        limit,
        offset,
        next_offset: (next < total).then_some(next),
    }))
}

async fn show(
    State(state): State<AppState>,
    Extension(caller): Extension<Caller>,
    Path(id): Path<String>,
) -> Result<Json<JobView>, ApiError> {
    let row = state.store.get(&id).await?.ok_or_else(|| ApiError::not_found("job"))?;
    caller.check(&row)?;
    let mut view = job_view(&row);
    view.history = crate::admin::history(&state, &row).await?;
    Ok(Json(view))
}

async fn cancel(
    State(state): State<AppState>,
    Extension(caller): Extension<Caller>,
    Path(id): Path<String>,
) -> Result<Json<JobView>, ApiError> {
    caller.check(&state.store.get(&id).await?.ok_or_else(|| ApiError::not_found("job"))?)?;
    let row = state.store.request_cancel(&id, now_ms()).await?.ok_or_else(|| ApiError::not_found("job"))?;
    match row.job_state() {
        JobState::Cancelling => {
            state.cancel_local(&id);
            state.hub.notify_state(&id, JobState::Cancelling);
        }
        JobState::Cancelled => state.hub.notify_state(&id, JobState::Cancelled),
        _ => {}
    }
    Ok(Json(job_view(&row)))
}

async fn delete(
    State(state): State<AppState>,
    Extension(caller): Extension<Caller>,
    Path(id): Path<String>,
) -> Result<StatusCode, ApiError> {
    let row = state.store.get(&id).await?.ok_or_else(|| ApiError::not_found("job"))?;
    caller.check(&row)?;
    if !row.job_state().is_terminal() {
        return Err(ApiError::conflict(format!(
            "job is {}; cancel it and wait until it has finished before deleting",
            row.state
        )));
    }
    if !state.store.delete_finished(&id).await? {
        return Err(ApiError::not_found("job"));
    }
    let dir = job_dir(&state, &id);
    match tokio::fs::remove_dir_all(&dir).await {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e.into()),
        _ => {}
    }
    Ok(StatusCode::NO_CONTENT)
}
