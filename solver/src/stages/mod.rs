//! The stages of a WC-MPS step, one file per method. Each stage writes only its own
//! particle's values, so parallel loops need no locks and are deterministic.

pub mod artificial_viscosity;
pub mod collision;
pub mod compression;
pub mod continuity_density;
pub mod inflow;
pub mod moment;
pub mod mu_i;
pub mod number_density;
pub mod outflow;
pub mod pressure;
pub mod pressure_gradient;
pub mod shifting;
pub mod strain_rate;
pub mod stress_moment;
pub mod surface_fill;
pub mod surface_points;
pub mod viscous;
pub mod viscous_cg;
pub mod viscous_full_stress;
pub mod wall_motion;
pub mod wall_velocity;
pub mod well_posedness;

use crate::kernel::{Kernel, LatticeConstants};
use crate::neighbours::{NeighbourList, Space};

/// What every stage reads: lattice constants, space and this step's neighbour list.
pub struct StageContext<'a> {
    pub lattice: &'a LatticeConstants,
    pub space: Space,
    pub neighbours: &'a NeighbourList,
}

impl StageContext<'_> {
    pub fn support_radius(&self) -> f64 {
        self.lattice.support_radius_m
    }

    /// The weight function of the lattice constants, with its support radius.
    pub fn kernel(&self) -> Kernel {
        self.lattice.kernel()
    }
}

/// Copies a per-particle value of each ghost particle from its mirror wall particle.
pub fn copy_to_ghosts(values: &mut [f64], mirror: &[u32], owners: usize) {
    for g in owners..values.len() {
        values[g] = values[mirror[g] as usize];
    }
}

/// Ghost pressure from its mirror wall particle's plus the hydrostatic difference
/// ρ g·(r_ghost − r_wall), clipped at 0, so a hydrostatic field stays linear through the
/// wall.
pub fn copy_to_ghosts_hydrostatic(
    pressure: &mut [f64],
    mirror: &[u32],
    owners: usize,
    position: &[[f64; 2]],
    gravity: [f64; 2],
    density: f64,
) {
    for g in owners..pressure.len() {
        let w = mirror[g] as usize;
        let d = [position[g][0] - position[w][0], position[g][1] - position[w][1]];
        pressure[g] = (pressure[w] + density * (gravity[0] * d[0] + gravity[1] * d[1])).max(0.0);
    }
}

/// As `copy_to_ghosts_hydrostatic` with each solid's own g − a (`gravity[i − material]`,
/// `wall_motion::effective_gravity`): the difference is that of the wall's accelerated frame.
pub fn copy_to_ghosts_accelerated(
    pressure: &mut [f64],
    mirror: &[u32],
    (material, owners): (usize, usize),
    position: &[[f64; 2]],
    gravity: &[[f64; 2]],
    density: f64,
) {
    for g in owners..pressure.len() {
        let w = mirror[g] as usize;
        let d = [position[g][0] - position[w][0], position[g][1] - position[w][1]];
        let a = gravity[w - material];
        pressure[g] = (pressure[w] + density * (a[0] * d[0] + a[1] * d[1])).max(0.0);
    }
}
