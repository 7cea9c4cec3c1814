//! Parameter sweeps: the request (grid or points), a point's figures and the sweep view.

use crate::job::JobState;
use serde::{Deserialize, Serialize};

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
