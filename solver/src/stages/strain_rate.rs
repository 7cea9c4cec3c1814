//! Strain-rate norm |ε| = (½ ε_ij ε_ij)^½ with ε = ∇u + ∇uᵀ (Eq. 17), the velocity
//! gradient from the MPS gradient model (Eq. 8). Solid particles have u = 0 (no-slip).

use super::StageContext;
use crate::kernel::weight;
use crate::neighbours::CHUNK;
use rayon::prelude::*;

/// Writes |ε| of particles `0..out.len()` (material and wall particles), 1/s.
pub fn strain_rate_norm(
    ctx: &StageContext,
    position: &[[f64; 2]],
    velocity: &[[f64; 2]],
    out: &mut [f64],
) {
    let re = ctx.support_radius();
    let coef = ctx.lattice.gradient_coefficient();
    out.par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(c, chunk)| {
            for (k, slot) in chunk.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                let (pi, ui) = (position[i], velocity[i]);
                let mut g = [[0.0f64; 2]; 2];
                for &j in ctx.neighbours.neighbours(i) {
                    let j = j as usize;
                    let d = ctx.space.delta(pi, position[j]);
                    let r2 = d[0] * d[0] + d[1] * d[1];
                    let w = weight(r2.sqrt(), re);
                    if w == 0.0 {
                        continue;
                    }
                    let s = w / r2;
                    let du = [velocity[j][0] - ui[0], velocity[j][1] - ui[1]];
                    for a in 0..2 {
                        for b in 0..2 {
                            g[a][b] += du[a] * d[b] * s;
                        }
                    }
                }
                let (exx, eyy, exy) = (
                    2.0 * coef * g[0][0],
                    2.0 * coef * g[1][1],
                    coef * (g[0][1] + g[1][0]),
                );
                *slot = (0.5 * (exx * exx + eyy * eyy + 2.0 * exy * exy)).sqrt();
            }
        });
}
