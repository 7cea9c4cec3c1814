//! Probes: measurements a scene asks for, each written to `probes/<name>.csv` with a
//! header row and SI units in the column names. A scene without probes computes none.

use crate::geometry::ParticleKind;
use crate::pipeline::Simulation;
use crate::scene::{Probe, ProbeKind};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One probe being recorded.
pub struct ProbeRecorder {
    pub probe: Probe,
    rows: String,
    next_time_index: usize,
    next_sample_s: f64,
    interval_s: f64,
    /// `discharge`: time (s) and mass (kg/m) of the last sample, for the rate.
    last_discharge: Option<(f64, f64)>,
    /// `wall_force`: the index of the wall and the scene's solids (to find exposed faces).
    wall: Option<(usize, crate::geometry::Solid)>,
    /// The CSV header's column names.
    pub columns: Vec<String>,
    /// The kind as the scene names it.
    pub kind_name: String,
    /// A time-series probe's last row (one row per sample), for live viewers.
    pub last: Vec<f64>,
    /// `compression`: the largest (n*/n0 − 1, |n/n0 − 1|) of the steps since the last sample.
    interval_compression: (f64, f64),
    /// `profile` with `average_s`: the window being accumulated.
    window: ProfileWindow,
}

/// The values of one profile bin: particle count, then the means of u, v, |u| (m/s),
/// p (Pa) and, with a rheology, μ, τ (Pa) and I.
type BinValues = [f64; 8];

/// A profile's time average in the making: per bin, Σ weight × values and Σ weight over
/// the steps the bin held particles, with the window's covered duration (s) and the time
/// of the last step added (s).
#[derive(Default)]
struct ProfileWindow {
    bins: std::collections::BTreeMap<i64, (BinValues, f64)>,
    covered_s: f64,
    last_s: Option<f64>,
}

/// Times the probe needs the run to land on exactly.
pub fn scheduled_times(probes: &[Probe]) -> Vec<f64> {
    let mut t: Vec<f64> = probes.iter().flat_map(|p| p.times_s.iter().copied()).collect();
    t.sort_by(f64::total_cmp);
    t.dedup();
    t
}

impl ProbeRecorder {
    pub fn new(probe: &Probe, sim: &Simulation) -> Self {
        let mut times = probe.clone();
        times.times_s.sort_by(f64::total_cmp);
        let header = header(probe.kind, sim);
        let kind_name = serde_json::to_value(probe.kind).ok().and_then(|v| v.as_str().map(str::to_string));
        Self {
            columns: header.trim_end().split(',').map(str::to_string).collect(),
            kind_name: kind_name.unwrap_or_default(),
            last: Vec::new(),
            interval_compression: (0.0, 0.0),
            window: ProfileWindow::default(),
            interval_s: probe.interval_s.unwrap_or(sim.scene.time.end_s / 200.0),
            probe: times,
            rows: header,
            next_time_index: 0,
            next_sample_s: 0.0,
            last_discharge: None,
            wall: (probe.kind == ProbeKind::WallForce)
                .then(|| {
                    let name = probe.wall.as_deref()?;
                    let index = sim.scene.walls.iter().position(|w| w.name == name)?;
                    Some((index, crate::geometry::Solid::new(&sim.scene)))
                })
                .flatten(),
        }
    }

    /// Whether the probe is a time series: one row per sample, at `interval_s`.
    pub fn is_series(&self) -> bool {
        matches!(
            self.probe.kind,
            ProbeKind::Front
                | ProbeKind::Energy
                | ProbeKind::Discharge
                | ProbeKind::WallForce
                | ProbeKind::NormalVelocity
                | ProbeKind::Compression
        )
    }

    /// Samples if the current time is due; returns whether a time series took a sample
    /// (its row is then in [`ProbeRecorder::last`]).
    pub fn observe(&mut self, sim: &Simulation) -> bool {
        let t = sim.state.time_s;
        let eps = 1e-9;
        if self.probe.kind == ProbeKind::Compression {
            let (compression, deviation) = sim.last_compression();
            self.interval_compression.0 = self.interval_compression.0.max(compression);
            self.interval_compression.1 = self.interval_compression.1.max(deviation);
        }
        if self.is_series() {
            if t + eps >= self.next_sample_s {
                self.sample(sim);
                while self.next_sample_s <= t + eps {
                    self.next_sample_s += self.interval_s;
                }
                return true;
            }
            return false;
        }
        if let (ProbeKind::Profile, Some(average_s)) = (self.probe.kind, self.probe.average_s) {
            self.accumulate_window(sim, average_s);
        }
        while self.next_time_index < self.probe.times_s.len() && t + eps >= self.probe.times_s[self.next_time_index] {
            self.sample(sim);
            self.next_time_index += 1;
        }
        false
    }

    /// Adds this step's profile to the window of the next time, if the step ends inside
    /// it, weighted by the part of the step since the last one (or the window's start)
    /// that lies in the window.
    fn accumulate_window(&mut self, sim: &Simulation, average_s: f64) {
        let t = sim.state.time_s;
        let Some(&until) = self.probe.times_s.get(self.next_time_index) else { return };
        let start = until - average_s;
        let from = self.window.last_s.map_or(start, |s| s.max(start));
        self.window.last_s = Some(t);
        let weight = t.min(until) - from;
        if weight <= 0.0 {
            return;
        }
        self.window.covered_s += weight;
        for (b, values) in profile_bins(sim, &self.probe) {
            let (sum, w) = self.window.bins.entry(b).or_insert(([0.0; 8], 0.0));
            for (s, v) in sum.iter_mut().zip(values) {
                *s += weight * v;
            }
            *w += weight;
        }
    }

    fn sample(&mut self, sim: &Simulation) {
        let st = &sim.state;
        let t = st.time_s;
        let l = st.spacing_m;
        let material = st.material_count;
        let out = &mut self.rows;
        match self.probe.kind {
            ProbeKind::Front => {
                let (mut xmax, mut xmin, mut ymax) = (f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
                for p in &st.position[..material] {
                    xmax = xmax.max(p[0]);
                    xmin = xmin.min(p[0]);
                    ymax = ymax.max(p[1]);
                }
                let _ = writeln!(out, "{t},{xmax},{xmin},{ymax}");
                self.last = vec![t, xmax, xmin, ymax];
            }
            ProbeKind::Energy => {
                let max_speed = st.velocity[..material].iter().map(|u| u[0].hypot(u[1])).fold(0.0, f64::max);
                let _ =
                    writeln!(out, "{t},{},{},{}", sim.last_kinetic_energy_j_per_m, sim.gravity_work_j_per_m, max_speed);
                self.last = vec![t, sim.last_kinetic_energy_j_per_m, sim.gravity_work_j_per_m, max_speed];
            }
            ProbeKind::Profile => {
                let bin = self.probe.bin_m.unwrap_or(l);
                let has_mu = !st.friction.is_empty();
                let rows: Vec<(i64, BinValues)> = if self.probe.average_s.is_some() {
                    // The window's mean: each bin's values over the steps it held
                    // particles, its count over the whole window (0 where it was empty).
                    let window = std::mem::take(&mut self.window);
                    let covered = window.covered_s;
                    window
                        .bins
                        .into_iter()
                        .map(|(b, (sum, w))| {
                            let mut values = sum.map(|s| s / w);
                            values[0] = sum[0] / covered;
                            (b, values)
                        })
                        .collect()
                } else {
                    profile_bins(sim, &self.probe)
                };
                for (b, v) in rows {
                    let y = (b as f64 + 0.5) * bin;
                    let _ = write!(out, "{t},{y},{},{},{},{},{}", v[0], v[1], v[2], v[3], v[4]);
                    if has_mu {
                        let _ = write!(out, ",{},{},{}", v[5], v[6], v[7]);
                    }
                    out.push('\n');
                }
            }
            ProbeKind::WallPressure => {
                let y0 = self.probe.y_m.unwrap_or(0.0) - 0.5 * l;
                let range = self.probe.x_range_m.unwrap_or([f64::NEG_INFINITY, f64::INFINITY]);
                let mut rows: Vec<(f64, f64)> = (material..st.owner_count())
                    .filter(|&i| st.kind[i] == ParticleKind::Wall)
                    .filter(|&i| {
                        (st.position[i][1] - y0).abs() < 0.25 * l
                            && st.position[i][0] >= range[0]
                            && st.position[i][0] <= range[1]
                    })
                    .map(|i| (st.position[i][0], st.pressure[i]))
                    .collect();
                rows.sort_by(|a, b| a.0.total_cmp(&b.0));
                for (x, p) in rows {
                    let _ = writeln!(out, "{t},{x},{p}");
                }
            }
            ProbeKind::Discharge => {
                let r = &sim.removals;
                let particles: u64 = match self.probe.outlet.as_deref() {
                    Some(name) => sim
                        .scene
                        .outlets
                        .iter()
                        .zip(&r.outlet_particles)
                        .filter(|(o, _)| o.name == name)
                        .map(|(_, n)| *n)
                        .sum(),
                    None => r.outlet_particles.iter().sum(),
                };
                let mass = particles as f64 * sim.particle_mass_kg_per_m();
                let rate = match self.last_discharge {
                    Some((t0, m0)) if t > t0 => (mass - m0) / (t - t0),
                    _ => 0.0,
                };
                self.last_discharge = Some((t, mass));
                let _ = writeln!(out, "{t},{mass},{rate},{particles}");
                self.last = vec![t, mass, rate, particles as f64];
            }
            ProbeKind::WallForce => {
                let f = self.wall.as_ref().map_or([0.0; 2], |(wall, solid)| wall_force(sim, *wall, solid));
                let _ = writeln!(out, "{t},{},{}", f[0], f[1]);
                self.last = vec![t, f[0], f[1]];
            }
            ProbeKind::NormalVelocity => {
                let v = &st.velocity[..material];
                let sum_squares: f64 = v.iter().map(|u| u[1] * u[1]).sum();
                let rms = if material > 0 { (sum_squares / material as f64).sqrt() } else { 0.0 };
                let largest = v.iter().map(|u| u[1].abs()).fold(0.0, f64::max);
                let _ = writeln!(out, "{t},{rms},{largest}");
                self.last = vec![t, rms, largest];
            }
            ProbeKind::Compression => {
                let (compression, deviation) = std::mem::take(&mut self.interval_compression);
                let _ = writeln!(out, "{t},{compression},{deviation}");
                self.last = vec![t, compression, deviation];
            }
            ProbeKind::FreeSurface => {
                let bin = self.probe.bin_m.unwrap_or(2.0 * l);
                let range = self.probe.x_range_m.unwrap_or([f64::NEG_INFINITY, f64::INFINITY]);
                let mut bins: std::collections::BTreeMap<i64, f64> = Default::default();
                for p in &st.position[..material] {
                    if p[0] >= range[0] && p[0] <= range[1] {
                        let e = bins.entry((p[0] / bin).floor() as i64).or_insert(f64::NEG_INFINITY);
                        *e = e.max(p[1] + 0.5 * l);
                    }
                }
                for (b, y) in bins {
                    let _ = writeln!(out, "{t},{},{y}", (b as f64 + 0.5) * bin);
                }
            }
        }
    }

    /// Writes the CSV file into `dir`, returning its path.
    pub fn write(&self, dir: &Path) -> std::io::Result<PathBuf> {
        let path = dir.join(format!("{}.csv", self.probe.name));
        std::fs::write(&path, &self.rows)?;
        Ok(path)
    }
}

/// The profile of `probe` at this step: per bin of y (index b, the bin [b, b + 1) × bin_m)
/// of the material particles within half_width_m of x_m (periodic in x where the scene
/// is), the count and the bin's means.
fn profile_bins(sim: &Simulation, probe: &Probe) -> Vec<(i64, BinValues)> {
    let st = &sim.state;
    let l = st.spacing_m;
    let x0 = probe.x_m.unwrap_or(0.0);
    let half = probe.half_width_m.unwrap_or(l);
    let bin = probe.bin_m.unwrap_or(l);
    let period = sim.scene.physics.periodic_x.then(|| sim.scene.domain.max_m[0] - sim.scene.domain.min_m[0]);
    let mut bins: std::collections::BTreeMap<i64, Vec<usize>> = Default::default();
    for i in 0..st.material_count {
        let mut dx = st.position[i][0] - x0;
        if let Some(p) = period {
            dx -= p * (dx / p).round();
        }
        if dx.abs() <= half {
            bins.entry((st.position[i][1] / bin).floor() as i64).or_default().push(i);
        }
    }
    let has_mu = !st.friction.is_empty();
    bins.into_iter()
        .map(|(b, members)| {
            let n = members.len() as f64;
            let mean = |f: &dyn Fn(usize) -> f64| members.iter().map(|&i| f(i)).sum::<f64>() / n;
            let mut v = [0.0; 8];
            v[0] = n;
            v[1] = mean(&|i| st.velocity[i][0]);
            v[2] = mean(&|i| st.velocity[i][1]);
            v[3] = mean(&|i| st.velocity[i][0].hypot(st.velocity[i][1]));
            v[4] = mean(&|i| st.pressure[i]);
            if has_mu {
                v[5] = mean(&|i| st.friction[i]);
                v[6] = mean(&|i| st.viscosity[i] * st.strain_rate[i]);
                v[7] = mean(&|i| st.inertial_number[i]);
            }
            (b, v)
        })
        .collect()
}

fn header(kind: ProbeKind, sim: &Simulation) -> String {
    let mut h = match kind {
        ProbeKind::Front => "time_s,front_x_m,rear_x_m,height_m".to_string(),
        ProbeKind::Energy => "time_s,kinetic_energy_j_per_m,gravity_work_j_per_m,max_speed_m_s".to_string(),
        ProbeKind::Profile => {
            let mut h = "time_s,y_m,count,u_m_s,v_m_s,speed_m_s,pressure_pa".to_string();
            if !sim.state.friction.is_empty() {
                h.push_str(",friction_mu,shear_stress_pa,inertial_number");
            }
            h
        }
        ProbeKind::WallPressure => "time_s,x_m,pressure_pa".to_string(),
        ProbeKind::FreeSurface => "time_s,x_m,surface_y_m".to_string(),
        ProbeKind::Discharge => "time_s,mass_kg_per_m,rate_kg_per_m_s,particles".to_string(),
        ProbeKind::WallForce => "time_s,force_x_n_per_m,force_y_n_per_m".to_string(),
        ProbeKind::NormalVelocity => "time_s,rms_normal_velocity_m_s,max_normal_velocity_m_s".to_string(),
        ProbeKind::Compression => "time_s,max_compression,max_density_deviation".to_string(),
    };
    h.push('\n');
    h
}

/// Force per unit depth (N/m) the material exerts on wall `wall` through the pressure of
/// its wall particles: F = −Σ_w p_w s_w, where s_w is the wall particle's exposed surface,
/// l times the sum of the unit lattice directions from it to its non-solid lattice
/// neighbours (so a wall particle under a flat surface carries l of it, one that touches
/// the fluid only across a corner none). On a wall whose surface follows the lattice this
/// is the midpoint rule of ∫ p n ds, exact for a linear (hydrostatic) pressure.
pub fn wall_force(sim: &Simulation, wall: usize, solid: &crate::geometry::Solid) -> [f64; 2] {
    let st = &sim.state;
    let l = st.spacing_m;
    let mut force = [0.0; 2];
    for i in st.material_count..st.owner_count() {
        if st.kind[i] != ParticleKind::Wall || st.wall_of[i] as usize != wall || st.pressure[i] == 0.0 {
            continue;
        }
        let p = st.position[i];
        let mut s = [0.0; 2];
        for e in [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]] {
            if solid.wall_at([p[0] + e[0] * l, p[1] + e[1] * l]).is_none() {
                s[0] += e[0] * l;
                s[1] += e[1] * l;
            }
        }
        force[0] -= st.pressure[i] * s[0];
        force[1] -= st.pressure[i] * s[1];
    }
    force
}
