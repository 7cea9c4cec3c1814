//! `manifest.json`: what ran, what it cost, how accurate it is, and how it ended.

use crate::guards::GuardTrip;
use crate::kernel::LatticeConstants;
use crate::pipeline::{RunStatistics, StageTime};
use serde::{Deserialize, Serialize};

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    Succeeded,
    Failed,
    Cancelled,
}

/// Particle counts by kind.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct ParticleCounts {
    pub material: usize,
    pub wall: usize,
    pub ghost: usize,
}

/// Accuracy indicators a user of a single run can read.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct Accuracy {
    /// Largest |n*/n0 − 1| of interior material particles (weakly-compressible error).
    pub max_density_deviation: f64,
    /// Largest compression n*/n0 − 1.
    pub max_compression: f64,
    /// Kinetic energy at the end, J/m.
    pub final_kinetic_energy_j_per_m: f64,
    /// Kinetic energy at the start, J/m.
    pub initial_kinetic_energy_j_per_m: f64,
    /// Work done by gravity over the run (potential energy released), J/m.
    pub gravity_work_j_per_m: f64,
    /// (E_kin(end) − E_kin(0)) / gravity work; ≤ 1 when the material dissipates, as it must.
    pub energy_ratio: Option<f64>,
    /// Largest speed seen, m/s.
    pub max_speed_m_s: f64,
    /// Largest speed at the end, m/s (a deposit at rest has ≈ 0).
    pub final_max_speed_m_s: f64,
    /// Largest particle acceleration of the last step over |g| (0 at a steady state).
    pub steady_state_residual: Option<f64>,
    /// Steps whose implicit viscous solve hit its iteration cap.
    pub viscous_unconverged_steps: u64,
    /// Largest rms oscillation of the material's mean pressure about its running mean,
    /// relative to that mean: the acoustic ringing of the weakly compressible scheme
    /// (`ringing.rs`; 0 at rest, a few % in a steady flow, tens of % before a runaway).
    #[serde(default)]
    pub pressure_ringing: f64,
    /// The same at the end of the run.
    #[serde(default)]
    pub final_pressure_ringing: f64,
}

/// Cost figures.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct Cost {
    pub wall_time_s: f64,
    pub threads: usize,
    pub steps: u64,
    pub particle_steps: u64,
    pub particle_steps_per_second: f64,
    pub stages: Vec<StageTimeRecord>,
    /// Wall time of snapshot and probe output, s.
    pub output_s: f64,
    /// Peak resident memory of the process at the end of the run, bytes (Linux only).
    #[serde(default)]
    pub peak_rss_bytes: Option<u64>,
}

/// Peak resident set size of this process (VmHWM), bytes; None where /proc is absent.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct StageTimeRecord {
    pub name: String,
    pub seconds: f64,
    pub calls: u64,
}

impl From<StageTime> for StageTimeRecord {
    fn from(t: StageTime) -> Self {
        Self { name: t.name, seconds: t.seconds, calls: t.calls }
    }
}

/// The whole manifest.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    pub status: RunStatus,
    /// Diagnosis of a failed run (the guard that stopped it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diagnosis: Option<GuardTrip>,
    /// Human-readable one-line summary of how the run ended.
    pub message: String,
    pub solver_version: String,
    pub scene_name: String,
    pub scene_sha256: String,
    pub scene: serde_json::Value,
    /// Stages that ran, in pipeline order.
    pub stages: Vec<String>,
    pub particles: ParticleCounts,
    /// Material removed during the run (outlets, domain edge), by boundary; absent when
    /// none was.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub removed: Option<Removed>,
    /// Material the inlets emitted during the run, by inlet; absent without inlets.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub emitted: Option<Vec<EmittedAt>>,
    #[serde(skip_deserializing, default = "no_lattice")]
    pub lattice: Option<LatticeConstants>,
    pub end_time_s: f64,
    pub simulated_time_s: f64,
    pub statistics: RunStatisticsRecord,
    pub accuracy: Accuracy,
    pub cost: Cost,
    /// Snapshot files relative to the output directory.
    pub snapshots: Vec<String>,
    /// Probe files relative to the output directory.
    pub probes: Vec<String>,
    pub started_unix_s: f64,
    pub finished_unix_s: f64,
}

/// Particles one inlet emitted.
#[derive(Debug, Clone, Serialize, Deserialize, Default, PartialEq)]
pub struct EmittedAt {
    /// `inlets.<name or index>`.
    pub inlet: String,
    pub particles: u64,
    pub mass_kg_per_m: f64,
}

/// Material removed during a run.
#[derive(Debug, Clone, Serialize, Deserialize, Default, PartialEq)]
pub struct Removed {
    /// Particles removed in all.
    pub particles: u64,
    /// Particles lost other than through an outlet (left the domain).
    pub unplanned_particles: u64,
    /// Unplanned losses over the initial material count.
    pub unplanned_fraction: f64,
    /// The scene's limit on that fraction (`guards.max_unplanned_loss_fraction`).
    pub max_unplanned_fraction: f64,
    /// One entry per boundary that removed particles.
    pub by_boundary: Vec<RemovedAt>,
}

/// Particles one boundary removed.
#[derive(Debug, Clone, Serialize, Deserialize, Default, PartialEq)]
pub struct RemovedAt {
    /// `outlets.<name or index>` or `domain.x_min|x_max|y_min|y_max`.
    pub boundary: String,
    /// `outlet` (planned) or `left_domain` (unplanned).
    pub cause: String,
    pub particles: u64,
    pub mass_kg_per_m: f64,
    pub first_time_s: f64,
    pub last_time_s: f64,
}

fn no_lattice() -> Option<LatticeConstants> {
    None
}

/// Time-step and solver statistics as stored.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
pub struct RunStatisticsRecord {
    pub dt_min_s: f64,
    pub dt_max_s: f64,
    pub dt_mean_s: f64,
    pub dt_limits: std::collections::BTreeMap<String, u64>,
    pub viscous_iterations_total: u64,
    pub viscous_iterations_max: u32,
    pub viscous_substeps_total: u64,
    pub neighbour_rebuilds: u64,
    #[serde(default)]
    pub neighbour_builds: u64,
    #[serde(default)]
    pub reorders: u64,
    pub mean_neighbours: f64,
    pub wall_collisions: u64,
}

impl From<&RunStatistics> for RunStatisticsRecord {
    fn from(s: &RunStatistics) -> Self {
        Self {
            dt_min_s: if s.steps > 0 { s.dt_min_s } else { 0.0 },
            dt_max_s: s.dt_max_s,
            dt_mean_s: s.dt_mean_s,
            dt_limits: s.dt_limits.clone(),
            viscous_iterations_total: s.viscous_iterations_total,
            viscous_iterations_max: s.viscous_iterations_max,
            viscous_substeps_total: s.viscous_substeps_total,
            neighbour_rebuilds: s.neighbour_rebuilds,
            neighbour_builds: s.neighbour_builds,
            reorders: s.reorders,
            mean_neighbours: s.mean_neighbours,
            wall_collisions: s.wall_collisions,
        }
    }
}
