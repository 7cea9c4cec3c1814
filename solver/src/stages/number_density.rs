//! Particle number density n_i = Σ_j w(r_ij) (Eq. 10) at the predicted positions.

use super::StageContext;
use crate::kernel::weight;
use crate::neighbours::CHUNK;
use rayon::prelude::*;

/// Writes n* of particles `0..out.len()` from `position`.
pub fn number_density(ctx: &StageContext, position: &[[f64; 2]], out: &mut [f64]) {
    let re = ctx.support_radius();
    out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, slot) in chunk.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let pi = position[i];
            let mut n = 0.0;
            for &j in ctx.neighbours.neighbours(i) {
                let d = ctx.space.delta(pi, position[j as usize]);
                n += weight((d[0] * d[0] + d[1] * d[1]).sqrt(), re);
            }
            *slot = n;
        }
    });
}
