//! No-slip wall velocity (Adami, Hu & Adams 2012): each wall particle takes the negative
//! of the Shepard-interpolated velocity of the material around it, so that the velocity
//! profile seen through the wall is mirrored about its surface and vanishes there; ghost
//! particles copy their nearest wall particle (paper §2.2). Solids never move: this
//! velocity is used only inside the strain-rate and viscous operators.

use super::StageContext;
use crate::kernel::weight;
use crate::neighbours::CHUNK;
use rayon::prelude::*;

/// Fills `solid_velocity[material..]` from the material velocities; material entries are
/// the velocities themselves.
pub fn mirror_velocity(
    ctx: &StageContext,
    position: &[[f64; 2]],
    velocity: &[[f64; 2]],
    material: usize,
    owners: usize,
    mirror: &[u32],
    solid_velocity: &mut Vec<[f64; 2]>,
) {
    let re = ctx.support_radius();
    solid_velocity.resize(position.len(), [0.0; 2]);
    solid_velocity[..material].copy_from_slice(&velocity[..material]);
    solid_velocity[material..owners].par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, out) in chunk.iter_mut().enumerate() {
            let i = material + c * CHUNK + k;
            let (mut sum, mut wsum) = ([0.0; 2], 0.0);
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
            }
            *out = if wsum > 0.0 { [-sum[0] / wsum, -sum[1] / wsum] } else { [0.0; 2] };
        }
    });
    for g in owners..position.len() {
        solid_velocity[g] = solid_velocity[mirror[g] as usize];
    }
}
