//! `grainflow bench`: runs the benchmark scenes of `cases/bench/` on 1 thread and on all
//! threads, each in a fresh `grainflow run` process (so peak memory is its own), and
//! prints particles, neighbours, steps, wall time, particle-steps/s, pair interactions/s,
//! time per stage, viscous iterations, peak memory per particle, and for the water
//! dam-break the front against the experiment.

use grainflow_solver::output::manifest::Manifest;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

struct Bench {
    name: String,
    scene: PathBuf,
    set: Vec<String>,
}

fn cases_dir() -> PathBuf {
    // Run from the repository root, or from anywhere with GRAINFLOW_CASES set.
    std::env::var_os("GRAINFLOW_CASES").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("cases"))
}

/// Benchmarks: the two dam-breaks and a scaling series of the granular dam-break at
/// ~1e4, 1e5 (and 1e6 unless quick) particles for a fixed 20 steps, at the case's l.
fn benches(quick: bool) -> Vec<Bench> {
    let bench = cases_dir().join("bench");
    let mut v = vec![
        Bench {
            name: "water_dam_break_val2d".into(),
            scene: bench.join("water_dam_break_val2d.toml"),
            set: if quick { vec!["time.end_s=0.05".into()] } else { vec![] },
        },
        Bench {
            name: "granular_dam_break".into(),
            scene: bench.join("granular_dam_break.toml"),
            set: if quick { vec!["time.end_s=0.05".into()] } else { vec![] },
        },
    ];
    // The scaling series keeps l = 2 mm (and so Δt and the viscous system's stiffness)
    // and scales the tank and the column by s = √(N / 4500), so that every particle-step
    // does the same work and the series measures how the code scales, not how the
    // numerics stiffen under refinement. Wall thicknesses stay 0.02 m.
    let sizes: &[f64] = if quick { &[1e4, 1e5] } else { &[1e4, 1e5, 1e6] };
    for &n in sizes {
        let s = (n / 4500.0).sqrt();
        let (x, y) = (0.7 * s, 0.3 * s);
        let dt = 0.25 * 0.002 / 10.0;
        v.push(Bench {
            name: format!("granular_dam_break_{n:.0e}"),
            scene: bench.join("granular_dam_break.toml"),
            set: vec![
                format!("domain.max_m=[{x}, {y}]"),
                format!("walls.0.box.max_m=[{x}, 0.0]"),
                format!("walls.1.box.max_m=[0.0, {y}]"),
                format!("blocks.0.rect.max_m=[{}, {}]", 0.1 * s, 0.18 * s),
                format!("time.end_s={}", 20.0 * dt),
                "output.snapshot_interval_s=0".into(),
                "numerics.max_particles=5000000".into(),
            ],
        });
    }
    v
}

fn run_one(exe: &Path, b: &Bench, threads: usize, out: &Path) -> Result<Manifest, String> {
    let dir = out.join(format!("{}_t{threads}", b.name));
    let mut cmd = Command::new(exe);
    cmd.arg("run").arg(&b.scene).arg("--out").arg(&dir).arg("--threads").arg(threads.to_string());
    for s in &b.set {
        cmd.arg("--set").arg(s);
    }
    let status = cmd
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .map_err(|e| e.to_string())?;
    let text =
        std::fs::read_to_string(dir.join("manifest.json")).map_err(|e| format!("{} (exit {status}): {e}", b.name))?;
    serde_json::from_str(&text).map_err(|e| e.to_string())
}

/// Front position against the experiment (the val2d scene's 1 m column: unscaled) at its
/// times within the run: (t, sim, exp).
fn front_against_experiment(dir: &Path) -> Vec<(f64, f64, f64)> {
    let Some((_, rows)) = crate::study::metrics::read_csv(&dir.join("probes/front.csv")) else { return Vec::new() };
    let sim: Vec<(f64, f64)> = rows.iter().filter(|r| r.len() >= 2).map(|r| (r[0], r[1])).collect();
    crate::study::dam_break::experiment_front(1.0)
        .into_iter()
        .filter_map(|(t, x)| crate::study::dam_break::interpolate(&sim, t).map(|f| (t, f, x)))
        .collect()
}

/// 2 √(2 g H) of the scene's first block, H its height: twice the speed of a fall from
/// the column's top.
fn splash_bound(m: &Manifest) -> f64 {
    let Ok(scene) = serde_json::from_value::<grainflow_solver::scene::Scene>(m.scene.clone()) else { return f64::NAN };
    let g = scene.physics.gravity.as_ref().map_or(9.81, |g| g.magnitude_m_s2);
    let (lo, hi) = scene.blocks.first().map_or(([0.0; 2], [0.0; 2]), |b| b.bounds());
    2.0 * (2.0 * g * (hi[1] - lo[1])).sqrt()
}

pub fn bench(quick: bool, out: &Path, json: bool) -> ExitCode {
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut results = Vec::new();
    for b in benches(quick) {
        for threads in if all > 1 { vec![1, all] } else { vec![1] } {
            eprintln!("running {} on {threads} thread(s)...", b.name);
            let m = match run_one(&exe, &b, threads, out) {
                Ok(m) => m,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(1);
                }
            };
            let pairs_per_s =
                m.statistics.mean_neighbours * m.cost.particle_steps as f64 / m.cost.wall_time_s.max(1e-9);
            let total = m.particles.material + m.particles.wall + m.particles.ghost;
            let mem = m.cost.peak_rss_bytes.map(|b| b as f64 / total as f64);
            let front = if b.name == "water_dam_break_val2d" {
                front_against_experiment(&out.join(format!("{}_t{threads}", b.name)))
            } else {
                Vec::new()
            };
            // Cost per particle-step of the stepping alone: Σ stage times. The short runs of
            // the scaling series spend a visible share on setup and the final snapshot.
            let stage_total: f64 = m.cost.stages.iter().map(|s| s.seconds).sum();
            let stepping_rate = m.cost.particle_steps as f64 / stage_total.max(1e-9);
            if !json {
                println!("\n{} — {} thread(s): {}", b.name, threads, m.message);
                println!(
                    "  particles {} material ({} in all), mean neighbours {:.1}, steps {}, wall {:.2} s",
                    m.particles.material, total, m.statistics.mean_neighbours, m.cost.steps, m.cost.wall_time_s
                );
                println!(
                    "  {:.3e} particle-steps/s, {:.3e} pair interactions/s, viscous CG iterations {:.1}/step, peak memory {} B/particle",
                    m.cost.particle_steps_per_second,
                    pairs_per_s,
                    m.statistics.viscous_iterations_total as f64 / m.cost.steps.max(1) as f64,
                    mem.map_or("?".into(), |b| format!("{b:.0}"))
                );
                println!(
                    "  stepping {:.3e} particle-steps/s (over the stages' {:.2} s: setup and output excluded)",
                    stepping_rate, stage_total
                );
                println!(
                    "  stages: {}; output {:.2} s ({:.1} % of wall)",
                    m.cost
                        .stages
                        .iter()
                        .map(|s| format!("{} {:.2} s", s.name, s.seconds))
                        .collect::<Vec<_>>()
                        .join(", "),
                    m.cost.output_s,
                    100.0 * m.cost.output_s / m.cost.wall_time_s.max(1e-9)
                );
                if b.name == "water_dam_break_val2d" {
                    println!(
                        "  fastest particle {:.2} m/s (a particle thrown faster than 2 √(2 g H) = {:.2} m/s is a splash)",
                        m.accuracy.max_speed_m_s,
                        splash_bound(&m)
                    );
                }
                for (t, sim, exp) in &front {
                    println!(
                        "  front at t = {t:.3} s: {sim:.3} m, experiment {exp:.3} m, error {:+.1} %",
                        100.0 * (sim - exp) / exp
                    );
                }
            }
            results.push(serde_json::json!({
                "bench": b.name, "threads": threads, "manifest_status": m.status, "particles": m.particles.material,
                "total_particles": total, "mean_neighbours": m.statistics.mean_neighbours, "steps": m.cost.steps,
                "wall_time_s": m.cost.wall_time_s, "particle_steps_per_second": m.cost.particle_steps_per_second,
                "stepping_particle_steps_per_second": stepping_rate, "stage_seconds": stage_total,
                "pair_interactions_per_second": pairs_per_s, "stages": m.cost.stages, "output_s": m.cost.output_s,
                "peak_bytes_per_particle": mem, "front": front, "max_speed_m_s": m.accuracy.max_speed_m_s,
            }));
        }
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&results).unwrap_or_default());
    }
    ExitCode::SUCCESS
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bench reads the experiment unscaled (its column is the experiment's 1 m one)
    /// and interpolates the run's front at the experiment's times within the run.
    #[test]
    fn the_front_is_compared_at_the_experiments_times_within_the_run() {
        let dir = std::env::temp_dir().join(format!("grainflow-bench-front-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("probes")).unwrap();
        let mut csv = String::from("time_s,front_x_m,rear_x_m,height_m\n");
        for k in 0..=40 {
            let t = k as f64 * 0.005;
            csv.push_str(&format!("{t},{},0,2\n", 1.0 + 2.0 * t));
        }
        std::fs::write(dir.join("probes/front.csv"), csv).unwrap();
        let compared = front_against_experiment(&dir);
        let experiment = crate::study::dam_break::experiment_front(1.0);
        let within: Vec<_> = experiment.iter().filter(|(t, _)| *t <= 0.2).collect();
        assert_eq!(compared.len(), within.len());
        for ((t, sim, exp), (te, xe)) in compared.iter().zip(within) {
            assert_eq!((*t, *exp), (*te, *xe));
            assert!((sim - (1.0 + 2.0 * t)).abs() < 1e-9);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
