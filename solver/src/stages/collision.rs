//! Particle collision (Koshizuka's MPS collision model, the `collision` step of
//! MPS-Basic): a pair closer than a collision distance whose particles still approach
//! each other loses the approaching part of its relative velocity, (1 + e)/2 of it to
//! each particle (equal masses; solid particles count as partners at rest). It keeps
//! particles from clustering into the pressure spikes that eject them.

use super::StageContext;
use crate::neighbours::CHUNK;
use rayon::prelude::*;

/// Applies collisions to the predicted velocities and positions of material particles
/// `0..velocity.len()` (`position` holds every particle; Jacobi form: every particle reads its partners' velocities from
/// before the stage, so the result does not depend on order or thread count).
/// Returns the number of colliding pairs seen (each counted from both sides).
pub fn collide(
    ctx: &StageContext,
    collision_distance_m: f64,
    restitution: f64,
    dt_s: f64,
    velocity: &mut [[f64; 2]],
    position: &mut [[f64; 2]],
) -> usize {
    let material = velocity.len();
    let before = velocity.to_vec();
    let r2_limit = collision_distance_m * collision_distance_m;
    let share = 0.5 * (1.0 + restitution);
    let pos: &[[f64; 2]] = position;
    let changes: Vec<([f64; 2], usize)> = (0..material.div_ceil(CHUNK))
        .into_par_iter()
        .flat_map_iter(|c| {
            let before = &before;
            (c * CHUNK..((c + 1) * CHUNK).min(material)).map(move |i| {
                let ui = before[i];
                let mut du = [0.0; 2];
                let mut hits = 0;
                for &j in ctx.neighbours.neighbours(i) {
                    let j = j as usize;
                    let d = ctx.space.delta(pos[i], pos[j]);
                    let r2 = d[0] * d[0] + d[1] * d[1];
                    if r2 >= r2_limit || r2 == 0.0 {
                        continue;
                    }
                    let uj = if j < material { before[j] } else { [0.0; 2] };
                    let r = r2.sqrt();
                    let n = [d[0] / r, d[1] / r];
                    let approach = (ui[0] - uj[0]) * n[0] + (ui[1] - uj[1]) * n[1];
                    if approach > 0.0 {
                        du[0] -= share * approach * n[0];
                        du[1] -= share * approach * n[1];
                        hits += 1;
                    }
                }
                (du, hits)
            })
        })
        .collect();
    let mut pairs = 0;
    for (i, (du, hits)) in changes.into_iter().enumerate() {
        velocity[i][0] += du[0];
        velocity[i][1] += du[1];
        position[i][0] += du[0] * dt_s;
        position[i][1] += du[1] * dt_s;
        pairs += hits;
    }
    pairs
}
