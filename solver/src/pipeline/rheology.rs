//! The rheology stages at r^k, u^k, p^k: the mirrored no-slip velocity of the solids, the
//! strain-rate norm with the confining pressure, and μ(I) with its effective viscosity.

use super::{Rheology, Simulation};
use crate::scene::{WallMirror, WallNoSlip};
use crate::stages::{mu_i, strain_rate, wall_velocity};

impl Simulation {
    /// Solids carry the mirrored velocity of the material (no slip at the wall surface).
    pub(super) fn wall_no_slip(&mut self) {
        let tangential_only = self.scene.numerics.wall_no_slip == WallNoSlip::Tangential;
        self.mirror_solid_velocity(false, tangential_only);
    }

    /// The solids' no-slip velocity mirrored from the material's u^k, or from the predicted
    /// ũ (`predicted`), whole or only along the wall (`tangential_only`).
    pub(super) fn mirror_solid_velocity(&mut self, predicted: bool, tangential_only: bool) {
        let (material, owners) = (self.state.material_count, self.state.owner_count());
        let ctx = viscous_stage_context!(self);
        let st = &self.state;
        let source = if predicted { &self.velocity_star[..] } else { &st.velocity[..] };
        wall_velocity::mirror_velocity(
            &ctx,
            &st.position,
            source,
            material,
            owners,
            &st.mirror,
            tangential_only,
            self.scene.numerics.wall_mirror == WallMirror::Linear,
            self.moving.is_some().then_some(&st.velocity[..]),
            &mut self.solid_velocity,
        );
    }

    /// |ε| of every material particle and the pressure the rheology is confined by (never
    /// under half a layer's weight, ρ |g| l / 2).
    pub(super) fn strain_rate(&mut self) {
        let material = self.state.material_count;
        let l = self.lattice.spacing_m;
        let density = self.scene.material.density_kg_m3;
        let pressure_floor = 0.5 * density * self.gravity.map_or(0.0, |g| g[0].hypot(g[1])) * l;
        let entries = self.neighbours.start[material];
        let ctx = viscous_stage_context!(self);
        self.confining_pressure.resize(material, 0.0);
        strain_rate::strain_rate_norm(
            &ctx,
            &self.state.position,
            &self.solid_velocity,
            &self.state.pressure,
            pressure_floor,
            self.scene.numerics.confining_pressure == crate::scene::ConfiningPressure::NeighbourhoodMean,
            self.scene.numerics.strain_rate_gradient,
            &mut self.state.strain_rate[..material],
            &mut self.confining_pressure,
            self.viscous.as_mut().and_then(|v| v.weight_buffer(entries)),
        );
    }

    /// μ(I), I and the effective viscosity η of every material particle.
    pub(super) fn rheology(&mut self) {
        let Some(Rheology::MuI(curve)) = &self.rheology else { return };
        let material = self.state.material_count;
        let st = &mut self.state;
        mu_i::apply(
            curve,
            self.scene.material.density_kg_m3,
            &self.confining_pressure[..material],
            &st.strain_rate,
            &mut st.inertial_number[..material],
            &mut st.friction[..material],
            &mut st.viscosity[..material],
        );
    }
}
