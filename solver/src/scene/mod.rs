//! Scene description: the typed schema of a scene file (TOML or JSON), with defaults.
//!
//! A scene names the physics it calls for in `[physics]`; the solver assembles its
//! pipeline from those names and runs nothing else. All quantities are SI.

mod load;
mod locate;
mod numerics;
mod validate;

pub use load::{LoadedScene, SceneFormat, load_scene_file, load_scene_str, parse_override};
pub use numerics::{
    CompressionCorrection, ConfiningPressure, GhostPressure, KernelShape, NumberDensityForm, Numerics,
    ParticleShifting, PressureGradient, StrainRateGradient, SurfaceRepulsion, ViscosityMean, ViscousOperator,
    ViscousSolver, WallMirror, WallNoSlip,
};
pub use validate::{SceneError, SceneErrors};

/// Parses TOML text into a JSON tree (for files that share the scene's TOML dialect,
/// such as study files).
pub fn toml_to_json_value(text: &str) -> Result<serde_json::Value, String> {
    let doc = text.parse::<toml_edit::Document<String>>().map_err(|e| e.to_string())?;
    Ok(locate::toml_to_json(doc.as_table()))
}

use serde::{Deserialize, Serialize};

/// A whole scene: domain, physics, material, geometry, numerics, time, outputs.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Scene {
    /// Short identifier used in file names and listings.
    #[serde(default)]
    pub name: String,
    /// Free text: what the scene is and where its parameters come from.
    #[serde(default)]
    pub description: String,
    pub domain: Domain,
    pub physics: Physics,
    pub material: Material,
    /// Parameters of the μ(I) rheology; required when `physics.rheology = "mu_i"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mu_i: Option<MuIParams>,
    /// Parameters of the Newtonian rheology; required when `physics.rheology = "newtonian"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub newtonian: Option<NewtonianParams>,
    /// Parameters of the pressure-smoothing noise control; used when
    /// `physics.noise_control = "pressure_smoothing"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure_smoothing: Option<PressureSmoothingParams>,
    /// Parameters of the particle collision stage; used when `physics.particle_collision`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particle_collision: Option<CollisionParams>,
    pub numerics: Numerics,
    pub time: TimeSettings,
    #[serde(default)]
    pub walls: Vec<Wall>,
    #[serde(default)]
    pub blocks: Vec<Block>,
    /// Open boundaries: material that enters one of these regions is removed and counted.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outlets: Vec<Outlet>,
    /// Steady feeds: material emitted across a segment at a prescribed velocity.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inlets: Vec<Inlet>,
    #[serde(default)]
    pub output: Output,
    #[serde(default)]
    pub probes: Vec<Probe>,
    #[serde(default)]
    pub guards: Guards,
}

/// The rectangle particles must stay inside.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Domain {
    /// Lower-left corner, m.
    pub min_m: [f64; 2],
    /// Upper-right corner, m.
    pub max_m: [f64; 2],
}

/// The effects a scene calls for. Only these become stages of the pipeline.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Physics {
    /// Body force; absent means no gravity stage.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<Gravity>,
    /// Which rheology stage runs: `mu_i`, `newtonian` or `none` (inviscid).
    pub rheology: RheologyKind,
    /// Free-surface detection (n* < β n0 gives p = 0).
    #[serde(default = "default_true")]
    pub free_surface: bool,
    /// Periodic boundary along x (the domain's x extent is the period).
    #[serde(default)]
    pub periodic_x: bool,
    /// Pressure-noise control stage: `none` or `pressure_smoothing`.
    #[serde(default)]
    pub noise_control: NoiseControl,
    /// Particle collision stage (the MPS collision model): pairs closer than a fraction
    /// of l that still approach exchange momentum inelastically, before the pressure.
    #[serde(default)]
    pub particle_collision: bool,
}

/// Gravity of a given magnitude, tilted so that a flat bed becomes an incline.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Gravity {
    /// |g|, m/s².
    #[serde(default = "default_gravity")]
    pub magnitude_m_s2: f64,
    /// Slope angle θ, degrees: g = |g| (sin θ, −cos θ), so x runs down the slope.
    #[serde(default)]
    pub incline_deg: f64,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RheologyKind {
    MuI,
    Newtonian,
    None,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum NoiseControl {
    #[default]
    None,
    PressureSmoothing,
}

/// Bulk material.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Material {
    #[serde(default)]
    pub name: String,
    /// Bulk density ρ used in the momentum equation, kg/m³.
    pub density_kg_m3: f64,
}

/// μ(I) rheology (Jop et al. 2006 form, Eqs. 15–20 of the paper).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct MuIParams {
    /// Static friction coefficient μ_s.
    pub mu_s: f64,
    /// Limiting friction coefficient μ_2.
    pub mu_2: f64,
    /// Inertial-number constant I0.
    pub i0: f64,
    /// Grain diameter d, m.
    pub grain_diameter_m: f64,
    /// Solid volume fraction φ (ρ_s = ρ/φ is used inside I only).
    pub volume_fraction: f64,
    /// Viscosity cap η_t, Pa·s.
    #[serde(default = "default_eta_max")]
    pub eta_max_pa_s: f64,
    /// The friction curve: `paper` (Eq. 16, ill posed for slow flow) or
    /// `partially_regularised` (Barker & Gray 2017: well posed for slow flow).
    #[serde(default, skip_serializing_if = "is_default")]
    pub law: FrictionLaw,
    /// α of the partially regularised slow branch μ = √(α / ln(A/I)), in (0, 2).
    #[serde(default = "default_regularisation_alpha", skip_serializing_if = "is_default_regularisation_alpha")]
    pub regularisation_alpha: f64,
}

/// Which μ(I) curve the rheology uses.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum FrictionLaw {
    /// μ_s + (μ_2 − μ_s) / (I0/I + 1), the paper's Eq. 16.
    #[default]
    Paper,
    /// The paper's curve above I₁ᴺ and √(α / ln(A/I)) below it (Barker & Gray 2017).
    PartiallyRegularised,
}

/// Constant-viscosity fluid.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct NewtonianParams {
    /// Dynamic viscosity, Pa·s.
    pub viscosity_pa_s: f64,
}

/// Pressure smoothing: after the equation of state, each material particle's pressure
/// is blended with the kernel-weighted (Shepard) mean of its neighbours' pressures, a
/// remedy for the equation-of-state noise of WC-MPS.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PressureSmoothingParams {
    /// Blend factor α in p ← (1 − α) p + α p̄, in (0, 1].
    #[serde(default = "default_blend")]
    pub blend: f64,
}

/// Particle collision (Koshizuka's MPS collision model, as in MPS-Basic): a pair closer
/// than `distance_spacings` l whose particles approach each other loses the approaching
/// part of its relative velocity, (1 + e)/2 of it to each particle.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct CollisionParams {
    /// Collision distance over l, in (0, 1].
    #[serde(default = "default_collision_distance")]
    pub distance_spacings: f64,
    /// Coefficient of restitution e, in [0, 1].
    #[serde(default = "default_restitution")]
    pub restitution: f64,
}

impl Default for CollisionParams {
    fn default() -> Self {
        Self { distance_spacings: default_collision_distance(), restitution: default_restitution() }
    }
}

/// Simulated time span.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct TimeSettings {
    /// End of the run, s.
    pub end_s: f64,
}

/// A solid wall: either a box or a polyline with the solid on one side.
/// The solver fills the solid with wall particles and ghost layers.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Wall {
    #[serde(default)]
    pub name: String,
    /// Solid rectangle.
    #[serde(default, rename = "box", skip_serializing_if = "Option::is_none")]
    pub rect: Option<Rect>,
    /// Polyline vertices, m; the solid lies on `solid_side` of the direction of travel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polyline: Option<Vec<[f64; 2]>>,
    #[serde(default)]
    pub solid_side: Side,
    /// A gate: the wall is removed at this time, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub remove_at_s: Option<f64>,
    /// A moving wall: the prescribed rigid motion of the wall and its particles.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<WallMotion>,
}

/// Prescribed rigid motion of a wall, from `start_s` on (at rest before): a translation
/// at `translate_m_s` or a rotation at `rotate_rad_s` (counter-clockwise positive) about
/// `centre_m`. Exactly one of the two is given.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct WallMotion {
    /// Translation velocity, m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub translate_m_s: Option<[f64; 2]>,
    /// Rotation rate, rad/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotate_rad_s: Option<f64>,
    /// Centre of the rotation, m (required with `rotate_rad_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub centre_m: Option<[f64; 2]>,
    /// Time the motion starts, s.
    #[serde(default)]
    pub start_s: f64,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    Left,
    #[default]
    Right,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Rect {
    pub min_m: [f64; 2],
    pub max_m: [f64; 2],
}

/// A block of material particles on the lattice: a rectangle or a polygon.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Block {
    #[serde(default)]
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rect: Option<Rect>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polygon: Option<Vec<[f64; 2]>>,
    /// Initial velocity, m/s.
    #[serde(default)]
    pub velocity_m_s: [f64; 2],
}

/// An outlet: a region (a box, which may extend past the domain) where material leaves the
/// simulation. A particle found inside it after a step is removed and its mass counted
/// against the outlet (the `discharge` probe reads it).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Outlet {
    #[serde(default)]
    pub name: String,
    /// The region, m.
    #[serde(rename = "box")]
    pub rect: Rect,
}

/// An inlet: a steady feed of material of thickness `thickness_m` entering at
/// `velocity_m_s` across the segment from `origin_m` along the velocity's left normal (for a
/// flow to +x the stream lies above `origin_m`). Rows of particles are emitted on the
/// segment each time the last one has moved a spacing on, so the mass flux is ρ |u| h;
/// material within a support radius downstream of the segment is held at the velocity.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Inlet {
    #[serde(default)]
    pub name: String,
    /// Start of the segment, m.
    pub origin_m: [f64; 2],
    /// Velocity of the emitted material, m/s.
    pub velocity_m_s: [f64; 2],
    /// Thickness of the stream (the segment's length), m; a whole number of spacings.
    pub thickness_m: f64,
}

/// Snapshot output.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Output {
    /// Interval between VTU snapshots, s; 0 writes only the first and last.
    #[serde(default = "default_snapshot_interval")]
    pub snapshot_interval_s: f64,
    /// Fields written to snapshots (position and kind are always written).
    #[serde(default = "default_fields")]
    pub fields: Vec<Field>,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum Field {
    Velocity,
    Speed,
    Pressure,
    NumberDensity,
    StrainRate,
    InertialNumber,
    Friction,
    Viscosity,
}

/// A measurement taken during the run, written to `probes/<name>.csv`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Probe {
    pub name: String,
    pub kind: ProbeKind,
    /// `profile`: x of the vertical line, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_m: Option<f64>,
    /// `profile`: half width of the sampling window around x, m (default l).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub half_width_m: Option<f64>,
    /// `wall_pressure`: y of the wall particle line sampled, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y_m: Option<f64>,
    /// `wall_pressure`, `free_surface`: x range, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_range_m: Option<[f64; 2]>,
    /// Times at which profile-like probes are sampled, s.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub times_s: Vec<f64>,
    /// Sampling interval of time-series probes (`front`, `energy`), s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interval_s: Option<f64>,
    /// `profile`: each row at a time t of `times_s` is the time average over the steps of
    /// [t − average_s, t], each step's end-of-step profile weighted by its share of the
    /// window, instead of the instant t (absent: the instant). A flow whose pressure
    /// oscillates faster than the times are apart is otherwise read at arbitrary phases.
    /// The windows may not overlap, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub average_s: Option<f64>,
    /// Bin size of profiles along the line, m (default l).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bin_m: Option<f64>,
    /// `discharge`: name of the outlet measured (default: every outlet, summed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outlet: Option<String>,
    /// `wall_force`: name of the wall measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall: Option<String>,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ProbeKind {
    /// Vertical line profile of u, |u|, p, μ, τ, I against y at x.
    Profile,
    /// Pressure of the wall particles along y = y_m within x_range.
    WallPressure,
    /// Front position (largest x of material) and height against time.
    Front,
    /// Kinetic energy, released potential energy and max speed against time.
    Energy,
    /// Free-surface height against x at given times.
    FreeSurface,
    /// Mass that left through the outlets (kg/m) and its rate (kg/m/s) against time.
    Discharge,
    /// Force per unit depth the material exerts on a named wall (N/m, x and y) against time.
    WallForce,
    /// Root mean square and largest |v| of the material's y velocity against time: on a
    /// periodic incline (x along the bed) the disturbance of the steady uniform flow, whose
    /// v is zero.
    NormalVelocity,
    /// Largest interior compression n*/n0 − 1 and |n/n0 − 1| over the steps since the last
    /// sample: the weak compressibility's error, and when it peaks (impacts).
    Compression,
}

/// Runtime guards: a tripped guard stops the run with a diagnosis.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Guards {
    /// Largest allowed speed as a fraction of c0.
    #[serde(default = "default_max_mach")]
    pub max_mach: f64,
    /// Largest allowed compression n*/n0 − 1.
    #[serde(default = "default_max_compression")]
    pub max_compression: f64,
    /// Largest fraction of the initial material that may be lost other than through an
    /// outlet (particles that leave the domain are removed and counted); past it the run
    /// fails with the `left_domain` guard.
    #[serde(default = "default_max_unplanned_loss", skip_serializing_if = "is_default_max_unplanned_loss")]
    pub max_unplanned_loss_fraction: f64,
}

impl Default for Guards {
    fn default() -> Self {
        Self {
            max_mach: default_max_mach(),
            max_compression: default_max_compression(),
            max_unplanned_loss_fraction: default_max_unplanned_loss(),
        }
    }
}

fn default_max_unplanned_loss() -> f64 {
    1e-3
}

fn is_default_max_unplanned_loss(value: &f64) -> bool {
    *value == default_max_unplanned_loss()
}

impl Default for Output {
    fn default() -> Self {
        Self { snapshot_interval_s: default_snapshot_interval(), fields: default_fields() }
    }
}

fn default_true() -> bool {
    true
}
fn default_gravity() -> f64 {
    9.81
}
fn default_eta_max() -> f64 {
    500.0
}
fn default_blend() -> f64 {
    0.5
}
fn default_collision_distance() -> f64 {
    0.5
}
fn default_restitution() -> f64 {
    0.2
}
fn default_regularisation_alpha() -> f64 {
    crate::stages::well_posedness::DEFAULT_ALPHA
}

fn is_default_regularisation_alpha(value: &f64) -> bool {
    *value == default_regularisation_alpha()
}

pub(super) fn is_default<T: Default + PartialEq>(value: &T) -> bool {
    *value == T::default()
}

fn default_snapshot_interval() -> f64 {
    0.05
}
fn default_fields() -> Vec<Field> {
    vec![
        Field::Velocity,
        Field::Speed,
        Field::Pressure,
        Field::NumberDensity,
        Field::StrainRate,
        Field::InertialNumber,
        Field::Friction,
        Field::Viscosity,
    ]
}
fn default_max_mach() -> f64 {
    1.0
}
fn default_max_compression() -> f64 {
    0.3
}

impl Scene {
    /// Gravity vector, m/s² (zero when the scene names no gravity).
    pub fn gravity_vector(&self) -> [f64; 2] {
        match &self.physics.gravity {
            Some(g) => {
                let theta = g.incline_deg.to_radians();
                [g.magnitude_m_s2 * theta.sin(), -g.magnitude_m_s2 * theta.cos()]
            }
            None => [0.0, 0.0],
        }
    }

    /// Support radius re, m.
    pub fn support_radius_m(&self) -> f64 {
        self.numerics.support_ratio * self.numerics.particle_spacing_m
    }

    /// Canonical JSON form: all defaults filled in, fixed key order.
    pub fn canonical_json(&self) -> String {
        serde_json::to_string(self).expect("a scene always serialises")
    }

    /// SHA-256 of the canonical JSON form, hex.
    pub fn sha256(&self) -> String {
        use sha2::{Digest, Sha256};
        let digest = Sha256::digest(self.canonical_json().as_bytes());
        digest.iter().map(|b| format!("{b:02x}")).collect()
    }
}
