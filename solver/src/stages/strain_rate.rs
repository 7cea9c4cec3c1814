//! Strain-rate norm |ε| = (½ ε_ij ε_ij)^½ with ε = ∇u + ∇uᵀ (Eq. 17), the velocity
//! gradient from the MPS gradient model (Eq. 8). Solid particles have u = 0 (no-slip).
//!
//! Solid particles carry the mirrored no-slip velocity of `wall_velocity` so that the
//! one-sided gradient next to a wall sees the linear profile through the wall.
//!
//! The same neighbour pass also gives the confining pressure the rheology sees: a
//! particle's own pressure, or for a particle at p = 0 (the free surface) the
//! kernel-weighted (Shepard) mean of its neighbourhood, so that the surface layer keeps
//! the confinement of the layer under it instead of an unconfined η = 0. No particle
//! sees less than the overburden at the centre of a surface particle, ρ |g| l / 2: a lone
//! grain resting on the bed carries its own weight, and so keeps its friction. With
//! `numerics.confining_pressure = "neighbourhood_mean"` every particle takes the Shepard
//! mean: the rows of a sheared lattice carry pressures that alternate row by row, and a
//! row at a low pressure cannot carry the shear stress of the rows above once μ(I)
//! saturates at μ_2 (docs/accuracy.md, the steep incline).

use super::StageContext;
use super::moment::corrected;
use crate::neighbours::CHUNK;
use crate::pairs::for_each_gradient_pair;
use crate::scene::StrainRateGradient;
use rayon::prelude::*;

/// Writes |ε| (1/s) and the confining pressure (Pa) of particles `0..out.len()`
/// (material and wall particles), and where asked the kernel weight of each of their list
/// entries (for the viscous build at the same positions).
pub fn strain_rate_norm(
    ctx: &StageContext,
    position: &[[f64; 2]],
    velocity: &[[f64; 2]],
    pressure: &[f64],
    surface_pressure_pa: f64,
    neighbourhood_mean: bool,
    form: StrainRateGradient,
    out: &mut [f64],
    confining_pressure: &mut [f64],
    weights: Option<&mut [f32]>,
) {
    let kernel = ctx.kernel();
    let coef = ctx.lattice.gradient_coefficient();
    let corrected_form = form == StrainRateGradient::Corrected;
    let nl = ctx.neighbours;
    let chunks = out.len().div_ceil(CHUNK);
    let weights: Vec<Option<&mut [f32]>> = match weights {
        Some(w) => nl.entry_chunks_mut(out.len(), w).into_iter().map(Some).collect(),
        None => (0..chunks).map(|_| None).collect(),
    };
    out.par_chunks_mut(CHUNK).zip(confining_pressure.par_chunks_mut(CHUNK)).zip(weights).enumerate().for_each(
        |(c, ((chunk, pbar), mut weights))| {
            let offset = nl.start[c * CHUNK];
            for (k, slot) in chunk.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                let (pi, ui) = (position[i], velocity[i]);
                let mut g = [[0.0f64; 2]; 2];
                let mut moment = [0.0; 3];
                let (mut psum, mut wsum) = (pressure[i], 1.0);
                let row = nl.start[i] - offset;
                for_each_gradient_pair(ctx.space, position, pi, nl.neighbours(i), kernel, |p| {
                    if let Some(w) = weights.as_deref_mut() {
                        w[row + p.entry] = p.w as f32;
                    }
                    // Entries beyond re have w = 0 and add exact zeros.
                    psum += p.w * pressure[p.j];
                    wsum += p.w;
                    let s = p.w_over_r2;
                    let du = [velocity[p.j][0] - ui[0], velocity[p.j][1] - ui[1]];
                    g[0][0] += du[0] * p.d[0] * s;
                    g[0][1] += du[0] * p.d[1] * s;
                    g[1][0] += du[1] * p.d[0] * s;
                    g[1][1] += du[1] * p.d[1] * s;
                    if corrected_form {
                        moment[0] += s * p.d[0] * p.d[0];
                        moment[1] += s * p.d[0] * p.d[1];
                        moment[2] += s * p.d[1] * p.d[1];
                    }
                });
                // Velocity gradient ∇u = coef g, or (coef g) M⁻¹ row by row when corrected.
                let mut grad = [[coef * g[0][0], coef * g[0][1]], [coef * g[1][0], coef * g[1][1]]];
                if corrected_form {
                    grad = [corrected(grad[0], moment, coef), corrected(grad[1], moment, coef)];
                }
                let (exx, eyy, exy) = (2.0 * grad[0][0], 2.0 * grad[1][1], grad[0][1] + grad[1][0]);
                *slot = (0.5 * (exx * exx + eyy * eyy + 2.0 * exy * exy)).sqrt();
                // Confined particles keep their own pressure; those at p = 0 (free surface)
                // take the Shepard mean of their neighbourhood; no particle has less than
                // the weight of half a layer.
                let confining = if pressure[i] > 0.0 && !neighbourhood_mean { pressure[i] } else { psum / wsum };
                pbar[k] = confining.max(surface_pressure_pa);
            }
        },
    );
}
