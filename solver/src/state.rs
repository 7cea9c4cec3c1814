//! Particle state as parallel arrays: material particles first, then wall particles,
//! then ghost particles. Per-stage fields are allocated only when their stage runs.

use crate::geometry::{Discretised, ParticleKind};

/// Everything that evolves during a run.
#[derive(Debug, Clone)]
pub struct State {
    /// Simulated time, s.
    pub time_s: f64,
    pub step: u64,
    /// Initial lattice spacing l, m.
    pub spacing_m: f64,
    pub material_count: usize,
    pub wall_count: usize,
    pub kind: Vec<ParticleKind>,
    /// Position, m.
    pub position: Vec<[f64; 2]>,
    /// Velocity, m/s (zero for solid particles).
    pub velocity: Vec<[f64; 2]>,
    /// Pressure, Pa.
    pub pressure: Vec<f64>,
    /// Particle number density n* of the last step (material and wall particles).
    pub number_density: Vec<f64>,
    /// Wall index of each solid particle (u32::MAX for material).
    pub wall_of: Vec<u32>,
    /// For ghost particles, the index of their nearest wall particle; else themselves.
    pub mirror: Vec<u32>,
    /// Index the particle had when the scene was discretised: particles keep it when
    /// they are reordered by cell, so snapshots can follow them.
    pub id: Vec<u32>,
    /// Free-surface flag of the last step (allocated with the free-surface stage).
    pub free_surface: Vec<bool>,
    /// Effective viscosity η, Pa·s (allocated with a rheology stage).
    pub viscosity: Vec<f64>,
    /// Strain-rate norm |ε|, 1/s (μ(I) only).
    pub strain_rate: Vec<f64>,
    /// Inertial number I (μ(I) only).
    pub inertial_number: Vec<f64>,
    /// Friction coefficient μ(I) (μ(I) only).
    pub friction: Vec<f64>,
}

impl State {
    pub fn from_discretised(d: Discretised, spacing_m: f64) -> Self {
        let n = d.position.len();
        let mut s = Self {
            time_s: 0.0,
            step: 0,
            spacing_m,
            material_count: d.material_count,
            wall_count: d.wall_count,
            kind: d.kind,
            position: d.position,
            velocity: d.velocity,
            pressure: vec![0.0; n],
            number_density: vec![0.0; n],
            wall_of: d.wall_of,
            mirror: (0..n as u32).collect(),
            id: (0..n as u32).collect(),
            free_surface: Vec::new(),
            viscosity: Vec::new(),
            strain_rate: Vec::new(),
            inertial_number: Vec::new(),
            friction: Vec::new(),
        };
        s.assign_mirrors();
        s
    }

    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Material and wall particles: those that carry neighbour lists.
    pub fn owner_count(&self) -> usize {
        self.material_count + self.wall_count
    }

    /// Points each ghost particle at its nearest wall particle (ties: lowest index).
    pub fn assign_mirrors(&mut self) {
        let walls = self.material_count..self.owner_count();
        let l2 = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
        // Bucket wall particles on a coarse grid to keep this O(n).
        let cell = 4.0 * self.spacing_m;
        let mut grid: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
        let key = |p: [f64; 2]| ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64);
        for w in walls.clone() {
            grid.entry(key(self.position[w])).or_default().push(w);
        }
        for g in self.owner_count()..self.len() {
            let p = self.position[g];
            let (kx, ky) = key(p);
            let mut best: Option<(f64, usize)> = None;
            let mut reach = 1;
            while best.is_none() && reach < 64 {
                for dy in -reach..=reach {
                    for dx in -reach..=reach {
                        for &w in grid.get(&(kx + dx, ky + dy)).map(|v| v.as_slice()).unwrap_or(&[]) {
                            let d = l2(p, self.position[w]);
                            if best.is_none_or(|(bd, bw)| d < bd || (d == bd && w < bw)) {
                                best = Some((d, w));
                            }
                        }
                    }
                }
                reach *= 2;
            }
            self.mirror[g] = best.map_or(g as u32, |(_, w)| w as u32);
        }
    }

    /// Puts the material particles in the order `order` (new index k holds the particle
    /// that was at `order[k]`), carrying every per-particle field; walls and ghosts keep
    /// their places, so their mirrors stay valid.
    pub fn reorder_material(&mut self, order: &[u32]) {
        let m = self.material_count;
        assert_eq!(order.len(), m, "a material ordering lists every material particle once");
        fn gather<T: Copy>(v: &mut [T], order: &[u32]) {
            if v.len() >= order.len() {
                let moved: Vec<T> = order.iter().map(|&o| v[o as usize]).collect();
                v[..order.len()].copy_from_slice(&moved);
            }
        }
        gather(&mut self.kind[..m], order);
        gather(&mut self.position[..m], order);
        gather(&mut self.velocity[..m], order);
        gather(&mut self.pressure[..m], order);
        gather(&mut self.number_density[..m], order);
        gather(&mut self.wall_of[..m], order);
        gather(&mut self.id[..m], order);
        gather(&mut self.free_surface, order);
        gather(&mut self.viscosity, order);
        gather(&mut self.strain_rate, order);
        gather(&mut self.inertial_number, order);
        gather(&mut self.friction, order);
    }

    /// Removes every solid particle of the given walls (gates being lifted).
    pub fn remove_walls(&mut self, removed: &[usize]) {
        let keep: Vec<bool> = (0..self.len())
            .map(|i| i < self.material_count || !removed.contains(&(self.wall_of[i] as usize)))
            .collect();
        let walls_kept = (self.material_count..self.owner_count()).filter(|&i| keep[i]).count();
        macro_rules! retain {
            ($v:expr) => {
                if !$v.is_empty() {
                    let mut k = keep.iter();
                    $v.retain(|_| *k.next().unwrap());
                }
            };
        }
        retain!(self.kind);
        retain!(self.position);
        retain!(self.velocity);
        retain!(self.pressure);
        retain!(self.number_density);
        retain!(self.wall_of);
        retain!(self.id);
        retain!(self.free_surface);
        retain!(self.viscosity);
        retain!(self.strain_rate);
        retain!(self.inertial_number);
        retain!(self.friction);
        self.wall_count = walls_kept;
        self.mirror = (0..self.len() as u32).collect();
        self.assign_mirrors();
    }

    /// Appends material particles (after the last material particle, before the walls)
    /// with the given positions, velocities and ids, at zero pressure and number density
    /// `n0`; every per-particle field grows with them (rheology fields at zero, the
    /// viscosity that of the first particle) and the
    /// solids' mirror indices shift. Returns the index of the first new particle.
    pub fn add_material(&mut self, position: &[[f64; 2]], velocity: &[[f64; 2]], id: &[u32], n0: f64) -> usize {
        let (m, added) = (self.material_count, position.len());
        fn insert<T: Copy>(v: &mut Vec<T>, at: usize, values: impl Iterator<Item = T>) {
            if v.len() >= at && !v.is_empty() {
                v.splice(at..at, values);
            }
        }
        insert(&mut self.kind, m, std::iter::repeat_n(ParticleKind::Material, added));
        insert(&mut self.position, m, position.iter().copied());
        insert(&mut self.velocity, m, velocity.iter().copied());
        insert(&mut self.pressure, m, std::iter::repeat_n(0.0, added));
        insert(&mut self.number_density, m, std::iter::repeat_n(n0, added));
        insert(&mut self.wall_of, m, std::iter::repeat_n(u32::MAX, added));
        insert(&mut self.id, m, id.iter().copied());
        for mirror in self.mirror.iter_mut().skip(m) {
            *mirror += added as u32;
        }
        insert(&mut self.mirror, m, m as u32..(m + added) as u32);
        insert(&mut self.free_surface, m, std::iter::repeat_n(false, added));
        // A Newtonian viscosity is the same for all; μ(I) sets it before it is read.
        let eta = self.viscosity.first().copied().unwrap_or(0.0);
        insert(&mut self.viscosity, m, std::iter::repeat_n(eta, added));
        insert(&mut self.strain_rate, m, std::iter::repeat_n(0.0, added));
        insert(&mut self.inertial_number, m, std::iter::repeat_n(0.0, added));
        insert(&mut self.friction, m, std::iter::repeat_n(0.0, added));
        self.material_count += added;
        m
    }

    /// Removes the material particles whose `keep` entry (one per material particle) is
    /// false, carrying every per-particle field; the others keep their order and ids, and
    /// walls and ghosts keep theirs (their mirror indices shift with them). Returns how
    /// many were removed.
    pub fn remove_material(&mut self, keep: &[bool]) -> usize {
        let m = self.material_count;
        assert_eq!(keep.len(), m, "one keep flag per material particle");
        let removed = keep.iter().filter(|k| !**k).count();
        if removed == 0 {
            return 0;
        }
        macro_rules! retain {
            ($v:expr) => {
                if !$v.is_empty() {
                    let mut k = 0usize;
                    $v.retain(|_| {
                        k += 1;
                        k > m || keep[k - 1]
                    });
                }
            };
        }
        retain!(self.kind);
        retain!(self.position);
        retain!(self.velocity);
        retain!(self.pressure);
        retain!(self.number_density);
        retain!(self.wall_of);
        retain!(self.id);
        retain!(self.mirror);
        retain!(self.free_surface);
        retain!(self.viscosity);
        retain!(self.strain_rate);
        retain!(self.inertial_number);
        retain!(self.friction);
        self.material_count -= removed;
        let m = self.material_count;
        for (i, mirror) in self.mirror.iter_mut().enumerate() {
            *mirror = if i < m { i as u32 } else { *mirror - removed as u32 };
        }
        removed
    }
}
