//! The integration pass: u^{k+1} = u**, r^{k+1} = r^k + u^{k+1} Δt (minimum image along a
//! periodic x), the wall collision, and the step's reductions, in one parallel pass over
//! fixed chunks whose partials are combined in chunk order (the same bits on any number of
//! threads as the separate passes it replaces).

use super::Simulation;
use crate::geometry::Solid;
use crate::neighbours::{CHUNK, ELEMENTWISE_MIN_CHUNKS, Space};
use crate::stages::wall_motion::Pose;
use rayon::prelude::*;

/// What the integration of one step found.
pub struct Integrated {
    /// Largest |u^{k+1} − u^k| / Δt, m/s².
    pub max_acceleration: f64,
    /// Largest |u^{k+1}| after the wall collision, m/s.
    pub max_speed: f64,
    /// Σ ½ m |u^{k+1}|², J/m.
    pub kinetic_energy: f64,
    /// Work of gravity over the step, m Δt Σ g · u^{k+1} (before the wall collision), J/m.
    pub gravity_work: f64,
    /// Particles put back on a wall surface.
    pub wall_collisions: u64,
    /// First particle found deeper than one spacing below a wall surface: (index, wall,
    /// position before correction, depth).
    pub first_crossing: Option<(usize, usize, [f64; 2], f64)>,
}

/// Settings of the pass.
pub struct Integration<'a> {
    pub dt: f64,
    pub gravity: [f64; 2],
    pub mass: f64,
    pub space: Space,
    /// Walls to collide with (None when the scene has none).
    pub solid: Option<&'a Solid>,
    pub active_gates: &'a [bool],
    /// Pose of each wall at t^{k+1} where walls move (the collision is with the moved
    /// wall, and relative to its velocity).
    pub poses: Option<&'a [Option<Pose>]>,
    pub spacing: f64,
}

#[derive(Clone, Copy, Default)]
struct Partial {
    accel: f64,
    speed: f64,
    kinetic: f64,
    work: f64,
    collisions: u64,
    crossing: Option<(usize, usize, [f64; 2], f64)>,
}

/// Advances `velocity` and `position` of the material particles (`new_velocity.len()`).
pub fn integrate(
    settings: &Integration,
    new_velocity: &[[f64; 2]],
    velocity: &mut [[f64; 2]],
    position: &mut [[f64; 2]],
) -> Integrated {
    let s = settings;
    let (dt, g) = (s.dt, s.gravity);
    let material = new_velocity.len();
    let partials: Vec<Partial> = velocity[..material]
        .par_chunks_mut(CHUNK)
        .zip(position[..material].par_chunks_mut(CHUNK))
        .with_min_len(ELEMENTWISE_MIN_CHUNKS)
        .enumerate()
        .map(|(c, (vel, pos))| {
            let mut part = Partial::default();
            let (mut work, mut kinetic) = (0.0, 0.0);
            for k in 0..vel.len() {
                let i = c * CHUNK + k;
                let (old, new) = (vel[k], new_velocity[i]);
                let d = [new[0] - old[0], new[1] - old[1]];
                part.accel = max_keeping_nan(part.accel, (d[0] * d[0] + d[1] * d[1]).sqrt() / dt);
                work += g[0] * new[0] + g[1] * new[1];
                let p = &mut pos[k];
                p[0] += new[0] * dt;
                p[1] += new[1] * dt;
                s.space.wrap(p);
                let mut u = new;
                // Wall collision: a particle that ended below a wall surface (closer than
                // half a spacing to the wall particles) is put back on the surface and
                // loses its velocity into the wall, so no particle passes through a wall.
                if let Some((surface, normal, depth, wall)) =
                    s.solid.and_then(|w| w.push_out_posed(*p, s.active_gates, s.poses))
                {
                    if depth > s.spacing && part.crossing.is_none() {
                        part.crossing = Some((i, wall, *p, depth));
                    }
                    *p = surface;
                    // A moving wall takes the velocity into it relative to its own.
                    let wall_u = s.poses.and_then(|poses| poses[wall]).map(|pose| pose.velocity_at(surface));
                    let rel = wall_u.map_or(u, |w| [u[0] - w[0], u[1] - w[1]]);
                    let un = rel[0] * normal[0] + rel[1] * normal[1];
                    if un < 0.0 {
                        u = [u[0] - un * normal[0], u[1] - un * normal[1]];
                    }
                    part.collisions += 1;
                }
                vel[k] = u;
                let u2 = u[0] * u[0] + u[1] * u[1];
                part.speed = max_keeping_nan(part.speed, u2.sqrt());
                kinetic += u2;
            }
            part.work = work;
            part.kinetic = kinetic;
            part
        })
        .collect();
    let mut out = Integrated {
        max_acceleration: 0.0,
        max_speed: 0.0,
        kinetic_energy: 0.0,
        gravity_work: 0.0,
        wall_collisions: 0,
        first_crossing: None,
    };
    let (mut work, mut kinetic) = (0.0, 0.0);
    for p in &partials {
        out.max_acceleration = max_keeping_nan(out.max_acceleration, p.accel);
        out.max_speed = max_keeping_nan(out.max_speed, p.speed);
        work += p.work;
        kinetic += p.kinetic;
        out.wall_collisions += p.collisions;
        if out.first_crossing.is_none() {
            out.first_crossing = p.crossing;
        }
    }
    out.gravity_work = s.mass * dt * work;
    out.kinetic_energy = 0.5 * s.mass * kinetic;
    out
}

/// The larger of two values, NaN winning (so a non-finite particle shows in the maximum).
#[inline(always)]
fn max_keeping_nan(a: f64, b: f64) -> f64 {
    if b > a || b.is_nan() { b } else { a }
}

impl Simulation {
    /// The integration stage: u^{k+1} = u**, r^{k+1}, the wall collision; advances the
    /// clock and keeps the step's energy and acceleration.
    pub(super) fn integrate(&mut self, dt: f64) -> Integrated {
        let poses = self.moving.as_ref().map(|m| m.poses_at(self.state.time_s + dt));
        let settings = Integration {
            dt,
            gravity: self.gravity.unwrap_or([0.0, 0.0]),
            mass: self.particle_mass_kg_per_m,
            space: self.space,
            solid: (!self.scene.walls.is_empty()).then_some(&self.solid),
            active_gates: &self.active_gates,
            poses: poses.as_deref(),
            spacing: self.lattice.spacing_m,
        };
        let st = &mut self.state;
        let out = integrate(&settings, &self.velocity_star, &mut st.velocity, &mut st.position);
        self.last_crossing = out.first_crossing;
        self.stats.wall_collisions += out.wall_collisions;
        self.last_max_acceleration = out.max_acceleration;
        self.gravity_work_j_per_m += out.gravity_work;
        self.last_kinetic_energy_j_per_m = out.kinetic_energy;
        self.state.time_s += dt;
        self.state.step += 1;
        out
    }
}
