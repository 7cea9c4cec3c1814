//! No-slip wall velocity (Adami, Hu & Adams 2012): each wall particle takes the negative
//! of the Shepard-interpolated velocity of the material around it, so that the velocity
//! profile seen through the wall is mirrored about its surface and vanishes there; ghost
//! particles copy their nearest wall particle (paper §2.2). This velocity is used only
//! inside the strain-rate and viscous operators. A moving wall mirrors the velocity
//! relative to its own, u_s = u_w − (ū − u_w), so the material sticks to the moving wall.
//!
//! With `tangential_only`, only the component along the wall is mirrored and the normal
//! component is the material's own: an incompressible flow has ∂u_n/∂n = 0 at a no-slip
//! wall, so the wall exerts no normal viscous stress (the full mirror makes a wall hold
//! up the layer on it by viscosity, which takes its weight off the bed pressure). The
//! wall's normal is the direction of the material around it, Σ w (x_j − x_w).

use super::StageContext;
use crate::kernel::weight;
use crate::neighbours::CHUNK;
use rayon::prelude::*;

/// Fills `solid_velocity[material..]` from the material velocities; material entries are
/// the velocities themselves. `wall_velocity` (indexed like `position`) gives the solids'
/// own velocity where walls move.
pub fn mirror_velocity(
    ctx: &StageContext,
    position: &[[f64; 2]],
    velocity: &[[f64; 2]],
    material: usize,
    owners: usize,
    mirror: &[u32],
    tangential_only: bool,
    wall_velocity: Option<&[[f64; 2]]>,
    solid_velocity: &mut Vec<[f64; 2]>,
) {
    let re = ctx.support_radius();
    solid_velocity.resize(position.len(), [0.0; 2]);
    solid_velocity[..material].copy_from_slice(&velocity[..material]);
    solid_velocity[material..owners].par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, out) in chunk.iter_mut().enumerate() {
            let i = material + c * CHUNK + k;
            let (mut sum, mut wsum, mut towards) = ([0.0; 2], 0.0, [0.0; 2]);
            for &j in ctx.neighbours.neighbours(i) {
                let j = j as usize;
                if j >= material {
                    continue;
                }
                let d = ctx.space.delta(position[i], position[j]);
                let w = weight((d[0] * d[0] + d[1] * d[1]).sqrt(), re);
                sum[0] += w * velocity[j][0];
                sum[1] += w * velocity[j][1];
                wsum += w;
                towards[0] += w * d[0];
                towards[1] += w * d[1];
            }
            if wsum == 0.0 {
                *out = [0.0; 2];
                continue;
            }
            let mut mean = [sum[0] / wsum, sum[1] / wsum];
            // The wall's own velocity (solids of a static wall are at rest and skip this,
            // keeping the bits of a scene without moving walls).
            let own = wall_velocity.map_or([0.0; 2], |w| w[i]);
            if wall_velocity.is_some() {
                mean = [mean[0] - own[0], mean[1] - own[1]];
            }
            *out = [-mean[0], -mean[1]];
            let length = towards[0].hypot(towards[1]);
            if tangential_only && length > 0.0 {
                let n = [towards[0] / length, towards[1] / length];
                let un = mean[0] * n[0] + mean[1] * n[1];
                // −u_t + u_n n = −u + 2 u_n n.
                *out = [-mean[0] + 2.0 * un * n[0], -mean[1] + 2.0 * un * n[1]];
            }
            if wall_velocity.is_some() {
                *out = [out[0] + own[0], out[1] + own[1]];
            }
        }
    });
    for g in owners..position.len() {
        solid_velocity[g] = solid_velocity[mirror[g] as usize];
    }
}
