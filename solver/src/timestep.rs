//! Automatic time step: the acoustic CFL limit C l / c0, the explicit viscous limit when
//! the viscous term is explicit, and a force limit 0.25 √(l / |a|max); or a fixed Δt.

use serde::{Deserialize, Serialize};

/// Which limit bound the time step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum StepLimit {
    Fixed,
    Acoustic,
    Viscous,
    Force,
    /// Shortened to land exactly on an output or gate time.
    Schedule,
}

/// Coefficient of the force limit Δt < k √(l / |a|).
pub const FORCE_LIMIT_COEFFICIENT: f64 = 0.25;

/// Picks Δt from the limits; `viscous_limit` is infinite when the update is implicit.
pub fn choose(
    fixed: Option<f64>,
    courant: f64,
    spacing: f64,
    sound_speed: f64,
    viscous_limit: f64,
    max_acceleration: f64,
) -> (f64, StepLimit) {
    if let Some(dt) = fixed {
        return (dt, StepLimit::Fixed);
    }
    let mut best = (courant * spacing / sound_speed, StepLimit::Acoustic);
    if viscous_limit < best.0 {
        best = (viscous_limit, StepLimit::Viscous);
    }
    if max_acceleration > 0.0 {
        let force = FORCE_LIMIT_COEFFICIENT * (spacing / max_acceleration).sqrt();
        if force < best.0 {
            best = (force, StepLimit::Force);
        }
    }
    best
}
