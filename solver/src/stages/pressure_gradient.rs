//! Pressure gradient of the corrector (Eqs. 5, 8): the Koshizuka–Oka form with
//! p̂_i = min over the neighbourhood (always repulsive, so particles do not cluster), the
//! symmetric (p_i + p_j) form, or the min-pressure form with its linear part corrected
//! to first-order consistency (exact for a linear pressure field on any arrangement);
//! optionally fused with the explicit viscous term (`explicit_corrector`) in one pass.

use super::StageContext;
use super::moment::corrected;
use crate::neighbours::CHUNK;
use crate::pairs::for_each_gradient_pair;
use crate::scene::{PressureGradient, ViscosityMean};
use crate::stages::viscous::pair_viscosity;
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

/// The explicit viscous term evaluated in the corrector's pass (`explicit_corrector`):
/// scale Σ_j η_ij w_ij (ũ_j − ũ_i), solids at their no-slip velocity with η_i.
pub struct FusedViscous<'a> {
    pub viscosity: &'a [f64],
    pub mean: ViscosityMean,
    /// Every η_ij is η_i (a Newtonian fluid): the neighbours' η are not read.
    pub uniform: bool,
    /// Δt/ρ · 2D/(λ n0), m³ s/kg.
    pub scale: f64,
    pub solid_velocity: &'a [[f64; 2]],
}

/// out_i = ũ_i + viscous term − Δt ∇p_i / ρ in one neighbour pass at r*, reading ũ
/// (`source`, the material particles' gravity-predicted velocities).
#[allow(clippy::too_many_arguments)]
pub fn correct_velocity_with_viscous(
    ctx: &StageContext,
    form: PressureGradient,
    position: &[[f64; 2]],
    pressure: &[f64],
    dt_over_density: f64,
    viscous: &FusedViscous,
    source: &[[f64; 2]],
    out: &mut [[f64; 2]],
) {
    if viscous.uniform {
        fused::<true>(ctx, form, position, pressure, dt_over_density, viscous, source, out)
    } else {
        fused::<false>(ctx, form, position, pressure, dt_over_density, viscous, source, out)
    }
}

#[allow(clippy::too_many_arguments)]
fn fused<const UNIFORM: bool>(
    ctx: &StageContext,
    form: PressureGradient,
    position: &[[f64; 2]],
    pressure: &[f64],
    dt_over_density: f64,
    viscous: &FusedViscous,
    source: &[[f64; 2]],
    out: &mut [[f64; 2]],
) {
    let re = ctx.support_radius();
    let gradient_coefficient = ctx.lattice.gradient_coefficient();
    let coef = gradient_coefficient * dt_over_density;
    let with_moment = form == PressureGradient::Corrected;
    let material = source.len();
    let (eta, mean, solid) = (viscous.viscosity, viscous.mean, viscous.solid_velocity);
    out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, u) in chunk.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let (pi, ui, eta_i) = (position[i], source[i], eta[i]);
            let mut weighted = [0.0; 2];
            let mut direction = [0.0; 2];
            let mut moment = [0.0; 3];
            let mut lap = [0.0; 2];
            let mut min_pressure = pressure[i];
            for_each_gradient_pair(ctx.space, position, pi, ctx.neighbours.neighbours(i), re, |p| {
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
                // As the `explicit` update: a no-slip wall carries the material's own
                // stress; entries beyond re have w = 0 and add exact zeros.
                let uj = if p.j < material { source[p.j] } else { solid[p.j] };
                let a = if UNIFORM {
                    p.w
                } else {
                    let e = if p.j < material { pair_viscosity(mean, eta_i, eta[p.j]) } else { eta_i };
                    e * p.w
                };
                lap[0] += a * (uj[0] - ui[0]);
                lap[1] += a * (uj[1] - ui[1]);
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
            let visc = if UNIFORM { viscous.scale * eta_i } else { viscous.scale };
            *u = [ui[0] + visc * lap[0] - coef * g[0], ui[1] + visc * lap[1] - coef * g[1]];
        }
    });
}
