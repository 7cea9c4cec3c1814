//! Pressure gradient of the corrector (Eqs. 5, 8): the Koshizuka–Oka form with
//! p̂_i = min over the neighbourhood (always repulsive, so particles do not cluster), the
//! symmetric (p_i + p_j) form, or the min-pressure form with its linear part corrected
//! to first-order consistency (exact for a linear pressure field on any arrangement).

use super::StageContext;
use super::moment::corrected;
use crate::neighbours::CHUNK;
use crate::pairs::for_each_gradient_pair;
use crate::scene::PressureGradient;
use rayon::prelude::*;

/// u ← u − Δt ∇p / ρ for material particles `0..velocity.len()`.
pub fn correct_velocity(
    ctx: &StageContext,
    form: PressureGradient,
    position: &[[f64; 2]],
    pressure: &[f64],
    dt_over_density: f64,
    velocity: &mut [[f64; 2]],
) {
    let re = ctx.support_radius();
    let gradient_coefficient = ctx.lattice.gradient_coefficient();
    let coef = gradient_coefficient * dt_over_density;
    let with_moment = form == PressureGradient::Corrected;
    velocity.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, u) in chunk.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let pi = position[i];
            // One pass: Σ p_j w r/r², Σ w r/r², Σ w r⊗r/r² and the neighbourhood's minimum.
            let mut weighted = [0.0; 2];
            let mut direction = [0.0; 2];
            let mut moment = [0.0; 3];
            let mut min_pressure = pressure[i];
            for_each_gradient_pair(ctx.space, position, pi, ctx.neighbours.neighbours(i), re, |p| {
                // Entries beyond re have w = 0: they add exact zeros and are not in the
                // neighbourhood whose minimum is taken.
                let pj = pressure[p.j];
                if p.w > 0.0 {
                    min_pressure = min_pressure.min(pj);
                }
                let (s, d) = (p.w_over_r2, p.d);
                weighted[0] += s * pj * d[0];
                weighted[1] += s * pj * d[1];
                direction[0] += s * d[0];
                direction[1] += s * d[1];
                if with_moment {
                    moment[0] += s * d[0] * d[0];
                    moment[1] += s * d[0] * d[1];
                    moment[2] += s * d[1] * d[1];
                }
            });
            let g = match form {
                PressureGradient::MinPressure => {
                    [weighted[0] - min_pressure * direction[0], weighted[1] - min_pressure * direction[1]]
                }
                PressureGradient::Symmetric => {
                    [weighted[0] + pressure[i] * direction[0], weighted[1] + pressure[i] * direction[1]]
                }
                PressureGradient::Corrected => {
                    let p = pressure[i];
                    let linear = [weighted[0] - p * direction[0], weighted[1] - p * direction[1]];
                    let linear = corrected(linear, moment, gradient_coefficient);
                    let repulsive = p - min_pressure;
                    [linear[0] + repulsive * direction[0], linear[1] + repulsive * direction[1]]
                }
            };
            u[0] -= coef * g[0];
            u[1] -= coef * g[1];
        }
    });
}
