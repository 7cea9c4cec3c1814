//! The particle-shifting stage (`numerics.particle_shifting`): the shifts of
//! `stages/shifting.rs` at r^{k+1}, applied to the material positions (and, with the
//! continuity density, to its number density).

use super::Simulation;
use crate::scene::NumberDensityForm;
use crate::stages::shifting::{self, Concentration, ShiftSettings};

impl Simulation {
    /// Shifts the material particles at r^{k+1} down their concentration gradient.
    pub(super) fn shift_particles(&mut self, dt: f64) {
        let material = self.state.material_count;
        let ctx = stage_context!(self);
        let position = &self.state.position;
        let continuity = self.scene.numerics.number_density == NumberDensityForm::Continuity;
        self.shift_concentration.resize(material, Concentration::default());
        shifting::concentration(&ctx, position, continuity, &mut self.shift_concentration);
        let settings = ShiftSettings {
            coefficient: self.scene.numerics.shifting_coefficient,
            dt,
            surface_kernel_sum: self.free_surface_beta * self.lattice.n0,
        };
        self.shift.resize(material, [0.0; 2]);
        let velocity = &self.state.velocity[..material];
        shifting::shifts(&ctx, &settings, position, velocity, &self.shift_concentration, &mut self.shift);
        if continuity {
            for i in 0..material {
                let (g, s) = (self.shift_concentration[i].kernel_sum_gradient, self.shift[i]);
                self.state.number_density[i] += g[0] * s[0] + g[1] * s[1];
            }
        }
        let space = self.space;
        for (r, s) in self.state.position[..material].iter_mut().zip(&self.shift) {
            r[0] += s[0];
            r[1] += s[1];
            space.wrap(r);
        }
    }
}
