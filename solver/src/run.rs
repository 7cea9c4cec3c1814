//! Running a scene to its end: the step loop with its output schedule, progress reports,
//! cooperative cancellation, and the result files (manifest, snapshots, probes).

use crate::output::manifest::{Accuracy, Cost, Manifest, ParticleCounts, RunStatisticsRecord, RunStatus};
use crate::output::vtu::{field_name, field_values, write_pvd, write_vtu};
use crate::pipeline::Simulation;
use crate::probes::{ProbeRecorder, scheduled_times};
use crate::scene::Scene;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime};

/// Progress of a running simulation.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Progress {
    pub time_s: f64,
    pub end_time_s: f64,
    pub step: u64,
    /// Simulated fraction done, 0..1.
    pub fraction: f64,
    pub steps_per_second: f64,
    pub wall_s: f64,
    /// Estimated wall time left, s.
    pub eta_s: f64,
    pub dt_s: f64,
    pub max_speed_m_s: f64,
}

/// Particle positions and fields at one instant, for live viewers.
#[derive(Debug, Clone)]
pub struct Frame {
    pub time_s: f64,
    pub step: u64,
    /// x, y per particle, m.
    pub positions: Vec<[f32; 2]>,
    /// Particle kind per particle (0 material, 1 wall, 2 ghost).
    pub kinds: Vec<u8>,
    /// Named scalar fields (vectors are split into `_x`/`_y`), one value per particle.
    pub fields: Vec<(String, Vec<f32>)>,
}

/// One sample of a time-series probe (`front`, `energy`, `discharge`, `wall_force`): the
/// row the run has just added to `probes/<probe>.csv`.
#[derive(Debug, Clone, Copy)]
pub struct ProbeSample<'a> {
    pub probe: &'a str,
    /// The probe kind as the scene names it.
    pub kind: &'a str,
    /// The CSV header's column names (`time_s` first).
    pub columns: &'a [String],
    /// One value per column.
    pub values: &'a [f64],
}

/// Receives what a run reports while it runs. All methods have empty defaults.
pub trait RunObserver: Send {
    fn progress(&mut self, _progress: &Progress) {}
    fn frame(&mut self, _frame: &Frame) {}
    /// A time-series probe took a sample (the initial state's first, then every
    /// `interval_s`); called on the solver's thread, so it must not block.
    fn probe_sample(&mut self, _sample: &ProbeSample) {}
    fn log(&mut self, _line: &str) {}
}

/// An observer that ignores everything.
pub struct Silent;
impl RunObserver for Silent {}

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Solver threads; None uses rayon's default (all cores).
    pub threads: Option<usize>,
    /// Least wall time between progress reports.
    pub progress_interval: Duration,
    /// Least wall time between frames sent to the observer; None sends frames only at snapshots.
    pub frame_interval: Option<Duration>,
    /// Write VTU snapshots (a study may turn them off).
    pub write_snapshots: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            threads: None,
            progress_interval: Duration::from_millis(200),
            frame_interval: None,
            write_snapshots: true,
        }
    }
}

/// Cooperative cancellation flag, checked once per step.
#[derive(Debug, Clone, Default)]
pub struct CancelFlag(pub Arc<AtomicBool>);

impl CancelFlag {
    pub fn cancel(&self) {
        self.0.store(true, Ordering::SeqCst);
    }
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Builds a frame of the current state.
pub fn frame_of(sim: &Simulation) -> Frame {
    let st = &sim.state;
    let mut fields = Vec::new();
    for f in &sim.scene.output.fields {
        if let Some((components, values)) = field_values(st, *f) {
            let name = field_name(*f);
            if components == 2 {
                fields.push((format!("{name}_x"), values.iter().step_by(2).copied().collect()));
                fields.push((format!("{name}_y"), values.iter().skip(1).step_by(2).copied().collect()));
            } else {
                fields.push((name.to_string(), values));
            }
        }
    }
    Frame {
        time_s: st.time_s,
        step: st.step,
        positions: st.position.iter().map(|p| [p[0] as f32, p[1] as f32]).collect(),
        kinds: st.kind.iter().map(|k| *k as u8).collect(),
        fields,
    }
}

fn unix_now() -> f64 {
    SystemTime::now().duration_since(SystemTime::UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

/// Runs a validated scene, writing results into `out_dir`. Returns the manifest, which
/// is also written there, whether the run succeeded, failed or was cancelled; only an
/// I/O error on the output directory is an `Err`.
pub fn run(
    scene: &Scene,
    out_dir: &Path,
    options: &RunOptions,
    cancel: &CancelFlag,
    observer: &mut dyn RunObserver,
) -> std::io::Result<Manifest> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads.unwrap_or(0))
        .build()
        .map_err(std::io::Error::other)?;
    pool.install(|| run_in_pool(scene, out_dir, options, cancel, observer, pool.current_num_threads()))
}

fn run_in_pool(
    scene: &Scene,
    out_dir: &Path,
    options: &RunOptions,
    cancel: &CancelFlag,
    observer: &mut dyn RunObserver,
    threads: usize,
) -> std::io::Result<Manifest> {
    let started_unix_s = unix_now();
    let start = Instant::now();
    std::fs::create_dir_all(out_dir)?;
    let snapshot_dir = out_dir.join("snapshots");
    let probe_dir = out_dir.join("probes");
    if options.write_snapshots {
        std::fs::create_dir_all(&snapshot_dir)?;
    }
    if !scene.probes.is_empty() {
        std::fs::create_dir_all(&probe_dir)?;
    }

    let mut sim = Simulation::new(scene);
    let particles = ParticleCounts {
        material: sim.state.material_count,
        wall: sim.state.wall_count,
        ghost: sim.state.len() - sim.state.owner_count(),
    };
    observer.log(&format!(
        "scene '{}': {} material, {} wall, {} ghost particles; stages: {}",
        scene.name,
        particles.material,
        particles.wall,
        particles.ghost,
        sim.stage_names().join(", ")
    ));
    let mut recorders: Vec<ProbeRecorder> = scene.probes.iter().map(|p| ProbeRecorder::new(p, &sim)).collect();
    let mut schedule = scheduled_times(&scene.probes);
    let end = scene.time.end_s;
    let interval = scene.output.snapshot_interval_s;
    if interval > 0.0 {
        let mut k = 1;
        while (k as f64) * interval < end - 1e-12 {
            schedule.push(k as f64 * interval);
            k += 1;
        }
    }
    for w in &scene.walls {
        if let Some(t) = w.remove_at_s {
            schedule.push(t);
        }
    }
    schedule.push(end);
    schedule.sort_by(f64::total_cmp);
    schedule.dedup_by(|a, b| (*a - *b).abs() < 1e-12);

    let mut output_s = 0.0;
    let mut snapshots: Vec<(f64, String)> = Vec::new();
    let mut next_snapshot = 0.0;
    let write_snapshot =
        |sim: &Simulation, snapshots: &mut Vec<(f64, String)>, output_s: &mut f64| -> std::io::Result<()> {
            if !options.write_snapshots {
                return Ok(());
            }
            let t0 = Instant::now();
            let name = format!("snapshots/snapshot_{:05}.vtu", snapshots.len());
            write_vtu(&out_dir.join(&name), &sim.state, &scene.output.fields)?;
            snapshots.push((sim.state.time_s, name));
            *output_s += t0.elapsed().as_secs_f64();
            Ok(())
        };
    let observe_probes =
        |sim: &Simulation, recorders: &mut Vec<ProbeRecorder>, observer: &mut dyn RunObserver, output_s: &mut f64| {
            let t0 = Instant::now();
            for r in recorders.iter_mut() {
                if r.observe(sim) {
                    observer.probe_sample(&ProbeSample {
                        probe: &r.probe.name,
                        kind: &r.kind_name,
                        columns: &r.columns,
                        values: &r.last,
                    });
                }
            }
            *output_s += t0.elapsed().as_secs_f64();
        };
    write_snapshot(&sim, &mut snapshots, &mut output_s)?;
    observer.frame(&frame_of(&sim));
    next_snapshot += interval;
    observe_probes(&sim, &mut recorders, observer, &mut output_s);

    let mut last_progress = Instant::now();
    let mut last_frame = Instant::now();
    let mut status = RunStatus::Succeeded;
    let mut diagnosis = None;
    let mut last_dt = 0.0;
    let mut last_speed = 0.0;
    let mut schedule_index = 0;
    while sim.state.time_s < end - 1e-12 {
        if cancel.is_cancelled() {
            status = RunStatus::Cancelled;
            break;
        }
        while schedule_index < schedule.len() && schedule[schedule_index] <= sim.state.time_s + 1e-12 {
            schedule_index += 1;
        }
        let cap = schedule.get(schedule_index).map(|t| t - sim.state.time_s);
        match sim.step(cap) {
            Ok(report) => {
                last_dt = report.dt_s;
                last_speed = report.max_speed_m_s;
            }
            Err(trip) => {
                observer.log(&format!("{trip}"));
                status = RunStatus::Failed;
                diagnosis = Some(trip);
                break;
            }
        }
        observe_probes(&sim, &mut recorders, observer, &mut output_s);
        let t = sim.state.time_s;
        let at_snapshot = interval > 0.0 && t + 1e-9 >= next_snapshot;
        if at_snapshot {
            write_snapshot(&sim, &mut snapshots, &mut output_s)?;
            while next_snapshot <= t + 1e-9 {
                next_snapshot += interval;
            }
        }
        let frame_due = options.frame_interval.is_some_and(|f| last_frame.elapsed() >= f);
        if at_snapshot || frame_due {
            let t0 = Instant::now();
            observer.frame(&frame_of(&sim));
            output_s += t0.elapsed().as_secs_f64();
            last_frame = Instant::now();
        }
        if last_progress.elapsed() >= options.progress_interval {
            observer.progress(&progress_of(&sim, start, last_dt, last_speed));
            last_progress = Instant::now();
        }
    }
    // The final state is always written: after a failure the snapshots before it are the
    // last good ones, and this one shows the state the guard tripped on.
    if snapshots.last().is_none_or(|(t, _)| *t < sim.state.time_s) {
        write_snapshot(&sim, &mut snapshots, &mut output_s)?;
    }
    observer.frame(&frame_of(&sim));
    observer.progress(&progress_of(&sim, start, last_dt, last_speed));
    if options.write_snapshots {
        write_pvd(&out_dir.join("snapshots.pvd"), &snapshots)?;
    }
    let mut probe_files = Vec::new();
    for r in &recorders {
        r.write(&probe_dir)?;
        probe_files.push(format!("probes/{}.csv", r.probe.name));
    }

    let wall = start.elapsed().as_secs_f64();
    let stats = &sim.stats;
    let material = sim.state.material_count;
    let final_speed = sim.state.velocity[..material].iter().map(|u| u[0].hypot(u[1])).fold(0.0, f64::max);
    let g = scene.gravity_vector();
    let g_norm = g[0].hypot(g[1]);
    let work = sim.gravity_work_j_per_m;
    let accuracy = Accuracy {
        max_density_deviation: stats.max_density_deviation,
        max_compression: stats.max_compression,
        final_kinetic_energy_j_per_m: sim.last_kinetic_energy_j_per_m,
        initial_kinetic_energy_j_per_m: sim.initial_kinetic_energy_j_per_m,
        gravity_work_j_per_m: work,
        energy_ratio: (work > 0.0)
            .then(|| (sim.last_kinetic_energy_j_per_m - sim.initial_kinetic_energy_j_per_m) / work),
        max_speed_m_s: stats.max_speed_m_s,
        final_max_speed_m_s: final_speed,
        steady_state_residual: (g_norm > 0.0 && stats.steps > 0).then(|| sim.last_max_acceleration() / g_norm),
        viscous_unconverged_steps: stats.viscous_unconverged_steps,
        pressure_ringing: sim.ringing.max_rms,
        final_pressure_ringing: sim.ringing.rms,
    };
    let message = match status {
        RunStatus::Succeeded => {
            format!("succeeded: {} steps to t = {:.4} s in {:.2} s", stats.steps, sim.state.time_s, wall)
        }
        RunStatus::Cancelled => format!("cancelled at t = {:.4} s after {} steps", sim.state.time_s, stats.steps),
        RunStatus::Failed => format!("failed: {}", diagnosis.as_ref().map(|d| d.to_string()).unwrap_or_default()),
    };
    let manifest = Manifest {
        status,
        diagnosis,
        message,
        solver_version: crate::SOLVER_VERSION.to_string(),
        scene_name: scene.name.clone(),
        scene_sha256: scene.sha256(),
        scene: serde_json::to_value(scene).expect("scene serialises"),
        stages: sim.stage_names(),
        particles,
        removed: removed_record(&sim),
        emitted: (!sim.scene.inlets.is_empty()).then(|| emitted_record(&sim)),
        lattice: Some(sim.lattice),
        end_time_s: end,
        simulated_time_s: sim.state.time_s,
        statistics: RunStatisticsRecord::from(stats),
        accuracy,
        cost: Cost {
            wall_time_s: wall,
            threads,
            steps: stats.steps,
            particle_steps: stats.particle_steps,
            particle_steps_per_second: if wall > 0.0 { stats.particle_steps as f64 / wall } else { 0.0 },
            stages: sim.stage_times().into_iter().map(Into::into).collect(),
            output_s,
            peak_rss_bytes: crate::output::manifest::peak_rss_bytes(),
        },
        snapshots: snapshots.into_iter().map(|(_, f)| f).collect(),
        probes: probe_files,
        started_unix_s,
        finished_unix_s: unix_now(),
    };
    std::fs::write(
        out_dir.join("manifest.json"),
        serde_json::to_string_pretty(&manifest).expect("manifest serialises"),
    )?;
    Ok(manifest)
}

/// The manifest's record of what each inlet emitted.
fn emitted_record(sim: &Simulation) -> Vec<crate::output::manifest::EmittedAt> {
    let mass = sim.particle_mass_kg_per_m();
    sim.scene
        .inlets
        .iter()
        .zip(&sim.emissions.particles)
        .enumerate()
        .map(|(k, (inlet, &particles))| crate::output::manifest::EmittedAt {
            inlet: if inlet.name.is_empty() { format!("inlets.{k}") } else { format!("inlets.{}", inlet.name) },
            particles,
            mass_kg_per_m: particles as f64 * mass,
        })
        .collect()
}

/// The manifest's record of removed material, None when nothing was removed.
fn removed_record(sim: &Simulation) -> Option<crate::output::manifest::Removed> {
    use crate::output::manifest::{Removed, RemovedAt};
    use crate::stages::outflow::DOMAIN_SIDES;
    let r = &sim.removals;
    if r.total() == 0 {
        return None;
    }
    let mass = sim.particle_mass_kg_per_m();
    let outlets = sim.scene.outlets.iter().enumerate().map(|(k, o)| {
        let name = if o.name.is_empty() { format!("outlets.{k}") } else { format!("outlets.{}", o.name) };
        (name, "outlet", r.outlet_particles[k])
    });
    let sides = DOMAIN_SIDES.iter().zip(r.domain_particles).map(|(s, n)| (s.to_string(), "left_domain", n));
    let by_boundary = outlets
        .chain(sides)
        .zip(&r.first_last_s)
        .filter(|((_, _, n), _)| *n > 0)
        .map(|((boundary, cause, particles), span)| {
            let (first, last) = span.unwrap_or((0.0, 0.0));
            RemovedAt {
                boundary,
                cause: cause.to_string(),
                particles,
                mass_kg_per_m: particles as f64 * mass,
                first_time_s: first,
                last_time_s: last,
            }
        })
        .collect();
    Some(Removed {
        particles: r.total(),
        unplanned_particles: r.unplanned(),
        unplanned_fraction: r.unplanned() as f64 / r.initial_material.max(1) as f64,
        max_unplanned_fraction: sim.scene.guards.max_unplanned_loss_fraction,
        by_boundary,
    })
}

fn progress_of(sim: &Simulation, start: Instant, dt: f64, speed: f64) -> Progress {
    let wall = start.elapsed().as_secs_f64();
    let end = sim.scene.time.end_s;
    let fraction = (sim.state.time_s / end).clamp(0.0, 1.0);
    Progress {
        time_s: sim.state.time_s,
        end_time_s: end,
        step: sim.state.step,
        fraction,
        steps_per_second: if wall > 0.0 { sim.state.step as f64 / wall } else { 0.0 },
        wall_s: wall,
        eta_s: if fraction > 0.0 { wall * (1.0 - fraction) / fraction } else { f64::INFINITY },
        dt_s: dt,
        max_speed_m_s: speed,
    }
}
