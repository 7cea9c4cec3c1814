//! The predictor stages: the time step, ũ = u + g Δt with the viscous term, the predicted
//! positions r* = r + u* Δt, and the optional particle collision on u*, r*.

use super::Simulation;
use crate::reduce;
use crate::scene::{ViscousSolver, WallNoSlip};
use crate::stages::viscous::{ViscousReport, explicit_limit};
use crate::stages::{artificial_viscosity, collision};
use crate::timestep::{self, StepLimit};

impl Simulation {
    /// Δt from the acoustic Courant condition, the explicit viscous limit and the last
    /// step's acceleration; `dt_cap` shortens it to land on an output time.
    pub(super) fn time_step(&self, dt_cap: Option<f64>) -> (f64, StepLimit) {
        let material = self.state.material_count;
        let density = self.scene.material.density_kg_m3;
        let viscous_limit = match &self.viscous {
            Some(v) if matches!(v.treatment, ViscousSolver::Explicit | ViscousSolver::ExplicitCorrector) => {
                let nu = reduce::max_by(material, |i| self.state.viscosity[i]).map_or(0.0, |(_, v)| v) / density;
                explicit_limit(v.max_eigenvalue, nu)
            }
            _ => f64::INFINITY,
        };
        let (dt, limit) = timestep::choose(
            self.scene.numerics.dt_s,
            self.scene.numerics.courant,
            self.lattice.spacing_m,
            self.scene.numerics.sound_speed_m_s,
            viscous_limit,
            self.last_max_acceleration,
        );
        match dt_cap {
            Some(cap) if cap < dt && cap > 0.0 => (cap, StepLimit::Schedule),
            _ => (dt, limit),
        }
    }

    /// u* = u + g Δt plus the viscous term (unless `explicit_corrector` sums it in the
    /// corrector).
    pub(super) fn predict_velocity(&mut self, dt: f64) -> Option<ViscousReport> {
        let material = self.state.material_count;
        self.velocity_star.clear();
        self.velocity_star.extend_from_slice(&self.state.velocity[..material]);
        if let Some(g) = self.gravity {
            for u in self.velocity_star.iter_mut() {
                u[0] += g[0] * dt;
                u[1] += g[1] * dt;
            }
        }
        if self.viscous.is_some() && self.scene.numerics.wall_no_slip == WallNoSlip::Tangential {
            // The solids mirror the velocity the viscous operator acts on, ũ: their normal
            // component is then the material's own and the wall takes no weight by viscosity.
            self.mirror_solid_velocity(true, true);
        }
        let viscous = self.viscous.as_mut().filter(|v| v.treatment != ViscousSolver::ExplicitCorrector)?;
        if self.compression.is_some() {
            self.velocity_before_viscous.clear();
            self.velocity_before_viscous.extend_from_slice(&self.velocity_star);
        }
        let ctx = viscous_stage_context!(self);
        Some(viscous.advance(
            &ctx,
            &self.state.position,
            &self.state.viscosity,
            material,
            dt,
            self.scene.material.density_kg_m3,
            &self.solid_velocity,
            &mut self.velocity_star,
        ))
    }

    /// The viscous increment of u* scaled by 1 / (1 + C_v ε_i) (`numerics.compression_correction`).
    pub(super) fn correct_viscous_compression(&mut self) {
        if let Some(gains) = self.compression.filter(|_| self.velocity_before_viscous.len() == self.velocity_star.len())
        {
            gains.scale_viscous_increment(&self.velocity_before_viscous, &self.state.pressure, &mut self.velocity_star);
        }
    }

    /// r* = r + u* Δt, and a second neighbour build if that motion outgrew the skin.
    pub(super) fn predict_positions(&mut self, dt: f64) {
        self.position_star.clear();
        self.position_star.extend_from_slice(&self.state.position);
        for (r, u) in self.position_star.iter_mut().zip(&self.velocity_star) {
            r[0] += u[0] * dt;
            r[1] += u[1] * dt;
        }
        self.refresh_neighbours_predicted();
    }

    /// Artificial viscosity of the pairs approaching at u^k, r^k, on u*.
    pub(super) fn artificial_viscosity(&mut self, dt: f64) {
        let settings = artificial_viscosity::ArtificialViscosity {
            alpha: self.scene.numerics.artificial_viscosity,
            sound_speed_m_s: self.scene.numerics.sound_speed_m_s,
            spacing_m: self.lattice.spacing_m,
        };
        let ctx = stage_context!(self);
        let st = &self.state;
        artificial_viscosity::apply(&ctx, &settings, dt, &st.position, &st.velocity, &mut self.velocity_star);
    }

    /// MPS particle collision on u*, r*.
    pub(super) fn collide(&mut self, dt: f64) {
        let (distance, restitution) = self.collision;
        let ctx = stage_context!(self);
        collision::collide(&ctx, distance, restitution, dt, &mut self.velocity_star, &mut self.position_star);
    }
}
