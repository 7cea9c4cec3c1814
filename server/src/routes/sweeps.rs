//! Parameter sweeps: `POST /sweeps` expands a base scene over a grid or a list of key-path
//! values into one job per point (all checked before any is queued); `GET /sweeps/{id}`
//! is the table of points, states and headline figures; `GET /sweeps` lists sweeps.

use crate::admission::{JobOptions, create_jobs, new_job};
use crate::auth::Caller;
use crate::error::ApiError;
use crate::state::AppState;
use crate::store::JobRow;
use crate::store::sweeps::SweepRow;
use crate::time::{now_ms, rfc3339};
use crate::validation::{SceneInput, Submission, load_all};
use crate::worker::job_dir;
use axum::extract::rejection::JsonRejection;
use axum::extract::{Extension, Path, State};
use axum::http::{StatusCode, header};
use axum::response::IntoResponse;
use axum::routing::get;
use axum::{Json, Router};
use grainflow_api::{JobState, SweepFigures, SweepPointView, SweepRequest, SweepView};
use grainflow_solver::scene::SceneFormat;
use serde_json::{Map, Value};
use std::collections::BTreeMap;

pub fn router() -> Router<AppState> {
    Router::new().route("/sweeps", get(list).post(create)).route("/sweeps/{id}", get(show))
}

type Point = Map<String, Value>;

/// The points of a request: the grid's every combination (first axis slowest), or the list.
fn expand(request: &SweepRequest, max: usize) -> Result<(Vec<String>, Vec<Point>), ApiError> {
    if !request.grid.is_empty() && !request.points.is_empty() {
        return Err(ApiError::bad_request("give either `grid` or `points`, not both"));
    }
    if !request.grid.is_empty() {
        let keys: Vec<String> = request.grid.iter().map(|a| a.key.clone()).collect();
        let mut total: usize = 1;
        for axis in &request.grid {
            if axis.values.is_empty() {
                return Err(ApiError::bad_request(format!("grid key `{}` has no values", axis.key)));
            }
            total = total.saturating_mul(axis.values.len());
        }
        if total > max {
            return Err(too_many(total, max));
        }
        let mut points = vec![Point::new()];
        for axis in &request.grid {
            points = points
                .into_iter()
                .flat_map(|p| {
                    axis.values.iter().map(move |v| {
                        let mut q = p.clone();
                        q.insert(axis.key.clone(), v.clone());
                        q
                    })
                })
                .collect();
        }
        return Ok((keys, points));
    }
    if request.points.is_empty() {
        return Err(ApiError::bad_request("a sweep needs a non-empty `grid` or `points`"));
    }
    if request.points.len() > max {
        return Err(too_many(request.points.len(), max));
    }
    let mut keys: Vec<String> = Vec::new();
    for point in &request.points {
        for key in point.keys() {
            if !keys.contains(key) {
                keys.push(key.clone());
            }
        }
    }
    Ok((keys, request.points.clone()))
}

fn too_many(n: usize, max: usize) -> ApiError {
    ApiError::new(
        StatusCode::PAYLOAD_TOO_LARGE,
        "too_many_points",
        format!("the sweep has {n} points; this server accepts at most {max}"),
    )
}

/// `key=value` for a point value (strings bare, everything else as JSON/TOML text).
fn override_of(key: &str, value: &Value) -> String {
    match value {
        Value::String(s) => format!("{key}={s}"),
        other => format!("{key}={other}"),
    }
}

async fn create(
    State(state): State<AppState>,
    Extension(caller): Extension<Caller>,
    body: Result<Json<SweepRequest>, JsonRejection>,
) -> Result<impl IntoResponse, ApiError> {
    crate::auth::rate_limit(&state, &caller)?;
    let Json(request) = body.map_err(|rejection| {
        let status = rejection.status();
        let code = if status == StatusCode::PAYLOAD_TOO_LARGE { "payload_too_large" } else { "bad_request" };
        ApiError::new(status, code, rejection.body_text())
    })?;
    let format = match request.format.as_deref().map(str::to_ascii_lowercase).as_deref() {
        None | Some("toml") => SceneFormat::Toml,
        Some("json") => SceneFormat::Json,
        Some(other) => return Err(ApiError::bad_request(format!("format must be toml or json, not `{other}`"))),
    };
    let (keys, points) = expand(&request, state.config.max_sweep_points)?;
    for key in &keys {
        crate::bounds::check_key_path(key)?;
    }
    crate::bounds::check_overrides(&request.overrides)?;
    crate::bounds::check_scene_text(&request.scene, format)?;

    // Every point loads, validates and passes the per-job limits before anything is queued.
    let mut inputs = Vec::with_capacity(points.len());
    for (index, point) in points.iter().enumerate() {
        let mut overrides = request.overrides.clone();
        overrides.extend(point.iter().map(|(k, v)| override_of(k, v)));
        let own: Vec<String> = point.iter().map(|(k, v)| override_of(k, v)).collect();
        crate::bounds::check_overrides(&own).map_err(|mut e| {
            e.body.error.message = format!("sweep point {index}: {}", e.body.error.message);
            e
        })?;
        inputs.push(SceneInput { overrides, point: Some((index, Value::Object(point.clone()))) });
    }
    let limits = crate::admission::scene_limits(&state, &caller).await?;
    let submission = Submission { text: request.scene.as_str().into(), format, inputs, limits };
    let loaded = load_all(&state, submission).await?;

    let owner = if caller.authenticated { caller.name.clone() } else { "anonymous".to_string() };
    let sweep = SweepRow {
        id: uuid::Uuid::new_v4().to_string(),
        owner: owner.clone(),
        name: request.name.clone().unwrap_or_else(|| loaded[0].0.name.clone()),
        keys_json: serde_json::to_string(&keys).map_err(ApiError::internal)?,
        created_at_ms: now_ms(),
    };
    let mut jobs = Vec::with_capacity(loaded.len());
    for (index, ((scene, est), point)) in loaded.iter().zip(&points).enumerate() {
        let options = JobOptions {
            owner: owner.clone(),
            priority: request.priority,
            reuse: request.reuse,
            sweep_id: Some(sweep.id.clone()),
            sweep_index: Some(index as i64),
            sweep_point_json: Some(serde_json::to_string(point).map_err(ApiError::internal)?),
            idempotency_key: None,
        };
        jobs.push(new_job(&state, scene, est, &options)?);
    }
    create_jobs(&state, &caller, jobs, Some(&sweep), request.reuse).await?;
    let view = sweep_view(&state, &sweep).await?;
    let location = format!("{}/sweeps/{}", grainflow_api::API_PREFIX, sweep.id);
    Ok((StatusCode::CREATED, [(header::LOCATION, location)], Json(view)))
}

async fn visible_sweep(state: &AppState, caller: &Caller, id: &str) -> Result<SweepRow, ApiError> {
    match state.store.get_sweep(id).await? {
        Some(sweep) if caller.can_see(&sweep.owner) => Ok(sweep),
        _ => Err(ApiError::not_found("sweep")),
    }
}

async fn show(
    State(state): State<AppState>,
    Extension(caller): Extension<Caller>,
    Path(id): Path<String>,
) -> Result<Json<SweepView>, ApiError> {
    let sweep = visible_sweep(&state, &caller, &id).await?;
    Ok(Json(sweep_view(&state, &sweep).await?))
}

/// The caller's sweeps (an admin's: everyone's), newest first, with counts but no points.
async fn list(
    State(state): State<AppState>,
    Extension(caller): Extension<Caller>,
) -> Result<Json<Vec<SweepView>>, ApiError> {
    let mut out = Vec::new();
    for sweep in state.store.sweeps_of(caller.owner_filter()).await? {
        let jobs = state.store.sweep_jobs(&sweep.id).await?;
        let mut view = header_view(&sweep, &jobs);
        view.points.clear();
        out.push(view);
    }
    Ok(Json(out))
}

fn header_view(sweep: &SweepRow, jobs: &[JobRow]) -> SweepView {
    let mut counts = BTreeMap::new();
    for job in jobs {
        *counts.entry(job.state.clone()).or_insert(0u32) += 1;
    }
    SweepView {
        id: sweep.id.clone(),
        name: sweep.name.clone(),
        owner: sweep.owner.clone(),
        created_at: rfc3339(sweep.created_at_ms),
        keys: serde_json::from_str(&sweep.keys_json).unwrap_or_default(),
        points: jobs
            .iter()
            .map(|job| SweepPointView {
                index: job.sweep_index.unwrap_or(0).max(0) as u32,
                values: job.sweep_point_json.as_deref().and_then(|p| serde_json::from_str(p).ok()).unwrap_or_default(),
                job_id: job.id.clone(),
                state: job.job_state(),
                reused_from: job.reused_from.clone(),
                error: job.error.clone(),
                figures: SweepFigures { particles: job.particles.map(|p| p.max(0) as u64), ..Default::default() },
            })
            .collect(),
        counts,
        done: jobs.iter().all(|j| j.job_state().is_terminal()),
    }
}

async fn sweep_view(state: &AppState, sweep: &SweepRow) -> Result<SweepView, ApiError> {
    let jobs = state.store.sweep_jobs(&sweep.id).await?;
    let mut view = header_view(sweep, &jobs);
    for point in &mut view.points {
        if matches!(point.state, JobState::Succeeded | JobState::Failed) {
            let dir = job_dir(state, &point.job_id);
            let particles = point.figures.particles;
            point.figures = tokio::task::spawn_blocking(move || figures(&dir)).await.map_err(ApiError::internal)?;
            point.figures.particles = point.figures.particles.or(particles);
        }
    }
    Ok(view)
}

/// Headline figures of a finished run from `manifest.json` and `probes/front.csv`.
fn figures(dir: &std::path::Path) -> SweepFigures {
    let manifest: Value = std::fs::read(dir.join("manifest.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or(Value::Null);
    let number = |a: &str, b: &str| manifest.get(a).and_then(|v| v.get(b)).and_then(Value::as_f64);
    SweepFigures {
        wall_time_s: number("cost", "wall_time_s"),
        particle_steps_per_second: number("cost", "particle_steps_per_second"),
        max_speed_m_s: number("accuracy", "max_speed_m_s"),
        runout_m: runout(dir),
        particles: number("particles", "material").map(|p| p as u64),
    }
}

/// The last `front_x_m` of the `front` probe.
fn runout(dir: &std::path::Path) -> Option<f64> {
    let text = std::fs::read_to_string(dir.join("probes").join("front.csv")).ok()?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
    let header = lines.next()?;
    let column = header.split(',').position(|c| c.trim() == "front_x_m")?;
    lines.next_back()?.split(',').nth(column)?.trim().parse().ok()
}
