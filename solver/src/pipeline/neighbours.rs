//! The neighbour-search stage: the step's one Verlet list, rebuilt when some particle has
//! moved half the skin since the last build, and the reordering of material particles by
//! cell that rides on a build.

use super::{SKIN_SPACINGS, Simulation, Stage};
use crate::reduce;

impl Simulation {
    /// Rebuilds the list at r^k when motion outgrew the skin or the particles changed.
    pub(super) fn refresh_neighbours(&mut self) {
        let skin = SKIN_SPACINGS * self.lattice.spacing_m;
        let stale = self.list_positions.len() != self.state.material_count
            || 2.0 * self.displacement_since_build(&self.state.position) > skin
            || 2.0 * self.wall_displacement_since_build() > skin;
        if stale {
            self.rebuild_neighbours(false);
        }
    }

    /// Rebuilds the list at r* when the predicted motion outgrew the skin (a second build).
    pub(super) fn refresh_neighbours_predicted(&mut self) {
        let skin = SKIN_SPACINGS * self.lattice.spacing_m;
        if 2.0 * self.displacement_since_build(&self.position_star) > skin {
            self.stats.neighbour_rebuilds += 1;
            self.rebuild_neighbours(true);
        }
    }

    /// Largest distance (m) a material particle at `position` is from where the neighbour
    /// list was built (minimum image along a periodic x).
    fn displacement_since_build(&self, position: &[[f64; 2]]) -> f64 {
        let built = &self.list_positions;
        let space = self.space;
        reduce::max_by(built.len(), |i| {
            let d = space.delta(built[i], position[i]);
            (d[0] * d[0] + d[1] * d[1]).sqrt()
        })
        .map_or(0.0, |(_, v)| v)
    }

    /// Largest distance (m) a solid particle of a moving wall is from where the neighbour
    /// list was built (0 without moving walls; infinite when the solids changed).
    fn wall_displacement_since_build(&self) -> f64 {
        let Some(moving) = &self.moving else { return 0.0 };
        let solids = &self.state.position[self.state.material_count..];
        let built = &moving.list_positions;
        if built.len() != solids.len() {
            return f64::INFINITY;
        }
        reduce::max_by(built.len(), |i| {
            let d = [solids[i][0] - built[i][0], solids[i][1] - built[i][1]];
            (d[0] * d[0] + d[1] * d[1]).sqrt()
        })
        .map_or(0.0, |(_, v)| v)
    }

    /// Lists the material particles row by row on a grid of spacing l (the order a scene's
    /// lattice starts in), carrying every per-particle value and the viscous solve's warm
    /// start along. Cells of the neighbour search's size (4.25 l) were measured slower:
    /// 1.1e6 against 1.4e6 particle-steps/s at 10⁵ particles (`benches/reorder.rs`).
    /// With `predicted`, the predictor's r* and u* (live during the step) move too.
    fn reorder_by_cell(&mut self, predicted: bool) {
        let material = self.state.material_count;
        let cell = self.lattice.spacing_m;
        let position = if predicted { &self.position_star } else { &self.state.position };
        let order = crate::neighbours::cell_order(&position[..material], cell);
        self.state.reorder_material(&order);
        if predicted {
            let moved: Vec<[f64; 2]> = order.iter().map(|&o| self.position_star[o as usize]).collect();
            self.position_star[..material].copy_from_slice(&moved);
            self.velocity_star = order.iter().map(|&o| self.velocity_star[o as usize]).collect();
        }
        if let Some(v) = self.viscous.as_mut() {
            v.reorder_warm_start(&order);
        }
        if self.pressure_gradient_memory.len() == material {
            self.pressure_gradient_memory = order.iter().map(|&o| self.pressure_gradient_memory[o as usize]).collect();
        }
        self.last_reorder_step = Some(self.state.step);
        self.stats.reorders += 1;
    }

    /// Builds the neighbour list at the current (`predicted = false`) or predicted positions.
    fn rebuild_neighbours(&mut self, predicted: bool) {
        let (material, owners) = (self.state.material_count, self.state.owner_count());
        let radius = self.lattice.support_radius_m + SKIN_SPACINGS * self.lattice.spacing_m;
        // Reordering is due at the first build `reorder_interval_steps` after the last one.
        let interval = self.scene.numerics.reorder_interval_steps as u64;
        if self.last_reorder_step.is_none_or(|s| self.state.step >= s + interval) {
            self.run(Stage::ReorderByCell, |s| s.reorder_by_cell(predicted));
        }
        self.timed(Stage::NeighbourSearch, |s| {
            let position = if predicted { &s.position_star } else { &s.state.position };
            s.neighbours.build(position, material, owners, radius, s.space);
            s.list_positions.clear();
            s.list_positions.extend_from_slice(&position[..material]);
            if let Some(moving) = s.moving.as_mut() {
                moving.list_positions.clear();
                moving.list_positions.extend_from_slice(&position[material..]);
            }
        });
        self.stats.neighbour_builds += 1;
    }
}
