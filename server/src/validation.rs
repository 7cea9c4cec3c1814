//! Loading, validating and estimating submitted scenes off the async runtime: on a
//! blocking thread, at most `--max-concurrent-validations` at once, within
//! `--validation-timeout-ms`, and stopped (between points) once the client has gone away.
//! Each scene's size is bounded from its shapes before the loader builds its lattice.

use crate::bounds::{SceneLimits, check_scene_size, rough_scene};
use crate::error::ApiError;
use crate::state::AppState;
use axum::http::StatusCode;
use grainflow_solver::estimate::Estimate;
use grainflow_solver::scene::{Scene, SceneErrors, SceneFormat, load_scene_str};
use serde_json::Value;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// One scene to load: the text, its format and the overrides (a sweep point's included).
#[derive(Debug, Clone)]
pub struct SceneInput {
    pub overrides: Vec<String>,
    /// A sweep point's index and values, for error messages; `None` for a single scene.
    pub point: Option<(usize, Value)>,
}

/// What every scene of one submission shares.
#[derive(Debug, Clone)]
pub struct Submission {
    pub text: Arc<str>,
    pub format: SceneFormat,
    pub inputs: Vec<SceneInput>,
    pub limits: SceneLimits,
}

/// Sets the flag when dropped: the handler's future is dropped when its client goes away.
struct CancelOnDrop(Arc<AtomicBool>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::SeqCst);
    }
}

fn timed_out(limit: Duration) -> ApiError {
    ApiError::new(
        StatusCode::SERVICE_UNAVAILABLE,
        "validation_timeout",
        format!(
            "validating this submission took longer than the server's limit of {:.1} s; nothing was queued \
             (submit fewer sweep points or a coarser scene, or retry when the server is less busy)",
            limit.as_secs_f64()
        ),
    )
}

/// The scene errors of a single scene as the 422 body.
pub fn invalid_scene(errors: SceneErrors) -> ApiError {
    let count = errors.0.len();
    ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_scene", format!("the scene has {count} error(s)"))
        .with_details(serde_json::to_value(&errors.0).unwrap_or_default())
}

/// Loads, validates and estimates every scene of `submission`, in order; the first size
/// violation or any invalid scene refuses the whole submission.
pub async fn load_all(state: &AppState, submission: Submission) -> Result<Vec<(Scene, Estimate)>, ApiError> {
    let limit = Duration::from_millis(state.config.validation_timeout_ms.max(1));
    let deadline = Instant::now() + limit;
    let cancel = Arc::new(AtomicBool::new(false));
    let _guard = CancelOnDrop(cancel.clone());
    let permit = tokio::time::timeout(limit, state.validations.clone().acquire_owned())
        .await
        .map_err(|_| timed_out(limit))?
        .map_err(ApiError::internal)?;
    let flag = cancel.clone();
    let work = tokio::task::spawn_blocking(move || {
        let _permit = permit;
        load_blocking(&submission, &flag, deadline, limit)
    });
    match tokio::time::timeout_at(deadline.into(), work).await {
        Ok(joined) => joined.map_err(ApiError::internal)?,
        Err(_) => {
            cancel.store(true, Ordering::SeqCst);
            Err(timed_out(limit))
        }
    }
}

fn load_blocking(
    submission: &Submission,
    cancel: &AtomicBool,
    deadline: Instant,
    limit: Duration,
) -> Result<Vec<(Scene, Estimate)>, ApiError> {
    let stop = || -> Result<(), ApiError> {
        if cancel.load(Ordering::SeqCst) {
            return Err(ApiError::new(StatusCode::REQUEST_TIMEOUT, "cancelled", "the client went away"));
        }
        if Instant::now() > deadline {
            return Err(timed_out(limit));
        }
        Ok(())
    };
    let prefixed = |point: &Option<(usize, Value)>, mut e: ApiError| {
        if let Some((index, _)) = point {
            e.body.error.message = format!("sweep point {index}: {}", e.body.error.message);
        }
        e
    };
    let mut scenes = Vec::with_capacity(submission.inputs.len());
    let mut problems = Vec::new();
    for input in &submission.inputs {
        stop()?;
        if let Some(rough) = rough_scene(&submission.text, submission.format, &input.overrides) {
            check_scene_size(&rough, &submission.limits).map_err(|e| prefixed(&input.point, e))?;
        }
        let label = match &input.point {
            Some((index, _)) => format!("sweep point {index}"),
            None => "request body".to_string(),
        };
        match load_scene_str(&submission.text, submission.format, &label, &input.overrides) {
            Ok(loaded) => scenes.push(loaded.scene),
            Err(errors) => match &input.point {
                None => return Err(invalid_scene(errors)),
                Some((index, values)) => {
                    problems.push(serde_json::json!({"point": index, "values": values, "errors": errors.0}))
                }
            },
        }
    }
    if !problems.is_empty() {
        return Err(ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid_scene",
            format!("{} of {} sweep points are invalid scenes", problems.len(), submission.inputs.len()),
        )
        .with_details(Value::Array(problems)));
    }
    let mut out = Vec::with_capacity(scenes.len());
    for (scene, input) in scenes.into_iter().zip(&submission.inputs) {
        stop()?;
        let estimate = grainflow_solver::estimate::estimate(&scene, None);
        crate::admission::check_job(&submission.limits, &estimate).map_err(|e| prefixed(&input.point, e))?;
        out.push((scene, estimate));
    }
    Ok(out)
}
