//! The open-boundary stage: material in an outlet region or outside the domain is removed and counted by boundary, and unplanned losses are held against the scene's limit.

use super::Simulation;
use crate::guards::GuardTrip;
use crate::stages::outflow::{Boundaries, DOMAIN_SIDES, Exit, exits};

/// Particles removed so far, by boundary.
#[derive(Debug, Clone, Default)]
pub struct Removals {
    /// Material particles at the start of the run.
    pub initial_material: usize,
    /// Particles removed through each outlet, in scene order.
    pub outlet_particles: Vec<u64>,
    /// Particles that left across each side of the domain (`DOMAIN_SIDES`).
    pub domain_particles: [u64; 4],
    /// First and last time each boundary removed a particle, s (outlets, then sides).
    pub first_last_s: Vec<Option<(f64, f64)>>,
    /// Index (before its removal), position and distance outside of the last particle
    /// that left the domain.
    pub last_unplanned: Option<(usize, [f64; 2], f64)>,
}

impl Removals {
    pub fn new(initial_material: usize, outlets: usize) -> Self {
        Self {
            initial_material,
            outlet_particles: vec![0; outlets],
            first_last_s: vec![None; outlets + DOMAIN_SIDES.len()],
            ..Default::default()
        }
    }

    /// Particles lost other than through an outlet.
    pub fn unplanned(&self) -> u64 {
        self.domain_particles.iter().sum()
    }

    /// Every particle removed.
    pub fn total(&self) -> u64 {
        self.unplanned() + self.outlet_particles.iter().sum::<u64>()
    }
}

impl Simulation {
    /// The outlets stage: removes the material inside an outlet or outside the domain.
    pub(super) fn drain_outlets(&mut self) {
        self.remove_exits();
    }

    /// Removes every material particle that has left (outlets and domain), counting each
    /// against its boundary; returns how many left the domain.
    pub(super) fn remove_exits(&mut self) -> u64 {
        let material = self.state.material_count;
        let boundaries = Boundaries {
            outlets: &self.scene.outlets,
            domain: &self.scene.domain,
            periodic_x: self.scene.physics.periodic_x,
        };
        let found = exits(&boundaries, &self.state.position[..material]);
        if found.is_empty() {
            return 0;
        }
        let t = self.state.time_s;
        let outlets = self.scene.outlets.len();
        let mut keep = vec![true; material];
        let mut unplanned = 0;
        for &(i, exit) in &found {
            keep[i] = false;
            let slot = match exit {
                Exit::Outlet(k) => {
                    self.removals.outlet_particles[k] += 1;
                    k
                }
                Exit::Domain(side) => {
                    self.removals.domain_particles[side] += 1;
                    let p = self.state.position[i];
                    let d = &self.scene.domain;
                    let outside =
                        (d.min_m[0] - p[0]).max(p[0] - d.max_m[0]).max(d.min_m[1] - p[1]).max(p[1] - d.max_m[1]);
                    self.removals.last_unplanned = Some((i, p, outside));
                    unplanned += 1;
                    outlets + side
                }
            };
            let span = &mut self.removals.first_last_s[slot];
            *span = Some(span.map_or((t, t), |(first, _)| (first, t)));
        }
        self.state.remove_material(&keep);
        if let Some(v) = self.viscous.as_mut() {
            v.keep_warm_start(&keep);
        }
        // Per-particle memory the simulation keeps between steps follows the particles.
        if self.pressure_gradient_memory.len() == material {
            let mut k = keep.iter();
            self.pressure_gradient_memory.retain(|_| *k.next().unwrap());
        }
        // The list and its build positions index the old particle set.
        self.list_positions.clear();
        self.last_crossing = None;
        unplanned
    }

    /// The `left_domain` trip once the unplanned losses pass the scene's fraction.
    pub(super) fn unplanned_loss_trip(&self) -> Option<GuardTrip> {
        let r = &self.removals;
        let limit = self.scene.guards.max_unplanned_loss_fraction;
        let fraction = r.unplanned() as f64 / r.initial_material.max(1) as f64;
        if fraction <= limit {
            return None;
        }
        let (particle, p, distance) =
            r.last_unplanned.map_or((None, [f64::NAN; 2], f64::NAN), |(i, p, d)| (Some(i), p, d));
        Some(GuardTrip {
            guard: "left_domain".to_string(),
            step: self.state.step,
            time_s: self.state.time_s,
            particle,
            quantity: format!(
                "{} particles ({:.3} % of the material) left the domain, the last at ({:.4}, {:.4}) m; its distance outside (m)",
                r.unplanned(),
                100.0 * fraction,
                p[0],
                p[1]
            ),
            value: distance,
            limit: 0.0,
            likely_cause: format!(
                "the domain is too small for the flow, or a pressure spike ejected the particle (Δt too large or c0 too low); more than guards.max_unplanned_loss_fraction = {limit} of the material was lost other than through an outlet"
            ),
        })
    }
}
