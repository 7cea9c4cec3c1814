//! Job resources: submit, list, show, cancel, delete.

use super::scenes::parse_scene;
use crate::error::ApiError;
use crate::state::{AppState, job_view};
use crate::store::NewJob;
use crate::time::now_ms;
use crate::worker::job_dir;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, Query, State};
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
}

async fn submit(
    State(state): State<AppState>,
    Query(query): Query<SubmitQuery>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<impl IntoResponse, ApiError> {
    let loaded = parse_scene(&headers, body)?;
    let scene = loaded.scene;
    let owner = headers
        .get(OWNER_HEADER)
        .and_then(|v| v.to_str().ok())
        .map(str::to_string)
        .or(query.owner)
        .unwrap_or_else(|| "anonymous".to_string());
    let job = NewJob {
        id: uuid::Uuid::new_v4().to_string(),
        owner,
        scene_name: scene.name.clone(),
        scene_sha256: scene.sha256(),
        scene_json: serde_json::to_string(&scene).map_err(ApiError::internal)?,
        submitted_at_ms: now_ms(),
        max_attempts: i64::from(state.config.max_attempts.max(1)),
    };
    state.store.insert(&job).await?;
    state.wake.notify_one();
    let row = state.store.get(&job.id).await?.ok_or_else(|| ApiError::internal("inserted job vanished"))?;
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

async fn list(State(state): State<AppState>, Query(query): Query<ListQuery>) -> Result<Json<JobList>, ApiError> {
    let filter = match query.state.as_deref() {
        None | Some("") => None,
        Some(s) => Some(s.parse::<JobState>().map_err(ApiError::bad_request)?),
    };
    let limit = query.limit.unwrap_or(50).clamp(1, 500);
    let offset = query.offset.unwrap_or(0);
    let (rows, total) = state.store.list(filter, i64::from(limit), offset.min(i64::MAX as u64) as i64).await?;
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

async fn show(State(state): State<AppState>, Path(id): Path<String>) -> Result<Json<JobView>, ApiError> {
    let row = state.store.get(&id).await?.ok_or_else(|| ApiError::not_found("job"))?;
    Ok(Json(job_view(&row)))
}

async fn cancel(State(state): State<AppState>, Path(id): Path<String>) -> Result<Json<JobView>, ApiError> {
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

async fn delete(State(state): State<AppState>, Path(id): Path<String>) -> Result<StatusCode, ApiError> {
    let row = state.store.get(&id).await?.ok_or_else(|| ApiError::not_found("job"))?;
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
