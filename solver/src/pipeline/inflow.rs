//! The inlets stage: each inlet emits a row of material across its segment whenever the last row has moved a spacing on, and holds its buffer at the inlet's velocity.

use super::Simulation;
use crate::stages::inflow::{hold_buffers, row};

/// What the inlets have emitted.
#[derive(Debug, Clone, Default)]
pub struct Emissions {
    /// Particles emitted by each inlet, in scene order.
    pub particles: Vec<u64>,
    /// Distance each inlet's stream has moved since its last row, m.
    travelled_m: Vec<f64>,
    /// Id the next emitted particle gets.
    next_id: u32,
}

impl Emissions {
    /// An inlet's first row is due at once (its stream starts a spacing on).
    pub fn new(inlets: usize, spacing_m: f64, particles: usize) -> Self {
        Self { particles: vec![0; inlets], travelled_m: vec![spacing_m; inlets], next_id: particles as u32 }
    }
}

impl Simulation {
    /// The inlets stage, after the integration: the buffers take the inlet's velocity,
    /// then each inlet emits the rows its stream has made room for over the step, each at
    /// the distance it has moved since it was due.
    pub(super) fn feed_inlets(&mut self, dt: f64) {
        let l = self.lattice.spacing_m;
        let material = self.state.material_count;
        let buffer = self.lattice.support_radius_m;
        let st = &mut self.state;
        hold_buffers(&self.scene.inlets, buffer, &st.position[..material], &mut st.velocity[..material]);
        let (mut position, mut velocity) = (Vec::new(), Vec::new());
        for (k, inlet) in self.scene.inlets.iter().enumerate() {
            let u = inlet.velocity_m_s;
            self.emissions.travelled_m[k] += u[0].hypot(u[1]) * dt;
            while self.emissions.travelled_m[k] >= l {
                self.emissions.travelled_m[k] -= l;
                let new = row(inlet, l, self.emissions.travelled_m[k]);
                self.emissions.particles[k] += new.len() as u64;
                velocity.extend(std::iter::repeat_n(u, new.len()));
                position.extend(new);
            }
        }
        if position.is_empty() {
            return;
        }
        let first = self.emissions.next_id;
        let ids: Vec<u32> = (first..first + position.len() as u32).collect();
        self.emissions.next_id += position.len() as u32;
        self.state.add_material(&position, &velocity, &ids, self.lattice.n0);
        let grown = self.state.material_count;
        if let Some(v) = self.viscous.as_mut() {
            v.extend_warm_start(material, grown);
        }
        if self.pressure_gradient_memory.len() == material {
            let density = self.scene.material.density_kg_m3;
            let g = self.gravity.unwrap_or([0.0; 2]);
            self.pressure_gradient_memory.resize(grown, [density * g[0], density * g[1]]);
        }
        // The list and its build positions index the old particle set.
        self.list_positions.clear();
        self.last_crossing = None;
    }
}
