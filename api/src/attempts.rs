//! A job's attempt history: one entry per claim by a worker.

use serde::{Deserialize, Serialize};

/// One claim of a job by a worker and how it ended (`lost` when the worker stopped
/// heartbeating, e.g. was killed).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct AttemptView {
    pub attempt: u32,
    pub worker: String,
    pub started_at: String,
    pub ended_at: Option<String>,
    /// `running`, `succeeded`, `failed`, `cancelled`, `requeued` or `lost`.
    pub outcome: String,
}
