//! The simulation: a pipeline assembled from the scene's named physics, holding only the
//! stages the scene calls for, and the step that reads like the algorithm:
//! neighbours → rheology → time step → gravity + viscous predictor → number density →
//! equation of state (free surface, noise control) → pressure corrector → integrate → guards.

mod checks;
mod integrate;

use crate::geometry::{Solid, discretise};
use crate::guards::GuardTrip;
use crate::kernel::LatticeConstants;
use crate::neighbours::{NeighbourList, Space};
use crate::reduce;
use crate::scene::{NoiseControl, RheologyKind, Scene, ViscousSolver};
use crate::stages::viscous::{Viscous, ViscousReport, explicit_limit};
use crate::stages::{
    StageContext, collision, copy_to_ghosts, mu_i, number_density, pressure, pressure_gradient, strain_rate,
    wall_velocity,
};
use crate::state::State;
pub use crate::statistics::{RunStatistics, StageTime};
use crate::timestep::{self, StepLimit};
use std::time::Instant;

/// Skin added to the neighbour radius so one list serves the predicted positions too, in l.
pub const SKIN_SPACINGS: f64 = 0.25;

/// What one step did.
#[derive(Debug, Clone, Copy)]
pub struct StepReport {
    pub dt_s: f64,
    pub limit: StepLimit,
    pub viscous: Option<ViscousReport>,
    pub max_speed_m_s: f64,
    pub kinetic_energy_j_per_m: f64,
}

enum Rheology {
    MuI(crate::scene::MuIParams),
    Newtonian,
}

/// A scene being simulated.
pub struct Simulation {
    pub scene: Scene,
    pub state: State,
    pub lattice: LatticeConstants,
    pub stats: RunStatistics,
    /// Work done by gravity on the material since t = 0, J per metre of depth.
    pub gravity_work_j_per_m: f64,
    /// Kinetic energy at t = 0, J/m.
    pub initial_kinetic_energy_j_per_m: f64,
    pub last_kinetic_energy_j_per_m: f64,
    space: Space,
    solid: Solid,
    neighbours: NeighbourList,
    gravity: Option<[f64; 2]>,
    rheology: Option<Rheology>,
    viscous: Option<Viscous>,
    free_surface_beta: Option<f64>,
    smoothing_blend: Option<f64>,
    /// Collision distance (m) and restitution of the particle collision stage.
    collision: Option<(f64, f64)>,
    gates: Vec<(f64, usize)>,
    active_gates: Vec<bool>,
    timers: Vec<StageTime>,
    position_star: Vec<[f64; 2]>,
    confining_pressure: Vec<f64>,
    /// First particle the last wall collision found past the wall-particle layer:
    /// (index, wall, position before correction, depth).
    last_crossing: Option<(usize, usize, [f64; 2], f64)>,
    /// Material positions the neighbour list was built at.
    list_positions: Vec<[f64; 2]>,
    solid_velocity: Vec<[f64; 2]>,
    velocity_star: Vec<[f64; 2]>,
    /// Output of the fused corrector (`explicit_corrector`), swapped with `velocity_star`.
    velocity_corrected: Vec<[f64; 2]>,
    /// Pressures read by the smoothing stage while it writes.
    pressure_scratch: Vec<f64>,
    last_max_acceleration: f64,
    particle_mass_kg_per_m: f64,
    /// Step of the last reordering by cell (None: not yet).
    last_reorder_step: Option<u64>,
}

// Stage timer slots, in pipeline order.
const T_NEIGHBOURS: usize = 0;
const T_STRAIN: usize = 1;
const T_RHEOLOGY: usize = 2;
const T_VISCOUS: usize = 3;
const T_DENSITY: usize = 4;
const T_EOS: usize = 5;
const T_FREE: usize = 6;
const T_SMOOTH: usize = 7;
const T_GRADIENT: usize = 8;
const T_INTEGRATE: usize = 9;
const T_GUARDS: usize = 10;
const T_WALL: usize = 11;
const T_COLLISION: usize = 12;
const T_REORDER: usize = 13;

impl Simulation {
    /// Builds particles and the pipeline of a validated scene.
    pub fn new(scene: &Scene) -> Self {
        let l = scene.numerics.particle_spacing_m;
        let lattice = LatticeConstants::new(l, scene.support_radius_m());
        let mut state = State::from_discretised(discretise(scene), l);
        let n = state.len();
        let gravity = scene.physics.gravity.as_ref().map(|_| scene.gravity_vector());
        let rheology = match scene.physics.rheology {
            RheologyKind::MuI => Some(Rheology::MuI(scene.mu_i.clone().expect("validated"))),
            RheologyKind::Newtonian => Some(Rheology::Newtonian),
            RheologyKind::None => None,
        };
        match &rheology {
            Some(Rheology::MuI(_)) => {
                state.viscosity = vec![0.0; n];
                state.strain_rate = vec![0.0; n];
                state.inertial_number = vec![0.0; n];
                state.friction = vec![0.0; n];
            }
            Some(Rheology::Newtonian) => {
                state.viscosity = vec![scene.newtonian.as_ref().expect("validated").viscosity_pa_s; n];
            }
            None => {}
        }
        let free_surface_beta = scene.physics.free_surface.then_some(scene.numerics.free_surface_beta);
        if free_surface_beta.is_some() {
            state.free_surface = vec![false; state.material_count];
        }
        let smoothing_blend = match scene.physics.noise_control {
            NoiseControl::PressureSmoothing => Some(scene.pressure_smoothing.as_ref().map_or(0.5, |p| p.blend)),
            NoiseControl::None => None,
        };
        let collision = scene.physics.particle_collision.then(|| {
            let p = scene.particle_collision.clone().unwrap_or_default();
            (p.distance_spacings * l, p.restitution)
        });
        let viscous = rheology.as_ref().map(|_| {
            let nm = &scene.numerics;
            let uniform = matches!(rheology, Some(Rheology::Newtonian));
            Viscous::new(nm.viscous_solver, nm.viscosity_mean, nm.cg_tolerance, nm.cg_max_iterations, uniform)
        });
        let mut gates: Vec<(f64, usize)> =
            scene.walls.iter().enumerate().filter_map(|(i, w)| w.remove_at_s.map(|t| (t, i))).collect();
        gates.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut active_gates = vec![false; scene.walls.len()];
        for (_, w) in &gates {
            active_gates[*w] = true;
        }
        let space = Space {
            period_x_m: scene.physics.periodic_x.then(|| scene.domain.max_m[0] - scene.domain.min_m[0]),
            min_m: scene.domain.min_m,
        };
        let density = scene.material.density_kg_m3;
        initial_hydrostatic_pressure(&mut state, density, gravity.map_or(0.0, |g| g[1].abs()));
        let mut timers: Vec<StageTime> = Vec::new();
        for name in [
            "neighbour_search",
            "strain_rate",
            "rheology",
            "viscous",
            "number_density",
            "equation_of_state",
            "free_surface",
            "pressure_smoothing",
            "pressure_gradient",
            "integrate",
            "guards",
            "wall_no_slip",
            "particle_collision",
            "reorder_by_cell",
        ] {
            timers.push(StageTime { name: name.to_string(), ..Default::default() });
        }
        let rheology_name = match &rheology {
            Some(Rheology::MuI(_)) => "mu_i_rheology",
            Some(Rheology::Newtonian) => "newtonian_rheology",
            None => "rheology",
        };
        timers[T_RHEOLOGY].name = rheology_name.to_string();
        timers[T_VISCOUS].name = match scene.numerics.viscous_solver {
            ViscousSolver::Implicit => "viscous_implicit_cg",
            ViscousSolver::Substep => "viscous_substep",
            ViscousSolver::Explicit => "viscous_explicit",
            // Only gravity is left in the predictor: the viscous term is in the corrector.
            ViscousSolver::ExplicitCorrector => "gravity_predictor",
        }
        .to_string();
        if scene.numerics.viscous_solver == ViscousSolver::ExplicitCorrector && rheology.is_some() {
            timers[T_GRADIENT].name = "pressure_gradient_and_viscous".to_string();
        }
        let mass = density * l * l;
        let ke = kinetic_energy(&state, mass);
        Self {
            scene: scene.clone(),
            state,
            lattice,
            stats: RunStatistics { dt_min_s: f64::INFINITY, ..Default::default() },
            gravity_work_j_per_m: 0.0,
            initial_kinetic_energy_j_per_m: ke,
            last_kinetic_energy_j_per_m: ke,
            space,
            solid: Solid::new(scene),
            neighbours: NeighbourList::default(),
            gravity,
            rheology,
            viscous,
            free_surface_beta,
            smoothing_blend,
            collision,
            gates,
            active_gates,
            timers,
            position_star: Vec::new(),
            confining_pressure: Vec::new(),
            last_crossing: None,
            list_positions: Vec::new(),
            solid_velocity: Vec::new(),
            velocity_star: Vec::new(),
            velocity_corrected: Vec::new(),
            pressure_scratch: Vec::new(),
            last_max_acceleration: gravity.map_or(0.0, |g| (g[0] * g[0] + g[1] * g[1]).sqrt()),
            particle_mass_kg_per_m: mass,
            last_reorder_step: None,
        }
    }

    /// Names of the stages this scene's pipeline runs, in order.
    pub fn stage_names(&self) -> Vec<String> {
        self.active_timer_slots().into_iter().map(|i| self.timers[i].name.clone()).collect()
    }

    fn active_timer_slots(&self) -> Vec<usize> {
        let mut slots = vec![T_NEIGHBOURS];
        if self.scene.numerics.reorder_interval_steps > 0 {
            slots.push(T_REORDER);
        }
        if self.viscous.is_some() {
            slots.push(T_WALL);
        }
        if matches!(self.rheology, Some(Rheology::MuI(_))) {
            slots.push(T_STRAIN);
            slots.push(T_RHEOLOGY);
        }
        if self.viscous.is_some() {
            slots.push(T_VISCOUS);
        }
        if self.collision.is_some() {
            slots.push(T_COLLISION);
        }
        slots.extend([T_DENSITY, T_EOS]);
        if self.free_surface_beta.is_some() {
            slots.push(T_FREE);
        }
        if self.smoothing_blend.is_some() {
            slots.push(T_SMOOTH);
        }
        slots.extend([T_GRADIENT, T_INTEGRATE, T_GUARDS]);
        slots
    }

    /// Wall time per stage so far (only stages that run).
    pub fn stage_times(&self) -> Vec<StageTime> {
        self.active_timer_slots().into_iter().map(|i| self.timers[i].clone()).collect()
    }

    /// Mass of one particle per metre of depth, kg/m.
    pub fn particle_mass_kg_per_m(&self) -> f64 {
        self.particle_mass_kg_per_m
    }

    fn timed<T>(&mut self, slot: usize, f: impl FnOnce(&mut Self) -> T) -> T {
        let start = Instant::now();
        let out = f(self);
        let t = &mut self.timers[slot];
        t.seconds += start.elapsed().as_secs_f64();
        t.calls += 1;
        out
    }

    /// Advances one step; `dt_cap` shortens it to land on an output time.
    pub fn step(&mut self, dt_cap: Option<f64>) -> Result<StepReport, GuardTrip> {
        let l = self.lattice.spacing_m;
        let density = self.scene.material.density_kg_m3;
        let c0 = self.scene.numerics.sound_speed_m_s;
        let n0 = self.lattice.n0;

        // Gates whose time has come are removed before the step.
        while self.gates.first().is_some_and(|g| g.0 <= self.state.time_s + 1e-12) {
            let (_, wall) = self.gates.remove(0);
            self.active_gates[wall] = false;
            self.state.remove_walls(&[wall]);
            self.list_positions.clear();
        }
        let material = self.state.material_count;
        let owners = self.state.owner_count();

        // One list serves several steps (a Verlet list): it is rebuilt only when some
        // particle has moved half the skin since the last build, or the particles changed.
        let skin = SKIN_SPACINGS * l;
        if self.list_positions.len() != material || 2.0 * self.displacement_since_build(&self.state.position) > skin {
            self.rebuild_neighbours(false);
        }

        // No-slip velocity of the solids, then the rheology at r^k, u^k, p^k.
        if self.viscous.is_some() {
            self.timed(T_WALL, |s| {
                let ctx = StageContext { lattice: &s.lattice, space: s.space, neighbours: &s.neighbours };
                wall_velocity::mirror_velocity(
                    &ctx,
                    &s.state.position,
                    &s.state.velocity,
                    material,
                    owners,
                    &s.state.mirror,
                    &mut s.solid_velocity,
                );
            });
        }
        if let Some(Rheology::MuI(params)) = &self.rheology {
            let params = params.clone();
            self.timed(T_STRAIN, |s| {
                let ctx = StageContext { lattice: &s.lattice, space: s.space, neighbours: &s.neighbours };
                s.confining_pressure.resize(material, 0.0);
                let entries = s.neighbours.start[material];
                strain_rate::strain_rate_norm(
                    &ctx,
                    &s.state.position,
                    &s.solid_velocity,
                    &s.state.pressure,
                    0.5 * density * s.gravity.map_or(0.0, |g| g[0].hypot(g[1])) * l,
                    s.scene.numerics.strain_rate_gradient,
                    &mut s.state.strain_rate[..material],
                    &mut s.confining_pressure,
                    s.viscous.as_mut().and_then(|v| v.weight_buffer(entries)),
                );
            });
            self.timed(T_RHEOLOGY, |s| {
                let st = &mut s.state;
                mu_i::apply(
                    &params,
                    density,
                    &s.confining_pressure[..material],
                    &st.strain_rate,
                    &mut st.inertial_number[..material],
                    &mut st.friction[..material],
                    &mut st.viscosity[..material],
                );
            });
        }

        // Time step.
        let viscous_limit = match &self.viscous {
            Some(v) if matches!(v.treatment, ViscousSolver::Explicit | ViscousSolver::ExplicitCorrector) => {
                let nu = reduce::max_by(material, |i| self.state.viscosity[i]).map_or(0.0, |(_, v)| v) / density;
                explicit_limit(self.lattice.laplacian_max_eigenvalue, nu)
            }
            _ => f64::INFINITY,
        };
        let (mut dt, mut limit) = timestep::choose(
            self.scene.numerics.dt_s,
            self.scene.numerics.courant,
            l,
            c0,
            viscous_limit,
            self.last_max_acceleration,
        );
        if let Some(cap) = dt_cap
            && cap < dt
            && cap > 0.0
        {
            dt = cap;
            limit = StepLimit::Schedule;
        }

        // Predictor: ũ = u + g Δt, then the viscous term.
        self.velocity_star.clear();
        self.velocity_star.extend_from_slice(&self.state.velocity[..material]);
        let mut viscous_report = None;
        self.timed(T_VISCOUS, |s| {
            if let Some(g) = s.gravity {
                for u in s.velocity_star.iter_mut() {
                    u[0] += g[0] * dt;
                    u[1] += g[1] * dt;
                }
            }
            if let Some(v) = s.viscous.as_mut().filter(|v| v.treatment != ViscousSolver::ExplicitCorrector) {
                let ctx = StageContext { lattice: &s.lattice, space: s.space, neighbours: &s.neighbours };
                viscous_report = Some(v.advance(
                    &ctx,
                    &s.state.position,
                    &s.state.viscosity,
                    material,
                    dt,
                    density,
                    &s.solid_velocity,
                    &mut s.velocity_star,
                ));
            }
        });

        // Predicted positions r* = r + u* Δt; a second build if motion outgrew the skin.
        self.position_star.clear();
        self.position_star.extend_from_slice(&self.state.position);
        for i in 0..material {
            let u = self.velocity_star[i];
            self.position_star[i][0] += u[0] * dt;
            self.position_star[i][1] += u[1] * dt;
        }
        if 2.0 * self.displacement_since_build(&self.position_star) > skin {
            self.stats.neighbour_rebuilds += 1;
            self.rebuild_neighbours(true);
        }
        if let Some((distance, restitution)) = self.collision {
            self.timed(T_COLLISION, |s| {
                let ctx = StageContext { lattice: &s.lattice, space: s.space, neighbours: &s.neighbours };
                collision::collide(&ctx, distance, restitution, dt, &mut s.velocity_star, &mut s.position_star);
            });
        }

        self.timed(T_DENSITY, |s| {
            let ctx = StageContext { lattice: &s.lattice, space: s.space, neighbours: &s.neighbours };
            number_density::number_density(&ctx, &s.position_star, &mut s.state.number_density[..material]);
        });
        self.timed(T_EOS, |s| {
            let st = &mut s.state;
            pressure::equation_of_state(&st.number_density[..material], n0, density, c0, &mut st.pressure[..material]);
        });
        if let Some(beta) = self.free_surface_beta {
            self.timed(T_FREE, |s| {
                let st = &mut s.state;
                pressure::free_surface(
                    &st.number_density[..material],
                    n0,
                    beta,
                    &mut st.free_surface,
                    &mut st.pressure[..material],
                );
            });
        }
        if let Some(blend) = self.smoothing_blend {
            self.timed(T_SMOOTH, |s| {
                let ctx = StageContext { lattice: &s.lattice, space: s.space, neighbours: &s.neighbours };
                let st = &mut s.state;
                let scratch = &mut s.pressure_scratch;
                pressure::smooth(&ctx, &s.position_star, &st.free_surface, blend, material, scratch, &mut st.pressure);
            });
        }
        self.timed(T_EOS, |s| {
            let ctx = StageContext { lattice: &s.lattice, space: s.space, neighbours: &s.neighbours };
            pressure::extrapolate_to_walls(
                &ctx,
                &s.position_star,
                s.gravity.unwrap_or([0.0, 0.0]),
                density,
                material,
                owners,
                &mut s.state.pressure,
            );
        });
        copy_to_ghosts(&mut self.state.pressure, &self.state.mirror, owners);

        // Corrector.
        self.timed(T_GRADIENT, |s| {
            let ctx = StageContext { lattice: &s.lattice, space: s.space, neighbours: &s.neighbours };
            let form = s.scene.numerics.pressure_gradient;
            match s.viscous.as_ref().filter(|v| v.treatment == ViscousSolver::ExplicitCorrector) {
                Some(v) => {
                    let viscous = pressure_gradient::FusedViscous {
                        viscosity: &s.state.viscosity,
                        mean: v.mean,
                        uniform: v.uniform_viscosity,
                        scale: dt / density * s.lattice.laplacian_coefficient(),
                        solid_velocity: &s.solid_velocity,
                    };
                    s.velocity_corrected.resize(material, [0.0; 2]);
                    pressure_gradient::correct_velocity_with_viscous(
                        &ctx,
                        form,
                        &s.position_star,
                        &s.state.pressure,
                        dt / density,
                        &viscous,
                        &s.velocity_star,
                        &mut s.velocity_corrected,
                    );
                    std::mem::swap(&mut s.velocity_star, &mut s.velocity_corrected);
                }
                None => pressure_gradient::correct_velocity(
                    &ctx,
                    form,
                    &s.position_star,
                    &s.state.pressure,
                    dt / density,
                    &mut s.velocity_star,
                ),
            }
        });

        let (max_accel, max_speed, ke, work) = self.timed(T_INTEGRATE, |s| {
            let settings = integrate::Integration {
                dt,
                gravity: s.gravity.unwrap_or([0.0, 0.0]),
                mass: s.particle_mass_kg_per_m,
                space: s.space,
                solid: (!s.scene.walls.is_empty()).then_some(&s.solid),
                active_gates: &s.active_gates,
                spacing: s.lattice.spacing_m,
            };
            let st = &mut s.state;
            let out = integrate::integrate(&settings, &s.velocity_star, &mut st.velocity, &mut st.position);
            s.last_crossing = out.first_crossing;
            s.stats.wall_collisions += out.wall_collisions;
            (out.max_acceleration, out.max_speed, out.kinetic_energy, out.gravity_work)
        });
        self.last_max_acceleration = max_accel;
        self.gravity_work_j_per_m += work;
        self.last_kinetic_energy_j_per_m = ke;
        self.state.time_s += dt;
        self.state.step += 1;

        let compression = self.timed(T_GUARDS, |s| s.check_guards(max_speed))?;

        let st = &mut self.stats;
        st.steps += 1;
        st.particle_steps += material as u64;
        st.dt_min_s = st.dt_min_s.min(dt);
        st.dt_max_s = st.dt_max_s.max(dt);
        st.dt_mean_s += (dt - st.dt_mean_s) / st.steps as f64;
        *st.dt_limits.entry(format!("{limit:?}").to_lowercase()).or_insert(0) += 1;
        st.max_compression = st.max_compression.max(compression.0);
        st.max_density_deviation = st.max_density_deviation.max(compression.1);
        st.max_speed_m_s = st.max_speed_m_s.max(max_speed);
        st.mean_neighbours = self.neighbours.mean_count(material);
        if let Some(v) = viscous_report {
            st.viscous_iterations_total += v.iterations as u64;
            st.viscous_iterations_max = st.viscous_iterations_max.max(v.iterations);
            st.viscous_substeps_total += v.substeps as u64;
            if !v.converged {
                st.viscous_unconverged_steps += 1;
            }
        }
        Ok(StepReport {
            dt_s: dt,
            limit,
            viscous: viscous_report,
            max_speed_m_s: max_speed,
            kinetic_energy_j_per_m: ke,
        })
    }
}

/// Σ ½ m |u|² over material particles, J per metre of depth.
pub fn kinetic_energy(state: &State, mass: f64) -> f64 {
    0.5 * mass * reduce::sum(state.material_count, |i| state.velocity[i][0].powi(2) + state.velocity[i][1].powi(2))
}

/// Starts material particles at the hydrostatic pressure of the lattice column above
/// them, so that the first rheology evaluation sees confinement instead of p = 0.
fn initial_hydrostatic_pressure(state: &mut State, density: f64, gravity_normal: f64) {
    if gravity_normal == 0.0 {
        return;
    }
    let l = state.spacing_m;
    let mut columns: std::collections::HashMap<i64, Vec<(f64, usize)>> = Default::default();
    for i in 0..state.material_count {
        let p = state.position[i];
        columns.entry((p[0] / l).round() as i64).or_default().push((p[1], i));
    }
    for particles in columns.values_mut() {
        particles.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (rank, (_, i)) in particles.iter().enumerate() {
            state.pressure[*i] = density * gravity_normal * (rank as f64 + 0.5) * l;
        }
    }
}

impl Simulation {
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
        self.last_reorder_step = Some(self.state.step);
        self.stats.reorders += 1;
    }

    /// Builds the neighbour list at the current (`predicted = false`) or predicted positions.
    fn rebuild_neighbours(&mut self, predicted: bool) {
        let (material, owners) = (self.state.material_count, self.state.owner_count());
        let radius = self.lattice.support_radius_m + SKIN_SPACINGS * self.lattice.spacing_m;
        // Reordering is due at the first build `reorder_interval_steps` after the last one.
        let interval = self.scene.numerics.reorder_interval_steps as u64;
        if interval > 0 && self.last_reorder_step.is_none_or(|s| self.state.step >= s + interval) {
            self.timed(T_REORDER, |s| s.reorder_by_cell(predicted));
        }
        self.timed(T_NEIGHBOURS, |s| {
            let position = if predicted { &s.position_star } else { &s.state.position };
            s.neighbours.build(position, material, owners, radius, s.space);
            s.list_positions.clear();
            s.list_positions.extend_from_slice(&position[..material]);
        });
        self.stats.neighbour_builds += 1;
    }

    /// Largest particle acceleration of the last step, m/s².
    pub fn last_max_acceleration(&self) -> f64 {
        self.last_max_acceleration
    }
}
