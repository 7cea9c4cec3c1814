//! Running statistics of a simulation (time steps, solver effort, extremes) and per-stage
//! wall times, as the manifest reports them.

use serde::Serialize;
use std::collections::BTreeMap;

/// Wall time spent in one stage.
#[derive(Debug, Clone, Default, Serialize)]
pub struct StageTime {
    pub name: String,
    pub seconds: f64,
    pub calls: u64,
}

/// Running statistics of a simulation, for the manifest.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RunStatistics {
    pub steps: u64,
    pub dt_min_s: f64,
    pub dt_max_s: f64,
    pub dt_mean_s: f64,
    /// How many steps each limit bound Δt.
    pub dt_limits: BTreeMap<String, u64>,
    /// Largest interior compression n*/n0 − 1 of material particles seen.
    pub max_compression: f64,
    /// Largest |n*/n0 − 1| of interior (not free-surface) material particles seen.
    pub max_density_deviation: f64,
    pub max_speed_m_s: f64,
    pub viscous_iterations_total: u64,
    pub viscous_iterations_max: u32,
    pub viscous_substeps_total: u64,
    pub viscous_unconverged_steps: u64,
    /// Particles put back on a wall surface by the wall-collision step.
    pub wall_collisions: u64,
    /// Neighbour-list builds (a list is reused while no particle has moved half the skin).
    pub neighbour_builds: u64,
    /// Steps whose predicted motion outgrew the skin, forcing a second neighbour build.
    pub neighbour_rebuilds: u64,
    /// Reorderings of the material particles by cell (`numerics.reorder_interval_steps`).
    pub reorders: u64,
    /// Mean neighbours per particle with a list (material and wall).
    pub mean_neighbours: f64,
    /// Σ over steps of the material particle count.
    pub particle_steps: u64,
}
