//! First-order corrections of the pressure gradient and the viscous term for a layer
//! compressed by its own weight (`numerics.compression_correction`, docs/method.md §3.10).
//!
//! A weakly compressible layer at rest or in steady shear under gravity is a lattice whose
//! rows close in with depth: ε = p / (ρ c0²) grows with the overburden. Both operators are
//! calibrated on the uniform lattice, and on the graded one they read a stress gradient
//! wrongly by an amount linear in ε:
//!
//! - the `symmetric_filled` / `symmetric_ghost` gradient's repulsive part 2 p_i (D/n0)
//!   Σ r w / r² reads the compression gradient as crowding from below and carries K ε of
//!   the weight, so the linear part holds only (1 − K ε) of it: the pressure slope is
//!   off by K g (H − y) / c0² (docs/accuracy.md, "The pressure slope is the equation of
//!   state's");
//! - the Laplacian viscous term Σ_j η_ij (u_j − u_i) w_ij over-reads the divergence of
//!   the shear stress by C_v ε: the uniform compression brings the rows closer than the
//!   λ of Eq. 11 assumes, and the rows above a particle sit further away than those
//!   below, so the same shear stress reads larger.
//!
//! K and C_v are lattice sums of the scene's weight function at its support ratio (2.41
//! and 3.05 for the paper's cubic weight at re = 4 l). The stage scales the linear part of
//! the gradient by 1 − K ε_i and the viscous increment by 1 / (1 + C_v ε_i), ε_i from the
//! particle's own pressure. Both are first order in ε and exact for the lattice graded by
//! hydrostatic compression; elsewhere (impacts, a deposit's front) ε is small and the
//! factors stay near 1.

use crate::kernel::LatticeConstants;
use crate::neighbours::CHUNK;
use rayon::prelude::*;

/// The two gains, per pascal of pressure: ε_i K and ε_i C_v are the particle's errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompressionGains {
    /// K / (ρ c0²), 1/Pa.
    pub gradient_gain_per_pa: f64,
    /// C_v / (ρ c0²), 1/Pa.
    pub viscous_gain_per_pa: f64,
}

impl CompressionGains {
    /// The gains of a scene's two kernels (the pressure side's and the viscous side's) at
    /// density ρ and sound speed c0.
    pub fn new(pressure_side: &LatticeConstants, viscous_side: &LatticeConstants, stiffness_pa: f64) -> Self {
        Self {
            gradient_gain_per_pa: gradient_lattice_gain(pressure_side) / stiffness_pa,
            viscous_gain_per_pa: laplacian_lattice_gain(viscous_side) / stiffness_pa,
        }
    }

    /// The factor on the gradient's linear part at pressure `p`, Pa.
    #[inline(always)]
    pub fn gradient_factor(&self, pressure_pa: f64) -> f64 {
        1.0 - self.gradient_gain_per_pa * pressure_pa
    }

    /// u*_i ← ũ_i + (u*_i − ũ_i) / (1 + C_v ε_i) for every material particle: the viscous
    /// increment of the predictor scaled down by the over-read of its own particle.
    pub fn scale_viscous_increment(&self, before: &[[f64; 2]], pressure: &[f64], velocity: &mut [[f64; 2]]) {
        let gain = self.viscous_gain_per_pa;
        velocity.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
            for (k, u) in chunk.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                let s = 1.0 / (1.0 + gain * pressure[i].max(0.0));
                let b = before[i];
                *u = [b[0] + s * (u[0] - b[0]), b[1] + s * (u[1] - b[1])];
            }
        });
    }
}

/// The rows (and the columns of a row) within reach of the support, in spacings.
fn reach(lattice: &LatticeConstants) -> i64 {
    (lattice.support_radius_m / lattice.spacing_m).ceil() as i64
}

/// The weight at `r` spacings.
fn weight_spacings(lattice: &LatticeConstants, r: f64) -> f64 {
    lattice.kernel().weight(r * lattice.spacing_m)
}

/// Central difference of a row sum in the row's height h (spacings).
fn derivative(f: impl Fn(f64) -> f64, h: f64) -> f64 {
    const STEP: f64 = 1e-6;
    (f(h + STEP) - f(h - STEP)) / (2.0 * STEP)
}

/// K = −2 (D/n0) Σ_{m ≥ 1} m² f′(m), f(h) = Σ_k h w(√(k² + h²)) / (k² + h²) the gradient's
/// direction sum over one row h spacings away: the share of the weight the repulsive
/// part carries per unit ε on a lattice compressed by its own weight (docs/method.md §3.10).
pub fn gradient_lattice_gain(lattice: &LatticeConstants) -> f64 {
    let rows = reach(lattice);
    let row = |h: f64| {
        (-rows..=rows)
            .map(|k| k as f64)
            .map(|k| h * weight_spacings(lattice, k.hypot(h)) / (k * k + h * h))
            .sum::<f64>()
    };
    let n0 = lattice.n0;
    -2.0 * (2.0 / n0) * (1..=rows).map(|m| (m * m) as f64 * derivative(row, m as f64)).sum::<f64>()
}

/// C_v = −1 − 2 Σ_{m ≥ 1} m² q′(m) / Σ_{m ≥ 1} m q(m), q(h) = h Σ_k w(√(k² + h²)) the
/// Laplacian's sum over one row h spacings away of a linear shear: the relative over-read
/// of the shear-stress divergence per unit ε on a lattice compressed by its own weight,
/// 1 from the uniform compression and the rest from its gradient (docs/method.md §3.10).
pub fn laplacian_lattice_gain(lattice: &LatticeConstants) -> f64 {
    let rows = reach(lattice);
    let row = |h: f64| h * (-rows..=rows).map(|k| weight_spacings(lattice, (k as f64).hypot(h))).sum::<f64>();
    let graded: f64 = (1..=rows).map(|m| (m * m) as f64 * derivative(row, m as f64)).sum();
    let uniform: f64 = (1..=rows).map(|m| m as f64 * row(m as f64)).sum();
    -1.0 - 2.0 * graded / uniform
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::KernelShape;

    /// The gains of the paper's cubic weight at re = 4 l, from the lattice sums done by
    /// hand (docs/method.md §3.10): K = 2.41, C_v = 3.045. Tolerance: the third digit.
    #[test]
    fn cubic_weight_at_four_spacings_has_the_derived_gains() {
        let lattice = LatticeConstants::with_shape(0.002, 0.008, KernelShape::Cubic);
        let k = gradient_lattice_gain(&lattice);
        let cv = laplacian_lattice_gain(&lattice);
        assert!((k - 2.411).abs() < 0.002, "K = {k}");
        assert!((cv - 3.045).abs() < 0.002, "C_v = {cv}");
    }

    /// The gains are of the lattice, not of its size: the same in spacings at any l.
    #[test]
    fn gains_do_not_depend_on_the_spacing() {
        let a = LatticeConstants::with_shape(0.001, 0.0031, KernelShape::WendlandC2);
        let b = LatticeConstants::with_shape(0.01, 0.031, KernelShape::WendlandC2);
        assert!((gradient_lattice_gain(&a) - gradient_lattice_gain(&b)).abs() < 1e-6);
        assert!((laplacian_lattice_gain(&a) - laplacian_lattice_gain(&b)).abs() < 1e-6);
    }

    /// The viscous increment is scaled by 1 / (1 + C_v ε) around ũ, and not at all where
    /// the pressure is zero.
    #[test]
    fn viscous_increment_is_scaled_by_the_particles_own_compression() {
        let c = CompressionGains { gradient_gain_per_pa: 0.0, viscous_gain_per_pa: 0.01 };
        let before = [[1.0, 0.0], [1.0, 0.0]];
        let mut velocity = [[3.0, 1.0], [3.0, 1.0]];
        c.scale_viscous_increment(&before, &[100.0, 0.0], &mut velocity);
        assert_eq!(velocity[0], [2.0, 0.5]);
        assert_eq!(velocity[1], [3.0, 1.0]);
    }
}
