//! The pressure-gradient stage: u** = u* − Δt ∇p / ρ at r*, or with `explicit_corrector`
//! the viscous term and the pressure gradient summed in one neighbour pass.

use super::Simulation;
use crate::scene::{PressureGradient, SurfaceRepulsion, ViscousSolver};
use crate::stages::pressure_gradient;

impl Simulation {
    /// Corrects u* in place with the pressure gradient of the scene's form.
    pub(super) fn correct_velocity(&mut self, dt: f64) {
        let material = self.state.material_count;
        let density = self.scene.material.density_kg_m3;
        let ctx = stage_context!(self);
        let form = self.scene.numerics.pressure_gradient;
        let pressure = &self.state.pressure;
        // The consistent form remembers each particle's last gradient.
        let surface = self.plan.runs(super::Stage::SurfacePoints).then_some(&self.surface_points[..]);
        let g = self.gravity.unwrap_or([0.0; 2]);
        let fill_view = pressure_gradient::Fill {
            columns: &self.fill_columns,
            weight_pa_m: [-density * g[0], -density * g[1]],
            compression_gain_per_pa: self.compression.map_or(0.0, |c| c.gradient_gain_per_pa),
            tangential_surface_repulsion: self.scene.numerics.surface_repulsion == SurfaceRepulsion::Tangential,
        };
        let fill = form.reads_fill().then_some(&fill_view);
        let memory = (form == PressureGradient::Consistent).then(|| {
            self.pressure_gradient_memory.resize(material, [0.0; 2]);
            &mut self.pressure_gradient_memory[..]
        });
        match self.viscous.as_ref().filter(|v| v.treatment == ViscousSolver::ExplicitCorrector) {
            Some(v) => {
                let viscous = pressure_gradient::FusedViscous {
                    viscosity: &self.state.viscosity,
                    mean: v.mean,
                    uniform: v.uniform_viscosity,
                    scale: dt / density * self.lattice.laplacian_coefficient(),
                    solid_velocity: &self.solid_velocity,
                };
                self.velocity_corrected.resize(material, [0.0; 2]);
                pressure_gradient::correct_velocity_with_viscous(
                    &ctx,
                    form,
                    &self.position_star,
                    pressure,
                    dt / density,
                    &viscous,
                    &self.velocity_star,
                    surface,
                    fill,
                    memory,
                    &mut self.velocity_corrected,
                );
                std::mem::swap(&mut self.velocity_star, &mut self.velocity_corrected);
            }
            None => pressure_gradient::correct_velocity(
                &ctx,
                form,
                &self.position_star,
                pressure,
                dt / density,
                surface,
                fill,
                memory,
                &mut self.velocity_star,
            ),
        }
    }
}
