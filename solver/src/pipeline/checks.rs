//! The runtime guards run after each step: non-finite values, particles outside the
//! domain or through a wall, speed against c0, and compression; and the step's statistics.

use super::Simulation;
use crate::guards::GuardTrip;
use crate::neighbours::{CHUNK, ELEMENTWISE_MIN_CHUNKS};
use crate::reduce;
use crate::stages::viscous::ViscousReport;
use crate::timestep::StepLimit;
use rayon::prelude::*;

impl Simulation {
    /// Adds a finished step to the run's statistics.
    pub(super) fn record_step(
        &mut self,
        dt: f64,
        limit: StepLimit,
        readings: GuardReadings,
        max_speed: f64,
        viscous: Option<ViscousReport>,
    ) {
        let material = self.state.material_count;
        let compression = readings.compression;
        self.last_compression = compression;
        self.ringing.record(readings.mean_pressure_pa, dt);
        let st = &mut self.stats;
        st.steps += 1;
        st.particle_steps += material as u64;
        st.dt_min_s = st.dt_min_s.min(dt);
        st.dt_max_s = st.dt_max_s.max(dt);
        st.dt_mean_s += (dt - st.dt_mean_s) / st.steps as f64;
        *st.dt_limits.entry(format!("{limit:?}").to_lowercase()).or_insert(0) += 1;
        st.max_compression = st.max_compression.max(compression.0);
        st.max_density_deviation = st.max_density_deviation.max(compression.1);
        st.max_speed_m_s = st.max_speed_m_s.max(max_speed);
        st.mean_neighbours = self.neighbours.mean_count(material);
        if let Some(v) = viscous {
            st.viscous_iterations_total += v.iterations as u64;
            st.viscous_iterations_max = st.viscous_iterations_max.max(v.iterations);
            st.viscous_substeps_total += v.substeps as u64;
            if !v.converged {
                st.viscous_unconverged_steps += 1;
            }
        }
    }

    /// Checks the guards after a step; returns what their pass over the material read.
    pub(super) fn check_guards(&mut self, max_speed: f64) -> Result<GuardReadings, GuardTrip> {
        // Material that left the domain is removed and counted (the outlets stage has
        // done so already where the scene names outlets); the run fails only when the
        // unplanned losses pass the scene's fraction.
        let mut scan = self.scan_particles();
        if scan.outside.is_some() {
            self.remove_exits();
            scan = self.scan_particles();
        }
        if let Some(trip) = self.unplanned_loss_trip() {
            return Err(trip);
        }
        let st = &self.state;
        let material = st.material_count;
        let trip =
            |guard: &str, particle: Option<usize>, quantity: &str, value: f64, limit: f64, cause: &str| GuardTrip {
                guard: guard.to_string(),
                step: st.step,
                time_s: st.time_s,
                particle,
                quantity: quantity.to_string(),
                value,
                limit,
                likely_cause: cause.to_string(),
            };
        if let Some(i) = scan.non_finite {
            let value =
                if st.velocity[i][0].is_finite() && st.velocity[i][1].is_finite() { st.pressure[i] } else { f64::NAN };
            return Err(trip(
                "non_finite",
                Some(i),
                "velocity or pressure (non-finite)",
                value,
                f64::MAX,
                "the time step is too large for the forces acting: leave numerics.dt_s automatic or lower it, or lower numerics.courant",
            ));
        }
        let c0 = self.scene.numerics.sound_speed_m_s;
        let speed_limit = self.scene.guards.max_mach * c0;
        if max_speed > speed_limit {
            let (i, v) =
                reduce::max_by(material, |i| (st.velocity[i][0].powi(2) + st.velocity[i][1].powi(2)).sqrt()).unwrap();
            return Err(trip(
                "speed",
                Some(i),
                "speed |u| (m/s)",
                v,
                speed_limit,
                "c0 too low for this flow (numerics.sound_speed_m_s should be at least 10 times the largest speed) or Δt too large",
            ));
        }
        if let Some((i, w, p, depth)) = self.last_crossing {
            return Err(trip(
                "crossed_wall",
                Some(i),
                &format!("particle at ({:.4}, {:.4}) m inside walls.{w}; depth below its surface (m)", p[0], p[1]),
                depth,
                self.lattice.spacing_m,
                "Δt too large or c0 too low: the wall pressure could not stop the particle; lower numerics.dt_s or numerics.courant, or raise numerics.sound_speed_m_s",
            ));
        }
        let (ci, compression) = scan.compression.unwrap_or((0, 0.0));
        if compression > self.scene.guards.max_compression {
            return Err(trip(
                "compression",
                Some(ci),
                "compression n*/n0 - 1",
                compression,
                self.scene.guards.max_compression,
                "c0 too low (the weakly-compressible limit is exceeded) or Δt too large: raise numerics.sound_speed_m_s or lower numerics.dt_s",
            ));
        }
        let deviation = scan.deviation.map_or(0.0, |(_, v)| v);
        Ok(GuardReadings {
            compression: (compression.max(0.0), deviation),
            mean_pressure_pa: scan.pressure_sum_pa / material.max(1) as f64,
        })
    }

    /// One pass over the material particles for every guard that reads them.
    fn scan_particles(&self) -> Scan {
        let st = &self.state;
        let material = st.material_count;
        let (n0, d, free) = (self.lattice.n0, &self.scene.domain, &st.free_surface);
        let periodic = self.space.period_x_m.is_some();
        let parts: Vec<Scan> = (0..material.div_ceil(CHUNK))
            .into_par_iter()
            .with_min_len(ELEMENTWISE_MIN_CHUNKS)
            .map(|c| {
                let mut scan = Scan::default();
                for i in c * CHUNK..((c + 1) * CHUNK).min(material) {
                    let (p, u) = (st.position[i], st.velocity[i]);
                    let finite = p[0].is_finite()
                        && p[1].is_finite()
                        && u[0].is_finite()
                        && u[1].is_finite()
                        && st.pressure[i].is_finite();
                    if !finite {
                        scan.non_finite.get_or_insert(i);
                    }
                    let outside = (!periodic && (p[0] < d.min_m[0] || p[0] > d.max_m[0]))
                        || p[1] < d.min_m[1]
                        || p[1] > d.max_m[1];
                    if outside {
                        scan.outside.get_or_insert(i);
                    }
                    scan.pressure_sum_pa += st.pressure[i];
                    let excess = st.number_density[i] / n0 - 1.0;
                    reduce::keep_larger(&mut scan.compression, i, excess);
                    let interior = !free.get(i).copied().unwrap_or(false);
                    reduce::keep_larger(&mut scan.deviation, i, if interior { excess.abs() } else { 0.0 });
                }
                scan
            })
            .collect();
        let mut all = Scan::default();
        for p in parts {
            all.non_finite = all.non_finite.or(p.non_finite);
            all.outside = all.outside.or(p.outside);
            all.compression = reduce::later_if_larger(all.compression, p.compression);
            all.deviation = reduce::later_if_larger(all.deviation, p.deviation);
            all.pressure_sum_pa += p.pressure_sum_pa;
        }
        all
    }

    /// A guard's diagnosis with the pressure ringing added where the material's mean
    /// pressure had been oscillating by more than `RINGING_WORTH_NAMING` (rms).
    pub fn with_ringing(&self, mut trip: GuardTrip) -> GuardTrip {
        let rms = self.ringing.rms;
        if rms > RINGING_WORTH_NAMING {
            trip.likely_cause.push_str(&format!(
                "; before it, the material's mean pressure was ringing at {:.0} % rms about its running mean (the \
                 weakly compressible scheme's acoustic modes, which grow with the flow's speed: docs/accuracy.md, \
                 \"The steep slopes ring\")",
                100.0 * rms
            ));
        }
        trip
    }
}

/// The rms ringing a guard's diagnosis names (10 %: on the incline at H/l = 10 with the
/// free-surface scheme the layers that hold end at up to 7.6 % (28°), those that run away
/// at 23–42 %; docs/accuracy.md, "The steep slopes ring").
pub const RINGING_WORTH_NAMING: f64 = 0.10;

/// What a step's guards read of the material, for its statistics.
pub(super) struct GuardReadings {
    /// Largest interior compression n*/n0 − 1 (0 if none) and |n/n0 − 1|.
    pub compression: (f64, f64),
    /// Mean pressure of the material, Pa.
    pub mean_pressure_pa: f64,
}

/// What the guard pass found: first non-finite and first outside particle, and the
/// largest compression and interior |n/n0 − 1| with their particles.
#[derive(Default)]
struct Scan {
    non_finite: Option<usize>,
    outside: Option<usize>,
    compression: Option<(usize, f64)>,
    deviation: Option<(usize, f64)>,
    /// Σ p over the material, Pa (chunk sums added in chunk order: the same bits on any
    /// number of threads).
    pressure_sum_pa: f64,
}
