//! Admission of jobs: the cost estimate against the particle limit and the
//! caller's quotas, reuse of an identical earlier result, and the insert with priority
//! and sweep membership. Shared by `POST /jobs` and `POST /sweeps`.

use crate::auth::Caller;
use crate::error::ApiError;
use crate::state::AppState;
use crate::store::jobs::JobExtras;
use crate::store::users::UserRow;
use crate::store::{JobRow, NewJob};
use crate::time::now_ms;
use crate::worker::job_dir;
use axum::http::StatusCode;
use grainflow_api::QuotaView;
use grainflow_solver::estimate::Estimate;
use grainflow_solver::scene::Scene;
use std::path::Path;

/// The limits in force for `user` (its overrides, else the server defaults).
pub fn effective_quota(state: &AppState, user: Option<&UserRow>) -> QuotaView {
    let c = &state.config;
    let pick = |o: Option<i64>, d: i64| Some(o.unwrap_or(d));
    QuotaView {
        max_running: pick(user.and_then(|u| u.max_running), c.quota_running),
        max_queued: pick(user.and_then(|u| u.max_queued), c.quota_queued),
        max_particles: pick(user.and_then(|u| u.max_particles), c.quota_particles),
        max_particle_steps: pick(user.and_then(|u| u.max_particle_steps), c.quota_particle_steps),
        max_result_bytes: pick(user.and_then(|u| u.max_result_bytes), c.quota_result_bytes),
    }
}

fn quota_error(status: StatusCode, quota: &str, what: &str, limit: i64, current: i64, requested: i64) -> ApiError {
    ApiError::new(
        status,
        "quota_exceeded",
        format!(
            "quota exceeded: {what}: limit {limit}, current {current}, this submission {requested}; nothing was queued"
        ),
    )
    .with_details(serde_json::json!({"quota": quota, "limit": limit, "current": current, "requested": requested}))
}

/// The estimate of a scene, off the async threads.
pub async fn estimate(scene: &Scene) -> Result<Estimate, ApiError> {
    let scene = scene.clone();
    tokio::task::spawn_blocking(move || grainflow_solver::estimate::estimate(&scene, None))
        .await
        .map_err(ApiError::internal)
}

/// The hard particle limit (413) and the caller's per-job quotas (403). Quotas apply to
/// authenticated users; the open local server only has the hard limit.
pub async fn check_job(state: &AppState, caller: &Caller, estimate: &Estimate) -> Result<(), ApiError> {
    let particles = estimate.material_particles as u64;
    if particles > state.config.max_particles {
        return Err(ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "scene_too_large",
            format!("the scene has {particles} particles; this server accepts at most {}", state.config.max_particles),
        ));
    }
    if !caller.authenticated {
        return Ok(());
    }
    let user = state.store.user(&caller.name).await?;
    let quota = effective_quota(state, user.as_ref());
    let limit = quota.max_particles.unwrap_or(i64::MAX);
    if particles as i64 > limit {
        return Err(quota_error(
            StatusCode::FORBIDDEN,
            "max_particles",
            "particles per job",
            limit,
            0,
            particles as i64,
        ));
    }
    let steps = estimate.particle_steps.min(i64::MAX as u64) as i64;
    let limit = quota.max_particle_steps.unwrap_or(i64::MAX);
    if steps > limit {
        return Err(quota_error(
            StatusCode::FORBIDDEN,
            "max_particle_steps",
            "estimated particle-steps per job",
            limit,
            0,
            steps,
        ));
    }
    Ok(())
}

/// The caller's usage quotas for `new_jobs` more queued jobs (429: retry later).
pub async fn check_usage(state: &AppState, caller: &Caller, new_jobs: i64) -> Result<(), ApiError> {
    if !caller.authenticated {
        return Ok(());
    }
    let user = state.store.user(&caller.name).await?;
    let quota = effective_quota(state, user.as_ref());
    let usage = state.store.usage(&caller.name).await?;
    let limit = quota.max_queued.unwrap_or(i64::MAX);
    if usage.queued + new_jobs > limit {
        return Err(quota_error(
            StatusCode::TOO_MANY_REQUESTS,
            "max_queued",
            "queued jobs",
            limit,
            usage.queued,
            new_jobs,
        ));
    }
    let limit = quota.max_result_bytes.unwrap_or(i64::MAX);
    if usage.result_bytes >= limit {
        return Err(quota_error(
            StatusCode::TOO_MANY_REQUESTS,
            "max_result_bytes",
            "stored result bytes (delete finished jobs to free space)",
            limit,
            usage.result_bytes,
            0,
        ));
    }
    Ok(())
}

/// How to create a job.
#[derive(Debug, Clone, Default)]
pub struct JobOptions {
    pub owner: String,
    pub priority: i64,
    pub reuse: bool,
    pub sweep_id: Option<String>,
    pub sweep_index: Option<i64>,
    pub sweep_point_json: Option<String>,
}

/// Inserts a job for a checked scene. With `reuse`, an earlier succeeded job of the same
/// owner with the identical canonical scene and solver version is reused at once: its
/// files are hard-linked (copied across file systems) into the new job's directory and
/// the new job is `succeeded` with `reused_from` set. Failed jobs are never reused.
pub async fn create_job(
    state: &AppState,
    scene: &Scene,
    estimate: &Estimate,
    options: JobOptions,
) -> Result<JobRow, ApiError> {
    let job = NewJob {
        id: uuid::Uuid::new_v4().to_string(),
        owner: options.owner.clone(),
        scene_name: scene.name.clone(),
        scene_sha256: scene.sha256(),
        scene_json: serde_json::to_string(scene).map_err(ApiError::internal)?,
        submitted_at_ms: now_ms(),
        max_attempts: i64::from(state.config.max_attempts.max(1)),
    };
    let extras = JobExtras {
        priority: options.priority,
        solver_version: grainflow_solver::SOLVER_VERSION.to_string(),
        particles: Some(estimate.material_particles as i64),
        particle_steps: Some(estimate.particle_steps.min(i64::MAX as u64) as i64),
        sweep_id: options.sweep_id,
        sweep_index: options.sweep_index,
        sweep_point_json: options.sweep_point_json,
    };
    let earlier = if options.reuse {
        state.store.reusable(&job.owner, &job.scene_sha256, &extras.solver_version).await?
    } else {
        None
    };
    state.store.insert_with(&job, &extras).await?;
    let reused = match earlier {
        Some(from) => {
            let source = job_dir(state, &from.id);
            let target = job_dir(state, &job.id);
            let target_text = target.display().to_string();
            match tokio::task::spawn_blocking(move || link_tree(&source, &target)).await {
                Ok(Ok(())) => {
                    state.store.mark_reused(&job.id, &from, now_ms(), &target_text).await?;
                    true
                }
                // The earlier files are gone (deleted meanwhile): run the job instead.
                Ok(Err(e)) => {
                    tracing::warn!(job = %job.id, from = %from.id, "cannot reuse: {e}; the job runs");
                    false
                }
                Err(e) => return Err(ApiError::internal(e)),
            }
        }
        None => false,
    };
    if !reused {
        state.wake.notify_one();
    }
    state.store.get(&job.id).await?.ok_or_else(|| ApiError::internal("inserted job vanished"))
}

/// Recreates the tree `source` at `target` with hard links, copying where linking fails.
fn link_tree(source: &Path, target: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(target)?;
    for entry in std::fs::read_dir(source)? {
        let entry = entry?;
        let to = target.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            link_tree(&entry.path(), &to)?;
        } else if std::fs::hard_link(entry.path(), &to).is_err() {
            std::fs::copy(entry.path(), &to)?;
        }
    }
    Ok(())
}
