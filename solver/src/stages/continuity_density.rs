//! Number density by the continuity equation, dn/dt = −n ∇·u (the enhanced WC-MPS of
//! Jandaghian & Shakibaeinia 2020; docs/method.md, "Free-surface treatments"), instead of
//! the kernel sum. A particle at a free surface keeps the density it was compressed to, so
//! the layers under a surface carry their weight instead of settling into each other
//! until the truncated kernel sum reaches n0.
//!
//! - ∇·u from the velocity gradient corrected by the inverse moment matrix (exact for a
//!   linear velocity field wherever the neighbourhood is not too one-sided: surface
//!   particles included), solids at their own velocity (at rest), so a particle that
//!   approaches a wall is compressed and pushed back by the wall pressure;
//! - a density-diffusion term (δ-MPS, after Molteni & Colagrossi 2009) that damps the
//!   acoustic noise, acting on the departure from hydrostatic (Fourtakas et al. 2019) so
//!   that a layer at rest keeps its hydrostatic density;
//! - the kernel sum Σ w, returned alongside for free-surface detection.

use super::StageContext;
use super::moment::corrected_with_threshold;
use crate::neighbours::CHUNK;
use crate::pairs::for_each_gradient_pair;
use rayon::prelude::*;

/// Smallest eigenvalue of the moment matrix above which the divergence is corrected: a
/// particle on a flat surface has 0.5, a corner of a block 0.25.
pub const CONTINUITY_MIN_EIGENVALUE: f64 = 0.2;

/// Settings of the continuity update.
pub struct Continuity {
    pub dt_s: f64,
    pub sound_speed_m_s: f64,
    /// δ of the diffusion term (0: none).
    pub diffusion: f64,
    /// Gravity, m/s² (the hydrostatic part the diffusion leaves alone).
    pub gravity: [f64; 2],
}

/// n^{k+1}_i = n^k_i (1 − Δt ∇·u_i) + Δt δ (re/2) c0 (n_i / γφ_i) ∇²φ̃_i for material
/// particles `0..density.len()` from their `previous` n^k, with φ = (n/n0)^γ and φ̃ its
/// departure from the hydrostatic gradient γ g·r / c0². Writes the kernel sum Σ_j w_ij of each particle to `kernel_sum`.
pub fn advance_number_density(
    ctx: &StageContext,
    settings: &Continuity,
    position: &[[f64; 2]],
    velocity: &[[f64; 2]],
    previous: &[f64],
    density: &mut [f64],
    kernel_sum: &mut [f64],
) {
    let kernel = ctx.kernel();
    let n0 = ctx.lattice.n0;
    let coef = ctx.lattice.gradient_coefficient();
    let diffusion = settings.dt_s * settings.diffusion * 0.5 * kernel.support_radius_m * settings.sound_speed_m_s;
    let laplacian = ctx.lattice.laplacian_coefficient();
    // The diffusion acts on φ = (n/n0)^γ, which the Tait equation makes linear in p, so its
    // hydrostatic part 7 g·r / c0² is exactly linear and a layer at rest is left alone.
    let hydrostatic = super::pressure::TAIT_GAMMA / (settings.sound_speed_m_s * settings.sound_speed_m_s);
    let phi = |n: f64| (n / n0).powi(super::pressure::TAIT_GAMMA as i32);
    let g = settings.gravity;
    let material = density.len();
    let before = previous;
    density.par_chunks_mut(CHUNK).zip(kernel_sum.par_chunks_mut(CHUNK)).enumerate().for_each(|(c, (out, sums))| {
        for (k, (n, sum)) in out.iter_mut().zip(sums.iter_mut()).enumerate() {
            let i = c * CHUNK + k;
            let (pi, ui, ni) = (position[i], velocity[i], before[i]);
            let phi_i = phi(ni);
            let mut grad = [[0.0f64; 2]; 2];
            let mut moment = [0.0; 3];
            let (mut w_sum, mut diffused) = (0.0, 0.0);
            for_each_gradient_pair(ctx.space, position, pi, ctx.neighbours.neighbours(i), kernel, |p| {
                w_sum += p.w;
                let uj = if p.j < material { velocity[p.j] } else { [0.0; 2] };
                let (du, s, d) = ([uj[0] - ui[0], uj[1] - ui[1]], p.w_over_r2, p.d);
                grad[0][0] += du[0] * d[0] * s;
                grad[0][1] += du[0] * d[1] * s;
                grad[1][0] += du[1] * d[0] * s;
                grad[1][1] += du[1] * d[1] * s;
                moment[0] += s * d[0] * d[0];
                moment[1] += s * d[0] * d[1];
                moment[2] += s * d[1] * d[1];
                if p.j < material {
                    let dynamic = (phi(before[p.j]) - phi_i) - hydrostatic * (g[0] * d[0] + g[1] * d[1]);
                    diffused += p.w * dynamic;
                }
            });
            let th = CONTINUITY_MIN_EIGENVALUE;
            let rows = [coef * grad[0][0], coef * grad[0][1]];
            let divergence_x = corrected_with_threshold(rows, moment, coef, th)[0];
            let rows = [coef * grad[1][0], coef * grad[1][1]];
            let divergence_y = corrected_with_threshold(rows, moment, coef, th)[1];
            let divergence = divergence_x + divergence_y;
            // dn = n / (γ φ) dφ.
            let dn_dphi = ni / (super::pressure::TAIT_GAMMA * phi_i);
            *n = ni * (1.0 - settings.dt_s * divergence) + diffusion * laplacian * diffused * dn_dphi;
            *sum = w_sum;
        }
    });
}

/// Number density of a material particle under hydrostatic pressure `p` (Pa): the
/// inverse of the Tait equation, n0 (1 + p γ / (ρ c0²))^{1/γ}.
pub fn hydrostatic_number_density(n0: f64, pressure_pa: f64, density: f64, sound_speed: f64) -> f64 {
    let gamma = super::pressure::TAIT_GAMMA;
    n0 * (1.0 + pressure_pa * gamma / (density * sound_speed * sound_speed)).powf(1.0 / gamma)
}
