//! The pressure stages at r*: number density, the equation of state, free-surface
//! detection, the optional smoothing, and the wall pressure with its ghost copies.

use super::Simulation;
use crate::scene::{GhostPressure, NumberDensityForm, PressureGradient};
use crate::stages::continuity_density::{Continuity, advance_number_density, hydrostatic_number_density};
use crate::stages::wall_motion::effective_gravity;
use crate::stages::{
    copy_to_ghosts, copy_to_ghosts_accelerated, copy_to_ghosts_hydrostatic, number_density, pressure, surface_fill,
    surface_points,
};

impl Simulation {
    /// n* of every material particle: the kernel sum at r*, or n^k advanced by the
    /// continuity equation with u^k at r^k (the kernel sum kept for surface detection).
    pub(super) fn number_density(&mut self, dt: f64) {
        let material = self.state.material_count;
        let overburden = self.overburden_gravity();
        let ctx = stage_context!(self);
        let st = &mut self.state;
        match self.scene.numerics.number_density {
            NumberDensityForm::Summation => {
                number_density::number_density(&ctx, &self.position_star, &mut st.number_density[..material]);
            }
            NumberDensityForm::Continuity => {
                let settings = Continuity {
                    dt_s: dt,
                    sound_speed_m_s: self.scene.numerics.sound_speed_m_s,
                    diffusion: self.scene.numerics.density_diffusion,
                    gravity: overburden,
                };
                self.density_previous.clear();
                self.density_previous.extend_from_slice(&st.number_density[..material]);
                self.kernel_sum.resize(material, 0.0);
                advance_number_density(
                    &ctx,
                    &settings,
                    &st.position,
                    &st.velocity,
                    &self.density_previous,
                    &mut st.number_density[..material],
                    &mut self.kernel_sum,
                );
            }
        }
    }

    /// The kernel sum n* completed by virtual columns above the outer surface layer; the
    /// plain sum is kept for the surface points.
    pub(super) fn fill_surface(&mut self) {
        let material = self.state.material_count;
        let ctx = stage_context!(self);
        let st = &mut self.state;
        self.kernel_sum.clear();
        self.kernel_sum.extend_from_slice(&st.number_density[..material]);
        self.fill_columns.resize(material, surface_fill::Column::NONE);
        surface_fill::place_columns(&ctx, &self.position_star, &self.kernel_sum, &mut self.fill_columns);
        // The rows within re of a surface carry the weight of at most re + l/2 of material.
        let density = self.scene.material.density_kg_m3;
        let g = self.gravity.map_or(0.0, |g| g[0].hypot(g[1]));
        let weight = 2.0 * density * g * (ctx.support_radius() + 0.5 * self.lattice.spacing_m);
        let cap = hydrostatic_number_density(self.lattice.n0, weight, density, self.scene.numerics.sound_speed_m_s);
        let (position, columns) = (&self.position_star, &self.fill_columns);
        surface_fill::complete(&ctx, position, columns, &self.kernel_sum, cap, &mut st.number_density[..material]);
    }

    /// Tait equation of state p = ρc0²/γ ((n*/n0)^γ − 1), clipped at 0.
    pub(super) fn equation_of_state(&mut self) {
        let material = self.state.material_count;
        let (n0, density, c0) =
            (self.lattice.n0, self.scene.material.density_kg_m3, self.scene.numerics.sound_speed_m_s);
        let st = &mut self.state;
        pressure::equation_of_state(&st.number_density[..material], n0, density, c0, &mut st.pressure[..material]);
    }

    /// Particles with n* < β n0 are on the free surface: p = 0. With the continuity
    /// density the kernel sum finds them and they keep their pressure (only flagged).
    pub(super) fn free_surface(&mut self) {
        let material = self.state.material_count;
        let st = &mut self.state;
        let (n0, beta) = (self.lattice.n0, self.free_surface_beta);
        match self.scene.numerics.number_density {
            NumberDensityForm::Summation => pressure::free_surface(
                &st.number_density[..material],
                n0,
                beta,
                &mut st.free_surface,
                &mut st.pressure[..material],
            ),
            NumberDensityForm::Continuity => {
                pressure::detect_free_surface(&self.kernel_sum, n0, beta, &mut st.free_surface)
            }
        }
    }

    /// The gravity whose weight the pressure carries at rest: its component normal to the
    /// bed (y), since on a tilted bed the component along it is carried by shear (a layer
    /// on an incline has p = ρ g cos θ (H − y), uniform along x); all of it on a flat bed.
    pub(super) fn overburden_gravity(&self) -> [f64; 2] {
        self.gravity.map_or([0.0; 2], |g| [0.0, g[1]])
    }

    /// Surface points of the outer surface layer, from the kernel sum of this step.
    pub(super) fn place_surface_points(&mut self) {
        let material = self.state.material_count;
        let ctx = stage_context!(self);
        let plain_sum =
            self.scene.numerics.number_density == NumberDensityForm::Summation && !self.scene.numerics.surface_fill;
        let kernel_sum = if plain_sum { &self.state.number_density[..material] } else { &self.kernel_sum[..] };
        self.surface_points.resize(material, surface_points::NO_POINT);
        surface_points::place(&ctx, &self.position_star, kernel_sum, &mut self.surface_points);
        // Half a spacing from a surface at p = 0 a particle carries at most the weight of
        // half a layer; more means the surface is not in equilibrium (the face of a
        // released column, a splash), and the continuity density is relaxed with it.
        let density = self.scene.material.density_kg_m3;
        let g = self.gravity.map_or(0.0, |g| g[0].hypot(g[1]));
        let cap = 0.5 * density * g * self.lattice.spacing_m;
        let continuity = self.scene.numerics.number_density == NumberDensityForm::Continuity;
        let (n0, c0) = (self.lattice.n0, self.scene.numerics.sound_speed_m_s);
        let cap_density = hydrostatic_number_density(n0, cap, density, c0);
        let st = &mut self.state;
        for i in 0..material {
            if !self.surface_points[i][0].is_nan() && st.pressure[i] > cap {
                st.pressure[i] = cap;
                if continuity {
                    st.number_density[i] = cap_density;
                }
            }
        }
    }

    /// Shepard smoothing of the interior pressure.
    pub(super) fn smooth_pressure(&mut self) {
        let material = self.state.material_count;
        let overburden = self.overburden_gravity();
        let ctx = stage_context!(self);
        let st = &mut self.state;
        let (blend, scratch) = (self.smoothing_blend, &mut self.pressure_scratch);
        let density = self.scene.material.density_kg_m3;
        let hydrostatic = (self.scene.numerics.pressure_gradient == PressureGradient::Consistent)
            .then(|| overburden.map(|g| density * g));
        let free = &st.free_surface;
        pressure::smooth(&ctx, &self.position_star, free, blend, hydrostatic, material, scratch, &mut st.pressure);
    }

    /// Wall pressure extrapolated from the material (Adami et al. 2012); ghosts copy their
    /// mirror wall particle's, plus the hydrostatic difference for the `consistent`
    /// gradient (which reads a linear field exactly, ghosts included). In a scene with
    /// moving walls each solid reads g − a of its wall (a rotating drum's centripetal
    /// acceleration); without them the same arithmetic as before.
    pub(super) fn wall_pressure(&mut self) {
        let (material, owners) = (self.state.material_count, self.state.owner_count());
        let ctx = stage_context!(self);
        let consistent = self.scene.numerics.pressure_gradient == PressureGradient::Consistent;
        let gravity = if consistent { self.overburden_gravity() } else { self.gravity.unwrap_or([0.0, 0.0]) };
        let hydrostatic_ghosts = consistent || self.scene.numerics.ghost_pressure == GhostPressure::Hydrostatic;
        let density = self.scene.material.density_kg_m3;
        let st = &mut self.state;
        let position = &self.position_star;
        if let Some(moving) = self.moving.as_mut() {
            let felt = &mut moving.effective_gravity;
            effective_gravity(&moving.poses, gravity, &st.wall_of, material, position, felt);
            pressure::extrapolate_to_moving_walls(&ctx, position, felt, density, material, owners, &mut st.pressure);
            if hydrostatic_ghosts {
                copy_to_ghosts_accelerated(&mut st.pressure, &st.mirror, (material, owners), position, felt, density);
            } else {
                copy_to_ghosts(&mut st.pressure, &st.mirror, owners);
            }
            return;
        }
        pressure::extrapolate_to_walls(&ctx, position, gravity, density, material, owners, &mut st.pressure);
        if hydrostatic_ghosts {
            copy_to_ghosts_hydrostatic(&mut st.pressure, &st.mirror, owners, position, gravity, density);
        } else {
            copy_to_ghosts(&mut st.pressure, &st.mirror, owners);
        }
    }
}
