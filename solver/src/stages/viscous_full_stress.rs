//! The implicit `full_stress` viscous system (I − Δt/ρ F) u* = ũ, F the pair operator
//! (d + 2) Σ_j η_ij w_ij E_ij (u_j − u_i), E_ij the pair tensor e_ij e_ijᵀ corrected for
//! the neighbourhoods' fourth moments (`stress_moment`), which couples the two components:
//! its coefficients are 2×2 blocks K_ij = (d + 2) a_ij E_ij, symmetric (E_ij may be
//! slightly indefinite, its negative part bounded; the assembled A = I + Σ K stays
//! positive definite, docs/method.md §2), so block-Jacobi preconditioned CG applies as for
//! the Laplacian (`viscous_cg`), in the same increment form, warm start and fixed-order
//! reductions. Solid neighbours keep the Laplacian's pair term (a scalar block).

// Rows of the compressed neighbour list are walked by entry index, which addresses the
// list and its coefficients together.
#![allow(clippy::needless_range_loop)]

use super::StageContext;
use super::stress_moment::{Correction, pair_tensor};
use super::viscous::{FULL_STRESS_FACTOR, ViscousReport, pair_viscosity};
use super::viscous_cg::{System, matvec, ordered_sum, row_sums, times};
use crate::neighbours::{CHUNK, NeighbourList};
use crate::scene::ViscosityMean;
use rayon::prelude::*;

/// A symmetric 2×2 matrix [xx, xy, yy].
type Sym = [f64; 3];

/// Inverse of a symmetric positive definite 2×2 matrix.
#[inline(always)]
fn inverse(m: Sym) -> Sym {
    let det = m[0] * m[2] - m[1] * m[1];
    [m[2] / det, -m[1] / det, m[0] / det]
}

impl System {
    /// Solves the `full_stress` system for u* and writes it over `velocity[..material]`
    /// (ũ on entry); arguments as `System::solve`.
    #[allow(clippy::too_many_arguments)]
    pub fn solve_full_stress(
        &mut self,
        ctx: &StageContext,
        (position, viscosity, moment): (&[[f64; 2]], &[f64], &[Correction]),
        material: usize,
        scale: f64,
        settings: (ViscosityMean, f64, u32),
        solid_velocity: &[[f64; 2]],
        velocity: &mut [[f64; 2]],
    ) -> ViscousReport {
        let (mean, tolerance, max_iterations) = settings;
        let nl = ctx.neighbours;
        self.prepare(nl, material);
        self.block.resize(nl.start[material], [0.0; 3]);
        self.block_diag.resize(material, [0.0; 3]);
        self.block_inverse.resize(material, [0.0; 3]);
        let u = &velocity[..material];
        let sums = self.build_blocks(ctx, (position, viscosity, moment), material, scale, mean, solid_velocity, u);
        self.iterate::<true>(nl, material, (tolerance, max_iterations), sums, velocity)
    }

    /// One pass over the material rows: the blocks K_ij, the inverse of each diagonal
    /// block, the right-hand side F ũ and the initial residual r = F ũ − A δ₀, z = p =
    /// D⁻¹ r. Returns (|ũ + S|², |r|², r·z), S being the solids' share of F.
    #[allow(clippy::too_many_arguments)]
    fn build_blocks(
        &mut self,
        ctx: &StageContext,
        (position, viscosity, moment): (&[[f64; 2]], &[f64], &[Correction]),
        material: usize,
        scale: f64,
        mean: ViscosityMean,
        solid_velocity: &[[f64; 2]],
        u: &[[f64; 2]],
    ) -> [f64; 3] {
        let (kernel, nl) = (ctx.kernel(), ctx.neighbours);
        let inc = &self.increment;
        let weights = std::mem::take(&mut self.stored_weights).then_some(&self.coef[..]);
        let blocks = nl.entry_chunks_mut(material, &mut self.block);
        let parts: Vec<[f64; 3]> = self
            .block_inverse
            .par_chunks_mut(CHUNK)
            .zip(self.block_diag.par_chunks_mut(CHUNK))
            .zip(self.r.par_chunks_mut(CHUNK))
            .zip(self.p.par_chunks_mut(CHUNK))
            .zip(blocks)
            .enumerate()
            .map(|(c, ((((inv, block_diag), r), p), block))| {
                let offset = nl.start[c * CHUNK];
                let mut part = [0.0; 3];
                for k in 0..inv.len() {
                    let i = c * CHUNK + k;
                    let (pi, ui, eta_i) = (position[i], u[i], viscosity[i]);
                    let (mut diag, mut rhs, mut coupled, mut solid) = ([1.0, 0.0, 1.0], [0.0; 2], [0.0; 2], [0.0; 2]);
                    let list = nl.neighbours(i);
                    for e in nl.start[i]..nl.start[i + 1] {
                        let j = list[e - nl.start[i]] as usize;
                        let d = ctx.space.delta(pi, position[j]);
                        let r2 = d[0] * d[0] + d[1] * d[1];
                        let w = match weights {
                            Some(stored) => stored[e] as f64,
                            None => kernel.weight(r2.sqrt()),
                        };
                        // A no-slip wall carries the material's own stress: solid
                        // neighbours (j >= material) use the material particle's viscosity.
                        // They take the Laplacian's pair term a_ij I, not the projection: their
                        // velocity mirrors the particle's own, and projected on a pair direction
                        // that is not normal to the wall, the implicit solve can turn and grow
                        // it (by up to √2 a step; a lone grain on the floor was thrown).
                        let kij = if j < material && w > 0.0 {
                            let eta = pair_viscosity(mean, eta_i, viscosity[j]);
                            let a = scale * eta * w * FULL_STRESS_FACTOR;
                            let t = pair_tensor(&moment[i], &moment[j], d, r2);
                            [(a * t[0]) as f32, (a * t[1]) as f32, (a * t[2]) as f32]
                        } else if j < material {
                            [0.0; 3]
                        } else {
                            let a = (scale * eta_i * w) as f32;
                            [a, 0.0, a]
                        };
                        block[e - offset] = if j < material { kij } else { [0.0; 3] };
                        let kij = [kij[0] as f64, kij[1] as f64, kij[2] as f64];
                        for (s, v) in diag.iter_mut().zip(kij) {
                            *s += v;
                        }
                        let uj = if j < material {
                            let t = times(kij, inc[j]);
                            coupled = [coupled[0] + t[0], coupled[1] + t[1]];
                            u[j]
                        } else {
                            let t = times(kij, solid_velocity[j]);
                            solid = [solid[0] + t[0], solid[1] + t[1]];
                            solid_velocity[j]
                        };
                        let t = times(kij, [uj[0] - ui[0], uj[1] - ui[1]]);
                        rhs = [rhs[0] + t[0], rhs[1] + t[1]];
                    }
                    let ad = times(diag, inc[i]);
                    let ri = [rhs[0] - (ad[0] - coupled[0]), rhs[1] - (ad[1] - coupled[1])];
                    block_diag[k] = diag;
                    inv[k] = inverse(diag);
                    let zi = times(inv[k], ri);
                    r[k] = ri;
                    p[k] = zi;
                    row_sums(&mut part, [ui[0] + solid[0], ui[1] + solid[1]], ri, zi);
                }
                part
            })
            .collect();
        ordered_sum(&parts)
    }

    /// q = A p over material rows, q_i = D_i p_i − Σ_{j material} K_ij p_j; returns p·q.
    pub(super) fn apply_blocks(&mut self, nl: &NeighbourList, material: usize) -> f64 {
        let (block, diag, p) = (&self.block, &self.block_diag, &self.p);
        matvec(&mut self.q, p, |i| {
            // Solid entries hold zero blocks (their share is in the right-hand side): they
            // are read against the last material p, without a branch.
            let (e0, list, last) = (nl.start[i], nl.neighbours(i), material - 1);
            let mut s = [0.0; 2];
            for (n, &j) in list.iter().enumerate() {
                let b = block[e0 + n];
                let t = times([b[0] as f64, b[1] as f64, b[2] as f64], p[(j as usize).min(last)]);
                s = [s[0] + t[0], s[1] + t[1]];
            }
            let d = times(diag[i], p[i]);
            [d[0] - s[0], d[1] - s[1]]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::viscous::Viscous;
    use super::*;
    use crate::kernel::LatticeConstants;
    use crate::neighbours::{NeighbourList, Space};
    use crate::scene::{ViscousOperator, ViscousSolver};

    const L: f64 = 0.01;
    /// Extension rate of u = (ε x, −ε y), 1/s.
    const EPSILON: f64 = 0.5;
    /// η = η0 (1 + kx x + ky y), Pa·s and 1/m.
    const ETA0: f64 = 2.0;
    const K: [f64; 2] = [2.0, 3.0];
    const DENSITY: f64 = 1000.0;

    /// A 21 × 21 square lattice at spacing L centred on the origin, each particle moved by
    /// up to `jitter` L in each direction (a fixed pseudo-random sequence).
    fn lattice_block(jitter: f64) -> Vec<[f64; 2]> {
        let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut position = Vec::new();
        for j in -10..=10 {
            for i in -10..=10 {
                position.push([(i as f64 + 2.0 * jitter * next()) * L, (j as f64 + 2.0 * jitter * next()) * L]);
            }
        }
        position
    }

    /// Velocities after one viscous update of the extension u = (ε x, −ε y) in the
    /// linearly varying η, and the update's report.
    fn update(
        position: &[[f64; 2]],
        treatment: ViscousSolver,
        operator: ViscousOperator,
        dt: f64,
    ) -> (Vec<[f64; 2]>, ViscousReport) {
        let re = 4.0 * L;
        let space = Space { period_x_m: None, min_m: [-1.0, -1.0] };
        let n = position.len();
        let mut list = NeighbourList::default();
        list.build(position, n, n, re, space);
        let lattice = LatticeConstants::new(L, re);
        let ctx = StageContext { lattice: &lattice, space, neighbours: &list };
        let viscosity: Vec<f64> = position.iter().map(|r| ETA0 * (1.0 + K[0] * r[0] + K[1] * r[1])).collect();
        let mut velocity: Vec<[f64; 2]> = position.iter().map(|r| [EPSILON * r[0], -EPSILON * r[1]]).collect();
        let mut viscous = Viscous::new(&lattice, (treatment, operator), ViscosityMean::Arithmetic, 1e-12, 500, false);
        let report = viscous.advance(&ctx, position, &viscosity, n, dt, DENSITY, &vec![[0.0; 2]; n], &mut velocity);
        (velocity, report)
    }

    /// (∇·τ)_i of particle i from one explicit update: ρ (u_new − u) / Δt.
    fn divergence(position: &[[f64; 2]], operator: ViscousOperator, i: usize) -> [f64; 2] {
        let dt = 1e-3;
        let (u, _) = update(position, ViscousSolver::Explicit, operator, dt);
        let r = position[i];
        [(u[i][0] - EPSILON * r[0]) * DENSITY / dt, (u[i][1] + EPSILON * r[1]) * DENSITY / dt]
    }

    /// Reference: calculus. For u = (ε x, −ε y) (∇·u = 0) and η linear, the divergence of
    /// the whole stress η (∇u + ∇uᵀ) is 2 ε (∂η/∂x, −∂η/∂y); ∇·(η ∇u), which the Laplacian
    /// models, is half of it: the Laplacian carries half the normal stress of an
    /// extension. Both kernel sums are exact here, to rounding (1e-9): the Laplacian's
    /// because the square lattice's second moments are isotropic, the full form's because
    /// its fourth-moment correction makes its fourth moments so (`stress_moment`; without
    /// it the lattice's Σ w r² e_x⁴ / Σ w r² = 0.380, against 3/8, put it 4.0 % high).
    #[test]
    fn full_stress_operator_carries_the_whole_normal_stress_of_an_extension() {
        let position = lattice_block(0.0);
        let centre = position.len() / 2;
        let whole = [2.0 * EPSILON * ETA0 * K[0], -2.0 * EPSILON * ETA0 * K[1]];
        let full = divergence(&position, ViscousOperator::FullStress, centre);
        let laplacian = divergence(&position, ViscousOperator::Laplacian, centre);
        for a in 0..2 {
            let error = full[a] / whole[a] - 1.0;
            println!("full stress, component {a}: error {error:.2e}");
            assert!(error.abs() < 1e-9, "full stress, component {a}: {:.4} against {:.4}", full[a], whole[a]);
            let half = 0.5 * whole[a];
            assert!((laplacian[a] - half).abs() < 1e-9 * half.abs(), "Laplacian, component {a}: {}", laplacian[a]);
        }
    }

    /// The implicit block system solves (I − Δt/ρ F) u* = ũ: on a disordered arrangement
    /// its increment differs from the explicit update's by O(Δt²), so the relative
    /// difference falls tenfold with Δt (measured 3.11 % at Δt η0/(ρ l²) = 0.01, the edges'
    /// one-sided rows the largest, and 0.33 % at a tenth of it; bounds 5 % and a fifth of
    /// the first), and every solve converges; a step ten thousand times longer still
    /// converges and leaves u* with no more kinetic energy than ũ (the operator dissipates).
    #[test]
    fn implicit_full_stress_solve_agrees_with_the_explicit_update_and_dissipates() {
        let position = lattice_block(0.15);
        let start = |r: [f64; 2]| [EPSILON * r[0], -EPSILON * r[1]];
        let difference = |dt: f64| {
            let (explicit, _) = update(&position, ViscousSolver::Explicit, ViscousOperator::FullStress, dt);
            let (implicit, report) = update(&position, ViscousSolver::Implicit, ViscousOperator::FullStress, dt);
            assert!(report.converged && report.iterations > 0, "{report:?}");
            let (mut worst, mut scale) = (0.0f64, 0.0f64);
            for (i, &r) in position.iter().enumerate() {
                let u0 = start(r);
                let de = [explicit[i][0] - u0[0], explicit[i][1] - u0[1]];
                let di = [implicit[i][0] - u0[0], implicit[i][1] - u0[1]];
                worst = worst.max((di[0] - de[0]).hypot(di[1] - de[1]));
                scale = scale.max(de[0].hypot(de[1]));
            }
            worst / scale
        };
        let dt = 0.01 * DENSITY * L * L / ETA0;
        let (coarse, fine) = (difference(dt), difference(0.1 * dt));
        println!("implicit against explicit: {:.3} % at dt, {:.3} % at dt/10", 100.0 * coarse, 100.0 * fine);
        assert!(coarse < 0.05 && fine < 0.2 * coarse, "{coarse:.3e} at dt, {fine:.3e} at dt/10");
        let (stiff, report) = update(&position, ViscousSolver::Implicit, ViscousOperator::FullStress, 1e4 * dt);
        assert!(report.converged, "{report:?}");
        let energy = |u: &[[f64; 2]]| u.iter().map(|v| v[0] * v[0] + v[1] * v[1]).sum::<f64>();
        let before: Vec<[f64; 2]> = position.iter().map(|&r| start(r)).collect();
        assert!(energy(&stiff) <= energy(&before), "the stiff step added kinetic energy");
    }
}
