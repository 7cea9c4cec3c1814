//! The numerical settings of a scene (`[numerics]`): spacing, time step, the operators'
//! forms and the free-surface treatments a scene names, with their defaults.

use super::is_default;
use serde::{Deserialize, Serialize};

pub use crate::kernel::KernelShape;

/// Numerical settings.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Numerics {
    /// Initial particle spacing l, m.
    pub particle_spacing_m: f64,
    /// Support radius over spacing, re/l.
    #[serde(default = "default_support_ratio")]
    pub support_ratio: f64,
    /// The weight function of every operator: `cubic`, the paper's w = (1 − r/re)³, or
    /// `wendland_c2`, Wendland's C2 (1 − r/re)⁴ (1 + 4 r/re), whose smoother sum lets the
    /// steep incline layer ring less (docs/accuracy.md, "The kernel").
    #[serde(default, skip_serializing_if = "is_default")]
    pub kernel: KernelShape,
    /// re/l of the viscous side alone (the wall's velocity mirror, the strain rate with the
    /// confining pressure, and the viscous operator), at most `support_ratio`; absent: the
    /// same as `support_ratio`. The pressure side (kernel sum, surface fill, wall pressure,
    /// pressure gradient) keeps `support_ratio`. With `support_ratio = 5` and this at 4 the
    /// pressure reaches a row further than the viscous term (docs/accuracy.md, "What holds
    /// the steep layer").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub viscous_support_ratio: Option<f64>,
    /// Artificial speed of sound c0, m/s.
    pub sound_speed_m_s: f64,
    /// Courant number C of the acoustic limit Δt < C l / c0.
    #[serde(default = "default_courant")]
    pub courant: f64,
    /// Fixed time step, s; absent means automatic.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_s: Option<f64>,
    /// How the viscous term is advanced: `implicit`, `substep`, `explicit`, or
    /// `explicit_corrector` (explicit, fused into the pressure corrector's pass).
    #[serde(default)]
    pub viscous_solver: ViscousSolver,
    /// The viscous operator: `laplacian` (the paper's Eq. 9, ∇·(η ∇u)) or `full_stress`
    /// (the divergence of η (∇u + ∇uᵀ), which the Laplacian misses where η varies).
    #[serde(default, skip_serializing_if = "is_default")]
    pub viscous_operator: ViscousOperator,
    /// Pair viscosity between two particles: `arithmetic` or `harmonic` mean.
    #[serde(default)]
    pub viscosity_mean: ViscosityMean,
    /// Relative residual at which the implicit viscous solve stops.
    #[serde(default = "default_cg_tolerance")]
    pub cg_tolerance: f64,
    /// Iteration cap of the implicit viscous solve.
    #[serde(default = "default_cg_max_iterations")]
    pub cg_max_iterations: u32,
    /// Pressure gradient form: `min_pressure` (Koshizuka & Oka), `symmetric`, `corrected`
    /// (first-order consistent linear part) or `consistent`.
    #[serde(default)]
    pub pressure_gradient: PressureGradient,
    /// Velocity gradient of the strain rate: `plain` MPS gradient or `corrected` by the
    /// inverse moment matrix (exact for a linear velocity field on any arrangement).
    #[serde(default)]
    pub strain_rate_gradient: StrainRateGradient,
    /// The pressure μ(I) is confined by: a particle's `own` (the Shepard mean only at
    /// p = 0), or the `neighbourhood_mean` (Shepard) for every particle.
    #[serde(default, skip_serializing_if = "is_default")]
    pub confining_pressure: ConfiningPressure,
    /// Free-surface threshold β of n* < β n0.
    #[serde(default = "default_beta")]
    pub free_surface_beta: f64,
    /// Refuse scenes with more particles than this.
    #[serde(default = "default_max_particles")]
    pub max_particles: u64,
    /// Material particles are reordered by cell (row by row on a grid of spacing l) at the
    /// first list build at least this many steps after the last reordering (0: never), so
    /// that neighbours stay close in memory as the flow mixes the particles.
    #[serde(default = "default_reorder_interval_steps")]
    pub reorder_interval_steps: u32,
    /// How n* is found: `summation` (the kernel sum, the paper's) or `continuity`.
    #[serde(default, skip_serializing_if = "is_default")]
    pub number_density: NumberDensityForm,
    /// Solids' velocity in the viscous and strain-rate operators: `mirrored` (the whole
    /// velocity, Adami et al. 2012) or `tangential` (only the component along the wall).
    #[serde(default, skip_serializing_if = "is_default")]
    pub wall_no_slip: WallNoSlip,
    /// How the solids continue the material's velocity through the wall: `shepard_mean`
    /// (every solid the negative of the Shepard mean around its wall particle, Adami et
    /// al. 2012) or `linear` (the profile continued linearly: a solid at depth s under the
    /// surface takes −ū s / s̄, s̄ the height of the material's mean above it).
    #[serde(default, skip_serializing_if = "is_default")]
    pub wall_mirror: WallMirror,
    /// The ghosts' pressure: `copied` from their wall particle (the paper's §2.2) or
    /// `hydrostatic`, the wall particle's plus ρ g·(x_ghost − x_wall), so that a hydrostatic
    /// field stays linear through the wall. The `consistent` gradient always extrapolates.
    #[serde(default, skip_serializing_if = "is_default")]
    pub ghost_pressure: GhostPressure,
    /// Surface points (p = 0 half a spacing outside the outer surface layer) read by the
    /// `consistent` pressure gradient: a pressure condition at free surfaces.
    #[serde(default, skip_serializing_if = "is_default")]
    pub surface_points: bool,
    /// The kernel sum of the `summation` number density completed above the outer surface
    /// layer by columns of virtual particles at rest (`stages/surface_fill.rs`), so that
    /// the rows under a free surface read their compression, not the kernel's truncation.
    /// Use it with the `symmetric` gradient: the difference-only forms leave the filled
    /// layer at a uniform pressure offset (docs/accuracy.md, "The surface fill").
    #[serde(default, skip_serializing_if = "is_default")]
    pub surface_fill: bool,
    /// Particle shifting after the integration: `none` (the paper's) or `fickian` (down
    /// the concentration gradient, only along the surface at free surfaces).
    #[serde(default, skip_serializing_if = "is_default")]
    pub particle_shifting: ParticleShifting,
    /// A of the `fickian` shift δr = −A l |u| Δt ∇C.
    #[serde(default = "default_shifting_coefficient", skip_serializing_if = "is_default_shifting_coefficient")]
    pub shifting_coefficient: f64,
    /// δ of the density-diffusion term of the `continuity` number density (0: none).
    #[serde(default = "default_density_diffusion", skip_serializing_if = "is_default_density_diffusion")]
    pub density_diffusion: f64,
    /// α of the artificial viscosity on approaching pairs (Monaghan 1992; 0: the stage
    /// does not run, the paper's scheme).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub artificial_viscosity: f64,
    /// First-order correction of the operators for a layer compressed by its own weight:
    /// `none` (the paper's) or `self_weight`, the `symmetric_filled` / `symmetric_ghost`
    /// gradient's linear part scaled by 1 − K ε and the Laplacian viscous increment by
    /// 1 / (1 + C_v ε), ε = p / (ρ c0²) (`stages/compression.rs`, docs/method.md §3.10).
    #[serde(default, skip_serializing_if = "is_default")]
    pub compression_correction: CompressionCorrection,
    /// How the `symmetric_ghost` gradient reads a surface particle's own pressure (the
    /// particles that own a fill column), through Σ w r/r² in the repulsive part
    /// 2 p_i Σ w r/r² and in the linear part's −p_i Σ w r/r²: `full` (as in the bulk) or
    /// `tangential`, the sum's component along the column's outward normal dropped in
    /// both (the ghosts above move with their owner's row while the rows below slide past
    /// it, so in shear that component pushes the surface row into the layer; along the
    /// normal the neighbours' pressures, ghosts included, hold the row; docs/method.md
    /// §3.11).
    #[serde(default, skip_serializing_if = "is_default")]
    pub surface_repulsion: SurfaceRepulsion,
}

/// How the `symmetric_ghost` gradient reads the own pressure of a particle of the outer surface layer.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum SurfaceRepulsion {
    /// Both components, as in the bulk.
    #[default]
    Full,
    /// The component along the surface only, in both parts.
    Tangential,
}

/// The operators' correction for the compression of the layer by its own weight.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum CompressionCorrection {
    /// The operators as calibrated on the uniform lattice (the paper's).
    #[default]
    None,
    /// The lattice graded by hydrostatic compression: K and C_v from the scene's kernel.
    SelfWeight,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ViscousSolver {
    #[default]
    Implicit,
    Substep,
    Explicit,
    /// Explicit, evaluated in the pressure corrector's neighbour pass at the predicted
    /// positions from the gravity-predicted velocities ũ: one pass instead of two, for
    /// fluids whose viscous increment is small against the pressure one (water).
    ExplicitCorrector,
}

/// Which divergence of the viscous stress the viscous term takes (docs/method.md §2).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ViscousOperator {
    /// Σ_j η_ij (u_j − u_i) w_ij: ∇·(η ∇u), exact for the stress of a uniform η (Eq. 9).
    #[default]
    Laplacian,
    /// Σ_j η_ij (d + 2) E_ij (u_j − u_i) w_ij, E_ij = e_ij e_ijᵀ corrected for the
    /// neighbourhoods' fourth moments: ∇·(η (∇u + ∇uᵀ)) + ∇(η ∇·u), the whole stress for
    /// a variable η, with a bulk viscosity 2η in 2D.
    FullStress,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ViscosityMean {
    Arithmetic,
    #[default]
    Harmonic,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum PressureGradient {
    #[default]
    MinPressure,
    Symmetric,
    /// The symmetric form with its linear part Σ (p_j − p_i) w r/r² corrected by the
    /// inverse of the moment matrix of the neighbourhood completed by the surface fill's
    /// columns (`numerics.surface_fill`): the identity on a lattice under a flat surface,
    /// where the form is the symmetric one, and the sheared bulk's own moment matrix, where
    /// the linear part is made exact.
    SymmetricFilled,
    /// `symmetric_filled` with the surface fill's columns as ghost particles in every sum:
    /// point k of a column lies (k − ½) l above the surface plane half a spacing above
    /// its owner and carries the hydrostatic pressure continued across it, −(k − ½) l
    /// max(0, −ρ g·ν) (ν the column's outward normal). The neighbourhood of a surface
    /// particle is then complete, its one-sided part vanishes under a flat surface, and
    /// the ghosts hold the surface at p = 0 on the plane instead.
    SymmetricGhost,
    /// Min-pressure form with its linear part multiplied by the inverse moment matrix.
    Corrected,
    /// (p_j − p_i) multiplied by the inverse moment matrix, with no repulsive part: exact
    /// for a linear pressure field on any arrangement, free surfaces included (min-pressure
    /// form where the neighbourhood is too one-sided to invert).
    Consistent,
}

impl PressureGradient {
    /// The form reads the moment matrix Σ w r⊗r/r² of the neighbourhood.
    pub fn reads_moment(self) -> bool {
        matches!(self, Self::Corrected | Self::Consistent | Self::SymmetricFilled | Self::SymmetricGhost)
    }

    /// The form reads the surface fill's columns (`numerics.surface_fill`).
    pub fn reads_fill(self) -> bool {
        matches!(self, Self::SymmetricFilled | Self::SymmetricGhost)
    }
}

/// What a no-slip wall's solid particles carry into the viscous and strain-rate operators.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum WallNoSlip {
    /// The negative of the material's velocity: the profile mirrored about the surface.
    #[default]
    Mirrored,
    /// Only the tangential component mirrored, the normal one the material's: no normal
    /// viscous stress at the wall, as ∂u_n/∂n = 0 at an incompressible no-slip wall.
    Tangential,
}

/// How the solids of a no-slip wall continue the material's velocity profile.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum WallMirror {
    /// Every solid takes the negative of the Shepard mean around its wall particle: exact
    /// for the wall particle's own row, but the ghosts' uniform value makes the one-sided
    /// gradient over-read a linear shear by 3.6 % in the first material row and 1.5 % in
    /// the second (docs/method.md §4).
    #[default]
    ShepardMean,
    /// The profile continued linearly through the wall surface (l/2 above the wall
    /// particles): a solid at depth s takes −ū s / s̄, s̄ the height of the Shepard mean's
    /// centroid above the surface, so a linear shear is read exactly in every row.
    Linear,
}

/// What pressure a wall's ghost particles carry.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum GhostPressure {
    /// Their wall particle's (the paper's §2.2): a neighbourhood reaching into the wall
    /// reads the first row's pressure in every ghost row, so its Shepard mean at the bed
    /// row is 0.56 % under hydrostatic at H/l = 15 (docs/method.md §3.6).
    #[default]
    Copied,
    /// Their wall particle's plus the hydrostatic difference ρ g·(x_ghost − x_wall).
    Hydrostatic,
}

/// How the number density n* that the equation of state reads is found.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum NumberDensityForm {
    /// The kernel sum n_i = Σ_j w_ij at r* (Eq. 10, the paper's).
    #[default]
    Summation,
    /// The continuity equation dn/dt = −n ∇·u with density diffusion: a particle at a
    /// free surface keeps its compression (docs/method.md, "Free-surface treatments").
    Continuity,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum StrainRateGradient {
    #[default]
    Plain,
    Corrected,
}

/// Particle shifting after the integration (`stages/shifting.rs`).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ParticleShifting {
    /// No shifting (the paper's scheme).
    #[default]
    None,
    /// Fickian shifting (Lind et al. 2012) with the free-surface correction.
    Fickian,
}

/// The pressure the rheology is confined by.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ConfiningPressure {
    /// The particle's own pressure (the paper's), the Shepard mean where it is 0.
    #[default]
    Own,
    /// The kernel-weighted (Shepard) mean of the neighbourhood, the particle included.
    NeighbourhoodMean,
}

impl Numerics {
    /// A of the `fickian` shift where the scene does not set it.
    pub fn default_shifting_coefficient() -> f64 {
        0.5
    }
}

fn default_support_ratio() -> f64 {
    4.0
}

fn default_courant() -> f64 {
    0.25
}

fn default_cg_tolerance() -> f64 {
    1e-6
}

fn default_cg_max_iterations() -> u32 {
    500
}

fn default_beta() -> f64 {
    0.97
}

fn default_shifting_coefficient() -> f64 {
    Numerics::default_shifting_coefficient()
}

fn is_default_shifting_coefficient(value: &f64) -> bool {
    *value == default_shifting_coefficient()
}

fn is_zero(value: &f64) -> bool {
    *value == 0.0
}

fn default_density_diffusion() -> f64 {
    0.3
}

fn is_default_density_diffusion(value: &f64) -> bool {
    *value == default_density_diffusion()
}

fn default_reorder_interval_steps() -> u32 {
    100
}

fn default_max_particles() -> u64 {
    2_000_000
}
