//! Cost estimate before running: particle count, Δt, steps, particle-steps, and a wall
//! time predicted from a measured particle-steps/s figure of this machine. The figure
//! comes from a short calibration run of the scene itself (its first steps, outputs off),
//! cached by the caller.

use crate::pipeline::Simulation;
use crate::scene::{Scene, ViscousSolver};
use crate::stages::viscous::{explicit_limit, max_eigenvalue};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// What a run of a scene is expected to cost.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Estimate {
    pub material_particles: usize,
    pub total_particles: usize,
    /// Material particles the inlets emit over the run (not in `total_particles`).
    #[serde(default)]
    pub emitted_particles: u64,
    /// Time step at the start of the run, s.
    pub dt_s: f64,
    /// Which limit sets it.
    pub dt_limit: String,
    pub steps: u64,
    pub particle_steps: u64,
    /// Throughput the prediction uses, particle-steps/s.
    pub particle_steps_per_second: Option<f64>,
    /// Predicted wall time, s (None without a throughput figure).
    pub predicted_wall_s: Option<f64>,
}

/// Estimates the cost of a validated scene; `throughput` (particle-steps/s) turns it into
/// a wall time.
pub fn estimate(scene: &Scene, throughput: Option<f64>) -> Estimate {
    let sim = Simulation::new(scene);
    let l = scene.numerics.particle_spacing_m;
    let (dt, limit) = match scene.numerics.dt_s {
        Some(dt) => (dt, "fixed"),
        None => {
            let acoustic = scene.numerics.courant * l / scene.numerics.sound_speed_m_s;
            let viscous = if matches!(
                scene.numerics.viscous_solver,
                ViscousSolver::Explicit | ViscousSolver::ExplicitCorrector
            ) {
                let eta = scene
                    .mu_i
                    .as_ref()
                    .map(|m| m.eta_max_pa_s)
                    .or(scene.newtonian.as_ref().map(|n| n.viscosity_pa_s))
                    .unwrap_or(0.0);
                explicit_limit(
                    max_eigenvalue(&sim.lattice, scene.numerics.viscous_operator),
                    eta / scene.material.density_kg_m3,
                )
            } else {
                f64::INFINITY
            };
            if viscous < acoustic { (viscous, "viscous") } else { (acoustic, "acoustic") }
        }
    };
    let steps = (scene.time.end_s / dt).ceil() as u64;
    let material = sim.state.material_count;
    let particle_steps = steps.saturating_mul(material as u64);
    Estimate {
        material_particles: material,
        total_particles: sim.state.len(),
        emitted_particles: scene
            .inlets
            .iter()
            .map(|inlet| crate::stages::inflow::emitted_over(inlet, l, scene.time.end_s) as u64)
            .sum(),
        dt_s: dt,
        dt_limit: limit.to_string(),
        steps,
        particle_steps,
        particle_steps_per_second: throughput,
        predicted_wall_s: throughput.map(|t| particle_steps as f64 / t),
    }
}

/// Measures the scene's throughput (particle-steps/s) over `steps` steps on `threads`
/// threads, with no output, after `WARM_UP_STEPS` untimed ones: the first steps from
/// rest pay for one-off allocation and a viscous solve with no history to warm-start
/// from (a cold CG needs several times the iterations of a warm one), which would
/// otherwise be charged to the whole run.
/// Untimed steps before a calibration measures.
pub const WARM_UP_STEPS: u32 = 10;

pub fn calibrate(scene: &Scene, threads: Option<usize>, steps: u32) -> f64 {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build().expect("thread pool");
    pool.install(|| {
        let mut sim = Simulation::new(scene);
        for _ in 0..WARM_UP_STEPS {
            let _ = sim.step(None);
        }
        let start = Instant::now();
        let mut done = 0u64;
        for _ in 0..steps {
            if sim.step(None).is_err() {
                break;
            }
            done += 1;
        }
        let elapsed = start.elapsed().as_secs_f64().max(1e-9);
        (done * sim.state.material_count as u64) as f64 / elapsed
    })
}
