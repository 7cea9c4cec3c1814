//! Pressure gradient of the corrector (Eqs. 5, 8): the Koshizuka–Oka form with
//! p̂_i = min over the neighbourhood (always repulsive, so particles do not cluster); the
//! symmetric (p_i + p_j) form, alone, with its linear part corrected by the moment matrix
//! the surface fill's columns complete, or with those columns also summed as ghost
//! particles at the hydrostatic pressure continued across the surface; or the
//! min-pressure form with its linear part corrected to first-order consistency (exact for
//! a linear pressure field on any arrangement). Optionally fused with the explicit
//! viscous term (`explicit_corrector`) in one pass.

use super::StageContext;
use super::moment::{corrected, try_corrected};
use super::surface_fill::{Column, for_each_fill_point};
use crate::neighbours::CHUNK;
use crate::pairs::{Pair, for_each_gradient_pair};
use crate::scene::{PressureGradient, ViscosityMean};
use crate::stages::viscous::pair_viscosity;
use rayon::prelude::*;

/// Smallest eigenvalue of the moment matrix down to which the `consistent` form is
/// corrected (a particle on a flat free surface has 0.5, a block's corner 0.25).
pub const CONSISTENT_MIN_EIGENVALUE: f64 = 0.2;

/// The surface fill's columns as the gradient reads them.
pub struct Fill<'a> {
    pub columns: &'a [Column],
    /// −ρ g (Pa/m): the hydrostatic pressure's growth per metre of depth is its
    /// component along the outward normal (`symmetric_ghost`'s ghost pressures).
    pub weight_pa_m: [f64; 2],
    /// K / (ρ c0²), 1/Pa: the linear part is scaled by 1 − this × p_i
    /// (`numerics.compression_correction`; 0 without it).
    pub compression_gain_per_pa: f64,
    /// `symmetric_ghost` only: at the particles that own a column the particle's own
    /// pressure enters the gradient along the surface alone, in the linear part's
    /// −p_i Σ w r/r² as in the repulsive part (`numerics.surface_repulsion`).
    pub tangential_surface_repulsion: bool,
}

/// u ← u − Δt ∇p / ρ for material particles `0..velocity.len()`.
pub fn correct_velocity(
    ctx: &StageContext,
    form: PressureGradient,
    position: &[[f64; 2]],
    pressure: &[f64],
    dt_over_density: f64,
    surface: Option<&[[f64; 2]]>,
    fill: Option<&Fill>,
    memory: Option<&mut [[f64; 2]]>,
    velocity: &mut [[f64; 2]],
) {
    let kernel = ctx.kernel();
    let gradient_coefficient = ctx.lattice.gradient_coefficient();
    let coef = gradient_coefficient * dt_over_density;
    let with_moment = form.reads_moment();
    let material = velocity.len();
    let memory = memory_chunks(memory, material);
    velocity.par_chunks_mut(CHUNK).zip(memory).enumerate().for_each(|(c, (chunk, mut memory))| {
        for (k, u) in chunk.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let pi = position[i];
            let reference = memory.as_deref().map(|m| m[k]);
            let mut sums = GradientSums::new(pressure[i], reference);
            for_each_gradient_pair(ctx.space, position, pi, ctx.neighbours.neighbours(i), kernel, |p| {
                sums.add(&p, pressure[p.j], with_moment);
            });
            if let Some(points) = surface {
                sums.add_surface_points(ctx, points, i, pi, material);
            }
            if let Some(fill) = fill {
                sums.add_fill(ctx, fill, position, i, form);
            }
            let gain = fill.map_or(0.0, |f| f.compression_gain_per_pa);
            let g = sums.gradient(form, pressure[i], gradient_coefficient, gain);
            if let Some(m) = memory.as_deref_mut() {
                m[k] = sums.consistent_gradient(pressure[i], gradient_coefficient);
            }
            u[0] -= coef * g[0];
            u[1] -= coef * g[1];
        }
    });
}

/// The gradient memory of the `consistent` form split into the velocity's chunks (None
/// for every chunk where there is none).
fn memory_chunks(memory: Option<&mut [[f64; 2]]>, len: usize) -> Vec<Option<&mut [[f64; 2]]>> {
    match memory {
        Some(m) => m[..len].chunks_mut(CHUNK).map(Some).collect(),
        None => (0..len.div_ceil(CHUNK)).map(|_| None).collect(),
    }
}

/// One particle's sums of the pass: Σ p_j w r/r², Σ w r/r², Σ w r⊗r/r² (corrected form
/// only) and the neighbourhood's minimum pressure (for the `consistent` form, the
/// minimum of p_j − ∇p·r_ij with the particle's last gradient ∇p: what is left of the
/// neighbours' pressure once its linear part is taken out).
struct GradientSums {
    weighted: [f64; 2],
    direction: [f64; 2],
    moment: [f64; 3],
    min_pressure: f64,
    reference: Option<[f64; 2]>,
    /// The outward normal along which the particle's own pressure is not read (a surface
    /// particle with `tangential_surface_repulsion`), else None.
    dropped_normal: Option<[f64; 2]>,
}

impl GradientSums {
    #[inline(always)]
    fn new(own_pressure: f64, reference: Option<[f64; 2]>) -> Self {
        Self {
            weighted: [0.0; 2],
            direction: [0.0; 2],
            moment: [0.0; 3],
            min_pressure: own_pressure,
            reference,
            dropped_normal: None,
        }
    }

    /// Adds the surface points (p = 0) of particle i and of its material neighbours
    /// (`surface_points.rs`) that lie within re.
    #[inline(never)]
    fn add_surface_points(&mut self, ctx: &StageContext, points: &[[f64; 2]], i: usize, pi: [f64; 2], material: usize) {
        let kernel = ctx.kernel();
        let mut add = |v: [f64; 2]| {
            if v[0].is_nan() {
                return;
            }
            let d = ctx.space.delta(pi, v);
            let r2 = d[0] * d[0] + d[1] * d[1];
            let w = kernel.weight(r2.sqrt());
            if w > 0.0 {
                let s = w / r2;
                self.direction[0] += s * d[0];
                self.direction[1] += s * d[1];
                self.moment[0] += s * d[0] * d[0];
                self.moment[1] += s * d[0] * d[1];
                self.moment[2] += s * d[1] * d[1];
                let residual = self.reference.map_or(0.0, |g| -(g[0] * d[0] + g[1] * d[1]));
                self.min_pressure = self.min_pressure.min(residual);
            }
        };
        add(points[i]);
        for &j in ctx.neighbours.neighbours(i) {
            if (j as usize) < material {
                add(points[j as usize]);
            }
        }
    }

    /// Adds the points of the columns of particle i and of its material neighbours within
    /// re (`surface_fill::for_each_fill_point`): to the moment matrix alone for
    /// `symmetric_filled` (the filled matrix it corrects by); for `symmetric_ghost` to every
    /// sum, as ghost particles at the hydrostatic pressure that helper continues across the
    /// surface. The ghost pressures are set by geometry alone: an owner's pressure noise
    /// does not reach them.
    #[inline(never)]
    fn add_fill(&mut self, ctx: &StageContext, fill: &Fill, position: &[[f64; 2]], i: usize, form: PressureGradient) {
        let kernel = ctx.kernel();
        let ghosts = form == PressureGradient::SymmetricGhost;
        if ghosts && fill.tangential_surface_repulsion && fill.columns[i].count > 0 {
            self.dropped_normal = Some(fill.columns[i].normal);
        }
        for_each_fill_point(ctx, position, fill.columns, fill.weight_pa_m, i, |v, ghost| {
            let r2 = v[0] * v[0] + v[1] * v[1];
            let w = kernel.weight(r2.sqrt());
            if w > 0.0 {
                let s = w / r2;
                self.moment[0] += s * v[0] * v[0];
                self.moment[1] += s * v[0] * v[1];
                self.moment[2] += s * v[1] * v[1];
                if ghosts {
                    self.weighted[0] += s * ghost * v[0];
                    self.weighted[1] += s * ghost * v[1];
                    self.direction[0] += s * v[0];
                    self.direction[1] += s * v[1];
                }
            }
        });
    }

    /// Σ w r/r² as the filled forms multiply the particle's own pressure by it: without
    /// its component along `dropped_normal` where there is one.
    #[inline(always)]
    fn surface_direction(&self) -> [f64; 2] {
        let d = self.direction;
        match self.dropped_normal {
            Some(n) => {
                let along = d[0] * n[0] + d[1] * n[1];
                [d[0] - along * n[0], d[1] - along * n[1]]
            }
            None => d,
        }
    }

    /// ∇p (Pa/m) of the `consistent` form's linear part, the memory of the next step.
    #[inline(always)]
    fn consistent_gradient(&self, own_pressure: f64, gradient_coefficient: f64) -> [f64; 2] {
        let (w, d, p) = (self.weighted, self.direction, own_pressure);
        let linear = [w[0] - p * d[0], w[1] - p * d[1]];
        try_corrected(linear, self.moment, gradient_coefficient, CONSISTENT_MIN_EIGENVALUE)
            .map_or([0.0; 2], |g| [g[0] * gradient_coefficient, g[1] * gradient_coefficient])
    }

    #[inline(always)]
    fn add(&mut self, p: &Pair, pj: f64, with_moment: bool) {
        // Entries beyond re have w = 0: they add exact zeros and are not in the
        // neighbourhood whose minimum is taken.
        if p.w > 0.0 {
            let residual = match self.reference {
                Some(g) => pj - (g[0] * p.d[0] + g[1] * p.d[1]),
                None => pj,
            };
            self.min_pressure = self.min_pressure.min(residual);
        }
        let (s, d) = (p.w_over_r2, p.d);
        self.weighted[0] += s * pj * d[0];
        self.weighted[1] += s * pj * d[1];
        self.direction[0] += s * d[0];
        self.direction[1] += s * d[1];
        if with_moment {
            self.moment[0] += s * d[0] * d[0];
            self.moment[1] += s * d[0] * d[1];
            self.moment[2] += s * d[1] * d[1];
        }
    }

    /// The gradient sum of the given form (without the coefficient D/n0 of Eq. 8).
    #[inline(always)]
    fn gradient(&self, form: PressureGradient, own_pressure: f64, gradient_coefficient: f64, gain: f64) -> [f64; 2] {
        let (w, d, min) = (self.weighted, self.direction, self.min_pressure);
        match form {
            PressureGradient::MinPressure => [w[0] - min * d[0], w[1] - min * d[1]],
            PressureGradient::Symmetric => [w[0] + own_pressure * d[0], w[1] + own_pressure * d[1]],
            PressureGradient::SymmetricFilled | PressureGradient::SymmetricGhost => {
                let p = own_pressure;
                // Both parts read the particle's own pressure through Σ w r/r²; at a
                // surface particle with `tangential_surface_repulsion` only along the
                // surface, so along the normal the neighbours' pressures alone hold it.
                let ds = self.surface_direction();
                let linear = [w[0] - p * ds[0], w[1] - p * ds[1]];
                match try_corrected(linear, self.moment, gradient_coefficient, CONSISTENT_MIN_EIGENVALUE) {
                    Some(g) => {
                        // The compression correction: 1 − K ε_i (1 without it).
                        let s = 1.0 - gain * p;
                        [s * g[0] + 2.0 * p * ds[0], s * g[1] + 2.0 * p * ds[1]]
                    }
                    None => [w[0] + p * d[0], w[1] + p * d[1]],
                }
            }
            PressureGradient::Corrected => {
                let p = own_pressure;
                let linear = corrected([w[0] - p * d[0], w[1] - p * d[1]], self.moment, gradient_coefficient);
                let repulsive = p - min;
                [linear[0] + repulsive * d[0], linear[1] + repulsive * d[1]]
            }
            PressureGradient::Consistent => {
                // Exact for a linear pressure field wherever M can be inverted, surface
                // particles included, plus the repulsive part of the pressure left once
                // the linear part (the last step's gradient) is taken out: zero in a
                // linear field, so a layer at rest stays exact, and pushing apart any
                // particles that close in. The min-pressure form where M cannot be
                // inverted (a particle that has lost its neighbourhood).
                let p = own_pressure;
                let linear = [w[0] - p * d[0], w[1] - p * d[1]];
                let repulsive = p - min;
                match try_corrected(linear, self.moment, gradient_coefficient, CONSISTENT_MIN_EIGENVALUE) {
                    Some(g) => [g[0] + repulsive * d[0], g[1] + repulsive * d[1]],
                    None => [w[0] - min * d[0], w[1] - min * d[1]],
                }
            }
        }
    }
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
    surface: Option<&[[f64; 2]]>,
    fill: Option<&Fill>,
    memory: Option<&mut [[f64; 2]]>,
    out: &mut [[f64; 2]],
) {
    if viscous.uniform {
        fused::<true>(ctx, form, position, pressure, dt_over_density, viscous, source, surface, fill, memory, out)
    } else {
        fused::<false>(ctx, form, position, pressure, dt_over_density, viscous, source, surface, fill, memory, out)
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
    surface: Option<&[[f64; 2]]>,
    fill: Option<&Fill>,
    memory: Option<&mut [[f64; 2]]>,
    out: &mut [[f64; 2]],
) {
    let kernel = ctx.kernel();
    let gradient_coefficient = ctx.lattice.gradient_coefficient();
    let coef = gradient_coefficient * dt_over_density;
    let with_moment = form.reads_moment();
    let material = source.len();
    let (eta, mean, solid) = (viscous.viscosity, viscous.mean, viscous.solid_velocity);
    let memory = memory_chunks(memory, out.len());
    out.par_chunks_mut(CHUNK).zip(memory).enumerate().for_each(|(c, (chunk, mut memory))| {
        for (k, u) in chunk.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let (pi, ui, eta_i) = (position[i], source[i], eta[i]);
            let mut sums = GradientSums::new(pressure[i], memory.as_deref().map(|m| m[k]));
            let mut lap = [0.0; 2];
            for_each_gradient_pair(ctx.space, position, pi, ctx.neighbours.neighbours(i), kernel, |p| {
                sums.add(&p, pressure[p.j], with_moment);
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
            if let Some(points) = surface {
                sums.add_surface_points(ctx, points, i, pi, material);
            }
            if let Some(fill) = fill {
                sums.add_fill(ctx, fill, position, i, form);
            }
            let gain = fill.map_or(0.0, |f| f.compression_gain_per_pa);
            let g = sums.gradient(form, pressure[i], gradient_coefficient, gain);
            if let Some(m) = memory.as_deref_mut() {
                m[k] = sums.consistent_gradient(pressure[i], gradient_coefficient);
            }
            let visc = if UNIFORM { viscous.scale * eta_i } else { viscous.scale };
            *u = [ui[0] + visc * lap[0] - coef * g[0], ui[1] + visc * lap[1] - coef * g[1]];
        }
    });
}
