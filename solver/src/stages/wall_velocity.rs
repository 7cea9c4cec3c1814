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
//!
//! With `linear` (`numerics.wall_mirror`) the mirrored part is continued linearly through
//! the wall instead of copied to every solid: the surface lies l/2 above the wall
//! particle (the lattice puts it there), the material's Shepard mean ū stands at the height
//! s̄ of its weighted centroid above the surface, and a solid at depth s under the surface
//! takes −ū s / s̄, so a linear shear is read exactly in every material row.

use super::StageContext;
use crate::kernel::Kernel;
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
    linear: bool,
    wall_velocity: Option<&[[f64; 2]]>,
    solid_velocity: &mut Vec<[f64; 2]>,
) {
    let kernel = ctx.kernel();
    solid_velocity.resize(position.len(), [0.0; 2]);
    solid_velocity[..material].copy_from_slice(&velocity[..material]);
    if linear {
        let sources = Sources { position, velocity, material, owners, mirror, wall_velocity };
        linear_mirror(ctx, &sources, tangential_only, solid_velocity);
        return;
    }
    solid_velocity[material..owners].par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, out) in chunk.iter_mut().enumerate() {
            let i = material + c * CHUNK + k;
            let (sum, wsum, towards) = material_sums(ctx, position, velocity, material, i, kernel);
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

/// Kernel-weighted sums over the material neighbours of solid `i`: Σ w u, Σ w and
/// Σ w (x_j − x_i).
#[inline]
fn material_sums(
    ctx: &StageContext,
    position: &[[f64; 2]],
    velocity: &[[f64; 2]],
    material: usize,
    i: usize,
    kernel: Kernel,
) -> ([f64; 2], f64, [f64; 2]) {
    let (mut sum, mut wsum, mut towards) = ([0.0; 2], 0.0, [0.0; 2]);
    for &j in ctx.neighbours.neighbours(i) {
        let j = j as usize;
        if j >= material {
            continue;
        }
        let d = ctx.space.delta(position[i], position[j]);
        let w = kernel.weight((d[0] * d[0] + d[1] * d[1]).sqrt());
        sum[0] += w * velocity[j][0];
        sum[1] += w * velocity[j][1];
        wsum += w;
        towards[0] += w * d[0];
        towards[1] += w * d[1];
    }
    (sum, wsum, towards)
}

/// A wall particle's mirror, split for its ghosts: the part continued linearly through the
/// wall (at the wall particle's depth l/2), the part every solid of it copies, and the
/// wall's normal into the material.
#[derive(Clone, Copy, Default)]
struct LinearMirror {
    continued: [f64; 2],
    copied: [f64; 2],
    normal: [f64; 2],
}

/// The height of the material's centroid above the surface is never taken under this
/// fraction of the wall particle's depth: a wall particle whose material stands at its own
/// depth or lower (a corner, a wall seen edge-on) then mirrors at most twice ū.
const LEAST_CENTROID_HEIGHT: f64 = 0.5;

/// What the linear mirror reads: positions and velocities (indexed like `position`), the
/// material count, the end of the wall particles, each ghost's wall particle, and the
/// solids' own velocity where walls move.
struct Sources<'a> {
    position: &'a [[f64; 2]],
    velocity: &'a [[f64; 2]],
    material: usize,
    owners: usize,
    mirror: &'a [u32],
    wall_velocity: Option<&'a [[f64; 2]]>,
}

/// `mirror_velocity` with the profile continued linearly through the wall.
fn linear_mirror(ctx: &StageContext, sources: &Sources, tangential_only: bool, solid_velocity: &mut [[f64; 2]]) {
    let Sources { position, velocity, material, owners, mirror, wall_velocity } = *sources;
    let kernel = ctx.kernel();
    let depth = 0.5 * ctx.lattice.spacing_m;
    let mut parts = vec![LinearMirror::default(); owners - material];
    parts.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, out) in chunk.iter_mut().enumerate() {
            let i = material + c * CHUNK + k;
            let (sum, wsum, towards) = material_sums(ctx, position, velocity, material, i, kernel);
            let length = towards[0].hypot(towards[1]);
            let own = wall_velocity.map_or([0.0; 2], |w| w[i]);
            if wsum == 0.0 || length == 0.0 {
                *out = LinearMirror { copied: own, ..Default::default() };
                continue;
            }
            let n = [towards[0] / length, towards[1] / length];
            let mean = [sum[0] / wsum - own[0], sum[1] / wsum - own[1]];
            // ū stands at the centroid, (Σ w d · n)/Σ w from the wall particle, that is
            // s̄ = that − l/2 above the surface; the wall particle is l/2 under it.
            let centroid = (length / wsum - depth).max(LEAST_CENTROID_HEIGHT * depth);
            let scale = depth / centroid;
            let un = if tangential_only { mean[0] * n[0] + mean[1] * n[1] } else { 0.0 };
            let tangential = [mean[0] - un * n[0], mean[1] - un * n[1]];
            *out = LinearMirror {
                continued: [-tangential[0] * scale, -tangential[1] * scale],
                copied: [un * n[0] + own[0], un * n[1] + own[1]],
                normal: n,
            };
        }
    });
    for i in material..owners {
        let m = parts[i - material];
        solid_velocity[i] = [m.continued[0] + m.copied[0], m.continued[1] + m.copied[1]];
    }
    for g in owners..position.len() {
        let w = mirror[g] as usize;
        let m = parts[w - material];
        // The ghost's depth under the surface: the wall particle's, plus how far the ghost
        // lies behind it along the normal.
        let d = ctx.space.delta(position[g], position[w]);
        let ratio = (depth + d[0] * m.normal[0] + d[1] * m.normal[1]) / depth;
        solid_velocity[g] = [m.continued[0] * ratio + m.copied[0], m.continued[1] * ratio + m.copied[1]];
    }
}
