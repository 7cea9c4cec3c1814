//! grainflow solver: 2D weakly compressible MPS (WC-MPS) with the μ(I) rheology for dense
//! granular flows (Ke, Jin, Xu & Tai 2020). A library with no async or database code:
//! scenes in, particles stepped, results written.

pub mod estimate;
pub mod geometry;
pub mod guards;
pub mod incline_reference;
pub mod kernel;
pub mod neighbours;
pub mod output;
pub mod pairs;
pub mod pipeline;
pub mod probes;
pub mod reduce;
pub mod ringing;
pub mod run;
pub mod scene;
pub mod stages;
pub mod state;
pub mod statistics;
pub mod timestep;

/// Version of the solver, recorded in every manifest.
pub const SOLVER_VERSION: &str = env!("CARGO_PKG_VERSION");
