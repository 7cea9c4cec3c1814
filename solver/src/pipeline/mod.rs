//! The simulation: a pipeline assembled from the scene's named physics, holding only the
//! stages the scene calls for (`stage.rs`), and the step that reads like the algorithm.
//! Each stage is one method in the file of its family: `neighbours.rs`, `rheology.rs`,
//! `predictor.rs`, `pressure.rs`, `corrector.rs`, `integrate.rs`, `checks.rs`.

/// The stage context of a simulation, borrowing only its lattice, space and neighbour
/// list (so a stage can write the simulation's other fields while it reads them).
macro_rules! stage_context {
    ($sim:expr) => {
        $crate::stages::StageContext { lattice: &$sim.lattice, space: $sim.space, neighbours: &$sim.neighbours }
    };
}

/// The stage context of the viscous side (wall mirror, strain rate, viscous operator): the
/// same list, with the lattice constants of `numerics.viscous_support_ratio`.
macro_rules! viscous_stage_context {
    ($sim:expr) => {
        $crate::stages::StageContext { lattice: &$sim.lattice_viscous, space: $sim.space, neighbours: &$sim.neighbours }
    };
}

mod checks;
mod corrector;
mod inflow;
mod integrate;
mod neighbours;
mod outflow;
mod predictor;
mod pressure;
mod rheology;
mod shifting;
mod stage;
mod walls;

pub use inflow::Emissions;
pub use outflow::Removals;
pub use stage::{Stage, StagePlan};

use crate::geometry::{Solid, discretise};
use crate::guards::GuardTrip;
use crate::kernel::LatticeConstants;
use crate::neighbours::{NeighbourList, Space};
use crate::reduce;
use crate::ringing::PressureRinging;
use crate::scene::{CompressionCorrection, NoiseControl, NumberDensityForm, RheologyKind, Scene};
use crate::stages::compression::CompressionGains;
use crate::stages::continuity_density::hydrostatic_number_density;
use crate::stages::mu_i::FrictionCurve;
use crate::stages::surface_fill;
use crate::stages::viscous::{Viscous, ViscousReport};
use crate::state::State;
pub use crate::statistics::{RunStatistics, StageTime};
use crate::timestep::StepLimit;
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
    MuI(FrictionCurve),
    Newtonian,
}

/// A scene being simulated.
pub struct Simulation {
    pub scene: Scene,
    pub state: State,
    pub lattice: LatticeConstants,
    /// The lattice constants of the viscous side, at `numerics.viscous_support_ratio`
    /// (the same as `lattice` where the scene does not name it).
    pub lattice_viscous: LatticeConstants,
    pub stats: RunStatistics,
    /// Work done by gravity on the material since t = 0, J per metre of depth.
    pub gravity_work_j_per_m: f64,
    /// Kinetic energy at t = 0, J/m.
    pub initial_kinetic_energy_j_per_m: f64,
    pub last_kinetic_energy_j_per_m: f64,
    /// Material removed through the outlets and across the domain's edge.
    pub removals: Removals,
    /// Material emitted by the inlets.
    pub emissions: Emissions,
    /// The oscillation of the material's mean pressure about its running mean.
    pub ringing: PressureRinging,
    plan: StagePlan,
    space: Space,
    solid: Solid,
    neighbours: NeighbourList,
    gravity: Option<[f64; 2]>,
    rheology: Option<Rheology>,
    viscous: Option<Viscous>,
    free_surface_beta: f64,
    smoothing_blend: f64,
    /// Collision distance (m) and restitution of the particle collision stage.
    collision: (f64, f64),
    gates: Vec<(f64, usize)>,
    active_gates: Vec<bool>,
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
    /// n^k read by the continuity density while it writes n^{k+1}.
    density_previous: Vec<f64>,
    /// Kernel sum Σ w of the continuity density's pass (free-surface detection).
    kernel_sum: Vec<f64>,
    /// Surface point of each material particle (`stages/surface_points.rs`).
    surface_points: Vec<[f64; 2]>,
    /// Virtual column above each particle of the outer surface layer (`stages/surface_fill.rs`).
    fill_columns: Vec<surface_fill::Column>,
    /// Each material particle's last ∇p of the `consistent` gradient, Pa/m.
    pressure_gradient_memory: Vec<[f64; 2]>,
    /// Kernel sum, ∇C (and ∇n with the continuity density) of the particle-shifting stage.
    shift_concentration: Vec<crate::stages::shifting::Concentration>,
    /// δr of the particle-shifting stage, m.
    shift: Vec<[f64; 2]>,
    last_max_acceleration: f64,
    /// (n*/n0 − 1, |n/n0 − 1|) of the last step's interior, for the `compression` probe.
    last_compression: (f64, f64),
    particle_mass_kg_per_m: f64,
    /// Step of the last reordering by cell (None: not yet).
    last_reorder_step: Option<u64>,
    /// Walls with a prescribed motion (None: every wall stays put).
    moving: Option<walls::MovingWalls>,
    /// The operators' gains for the layer's own compression (`numerics.compression_correction`).
    compression: Option<CompressionGains>,
    /// u* before the viscous term, where the compression correction scales its increment.
    velocity_before_viscous: Vec<[f64; 2]>,
}

/// p = ρ g (y_top + l/2 − y) under the top particle of each lattice column (columns
/// found from x − x_origin by floor, so every column of the lattice is its own).
fn overburden_pressure(state: &mut State, density: f64, gravity_normal: f64, x_origin: f64) {
    let l = state.spacing_m;
    let column = |p: [f64; 2]| ((p[0] - x_origin) / l).floor() as i64;
    let mut top: std::collections::HashMap<i64, f64> = Default::default();
    for i in 0..state.material_count {
        let p = state.position[i];
        let y = top.entry(column(p)).or_insert(f64::MIN);
        *y = y.max(p[1]);
    }
    for i in 0..state.material_count {
        let p = state.position[i];
        state.pressure[i] = density * gravity_normal * (top[&column(p)] + 0.5 * l - p[1]);
    }
}

impl Simulation {
    /// Builds particles and the pipeline of a validated scene.
    pub fn new(scene: &Scene) -> Self {
        let l = scene.numerics.particle_spacing_m;
        let shape = scene.numerics.kernel;
        let lattice = LatticeConstants::with_shape(l, scene.support_radius_m(), shape);
        let lattice_viscous = match scene.numerics.viscous_support_ratio {
            Some(ratio) => LatticeConstants::with_shape(l, ratio * l, shape),
            None => lattice,
        };
        let plan = StagePlan::for_scene(scene);
        let mut state = State::from_discretised(discretise(scene), l);
        let n = state.len();
        let heights = state.position[..state.material_count].iter().map(|r| r[1]);
        let (low, high) = heights.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
        let ringing =
            PressureRinging::new(if high >= low { high - low + l } else { 0.0 }, scene.numerics.sound_speed_m_s);
        let gravity = scene.physics.gravity.as_ref().map(|_| scene.gravity_vector());
        let rheology = match scene.physics.rheology {
            RheologyKind::MuI => Some(Rheology::MuI(FrictionCurve::new(scene.mu_i.as_ref().expect("validated")))),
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
        if plan.runs(Stage::FreeSurface) {
            state.free_surface = vec![false; state.material_count];
        }
        let smoothing_blend = match scene.physics.noise_control {
            NoiseControl::PressureSmoothing => scene.pressure_smoothing.as_ref().map_or(0.5, |p| p.blend),
            NoiseControl::None => 0.0,
        };
        let collision = scene.particle_collision.clone().unwrap_or_default();
        let viscous = rheology.as_ref().map(|_| {
            let nm = &scene.numerics;
            let uniform = matches!(rheology, Some(Rheology::Newtonian));
            Viscous::new(
                &lattice_viscous,
                (nm.viscous_solver, nm.viscous_operator),
                nm.viscosity_mean,
                nm.cg_tolerance,
                nm.cg_max_iterations,
                uniform,
            )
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
        let gravity_normal = gravity.map_or(0.0, |g| g[1].abs());
        if scene.numerics.number_density == NumberDensityForm::Continuity {
            // The continuity density starts at the density of the pressure under the
            // column above, so a layer at rest starts in equilibrium.
            overburden_pressure(&mut state, density, gravity_normal, crate::geometry::lattice_origin(scene)[0]);
            let (n0, c0) = (lattice.n0, scene.numerics.sound_speed_m_s);
            for i in 0..state.material_count {
                state.number_density[i] = hydrostatic_number_density(n0, state.pressure[i], density, c0);
            }
        } else {
            initial_hydrostatic_pressure(&mut state, density, gravity_normal);
        }
        let mass = density * l * l;
        let moving = walls::MovingWalls::for_scene(scene, &state.position);
        let ke = kinetic_energy(&state, mass);
        let removals = Removals::new(state.material_count, scene.outlets.len());
        // The consistent gradient's memory starts at the overburden's ∇p = ρ g_y.
        let g_normal = gravity.map_or(0.0, |g| g[1]);
        let pressure_gradient_memory = match scene.numerics.pressure_gradient {
            crate::scene::PressureGradient::Consistent => vec![[0.0, density * g_normal]; state.material_count],
            _ => Vec::new(),
        };
        let compression = (scene.numerics.compression_correction == CompressionCorrection::SelfWeight).then(|| {
            let stiffness_pa = density * scene.numerics.sound_speed_m_s.powi(2);
            CompressionGains::new(&lattice, &lattice_viscous, stiffness_pa)
        });
        Self {
            scene: scene.clone(),
            state,
            lattice,
            lattice_viscous,
            stats: RunStatistics { dt_min_s: f64::INFINITY, ..Default::default() },
            ringing,
            gravity_work_j_per_m: 0.0,
            initial_kinetic_energy_j_per_m: ke,
            last_kinetic_energy_j_per_m: ke,
            removals,
            emissions: Emissions::new(scene.inlets.len(), l, n),
            plan,
            space,
            solid: Solid::new(scene),
            neighbours: NeighbourList::default(),
            gravity,
            rheology,
            viscous,
            free_surface_beta: scene.numerics.free_surface_beta,
            smoothing_blend,
            collision: (collision.distance_spacings * l, collision.restitution),
            gates,
            active_gates,
            position_star: Vec::new(),
            confining_pressure: Vec::new(),
            last_crossing: None,
            list_positions: Vec::new(),
            solid_velocity: Vec::new(),
            velocity_star: Vec::new(),
            velocity_corrected: Vec::new(),
            pressure_scratch: Vec::new(),
            density_previous: Vec::new(),
            kernel_sum: Vec::new(),
            pressure_gradient_memory,
            surface_points: Vec::new(),
            fill_columns: Vec::new(),
            shift_concentration: Vec::new(),
            shift: Vec::new(),
            last_compression: (0.0, 0.0),
            last_max_acceleration: gravity.map_or(0.0, |g| (g[0] * g[0] + g[1] * g[1]).sqrt()),
            particle_mass_kg_per_m: mass,
            last_reorder_step: None,
            moving,
            compression,
            velocity_before_viscous: Vec::new(),
        }
    }

    /// Advances one step; `dt_cap` shortens it to land on an output time.
    pub fn step(&mut self, dt_cap: Option<f64>) -> Result<StepReport, GuardTrip> {
        self.remove_due_gates();
        self.run(Stage::MoveWalls, Self::move_walls);
        self.refresh_neighbours();

        // Rheology at r^k, u^k, p^k.
        self.run(Stage::WallNoSlip, Self::wall_no_slip);
        self.run(Stage::StrainRate, Self::strain_rate);
        self.run(Stage::Rheology, Self::rheology);

        // Predictor: ũ = u + g Δt with the viscous term, r* = r + u* Δt.
        let (dt, limit) = self.time_step(dt_cap);
        let viscous = self.timed(Stage::Predictor, |s| s.predict_velocity(dt));
        self.run(Stage::ViscousCompression, Self::correct_viscous_compression);
        self.run(Stage::ArtificialViscosity, |s| s.artificial_viscosity(dt));
        self.predict_positions(dt);
        self.run(Stage::ParticleCollision, |s| s.collide(dt));

        // Pressure at r*.
        self.run(Stage::NumberDensity, |s| s.number_density(dt));
        self.run(Stage::SurfaceFill, Self::fill_surface);
        self.run(Stage::EquationOfState, Self::equation_of_state);
        self.run(Stage::FreeSurface, Self::free_surface);
        self.run(Stage::SurfacePoints, Self::place_surface_points);
        self.run(Stage::PressureSmoothing, Self::smooth_pressure);
        self.run(Stage::WallPressure, Self::wall_pressure);

        // Corrector and integration.
        self.run(Stage::PressureGradient, |s| s.correct_velocity(dt));
        let moved = self.timed(Stage::Integrate, |s| s.integrate(dt));
        self.run(Stage::ParticleShifting, |s| s.shift_particles(dt));
        self.run(Stage::Outlets, Self::drain_outlets);
        self.run(Stage::Inlets, |s| s.feed_inlets(dt));
        let readings =
            self.timed(Stage::Guards, |s| s.check_guards(moved.max_speed)).map_err(|trip| self.with_ringing(trip))?;

        self.record_step(dt, limit, readings, moved.max_speed, viscous);
        Ok(StepReport {
            dt_s: dt,
            limit,
            viscous,
            max_speed_m_s: moved.max_speed,
            kinetic_energy_j_per_m: moved.kinetic_energy,
        })
    }

    /// Names of the stages this scene's pipeline runs, in order.
    pub fn stage_names(&self) -> Vec<String> {
        self.plan.names()
    }

    /// Wall time per stage so far (only stages that run).
    pub fn stage_times(&self) -> Vec<StageTime> {
        self.plan.times().to_vec()
    }

    /// Mass of one particle per metre of depth, kg/m.
    pub fn particle_mass_kg_per_m(&self) -> f64 {
        self.particle_mass_kg_per_m
    }

    /// Largest particle acceleration of the last step, m/s².
    pub fn last_max_acceleration(&self) -> f64 {
        self.last_max_acceleration
    }

    /// Largest interior compression n*/n0 − 1 and |n/n0 − 1| of the last step (0 before
    /// the first).
    pub fn last_compression(&self) -> (f64, f64) {
        self.last_compression
    }

    /// Runs `f` as `stage` if the plan has it, timing it.
    fn run<T>(&mut self, stage: Stage, f: impl FnOnce(&mut Self) -> T) -> Option<T> {
        self.plan.runs(stage).then(|| self.timed(stage, f))
    }

    /// Runs `f` as `stage`, which the plan must have, timing it.
    fn timed<T>(&mut self, stage: Stage, f: impl FnOnce(&mut Self) -> T) -> T {
        let start = Instant::now();
        let out = f(self);
        self.plan.record(stage, start.elapsed().as_secs_f64());
        out
    }

    /// Gates whose time has come are removed before the step.
    fn remove_due_gates(&mut self) {
        while self.gates.first().is_some_and(|g| g.0 <= self.state.time_s + 1e-12) {
            let (_, wall) = self.gates.remove(0);
            self.active_gates[wall] = false;
            self.state.remove_walls(&[wall]);
            self.list_positions.clear();
        }
    }
}

/// Σ ½ m |u|² over material particles, J per metre of depth.
pub fn kinetic_energy(state: &State, mass: f64) -> f64 {
    0.5 * mass * reduce::sum(state.material_count, |i| state.velocity[i][0].powi(2) + state.velocity[i][1].powi(2))
}

/// Starts material particles at the hydrostatic pressure of the lattice column above
/// them, so that the first rheology evaluation sees confinement instead of p = 0.
/// (The paper's scheme keeps this start, and its bits; columns are keyed by rounding x/l,
/// which at half-integer x/l can merge two lattice columns. The continuity density, which
/// keeps its initial pressure for the whole run, starts from `overburden_pressure`.)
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
