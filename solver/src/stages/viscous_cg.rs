//! The implicit viscous system (I − Δt/ρ L) u* = ũ solved in increment form, A δ = L ũ
//! with u* = ũ + δ, by Jacobi-preconditioned CG warm-started with the previous step's δ.
//! One fused neighbour pass builds the coefficients (stored as f32), the right-hand side
//! and the initial residual; each iteration is one matvec pass carrying its dot product
//! and one element-wise pass carrying the others. Every reduction is summed per fixed
//! chunk and then in chunk order, so results do not depend on the thread count.

// Rows of the compressed neighbour list are walked by entry index, which addresses the
// list and its coefficients together.
#![allow(clippy::needless_range_loop)]

use super::StageContext;
use super::viscous::{ViscousReport, pair_viscosity};
use crate::neighbours::{CHUNK, ELEMENTWISE_MIN_CHUNKS, NeighbourList};
use crate::scene::ViscosityMean;
use rayon::prelude::*;

/// Matrix and CG vectors of the implicit viscous solve, kept between steps.
#[derive(Default)]
pub(super) struct System {
    /// a_ij = Δt/ρ · 2D/(λ n0) · η_ij w_ij per list entry of the material rows (0 for a
    /// solid j once the build has moved its share to the right-hand side).
    pub(super) coef: Vec<f32>,
    /// 1 + Σ_j a_ij: the diagonal of A and the Jacobi preconditioner.
    diag: Vec<f64>,
    /// The `full_stress` system's blocks K_ij = [xx, xy, yy] per list entry (zero for a
    /// solid j), its diagonal blocks I + Σ_j K_ij and their inverses, the preconditioner.
    pub(super) block: Vec<[f32; 3]>,
    pub(super) block_diag: Vec<[f64; 3]>,
    pub(super) block_inverse: Vec<[f64; 3]>,
    pub(super) r: Vec<[f64; 2]>,
    pub(super) p: Vec<[f64; 2]>,
    pub(super) q: Vec<[f64; 2]>,
    /// δ = u* − ũ of the last solve; during a solve, the iterate.
    pub(super) increment: Vec<[f64; 2]>,
    /// `coef` holds this step's kernel weights w_ij (written by the strain-rate pass at the
    /// same positions), so the build need not recompute them.
    pub(super) stored_weights: bool,
}

#[inline(always)]
pub(super) fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// z_i = D_i⁻¹ r_i: the scalar diagonal `diag` or, with `BLOCK`, the inverse 2×2 block
/// [xx, xy, yy] in `inverse`.
#[inline(always)]
fn precondition<const BLOCK: bool>(diag: &[f64], inverse: &[[f64; 3]], i: usize, r: [f64; 2]) -> [f64; 2] {
    if BLOCK { times(inverse[i], r) } else { [r[0] / diag[i], r[1] / diag[i]] }
}

/// m v for a symmetric 2×2 matrix m = [xx, xy, yy].
#[inline(always)]
pub(super) fn times(m: [f64; 3], v: [f64; 2]) -> [f64; 2] {
    [m[0] * v[0] + m[1] * v[1], m[1] * v[0] + m[2] * v[1]]
}

/// A built row's share of (|ũ + S|², |r|², r·z), S_i its solids' share.
#[inline(always)]
pub(super) fn row_sums(part: &mut [f64; 3], b: [f64; 2], r: [f64; 2], z: [f64; 2]) {
    part[0] += dot(b, b);
    part[1] += dot(r, r);
    part[2] += dot(r, z);
}

/// q_i = `row`(i) for every row of `q`, in parallel by chunk; returns p·q, summed per
/// chunk and then in chunk order.
#[inline(always)]
pub(super) fn matvec(q: &mut [[f64; 2]], p: &[[f64; 2]], row: impl Fn(usize) -> [f64; 2] + Sync) -> f64 {
    let parts: Vec<[f64; 1]> = q
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut pq = 0.0;
            for (k, out) in chunk.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                let v = row(i);
                *out = v;
                pq += dot(p[i], v);
            }
            [pq]
        })
        .collect();
    ordered_sum(&parts)[0]
}

/// Component-wise sum of chunk partials, in chunk order.
pub(super) fn ordered_sum<const K: usize>(parts: &[[f64; K]]) -> [f64; K] {
    let mut s = [0.0; K];
    for p in parts {
        for k in 0..K {
            s[k] += p[k];
        }
    }
    s
}

impl System {
    /// Per-entry storage of the material rows for the kernel weights of this step, which
    /// the build then reads instead of recomputing distances.
    pub fn weight_buffer(&mut self, entries: usize) -> &mut [f32] {
        self.coef.resize(entries, 0.0);
        self.stored_weights = true;
        &mut self.coef
    }

    /// Reorders the warm start with the material particles (new index k was `order[k]`).
    pub fn reorder_warm_start(&mut self, order: &[u32]) {
        if self.increment.len() == order.len() {
            self.increment = order.iter().map(|&o| self.increment[o as usize]).collect();
        }
    }

    /// Keeps the warm start of the material particles whose `keep` flag is set (particles
    /// removed through an open boundary), in their order.
    pub fn keep_warm_start(&mut self, keep: &[bool]) {
        if self.increment.len() == keep.len() {
            let mut k = keep.iter();
            self.increment.retain(|_| *k.next().unwrap());
        }
    }

    /// Appends a zero warm start for the particles from `material` to `grown`.
    pub fn extend_warm_start(&mut self, material: usize, grown: usize) {
        if self.increment.len() == material {
            self.increment.resize(grown, [0.0; 2]);
        }
    }

    /// Drops the warm start (the particle set changed or the solve was skipped).
    pub fn forget_warm_start(&mut self) {
        self.increment.clear();
    }

    /// Sizes the vectors every solve uses for `material` rows, keeping the warm start when
    /// the particle set is the one it was computed for.
    pub(super) fn prepare(&mut self, nl: &NeighbourList, material: usize) {
        if self.increment.len() != material {
            self.forget_warm_start();
            self.increment.resize(material, [0.0; 2]);
        }
        // The warm start is the last step's δ as it is. Its linear extrapolation 2 δ₁ − δ₂
        // halved the iterations but let the accepted residual drift in one direction step
        // after step: the periodic incline at l = 2.9 mm left its steady state after 4.5 s
        // (velocity error 0.09 → 0.23) at tolerance 1e-6, and still at 1e-8.
        self.coef.resize(nl.start[material], 0.0);
        for v in [&mut self.r, &mut self.p, &mut self.q] {
            v.resize(material, [0.0; 2]);
        }
    }

    /// Solves for u* and writes it over `velocity[..material]` (ũ on entry); `settings` are
    /// the pair-viscosity mean, the relative tolerance and the iteration cap.
    pub fn solve(
        &mut self,
        ctx: &StageContext,
        position: &[[f64; 2]],
        viscosity: &[f64],
        material: usize,
        scale: f64,
        settings: (ViscosityMean, f64, u32),
        solid_velocity: &[[f64; 2]],
        velocity: &mut [[f64; 2]],
    ) -> ViscousReport {
        let (mean, tolerance, max_iterations) = settings;
        let nl = ctx.neighbours;
        self.prepare(nl, material);
        self.diag.resize(material, 0.0);
        let u = &velocity[..material];
        let sums = self.build(ctx, position, viscosity, material, scale, mean, solid_velocity, u);
        self.iterate::<false>(nl, material, (tolerance, max_iterations), sums, velocity)
    }

    /// The CG iterations from the built system's (|b|², |r|², r·z) to the tolerance or the
    /// iteration cap, then u* = ũ + δ written over `velocity[..material]`. `BLOCK`: the
    /// preconditioner is the inverse 2×2 diagonal blocks of the `full_stress` system, not
    /// the scalar diagonal of the Laplacian's.
    pub(super) fn iterate<const BLOCK: bool>(
        &mut self,
        nl: &NeighbourList,
        material: usize,
        (tolerance, max_iterations): (f64, u32),
        [bb, mut rr, mut rz]: [f64; 3],
        velocity: &mut [[f64; 2]],
    ) -> ViscousReport {
        let scale_b = if bb > 0.0 { bb.sqrt() } else { 1.0 };
        let mut report = ViscousReport::default();
        let mut residual = rr.sqrt() / scale_b;
        while residual > tolerance && report.iterations < max_iterations {
            let pq = if BLOCK { self.apply_blocks(nl, material) } else { self.apply_p(nl, material) };
            if pq.is_nan() || pq <= 0.0 {
                break;
            }
            let alpha = rz / pq;
            let [rr_new, rz_new] = self.update::<BLOCK>(alpha);
            rr = rr_new;
            report.iterations += 1;
            residual = rr.sqrt() / scale_b;
            if residual <= tolerance {
                break;
            }
            let beta = rz_new / rz;
            rz = rz_new;
            let (p, r, diag, inverse) = (&mut self.p, &self.r, &self.diag, &self.block_inverse);
            p.par_chunks_mut(CHUNK).with_min_len(ELEMENTWISE_MIN_CHUNKS).enumerate().for_each(|(c, chunk)| {
                for (k, p) in chunk.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    let z = precondition::<BLOCK>(diag, inverse, i, r[i]);
                    *p = [z[0] + beta * p[0], z[1] + beta * p[1]];
                }
            });
        }
        report.relative_residual = residual;
        report.converged = residual <= tolerance;
        velocity[..material]
            .par_chunks_mut(CHUNK)
            .zip(self.increment.par_chunks(CHUNK))
            .with_min_len(ELEMENTWISE_MIN_CHUNKS)
            .for_each(|(u, d)| {
                for (u, d) in u.iter_mut().zip(d) {
                    u[0] += d[0];
                    u[1] += d[1];
                }
            });
        report
    }

    /// One pass over the material rows: a_ij, diag, the right-hand side L ũ and the
    /// initial residual r = L ũ − A δ₀, z = p = r / diag. Returns (|ũ + S|², |r|², r·z),
    /// S being the solids' share of the Laplacian (|ũ + S| is the scale of the tolerance).
    fn build(
        &mut self,
        ctx: &StageContext,
        position: &[[f64; 2]],
        viscosity: &[f64],
        material: usize,
        scale: f64,
        mean: ViscosityMean,
        solid_velocity: &[[f64; 2]],
        u: &[[f64; 2]],
    ) -> [f64; 3] {
        let (kernel, nl) = (ctx.kernel(), ctx.neighbours);
        let inc = &self.increment;
        let coef = nl.entry_chunks_mut(material, &mut self.coef);
        let stored = std::mem::take(&mut self.stored_weights);
        let parts: Vec<[f64; 3]> = self
            .diag
            .par_chunks_mut(CHUNK)
            .zip(self.r.par_chunks_mut(CHUNK))
            .zip(self.p.par_chunks_mut(CHUNK))
            .zip(coef)
            .enumerate()
            .map(|(c, (((diag, r), p), coef))| {
                let offset = nl.start[c * CHUNK];
                let mut part = [0.0; 3];
                for k in 0..diag.len() {
                    let i = c * CHUNK + k;
                    let (pi, ui, eta_i) = (position[i], u[i], viscosity[i]);
                    let (mut sum, mut lap, mut cd, mut solid) = (0.0, [0.0; 2], [0.0; 2], [0.0; 2]);
                    let list = nl.neighbours(i);
                    for e in nl.start[i]..nl.start[i + 1] {
                        let j = list[e - nl.start[i]] as usize;
                        let w = if stored {
                            coef[e - offset] as f64
                        } else {
                            let dv = ctx.space.delta(pi, position[j]);
                            kernel.weight((dv[0] * dv[0] + dv[1] * dv[1]).sqrt())
                        };
                        // A no-slip wall carries the material's own stress: solid
                        // neighbours (j >= material) use the material particle's viscosity.
                        let eta = if j < material { pair_viscosity(mean, eta_i, viscosity[j]) } else { eta_i };
                        let a32 = (scale * eta * w) as f32;
                        coef[e - offset] = if j < material { a32 } else { 0.0 };
                        let a = a32 as f64;
                        sum += a;
                        let uj = if j < material {
                            cd[0] += a * inc[j][0];
                            cd[1] += a * inc[j][1];
                            u[j]
                        } else {
                            solid[0] += a * solid_velocity[j][0];
                            solid[1] += a * solid_velocity[j][1];
                            solid_velocity[j]
                        };
                        lap[0] += a * (uj[0] - ui[0]);
                        lap[1] += a * (uj[1] - ui[1]);
                    }
                    let d = 1.0 + sum;
                    diag[k] = d;
                    let ri = [lap[0] - (d * inc[i][0] - cd[0]), lap[1] - (d * inc[i][1] - cd[1])];
                    let zi = [ri[0] / d, ri[1] / d];
                    r[k] = ri;
                    p[k] = zi;
                    row_sums(&mut part, [ui[0] + solid[0], ui[1] + solid[1]], ri, zi);
                }
                part
            })
            .collect();
        ordered_sum(&parts)
    }

    /// q = A p over material rows, q_i = diag_i p_i − Σ_{j material} a_ij p_j; returns p·q.
    fn apply_p(&mut self, nl: &NeighbourList, material: usize) -> f64 {
        let (coef, diag, p) = (&self.coef, &self.diag, &self.p);
        matvec(&mut self.q, p, |i| {
            // Solid entries hold a_ij = 0 (their share is in the right-hand side): they are
            // read as zeros against the last material p, without a branch. Two partial sums
            // per component halve the dependency chain.
            let (e0, list, last) = (nl.start[i], nl.neighbours(i), material - 1);
            let (mut even, mut odd) = ([0.0; 2], [0.0; 2]);
            let (pairs, tail) = list.as_chunks::<2>();
            for (k, jj) in pairs.iter().enumerate() {
                let (a0, a1) = (coef[e0 + 2 * k] as f64, coef[e0 + 2 * k + 1] as f64);
                let (p0, p1) = (p[(jj[0] as usize).min(last)], p[(jj[1] as usize).min(last)]);
                even[0] += a0 * p0[0];
                even[1] += a0 * p0[1];
                odd[0] += a1 * p1[0];
                odd[1] += a1 * p1[1];
            }
            if let [j] = tail {
                let (a, pj) = (coef[e0 + list.len() - 1] as f64, p[(*j as usize).min(last)]);
                even[0] += a * pj[0];
                even[1] += a * pj[1];
            }
            [diag[i] * p[i][0] - (even[0] + odd[0]), diag[i] * p[i][1] - (even[1] + odd[1])]
        })
    }

    /// δ += α p, r −= α q; returns (|r|², r·z) with z the preconditioned r.
    fn update<const BLOCK: bool>(&mut self, alpha: f64) -> [f64; 2] {
        let (p, q, diag, inverse) = (&self.p, &self.q, &self.diag, &self.block_inverse);
        let parts: Vec<[f64; 2]> = self
            .increment
            .par_chunks_mut(CHUNK)
            .zip(self.r.par_chunks_mut(CHUNK))
            .with_min_len(ELEMENTWISE_MIN_CHUNKS)
            .enumerate()
            .map(|(c, (inc, r))| {
                let mut part = [0.0; 2];
                for k in 0..inc.len() {
                    let i = c * CHUNK + k;
                    inc[k][0] += alpha * p[i][0];
                    inc[k][1] += alpha * p[i][1];
                    r[k][0] -= alpha * q[i][0];
                    r[k][1] -= alpha * q[i][1];
                    let z = precondition::<BLOCK>(diag, inverse, i, r[k]);
                    part[0] += dot(r[k], r[k]);
                    part[1] += dot(r[k], z);
                }
                part
            })
            .collect();
        ordered_sum(&parts)
    }
}
