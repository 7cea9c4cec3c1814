//! Particle shifting with a free-surface correction (Lind et al. 2012, J. Comput. Phys.
//! 231, with the velocity-scaled coefficient of Skillen et al. 2013): after the
//! integration each material particle moves down the gradient of its neighbourhood's
//! concentration, δr_i = −A l |u_i| Δt ∇C_i with ∇C_i = (D/n0) Σ_j r_ij w_ij / |r_ij|²
//! (the MPS gradient with every neighbour counting one). The shift is a diffusion of the
//! particle concentration: it evens out the rows of a sheared lattice, whose kernel sums,
//! and so pressures, alternate row by row where no antisymmetric gradient sees them.
//!
//! At a free surface the concentration falls because the neighbourhood is cut, not
//! because the particles are sparse, so there the shift keeps only its component along
//! the surface: for particles of the surface (kernel sum under β n0) and for those with a
//! surface particle in their neighbourhood (the cut kernels of the rows under it), the
//! component along the surface normal, −∇C/|∇C| of the nearest surface particle, is
//! removed. A shift never exceeds `MAX_SHIFT_SPACINGS` l in a step. Velocities are not
//! corrected (as in DualSPHysics); with the continuity density, n_i moves with the shift
//! by the first-order change of its kernel sum, δr · ∇n_i.

use super::StageContext;
use crate::neighbours::CHUNK;
use crate::pairs::for_each_gradient_pair;
use rayon::prelude::*;

/// Largest shift of one step, in spacings.
pub const MAX_SHIFT_SPACINGS: f64 = 0.1;

/// The concentration of each material particle: its kernel sum, ∇C (1/m) and, where
/// asked, ∇n_i (1/m), the first-order change of its kernel sum with its own position (for
/// the continuity density's correction; zero where not asked).
#[derive(Debug, Clone, Copy, Default)]
pub struct Concentration {
    pub kernel_sum: f64,
    pub gradient: [f64; 2],
    pub kernel_sum_gradient: [f64; 2],
}

/// Kernel sum, concentration gradient and, with `with_kernel_sum_gradient`, ∇n_i of
/// particles `0..out.len()` at `position`, in one neighbour pass.
pub fn concentration(
    ctx: &StageContext,
    position: &[[f64; 2]],
    with_kernel_sum_gradient: bool,
    out: &mut [Concentration],
) {
    let kernel = ctx.kernel();
    let coef = ctx.lattice.gradient_coefficient();
    out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, slot) in chunk.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let (mut n, mut g, mut gn) = (0.0, [0.0; 2], [0.0; 2]);
            for_each_gradient_pair(ctx.space, position, position[i], ctx.neighbours.neighbours(i), kernel, |p| {
                n += p.w;
                g[0] += p.d[0] * p.w_over_r2;
                g[1] += p.d[1] * p.w_over_r2;
                // ∂w/∂r_i = (−w'(r) / r) (r_j − r_i) for r < re.
                if with_kernel_sum_gradient && p.w > 0.0 {
                    let s = kernel.slope_over_r(p.r2.sqrt());
                    gn[0] += s * p.d[0];
                    gn[1] += s * p.d[1];
                }
            });
            *slot = Concentration { kernel_sum: n, gradient: [coef * g[0], coef * g[1]], kernel_sum_gradient: gn };
        }
    });
}

/// Settings of the shift.
pub struct ShiftSettings {
    /// A of δr = −A l |u| Δt ∇C.
    pub coefficient: f64,
    pub dt: f64,
    /// Kernel sum under which a particle is on the free surface (β n0).
    pub surface_kernel_sum: f64,
}

/// Writes the shift δr (m) of each material particle `0..out.len()`.
pub fn shifts(
    ctx: &StageContext,
    settings: &ShiftSettings,
    position: &[[f64; 2]],
    velocity: &[[f64; 2]],
    concentration: &[Concentration],
    out: &mut [[f64; 2]],
) {
    let l = ctx.lattice.spacing_m;
    let material = concentration.len();
    let on_surface = |j: usize| j < material && concentration[j].kernel_sum < settings.surface_kernel_sum;
    out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, slot) in chunk.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let u = velocity[i];
            let scale = settings.coefficient * l * u[0].hypot(u[1]) * settings.dt;
            let g = concentration[i].gradient;
            let mut shift = [-scale * g[0], -scale * g[1]];
            // The surface normal: the particle's own where it is on the surface, else that of
            // the nearest surface particle of its neighbourhood.
            let mut normal_of = if on_surface(i) { Some(i) } else { None };
            if normal_of.is_none() {
                let mut nearest = f64::INFINITY;
                for &j in ctx.neighbours.neighbours(i) {
                    let j = j as usize;
                    if on_surface(j) {
                        let d = ctx.space.delta(position[i], position[j]);
                        let r2 = d[0] * d[0] + d[1] * d[1];
                        if r2 < nearest {
                            nearest = r2;
                            normal_of = Some(j);
                        }
                    }
                }
            }
            if let Some(j) = normal_of {
                let gj = concentration[j].gradient;
                let length = gj[0].hypot(gj[1]);
                if length > 0.0 {
                    let n = [gj[0] / length, gj[1] / length];
                    let along = shift[0] * n[0] + shift[1] * n[1];
                    shift = [shift[0] - along * n[0], shift[1] - along * n[1]];
                } else {
                    shift = [0.0; 2];
                }
            }
            let size = shift[0].hypot(shift[1]);
            let cap = MAX_SHIFT_SPACINGS * l;
            if size > cap {
                shift = [shift[0] * cap / size, shift[1] * cap / size];
            }
            *slot = shift;
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::{LatticeConstants, weight};
    use crate::neighbours::{NeighbourList, Space};

    const L: f64 = 0.01;

    /// A block of `rows` × 21 particles on a square lattice at spacing L, top row at y = 0.
    fn block(rows: i32) -> Vec<[f64; 2]> {
        let mut position = Vec::new();
        for j in 0..rows {
            for i in -10..=10 {
                position.push([i as f64 * L, -j as f64 * L]);
            }
        }
        position
    }

    fn shifts_of(position: &[[f64; 2]], velocity: &[[f64; 2]]) -> (Vec<Concentration>, Vec<[f64; 2]>) {
        let re = 4.0 * L;
        let space = Space { period_x_m: None, min_m: [-1.0, -1.0] };
        let mut list = NeighbourList::default();
        list.build(position, position.len(), position.len(), re, space);
        let lattice = LatticeConstants::new(L, re);
        let ctx = StageContext { lattice: &lattice, space, neighbours: &list };
        let mut c = vec![Concentration::default(); position.len()];
        concentration(&ctx, position, false, &mut c);
        let settings = ShiftSettings { coefficient: 2.0, dt: 1e-3, surface_kernel_sum: 0.97 * lattice.n0 };
        let mut out = vec![[0.0; 2]; position.len()];
        shifts(&ctx, &settings, position, velocity, &c, &mut out);
        (c, out)
    }

    /// Index in `block` of the particle in column i (−10..=10) of row j (0 at the top).
    fn index(i: i32, j: i32) -> usize {
        (j * 21 + i + 10) as usize
    }

    /// Deep in a regular lattice nothing moves; a particle pushed towards its neighbour
    /// above is shifted back down, away from it, and no further than the cap.
    #[test]
    fn shifting_moves_a_crowded_particle_away_and_leaves_a_lattice_alone() {
        let rows = 15;
        let mut position = block(rows);
        let velocity = vec![[1.0, 0.0]; position.len()];
        let centre = index(0, 7);
        let (_, still) = shifts_of(&position, &velocity);
        assert!(still[centre][0].hypot(still[centre][1]) < 1e-15, "{:?}", still[centre]);
        position[centre][1] += 0.3 * L;
        let (_, moved) = shifts_of(&position, &velocity);
        let s = moved[centre];
        assert!(s[1] < 0.0 && s[0].abs() < 1e-12 * L, "shift {s:?}");
        assert!(s[1].abs() <= MAX_SHIFT_SPACINGS * L * (1.0 + 1e-12));
        // At rest there is no shift at all.
        let (_, resting) = shifts_of(&position, &vec![[0.0, 0.0]; position.len()]);
        assert_eq!(resting[centre], [0.0, 0.0]);
    }

    /// At a flat free surface the cut neighbourhood would push the surface rows outwards;
    /// the free-surface correction keeps only the tangential part, which is zero on a
    /// regular surface: the rows under the surface do not rise.
    #[test]
    fn the_free_surface_correction_removes_the_outward_push_of_the_cut_kernel() {
        let rows = 15;
        let position = block(rows);
        let velocity = vec![[1.0, 0.0]; position.len()];
        let (c, s) = shifts_of(&position, &velocity);
        for j in 0..5 {
            let i = index(0, j);
            // re = 4 l cuts the kernels of the top three rows.
            if j < 3 {
                assert!(c[i].gradient[1] < -1e-3 / L, "row {j}: the cut kernel leans inwards");
            }
            assert!(s[i][0].hypot(s[i][1]) < 1e-12 * L, "row {j} shifted by {:?}", s[i]);
        }
    }

    /// ∇n_i is the derivative of the kernel sum with the particle's own position.
    #[test]
    fn the_kernel_sum_gradient_is_the_derivative_of_the_kernel_sum() {
        let rows = 9;
        let mut position = block(rows);
        let i = index(1, 4);
        position[i] = [position[i][0] + 0.17 * L, position[i][1] - 0.11 * L];
        let re = 4.0 * L;
        let space = Space { period_x_m: None, min_m: [-1.0, -1.0] };
        let mut list = NeighbourList::default();
        list.build(&position, position.len(), position.len(), re, space);
        let lattice = LatticeConstants::new(L, re);
        let ctx = StageContext { lattice: &lattice, space, neighbours: &list };
        let mut c = vec![Concentration::default(); position.len()];
        concentration(&ctx, &position, true, &mut c);
        let g: Vec<[f64; 2]> = c.iter().map(|c| c.kernel_sum_gradient).collect();
        let sum_at = |p: [f64; 2]| {
            (0..position.len())
                .filter(|&j| j != i)
                .map(|j| weight(((position[j][0] - p[0]).powi(2) + (position[j][1] - p[1]).powi(2)).sqrt(), re))
                .sum::<f64>()
        };
        let h = 1e-7;
        for axis in 0..2 {
            let (mut a, mut b) = (position[i], position[i]);
            a[axis] += h;
            b[axis] -= h;
            let numeric = (sum_at(a) - sum_at(b)) / (2.0 * h);
            assert!(
                (g[i][axis] - numeric).abs() < 1e-6 * numeric.abs().max(1.0),
                "axis {axis}: {} vs {numeric}",
                g[i][axis]
            );
        }
    }
}
