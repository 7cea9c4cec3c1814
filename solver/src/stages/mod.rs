//! The stages of a WC-MPS step, one file per method. Each stage writes only its own
//! particle's values, so parallel loops need no locks and are deterministic.

pub mod collision;
pub mod moment;
pub mod mu_i;
pub mod number_density;
pub mod pressure;
pub mod pressure_gradient;
pub mod strain_rate;
pub mod viscous;
pub mod viscous_cg;
pub mod wall_velocity;

use crate::kernel::LatticeConstants;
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
}

/// Copies a per-particle value of each ghost particle from its mirror wall particle.
pub fn copy_to_ghosts(values: &mut [f64], mirror: &[u32], owners: usize) {
    for g in owners..values.len() {
        values[g] = values[mirror[g] as usize];
    }
}
