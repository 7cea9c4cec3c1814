//! The viscous term ∇·τ / ρ of the predictor (Eq. 3) as the Laplacian model (Eq. 9) with
//! a pair viscosity η_ij (arithmetic or harmonic mean of the two particles):
//! (∇·τ)_i = 2D/(λ n0) Σ_j η_ij (u_j − u_i) w_ij, or as the `full_stress` operator, which
//! takes (d + 2) E_ij (u_j − u_i) in place of u_j − u_i, E_ij = e_ij e_ijᵀ corrected for
//! the fourth moments (`stress_moment`; solid pairs keep u_j − u_i); solid particles at their
//! mirrored no-slip velocity (see `wall_velocity`), taken from the start of the step so
//! that the implicit system stays symmetric positive definite.
//!
//! Three treatments: `implicit` solves (I − Δt/ρ L) u* = ũ by Jacobi-preconditioned
//! conjugate gradients (the system is symmetric positive definite; `viscous_cg`);
//! `substep` splits the explicit update into enough sub-steps to stay under the
//! stability limit; `explicit` is one forward-Euler update (the time step is then bounded
//! by the viscous limit), done in a single neighbour pass without storing coefficients.

// Rows of the compressed neighbour list are walked by entry index, which addresses the
// list and its coefficients together.
#![allow(clippy::needless_range_loop)]

use super::StageContext;
use super::stress_moment::{self, Correction};
use super::viscous_cg::{System, times};
use crate::kernel::LatticeConstants;
use crate::neighbours::CHUNK;
use crate::pairs::for_each_pair;
use crate::reduce;
use crate::scene::{ViscosityMean, ViscousOperator, ViscousSolver};
use rayon::prelude::*;

/// d + 2 of the `full_stress` pair term (d = 2): its kernel sum then has the Laplacian's
/// normalisation 2D/(λ n0) (docs/method.md §2).
pub const FULL_STRESS_FACTOR: f64 = 4.0;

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
    pub operator: ViscousOperator,
    /// Largest eigenvalue of the operator (without η/ρ) on the lattice, 1/m²: the explicit
    /// stability limit's.
    pub max_eigenvalue: f64,
    pub mean: ViscosityMean,
    pub tolerance: f64,
    pub max_iterations: u32,
    /// Every particle has the same viscosity (a Newtonian fluid), so η_ij = η throughout.
    pub uniform_viscosity: bool,
    system: System,
    /// The `full_stress` operator's fourth-moment corrections 𝒫_i of this step.
    moment: Vec<Correction>,
    /// Velocities of the explicit update being written (the old ones are still read).
    next: Vec<[f64; 2]>,
}

#[inline(always)]
pub(super) fn pair_viscosity(mean: ViscosityMean, a: f64, b: f64) -> f64 {
    match mean {
        ViscosityMean::Arithmetic => 0.5 * (a + b),
        // Equal viscosities (a uniform fluid, or grains at rest at the cap η_t) need no
        // division: their mean is exactly that viscosity.
        ViscosityMean::Harmonic => {
            if a == b {
                a
            } else if a + b > 0.0 {
                2.0 * a * b / (a + b)
            } else {
                0.0
            }
        }
    }
}

/// Largest eigenvalue of `operator` (without η/ρ) that the explicit limit assumes, 1/m².
pub fn max_eigenvalue(lattice: &LatticeConstants, operator: ViscousOperator) -> f64 {
    match operator {
        ViscousOperator::Laplacian => lattice.laplacian_max_eigenvalue,
        // The fourth-moment correction normalises each neighbourhood to a full one, so the
        // lattice's eigenvalue holds to within the correction's spread; 1.5 is the margin
        // for disordered arrangements.
        ViscousOperator::FullStress => 1.5 * lattice.full_stress_max_eigenvalue(),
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
    pub fn new(
        lattice: &LatticeConstants,
        (treatment, operator): (ViscousSolver, ViscousOperator),
        mean: ViscosityMean,
        tolerance: f64,
        max_iterations: u32,
        uniform_viscosity: bool,
    ) -> Self {
        let max_eigenvalue = max_eigenvalue(lattice, operator);
        Self {
            treatment,
            operator,
            max_eigenvalue,
            mean,
            tolerance,
            max_iterations,
            uniform_viscosity,
            system: System::default(),
            moment: Vec::new(),
            next: Vec::new(),
        }
    }

    /// Storage for this step's kernel weights of the material rows' list entries, when the
    /// implicit build can use them (the strain-rate pass writes them at the same positions).
    pub fn weight_buffer(&mut self, entries: usize) -> Option<&mut [f32]> {
        (self.treatment == ViscousSolver::Implicit).then(|| self.system.weight_buffer(entries))
    }

    /// Carries the implicit solve's warm start along a reordering of the material
    /// particles (new index k was `order[k]`).
    pub fn reorder_warm_start(&mut self, order: &[u32]) {
        self.system.reorder_warm_start(order);
    }

    /// Grows the implicit solve's warm start from `material` to `grown` particles (those
    /// an inlet appended start from a zero increment).
    pub fn extend_warm_start(&mut self, material: usize, grown: usize) {
        self.system.extend_warm_start(material, grown);
    }

    /// Carries the implicit solve's warm start past a removal of material particles.
    pub fn keep_warm_start(&mut self, keep: &[bool]) {
        self.system.keep_warm_start(keep);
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
                let mut bound = dt / density * lap * eta_max * 1.5 * ctx.lattice.n0;
                if self.operator == ViscousOperator::FullStress {
                    bound *= self.max_eigenvalue / ctx.lattice.laplacian_max_eigenvalue;
                }
                if bound < 0.01 * self.tolerance {
                    self.system.forget_warm_start();
                    return ViscousReport { iterations: 0, relative_residual: bound, substeps: 0, converged: true };
                }
                let (mean, tol, max_it) = (self.mean, self.tolerance, self.max_iterations);
                let scale = dt / density * lap;
                match self.operator {
                    ViscousOperator::Laplacian => self.system.solve(
                        ctx,
                        position,
                        viscosity,
                        material,
                        scale,
                        (mean, tol, max_it),
                        solid_velocity,
                        velocity,
                    ),
                    ViscousOperator::FullStress => {
                        stress_moment::corrections(ctx, position, material, &mut self.moment);
                        self.system.solve_full_stress(
                            ctx,
                            (position, viscosity, &self.moment),
                            material,
                            scale,
                            (mean, tol, max_it),
                            solid_velocity,
                            velocity,
                        )
                    }
                }
            }
            // The pipeline applies `explicit_corrector` in the pressure corrector's pass.
            ViscousSolver::ExplicitCorrector => ViscousReport { converged: true, ..Default::default() },
            ViscousSolver::Substep | ViscousSolver::Explicit => {
                let nu_max = reduce::max_by(material, |i| viscosity[i]).map_or(0.0, |(_, v)| v) / density;
                let limit = explicit_limit(self.max_eigenvalue, nu_max);
                let substeps =
                    if self.treatment == ViscousSolver::Substep { (dt / limit).ceil().max(1.0) as u32 } else { 1 };
                let sub_dt = dt / substeps as f64;
                if self.operator == ViscousOperator::FullStress {
                    stress_moment::corrections(ctx, position, material, &mut self.moment);
                }
                for _ in 0..substeps {
                    let once = match (self.operator, self.uniform_viscosity) {
                        (ViscousOperator::Laplacian, true) => Self::explicit_once::<true, false>,
                        (ViscousOperator::Laplacian, false) => Self::explicit_once::<false, false>,
                        (ViscousOperator::FullStress, true) => Self::explicit_once::<true, true>,
                        (ViscousOperator::FullStress, false) => Self::explicit_once::<false, true>,
                    };
                    once(self, ctx, position, viscosity, material, sub_dt / density * lap, solid_velocity, velocity);
                }
                ViscousReport { iterations: 0, relative_residual: 0.0, substeps, converged: true }
            }
        }
    }

    /// One forward-Euler update u_i += Σ_j scale η_ij w_ij (u_j − u_i) in a single pass;
    /// `UNIFORM`: every η_ij is η_i (the same bits without reading the neighbours' η);
    /// `FULL_STRESS`: (d + 2) E_ij (u_j − u_i) in place of u_j − u_i for material pairs.
    #[allow(clippy::too_many_arguments)]
    fn explicit_once<const UNIFORM: bool, const FULL_STRESS: bool>(
        &mut self,
        ctx: &StageContext,
        position: &[[f64; 2]],
        viscosity: &[f64],
        material: usize,
        scale: f64,
        solid_velocity: &[[f64; 2]],
        velocity: &mut [[f64; 2]],
    ) {
        let (kernel, nl, mean) = (ctx.kernel(), ctx.neighbours, self.mean);
        let moment = &self.moment;
        let src = &velocity[..material];
        self.next.resize(material, [0.0; 2]);
        self.next.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
            for (k, out) in chunk.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                let (pi, ui, eta_i) = (position[i], src[i], viscosity[i]);
                let mut s = ui;
                let uniform_scale = scale * eta_i;
                for_each_pair(ctx.space, position, pi, nl.neighbours(i), kernel, |p| {
                    // A no-slip wall carries the material's own stress: solid neighbours
                    // (j >= material) use the material particle's viscosity. Entries
                    // beyond re have w = 0 and add exact zeros.
                    let uj = if p.j < material { src[p.j] } else { solid_velocity[p.j] };
                    let a = if UNIFORM {
                        uniform_scale * p.w
                    } else {
                        let eta = if p.j < material { pair_viscosity(mean, eta_i, viscosity[p.j]) } else { eta_i };
                        scale * eta * p.w
                    };
                    let du = [uj[0] - ui[0], uj[1] - ui[1]];
                    // Solid neighbours keep the Laplacian's pair term (see `viscous_full_stress`).
                    if FULL_STRESS && p.j < material && p.w > 0.0 {
                        let t = stress_moment::pair_tensor(&moment[i], &moment[p.j], p.d, p.r2);
                        let (a, t) = (a * FULL_STRESS_FACTOR, times(t, du));
                        s[0] += a * t[0];
                        s[1] += a * t[1];
                    } else {
                        s[0] += a * du[0];
                        s[1] += a * du[1];
                    }
                });
                *out = s;
            }
        });
        velocity[..material].copy_from_slice(&self.next);
    }
}
