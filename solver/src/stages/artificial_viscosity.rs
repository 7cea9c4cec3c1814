//! Artificial viscosity (Monaghan 1992, Annu. Rev. Astron. Astrophys. 30): a pair that
//! approaches is pushed apart by q_ij = α ρ c0 l (u_ij·r_ij) / (|r_ij|² + 0.01 l²) in the MPS
//! gradient's form, which dissipates kinetic energy like a kinematic viscosity of about
//! α c0 l / 16 (docs/method.md, "Artificial viscosity").

use super::StageContext;
use crate::neighbours::CHUNK;
use crate::pairs::for_each_gradient_pair;
use rayon::prelude::*;

/// The settings of the stage.
#[derive(Debug, Clone, Copy)]
pub struct ArtificialViscosity {
    /// α, dimensionless.
    pub alpha: f64,
    pub sound_speed_m_s: f64,
    pub spacing_m: f64,
}

/// u* ← u* − Δt (d/n0) Σ_j q_ij r_ij / |r_ij|² w_ij / ρ for material particles
/// `0..velocity_star.len()`, over the pairs that approach at u^k, r^k (`velocity` and
/// `position` hold every particle; a solid moves with its own velocity, zero for a wall at
/// rest). Jacobi form: each particle writes only its own velocity, from values read before
/// the stage, so the result does not depend on order or thread count.
pub fn apply(
    ctx: &StageContext,
    settings: &ArtificialViscosity,
    dt_s: f64,
    position: &[[f64; 2]],
    velocity: &[[f64; 2]],
    velocity_star: &mut [[f64; 2]],
) {
    let kernel = ctx.kernel();
    let l = settings.spacing_m;
    // q/ρ per unit of (u_ij·r_ij)/(|r|² + 0.01 l²), times Δt and the gradient's d/n0.
    let coef = dt_s * ctx.lattice.gradient_coefficient() * settings.alpha * settings.sound_speed_m_s * l;
    let softening = 0.01 * l * l;
    velocity_star.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, u) in chunk.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let ui = velocity[i];
            let mut du = [0.0; 2];
            for_each_gradient_pair(ctx.space, position, position[i], ctx.neighbours.neighbours(i), kernel, |p| {
                let uj = velocity[p.j];
                // d points from i to j: the pair approaches where (u_i − u_j)·d > 0.
                // (Branch-free: a receding pair gives q = 0.)
                let approach = ((ui[0] - uj[0]) * p.d[0] + (ui[1] - uj[1]) * p.d[1]).max(0.0);
                let q = approach * p.w_over_r2 / (p.r2 + softening);
                du[0] -= q * p.d[0];
                du[1] -= q * p.d[1];
            });
            u[0] += coef * du[0];
            u[1] += coef * du[1];
        }
    });
}
