//! Lab-server types: attempt history, users and quotas, and parameter sweeps.

use crate::job::JobState;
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

/// Per-user limits; `null` in an update means the server default.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct QuotaView {
    pub max_running: Option<i64>,
    pub max_queued: Option<i64>,
    pub max_particles: Option<i64>,
    pub max_particle_steps: Option<i64>,
    pub max_result_bytes: Option<i64>,
}

/// A user as an admin sees it: overrides, effective limits and current use.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct UserView {
    pub name: String,
    pub admin: bool,
    pub created_at: String,
    /// Per-user overrides (`null` = default).
    pub overrides: QuotaView,
    /// The limits in force.
    pub effective: QuotaView,
    pub running: i64,
    pub queued: i64,
    pub result_bytes: i64,
}

/// `GET /me`: who the token belongs to, and their limits and use.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct MeView {
    pub name: String,
    pub admin: bool,
    /// False on an open local server (no users, loopback).
    pub authenticated: bool,
    pub effective: QuotaView,
    pub running: i64,
    pub queued: i64,
    pub result_bytes: i64,
}

/// One varied key path and its values (the same key paths as `--set`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SweepAxis {
    pub key: String,
    pub values: Vec<serde_json::Value>,
}

/// `POST /sweeps`: a base scene and either a grid (every combination of the axes' values,
/// the first axis slowest) or an explicit list of points (key path → value).
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct SweepRequest {
    /// The base scene as TOML or JSON text.
    pub scene: String,
    /// `toml` (default) or `json`.
    #[serde(default)]
    pub format: Option<String>,
    /// A name for the sweep (default: the scene's name).
    #[serde(default)]
    pub name: Option<String>,
    /// `key=value` overrides applied to every point.
    #[serde(default)]
    pub overrides: Vec<String>,
    #[serde(default)]
    pub grid: Vec<SweepAxis>,
    #[serde(default)]
    pub points: Vec<serde_json::Map<String, serde_json::Value>>,
    #[serde(default)]
    pub priority: i64,
    /// Reuse earlier finished results of identical points.
    #[serde(default)]
    pub reuse: bool,
}

/// Headline figures of a finished point, from its manifest and probes.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct SweepFigures {
    pub wall_time_s: Option<f64>,
    pub particle_steps_per_second: Option<f64>,
    pub max_speed_m_s: Option<f64>,
    /// Last `front_x_m` of a `front` probe, if the scene has one.
    pub runout_m: Option<f64>,
    pub particles: Option<u64>,
}

/// One point of a sweep.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SweepPointView {
    pub index: u32,
    pub values: serde_json::Map<String, serde_json::Value>,
    pub job_id: String,
    pub state: JobState,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reused_from: Option<String>,
    pub error: Option<String>,
    pub figures: SweepFigures,
}

/// `GET /sweeps/{id}`: the points in order, with states and figures.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SweepView {
    pub id: String,
    pub name: String,
    pub owner: String,
    pub created_at: String,
    pub keys: Vec<String>,
    pub points: Vec<SweepPointView>,
    /// Points per state.
    pub counts: std::collections::BTreeMap<String, u32>,
    /// True once every point is finished.
    pub done: bool,
}
