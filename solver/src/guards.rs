//! Runtime guards: each step is checked for non-finite values, particles leaving the
//! domain or crossing a wall, speeds near c0 and over-compression. A tripped guard stops
//! the run with a diagnosis instead of letting NaN spread.

use serde::{Deserialize, Serialize};

/// Why and where a run was stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GuardTrip {
    /// Short name of the guard: `non_finite`, `left_domain`, `crossed_wall`, `speed`, `compression`,
    /// `viscous_solve`.
    pub guard: String,
    pub step: u64,
    pub time_s: f64,
    /// Index of the offending particle (material particles come first).
    pub particle: Option<usize>,
    /// The quantity checked, with its unit.
    pub quantity: String,
    pub value: f64,
    pub limit: f64,
    /// Most likely cause and what to change.
    pub likely_cause: String,
}

impl std::fmt::Display for GuardTrip {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "guard '{}' tripped at step {} (t = {:.6} s)", self.guard, self.step, self.time_s)?;
        if let Some(p) = self.particle {
            write!(f, ", particle {p}")?;
        }
        write!(
            f,
            ": {} = {:.6e} (limit {:.6e}). Likely cause: {}",
            self.quantity, self.value, self.limit, self.likely_cause
        )
    }
}

impl std::error::Error for GuardTrip {}
