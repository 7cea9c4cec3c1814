//! Surface points: a pressure condition at free surfaces that open during a flow. Each
//! material particle of the outer surface layer (kernel sum under 0.8 n0: 0.63 n0 on a
//! flat surface, 0.91 n0 one layer in) places a point half a spacing outside itself along
//! its outward normal, where the pressure is 0. The consistent pressure gradient reads
//! these points as neighbours: a layer at rest is left exact (its linear pressure is 0 at
//! the surface), and a face with pressure behind it, such as the side of a released
//! column, is pushed out instead of holding its pressure (a ghost layer above the surface,
//! in the spirit of the space-potential particles of Tsukamoto et al. 2016).

use super::StageContext;
use crate::kernel::Kernel;
use crate::neighbours::CHUNK;
use rayon::prelude::*;

/// Kernel sum over n0 under which a particle is in the outer surface layer.
pub const OUTER_LAYER_DENSITY_RATIO: f64 = 0.8;

/// A point that is not placed (the particle is not on the outer surface).
pub const NO_POINT: [f64; 2] = [f64::NAN, f64::NAN];

/// Σ_j w_ij r_ij over particle i's neighbours and its length: the neighbours lie inward,
/// so the outward normal of a surface particle is minus this direction.
#[inline]
pub fn towards_neighbours(ctx: &StageContext, position: &[[f64; 2]], i: usize, kernel: Kernel) -> ([f64; 2], f64) {
    let mut towards = [0.0; 2];
    for &j in ctx.neighbours.neighbours(i) {
        let d = ctx.space.delta(position[i], position[j as usize]);
        let w = kernel.weight((d[0] * d[0] + d[1] * d[1]).sqrt());
        towards[0] += w * d[0];
        towards[1] += w * d[1];
    }
    (towards, towards[0].hypot(towards[1]))
}

/// Writes the surface point of each material particle `0..out.len()` (NO_POINT where it
/// has none) from its kernel sum and the positions it was found at.
pub fn place(ctx: &StageContext, position: &[[f64; 2]], kernel_sum: &[f64], out: &mut [[f64; 2]]) {
    let kernel = ctx.kernel();
    let (n0, l) = (ctx.lattice.n0, ctx.lattice.spacing_m);
    out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, point) in chunk.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            *point = NO_POINT;
            if kernel_sum[i] >= OUTER_LAYER_DENSITY_RATIO * n0 {
                continue;
            }
            let (towards, length) = towards_neighbours(ctx, position, i, kernel);
            if length > 0.0 {
                let p = position[i];
                *point = [p[0] - 0.5 * l * towards[0] / length, p[1] - 0.5 * l * towards[1] / length];
            }
        }
    });
}
