//! Particle number density n_i = Σ_j w(r_ij) (Eq. 10) at the predicted positions.

use super::StageContext;
use crate::neighbours::CHUNK;
use crate::pairs::for_each_pair;
use rayon::prelude::*;

/// Writes n* of particles `0..out.len()` from `position`.
pub fn number_density(ctx: &StageContext, position: &[[f64; 2]], out: &mut [f64]) {
    let kernel = ctx.kernel();
    out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, slot) in chunk.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let mut n = 0.0;
            for_each_pair(ctx.space, position, position[i], ctx.neighbours.neighbours(i), kernel, |p| n += p.w);
            *slot = n;
        }
    });
}
