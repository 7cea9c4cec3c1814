//! Jobs as clients see them: state, view, paginated list, results listing, validation reply.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Lifecycle of a job: queued → running → succeeded | failed | cancelled; a cancel
/// request on a running job passes through `cancelling` until the solver has stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobState {
    Queued,
    Running,
    Cancelling,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobState {
    pub const ALL: [JobState; 6] = [
        JobState::Queued,
        JobState::Running,
        JobState::Cancelling,
        JobState::Succeeded,
        JobState::Failed,
        JobState::Cancelled,
    ];

    /// The name used in JSON, query strings and the database.
    pub fn as_str(self) -> &'static str {
        match self {
            JobState::Queued => "queued",
            JobState::Running => "running",
            JobState::Cancelling => "cancelling",
            JobState::Succeeded => "succeeded",
            JobState::Failed => "failed",
            JobState::Cancelled => "cancelled",
        }
    }

    /// True once the job will never change again.
    pub fn is_terminal(self) -> bool {
        matches!(self, JobState::Succeeded | JobState::Failed | JobState::Cancelled)
    }
}

impl fmt::Display for JobState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for JobState {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        JobState::ALL.into_iter().find(|state| state.as_str() == s).ok_or_else(|| format!("unknown job state `{s}`"))
    }
}

/// How far a job has come: simulated time (s), step, and the fraction 0..1.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq)]
pub struct JobProgress {
    pub time_s: f64,
    pub step: u64,
    pub fraction: f64,
}

/// Links to a job's resources, relative to the server root.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct JobLinks {
    #[serde(rename = "self")]
    pub self_: String,
    pub cancel: String,
    pub stream: String,
    pub results: String,
    pub archive: String,
}

impl JobLinks {
    pub fn for_job(id: &str) -> Self {
        let base = format!("{}/jobs/{id}", crate::API_PREFIX);
        Self {
            cancel: format!("{base}/cancel"),
            stream: format!("{base}/stream"),
            results: format!("{base}/results"),
            archive: format!("{base}/results/archive"),
            self_: base,
        }
    }
}

/// One job. Times are RFC 3339 UTC strings.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct JobView {
    pub id: String,
    pub state: JobState,
    pub owner: String,
    pub scene_name: String,
    pub scene_sha256: String,
    pub submitted_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    /// Number of times a worker has claimed the job.
    pub attempts: u32,
    pub max_attempts: u32,
    pub progress: JobProgress,
    /// Why the job failed (or was cancelled), if it did.
    pub error: Option<String>,
    /// The solver's guard diagnosis of a failed run, as the manifest records it.
    pub diagnosis: Option<serde_json::Value>,
    /// Result directory on the server, once a worker has created it.
    pub result_location: Option<String>,
    /// Total size of the result files, bytes.
    pub result_size_bytes: Option<u64>,
    pub links: JobLinks,
    /// Priority within the owner's queue (higher first).
    #[serde(default)]
    pub priority: i64,
    /// The earlier job whose result this one reuses (identical canonical scene and solver).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reused_from: Option<String>,
    /// The sweep this job is a point of.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep_id: Option<String>,
    /// Every attempt a worker made (shown by `GET /jobs/{id}`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub history: Vec<crate::attempts::AttemptView>,
}

/// One page of jobs, newest first.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct JobList {
    pub jobs: Vec<JobView>,
    /// Jobs matching the filter, over all pages.
    pub total: u64,
    pub limit: u32,
    pub offset: u64,
    /// Offset of the next page, if there is one.
    pub next_offset: Option<u64>,
}

/// One result file, path relative to the job's result directory.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct FileEntry {
    pub path: String,
    pub size_bytes: u64,
}

/// `GET /jobs/{id}/results`: the manifest (if the run wrote one) and every file.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ResultsView {
    pub job_id: String,
    pub state: JobState,
    pub manifest: Option<serde_json::Value>,
    pub files: Vec<FileEntry>,
    pub total_size_bytes: u64,
    pub archive: String,
}

/// `POST /scenes/validate` on a valid scene.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ValidateResponse {
    pub valid: bool,
    pub scene_name: String,
    pub scene_sha256: String,
    /// The scene with every default filled in.
    pub canonical_scene: serde_json::Value,
    /// The solver's cost estimate (particle counts, Δt, steps, particle-steps; a predicted
    /// wall time once a throughput figure is known).
    pub estimate: Option<serde_json::Value>,
}
