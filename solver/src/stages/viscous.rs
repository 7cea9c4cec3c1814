//! The viscous term ∇·τ / ρ of the predictor (Eq. 3) as the Laplacian model (Eq. 9) with
//! a pair viscosity η_ij (arithmetic or harmonic mean of the two particles):
//! (∇·τ)_i = 2D/(λ n0) Σ_j η_ij (u_j − u_i) w_ij, with solid particles at their mirrored
//! no-slip velocity (see `wall_velocity`), taken from the start of the step so that the
//! implicit system stays symmetric positive definite.
//!
//! Three treatments: `implicit` solves (I − Δt/ρ L) u* = ũ by Jacobi-preconditioned
//! conjugate gradients (the system is symmetric positive definite); `substep` splits the
//! explicit update into enough sub-steps to stay under the stability limit; `explicit` is
//! one forward-Euler update (the time step is then bounded by the viscous limit).

// Rows of the compressed neighbour list are walked by entry index, which addresses the
// list and its coefficients together.
#![allow(clippy::needless_range_loop)]

use super::StageContext;
use crate::kernel::weight;
use crate::neighbours::CHUNK;
use crate::reduce;
use crate::scene::{ViscosityMean, ViscousSolver};
use rayon::prelude::*;

/// Safety factor applied to the explicit stability limit Δt < 2 / (ν λ_max).
pub const EXPLICIT_SAFETY: f64 = 0.9;

/// What one viscous update cost.
#[derive(Debug, Clone, Copy, Default)]
pub struct ViscousReport {
    pub iterations: u32,
    pub relative_residual: f64,
    pub substeps: u32,
    pub converged: bool,
}

/// Scratch and settings of the viscous stage.
pub struct Viscous {
    pub treatment: ViscousSolver,
    pub mean: ViscosityMean,
    pub tolerance: f64,
    pub max_iterations: u32,
    coef: Vec<f64>,
    diag: Vec<f64>,
    r: Vec<[f64; 2]>,
    z: Vec<[f64; 2]>,
    p: Vec<[f64; 2]>,
    q: Vec<[f64; 2]>,
    /// u* − ũ of the last implicit solve, the warm start of the next.
    previous_increment: Vec<[f64; 2]>,
}

#[inline]
fn pair_viscosity(mean: ViscosityMean, a: f64, b: f64) -> f64 {
    match mean {
        ViscosityMean::Arithmetic => 0.5 * (a + b),
        ViscosityMean::Harmonic => {
            if a + b > 0.0 {
                2.0 * a * b / (a + b)
            } else {
                0.0
            }
        }
    }
}

/// Largest stable explicit step for kinematic viscosity ν (m²/s).
pub fn explicit_limit(laplacian_max_eigenvalue: f64, kinematic_viscosity: f64) -> f64 {
    if kinematic_viscosity > 0.0 {
        EXPLICIT_SAFETY * 2.0 / (kinematic_viscosity * laplacian_max_eigenvalue)
    } else {
        f64::INFINITY
    }
}

impl Viscous {
    pub fn new(treatment: ViscousSolver, mean: ViscosityMean, tolerance: f64, max_iterations: u32) -> Self {
        Self {
            treatment,
            mean,
            tolerance,
            max_iterations,
            coef: Vec::new(),
            diag: Vec::new(),
            r: Vec::new(),
            z: Vec::new(),
            p: Vec::new(),
            q: Vec::new(),
            previous_increment: Vec::new(),
        }
    }

    /// a_ij = scale η_ij w_ij for the rows of material particles; diag_i = Σ_j a_ij.
    fn build(&mut self, ctx: &StageContext, position: &[[f64; 2]], viscosity: &[f64], material: usize, scale: f64) {
        let re = ctx.support_radius();
        let nl = ctx.neighbours;
        let entries = nl.start[material];
        self.coef.resize(entries, 0.0);
        self.diag.resize(material, 0.0);
        let mean = self.mean;
        // Split the coefficient array into the entry ranges of each chunk of rows, so that
        // every task writes only its own rows.
        let mut pieces: Vec<&mut [f64]> = Vec::with_capacity(material.div_ceil(CHUNK));
        let mut rest: &mut [f64] = &mut self.coef;
        for c in 0..material.div_ceil(CHUNK) {
            let rows = c * CHUNK..((c + 1) * CHUNK).min(material);
            let (head, tail) = rest.split_at_mut(nl.start[rows.end] - nl.start[rows.start]);
            pieces.push(head);
            rest = tail;
        }
        self.diag.par_chunks_mut(CHUNK).zip(pieces).enumerate().for_each(|(c, (chunk, coef))| {
            let offset = nl.start[c * CHUNK];
            for (k, d) in chunk.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                let mut sum = 0.0;
                for e in nl.start[i]..nl.start[i + 1] {
                    let j = nl.index[e] as usize;
                    let dv = ctx.space.delta(position[i], position[j]);
                    let w = weight((dv[0] * dv[0] + dv[1] * dv[1]).sqrt(), re);
                    // A no-slip wall carries the material's own stress: solid neighbours
                    // (j >= material) use the material particle's viscosity.
                    let eta =
                        if j < material { pair_viscosity(mean, viscosity[i], viscosity[j]) } else { viscosity[i] };
                    let a = scale * eta * w;
                    coef[e - offset] = a;
                    sum += a;
                }
                *d = sum;
            }
        });
    }

    /// y = A x over material rows: y_i = (1 + diag_i) x_i − Σ_{j material} a_ij x_j.
    fn apply(&self, nl: &crate::neighbours::NeighbourList, material: usize, x: &[[f64; 2]], y: &mut [[f64; 2]]) {
        let coef = &self.coef;
        let diag = &self.diag;
        y.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
            for (k, out) in chunk.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                let mut s = [(1.0 + diag[i]) * x[i][0], (1.0 + diag[i]) * x[i][1]];
                for e in nl.start[i]..nl.start[i + 1] {
                    let j = nl.index[e] as usize;
                    if j < material {
                        s[0] -= coef[e] * x[j][0];
                        s[1] -= coef[e] * x[j][1];
                    }
                }
                *out = s;
            }
        });
    }

    /// Advances `velocity[..material]` (holding ũ = u + g Δt on entry) by the viscous term.
    pub fn advance(
        &mut self,
        ctx: &StageContext,
        position: &[[f64; 2]],
        viscosity: &[f64],
        material: usize,
        dt: f64,
        density: f64,
        solid_velocity: &[[f64; 2]],
        velocity: &mut [[f64; 2]],
    ) -> ViscousReport {
        let lap = ctx.lattice.laplacian_coefficient();
        match self.treatment {
            ViscousSolver::Implicit => {
                // Σ_j a_ij ≤ Δt/ρ · 2D/(λ n0) · η_max · Σ_j w_ij, and Σ_j w_ij stays below
                // 1.5 n0 (walls included, compression guarded at 10 %). When that bound is
                // far below the solver tolerance the solve would return ũ unchanged (zero
                // iterations): skip building the system at all.
                let eta_max = reduce::max_by(material, |i| viscosity[i]).map_or(0.0, |(_, v)| v);
                let bound = dt / density * lap * eta_max * 1.5 * ctx.lattice.n0;
                if bound < 0.01 * self.tolerance {
                    self.previous_increment.clear();
                    return ViscousReport { iterations: 0, relative_residual: bound, substeps: 0, converged: true };
                }
                self.build(ctx, position, viscosity, material, dt / density * lap);
                self.solve(ctx, material, solid_velocity, velocity)
            }
            ViscousSolver::Substep | ViscousSolver::Explicit => {
                let nu_max = reduce::max_by(material, |i| viscosity[i]).map_or(0.0, |(_, v)| v) / density;
                let limit = explicit_limit(ctx.lattice.laplacian_max_eigenvalue, nu_max);
                let substeps =
                    if self.treatment == ViscousSolver::Substep { (dt / limit).ceil().max(1.0) as u32 } else { 1 };
                let sub_dt = dt / substeps as f64;
                self.build(ctx, position, viscosity, material, sub_dt / density * lap);
                self.q.resize(material, [0.0; 2]);
                for _ in 0..substeps {
                    let (coef, nl) = (&self.coef, ctx.neighbours);
                    let src = &velocity[..material];
                    self.q.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
                        for (k, out) in chunk.iter_mut().enumerate() {
                            let i = c * CHUNK + k;
                            let mut s = src[i];
                            for e in nl.start[i]..nl.start[i + 1] {
                                let j = nl.index[e] as usize;
                                let uj = if j < material { src[j] } else { solid_velocity[j] };
                                s[0] += coef[e] * (uj[0] - src[i][0]);
                                s[1] += coef[e] * (uj[1] - src[i][1]);
                            }
                            *out = s;
                        }
                    });
                    velocity[..material].copy_from_slice(&self.q);
                }
                ViscousReport { iterations: 0, relative_residual: 0.0, substeps, converged: true }
            }
        }
    }

    /// Jacobi-preconditioned CG for A u* = ũ, warm-started from ũ.
    fn solve(
        &mut self,
        ctx: &StageContext,
        material: usize,
        solid_velocity: &[[f64; 2]],
        velocity: &mut [[f64; 2]],
    ) -> ViscousReport {
        let nl = ctx.neighbours;
        for v in [&mut self.r, &mut self.z, &mut self.p, &mut self.q] {
            v.resize(material, [0.0; 2]);
        }
        let x = &mut velocity[..material];
        // Right-hand side: ũ plus the known solid velocities' share of the Laplacian.
        let mut b = x.to_vec();
        let coef = &self.coef;
        b.par_iter_mut().enumerate().for_each(|(i, bi)| {
            for e in nl.start[i]..nl.start[i + 1] {
                let j = nl.index[e] as usize;
                if j >= material {
                    bi[0] += coef[e] * solid_velocity[j][0];
                    bi[1] += coef[e] * solid_velocity[j][1];
                }
            }
        });
        // Warm start: ũ plus the viscous increment of the previous step, which changes
        // slowly; it is dropped whenever the particle set changes.
        let tilde = x.to_vec();
        if self.previous_increment.len() == material {
            x.par_iter_mut().zip(&self.previous_increment).for_each(|(x, d)| {
                x[0] += d[0];
                x[1] += d[1];
            });
        }
        let dot = |a: &[[f64; 2]], c: &[[f64; 2]]| reduce::sum(a.len(), |i| a[i][0] * c[i][0] + a[i][1] * c[i][1]);
        let b_norm = dot(&b, &b).sqrt();
        let mut q = std::mem::take(&mut self.q);
        self.apply(nl, material, x, &mut q);
        let (mut r, mut z, mut p) =
            (std::mem::take(&mut self.r), std::mem::take(&mut self.z), std::mem::take(&mut self.p));
        let diag = &self.diag;
        r.par_iter_mut().zip(&q).zip(&b).for_each(|((r, q), b)| *r = [b[0] - q[0], b[1] - q[1]]);
        let precondition = |r: &[[f64; 2]], z: &mut [[f64; 2]]| {
            z.par_iter_mut().zip(r).zip(diag).for_each(|((z, r), d)| *z = [r[0] / (1.0 + d), r[1] / (1.0 + d)]);
        };
        precondition(&r, &mut z);
        p.copy_from_slice(&z);
        let mut rz = dot(&r, &z);
        let mut report = ViscousReport::default();
        let scale = if b_norm > 0.0 { b_norm } else { 1.0 };
        let mut residual = dot(&r, &r).sqrt() / scale;
        while residual > self.tolerance && report.iterations < self.max_iterations {
            self.apply(nl, material, &p, &mut q);
            let pq = dot(&p, &q);
            if pq.is_nan() || pq <= 0.0 {
                break;
            }
            let alpha = rz / pq;
            x.par_iter_mut().zip(&p).for_each(|(x, p)| {
                x[0] += alpha * p[0];
                x[1] += alpha * p[1];
            });
            r.par_iter_mut().zip(&q).for_each(|(r, q)| {
                r[0] -= alpha * q[0];
                r[1] -= alpha * q[1];
            });
            report.iterations += 1;
            residual = dot(&r, &r).sqrt() / scale;
            if residual <= self.tolerance {
                break;
            }
            precondition(&r, &mut z);
            let rz_new = dot(&r, &z);
            let beta = rz_new / rz;
            rz = rz_new;
            p.par_iter_mut().zip(&z).for_each(|(p, z)| {
                p[0] = z[0] + beta * p[0];
                p[1] = z[1] + beta * p[1];
            });
        }
        report.relative_residual = residual;
        report.converged = residual <= self.tolerance;
        self.previous_increment.clear();
        self.previous_increment.extend(x.iter().zip(&tilde).map(|(x, t)| [x[0] - t[0], x[1] - t[1]]));
        self.r = r;
        self.z = z;
        self.p = p;
        self.q = q;
        report
    }
}
