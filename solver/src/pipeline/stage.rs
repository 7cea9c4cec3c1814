//! The stages a step can run, in step order, and the plan: which of them this scene's
//! pipeline runs (decided once, when the `Simulation` is built) and the wall time of each.

use crate::scene::{
    CompressionCorrection, GhostPressure, NoiseControl, NumberDensityForm, ParticleShifting, RheologyKind, Scene,
    SurfaceRepulsion, ViscousOperator, ViscousSolver, WallMirror,
};
use crate::statistics::StageTime;

/// One stage of the WC-MPS step. The order of the variants is the order of the step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Solids of the moving walls put at their pose of the step's time (`walls.motion`).
    MoveWalls,
    /// Relisting of the material particles by cell (`numerics.reorder_interval_steps`).
    ReorderByCell,
    /// The step's one neighbour list (a Verlet list, rebuilt when motion outgrows the skin).
    NeighbourSearch,
    /// Mirrored no-slip velocity of the wall and ghost particles.
    WallNoSlip,
    /// Strain-rate norm |ε| and the rheology's confining pressure.
    StrainRate,
    /// μ(I) friction, inertial number and effective viscosity.
    Rheology,
    /// ũ = u + g Δt and the viscous term (or gravity only).
    Predictor,
    /// The viscous increment scaled for the layer's own compression
    /// (`numerics.compression_correction`).
    ViscousCompression,
    /// Artificial viscosity of approaching pairs on u* (`numerics.artificial_viscosity`).
    ArtificialViscosity,
    /// MPS particle collision on u*, r* (`physics.particle_collision`).
    ParticleCollision,
    /// Number density n*: the kernel sum at r*, or the continuity equation.
    NumberDensity,
    /// The kernel sum completed above the outer surface layer (`numerics.surface_fill`).
    SurfaceFill,
    /// Tait equation of state, clipped at 0.
    EquationOfState,
    /// Free-surface detection n* < β n0 → p = 0.
    FreeSurface,
    /// Surface points, p = 0 outside the outer surface layer (`numerics.surface_points`).
    SurfacePoints,
    /// Shepard smoothing of the pressure (`physics.noise_control = "pressure_smoothing"`).
    PressureSmoothing,
    /// Wall pressure extrapolated from the material, copied to the ghosts.
    WallPressure,
    /// u** = u* − Δt ∇p / ρ (with the viscous term for `explicit_corrector`).
    PressureGradient,
    /// u^{k+1}, r^{k+1}, wall collision and the step's reductions.
    Integrate,
    /// Shifts r^{k+1} down the concentration gradient (`numerics.particle_shifting`).
    ParticleShifting,
    /// Removal of the material in an outlet or outside the domain (`[[outlets]]`).
    Outlets,
    /// Rows of material emitted by the inlets, their buffers held (`[[inlets]]`).
    Inlets,
    /// The runtime guards.
    Guards,
}

impl Stage {
    /// Every stage, in step order.
    pub const ALL: [Stage; 23] = [
        Stage::MoveWalls,
        Stage::ReorderByCell,
        Stage::NeighbourSearch,
        Stage::WallNoSlip,
        Stage::StrainRate,
        Stage::Rheology,
        Stage::Predictor,
        Stage::ViscousCompression,
        Stage::ArtificialViscosity,
        Stage::ParticleCollision,
        Stage::NumberDensity,
        Stage::SurfaceFill,
        Stage::EquationOfState,
        Stage::FreeSurface,
        Stage::SurfacePoints,
        Stage::PressureSmoothing,
        Stage::WallPressure,
        Stage::PressureGradient,
        Stage::Integrate,
        Stage::ParticleShifting,
        Stage::Outlets,
        Stage::Inlets,
        Stage::Guards,
    ];

    /// Whether a scene's pipeline runs this stage.
    pub fn runs_for(self, scene: &Scene) -> bool {
        let rheology = scene.physics.rheology != RheologyKind::None;
        match self {
            Stage::ReorderByCell => scene.numerics.reorder_interval_steps > 0,
            Stage::WallNoSlip => rheology,
            Stage::StrainRate | Stage::Rheology => scene.physics.rheology == RheologyKind::MuI,
            Stage::ParticleCollision => scene.physics.particle_collision,
            Stage::ArtificialViscosity => scene.numerics.artificial_viscosity > 0.0,
            Stage::ViscousCompression => {
                rheology && scene.numerics.compression_correction == CompressionCorrection::SelfWeight
            }
            Stage::FreeSurface => scene.physics.free_surface,
            Stage::SurfacePoints => scene.numerics.surface_points,
            Stage::SurfaceFill => scene.numerics.surface_fill,
            Stage::ParticleShifting => scene.numerics.particle_shifting == ParticleShifting::Fickian,
            Stage::PressureSmoothing => scene.physics.noise_control == NoiseControl::PressureSmoothing,
            Stage::WallPressure => !scene.walls.is_empty(),
            Stage::Outlets => !scene.outlets.is_empty(),
            Stage::Inlets => !scene.inlets.is_empty(),
            Stage::MoveWalls => scene.walls.iter().any(|w| w.motion.is_some()),
            Stage::NeighbourSearch
            | Stage::Predictor
            | Stage::NumberDensity
            | Stage::EquationOfState
            | Stage::PressureGradient
            | Stage::Integrate
            | Stage::Guards => true,
        }
    }

    /// The stage's name in the manifest, which says the method where the scene picks one.
    pub fn name(self, scene: &Scene) -> &'static str {
        let rheology = scene.physics.rheology != RheologyKind::None;
        let solver = scene.numerics.viscous_solver;
        match self {
            Stage::ReorderByCell => "reorder_by_cell",
            Stage::MoveWalls => "move_walls",
            Stage::NeighbourSearch => "neighbour_search",
            Stage::WallNoSlip => match scene.numerics.wall_mirror {
                WallMirror::ShepardMean => "wall_no_slip",
                WallMirror::Linear => "wall_no_slip_linear",
            },
            Stage::StrainRate => "strain_rate",
            Stage::Rheology => match scene.mu_i.as_ref().map(|m| m.law) {
                Some(crate::scene::FrictionLaw::PartiallyRegularised) => "mu_i_rheology_partially_regularised",
                _ => "mu_i_rheology",
            },
            Stage::Predictor if !rheology => "gravity_predictor",
            Stage::Predictor if scene.numerics.viscous_operator == ViscousOperator::FullStress => match solver {
                ViscousSolver::Implicit => "viscous_implicit_cg_full_stress",
                ViscousSolver::Substep => "viscous_substep_full_stress",
                ViscousSolver::Explicit => "viscous_explicit_full_stress",
                ViscousSolver::ExplicitCorrector => "gravity_predictor",
            },
            Stage::Predictor => match solver {
                ViscousSolver::Implicit => "viscous_implicit_cg",
                ViscousSolver::Substep => "viscous_substep",
                ViscousSolver::Explicit => "viscous_explicit",
                // Only gravity is left in the predictor: the viscous term is in the corrector.
                ViscousSolver::ExplicitCorrector => "gravity_predictor",
            },
            Stage::ArtificialViscosity => "artificial_viscosity",
            Stage::ViscousCompression => "viscous_compression_correction",
            Stage::ParticleCollision => "particle_collision",
            Stage::NumberDensity => match scene.numerics.number_density {
                NumberDensityForm::Summation => "number_density",
                NumberDensityForm::Continuity => "continuity_density",
            },
            Stage::EquationOfState => "equation_of_state",
            Stage::FreeSurface => "free_surface",
            Stage::SurfacePoints => "surface_points",
            Stage::SurfaceFill => "surface_fill",
            Stage::PressureSmoothing => "pressure_smoothing",
            Stage::WallPressure => match scene.numerics.ghost_pressure {
                GhostPressure::Copied => "wall_pressure",
                GhostPressure::Hydrostatic => "wall_pressure_hydrostatic_ghosts",
            },
            Stage::PressureGradient if rheology && solver == ViscousSolver::ExplicitCorrector => {
                "pressure_gradient_and_viscous"
            }
            Stage::PressureGradient => {
                let corrected = scene.numerics.compression_correction == CompressionCorrection::SelfWeight;
                match (corrected, scene.numerics.surface_repulsion == SurfaceRepulsion::Tangential) {
                    (false, false) => "pressure_gradient",
                    (true, false) => "pressure_gradient_compression_corrected",
                    (false, true) => "pressure_gradient_tangential_surface_repulsion",
                    (true, true) => "pressure_gradient_compression_corrected_tangential_surface_repulsion",
                }
            }
            Stage::Integrate => "integrate",
            Stage::ParticleShifting => "particle_shifting",
            Stage::Outlets => "outlets",
            Stage::Inlets => "inlets",
            Stage::Guards => "guards",
        }
    }
}

/// The stages a pipeline runs, in step order, with the wall time of each.
#[derive(Debug, Clone)]
pub struct StagePlan {
    /// Index into `times` of each stage of `Stage::ALL`, None where it does not run.
    slot: [Option<usize>; Stage::ALL.len()],
    times: Vec<StageTime>,
}

impl StagePlan {
    /// The plan of a validated scene.
    pub fn for_scene(scene: &Scene) -> Self {
        let mut slot = [None; Stage::ALL.len()];
        let mut times = Vec::new();
        for stage in Stage::ALL.into_iter().filter(|s| s.runs_for(scene)) {
            slot[stage as usize] = Some(times.len());
            times.push(StageTime { name: stage.name(scene).to_string(), ..Default::default() });
        }
        Self { slot, times }
    }

    /// Whether the pipeline runs `stage`.
    #[inline]
    pub fn runs(&self, stage: Stage) -> bool {
        self.slot[stage as usize].is_some()
    }

    /// Adds one call of `seconds` to a stage that runs.
    pub fn record(&mut self, stage: Stage, seconds: f64) {
        let t = &mut self.times[self.slot[stage as usize].expect("only stages of the plan are timed")];
        t.seconds += seconds;
        t.calls += 1;
    }

    /// Names of the stages, in step order.
    pub fn names(&self) -> Vec<String> {
        self.times.iter().map(|t| t.name.clone()).collect()
    }

    /// Wall time per stage so far, in step order.
    pub fn times(&self) -> &[StageTime] {
        &self.times
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(overrides: &[&str]) -> Scene {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/column_collapse.toml");
        let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        crate::scene::load_scene_file(&path, &overrides).expect("valid").scene
    }

    #[test]
    fn the_plan_runs_exactly_the_stages_the_scene_names() {
        let plain = StagePlan::for_scene(&scene(&[])).names();
        assert_eq!(
            plain,
            [
                "reorder_by_cell",
                "neighbour_search",
                "wall_no_slip",
                "strain_rate",
                "mu_i_rheology",
                "viscous_implicit_cg",
                "number_density",
                "equation_of_state",
                "free_surface",
                "wall_pressure",
                "pressure_gradient",
                "integrate",
                "guards"
            ]
        );
        let named = StagePlan::for_scene(&scene(&[
            "numerics.number_density=\"continuity\"",
            "physics.noise_control=\"pressure_smoothing\"",
            "physics.particle_collision=true",
            "physics.free_surface=false",
            "numerics.reorder_interval_steps=0",
            "numerics.artificial_viscosity=0.3",
        ]))
        .names();
        let after_predictor = named.iter().position(|n| n == "viscous_implicit_cg").map(|i| &named[i + 1]);
        assert_eq!(after_predictor.map(String::as_str), Some("artificial_viscosity"), "{named:?}");
        assert!(named.contains(&"continuity_density".to_string()) && !named.contains(&"number_density".to_string()));
        assert!(named.contains(&"pressure_smoothing".to_string()) && named.contains(&"particle_collision".to_string()));
        assert!(!named.contains(&"free_surface".to_string()) && !named.contains(&"reorder_by_cell".to_string()));
        let filled = StagePlan::for_scene(&scene(&["numerics.surface_fill=true"])).names();
        let after_density = filled.iter().position(|n| n == "number_density").map(|i| &filled[i + 1]);
        assert_eq!(after_density.map(String::as_str), Some("surface_fill"), "{filled:?}");
        assert_eq!(filled.len(), plain.len() + 1);
        let moving = StagePlan::for_scene(&scene(&[
            "walls.0.motion={ translate_m_s = [0, 1] }",
            "inlets=[{ origin_m = [-0.5, 0.0], velocity_m_s = [0.5, 0], thickness_m = 0.005 }]",
        ]))
        .names();
        assert_eq!(moving.first().map(String::as_str), Some("move_walls"));
        assert_eq!(moving[moving.len() - 2], "inlets");
        let bed = StagePlan::for_scene(&scene(&[
            "numerics.wall_mirror=\"linear\"",
            "numerics.ghost_pressure=\"hydrostatic\"",
        ]))
        .names();
        let want: Vec<String> = plain
            .iter()
            .map(|n| match n.as_str() {
                "wall_no_slip" => "wall_no_slip_linear".into(),
                "wall_pressure" => "wall_pressure_hydrostatic_ghosts".into(),
                _ => n.clone(),
            })
            .collect();
        assert_eq!(bed, want);
    }

    #[test]
    fn all_lists_every_stage_once_in_declaration_order() {
        for (i, s) in Stage::ALL.iter().enumerate() {
            assert_eq!(*s as usize, i, "{s:?}");
        }
    }
}
