//! Shared application state: the store, configuration, live hub, worker wake-up and
//! shutdown signals, and the cancel flags of jobs running in this process.

use crate::config::Config;
use crate::hub::Hub;
use crate::store::{JobRow, Store};
use crate::time::rfc3339;
use grainflow_api::{JobLinks, JobProgress, JobView};
use grainflow_solver::run::CancelFlag;
use std::collections::HashMap;
use std::ops::Deref;
use std::sync::{Arc, Mutex};
use tokio::sync::{Notify, Semaphore, watch};

/// Everything handlers and workers share.
#[derive(Debug)]
pub struct App {
    pub store: Store,
    pub config: Config,
    pub hub: Hub,
    /// Wakes idle workers when a job is queued.
    pub wake: Notify,
    /// Becomes true when the service shuts down.
    pub shutdown: watch::Sender<bool>,
    /// Cancel flags of the attempts running in this process, by job id.
    pub running: Mutex<HashMap<String, CancelFlag>>,
    /// Per-token submission rate limit.
    pub limiter: crate::auth::RateLimiter,
    /// Permits of the validations that may run at once (`--max-concurrent-validations`).
    pub validations: Arc<Semaphore>,
}

/// The state handed to axum: a cheap clone of `Arc<App>`.
#[derive(Debug, Clone)]
pub struct AppState(pub Arc<App>);

impl Deref for AppState {
    type Target = App;
    fn deref(&self) -> &App {
        &self.0
    }
}

impl AppState {
    pub fn new(store: Store, config: Config) -> Self {
        AppState(Arc::new(App {
            store,
            hub: Hub::default(),
            wake: Notify::new(),
            shutdown: watch::Sender::new(false),
            limiter: crate::auth::RateLimiter::new(config.submit_rate_per_s, config.submit_burst),
            running: Mutex::new(HashMap::new()),
            validations: Arc::new(Semaphore::new(config.max_concurrent_validations.max(1))),
            config,
        }))
    }

    pub fn is_shutting_down(&self) -> bool {
        *self.shutdown.borrow()
    }

    /// Flips the in-process cancel flag of a running job, if it runs here.
    pub fn cancel_local(&self, id: &str) {
        if let Some(flag) = self.running.lock().expect("running lock").get(id) {
            flag.cancel();
        }
    }
}

/// A job row as clients see it.
pub fn job_view(row: &JobRow) -> JobView {
    JobView {
        id: row.id.clone(),
        state: row.job_state(),
        owner: row.owner.clone(),
        scene_name: row.scene_name.clone(),
        scene_sha256: row.scene_sha256.clone(),
        submitted_at: rfc3339(row.submitted_at_ms),
        started_at: row.started_at_ms.map(rfc3339),
        finished_at: row.finished_at_ms.map(rfc3339),
        attempts: row.attempts.max(0) as u32,
        max_attempts: row.max_attempts.max(0) as u32,
        progress: JobProgress {
            time_s: row.progress_time_s,
            step: row.progress_step.max(0) as u64,
            fraction: row.progress_fraction,
        },
        error: row.error.clone(),
        diagnosis: row.diagnosis_json.as_deref().and_then(|d| serde_json::from_str(d).ok()),
        result_location: row.result_dir.clone(),
        result_size_bytes: row.result_bytes.map(|b| b.max(0) as u64),
        links: JobLinks::for_job(&row.id),
        priority: row.priority,
        reused_from: row.reused_from.clone(),
        sweep_id: row.sweep_id.clone(),
        history: Vec::new(),
    }
}
